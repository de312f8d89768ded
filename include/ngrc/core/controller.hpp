// The feedback-linearising control law of Sarangapani (Sec. II B, Eq. 8):
//
//     u_i = W_u^{-1} [ Y_des,i+1 - F_hat(X_i) + K e_i ],     e_i = Y_i - Y_des,i.
//
// With a perfectly learned model and no noise the tracking error obeys
// e_{i+1} = K e_i (Eq. 10), so it decays iff the eigenvalues of K lie inside
// the unit circle.
//
// Increment models (model.hpp) predict dY_i = Y_{i+1} - Y_i, so Eq. 14 reads
//     Y_{i+1} = Y_i + F_hat(X_i) + W_u u_i.
// Asking for Y_{i+1} - Y_des,i+1 = K e_i as in Eq. 8 and solving for u_i:
//     W_u u_i = Y_des,i+1 - Y_i - F_hat(X_i) + K e_i,
//     u_i = W_u^+ [ Y_des,i+1 - Y_i - F_hat(X_i) + K e_i ],
// and e_{i+1} = K e_i holds exactly as before.
//
// W_u is d_out x d_u. When it is square the law solves W_u u = r; otherwise u
// is the least-squares (d_out > d_u) or minimum-norm (d_out < d_u) solution.
// Both are applied through the pseudo-inverse W_u^+ computed once, at set-up,
// from the SVD of W_u after checking that W_u is well conditioned: a W_u whose
// smallest singular value is below `min_singular_value` (absolute) or below
// `max_condition`^-1 relative to the largest is refused with InputError, so the
// loop never divides by (nearly) zero.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "ngrc/core/model.hpp"

namespace ngrc {

struct ControllerOptions {
  double min_singular_value = 1e-8;  ///< smallest usable singular value of W_u
  double max_condition = 1e10;       ///< largest usable condition number of W_u
};

/// The controller keeps its own copy of the model (a spec and a small weight
/// matrix), so `Controller c(model.perturbed(...), K)` is safe.
class Controller {
 public:
  /// `gain` is K, d_out x d_out (1 x 1 for a single output). Throws
  /// InputError for a K of the wrong shape or with non-finite entries, for an
  /// autonomous model (control_dim 0) and for a W_u too small or too
  /// ill-conditioned to act through.
  Controller(Model model, Eigen::MatrixXd gain, ControllerOptions options = {});

  /// Controller(model, gain, options) with this controller's options, in its
  /// own storage: a sweep resets one controller per trial without allocating
  /// when the model's shapes are the last one's. Throws as the constructor,
  /// and then leaves the controller as it was.
  void reset(const Model& model, const Eigen::MatrixXd& gain);

  [[nodiscard]] const Model& model() const { return model_; }
  [[nodiscard]] const Eigen::MatrixXd& gain() const { return k_; }
  [[nodiscard]] const Eigen::MatrixXd& control_pseudo_inverse() const { return pinv_; }
  [[nodiscard]] double control_condition_number() const { return condition_; }

  /// Eq. 8 (or its increment form). `state_features` is O_X,i, `y` is Y_i,
  /// `y_des` is Y_des,i and `y_des_next` is Y_des,i+1; writes u_i. No
  /// allocation.
  void compute(std::span<const double> state_features, std::span<const double> y,
               std::span<const double> y_des, std::span<const double> y_des_next,
               std::span<double> u) noexcept;

 private:
  // Throws InputError for a model without controls or a K that is not
  // d_out x d_out and finite.
  static void check_gain(const Model& model, const Eigen::MatrixXd& gain);
  // W_u^+ into pinv_ and kappa(W_u) into condition_, or InputError for a W_u
  // too small or too ill-conditioned to act through (then neither changes).
  void invert_control_weights(const Model& model);
  // increment_ and the d_out scratch of compute() from model_.
  void take_model_form();

  Model model_;
  ControllerOptions options_;
  Eigen::MatrixXd k_;     // d_out x d_out
  Eigen::MatrixXd pinv_;  // d_u x d_out
  double condition_ = 1.0;
  bool increment_ = false;        // the model predicts dY: subtract Y_i
  std::vector<double> f_hat_;     // scratch, d_out
  std::vector<double> residual_;  // scratch, d_out
};

}  // namespace ngrc
