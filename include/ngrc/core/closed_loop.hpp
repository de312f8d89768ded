// One closed-loop control run: the plant driven by the controller of Eq. 8
// with the model's features, toward a desired trajectory, with optional
// process noise d_i (Eq. 5).
//
// At iteration i the loop measures X_i and hands it to an OnlineController
// (online_controller.hpp), which pushes it into the delay line, builds O_X,i,
// computes u_i (Eq. 8) with Y_des,i and Y_des,i+1 and clamps u_i into the
// actuator limits (actuator_limits.hpp); then the loop steps the plant:
// X_{i+1} = F(X_i, u_i) + d_i. The controller is the one a real-time loop
// uses, so simulation and hardware share one code path.
//
// Delay history (k > 1 taps): before iteration 0 the plant's past is unknown.
//  - HistoryInit::hold (default): the delay line is filled with X_0, as if
//    the plant had rested at X_0. This is exact when X_0 is a fixed point
//    (the paper's P_U1 start); otherwise only O_X,0 is off and e_1 may differ
//    from K e_0, while every later step is exact.
//  - HistoryInit::warmup: the plant first runs (k-1)s uncontrolled steps
//    (u = 0) from the given start to fill the line; iteration 0 is the state
//    reached. The controller observe()s the start and every warm-up state
//    before it, and its first step() pushes the state reached.
//
// Divergence: a run whose state becomes non-finite or exceeds
// `divergence_bound` in any component ends with status diverged, and the
// iteration at which that happened; nothing non-finite is recorded.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "ngrc/core/actuator_limits.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/fields.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/online_controller.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/random.hpp"

namespace ngrc {

enum class HistoryInit { hold, warmup };
template <>
struct EnumNames<HistoryInit> {
  static constexpr std::array<std::pair<HistoryInit, std::string_view>, 2> list{
      {{HistoryInit::hold, "hold"}, {HistoryInit::warmup, "warmup"}}};
};

enum class RunStatus { ok, diverged };
template <>
struct EnumNames<RunStatus> {
  static constexpr std::array<std::pair<RunStatus, std::string_view>, 2> list{
      {{RunStatus::ok, "ok"}, {RunStatus::diverged, "diverged"}}};
};
/// enum_name(status), for callers that print a status.
[[nodiscard]] inline std::string_view to_string(RunStatus status) {
  return enum_name(status);
}
[[nodiscard]] inline std::string_view to_string(HistoryInit init) {
  return enum_name(init);
}

/// The longest run ClosedLoopOptions accepts: run_closed_loop records every
/// state, u and Y_des (about 0.5 GB for a 2-state plant at this length).
inline constexpr int kMaxRecordedSteps = 10'000'000;

/// How a control run is scored, defined once for the CLI, the experiments and
/// the paper's report:
///  - RMSE: sqrt(mean |Y_i - Y_des,i|^2) over iterations rmse_begin..rmse_end
///    (inclusive) and all output components;
///  - settling: the first iteration i >= 1 whose relative error
///    |Y_i - Y_des,i| / |Y_des,i| is below settle_threshold (the paper's 1 %);
///  - failure: an RMSE that is not finite or exceeds failure_threshold (a run
///    that diverged has no RMSE and fails too); failure rates count the runs
///    with |K| <= failure_band.
struct ControlMetrics {
  int rmse_begin = 50;             ///< first iteration of the RMSE window
  int rmse_end = 150;              ///< last iteration of the RMSE window (inclusive)
  double settle_threshold = 0.01;  ///< relative error counted as settled below this
  double failure_threshold = 1e3;  ///< an RMSE above this (or non-finite) is a failed run
  double failure_band = 0.9;       ///< failure rates count runs with |K| <= this
  template <class V>
  void visit_fields(V& v) {
    v("rmse_begin", rmse_begin, Limits{0, kMaxRecordedSteps}, "first iteration of the RMSE window");
    v("rmse_end", rmse_end, Limits{0, kMaxRecordedSteps},
      "last iteration of the RMSE window (inclusive)");
    v("settle_threshold", settle_threshold, kPositive,
      "relative error below which a run has settled");
    v("failure_threshold", failure_threshold, kPositive,
      "an RMSE above this (or non-finite) is a failed run");
    v("failure_band", failure_band, kNonNegative, "failure rates count runs with |K| <= this");
  }
  /// Throws InputError naming the field (rmse_end < rmse_begin, a window
  /// outside 0..kMaxRecordedSteps, a threshold that is not finite and > 0).
  void validate() const;
};

/// The failure rule of Sec. VI C, the one definition: a value (a run's
/// RMSE, a trial's metric) fails when it is not finite or above `threshold`.
[[nodiscard]] inline bool is_failure(double value, double threshold) noexcept {
  return !std::isfinite(value) || value > threshold;
}

/// True for a failed run: is_failure(rmse, metrics.failure_threshold).
[[nodiscard]] inline bool is_failed_run(double rmse, const ControlMetrics& metrics) noexcept {
  return is_failure(rmse, metrics.failure_threshold);
}

struct ClosedLoopOptions {
  int steps = 150;                    ///< N: iterations 0..N are recorded
  std::vector<double> process_noise;  ///< sigma_d per state component (empty: none)
  double divergence_bound = 1e3;      ///< |X_k| beyond this counts as diverged
  HistoryInit history = HistoryInit::hold;
  std::uint64_t seed = 1;  ///< seeds the process noise
  /// Actuator limits applied to every u_i (empty: none).
  ActuatorLimits limits;
  /// Throws InputError naming the field; `plant` checks process_noise's size
  /// and the limits' (ActuatorLimits::validate with plant.control_dim()).
  void validate(const Plant& plant) const;
};

struct ClosedLoopResult {
  RunStatus status = RunStatus::ok;
  std::optional<int> diverged_at;      ///< the iteration whose state diverged
  Eigen::MatrixXd states;              ///< one row per recorded iteration 0..last
  Eigen::MatrixXd controls;            ///< u_i for i = 0..last-1
  Eigen::MatrixXd desired;             ///< Y_des,i for each recorded iteration
  Eigen::MatrixXd outputs;             ///< Y_i for each recorded iteration
  std::vector<double> relative_error;  ///< |Y_i - Y_des,i| / |Y_des,i| (absolute if Y_des,i = 0)
  /// How many of the recorded u_i the actuator limits changed (0 without
  /// limits).
  long saturated_steps = 0;

