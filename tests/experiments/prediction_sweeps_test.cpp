// run_prediction_sweeps: readings that draw the same data share each
// dataset, and every result is bit-identical to running its config alone.
#include <gtest/gtest.h>
#include <atomic>
#include <bit>
#include <cstdint>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/ridge.hpp"
#include "ngrc/core/training_data.hpp"
#include "ngrc/experiments/experiment_config.hpp"
#include "ngrc/experiments/experiments.hpp"

namespace {

ngrc::MonteCarloOptions threads(int n) {
  ngrc::MonteCarloOptions mc;
  mc.threads = n;
  return mc;
}

// A small Fig. 3: two noise levels, M_train 6..9, three trials.
ngrc::PredictionSweepConfig base() {
  ngrc::PredictionSweepConfig c;
  c.name = "base";
  c.seed_stream = 3;
  c.trials = 3;
  c.sigmas = {1e-3, 1e-2};
  c.m_train_min = 6;
  c.m_train_max = 9;
  c.report_m_train = 8;
  c.training.on_escape = ngrc::EscapeAction::discard;
  c.training.escape = ngrc::EscapeTest::diverge;
  return c;
}

// Bits of a double: NaN equals NaN, and 0.0 differs from -0.0.
std::uint64_t bits(double v) {
  return std::bit_cast<std::uint64_t>(v);
}

void expect_same_summary(const ngrc::Summary& a, const ngrc::Summary& b) {
  EXPECT_EQ(a.trials, b.trials);
  EXPECT_EQ(a.failures, b.failures);
  EXPECT_EQ(bits(a.mean), bits(b.mean));
  EXPECT_EQ(bits(a.std_error), bits(b.std_error));
  EXPECT_EQ(bits(a.std_dev), bits(b.std_dev));
}

void expect_same(const ngrc::PredictionSweepResult& a, const ngrc::PredictionSweepResult& b) {
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.message, b.message);
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(bits(a.points[i].sigma), bits(b.points[i].sigma));
    EXPECT_EQ(a.points[i].m_train, b.points[i].m_train);
    expect_same_summary(a.points[i].rmse, b.points[i].rmse);
    expect_same_summary(a.points[i].alpha, b.points[i].alpha);
    EXPECT_EQ(bits(a.points[i].restarts), bits(b.points[i].restarts));
    EXPECT_EQ(bits(a.points[i].restarted), bits(b.points[i].restarted));
  }
}

// Readings of Fig. 3's kind: those that differ only after the draw, and
// those that must draw their own data.
std::vector<ngrc::PredictionSweepConfig> readings() {
  std::vector<ngrc::PredictionSweepConfig> out;
  out.push_back(base());  // 0
  auto c = base();
  c.name = "clean_test";
  c.noise = ngrc::NoiseReading::process_clean_test;
  out.push_back(c);  // 1: shares with 0
  c = base();
  c.name = "measurement";
  c.noise = ngrc::NoiseReading::measurement;
  out.push_back(c);  // 2: a clean map
  c = base();
  c.name = "coarse";
  c.alpha_search.points_per_decade = 1;
  c.alpha_search.refine_iterations = 0;
  c.report_m_train = 6;
  out.push_back(c);  // 3: shares with 0
  c = base();
  c.seed = 2;
  out.push_back(c);  // 4: another seed
  c = base();
  c.sigmas = {1e-3, 1e-1};
  out.push_back(c);  // 5: another sigma
  c = base();
  c.plant.parameters["a"] = 1.3;
  out.push_back(c);  // 6: another plant
  c = base();
  c.training.escape = ngrc::EscapeTest::region;
  c.training.max_restarts = 1000;
  out.push_back(c);  // 7: another escape rule
  c = base();
  c.name = "measurement_coarse";
  c.noise = ngrc::NoiseReading::measurement;
  c.alpha_search.points_per_decade = 1;
  out.push_back(c);  // 8: shares with 2
  return out;
}

TEST(PredictionSweeps, GroupsReadingsThatDrawTheSameData) {
  const auto configs = readings();
  const auto groups = ngrc::prediction_sweep_groups(configs);
  const std::vector<std::vector<std::size_t>> expected{{0, 1, 3}, {2, 8}, {4}, {5}, {6}, {7}};
  EXPECT_EQ(groups, expected);
  EXPECT_TRUE(ngrc::same_prediction_data(configs[0], configs[1]));
  EXPECT_TRUE(ngrc::same_prediction_data(configs[0], configs[3]));
  EXPECT_FALSE(ngrc::same_prediction_data(configs[0], configs[2]));
  auto trials = base();
  trials.trials = 4;
  EXPECT_FALSE(ngrc::same_prediction_data(configs[0], trials));
  auto stream = base();
  stream.seed_stream = 4;
  EXPECT_FALSE(ngrc::same_prediction_data(configs[0], stream));
  auto m_range = base();
  m_range.m_train_max = 10;
  EXPECT_FALSE(ngrc::same_prediction_data(configs[0], m_range));
}

