// Each experiment kind at reduced trials, with tolerance bands from the maths
// (an exactly learned model gives e_{i+1} = K e_i + d_x,i, Eq. 10 plus
// noise), exact values recomputed independently, and the failures a caller
// must see.
#include "ngrc/experiments/experiments.hpp"

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdint>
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

// The eigenvalues nu_j of G^-1 G_test of a dataset (G = O O^T of its training
// design, G_test of its held-out one), ascending. Given the designs, the
// held-out residuals of a least-squares fit under process noise sigma are
// N(0, sigma^2 (I + O_t^T G^-1 O_t)) (train.hpp), so M_test MSE / sigma^2 =
// sum_j (1 + nu_j) z_j^2 + chi^2 with M_test - n degrees of freedom, and the
// error against the noise-free targets M_test clean^2 / sigma^2 = sum_j nu_j
// z_j^2 (z_j i.i.d. N(0, 1)). First order: the samples of one trajectory
// depend on the earlier noise.
Eigen::VectorXd leverage_eigenvalues(const ngrc::TrainingData& d) {
  const Eigen::MatrixXd& f = d.train.features;
  const Eigen::MatrixXd& ft = d.test.features;
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(
      ft * ft.transpose(), f * f.transpose(), Eigen::EigenvaluesOnly);
  EXPECT_EQ(eig.info(), Eigen::Success);
  return eig.eigenvalues().cwiseMax(0.0);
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
  // The upper bound, from the trials' own designs (leverage_eigenvalues): the
  // alpha search includes alpha = 0, so a trial's RMSE is at most the least
  // squares one, sqrt(MSE_t), with E MSE_t = sigma^2 (1 + sum nu / M_test) and
  // Var MSE_t = 2 sigma^4 (M_test - n + sum (1 + nu)^2) / M_test^2. E sqrt(X)
  // <= sqrt(E X), and Var sqrt(X) <= Var X / E X (since (sqrt X - sqrt m)^2 =
  // (X - m)^2 / (sqrt X + sqrt m)^2). The mean of the T = 10 trials is then
  // below mu + 3 se, mu = mean_t sqrt(E MSE_t), se^2 = sum_t Var_t / T^2. The
  // nu carry the heavy tail: M_train = 14 is twice the 7 weights, and a trial
  // with a nearly singular design gives several sigma.
  const double sigma = 1e-3;
  const auto plant = config.plant.make();
  const auto spec = ngrc::resolve_features(config.features, *plant);
  double mu = 0.0;
  double var = 0.0;
  for (int t = 0; t < config.trials; ++t) {
    ngrc::TrainingDataOptions options = config.training;
    options.train_points = 14;
    options.noise_sigma = {sigma, sigma};
    // Grid point (sigma 0, M_train 14) is 14 - m_train_min.
    ngrc::Rng rng(ngrc::derive_seed(
        ngrc::trial_seed(config.seed, config.seed_stream, 14 - 3, static_cast<std::uint64_t>(t)),
        {0}));
    const auto data = ngrc::generate_training_data(*plant, spec, options, rng);
    ASSERT_TRUE(data.complete);
    const Eigen::VectorXd nu = leverage_eigenvalues(data);
    const double m_test = data.test.size();
    const double n = static_cast<double>(nu.size());
    const double mse = sigma * sigma * (1.0 + nu.sum() / m_test);
    const double mse_var = 2.0 * std::pow(sigma, 4) *
                           (m_test - n + (1.0 + nu.array()).square().sum()) / (m_test * m_test);
    mu += std::sqrt(mse) / config.trials;
    var += mse_var / mse / (config.trials * config.trials);
  }
  EXPECT_LT(many->rmse.mean, mu + 3.0 * std::sqrt(var)) << "mu " << mu << ", se " << std::sqrt(var);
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
  // The clean reading is the model error alone: M_test clean^2 / sigma^2 =
  // sum_j nu_j z_j^2 given the designs (leverage_eigenvalues; the fit's alpha
  // <= 2e-12 only shrinks the noise's part). Laurent & Massart (2000, Lemma
  // 1): P(sum nu_j z_j^2 > sum nu + 2 |nu|_2 sqrt(x) + 2 max nu x) <= e^-x;
  // x = ln 1e6. The ridge's own bias alpha (G + alpha)^-1 W adds at most
  // alpha |G^-1|_2 |W|_2 sqrt(max eig G_test / M_test) to the RMS.
  {
    const double sigma = 1e-3;
    const Eigen::VectorXd nu = leverage_eigenvalues(data);
    const double x = std::log(1e6);
    const double tail = nu.sum() + 2.0 * nu.norm() * std::sqrt(x) + 2.0 * nu.maxCoeff() * x;
    const Eigen::MatrixXd& f = data.train.features;
    const Eigen::MatrixXd& ft = data.test.features;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> g(f * f.transpose(),
                                                           Eigen::EigenvaluesOnly);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> gt(ft * ft.transpose(),
                                                            Eigen::EigenvaluesOnly);
    const auto fit = ngrc::fit_ridge(data.train.features, data.train.targets, 0.0);
    const double bias = noisy.points.at(0).alpha.mean / g.eigenvalues().minCoeff() *
                        fit.weights.norm() * std::sqrt(gt.eigenvalues().maxCoeff() / m_test);
    const double bound = sigma * std::sqrt(tail / m_test) + bias;
    EXPECT_LT(at_noisy.clean, bound) << "sum nu " << nu.sum() << ", bias " << bias;
  }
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