  /// The first iteration i >= 1 whose relative error is below `threshold`.
  [[nodiscard]] std::optional<int> first_below(double threshold) const;
  /// sqrt(mean |Y_i - Y_des,i|^2) over iterations begin..end inclusive (per
  /// output component), if the run recorded all of them.
  [[nodiscard]] std::optional<double> rmse(int begin, int end) const;
  /// The RMSE over the metrics' window (see ControlMetrics).
  [[nodiscard]] std::optional<double> rmse(const ControlMetrics& metrics) const {
    return rmse(metrics.rmse_begin, metrics.rmse_end);
  }
  /// first_below(metrics.settle_threshold).
  [[nodiscard]] std::optional<int> settled_at(const ControlMetrics& metrics) const {
    return first_below(metrics.settle_threshold);
  }
};

/// The closed loop as a stepper with preallocated workspace: step() runs the
/// OnlineController on the state (features, F_hat, the control law, the
/// limits) and steps the plant, without allocation.
///
/// The loop owns what it uses: a clone of the plant and an OnlineController
/// holding copies of the controller (with its own copy of the model), of the
/// desired trajectory and of the limits, so that temporaries passed to the
/// constructor cannot dangle.
class ControlLoop {
 public:
  /// Throws InputError if the options are invalid (limits included), the
  /// model does not fit the plant, the target's dimension is not the model's
  /// output dimension, or x0 has the wrong size.
  /// `model` must be the controller's (it is checked against the plant).
  ControlLoop(const Plant& plant, const Model& model, const Controller& controller,
              const DesiredTrajectory& target, std::span<const double> x0,
              const ClosedLoopOptions& options);
  ControlLoop(const ControlLoop& other);
  ControlLoop& operator=(const ControlLoop& other);
  ControlLoop(ControlLoop&&) noexcept = default;
  ControlLoop& operator=(ControlLoop&&) noexcept = default;
  ~ControlLoop() = default;

  /// Advances one iteration; returns false (and stays put) once diverged.
  bool step() noexcept;

  /// Starts again from x0 as a loop newly built with the same arguments
  /// would: iteration 0, the controller reset, the noise stream at its seed,
  /// the history warmup (if any) run again. Does not allocate. Throws
  /// InputError if x0 has the wrong size (the loop is then unchanged).
  void reset(std::span<const double> x0);

  [[nodiscard]] long iteration() const { return i_; }
  [[nodiscard]] std::span<const double> state() const { return x_; }
  /// u_i of the last step (zeros before the first), saturated.
  [[nodiscard]] std::span<const double> last_control() const { return controller_.last_control(); }
  /// Whether the limits changed the last u.
  [[nodiscard]] bool last_saturated() const { return controller_.last_saturated(); }
  [[nodiscard]] bool diverged() const { return diverged_; }
  /// The controller in the loop (its counters: steps(), saturated_steps()).
  [[nodiscard]] const OnlineController& controller() const { return controller_; }

 private:
  std::unique_ptr<Plant> plant_;
  OnlineController controller_;
  std::vector<double> sigma_;
  double bound_;  // min(divergence_bound, DBL_MAX)
  Rng rng_;
  std::uint64_t seed_;
  int warmup_steps_;  // (k - 1) s for HistoryInit::warmup, else 0
  long i_ = 0;
  bool diverged_ = false;
  std::vector<double> x_, next_;

  // InputError unless x0 has state_dim() values.
  void check_start_state(std::span<const double> x0) const;
  // Sets x_ to x0 (checked) and runs the warmup.
  void start(std::span<const double> x0);
};

/// Runs `options.steps` iterations from x0 and records everything.
[[nodiscard]] ClosedLoopResult run_closed_loop(const Plant& plant, const Model& model,
                                               const Controller& controller,
                                               const DesiredTrajectory& target,
                                               std::span<const double> x0,
                                               const ClosedLoopOptions& options);

}  // namespace ngrc
