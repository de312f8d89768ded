#include "ngrc/core/controller.hpp"

#include <fmt/format.h>
#include <Eigen/SVD>
#include <sstream>

#include "ngrc/core/error.hpp"

namespace ngrc {

Controller::Controller(Model model, Eigen::MatrixXd gain, ControllerOptions options)
    : model_(std::move(model)), k_(std::move(gain)) {
  const int d_out = model_.spec().output_dim();
  if (model_.spec().control_dim == 0) {
    throw InputError(
        "the model has no control inputs (control_dim 0): it forecasts, it cannot control; "
        "train it with the plant's controls");
  }
  increment_ = model_.spec().increment;
  if (k_.rows() != d_out || k_.cols() != d_out) {
    throw InputError(fmt::format("gain K must be {0} x {0} for {0} output(s), got {1} x {2}", d_out,
                                 k_.rows(), k_.cols()));
  }
  if (!k_.allFinite()) throw InputError("gain K must be finite");
  const Eigen::MatrixXd wu = model_.control_weights();
  // One input and one output (the paper's case, made once per trial of a
  // sweep): the singular value is |w| and W_u^+ = 1/w, bit for bit what the
  // SVD gives (it scales by |w|, and U, V are +-1).
  const bool scalar = wu.size() == 1;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd;
  if (!scalar) svd.compute(wu, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const double smax = scalar ? std::abs(wu(0, 0)) : svd.singularValues()(0);
  const double smin = scalar ? smax : svd.singularValues()(svd.singularValues().size() - 1);
  condition_ = smin > 0.0 ? smax / smin : std::numeric_limits<double>::infinity();
  if (!(smin >= options.min_singular_value) || !(condition_ <= options.max_condition)) {
    std::ostringstream w;
    w << wu.format(
        Eigen::IOFormat(Eigen::FullPrecision, Eigen::DontAlignCols, ", ", "; ", "", "", "[", "]"));
    throw InputError(fmt::format(
        "the learned control weights W_u = {} are too small to act through (smallest singular "
        "value {:.3g}, condition number {:.3g}; need >= {:.3g} and <= {:.3g})",
        w.str(), smin, condition_, options.min_singular_value, options.max_condition));
  }
  // W_u^+ = V S^{-1} U^T, safe now that S is bounded away from zero.
  if (scalar) {
    pinv_ = Eigen::MatrixXd::Constant(1, 1, 1.0 / wu(0, 0));
  } else {
    const Eigen::VectorXd& s = svd.singularValues();
    const Eigen::Index r = s.size();
    pinv_ = svd.matrixV().leftCols(r) * s.cwiseInverse().asDiagonal() *
            svd.matrixU().leftCols(r).transpose();
  }
  f_hat_.assign(static_cast<std::size_t>(d_out), 0.0);
  residual_.assign(static_cast<std::size_t>(d_out), 0.0);
}

void Controller::compute(std::span<const double> state_features, std::span<const double> y,
                         std::span<const double> y_des, std::span<const double> y_des_next,
                         std::span<double> u) noexcept {
  model_.predict_free(state_features, f_hat_);
  const Eigen::Index d_out = k_.rows();
  if (d_out == 1 && pinv_.rows() == 1) {  // the paper's single-input, single-output case
    const double ke = k_(0, 0) * (y[0] - y_des[0]);
    u[0] = increment_ ? pinv_(0, 0) * (y_des_next[0] - y[0] - f_hat_[0] + ke)
                      : pinv_(0, 0) * (y_des_next[0] - f_hat_[0] + ke);
    return;
  }
  for (Eigen::Index r = 0; r < d_out; ++r) {
    double ke = 0.0;
    for (Eigen::Index c = 0; c < d_out; ++c) {
      ke += k_(r, c) * (y[static_cast<std::size_t>(c)] - y_des[static_cast<std::size_t>(c)]);
    }
    const auto rr = static_cast<std::size_t>(r);
    residual_[rr] =
        increment_ ? y_des_next[rr] - y[rr] - f_hat_[rr] + ke : y_des_next[rr] - f_hat_[rr] + ke;
  }
  for (Eigen::Index k = 0; k < pinv_.rows(); ++k) {
    double acc = 0.0;
    for (Eigen::Index r = 0; r < d_out; ++r) {
      acc += pinv_(k, r) * residual_[static_cast<std::size_t>(r)];
    }
    u[static_cast<std::size_t>(k)] = acc;
  }
}

}  // namespace ngrc
