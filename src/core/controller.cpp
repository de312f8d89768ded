#include "ngrc/core/controller.hpp"

#include <fmt/format.h>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <sstream>

#include "ngrc/core/error.hpp"

namespace ngrc {

Controller::Controller(Model model, Eigen::MatrixXd gain, ControllerOptions options)
    : model_(std::move(model)), options_(options), k_(std::move(gain)) {
  check_gain(model_, k_);
  invert_control_weights(model_);
  take_model_form();
}

void Controller::reset(const Model& model, const Eigen::MatrixXd& gain) {
  check_gain(model, gain);
  invert_control_weights(model);
  // Nothing below throws but for memory: copies into storage of the same
  // shapes reuse it.
  model_ = model;
  k_ = gain;
  take_model_form();
}

void Controller::take_model_form() {
  increment_ = model_.spec().increment;
  const auto d_out = static_cast<std::size_t>(model_.spec().output_dim());
  f_hat_.assign(d_out, 0.0);
  residual_.assign(d_out, 0.0);
}

void Controller::check_gain(const Model& model, const Eigen::MatrixXd& gain) {
  const int d_out = model.spec().output_dim();
  if (model.spec().control_dim == 0) {
    throw InputError(
        "the model has no control inputs (control_dim 0): it forecasts, it cannot control; "
        "train it with the plant's controls");
  }
  if (gain.rows() != d_out || gain.cols() != d_out) {
    throw InputError(fmt::format("gain K must be {0} x {0} for {0} output(s), got {1} x {2}", d_out,
                                 gain.rows(), gain.cols()));
  }
  if (!gain.allFinite()) throw InputError("gain K must be finite");
}

void Controller::invert_control_weights(const Model& model) {
  // One input and one output (the paper's case, made once per trial of a
  // sweep): the singular value is |w| and W_u^+ = 1/w, bit for bit what the
  // SVD gives (it scales by |w|, and U, V are +-1).
  const bool scalar = model.spec().control_dim == 1 && model.spec().output_dim() == 1;
  const Eigen::MatrixXd wu = scalar ? Eigen::MatrixXd() : model.control_weights();
  const double w = scalar ? model.weights()(0, 0) : 0.0;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd;
  if (!scalar) svd.compute(wu, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const double smax = scalar ? std::abs(w) : svd.singularValues()(0);
  const double smin = scalar ? smax : svd.singularValues()(svd.singularValues().size() - 1);
  const double condition = smin > 0.0 ? smax / smin : std::numeric_limits<double>::infinity();
  if (!(smin >= options_.min_singular_value) || !(condition <= options_.max_condition)) {
    std::ostringstream text;
    text << model.control_weights().format(
        Eigen::IOFormat(Eigen::FullPrecision, Eigen::DontAlignCols, ", ", "; ", "", "", "[", "]"));
    throw InputError(fmt::format(
        "the learned control weights W_u = {} are too small to act through (smallest singular "
        "value {:.3g}, condition number {:.3g}; need >= {:.3g} and <= {:.3g})",
        text.str(), smin, condition, options_.min_singular_value, options_.max_condition));
  }
  condition_ = condition;
  // W_u^+ = V S^{-1} U^T, safe now that S is bounded away from zero.
  if (scalar) {
    pinv_.resize(1, 1);
    pinv_(0, 0) = 1.0 / w;
  } else {
    const Eigen::VectorXd& s = svd.singularValues();
    const Eigen::Index r = s.size();
    pinv_ = svd.matrixV().leftCols(r) * s.cwiseInverse().asDiagonal() *
            svd.matrixU().leftCols(r).transpose();
  }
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
