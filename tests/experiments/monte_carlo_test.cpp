#include "ngrc/experiments/monte_carlo.hpp"

#include <gtest/gtest.h>
#include <atomic>
#include <cmath>
#include <limits>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/random.hpp"

namespace {

using ngrc::MonteCarloOptions;
using ngrc::RunOutcome;

TEST(MonteCarlo, RejectsNegativeThreads) {
  MonteCarloOptions o;
  o.threads = -1;
  EXPECT_THROW((void)ngrc::run_trials(1, 1, o, [](auto, auto, auto) {}), ngrc::InputError);
}

// 2^30 threads used to crash inside TBB, 10^8 to throw std::bad_alloc.
TEST(MonteCarlo, RejectsThreadsAboveTheCap) {
  MonteCarloOptions o;
  o.threads = ngrc::kMaxThreads + 1;
  EXPECT_THROW((void)ngrc::run_trials(1, 1, o, [](auto, auto, auto) {}), ngrc::InputError);
  o.threads = 1 << 30;
  EXPECT_THROW((void)ngrc::run_trials(1, 1, o, [](auto, auto, auto) {}), ngrc::InputError);
}

TEST(MonteCarlo, RejectsAGridWhoseSizeOverflows) {
  MonteCarloOptions o;
  o.threads = 1;
  const std::size_t huge = std::numeric_limits<std::size_t>::max() / 2;
  EXPECT_THROW((void)ngrc::run_trials(huge, 3, o, [](auto, auto, auto) {}), ngrc::InputError);
}

TEST(MonteCarlo, SeedsAreDerivedFromSeedExperimentGridAndTrial) {
  MonteCarloOptions o;
  o.seed = 42;
  o.experiment = 7;
  o.threads = 2;
  const auto table =
      ngrc::monte_carlo(3, 4, o, [](std::size_t, std::size_t, std::uint64_t seed) { return seed; });
  ASSERT_EQ(table.outcome, RunOutcome::completed);
  for (std::size_t g = 0; g < 3; ++g) {
    for (std::size_t t = 0; t < 4; ++t) {
      EXPECT_EQ(table.at(g, t), ngrc::derive_seed(42, {7, g, t}));
    }
  }
  EXPECT_NE(table.at(0, 1), table.at(1, 0));
}

TEST(MonteCarlo, ResultsDoNotDependOnThreadCount) {
  auto run = [](int threads) {
    MonteCarloOptions o;
    o.seed = 3;
    o.threads = threads;
    return ngrc::monte_carlo(17, 23, o,
                             [](std::size_t, std::size_t, std::uint64_t seed) {
                               ngrc::Rng rng(seed);
                               double s = 0.0;
                               for (int i = 0; i < 100; ++i) s += rng.normal();
                               return s;
                             })
        .results;
  };
  const auto one = run(1);
  EXPECT_EQ(one, run(2));
  EXPECT_EQ(one, run(4));
}

TEST(MonteCarlo, ProgressReachesTotal) {
  MonteCarloOptions o;
  o.threads = 2;
  std::size_t last = 0;
  std::size_t total_seen = 0;
  o.progress = [&](std::size_t done, std::size_t total) {
    EXPECT_GE(done, last);
    last = done;
    total_seen = total;
  };
  (void)ngrc::run_trials(10, 10, o, [](auto, auto, auto) {});
  EXPECT_EQ(last, 100U);
  EXPECT_EQ(total_seen, 100U);
}

TEST(MonteCarlo, CancelFromProgressStopsEarly) {
  std::atomic<bool> cancel{false};
  MonteCarloOptions o;
  o.threads = 1;
  o.cancel = &cancel;
  o.progress = [&](std::size_t done, std::size_t) {
    if (done >= 10) cancel = true;
  };
  std::atomic<int> ran{0};
  const auto outcome = ngrc::run_trials(100, 100, o, [&](auto, auto, auto) { ++ran; });
  EXPECT_EQ(outcome, RunOutcome::cancelled);
  EXPECT_LT(ran.load(), 10000);
}

TEST(Summarize, HandComputedMeanAndStandardError) {
  // values 1, 2, 3, 4: mean 2.5, sample variance 5/3, s.e. sqrt(5/3)/2.
  const std::vector<double> v{1, 2, 3, 4};
  const auto s = ngrc::summarize(v);
  EXPECT_EQ(s.trials, 4);
  EXPECT_EQ(s.failures, 0);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.std_dev, std::sqrt(5.0 / 3.0));
  EXPECT_DOUBLE_EQ(s.std_error, std::sqrt(5.0 / 3.0) / 2.0);
}

TEST(Summarize, FailuresAreCountedAndExcluded) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> v{1.0, 3.0, 2e3, inf, nan, 1e3};
  const auto s = ngrc::summarize(v, 1e3);
  EXPECT_EQ(s.trials, 6);
  EXPECT_EQ(s.failures, 3);  // 2e3, inf, nan; exactly 1e3 is not > 1e3
  EXPECT_DOUBLE_EQ(s.mean, (1.0 + 3.0 + 1e3) / 3.0);
  EXPECT_DOUBLE_EQ(s.failure_rate(), 0.5);
}

TEST(Summarize, AllFailedOrSingleValue) {
  const std::vector<double> failed{std::numeric_limits<double>::infinity()};
  const auto a = ngrc::summarize(failed, 1e3);
  EXPECT_TRUE(std::isnan(a.mean));
  EXPECT_EQ(a.failures, 1);
  const std::vector<double> one{2.0};
  const auto b = ngrc::summarize(one);
  EXPECT_DOUBLE_EQ(b.mean, 2.0);
  EXPECT_TRUE(std::isnan(b.std_error));
}

}  // namespace
