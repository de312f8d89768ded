#include "ngrc/core/small_control_kernel.hpp"

#include "ngrc/core/features.hpp"

namespace ngrc {

template <int NObs, bool Constant, bool Increment>
double SmallControlKernel::run(const SmallControlKernel& k, const double* x, double y_des,
                               double y_des_next) noexcept {
  constexpr int kMonomials = NObs * (NObs + 1) / 2;
  constexpr int kFeatures = (Constant ? 1 : 0) + NObs + kMonomials;
  // O_X,i as FeatureBuilder::state_features builds it.
  std::array<double, kFeatures> o;
  std::array<double, NObs> lin;
  int p = 0;
  if constexpr (Constant) o[p++] = k.constant_;
  for (int q = 0; q < NObs; ++q) {
    lin[q] = x[k.observed_[q]];
    o[p++] = lin[q];
  }
  // The monomials x_a x_b, a <= b, in FeatureBuilder's lexicographic order
  // (make() checks it). The indices are constants once the loops unroll, so
  // lin and o stay in registers.
  for (int a = 0; a < NObs; ++a) {
    for (int b = a; b < NObs; ++b) o[p++] = lin[a] * lin[b];
  }
  // F_hat = W_X O_X,i with Model::predict_free's two accumulators.
  double even = 0.0;
  double odd = 0.0;
  int j = 0;
  for (; j + 1 < kFeatures; j += 2) {
    even += k.w_[j] * o[j];
    odd += k.w_[j + 1] * o[j + 1];
  }
  if constexpr (kFeatures % 2 == 1) even += k.w_[j] * o[j];
  const double f_hat = even + odd;
  // Eq. 8, Controller::compute's single-input single-output case.
  const double y = x[k.output_];
  const double ke = k.gain_ * (y - y_des);
  if constexpr (Increment) {
    return k.pinv_ * (y_des_next - y - f_hat + ke);
  } else {
    return k.pinv_ * (y_des_next - f_hat + ke);
  }
}

template <int NObs>
SmallControlKernel::Kernel SmallControlKernel::pick(bool constant, bool increment) noexcept {
  if (constant) return increment ? &run<NObs, true, true> : &run<NObs, true, false>;
  return increment ? &run<NObs, false, true> : &run<NObs, false, false>;
}

std::optional<SmallControlKernel> SmallControlKernel::make(const Controller& controller) {
  const Model& model = controller.model();
  const FeatureSpec& spec = model.spec();
  const int n_obs = static_cast<int>(spec.observed.size());
  if (spec.taps != 1 || spec.orders != std::vector<int>{2} || !spec.terms.empty() ||
      spec.control_dim != 1 || spec.output_dim() != 1 || n_obs < 1 || n_obs > kMaxObserved ||
      controller.gain().size() != 1 || controller.control_pseudo_inverse().size() != 1) {
    return std::nullopt;
  }
  SmallControlKernel k;
  for (int q = 0; q < n_obs; ++q)
    k.observed_[static_cast<std::size_t>(q)] = spec.observed[static_cast<std::size_t>(q)];
  // run() writes the monomials as (0, 0), (0, 1), ..., (1, 1), ...: refuse
  // any builder whose order is not that one.
  const FeatureBuilder builder(spec);
  int m = 0;
  for (int a = 0; a < n_obs; ++a) {
    for (int b = a; b < n_obs; ++b, ++m) {
      const auto factors = builder.monomial_factors(m);
      if (factors.size() != 2 || factors[0] != a || factors[1] != b) return std::nullopt;
    }
  }
  if (m != builder.monomial_count()) return std::nullopt;
  const int n_x = spec.state_feature_dim();
  for (int j = 0; j < n_x; ++j)
    k.w_[static_cast<std::size_t>(j)] = model.weights()(0, spec.control_dim + j);
  k.output_ = spec.outputs[0];
  k.constant_ = spec.constant_value;
  k.gain_ = controller.gain()(0, 0);
  k.pinv_ = controller.control_pseudo_inverse()(0, 0);
  switch (n_obs) {
    case 1: k.run_ = pick<1>(spec.constant, spec.increment); break;
    case 2: k.run_ = pick<2>(spec.constant, spec.increment); break;
    case 3: k.run_ = pick<3>(spec.constant, spec.increment); break;
    default: k.run_ = pick<4>(spec.constant, spec.increment); break;
  }
  return k;
}

}  // namespace ngrc
