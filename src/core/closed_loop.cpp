#include "ngrc/core/closed_loop.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "ngrc/core/error.hpp"

namespace ngrc {

void ControlMetrics::validate() const {
  if (rmse_begin < 0 || rmse_begin > kMaxRecordedSteps) {
    throw InputError(
        fmt::format("rmse_begin must be in 0..{}, got {}", kMaxRecordedSteps, rmse_begin));
  }
  if (rmse_end < rmse_begin || rmse_end > kMaxRecordedSteps) {
    throw InputError(fmt::format("rmse_end must be in rmse_begin ({})..{}, got {}", rmse_begin,
                                 kMaxRecordedSteps, rmse_end));
  }
  if (!std::isfinite(settle_threshold) || !(settle_threshold > 0.0)) {
    throw InputError(
        fmt::format("settle_threshold must be finite and > 0, got {}", settle_threshold));
  }
  if (!std::isfinite(failure_threshold) || !(failure_threshold > 0.0)) {
    throw InputError(
        fmt::format("failure_threshold must be finite and > 0, got {}", failure_threshold));
  }
  if (!std::isfinite(failure_band) || failure_band < 0.0) {
    throw InputError(fmt::format("failure_band must be finite and >= 0, got {}", failure_band));
  }
}

void ClosedLoopOptions::validate(const Plant& plant) const {
  if (steps < 0 || steps > kMaxRecordedSteps) {
    throw InputError(
        fmt::format("steps must be in 0..{} (a recorded run keeps every state), got {}",
                    kMaxRecordedSteps, steps));
  }
  if (!process_noise.empty() && static_cast<int>(process_noise.size()) != plant.state_dim()) {
    throw InputError(fmt::format("noise needs {} values (one per state component), got {}",
                                 plant.state_dim(), process_noise.size()));
  }
  for (double s : process_noise) {
    if (!std::isfinite(s) || s < 0.0)
      throw InputError(fmt::format("noise sigma must be finite and >= 0, got {}", s));
  }
  if (!(divergence_bound > 0.0)) {
    throw InputError(fmt::format("divergence bound must be > 0, got {}", divergence_bound));
  }
  limits.validate(plant.control_dim());
}

std::optional<int> ClosedLoopResult::first_below(double threshold) const {
  for (std::size_t i = 1; i < relative_error.size(); ++i) {
    if (relative_error[i] < threshold) return static_cast<int>(i);
  }
  return std::nullopt;
}

std::optional<double> ClosedLoopResult::rmse(int begin, int end) const {
  if (begin < 0 || end < begin || end >= outputs.rows()) return std::nullopt;
  // One accumulator, iteration-major then output component: a fixed
  // summation order (the noise sweep's published RMSEs were summed so),
  // where a vectorised squaredNorm() would reorder the sum.
  double sum = 0.0;
  for (int i = begin; i <= end; ++i) {
    for (Eigen::Index q = 0; q < outputs.cols(); ++q) {
      const double e = outputs(i, q) - desired(i, q);
      sum += e * e;
    }
  }
  const double count = static_cast<double>(end - begin + 1) * static_cast<double>(outputs.cols());
  return std::sqrt(sum / count);
}

namespace {

// The checks of ControlLoop that come before its controller is built, so that
// errors are reported in the order options, model, controller, target.
std::unique_ptr<Plant> checked_clone(const Plant& plant, const Model& model,
                                     const Controller& controller,
                                     const ClosedLoopOptions& options) {
  options.validate(plant);
  model.check_compatible(plant);
  if (!(controller.model().spec() == model.spec())) {
    throw InputError("the controller was built for a model with other features");
  }
  return plant.clone();
}

}  // namespace

ControlLoop::ControlLoop(const Plant& plant, const Model& model, const Controller& controller,
                         const DesiredTrajectory& target, std::span<const double> x0,
                         const ClosedLoopOptions& options)
    : plant_(checked_clone(plant, model, controller, options)),
      controller_(controller, target, options.limits),
      sigma_(options.process_noise),
      bound_(std::min(options.divergence_bound, std::numeric_limits<double>::max())),
      rng_(options.seed),
      seed_(options.seed),
      warmup_steps_(options.history == HistoryInit::warmup ? model.spec().history_length() - 1
                                                           : 0) {
  x_.resize(static_cast<std::size_t>(plant.state_dim()));
  next_.resize(x_.size());
  check_start_state(x0);
  start(x0);
}

void ControlLoop::check_start_state(std::span<const double> x0) const {
  if (x0.size() != x_.size()) {
    throw InputError(
        fmt::format("the start state has {} value(s), plant '{}' has state dimension {}", x0.size(),
                    plant_->name(), x_.size()));
  }
}

void ControlLoop::start(std::span<const double> x0) {
  std::copy(x0.begin(), x0.end(), x_.begin());
  // History warmup: (k-1)s uncontrolled steps (u = 0: the controller's last
  // u before its first step); the controller sees every state but the last,
  // which its first step() pushes as X_0.
  for (int j = 0; j < warmup_steps_; ++j) {
    controller_.observe(x_);
    advance(*plant_, x_, controller_.last_control(), sigma_, rng_, next_);
    x_.swap(next_);
  }
}

void ControlLoop::reset(std::span<const double> x0) {
  check_start_state(x0);  // before anything changes
  controller_.reset();
  rng_ = Rng(seed_);
  i_ = 0;
  diverged_ = false;
  start(x0);
}

bool ControlLoop::step() noexcept {
  if (diverged_) return false;
  const std::span<const double> u = controller_.step(x_);
  if (sigma_.empty()) {
    plant_->step(x_, u, next_);
  } else {
    advance(*plant_, x_, u, sigma_, rng_, next_);
  }
  for (double v : next_) {
    // bound_ is finite, so this fails for NaN and +-inf too.
    if (!(std::abs(v) <= bound_)) {
      diverged_ = true;
      return false;
    }
  }
  x_.swap(next_);
  ++i_;
  return true;
}

ControlLoop::ControlLoop(const ControlLoop& other)
    : plant_(other.plant_->clone()),
      controller_(other.controller_),
      sigma_(other.sigma_),
      bound_(other.bound_),
      rng_(other.rng_),
      seed_(other.seed_),
      warmup_steps_(other.warmup_steps_),
      i_(other.i_),
      diverged_(other.diverged_),
      x_(other.x_),
      next_(other.next_) {}

ControlLoop& ControlLoop::operator=(const ControlLoop& other) {
  if (this != &other) {
    ControlLoop copy(other);
    *this = std::move(copy);
  }
  return *this;
}

ClosedLoopResult run_closed_loop(const Plant& plant, const Model& model,
                                 const Controller& controller, const DesiredTrajectory& target,
                                 std::span<const double> x0, const ClosedLoopOptions& options) {
  ControlLoop loop(plant, model, controller, target, x0, options);
  const int ds = plant.state_dim();
  const int du = plant.control_dim();
  const int d_out = model.spec().output_dim();
  const auto& outputs = model.spec().outputs;
  ClosedLoopResult result;
  Eigen::MatrixXd states(options.steps + 1, ds);
  Eigen::MatrixXd controls(options.steps, du);
  auto record_state = [&](int i) {
    const auto x = loop.state();
    for (int k = 0; k < ds; ++k) states(i, k) = x[static_cast<std::size_t>(k)];
  };
  record_state(0);
  int last = 0;
  for (int i = 0; i < options.steps; ++i) {
    if (!loop.step()) {
      result.status = RunStatus::diverged;
      result.diverged_at = i + 1;
      break;
    }
    const auto u = loop.last_control();
    for (int k = 0; k < du; ++k) controls(i, k) = u[static_cast<std::size_t>(k)];
    if (loop.last_saturated()) ++result.saturated_steps;
    record_state(i + 1);
    last = i + 1;
  }
  result.states = states.topRows(last + 1);
  result.controls = controls.topRows(last);
  result.desired.resize(last + 1, d_out);
  result.outputs.resize(last + 1, d_out);
  result.relative_error.resize(static_cast<std::size_t>(last + 1));
  for (int i = 0; i <= last; ++i) {
    const auto des = target.at(i);
    // Both norms are scaled by the largest magnitude involved, so that a
    // target beyond 1e154 does not overflow the squares to inf (and the ratio
    // to NaN).
    double scale = 0.0;
    for (int q = 0; q < d_out; ++q) {
      const double y = result.states(i, outputs[static_cast<std::size_t>(q)]);
      result.outputs(i, q) = y;
      result.desired(i, q) = des[static_cast<std::size_t>(q)];
      scale = std::max({scale, std::abs(y - des[static_cast<std::size_t>(q)]),
                        std::abs(des[static_cast<std::size_t>(q)])});
    }
    double err2 = 0.0;
    double ref2 = 0.0;
    for (int q = 0; q < d_out && scale > 0.0; ++q) {
      const double e = (result.outputs(i, q) - result.desired(i, q)) / scale;
      const double d = result.desired(i, q) / scale;
      err2 += e * e;
      ref2 += d * d;
    }
    result.relative_error[static_cast<std::size_t>(i)] =
        ref2 > 0.0 ? std::sqrt(err2 / ref2) : scale * std::sqrt(err2);
  }
  return result;
}

}  // namespace ngrc
