#include "ngrc/experiments/monte_carlo.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/info.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>
#include <algorithm>
#include <limits>
#include <mutex>

#include "ngrc/core/error.hpp"
#include "ngrc/core/random.hpp"

namespace ngrc {

void MonteCarloOptions::validate() const {
  if (threads < 0 || threads > kMaxThreads) {
    throw InputError(fmt::format("threads must be in 0..{}, got {}", kMaxThreads, threads));
  }
}

std::uint64_t trial_seed(std::uint64_t seed, std::uint64_t experiment, std::uint64_t grid_point,
                         std::uint64_t trial) noexcept {
  return derive_seed(seed, {experiment, grid_point, trial});
}

RunOutcome run_trials(std::size_t grid_points, std::size_t trials, const MonteCarloOptions& options,
                      const std::function<void(std::size_t, std::size_t, std::uint64_t)>& body) {
  options.validate();
  if (trials != 0 && grid_points > std::numeric_limits<std::size_t>::max() / trials) {
    throw InputError(fmt::format("{} grid points x {} trials overflow", grid_points, trials));
  }
  const std::size_t total = grid_points * trials;
  // Every seed before any parallel work (STYLE: results independent of threads).
  std::vector<std::uint64_t> seeds(total);
  for (std::size_t g = 0; g < grid_points; ++g) {
    for (std::size_t t = 0; t < trials; ++t) {
      seeds[g * trials + t] = trial_seed(options.seed, options.experiment, g, t);
    }
  }
  auto cancelled = [&] {
    return options.cancel != nullptr && options.cancel->load(std::memory_order_relaxed);
  };
  if (total == 0) return cancelled() ? RunOutcome::cancelled : RunOutcome::completed;

  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  std::size_t next_report = 0;
  const std::size_t report_every = std::max<std::size_t>(1, total / 200);
  auto report = [&](std::size_t now) {
    if (!options.progress) return;
    std::lock_guard lock(progress_mutex);
    if (now < next_report && now != total) return;
    next_report = now + report_every;
    options.progress(now, total);
  };

  auto work = [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t k = range.begin(); k != range.end(); ++k) {
      if (cancelled()) return;
      body(k / trials, k % trials, seeds[k]);
      report(done.fetch_add(1, std::memory_order_relaxed) + 1);
    }
  };
  const int threads =
      options.threads > 0 ? options.threads : std::max(1, tbb::info::default_concurrency());
  // Small grains: one trial is microseconds, but cancellation should be prompt.
  auto parallel = [&] { tbb::parallel_for(tbb::blocked_range<std::size_t>(0, total, 16), work); };
  if (threads == 1) {
    work(tbb::blocked_range<std::size_t>(0, total));
  } else if (tbb::this_task_arena::max_concurrency() == threads) {
    // Already in an arena of this size (e.g. experiments run concurrently in
    // one arena): share its threads rather than oversubscribe with a new one.
    parallel();
  } else {
    tbb::task_arena arena(threads);
    arena.execute(parallel);
  }
  return done.load() == total ? RunOutcome::completed : RunOutcome::cancelled;
}

Summary summarize(std::span<const double> values, double failure_threshold) {
  Summary s;
  s.trials = static_cast<int>(values.size());
  double sum = 0.0;
  int n = 0;
  for (double v : values) {
    if (is_failure(v, failure_threshold)) {
      ++s.failures;
    } else {
      sum += v;
      ++n;
    }
  }
  if (n == 0) return s;
  s.mean = sum / n;
  if (n < 2) return s;
  double ss = 0.0;
  for (double v : values) {
    if (!is_failure(v, failure_threshold)) ss += (v - s.mean) * (v - s.mean);
  }
  s.std_dev = std::sqrt(ss / (n - 1));
  s.std_error = s.std_dev / std::sqrt(static_cast<double>(n));
  return s;
}

}  // namespace ngrc