TEST(PredictionSweeps, JointRunIsBitIdenticalToSeparateRuns) {
  const auto configs = readings();
  for (int n : {1, 2}) {
    SCOPED_TRACE(n);
    const auto joint = ngrc::run_prediction_sweeps(configs, threads(n));
    ASSERT_EQ(joint.size(), configs.size());
    for (std::size_t i = 0; i < configs.size(); ++i) {
      SCOPED_TRACE(i);
      ASSERT_TRUE(joint[i].ok()) << joint[i].message;
      expect_same(joint[i], ngrc::run_prediction_sweep(configs[i], threads(1)));
    }
  }
}

// The sweep reuses one generator per grid point and thread, one dataset's
// storage per thread and one factorisation per dataset. Each point of the
// main and the coarse-grid readings must still be what a fresh draw and a
// fresh select_alpha per trial give, summarized in trial order, bit for bit,
// on one thread and on two.
TEST(PredictionSweeps, EveryTrialIsAFreshDrawAndSearch) {
  const auto all = readings();
  const std::vector<ngrc::PredictionSweepConfig> configs{all[0], all[3]};
  const auto plant = configs[0].plant.make();
  const auto spec = ngrc::resolve_features(configs[0].features, *plant);
  const int n_m = configs[0].m_train_max - configs[0].m_train_min + 1;
  for (int n : {1, 2}) {
    SCOPED_TRACE(n);
    const auto joint = ngrc::run_prediction_sweeps(configs, threads(n));
    for (std::size_t i = 0; i < configs.size(); ++i) {
      SCOPED_TRACE(i);
      const ngrc::PredictionSweepConfig& c = configs[i];
      ASSERT_EQ(joint[i].points.size(), c.sigmas.size() * static_cast<std::size_t>(n_m));
      for (std::size_t g = 0; g < joint[i].points.size(); ++g) {
        SCOPED_TRACE(g);
        ngrc::TrainingDataOptions options = c.training;
        options.train_points = c.m_train_min + static_cast<int>(g) % n_m;
        options.noise_sigma.assign(2, c.sigmas[g / static_cast<std::size_t>(n_m)]);
        std::vector<double> rmse;
        std::vector<double> alpha;
        for (int t = 0; t < c.trials; ++t) {
          const std::uint64_t seed =
              ngrc::trial_seed(c.seed, c.seed_stream, g, static_cast<std::size_t>(t));
          ngrc::Rng rng(ngrc::derive_seed(seed, {0}));
          const auto d = ngrc::generate_training_data(*plant, spec, options, rng);
          ASSERT_TRUE(d.complete);
          const auto best = ngrc::select_alpha(d.train.features, d.train.targets, d.test.features,
                                               d.test.targets, c.alpha_search);
          ASSERT_TRUE(best.fit.ok());
          rmse.push_back(best.test_rmse);
          alpha.push_back(best.alpha);
        }
        expect_same_summary(joint[i].points[g].rmse, ngrc::summarize(rmse));
        expect_same_summary(joint[i].points[g].alpha, ngrc::summarize(alpha));
      }
    }
  }
}

// The readings of one group really differ: sharing the draw must not share
// what comes after it.
TEST(PredictionSweeps, ReadingsOfOneGroupKeepTheirOwnResults) {
  const auto configs = readings();
  const auto joint = ngrc::run_prediction_sweeps(configs, threads(1));
  const auto* noisy = joint[0].find(1e-2, 9);
  const auto* clean = joint[1].find(1e-2, 9);
  const auto* coarse = joint[3].find(1e-2, 9);
  ASSERT_TRUE(noisy != nullptr && clean != nullptr && coarse != nullptr);
  // Other test targets, another RMSE (and alpha chosen on it).
  EXPECT_NE(bits(clean->rmse.mean), bits(noisy->rmse.mean));
  // The coarse grid picks powers of ten only.
  EXPECT_NE(bits(coarse->alpha.mean), bits(noisy->alpha.mean));
  // One draw: the restarts are those of the shared datasets.
  EXPECT_EQ(bits(noisy->restarts), bits(clean->restarts));
}

TEST(PredictionSweeps, CancelledBeforeTheStartCancelsEveryResult) {
  std::atomic<bool> cancel{true};
  auto mc = threads(1);
  mc.cancel = &cancel;
  const auto results = ngrc::run_prediction_sweeps(readings(), mc);
  for (const auto& r : results) EXPECT_EQ(r.status, ngrc::ExperimentStatus::cancelled);
}

TEST(PredictionSweeps, ValidatesEveryConfigFirst) {
  auto configs = readings();
  configs[5].m_train_min = 0;
  EXPECT_THROW((void)ngrc::run_prediction_sweeps(configs, threads(1)), ngrc::InputError);
}

}  // namespace
