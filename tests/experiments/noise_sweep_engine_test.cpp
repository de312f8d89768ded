// The gain x noise sweep's two engines (experiments.hpp, NoiseSweepEngine):
// the batched one (all models trained, then one BatchClosedLoop in parallel
// blocks) must give the per-trial run_closed_loop result bit for bit, for 1
// and 2 threads and for any block size; progress and cancellation work.
#include <gtest/gtest.h>
#include <atomic>
#include <bit>
#include <cstdint>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/experiments/experiments.hpp"

namespace {

using ngrc::NoiseSweepConfig;
using ngrc::NoiseSweepEngine;
using ngrc::NoiseSweepResult;

// The paper's P_U1 -> P_U2 task at reduced size, with a modelling error so
// that some perturbed W_u are refused and some runs diverge (|K| > 1).
NoiseSweepConfig small_sweep() {
  NoiseSweepConfig c;
  c.name = "engine";
  c.seed_stream = 7;
  c.target = "fixed:2";
  c.start = "fixed:1";
  c.trials = 6;
  c.sigmas = {1e-4, 1e-2, 1e-1};
  c.k_min = -1.4;
  c.k_max = 1.4;
  c.k_step = 0.2;
  c.model_error = 3.0;
  return c;
}

std::uint64_t bits(double v) {
  return std::bit_cast<std::uint64_t>(v);
}

void expect_same(const NoiseSweepResult& a, const NoiseSweepResult& b) {
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.message, b.message);
  EXPECT_EQ(a.training_failures, b.training_failures);
  EXPECT_EQ(a.gains, b.gains);
  ASSERT_EQ(a.levels.size(), b.levels.size());
  for (std::size_t s = 0; s < a.levels.size(); ++s) {
    const auto& x = a.levels[s];
    const auto& y = b.levels[s];
    EXPECT_EQ(x.best_gain, y.best_gain);
    EXPECT_EQ(x.runs_in_band, y.runs_in_band);
    EXPECT_EQ(x.failures_in_band, y.failures_in_band);
    EXPECT_EQ(x.failures_total, y.failures_total);
    ASSERT_EQ(x.rmse.size(), y.rmse.size());
    for (std::size_t j = 0; j < x.rmse.size(); ++j) {
      SCOPED_TRACE(testing::Message() << "level " << s << ", gain " << j);
      EXPECT_EQ(x.rmse[j].trials, y.rmse[j].trials);
      EXPECT_EQ(x.rmse[j].failures, y.rmse[j].failures);
      EXPECT_EQ(bits(x.rmse[j].mean), bits(y.rmse[j].mean));
      EXPECT_EQ(bits(x.rmse[j].std_error), bits(y.rmse[j].std_error));
      EXPECT_EQ(bits(x.rmse[j].std_dev), bits(y.rmse[j].std_dev));
    }
  }
}

NoiseSweepResult run(const NoiseSweepConfig& config, int threads, NoiseSweepEngine engine) {
  ngrc::MonteCarloOptions mc;
  mc.threads = threads;
  return ngrc::run_noise_sweep(config, mc, engine);
}

TEST(NoiseSweepEngine, BatchedEqualsPerTrialForAnyThreadsAndBlock) {
  const NoiseSweepConfig config = small_sweep();
  const NoiseSweepResult reference = run(config, 1, {.batched = false, .block = 1});
  ASSERT_TRUE(reference.ok()) << reference.message;
  // The case exercises what it should: failed runs at some gains, and valid
  // ones with a finite mean at others.
  int failures = 0;
  int valid = 0;
  for (const auto& level : reference.levels) {
    for (const auto& s : level.rmse) {
      failures += s.failures;
      valid += s.valid();
    }
  }
  EXPECT_GT(failures, 20);
  EXPECT_GT(valid, 100);
  for (int threads : {1, 2}) {
    for (std::size_t block : {std::size_t{1}, std::size_t{7}, std::size_t{256}}) {
      SCOPED_TRACE(testing::Message() << threads << " thread(s), block " << block);
      expect_same(run(config, threads, {.batched = true, .block = block}), reference);
    }
  }
  expect_same(run(config, 2, {.batched = false, .block = 1}), reference);
}

TEST(NoiseSweepEngine, TrainingFailuresAreReportedTheSameWay) {
  NoiseSweepConfig config = small_sweep();
  config.training.data.train_points = 6;  // 7 features: every fit is rank deficient
  config.sigmas = {1e-3};
  const NoiseSweepResult a = run(config, 2, {.batched = true, .block = 5});
  const NoiseSweepResult b = run(config, 1, {.batched = false, .block = 1});
  EXPECT_FALSE(a.ok());
  EXPECT_GT(a.training_failures, 0);
  expect_same(a, b);
}

TEST(NoiseSweepEngine, ProgressCountsTrainingsThenRuns) {
  const NoiseSweepConfig config = small_sweep();
  for (bool batched : {true, false}) {
    ngrc::MonteCarloOptions mc;
    mc.threads = 2;
    std::size_t last = 0;
    std::size_t total = 0;
    bool monotone = true;
    mc.progress = [&](std::size_t done, std::size_t t) {
      monotone = monotone && done >= last;
      last = done;
      total = t;
    };
    const auto r = ngrc::run_noise_sweep(config, mc, {.batched = batched, .block = 16});
    ASSERT_TRUE(r.ok());
    const std::size_t cells = r.gains.size() * config.sigmas.size() * config.trials;
    EXPECT_EQ(total, 2 * cells) << "batched " << batched;
    EXPECT_EQ(last, 2 * cells) << "batched " << batched;
    EXPECT_TRUE(monotone);
  }
}

TEST(NoiseSweepEngine, CancellationDuringTheRunsCancels) {
  const NoiseSweepConfig config = small_sweep();
  std::atomic<bool> cancel{false};
  ngrc::MonteCarloOptions mc;
  mc.threads = 1;
  mc.cancel = &cancel;
  std::size_t cells = 0;
  // Cancel once the trainings are done: the batch phase must notice.
  mc.progress = [&](std::size_t done, std::size_t total) {
    cells = total / 2;
    if (done >= cells) cancel = true;
  };
  const auto r = ngrc::run_noise_sweep(config, mc, {.batched = true, .block = 8});
  EXPECT_EQ(r.status, ngrc::ExperimentStatus::cancelled);
  EXPECT_TRUE(r.levels.empty());

  // Before anything runs.
  cancel = true;
  mc.progress = nullptr;
  EXPECT_EQ(ngrc::run_noise_sweep(config, mc).status, ngrc::ExperimentStatus::cancelled);
}

TEST(NoiseSweepEngine, BlockZeroIsRefused) {
  EXPECT_THROW(run(small_sweep(), 1, {.batched = true, .block = 0}), ngrc::InputError);
}

}  // namespace
