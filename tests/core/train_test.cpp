// Training end to end (train.hpp): data (Sec. VI A), ridge fit (Appendix),
// the model and its metadata.
#include "ngrc/core/train.hpp"

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::InputError;
using ngrc::TrainOptions;
using ngrc::TrainStatus;

const ngrc::HenonMap kHenon({}, false);

// The Lozi map (Lozi 1978), x' = 1 - a |x| + y + u, y' = b x: piecewise
// linear, so no polynomial represents it.
std::unique_ptr<ngrc::Plant> lozi() {
  return ngrc::make_plant("lozi");
}

void expect_invalid(const TrainOptions& o, const std::string& fragment,
                    const ngrc::Plant& plant = kHenon) {
  try {
    (void)ngrc::train_model(plant, o);
    ADD_FAILURE() << "expected InputError mentioning " << fragment;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(TrainOptions, ValidateNamesTheField) {
  TrainOptions o;
  o.alpha = -1.0;
  expect_invalid(o, "alpha must be finite and >= 0, got -1");
  o.alpha = std::nan("");
  expect_invalid(o, "alpha must be finite and >= 0");
  o = {};
  o.auto_alpha = true;  // no test points to select on
  expect_invalid(o, "alpha auto needs test points");
  o.data.test_points = 5;
  o.alpha_search.alpha_max = -1.0;
  expect_invalid(o, "alpha_max must be > 0");
  o = {};
  o.data.train_points = 0;
  expect_invalid(o, "points (M_train) must be in 1..10000000, got 0");
  o = {};
  o.features.orders = {1};
  expect_invalid(o, "orders [1] must each be in 2..8");
  // The paper's features do not fit the two-input plant.
  expect_invalid({}, "features are for state_dim 2 and control_dim 1, but plant 'henon-mimo'",
                 *ngrc::make_plant("henon-mimo"));
}

TEST(DefaultFeatureSpec, IsThePapersSpecAndOneOutputPerControl) {
  ngrc::FeatureSpec paper;
  paper.state_names = {"x", "y"};  // filled from the plant, like state_dim
  EXPECT_EQ(ngrc::default_feature_spec(kHenon), paper);
  const auto mimo = ngrc::default_feature_spec(*ngrc::make_plant("henon-mimo"));
  EXPECT_EQ(mimo.control_dim, 2);
  EXPECT_EQ(mimo.outputs, (std::vector<int>{0, 1}));
  EXPECT_EQ(mimo.observed, (std::vector<int>{0, 1}));
  EXPECT_EQ(mimo.orders, (std::vector<int>{2}));
}

// A plant without controls (here a flow from equations) can only be
// forecast, so every component is predicted and the spec validates.
TEST(DefaultFeatureSpec, APlantWithoutControlsPredictsEveryComponent) {
  ngrc::PlantSpec lorenz;
  lorenz.equations = {"x = s*(y - x)", "y = x*(r - z) - y", "z = x*y - q*z"};
  lorenz.continuous_time = true;
  lorenz.parameters = {{"s", 10.0}, {"r", 28.0}, {"q", 8.0 / 3.0}, {"dt", 0.025}};
  const auto spec = ngrc::default_feature_spec(*ngrc::make_plant(lorenz));
  EXPECT_EQ(spec.control_dim, 0);
  EXPECT_EQ(spec.outputs, (std::vector<int>{0, 1, 2}));
  EXPECT_NO_THROW(spec.validate());
}

TEST(TrainModel, PaperDefaultsLearnHenonExactlyAndRecordTheRun) {
  TrainOptions o;
  o.seed = 7;
  o.data.test_points = 50;
  const auto r = ngrc::train_model(kHenon, o);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  ASSERT_TRUE(r.model.has_value());
  Eigen::RowVectorXd exact(7);
  exact << 1.0, 1.0, 0.0, 1.0, -1.4, 0.0, 0.0;
  EXPECT_EIGEN_NEAR(r.model->weights(), exact, 1e-13);
  EXPECT_EQ(r.model->feature_names(),
            (std::vector<std::string>{"u", "c", "x", "y", "x^2", "x*y", "y^2"}));
  ASSERT_TRUE(r.test_rmse.has_value());
  EXPECT_LT(*r.test_rmse, 1e-14);
  EXPECT_EQ(*r.test_rmse,
            ngrc::prediction_rmse(r.fit.weights, r.data.test.features, r.data.test.targets));
  const auto& info = r.model->info();
  EXPECT_EQ(info.plant.name, "henon");
  EXPECT_EQ(info.seed, 7U);
  EXPECT_EQ(info.train_points, 10);
  EXPECT_EQ(info.test_points, 50);
  EXPECT_EQ(info.sigma_u, 0.1);
  EXPECT_EQ(info.alpha, 0.0);
  EXPECT_EQ(info.alpha_mode, "fixed");
  EXPECT_EQ(info.rank, 7);
  EXPECT_EQ(info.plant.parameters.at("a"), 1.4);
  EXPECT_EQ(info.condition_number, r.fit.condition_number);
  EXPECT_NE(r.brief_report().find("trained"), std::string::npos);
}

TEST(TrainModel, AutoAlphaOnCleanDataKeepsTheExactModel) {
  TrainOptions o;
  o.auto_alpha = true;
  o.data.test_points = 50;
  const auto r = ngrc::train_model(kHenon, o);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  EXPECT_EQ(r.model->info().alpha_mode, "auto");
  EXPECT_LT(*r.test_rmse, 1e-13);
}

TEST(TrainModel, TooFewPointsIsARankDeficientStatus) {
  TrainOptions o;
  o.data.train_points = 6;  // 6 samples, 7 features
  const auto r = ngrc::train_model(kHenon, o);
  EXPECT_EQ(r.status, TrainStatus::rank_deficient);
  EXPECT_FALSE(r.model.has_value());
  EXPECT_EQ(r.fit.rank, 6);
  EXPECT_NE(r.brief_report().find("rank 6"), std::string::npos) << r.brief_report();
  EXPECT_EQ(ngrc::to_string(TrainStatus::rank_deficient), "rank_deficient");
}

TEST(TrainModel, EscapingEveryTimeIsAStatus) {
  TrainOptions o;
  o.data.sigma_u = 10.0;
  o.data.max_restarts = 5;
  const auto r = ngrc::train_model(kHenon, o);
  EXPECT_EQ(r.status, TrainStatus::escaped);
  EXPECT_FALSE(r.model.has_value());
  EXPECT_NE(r.brief_report().find("escaped"), std::string::npos);
}

// ---- rank deficiency ----------------------------------------------------------

// Taps over x and y of the Henon map: y_i = b x_{i-1} exactly, so column y
// is b times column x[-1] (and every monomial with y is b times one with
// x[-1]). More points do not help; the report names the relation.
TEST(TrainModel, StructuralRankDeficiencyNamesTheCollinearFeatures) {
  TrainOptions o;
  o.features.taps = 2;  // observed x, y: u, c, x, y, x[-1], y[-1], 10 quadratics
  o.data.train_points = 200;
  const auto r = ngrc::train_model(kHenon, o);
  ASSERT_EQ(r.status, TrainStatus::rank_deficient);
  ASSERT_FALSE(r.collinear.empty());
  EXPECT_EQ(r.collinear[0], "y = 0.3 * x[-1]");
  EXPECT_EQ(static_cast<int>(r.collinear.size()), 16 - r.fit.rank);
  const std::string report = r.brief_report();
  EXPECT_NE(report.find("collinear"), std::string::npos) << report;
  EXPECT_NE(report.find("y = 0.3 * x[-1]"), std::string::npos) << report;
  EXPECT_EQ(report.find("more points"), std::string::npos) << report;
  EXPECT_EQ(report.find("use at least"), std::string::npos) << report;
  // Every relation holds on the data.
  const auto names = o.features.feature_names(kHenon.state_names());
  for (const auto& rel : r.fit.relations) {
    Eigen::RowVectorXd lhs = r.data.train.features.row(rel.feature);
    for (const auto& [j, c] : rel.terms) lhs -= c * r.data.train.features.row(j);
    EXPECT_LT(lhs.cwiseAbs().maxCoeff(), 1e-12) << rel.describe(names);
  }
}

TEST(TrainModel, TooFewPointsAsksForMorePoints) {
  TrainOptions o;
  o.data.train_points = 6;  // 6 samples, 7 features
  const auto r = ngrc::train_model(kHenon, o);
  ASSERT_EQ(r.status, TrainStatus::rank_deficient);
  EXPECT_TRUE(r.collinear.empty());
  EXPECT_NE(r.brief_report().find("only 6 training points; use at least 7 points or alpha > 0"),
            std::string::npos)
      << r.brief_report();
}

// ---- model quality ---------------------------------------------------------------

TEST(TrainModel, AnExactModelHasRoundingLevelNrmse) {
  TrainOptions o;
  o.data.train_points = 100;
  o.data.test_points = 100;
  const auto r = ngrc::train_model(kHenon, o);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  ASSERT_TRUE(r.train_nrmse && r.test_nrmse);
  EXPECT_LT(r.train_nrmse->pooled, 1e-14);
  EXPECT_LT(r.test_nrmse->pooled, 1e-14);
  ASSERT_EQ(r.test_nrmse->per_output.size(), 1U);
  EXPECT_NEAR(r.test_nrmse->per_output[0], r.test_nrmse->pooled, 1e-30);  // one output
  EXPECT_FALSE(r.warning.has_value()) << *r.warning;
  ASSERT_TRUE(r.model->info().train_nrmse && r.model->info().test_nrmse);
  EXPECT_EQ(*r.model->info().test_nrmse, r.test_nrmse->pooled);
  EXPECT_NE(r.brief_report().find("test nrmse"), std::string::npos);
  // The model file keeps them.
  const auto back = ngrc::Model::from_json(r.model->to_json(), "model");
  EXPECT_EQ(back.info().train_nrmse, r.model->info().train_nrmse);
  EXPECT_EQ(back.info().test_nrmse, r.model->info().test_nrmse);
}

TEST(TrainModel, LoziWithMonomialsOnlyWarns) {
  const auto plant = lozi();
  TrainOptions o;
  o.features = ngrc::default_feature_spec(*plant);
  o.data.train_points = 200;
  o.data.test_points = 200;
  const auto r = ngrc::train_model(*plant, o);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  ASSERT_TRUE(r.warning.has_value()) << r.brief_report();
  EXPECT_GT(r.test_nrmse->pooled, 10 * o.nrmse_warning);
  EXPECT_NE(r.warning->find("held-out one-step NRMSE"), std::string::npos) << *r.warning;
  EXPECT_NE(r.warning->find("do not represent the system"), std::string::npos) << *r.warning;
  // Without held-out points the training NRMSE alone is conclusive here.
  o.data.test_points = 0;
  const auto no_test = ngrc::train_model(*plant, o);
  ASSERT_TRUE(no_test.warning.has_value());
  EXPECT_NE(no_test.warning->find("training one-step NRMSE"), std::string::npos);
  // The threshold is an option.
  o.data.test_points = 200;
  o.nrmse_warning = 1.0;
  EXPECT_FALSE(ngrc::train_model(*plant, o).warning.has_value());
  o.nrmse_warning = 0.0;
  expect_invalid(o, "nrmse_warning must be finite and > 0, got 0", *plant);
}

TEST(TrainModel, HenonWithThePapersFeaturesDoesNotWarn) {
  TrainOptions o;  // M_train = 10, the paper's features
  o.data.test_points = 50;
  const auto r = ngrc::train_model(kHenon, o);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r.warning.has_value()) << *r.warning;
}

// Process noise sigma_d = 1e-2 leaves a held-out NRMSE of about sigma_d /
// std(x) ~ 0.014 with the exact features: above the default threshold, but
// explained by the noise, so no warning. The noise allowance (train.hpp) has a
// false-alarm probability of at most kWarningFalseAlarm = 1e-6 per model, so
// at most 3e-5 for the 30 models here. M_train = 10 with n = 7 features is
// where the design matters: on the ziggurat stream seeds 1 and 3 give
// held-out NRMSEs of 4.1 and 8.8 times the noise's own (nearly singular Gram
// matrices), which the earlier allowance, 3 sqrt(1 + n / M_train) = 3.9
// times the noise's NRMSE (from n and M_train alone), flagged.
TEST(TrainModel, ProcessNoiseDoesNotWarnSpuriously) {
  for (const double sigma : {1e-4, 1e-2}) {
    for (const int m_train : {10, 30, 1000}) {
      TrainOptions o;
      o.data.train_points = m_train;
      o.data.test_points = 200;
      o.data.noise_sigma = {sigma, sigma};
      for (std::uint64_t seed = 1; seed <= 5; ++seed) {
        o.seed = seed;
        const auto r = ngrc::train_model(kHenon, o);
        ASSERT_TRUE(r.ok()) << r.brief_report();
        EXPECT_FALSE(r.warning.has_value()) << "sigma " << sigma << ", M_train " << m_train
                                            << ", seed " << seed << ": " << *r.warning;
        if (sigma == 1e-2) EXPECT_GT(r.test_nrmse->pooled, o.nrmse_warning);
      }
    }
  }
}

// The noise allowance recomputed from its formula (train.hpp) by other
// means: the eigenvalues nu of G^-1 G_test from Eigen's generalized solver
// (train.cpp uses a column-pivoted QR of the design and a symmetric solver), and the
// Laurent-Massart bound sum b + 2 |b|_2 sqrt(x) + 2 |b|_inf x over the
// weights b_j = sigma^2 (1 + nu_j) for the n largest and sigma^2 for the
// other held-out samples. Both agree to rounding times the condition of G
// (at most ~1e8 here, relative 1e-6). Without test samples every weight is
// sigma^2 (M_train of them).
TEST(TrainModel, TheNoiseAllowanceIsTheBoundOfTheDesign) {
  const double sigma = 1e-2;
  const double x = std::log(1.0 / ngrc::kWarningFalseAlarm);
  auto allowance = [&](const std::vector<double>& b, const Eigen::MatrixXd& y) {
    double sum = 0.0, sum2 = 0.0, top = 0.0;
    for (const double v : b) {
      sum += v;
      sum2 += v * v;
      top = std::max(top, v);
    }
    const double spread = (y.array() - y.mean()).square().sum();
    return std::sqrt((sum + 2.0 * std::sqrt(sum2 * x) + 2.0 * top * x) / spread);
  };
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    TrainOptions o;
    o.data.test_points = 200;
    o.data.noise_sigma = {sigma, sigma};
    o.seed = seed;
    const auto r = ngrc::train_model(kHenon, o);
    ASSERT_TRUE(r.ok());
    const Eigen::MatrixXd& f = r.data.train.features;
    const Eigen::MatrixXd& ft = r.data.test.features;
    const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(
        ft * ft.transpose(), f * f.transpose(), Eigen::EigenvaluesOnly);
    ASSERT_EQ(eig.info(), Eigen::Success);
    std::vector<double> b(200, sigma * sigma);
    for (Eigen::Index j = 0; j < eig.eigenvalues().size(); ++j) {
      b[static_cast<std::size_t>(j)] *= 1.0 + eig.eigenvalues()(j);
    }
    const double expected = allowance(b, r.data.test.targets);
    const double bound = ngrc::nrmse_warning_bound(o, r.data);
    EXPECT_NEAR(bound, expected, 1e-6 * expected) << "seed " << seed;
    EXPECT_GT(bound, o.nrmse_warning);  // the noise term decides here
    EXPECT_LE(r.test_nrmse->pooled, bound);
    // Scored on the training samples.
    ngrc::TrainingData train_only = r.data;
    train_only.test = {};
    const std::vector<double> ones(10, sigma * sigma);
    EXPECT_NEAR(ngrc::nrmse_warning_bound(o, train_only), allowance(ones, r.data.train.targets),
                1e-12 * allowance(ones, r.data.train.targets));
  }
  // Fewer training points (5) than features (7): the design is rank
  // deficient, the noise's effect on the weights unbounded, so no warning.
  {
    TrainOptions o;
    o.data.train_points = 5;
    o.data.test_points = 50;
    o.data.noise_sigma = {sigma, sigma};
    o.alpha = 1e-6;
    const auto r = ngrc::train_model(kHenon, o);
    ASSERT_TRUE(r.ok()) << r.brief_report();
    EXPECT_EQ(ngrc::nrmse_warning_bound(o, r.data), std::numeric_limits<double>::infinity());
    EXPECT_FALSE(r.warning.has_value()) << r.brief_report();
  }
  // No noise: the threshold alone.
  TrainOptions o;
  o.data.test_points = 50;
  const auto r = ngrc::train_model(kHenon, o);
  EXPECT_EQ(ngrc::nrmse_warning_bound(o, r.data), o.nrmse_warning);
}

// The allowance follows the noise, not a missing term: Lozi with monomials
// (held-out NRMSE ~0.1) under sigma_d = 1e-3 (allowance ~5e-3 at M_train =
// 200 and 6 features) still warns.
TEST(TrainModel, LoziWithMonomialsWarnsUnderProcessNoise) {
  const auto plant = lozi();
  TrainOptions o;
  o.features = ngrc::default_feature_spec(*plant);
  o.data.train_points = 200;
  o.data.test_points = 200;
  o.data.noise_sigma = {1e-3, 1e-3};
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    o.seed = seed;
    const auto r = ngrc::train_model(*plant, o);
    ASSERT_TRUE(r.ok()) << r.brief_report();
    EXPECT_TRUE(r.warning.has_value()) << "seed " << seed << ": " << r.brief_report();
    EXPECT_LT(ngrc::nrmse_warning_bound(o, r.data), 0.5 * r.test_nrmse->pooled);
  }
}

}  // namespace
