// Training data (Sec. VI A): initial condition uniform in the trapping region,
// u ~ N(0, sigma_u = 0.1), optional noise d, restart on escape, split into
// M_train and M_test samples (O_total,i, Y_{i+1}).
#include "ngrc/core/training_data.hpp"

#include <gtest/gtest.h>
#include <Eigen/Core>
#include <array>
#include <cmath>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/random.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::FeatureSpec;
using ngrc::InputError;
using ngrc::TrainingDataOptions;

const ngrc::HenonMap kHenon({}, false);

// The Henon map of Eq. 16-17, written out here.
Eigen::RowVector2d henon(const Eigen::RowVector2d& p, double u) {
  return {1.0 - 1.4 * p(0) * p(0) + p(1) + u, 0.3 * p(0)};
}

ngrc::TrainingData generate(const TrainingDataOptions& o, std::uint64_t seed,
                            const FeatureSpec& spec = {}) {
  ngrc::Rng rng(seed);
  return ngrc::generate_training_data(kHenon, spec, o, rng);
}

void expect_invalid(const TrainingDataOptions& o, const std::string& fragment,
                    const FeatureSpec& spec = {}) {
  try {
    (void)generate(o, 1, spec);
    ADD_FAILURE() << "expected InputError mentioning " << fragment;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

// ---- error paths ----------------------------------------------------------------

TEST(TrainingDataOptions, ValidateNamesTheField) {
  TrainingDataOptions o;
  o.train_points = 0;
  expect_invalid(o, "points (M_train) must be in 1..10000000, got 0");
  o = {};
  o.test_points = -1;
  expect_invalid(o, "test_points (M_test) must be in 0..10000000, got -1");
  o = {};
  o.sigma_u = -0.1;
  expect_invalid(o, "sigma_u must be finite and >= 0, got -0.1");
  o = {};
  o.sigma_u = std::nan("");
  expect_invalid(o, "sigma_u must be finite and >= 0");
  o = {};
  o.noise_sigma = {0.1};
  expect_invalid(o, "noise needs 2 values (one per state component), got 1");
  o = {};
  o.noise_sigma = {0.1, -1.0};
  expect_invalid(o, "noise sigma must be finite and >= 0, got -1");
  o = {};
  o.noise_sigma = {INFINITY, 0.0};
  expect_invalid(o, "noise sigma must be finite and >= 0");
  o = {};
  o.max_restarts = -1;
  expect_invalid(o, "max_restarts must be in 0..10000000, got -1");
  o = {};
  o.max_restarts = ngrc::kMaxRestarts + 1;
  expect_invalid(o, "max_restarts must be in 0..10000000");
}

// Regression: `ngrc train --test-points 2147483647` (and --points near
// INT_MAX) overflowed the int sum M_train + M_test + warm-up and crashed
// (exit 139). The counts are capped and the arithmetic is 64-bit.
TEST(TrainingDataOptions, CountsNearIntMaxAreRefusedNotACrash) {
  const ngrc::HenonMap plant({}, false);
  const FeatureSpec spec;
  auto expect_refused = [&](TrainingDataOptions o, const std::string& fragment) {
    ngrc::Rng rng(1);
    expect_input_error([&] { (void)ngrc::generate_training_data(plant, spec, o, rng); }, fragment);
  };
  TrainingDataOptions o;
  o.test_points = 2147483647;
  expect_refused(o, "test_points (M_test) must be in 0..10000000, got 2147483647");
  o = {};
  o.train_points = 2147483647;
  expect_refused(o, "points (M_train) must be in 1..10000000, got 2147483647");
  o = {};
  o.train_points = 2147483647 - 5;
  o.test_points = 10;
  expect_refused(o, "got 2147483642");
  o = {};
  o.train_points = ngrc::kMaxTrainPoints + 1;
  expect_refused(o, "points (M_train) must be in 1..");
}

TEST(TrainingDataOptions, TheDatasetSizeIsCappedForWideFeatures) {
  const ngrc::HenonMap plant({}, false);
  FeatureSpec wide;
  wide.taps = 10;
  wide.orders = {2, 3};  // 20 linear inputs: 1 + 1 + 20 + 210 + 1540 features
  TrainingDataOptions o;
  o.train_points = ngrc::kMaxTrainPoints;
  o.test_points = ngrc::kMaxTestPoints;
  expect_input_error([&] { o.validate(plant, wide); },
                     "points (10000000) + test_points (10000000) with");
  // Both counts at their caps with the paper's features fit (2e8 values).
  EXPECT_NO_THROW(o.validate(plant, FeatureSpec{}));
  // The sum is computed in 64 bits: each count alone is in range.
  o.train_points = 2;
  o.test_points = 3;
  EXPECT_NO_THROW(o.validate(plant, wide));
}

TEST(TrainingDataOptions, SpecMustFitThePlant) {
  FeatureSpec spec;
  spec.control_dim = 2;
  expect_invalid({}, "features are for state_dim 2 and control_dim 2, plant 'henon' has 2 and 1",
                 spec);
  spec = {};
  spec.taps = 0;
  expect_invalid({}, "taps (k) must be >= 1", spec);
}

TEST(DatasetFromTrajectory, ShapesAreChecked) {
  const FeatureSpec spec;
  EXPECT_THROW(
      (void)ngrc::dataset_from_trajectory(spec, Eigen::MatrixXd(5, 2), Eigen::MatrixXd(5, 1)),
      InputError);
  EXPECT_THROW(
      (void)ngrc::dataset_from_trajectory(spec, Eigen::MatrixXd(5, 3), Eigen::MatrixXd(4, 1)),
      InputError);
  EXPECT_THROW(
      (void)ngrc::dataset_from_trajectory(spec, Eigen::MatrixXd(5, 2), Eigen::MatrixXd(4, 2)),
      InputError);
}

// ---- the data ------------------------------------------------------------------------

TEST(TrainingData, TrajectoryIsTheControlledHenonMapInsideTheTrappingRegion) {
  TrainingDataOptions o;
  o.train_points = 10;
  o.test_points = 50;
  const auto d = generate(o, 1);
  ASSERT_TRUE(d.complete);
  ASSERT_EQ(d.states.rows(), 61);
  ASSERT_EQ(d.controls.rows(), 60);
  const ngrc::Region region = ngrc::henon_trapping_region();
  for (Eigen::Index i = 0; i < d.states.rows(); ++i) {
    const std::array<double, 2> p{d.states(i, 0), d.states(i, 1)};
    EXPECT_TRUE(region.contains(p)) << "state " << i;
  }
  for (Eigen::Index i = 0; i < d.controls.rows(); ++i) {
    // Noise-free: X_{i+1} = F(X_i, u_i) exactly (same operations).
    EXPECT_EIGEN_NEAR(d.states.row(i + 1), henon(d.states.row(i), d.controls(i, 0)), 1e-15);
  }
}

TEST(TrainingData, SamplesArePaperFeaturesAndNextX) {
  TrainingDataOptions o;
  o.train_points = 10;
  o.test_points = 5;
  const auto d = generate(o, 2);
  ASSERT_EQ(d.train.size(), 10);
  ASSERT_EQ(d.test.size(), 5);
  ASSERT_EQ(d.train.features.rows(), 7);
  ASSERT_EQ(d.train.targets.rows(), 1);
  for (int i = 0; i < 15; ++i) {
    const auto& set = i < 10 ? d.train : d.test;
    const int col = i < 10 ? i : i - 10;
    const double x = d.states(i, 0);
    const double y = d.states(i, 1);
    Eigen::VectorXd expected(7);
    expected << d.controls(i, 0), 1.0, x, y, x * x, x * y, y * y;
    SCOPED_TRACE("sample " + std::to_string(i));
    EXPECT_EIGEN_NEAR(set.features.col(col), expected, 0.0);
    EXPECT_EQ(set.targets(0, col), d.states(i + 1, 0));
  }
}

TEST(TrainingData, PerturbationsAreNormalWithSigmaU) {
  // 300 datasets of 10 points: 3000 draws of u ~ N(0, 0.1^2). The kept
  // perturbations of the chaotic Henon map are conditioned on the trajectory
  // not escaping, which biases them (by about -0.01, measured); a plant that
  // u cannot move (a = b = g = 0: X_1 = (1 + y_0, 0), then (1, 0)) escapes
  // only through its initial condition, independently of u, and so shows the
  // distribution itself.
  const auto inert = ngrc::make_plant("henon", {{"a", 0.0}, {"b", 0.0}, {"g", 0.0}});
  TrainingDataOptions o;
  double sum = 0.0;
  double sum2 = 0.0;
  int n = 0;
  ngrc::Rng rng(5);
  for (int t = 0; t < 300; ++t) {
    const auto d = ngrc::generate_training_data(*inert, {}, o, rng);
    for (Eigen::Index i = 0; i < d.controls.rows(); ++i) {
      sum += d.controls(i, 0);
      sum2 += d.controls(i, 0) * d.controls(i, 0);
      ++n;
    }
  }
  EXPECT_EQ(n, 3000);
  const double mean = sum / n;
  const double var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5.0 * 0.1 / std::sqrt(n));
  EXPECT_NEAR(var, 0.01, 5.0 * 0.01 * std::sqrt(2.0 / n));
}

TEST(TrainingData, ZeroSigmaUGivesNoPerturbation) {
  TrainingDataOptions o;
  o.sigma_u = 0.0;
  const auto d = generate(o, 3);
  EXPECT_EQ(d.controls.cwiseAbs().maxCoeff(), 0.0);
}

TEST(TrainingData, ProcessNoiseIsAddedToEveryComponent) {
  TrainingDataOptions o;
  o.train_points = 400;
  o.sigma_u = 0.0;
  o.noise_sigma = {1e-3, 2e-3};
  const auto d = generate(o, 4);
  ASSERT_TRUE(d.complete);
  Eigen::Vector2d sum2 = Eigen::Vector2d::Zero();
  for (Eigen::Index i = 0; i < d.controls.rows(); ++i) {
    const Eigen::RowVector2d noise = d.states.row(i + 1) - henon(d.states.row(i), 0.0);
    sum2 += noise.cwiseAbs2().transpose();
  }
  const double n = static_cast<double>(d.controls.rows());
  // Sample standard deviation within ~5 standard errors (sigma/sqrt(2n)).
  EXPECT_NEAR(std::sqrt(sum2(0) / n), 1e-3, 5.0 * 1e-3 / std::sqrt(2 * n));
  EXPECT_NEAR(std::sqrt(sum2(1) / n), 2e-3, 5.0 * 2e-3 / std::sqrt(2 * n));
}

TEST(TrainingData, EscapedTrajectoriesRestartFromANewInitialCondition) {
  // sigma_u = 0.5 pushes most trajectories out of the trapping region; the
  // kept one nevertheless stays inside, and the discarded ones are counted.
  TrainingDataOptions o;
  o.sigma_u = 0.5;
  const auto d = generate(o, 6);
  ASSERT_TRUE(d.complete);
  EXPECT_GT(d.restarts, 0);
  const ngrc::Region region = ngrc::henon_trapping_region();
  for (Eigen::Index i = 0; i < d.states.rows(); ++i) {
    const std::array<double, 2> p{d.states(i, 0), d.states(i, 1)};
    EXPECT_TRUE(region.contains(p));
  }
}

TEST(TrainingData, GivingUpIsReportedAsIncomplete) {
  TrainingDataOptions o;
  o.sigma_u = 10.0;  // every trajectory escapes
  o.max_restarts = 3;
  const auto d = generate(o, 7);
  EXPECT_FALSE(d.complete);
  EXPECT_EQ(d.restarts, 4);
  EXPECT_EQ(d.train.size(), 0);
}

TEST(TrainingData, SameSeedGivesBitIdenticalData) {
  TrainingDataOptions o;
  o.test_points = 20;
  o.noise_sigma = {1e-4, 1e-4};
  const auto a = generate(o, 99);
  const auto b = generate(o, 99);
  const auto c = generate(o, 100);
  EXPECT_EQ(a.states, b.states);
  EXPECT_EQ(a.controls, b.controls);
  EXPECT_EQ(a.train.features, b.train.features);
  EXPECT_EQ(a.test.targets, b.test.targets);
  EXPECT_NE(a.states, c.states);
}

TEST(TrainingData, DelayTapsSpendTheirWarmupBeforeTheFirstSample) {
  // Observe x only, k = 2 taps: the first sample is (u_1, c, x_1, x_0, ...)
  // with target x_2.
  FeatureSpec spec;
  spec.observed = {0};
  spec.taps = 2;
  TrainingDataOptions o;
  o.train_points = 10;
  const auto d = generate(o, 8, spec);
  ASSERT_TRUE(d.complete);
  ASSERT_EQ(d.states.rows(), 12);
  ASSERT_EQ(d.train.size(), 10);
  for (int j = 0; j < 10; ++j) {
    const int i = j + 1;
    const double x = d.states(i, 0);
    const double xm = d.states(i - 1, 0);
    Eigen::VectorXd expected(7);
    expected << d.controls(i, 0), 1.0, x, xm, x * x, x * xm, xm * xm;
    EXPECT_EIGEN_NEAR(d.train.features.col(j), expected, 0.0);
    EXPECT_EQ(d.train.targets(0, j), d.states(i + 1, 0));
    // Why two taps of x suffice: y_i = b x_{i-1} on the noise-free plant.
    EXPECT_DOUBLE_EQ(d.states(i, 1), 0.3 * xm);
  }
}

TEST(DatasetFromTrajectory, SamplesStartOnceTheDelayLineIsFull) {
  FeatureSpec spec;
  spec.taps = 3;
  spec.skip = 2;  // history length 5: four warm-up steps
  Eigen::MatrixXd states(7, 2);
  Eigen::MatrixXd controls(6, 1);
  for (int i = 0; i < 7; ++i) states.row(i) << 0.1 * i, -0.1 * i;
  for (int i = 0; i < 6; ++i) controls(i, 0) = 10.0 + i;
  const auto data = ngrc::dataset_from_trajectory(spec, states, controls);
  ASSERT_EQ(data.size(), 2);
  // Sample 0 is iteration 4: taps x_4, x_2, x_0.
  EXPECT_EQ(data.features(0, 0), 14.0);
  EXPECT_DOUBLE_EQ(data.features(2, 0), 0.4);
  EXPECT_DOUBLE_EQ(data.features(4, 0), 0.2);
  EXPECT_DOUBLE_EQ(data.features(6, 0), 0.0);
  EXPECT_DOUBLE_EQ(data.targets(0, 0), 0.5);
  EXPECT_DOUBLE_EQ(data.targets(0, 1), 0.6);
  // Too short for one sample: an empty dataset, not an error.
  EXPECT_EQ(ngrc::dataset_from_trajectory(spec, states.topRows(4), controls.topRows(3)).size(), 0);
}

}  // namespace
