#include "ngrc/core/online_controller.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <utility>

#include "ngrc/core/error.hpp"

namespace ngrc {

OnlineController::OnlineController(Controller controller, DesiredTrajectory target,
                                   ActuatorLimits limits)
    : controller_(std::move(controller)),
      target_(std::move(target)),
      limits_(std::move(limits)),
      builder_(controller_.model().spec()),
      history_(controller_.model().spec()),
      outputs_(controller_.model().spec().outputs) {
  const FeatureSpec& spec = controller_.model().spec();
  if (target_.output_dim() != spec.output_dim()) {
    throw InputError(
        fmt::format("the target has {} component(s) per point, the model has {} output(s)",
                    target_.output_dim(), spec.output_dim()));
  }
  expanded_ = limits_.expanded(spec.control_dim);  // validates
  limited_ = limits_.active();
  lin_.assign(static_cast<std::size_t>(spec.linear_dim()), 0.0);
  o_x_.assign(static_cast<std::size_t>(spec.state_feature_dim()), 0.0);
  y_.assign(outputs_.size(), 0.0);
  u_.assign(static_cast<std::size_t>(spec.control_dim), 0.0);
  previous_u_.assign(u_.size(), 0.0);
  kernel_ = SmallControlKernel::make(controller_);
}

OnlineController::OnlineController(const Model& model, Eigen::MatrixXd gain,
                                   DesiredTrajectory target, ActuatorLimits limits)
    : OnlineController(Controller(model, std::move(gain)), std::move(target), std::move(limits)) {}

void OnlineController::observe(std::span<const double> measurement) noexcept {
  if (primed_) {
    history_.push(measurement);
  } else {
    history_.fill(measurement);  // hold: the plant has rested at X_0
    primed_ = true;
  }
}

void OnlineController::compute(std::span<const double> measurement, std::span<const double> y_des,
                               std::span<const double> y_des_next) noexcept {
  if (kernel_) {
    kernel_control(measurement.data(), y_des[0], y_des_next[0]);
  } else {
    observe(measurement);
    history_.linear(lin_);
    builder_.state_features(lin_, o_x_);
    for (std::size_t q = 0; q < outputs_.size(); ++q) {
      y_[q] = measurement[static_cast<std::size_t>(outputs_[q])];
    }
    controller_.compute(o_x_, y_, y_des, y_des_next, u_);
  }
  if (limited_) {
    // The rate limit needs u_{i-1}: none at the first step.
    const std::span<const double> previous =
        steps_ == 0 ? std::span<const double>() : std::span<const double>(previous_u_);
    last_saturated_ = saturate(expanded_, previous, u_);
    if (last_saturated_) ++saturated_;
    std::copy(u_.begin(), u_.end(), previous_u_.begin());
  }
  ++steps_;
}

void OnlineController::step(std::span<const double> measurement, std::span<const double> y_des,
                            std::span<const double> y_des_next, std::span<double> u) noexcept {
  compute(measurement, y_des, y_des_next);
  std::copy(u_.begin(), u_.end(), u.begin());
}

void OnlineController::reset() noexcept {
  primed_ = false;
  steps_ = 0;
  saturated_ = 0;
  last_saturated_ = false;
  target_row_ = 0;
  std::fill(u_.begin(), u_.end(), 0.0);
  std::fill(previous_u_.begin(), previous_u_.end(), 0.0);
}

}  // namespace ngrc
