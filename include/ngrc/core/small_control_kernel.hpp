// The fixed-size path of one control step for small specs (issue 9): the
// features, F_hat and Eq. 8 of a single-delay model with quadratic monomials,
// one output and one control, with every loop bound known at compile time.
//
// For a measurement X_i (the plant state) it computes, like the general path
// of OnlineController (ObservationHistory -> FeatureBuilder::state_features ->
// Model::predict_free -> Controller::compute),
//     O_X,i = c (+) X_obs (+) [x_a x_b for a <= b],          (Eqs. 11-13)
//     F_hat = W_X O_X,i,
//     u_i   = W_u^+ [ Y_des,i+1 - F_hat + K (Y_i - Y_des,i) ] (Eq. 8)
// (increment models: Y_des,i+1 - Y_i - F_hat + K e_i), with the same
// operations in the same order: the dot product runs two accumulators over
// the even and odd features as Model::predict_free does, the monomials come
// in FeatureBuilder's order. So u is bit for bit the general path's; the
// compiler only drops the loops, the index tables and the calls.
//
// Supported: taps = 1, orders = {2}, no user terms, 1 to kMaxObserved
// observed components, one output, one control, with or without the
// constant, direct or increment. make() returns nothing for any other spec.
#pragma once

#include <array>
#include <optional>

#include "ngrc/core/controller.hpp"

namespace ngrc {

class SmallControlKernel {
 public:
  static constexpr int kMaxObserved = 4;
  /// c + 4 linear + 10 quadratic features.
  static constexpr int kMaxStateFeatures = 1 + kMaxObserved + kMaxObserved * (kMaxObserved + 1) / 2;

  /// The kernel of `controller`, or nothing if its spec is not supported.
  [[nodiscard]] static std::optional<SmallControlKernel> make(const Controller& controller);

  /// u_i for the measurement X_i (the model's state_dim values) and the
  /// target's points Y_des,i and Y_des,i+1.
  [[nodiscard]] double control(const double* measurement, double y_des,
                               double y_des_next) const noexcept {
    return run_(*this, measurement, y_des, y_des_next);
  }

 private:
  using Kernel = double (*)(const SmallControlKernel&, const double*, double, double) noexcept;
  template <int NObs, bool Constant, bool Increment>
  static double run(const SmallControlKernel& k, const double* x, double y_des,
                    double y_des_next) noexcept;
  template <int NObs>
  static Kernel pick(bool constant, bool increment) noexcept;

  Kernel run_ = nullptr;
  std::array<int, kMaxObserved> observed_{};
  std::array<double, kMaxStateFeatures> w_{};  // the row of W_X
  int output_ = 0;
  double constant_ = 1.0;
  double gain_ = 0.0;  // K
  double pinv_ = 0.0;  // W_u^+
};

}  // namespace ngrc
