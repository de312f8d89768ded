// Each experiment kind at reduced trials, with tolerance bands from the maths
// (an exactly learned model gives e_{i+1} = K e_i + d_x,i, Eq. 10 plus
// noise), exact values recomputed independently, and the failures a caller
// must see.
#include "ngrc/experiments/experiments.hpp"

#include <gtest/gtest.h>
#include <cmath>
#include <ostream>
#include <string>

#include "ngrc/core/random.hpp"
#include "ngrc/core/ridge.hpp"
#include "ngrc/core/training_data.hpp"

namespace {

ngrc::MonteCarloOptions two_threads() {
  ngrc::MonteCarloOptions mc;
  mc.threads = 2;
  return mc;
}

// The paper's P_U1 -> P_U2 task (Sec. VI B, C).
ngrc::NoiseSweepConfig sweep(double model_error) {
  ngrc::NoiseSweepConfig c;
  c.name = "sweep";
  c.seed_stream = 7;
  c.target = "fixed:2";
  c.start = "fixed:1";
  c.model_error = model_error;
  return c;
}

TEST(Attractor, OrbitsAndRegion) {
  ngrc::AttractorConfig config;
  config.seed_stream = 2;
  const auto r = ngrc::run_attractor(config);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.attractor.rows(), 500);
  ASSERT_EQ(r.fixed_points.size(), 2U);
  EXPECT_NEAR(r.fixed_points[0].points(0, 0), 0.63135, 1e-5);
  EXPECT_NEAR(r.fixed_points[1].points(0, 0), -1.13135, 1e-5);
  ASSERT_FALSE(r.period_orbits.empty());
  EXPECT_NEAR(r.period_orbits[0].points(0, 0), 0.638194, 1e-5);
  EXPECT_EQ(r.region.size(), 4U);
  EXPECT_LT(r.attractor.cwiseAbs().maxCoeff(), 1.5);
}

// A plant with no known trapping region gets a box (issue 7): the orbit
// starts in it and fixed points are sought from it (widened by box_margin).
// A box around P_U2 alone finds P_U2 alone.
TEST(Attractor, ABoxSetsWhereOrbitsAreSought) {
  ngrc::AttractorConfig config;
  config.box_lower = {-1.2, -0.4};
  config.box_upper = {-1.0, -0.3};
  config.period = 2;
  const auto r = ngrc::run_attractor(config);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.fixed_points.size(), 1U);
  EXPECT_NEAR(r.fixed_points[0].points(0, 0), -1.13135, 1e-5);
  EXPECT_TRUE(r.region.empty());  // a box, not the trapping polygon
}

TEST(Attractor, ADivergingOrbitIsAFailure) {
  ngrc::AttractorConfig config;
  config.name = "wild";
  config.plant.parameters["a"] = 5.0;  // no bounded attractor: x -> -inf
  const auto r = ngrc::run_attractor(config);
  EXPECT_EQ(r.status, ngrc::ExperimentStatus::failed);
  EXPECT_NE(r.message.find("attractor 'wild'"), std::string::npos) << r.message;
  EXPECT_EQ(r.attractor.rows(), 0);
}

struct TaskCase {
  std::string name;
  std::string target;
  std::string start;
  int settled_at;  // the paper's first iteration with relative error < 1 % at K = 0.9
};

void PrintTo(const TaskCase& c, std::ostream* os) {
  *os << c.name;
}

class ControlTask : public ::testing::TestWithParam<TaskCase> {};

