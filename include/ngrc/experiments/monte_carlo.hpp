// The Monte-Carlo engine the experiments share: trials over a grid of
// parameter points, run in parallel, with results that do not depend on the
// number of threads.
//
//  - Seeding: trial t at grid point g of experiment e gets the seed
//    derive_seed(seed, {e, g, t}). All seeds are computed before any parallel
//    work starts, and trial (g, t) writes only its own slot g * trials + t of
//    the result vector, so every thread count gives bit-identical results.
//  - Parallelism: a tbb::task_arena with the requested number of threads and
//    a parallel_for over the trial indices (threads = 1 runs everything on
//    the calling thread). A caller already running in an arena of exactly
//    that many threads (the implicit one, or one of its own that runs several
//    experiments concurrently) gets the parallel_for in that arena, so nested
//    runs share its threads instead of adding their own.
//  - Progress: an optional callback receives (done, total); it is called,
//    serialised under a mutex, from whichever thread finished a trial, at most
//    about every 1/200 of the run plus once at the end.
//  - Cancellation: an optional std::atomic<bool>; once it is true no further
//    trial starts and the run reports RunOutcome::cancelled. Trials that had
//    not run keep default-constructed results and must not be used.
//
// Failure accounting and aggregation (Sec. VI C of the paper): a trial whose
// metric is non-finite or above `failure_threshold` (for control runs
// ControlMetrics::failure_threshold, closed_loop.hpp) has failed; it is
// counted and excluded from the mean. The standard error is the sample
// standard deviation (with the n - 1 denominator) divided by sqrt(n), n the
// number of non-failed trials; it is NaN when n < 2.
#pragma once

#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "ngrc/core/closed_loop.hpp"  // is_failure: the failure rule
#include "ngrc/core/enum_names.hpp"

namespace ngrc {

enum class RunOutcome { completed, cancelled };
template <>
struct EnumNames<RunOutcome> {
  static constexpr std::array<std::pair<RunOutcome, std::string_view>, 2> list{
      {{RunOutcome::completed, "completed"}, {RunOutcome::cancelled, "cancelled"}}};
};
/// enum_name(outcome).
[[nodiscard]] inline std::string_view to_string(RunOutcome outcome) {
  return enum_name(outcome);
}

/// The most worker threads a run accepts (TBB itself fails far above this,
/// and each thread reserves a stack).
inline constexpr int kMaxThreads = 1024;

/// Called with (trials done, trials in total).
using ProgressCallback = std::function<void(std::size_t, std::size_t)>;

struct MonteCarloOptions {
  std::uint64_t seed = 1;        ///< the run's master seed
  std::uint64_t experiment = 0;  ///< experiment id, first index of derive_seed
  int threads = 0;               ///< worker threads, 0..kMaxThreads; 0: all hardware threads
  const std::atomic<bool>* cancel = nullptr;  ///< set to true to stop early
  ProgressCallback progress;                  ///< optional, see above
  /// Throws InputError for a thread count outside 0..kMaxThreads.
  void validate() const;
};

/// derive_seed(seed, {experiment, grid_point, trial}).
[[nodiscard]] std::uint64_t trial_seed(std::uint64_t seed, std::uint64_t experiment,
                                       std::uint64_t grid_point, std::uint64_t trial) noexcept;

/// Runs body(grid_point, trial, seed) for every grid_point < grid_points and
/// trial < trials. `body` must write its result only into storage owned by
/// its (grid_point, trial) slot. Exceptions thrown by `body` propagate.
/// Throws InputError if grid_points x trials overflows.
RunOutcome run_trials(std::size_t grid_points, std::size_t trials, const MonteCarloOptions& options,
                      const std::function<void(std::size_t, std::size_t, std::uint64_t)>& body);

/// Results stored by index: results[g * trials + t].
template <class Result>
struct TrialTable {
  RunOutcome outcome = RunOutcome::completed;
  std::size_t grid_points = 0;
  std::size_t trials = 0;
  std::vector<Result> results;
  [[nodiscard]] const Result& at(std::size_t g, std::size_t t) const {
    return results[g * trials + t];
  }
  /// The results of grid point g.
  [[nodiscard]] std::span<const Result> row(std::size_t g) const {
    return {results.data() + g * trials, trials};
  }
};

/// Typed front end of run_trials: `fn(grid_point, trial, seed)` returns the
/// trial's Result (default-constructible).
template <class Fn>
auto monte_carlo(std::size_t grid_points, std::size_t trials, const MonteCarloOptions& options,
                 Fn&& fn) {
  using Result = decltype(fn(std::size_t{}, std::size_t{}, std::uint64_t{}));
  TrialTable<Result> table;
  table.grid_points = grid_points;
  table.trials = trials;
  table.results.resize(grid_points * trials);
  table.outcome = run_trials(grid_points, trials, options,
                             [&](std::size_t g, std::size_t t, std::uint64_t seed) {
                               table.results[g * trials + t] = fn(g, t, seed);
                             });
  return table;
}

/// Mean +- standard error of the non-failed values.
struct Summary {
  int trials = 0;    ///< values given
  int failures = 0;  ///< values non-finite or above the threshold
  double mean = std::numeric_limits<double>::quiet_NaN();       ///< NaN if all failed
  double std_error = std::numeric_limits<double>::quiet_NaN();  ///< s / sqrt(n); NaN if n < 2
  double std_dev = std::numeric_limits<double>::quiet_NaN();    ///< s (n - 1 denominator)
  [[nodiscard]] int valid() const { return trials - failures; }
  [[nodiscard]] double failure_rate() const {
    return trials > 0 ? static_cast<double>(failures) / trials : 0.0;
  }
};

/// Aggregates `values`, excluding (and counting) failures. Summation is in
/// index order, so the result is deterministic.
[[nodiscard]] Summary summarize(std::span<const double> values,
                                double failure_threshold = std::numeric_limits<double>::infinity());

}  // namespace ngrc
