// The controller as one object for a real-time loop: it owns the delay line,
// the features, the control law (Eq. 8) with its gain, the desired trajectory
// and the actuator limits, so that a measurement goes in and u comes out:
//
//     ngrc::OnlineController controller(model, K, target, limits);
//     for (;;) {
//       read(measurement);                       // X_i: the model's state
//       auto u = controller.step(measurement);   // u_i, Eq. 8, saturated
//       write(u);
//     }
//
// At step i the measurement X_i is pushed into the delay line, O_X,i is built
// (features.hpp), Y_i is read off the outputs, and
//     u_i = W_u^+ [ Y_des,i+1 - F_hat(X_i) + K e_i ]      (controller.hpp)
// is computed with Y_des,i and Y_des,i+1 = points i and i+1 (mod the period)
// of the target, then clamped into the actuator limits (actuator_limits.hpp).
//
// The delay line (k > 1 taps) starts empty. The first measurement it receives,
// by step() or observe(), fills it: the plant is taken to have rested there
// (closed_loop.hpp, HistoryInit::hold). observe() pushes a measurement without
// computing u, for a warm-up in which u is applied by someone else.
//
// The measurement has the model's state dimension, in the order of its
// state names (spec().state_names), and must be finite: the caller checks
// that (ngrc serve does). step(), observe() and reset() never allocate.
//
// A single-delay quadratic model with one output and one control (the
// paper's shape) runs on a fixed-size kernel (small_control_kernel.hpp) that
// gives the general path's u bit for bit.
//
// The simulated closed loop (closed_loop.hpp, ControlLoop) runs on this class,
// so simulation and hardware share one code path.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <vector>

#include "ngrc/core/actuator_limits.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/small_control_kernel.hpp"

namespace ngrc {

class OnlineController {
 public:
  /// Throws InputError if the target's dimension is not the model's output
  /// dimension or the limits do not fit the model's controls (see
  /// ActuatorLimits::validate); the controller checks the gain and W_u.
  OnlineController(Controller controller, DesiredTrajectory target, ActuatorLimits limits = {});
  /// Controller(model, gain), then as above.
  OnlineController(const Model& model, Eigen::MatrixXd gain, DesiredTrajectory target,
                   ActuatorLimits limits = {});

  /// u_i for the measurement X_i (state_dim() values): pushes X_i, builds the
  /// features, applies Eq. 8 with the target's points i and i+1, saturates,
  /// and advances the target. The span is valid until the next call.
  std::span<const double> step(std::span<const double> measurement) noexcept {
    const int next_row = target_row_ + 1 == target_.period() ? 0 : target_row_ + 1;
    if (kernel_ && !limited_) {
      // compute() without limits to apply, inline.
      kernel_control(measurement.data(), target_.row(target_row_)[0], target_.row(next_row)[0]);
      ++steps_;
    } else {
      compute(measurement, target_.row(target_row_), target_.row(next_row));
    }
    target_row_ = next_row;  // i mod period, kept incrementally (no division per step)
    return u_;
  }

  /// As step(measurement), with Y_des,i and Y_des,i+1 given by the caller
  /// (output_dim() values each) instead of taken from the target; the target
  /// does not advance. Writes u_i (control_dim() values) to `u`.
  void step(std::span<const double> measurement, std::span<const double> y_des,
            std::span<const double> y_des_next, std::span<double> u) noexcept;

  /// Pushes X_i into the delay line without computing u (the first one fills
  /// it). The target does not advance.
  void observe(std::span<const double> measurement) noexcept;

  /// Empties the delay line, rewinds the target to its point 0, forgets the
  /// last u and zeroes the counters.
  void reset() noexcept;

  [[nodiscard]] int state_dim() const { return controller_.model().spec().state_dim; }
  [[nodiscard]] int control_dim() const { return controller_.model().spec().control_dim; }
  [[nodiscard]] int output_dim() const { return controller_.model().spec().output_dim(); }

  /// The number of u computed since construction or reset().
  [[nodiscard]] long steps() const { return steps_; }
  /// How many of them were changed by the actuator limits.
  [[nodiscard]] long saturated_steps() const { return saturated_; }
  /// Whether the last u was changed by the limits.
  [[nodiscard]] bool last_saturated() const { return last_saturated_; }
  /// The last u (zeros before the first step).
  [[nodiscard]] std::span<const double> last_control() const { return u_; }
  /// The target point that the next step() uses as Y_des,i.
  [[nodiscard]] int target_index() const { return target_row_; }

  [[nodiscard]] const Controller& controller() const { return controller_; }
  [[nodiscard]] const Model& model() const { return controller_.model(); }
  [[nodiscard]] const DesiredTrajectory& target() const { return target_; }
  /// The limits as given (not expanded).
  [[nodiscard]] const ActuatorLimits& limits() const { return limits_; }

 private:
  void compute(std::span<const double> measurement, std::span<const double> y_des,
               std::span<const double> y_des_next) noexcept;
  // u on the fixed-size path (kernel_ set): one tap, so the delay line is
  // the measurement itself.
  void kernel_control(const double* measurement, double y_des, double y_des_next) noexcept {
    primed_ = true;
    u_[0] = kernel_->control(measurement, y_des, y_des_next);
  }

  Controller controller_;
  DesiredTrajectory target_;
  ActuatorLimits limits_;    // as given
  ActuatorLimits expanded_;  // one entry per control
  bool limited_ = false;     // limits_.active()
  FeatureBuilder builder_;
  ObservationHistory history_;
  // The fixed-size path for small specs (small_control_kernel.hpp), bit for
  // bit the general one; empty for every other spec.
  std::optional<SmallControlKernel> kernel_;
  bool primed_ = false;  // the delay line holds at least one measurement
  long steps_ = 0;
  long saturated_ = 0;
  bool last_saturated_ = false;
  int target_row_ = 0;
  std::vector<int> outputs_;
  std::vector<double> lin_, o_x_, y_, u_, previous_u_;
};

}  // namespace ngrc
