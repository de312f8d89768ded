// Each experiment at reduced trials, with tolerance bands from the maths:
// an exactly learned model gives e_{i+1} = K e_i + d_x,i (Eq. 10 plus noise).
#include "ngrc/experiments/experiments.hpp"

#include <gtest/gtest.h>
#include <cmath>

namespace {

ngrc::MonteCarloOptions two_threads() {
  ngrc::MonteCarloOptions mc;
  mc.threads = 2;
  return mc;
}

TEST(Fig2, AttractorOrbitsAndRegion) {
  const auto r = ngrc::run_fig2(ngrc::Fig2Config{});
  EXPECT_EQ(r.attractor.rows(), 500);
  ASSERT_EQ(r.fixed_points.size(), 2U);
  EXPECT_NEAR(r.fixed_points[0].points(0, 0), 0.63135, 1e-5);
  EXPECT_NEAR(r.fixed_points[1].points(0, 0), -1.13135, 1e-5);
  ASSERT_FALSE(r.period_orbits.empty());
  EXPECT_NEAR(r.period_orbits[0].points(0, 0), 0.638194, 1e-5);
  EXPECT_EQ(r.region.size(), 4U);
  EXPECT_LT(r.attractor.cwiseAbs().maxCoeff(), 1.5);
}

struct TaskCase {
  const char* figure;
  int first_below;
};

class ControlTask : public ::testing::TestWithParam<TaskCase> {};

TEST_P(ControlTask, PaperCountsAndRoundingLevelOneStep) {
  const auto config = ngrc::control_task_defaults(GetParam().figure);
  const auto r = ngrc::run_control_task(config);
  ASSERT_EQ(r.training, ngrc::TrainStatus::ok);
  const auto* k0 = r.at_gain(0.0);
  const auto* k9 = r.at_gain(0.9);
  ASSERT_NE(k0, nullptr);
  ASSERT_NE(k9, nullptr);
  EXPECT_LE(k0->relative_error[1], 1e-13);
  EXPECT_EQ(k9->first_below(0.01), GetParam().first_below);
  // Eq. 10 along the whole K = 0.6 run.
  const auto* k6 = r.at_gain(0.6);
  const double e0 = k6->outputs(0, 0) - k6->desired(0, 0);
  for (int i = 1; i < 40; ++i) {
    const double e = k6->outputs(i, 0) - k6->desired(i, 0);
    EXPECT_NEAR(e, std::pow(0.6, i) * e0, 1e-11) << "iteration " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Paper, ControlTask,
                         ::testing::Values(TaskCase{"fig4", 48}, TaskCase{"fig5", 50},
                                           TaskCase{"fig6", 44}));

TEST(Fig7, RmseAtSmallGainsFollowsNoiseLevel) {
  auto config = ngrc::noise_sweep_defaults("fig7");
  config.trials = 20;
  config.sigmas = {1e-3};
  config.k_min = -0.5;
  config.k_max = 0.5;
  config.k_step = 0.5;
  const auto r = ngrc::run_noise_sweep(config, two_threads());
  ASSERT_EQ(r.gains.size(), 3U);
  const auto& level = r.levels.at(0);
  EXPECT_EQ(level.failures_total, 0);
  // K = 0: RMSE = sigma (per-trial s.e. ~ sigma / sqrt(202); 20 trials -> ~1.6 %).
  EXPECT_NEAR(level.rmse[1].mean / 1e-3, 1.0, 0.06);
  // |K| = 0.5: stationary RMSE sigma / sqrt(1 - K^2).
  EXPECT_NEAR(level.rmse[0].mean / 1e-3, 1.0 / std::sqrt(0.75), 0.08);
  EXPECT_NEAR(level.rmse[2].mean / 1e-3, 1.0 / std::sqrt(0.75), 0.08);
  EXPECT_EQ(level.best_gain, 1);
}

TEST(Fig7, GainsBeyondOneFail) {
  auto config = ngrc::noise_sweep_defaults("fig7");
  config.trials = 5;
  config.sigmas = {1e-2};
  config.k_min = 1.2;
  config.k_max = 1.2;
  const auto r = ngrc::run_noise_sweep(config, two_threads());
  EXPECT_EQ(r.levels[0].failures_total, 5);
  EXPECT_EQ(r.levels[0].runs_in_band, 0);
}

TEST(Fig8, ModelErrorRaisesTheMinimum) {
  auto config = ngrc::noise_sweep_defaults("fig8");
  config.trials = 20;
  config.sigmas = {1e-3};
  config.k_step = 0.25;
  const auto r = ngrc::run_noise_sweep(config, two_threads());
  const auto& level = r.levels.at(0);
  ASSERT_GE(level.best_gain, 0);
  const double ratio = level.rmse[static_cast<std::size_t>(level.best_gain)].mean / 1e-3;
  // The noise alone gives sigma; dW adds a bias of order sigma |O_X(P_U2)|.
  EXPECT_GT(ratio, 0.9);
  EXPECT_LT(ratio, 3.0);
}

TEST(Fig3, SharpDropThenNoiseLevel) {
  ngrc::Fig3Config config;
  config.trials = 10;
  config.sigmas = {1e-3};
  config.m_train_min = 3;
  config.m_train_max = 14;
  const auto r = ngrc::run_fig3(config, two_threads());
  const auto* few = r.find(1e-3, 4);
  const auto* many = r.find(1e-3, 14);
  ASSERT_NE(few, nullptr);
  ASSERT_NE(many, nullptr);
  // Fewer samples than the 7 weights: the model cannot be identified.
  EXPECT_GT(few->rmse.mean, 10 * 1e-3);
  // Noisy test targets: the RMSE cannot fall below sigma; well identified, it is close.
  EXPECT_GT(many->rmse.mean, 0.9e-3);
  EXPECT_LT(many->rmse.mean, 2.0e-3);
}

TEST(Fig3, CleanTestTargetsAreADifferentReading) {
  ngrc::Fig3Config config;
  config.trials = 10;
  config.sigmas = {1e-3};
  config.m_train_min = config.m_train_max = 14;
  config.noise = ngrc::NoiseReading::process_clean_test;
  const auto clean = ngrc::run_fig3(config, two_threads());
  config.noise = ngrc::NoiseReading::process;
  const auto noisy = ngrc::run_fig3(config, two_threads());
  // Same data (common random numbers), different test targets.
  EXPECT_TRUE(std::isfinite(clean.points.at(0).rmse.mean));
  EXPECT_NE(clean.points.at(0).rmse.mean, noisy.points.at(0).rmse.mean);
}

}  // namespace
