// Many independent closed-loop runs of one FeatureSpec, stepped together in
// structure-of-arrays layout so that the compiler vectorises across them: the
// cells and trials of a gain x noise sweep.
//
// Each trajectory keeps its own model weights, gain K, W_u^+ (taken from its
// Controller), desired trajectory, start state, process noise sigma_d and
// noise stream (an Rng seeded with its own seed). Every arithmetic operation
// of a trajectory is the one ControlLoop (closed_loop.hpp) performs, in the
// same order, lane by lane, so each trajectory's summary is bit-identical to
// running it alone through run_closed_loop with
//     options.steps, options.process_noise = sigma_d, options.seed = seed,
//     options.divergence_bound, HistoryInit::hold, no actuator limits,
// and scoring the result with ControlMetrics; and it does not depend on the
// block size, nor on which other trajectories share the batch.
//
// The run is in blocks of `block` trajectories (all steps of one block, then
// the next), so that a block's state stays in the cache; blocks are
// independent, so a caller may run them on several threads (run_lanes).
// Slots can be made first and filled concurrently (resize, set), e.g. by the
// trials of a Monte-Carlo run that train the models. Per trajectory only
// what ControlMetrics needs is kept: the RMSE over the window, the settling
// iteration and the divergence iteration; nothing is recorded.
//
// Supported: any FeatureSpec (taps with the hold start, monomials of any
// order, user terms, increment models), any number of outputs and controls.
// The Henon map with one control has an SoA plant step; other plants are
// stepped one trajectory at a time through Plant::step. Not (yet): actuator
// limits and HistoryInit::warmup (the constructor refuses them).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/plant.hpp"

namespace ngrc {

/// What run_closed_loop and ControlMetrics give for one trajectory.
struct BatchRunSummary {
  RunStatus status = RunStatus::ok;
  std::optional<int> diverged_at;  ///< as ClosedLoopResult::diverged_at
  std::optional<double> rmse;      ///< ClosedLoopResult::rmse(metrics)
  std::optional<int> settled_at;   ///< ClosedLoopResult::settled_at(metrics)
};

class BatchClosedLoop {
 public:
  /// `options` gives steps, divergence_bound and history for every
  /// trajectory (its process_noise and seed are ignored: each trajectory has
  /// its own). Throws InputError for invalid options or metrics, for actuator
  /// limits or HistoryInit::warmup, or a spec that does not fit the plant.
  BatchClosedLoop(const Plant& plant, const FeatureSpec& spec, const ClosedLoopOptions& options,
                  const ControlMetrics& metrics);
  ~BatchClosedLoop();
  BatchClosedLoop(BatchClosedLoop&&) noexcept;
  BatchClosedLoop& operator=(BatchClosedLoop&&) noexcept;

  /// Registers a desired trajectory (output_dim() values per point); returns
  /// its id for add().
  int add_target(const DesiredTrajectory& target);

  /// Adds a trajectory; returns its index. `controller` must be built for a
  /// model of this spec; `x0` has state_dim values; `process_noise` is empty
  /// (none) or one sigma_d >= 0 per state component. Throws InputError.
  std::size_t add(const Controller& controller, int target, std::span<const double> x0,
                  std::span<const double> process_noise, std::uint64_t seed);

  /// Makes `slots` trajectory slots; new ones are empty (not run) until set().
  void resize(std::size_t slots);

  /// Fills slot `index` (< size()) as add() would. Writes only that slot's
  /// storage, so threads may set distinct slots concurrently (no resize,
  /// add or add_target meanwhile). Throws InputError (the slot stays as it
  /// was).
  void set(std::size_t index, const Controller& controller, int target, std::span<const double> x0,
           std::span<const double> process_noise, std::uint64_t seed);

  /// Whether slot `index` holds a trajectory.
  [[nodiscard]] bool filled(std::size_t index) const;

  /// Slots, empty or not.
  [[nodiscard]] std::size_t size() const;

  /// Runs every filled slot, `block` at a time (>= 1); summaries indexed by
  /// slot (an empty slot's summary is default-constructed).
  [[nodiscard]] std::vector<BatchRunSummary> run(std::size_t block = 256) const;

  /// Runs the filled slots `lanes` as one block: out[l] is the summary of
  /// slot lanes[l]. Const and thread-safe: blocks may run concurrently.
  void run_lanes(std::span<const std::size_t> lanes, std::span<BatchRunSummary> out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ngrc