TEST_P(ControlTask, PaperCountsAndRoundingLevelOneStep) {
  ngrc::ControlTaskConfig config;
  config.name = GetParam().name;
  config.target = GetParam().target;
  config.start = GetParam().start;
  config.steps = 100;
  const auto r = ngrc::run_control_task(config);
  ASSERT_TRUE(r.ok()) << r.message;
  const auto* k0 = r.at_gain(0.0);
  const auto* k9 = r.at_gain(0.9);
  ASSERT_NE(k0, nullptr);
  ASSERT_NE(k9, nullptr);
  EXPECT_LE(k0->relative_error[1], 1e-13);
  EXPECT_EQ(k9->settled_at(config.metrics), GetParam().settled_at);
  // Eq. 10 along the whole K = 0.6 run.
  const auto* k6 = r.at_gain(0.6);
  const double e0 = k6->outputs(0, 0) - k6->desired(0, 0);
  for (int i = 1; i < 40; ++i) {
    const double e = k6->outputs(i, 0) - k6->desired(i, 0);
    EXPECT_NEAR(e, std::pow(0.6, i) * e0, 1e-11) << "iteration " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Paper, ControlTask,
                         ::testing::Values(TaskCase{"fig4", "fixed:2", "fixed:1", 48},
                                           TaskCase{"fig5", "orbit:4@1", "-1,0", 50},
                                           TaskCase{"fig6", "seq:-1.5,1.5", "0,0", 44}),
                         [](const auto& info) { return info.param.name; });

// M_train = 2 samples cannot determine the 7 weights at alpha = 0.
TEST(ControlTask, FailedTrainingIsAFailureNamingTheExperiment) {
  ngrc::ControlTaskConfig config;
  config.name = "tiny";
  config.target = "fixed:2";
  config.start = "fixed:1";
  config.training.data.train_points = 2;
  const auto r = ngrc::run_control_task(config);
  EXPECT_EQ(r.status, ngrc::ExperimentStatus::failed);
  EXPECT_EQ(r.training, ngrc::TrainStatus::rank_deficient);
  EXPECT_TRUE(r.runs.empty());
  EXPECT_NE(r.message.find("control task 'tiny'"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("rank_deficient"), std::string::npos) << r.message;
}

TEST(NoiseSweep, RmseAtSmallGainsFollowsNoiseLevel) {
  auto config = sweep(0.0);
  config.trials = 20;
  config.sigmas = {1e-3};
  config.k_min = -0.5;
  config.k_max = 0.5;
  config.k_step = 0.5;
  const auto r = ngrc::run_noise_sweep(config, two_threads());
  ASSERT_TRUE(r.ok()) << r.message;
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

TEST(NoiseSweep, GainsBeyondOneFailAndTheBandComesFromTheMetrics) {
  auto config = sweep(0.0);
  config.trials = 5;
  config.sigmas = {1e-2};
  config.k_min = 1.2;
  config.k_max = 1.2;
  const auto r = ngrc::run_noise_sweep(config, two_threads());
  EXPECT_EQ(r.levels[0].failures_total, 5);
  EXPECT_EQ(r.levels[0].runs_in_band, 0);
  config.metrics.failure_band = 1.2;
  const auto wide = ngrc::run_noise_sweep(config, two_threads());
  EXPECT_EQ(wide.levels[0].runs_in_band, 5);
  EXPECT_EQ(wide.levels[0].failures_in_band, 5);
}

// The sweep's RMSE is ControlMetrics' window: a window of one iteration i at
// K = 0 is |e_i| = |d_x,i-1|, whose mean over many trials is sigma sqrt(2/pi).
TEST(NoiseSweep, RmseWindowComesFromTheMetrics) {
  auto config = sweep(0.0);
  config.trials = 400;
  config.sigmas = {1e-3};
  config.k_min = config.k_max = 0.0;
  config.metrics.rmse_begin = config.metrics.rmse_end = 80;
  const auto r = ngrc::run_noise_sweep(config, two_threads());
  ASSERT_TRUE(r.ok()) << r.message;
  // s.e. of the mean: sigma sqrt(1 - 2/pi) / sqrt(400) ~ 3 % of the mean.
  EXPECT_NEAR(r.levels[0].rmse[0].mean / (1e-3 * std::sqrt(2.0 / M_PI)), 1.0, 0.12);
}

TEST(NoiseSweep, FailedTrainingIsAFailureNotAFailedRun) {
  auto config = sweep(0.0);
  config.name = "untrainable";
  config.trials = 3;
  config.sigmas = {1e-3};
  config.k_min = config.k_max = 0.0;
  config.training.data.train_points = 2;
  const auto r = ngrc::run_noise_sweep(config, two_threads());
  EXPECT_EQ(r.status, ngrc::ExperimentStatus::failed);
  EXPECT_EQ(r.training_failures, 3);
  EXPECT_NE(r.message.find("noise sweep 'untrainable'"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("3 of 3 trials"), std::string::npos) << r.message;
}

TEST(NoiseSweep, ModelErrorRaisesTheMinimum) {
  auto config = sweep(1.0);
  config.seed_stream = 8;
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

TEST(PredictionSweep, SharpDropThenNoiseLevel) {
  ngrc::PredictionSweepConfig config;
  config.trials = 10;
  config.sigmas = {1e-3};
  config.m_train_min = 3;
  config.m_train_max = 14;
  const auto r = ngrc::run_prediction_sweep(config, two_threads());
  ASSERT_TRUE(r.ok()) << r.message;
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

// One trial of each reading, recomputed here from the core: the dataset of
// the trial's seed, the weights at the alpha the search picked (the search
// is narrowed to [1e-12, 2e-12] without refinement, so the choice barely
// matters), and the test RMSE against noisy targets X_{i+1} (process) or
// against the noise-free F(X_i, u_i) (process_clean_test). The readings
// differ by the noise d_i on the test targets only: clean^2 = mean (p - F)^2
// is the model error alone, far below sigma^2, and noisy^2 = mean
// (p - F - d)^2 is about sigma^2 more.
TEST(PredictionSweep, CleanTestReadingEqualsAnIndependentRecomputation) {
  ngrc::PredictionSweepConfig config;
  config.trials = 1;
  config.sigmas = {1e-3};
  config.m_train_min = config.m_train_max = 14;
  config.seed_stream = 3;
  config.alpha_search.alpha_max = 2e-12;
  config.alpha_search.log10_alpha_min = -12;
  config.alpha_search.include_zero = false;
  config.alpha_search.refine_iterations = 0;
  config.noise = ngrc::NoiseReading::process_clean_test;
  // The paper's escape rule: the dataset the bounds below were set on.
  config.training.on_escape = ngrc::EscapeAction::discard;
  const auto clean = ngrc::run_prediction_sweep(config, two_threads());
  config.noise = ngrc::NoiseReading::process;
  const auto noisy = ngrc::run_prediction_sweep(config, two_threads());
  ASSERT_TRUE(clean.ok() && noisy.ok());

  const auto plant = config.plant.make();
  const auto spec = ngrc::resolve_features(config.features, *plant);
  ngrc::TrainingDataOptions options = config.training;
  options.train_points = 14;
  options.noise_sigma = {1e-3, 1e-3};
  ngrc::Rng rng(ngrc::derive_seed(ngrc::trial_seed(config.seed, 3, 0, 0), {0}));
  const auto data = ngrc::generate_training_data(*plant, spec, options, rng);
  ASSERT_TRUE(data.complete);
  const int m_test = data.test.size();
  ASSERT_EQ(m_test, 50);
  struct Scores {
    double clean = 0.0;  // RMSE against F(X_i, u_i)
    double noisy = 0.0;  // RMSE against X_{i+1}
    double noise = 0.0;  // RMS of d_i on the test targets
  };
  auto scores = [&](double alpha) {
    const auto fit = ngrc::fit_ridge(data.train.features, data.train.targets, alpha);
    EXPECT_TRUE(fit.ok());
    const Eigen::MatrixXd predicted = fit.weights * data.test.features;
    Scores s;
    for (int j = 0; j < m_test; ++j) {
      // Test sample j predicts the state after row 14 + j of the trajectory.
      const auto [seg, i] = data.sample_origin(14 + j);
      const auto& states = data.segments[static_cast<std::size_t>(seg)].states;
      const auto& controls = data.segments[static_cast<std::size_t>(seg)].controls;
      const double f = 1.0 - 1.4 * states(i, 0) * states(i, 0) + states(i, 1) + controls(i, 0);
      s.clean += std::pow(predicted(0, j) - f, 2);
      s.noisy += std::pow(predicted(0, j) - states(i + 1, 0), 2);
      s.noise += std::pow(states(i + 1, 0) - f, 2);
    }
    s.clean = std::sqrt(s.clean / m_test);
    s.noisy = std::sqrt(s.noisy / m_test);
    s.noise = std::sqrt(s.noise / m_test);
    return s;
  };
  const Scores at_clean = scores(clean.points.at(0).alpha.mean);
  const Scores at_noisy = scores(noisy.points.at(0).alpha.mean);
  EXPECT_NEAR(clean.points.at(0).rmse.mean, at_clean.clean, 1e-9 * at_clean.clean);
  EXPECT_NEAR(noisy.points.at(0).rmse.mean, at_noisy.noisy, 1e-9 * at_noisy.noisy);
  EXPECT_LT(at_noisy.clean, 0.5e-3);
  EXPECT_NEAR(at_noisy.noisy * at_noisy.noisy,
              at_noisy.clean * at_noisy.clean + at_noisy.noise * at_noisy.noise,
              0.5 * at_noisy.noise * at_noisy.noise);
}

TEST(PredictionSweep, NothingComputedIsAFailure) {
  ngrc::PredictionSweepConfig config;
  config.name = "escaping";
  config.trials = 2;
  config.sigmas = {1e-3};
  config.m_train_min = config.m_train_max = 10;
  config.training.escape = ngrc::EscapeTest::diverge;
  config.training.escape_bound = 1e-300;  // every trajectory escapes at once
  config.training.max_restarts = 0;
  const auto r = ngrc::run_prediction_sweep(config, two_threads());
  EXPECT_EQ(r.status, ngrc::ExperimentStatus::failed);
  EXPECT_NE(r.message.find("prediction sweep 'escaping'"), std::string::npos) << r.message;
}

}  // namespace
