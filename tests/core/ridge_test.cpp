// Ridge regression (Appendix): W = Y O^T (O O^T + alpha I)^{-1}.
#include "ngrc/core/ridge.hpp"

#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/pivoted_qr.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/training_data.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::FitStatus;
using ngrc::InputError;

Eigen::MatrixXd gaussian(int rows, int cols, std::uint64_t seed) {
  ngrc::Rng rng(seed);
  Eigen::MatrixXd m(rows, cols);
  for (int c = 0; c < cols; ++c) {
    for (int r = 0; r < rows; ++r) m(r, c) = rng.normal();
  }
  return m;
}

// The Henon map written in the paper's features u, c, x, y, x^2, xy, y^2:
// x_{i+1} = g u + 1 + y - a x^2 (Eq. 16).
Eigen::RowVectorXd henon_weights(double a = 1.4, double g = 1.0) {
  Eigen::RowVectorXd w(7);
  w << g, 1.0, 0.0, 1.0, -a, 0.0, 0.0;
  return w;
}

ngrc::TrainingData henon_data(int train, int test, std::uint64_t seed,
                              std::vector<double> noise = {}) {
  const ngrc::HenonMap plant({}, false);
  ngrc::TrainingDataOptions o;
  o.train_points = train;
  o.test_points = test;
  o.noise_sigma = std::move(noise);
  ngrc::Rng rng(seed);
  return ngrc::generate_training_data(plant, ngrc::FeatureSpec{}, o, rng);
}

// ---- error paths ----------------------------------------------------------------

TEST(RidgeErrors, AlphaMustBeFiniteAndNonNegative) {
  const Eigen::MatrixXd o = gaussian(3, 5, 1);
  const Eigen::MatrixXd y = gaussian(1, 5, 2);
  for (double alpha : {-1e-12, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    try {
      (void)ngrc::fit_ridge(o, y, alpha);
      ADD_FAILURE() << "alpha " << alpha;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("alpha must be finite and >= 0"), std::string::npos);
    }
  }
}

TEST(RidgeErrors, MismatchedSampleCountsThrow) {
  try {
    (void)ngrc::fit_ridge(gaussian(3, 5, 1), gaussian(1, 4, 2), 0.0);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("5 feature columns but 4 target columns"),
              std::string::npos)
        << e.what();
  }
}

TEST(RidgeStatus, NoDataAndNonFiniteAreStatusesNotExceptions) {
  EXPECT_EQ(ngrc::fit_ridge(Eigen::MatrixXd(7, 0), Eigen::MatrixXd(1, 0), 0.0).status,
            FitStatus::no_data);
  Eigen::MatrixXd o = gaussian(3, 5, 1);
  Eigen::MatrixXd y = gaussian(1, 5, 2);
  o(1, 2) = std::nan("");
  auto fit = ngrc::fit_ridge(o, y, 0.0);
  EXPECT_EQ(fit.status, FitStatus::non_finite);
  EXPECT_EQ(fit.weights.size(), 0);
  EXPECT_FALSE(fit.ok());
  o(1, 2) = 0.0;
  y(0, 4) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ngrc::fit_ridge(o, y, 1e-3).status, FitStatus::non_finite);
}

TEST(RidgeStatus, RankDeficientAtAlphaZeroGivesNoWeights) {
  // 5 samples of 7 features: rank 5 < 7, the least-squares solution is not
  // unique (Sec. VI A's "the number of training data points is comparable to
  // the number of learned model parameters").
  const auto data = henon_data(5, 0, 3);
  const auto fit = ngrc::fit_ridge(data.train.features, data.train.targets, 0.0);
  EXPECT_EQ(fit.status, FitStatus::rank_deficient);
  EXPECT_EQ(fit.rank, 5);
  EXPECT_EQ(fit.weights.size(), 0) << "no garbage weights";
  EXPECT_TRUE(std::isinf(fit.condition_number));
  EXPECT_EQ(fit.samples, 5);
  EXPECT_NE(fit.brief_report().find("rank_deficient"), std::string::npos);
  // Ridge regularisation makes the same problem well posed.
  const auto ridge = ngrc::fit_ridge(data.train.features, data.train.targets, 1e-6);
  EXPECT_EQ(ridge.status, FitStatus::ok);
  EXPECT_EQ(ridge.rank, 7);
  EXPECT_EQ(ridge.weights.cols(), 7);
}

TEST(RidgeStatus, CollinearFeaturesAreRankDeficient) {
  // Many samples, but feature 3 is twice feature 1: rank 3 of 4.
  Eigen::MatrixXd o = gaussian(4, 30, 5);
  o.row(3) = 2.0 * o.row(1);
  const auto fit = ngrc::fit_ridge(o, gaussian(2, 30, 6), 0.0);
  EXPECT_EQ(fit.status, FitStatus::rank_deficient);
  EXPECT_EQ(fit.rank, 3);
  EXPECT_EQ(fit.weights.size(), 0);
}

TEST(FitStatusNames, RoundTripAndUnknownThrows) {
  for (FitStatus s :
       {FitStatus::ok, FitStatus::rank_deficient, FitStatus::non_finite, FitStatus::no_data}) {
    EXPECT_EQ(ngrc::enum_from_name<FitStatus>(ngrc::enum_name(s)), s);
  }
  EXPECT_EQ(ngrc::to_string(FitStatus::rank_deficient), "rank_deficient");
  EXPECT_THROW((void)ngrc::enum_from_name<FitStatus>("singular"), InputError);
}

// ---- alpha = 0: exact recovery ------------------------------------------------

TEST(Ridge, AlphaZeroRecoversTheHenonWeightsFromTenPoints) {
  // Appendix + Sec. VI A: M_train = 10 clean points and 7 features; the Henon
  // map lies in the span of the features, so W is exact up to rounding.
  for (std::uint64_t seed : {1ULL, 2ULL, 3ULL, 42ULL}) {
    const auto data = henon_data(10, 0, seed);
    const auto fit = ngrc::fit_ridge(data.train.features, data.train.targets, 0.0);
    ASSERT_EQ(fit.status, FitStatus::ok) << fit.brief_report();
    EXPECT_EQ(fit.rank, 7);
    EXPECT_EQ(fit.samples, 10);
    EXPECT_EQ(fit.alpha, 0.0);
    EXPECT_TRUE(std::isfinite(fit.condition_number));
    EXPECT_GT(fit.condition_number, 1.0);
    EXPECT_EIGEN_NEAR(fit.weights, henon_weights(), 1e-13);
    EXPECT_LT(fit.train_rmse, 1e-14);
    EXPECT_NE(fit.brief_report().find("ok: rank 7/7"), std::string::npos) << fit.brief_report();
  }
}

TEST(Ridge, ConditionNumberIsTheSingularValueRatio) {
  // O^T = U diag(100, 10, 1) V^T with orthonormal U (20 x 3) and V (3 x 3):
  // the 2-norm condition number is kappa_2 = 100 and the rank 3. The fit
  // reports kappa_1 of the QR factor R = Q^T A P, which has the same kappa_2;
  // for n x n matrices kappa_2 / n <= kappa_1 <= n kappa_2.
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr_u(gaussian(20, 3, 7));
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr_v(gaussian(3, 3, 8));
  const Eigen::MatrixXd u = qr_u.householderQ() * Eigen::MatrixXd::Identity(20, 3);
  const Eigen::MatrixXd v = qr_v.householderQ();
  const Eigen::Vector3d s(100.0, 10.0, 1.0);
  const Eigen::MatrixXd ot = u * s.asDiagonal() * v.transpose();
  const Eigen::MatrixXd w_true = gaussian(2, 3, 9);
  const Eigen::MatrixXd y = w_true * ot.transpose();
  const auto fit = ngrc::fit_ridge(ot.transpose(), y, 0.0);
  ASSERT_TRUE(fit.ok());
  EXPECT_EQ(fit.rank, 3);
  EXPECT_GE(fit.condition_number, 100.0 / 3.0);
  EXPECT_LE(fit.condition_number, 100.0 * 3.0);
  EXPECT_EIGEN_NEAR(fit.weights, w_true, 1e-13);
  // With alpha the stacked design [O^T; sqrt(alpha) I] has singular values
  // sqrt(s^2 + alpha).
  const auto ridge = ngrc::fit_ridge(ot.transpose(), y, 3.0);
  ASSERT_TRUE(ridge.ok());
  const double kappa2 = std::sqrt((1e4 + 3.0) / (1.0 + 3.0));
  EXPECT_GE(ridge.condition_number, kappa2 / 3.0);
  EXPECT_LE(ridge.condition_number, kappa2 * 3.0);
}

// ---- alpha > 0: the Appendix formula -------------------------------------------

TEST(Ridge, PositiveAlphaMatchesTheNormalEquations) {
  // A well-conditioned problem, solved here independently through the normal
  // equations of the Appendix: W = Y O^T (O O^T + alpha I)^{-1}.
  const Eigen::MatrixXd o = gaussian(7, 40, 11);
  const Eigen::MatrixXd y = gaussian(2, 40, 12);
  for (double alpha : {1e-8, 1e-3, 0.1, 1.0, 25.0}) {
    const Eigen::MatrixXd gram = o * o.transpose() + alpha * Eigen::MatrixXd::Identity(7, 7);
    const Eigen::MatrixXd expected = gram.ldlt().solve(o * y.transpose()).transpose();
    const auto fit = ngrc::fit_ridge(o, y, alpha);
    ASSERT_TRUE(fit.ok());
    EXPECT_EQ(fit.alpha, alpha);
    EXPECT_EIGEN_NEAR(fit.weights, expected, 1e-13 * expected.cwiseAbs().maxCoeff());
    EXPECT_NEAR(fit.train_rmse, ngrc::prediction_rmse(expected, o, y), 1e-13);
  }
}

TEST(Ridge, PositiveAlphaShrinksTheHenonWeights) {
  // Ridge bias: the weights move away from the exact ones by O(alpha) and the
  // norm of W decreases monotonically in alpha.
  const auto data = henon_data(10, 0, 1);
  double previous = std::numeric_limits<double>::infinity();
  for (double alpha : {1e-10, 1e-6, 1e-2, 1.0}) {
    const auto fit = ngrc::fit_ridge(data.train.features, data.train.targets, alpha);
    ASSERT_TRUE(fit.ok());
    EXPECT_LT(fit.weights.norm(), previous);
    previous = fit.weights.norm();
    EXPECT_GT((fit.weights - henon_weights()).cwiseAbs().maxCoeff(), 1e-3 * alpha);
  }
}

TEST(PredictionRmse, IsTheRootMeanSquareOverOutputsAndSamples) {
  const Eigen::MatrixXd w = Eigen::MatrixXd::Identity(2, 2);
  Eigen::MatrixXd o(2, 2);
  o << 1, 2, 3, 4;
  Eigen::MatrixXd y(2, 2);
  y << 1, 2, 3, 0;  // one residual of 4 among four entries: sqrt(16/4) = 2
  EXPECT_DOUBLE_EQ(ngrc::prediction_rmse(w, o, y), 2.0);
  EXPECT_EQ(ngrc::prediction_rmse(w, Eigen::MatrixXd(2, 0), Eigen::MatrixXd(2, 0)), 0.0);
}

// ---- select_alpha ------------------------------------------------------------------

TEST(SelectAlpha, OptionsAndSizesAreValidated) {
  const auto d = henon_data(10, 5, 1);
  auto run = [&](const ngrc::AlphaSearchOptions& o) {
    return ngrc::select_alpha(d.train.features, d.train.targets, d.test.features, d.test.targets,
                              o);
  };
  ngrc::AlphaSearchOptions o;
  o.alpha_max = 0.0;
  EXPECT_THROW((void)run(o), InputError);
  o = {};
  o.alpha_max = std::nan("");
  EXPECT_THROW((void)run(o), InputError);
  o = {};
  o.log10_alpha_min = 0.0;  // 10^0 = alpha_max
  EXPECT_THROW((void)run(o), InputError);
  o = {};
  o.points_per_decade = 0;
  EXPECT_THROW((void)run(o), InputError);
  o = {};
  o.refine_iterations = -1;
  EXPECT_THROW((void)run(o), InputError);
  EXPECT_THROW((void)ngrc::select_alpha(d.train.features, d.train.targets,
                                        d.test.features.topRows(6), d.test.targets),
               InputError);
  EXPECT_THROW((void)ngrc::select_alpha(d.train.features, d.train.targets, Eigen::MatrixXd(7, 0),
                                        Eigen::MatrixXd(1, 0)),
               InputError);
}

TEST(SelectAlpha, CleanDataNeedNoRegularisation) {
  // Clean Henon data: the exact weights predict the test set to rounding, so
  // alpha = 0 (the unregularised fit) is selected, or an alpha so small that
  // the test RMSE is at rounding level.
  for (std::uint64_t seed : {1ULL, 2ULL, 3ULL}) {
    const auto d = henon_data(10, 50, seed);
    const auto r =
        ngrc::select_alpha(d.train.features, d.train.targets, d.test.features, d.test.targets);
    ASSERT_TRUE(r.fit.ok());
    EXPECT_LT(r.test_rmse, 1e-13) << "alpha " << r.alpha;
    EXPECT_EQ(r.fit.alpha, r.alpha);
    EXPECT_TRUE(r.alpha == 0.0 || r.alpha < 1e-12) << r.alpha;
    EXPECT_EIGEN_NEAR(r.fit.weights, henon_weights(), 1e-11);
  }
}

TEST(SelectAlpha, NoisyDataPickAnAlphaAtLeastAsGoodAsAnyGridValue) {
  // Fig. 3's setting: sigma_d = 1e-3 on both components, M_train = 10,
  // M_test = 50. The selected alpha lies in [0, 1] and its held-out RMSE is no
  // worse than that of any alpha on an independent decade grid, nor alpha = 0.
  for (std::uint64_t seed : {4ULL, 5ULL, 6ULL}) {
    const auto d = henon_data(10, 50, seed, {1e-3, 1e-3});
    const auto r =
        ngrc::select_alpha(d.train.features, d.train.targets, d.test.features, d.test.targets);
    ASSERT_TRUE(r.fit.ok());
    EXPECT_GE(r.alpha, 0.0);
    EXPECT_LE(r.alpha, 1.0);
    EXPECT_NEAR(r.test_rmse, ngrc::prediction_rmse(r.fit.weights, d.test.features, d.test.targets),
                1e-15);
    double best_grid = std::numeric_limits<double>::infinity();
    for (int e = -16; e <= 0; ++e) {
      const auto fit = ngrc::fit_ridge(d.train.features, d.train.targets, std::pow(10.0, e));
      best_grid =
          std::min(best_grid, ngrc::prediction_rmse(fit.weights, d.test.features, d.test.targets));
    }
    const auto zero = ngrc::fit_ridge(d.train.features, d.train.targets, 0.0);
    const double at_zero = ngrc::prediction_rmse(zero.weights, d.test.features, d.test.targets);
    EXPECT_LE(r.test_rmse, best_grid * (1 + 1e-9));
    EXPECT_LE(r.test_rmse, at_zero * (1 + 1e-9));
    // The noise floor: with sigma_d = 1e-3 no model predicts better than
    // ~1e-3, and a sensible one is within a small factor of it.
    EXPECT_GT(r.test_rmse, 3e-4);
    EXPECT_LT(r.test_rmse, 5e-3);
  }
}

TEST(SelectAlpha, TiesGoToTheSmallestAlpha) {
  // Zero test features: every alpha predicts 0 on the test set, so the RMSE is
  // the same for all of them and the least regularised candidate must win.
  const auto d = henon_data(10, 5, 1);
  const Eigen::MatrixXd zero_features = Eigen::MatrixXd::Zero(7, 5);
  const auto r =
      ngrc::select_alpha(d.train.features, d.train.targets, zero_features, d.test.targets);
  EXPECT_EQ(r.alpha, 0.0);
  ngrc::AlphaSearchOptions no_zero;
  no_zero.include_zero = false;
  const auto r2 =
      ngrc::select_alpha(d.train.features, d.train.targets, zero_features, d.test.targets, no_zero);
  EXPECT_DOUBLE_EQ(r2.alpha, 1e-16);
  // A rank-deficient training set cannot use alpha = 0: the smallest grid
  // alpha wins the tie instead.
  const auto few = henon_data(5, 5, 1);
  const auto r3 =
      ngrc::select_alpha(few.train.features, few.train.targets, zero_features, few.test.targets);
  EXPECT_DOUBLE_EQ(r3.alpha, 1e-16);
  EXPECT_TRUE(r3.fit.ok());
}

// ---- one factorisation, many searches --------------------------------------------

// Two results of the alpha search, compared bit for bit (NaN equals NaN).
void expect_same_search(const ngrc::AlphaSearchResult& a, const ngrc::AlphaSearchResult& b,
                        const std::string& what) {
  const auto same = [](double x, double y) { return x == y || (std::isnan(x) && std::isnan(y)); };
  EXPECT_TRUE(same(a.alpha, b.alpha)) << what << ": " << a.alpha << " vs " << b.alpha;
  EXPECT_TRUE(same(a.test_rmse, b.test_rmse))
      << what << ": " << a.test_rmse << " vs " << b.test_rmse;
  EXPECT_EQ(a.fit.status, b.fit.status) << what;
  EXPECT_EQ(a.fit.rank, b.fit.rank) << what;
  EXPECT_TRUE(same(a.fit.condition_number, b.fit.condition_number)) << what;
  EXPECT_TRUE(same(a.fit.train_rmse, b.fit.train_rmse)) << what;
  EXPECT_EQ(a.fit.weights, b.fit.weights) << what;
  EXPECT_EQ(a.fit.relations.size(), b.fit.relations.size()) << what;
}

// The readings of one dataset share a factor (prediction sweeps): every
// search on it must equal a fresh select_alpha, whatever was searched on it
// before, so nothing of one search is left in the factor for the next.
TEST(AlphaSearchFactor, OneFactorServesManySearchesBitForBit) {
  ngrc::AlphaSearchOptions coarse;
  coarse.points_per_decade = 1;
  coarse.refine_iterations = 3;
  ngrc::AlphaSearchOptions no_zero;
  no_zero.include_zero = false;
  const std::vector<ngrc::AlphaSearchOptions> options{{}, coarse, no_zero};
  // Noisy and clean data, and a rank-deficient design (5 points, 7 features).
  const std::vector<ngrc::TrainingData> datasets{henon_data(10, 50, 4, {1e-3, 1e-3}),
                                                 henon_data(10, 50, 5), henon_data(5, 50, 6)};
  for (std::size_t k = 0; k < datasets.size(); ++k) {
    const ngrc::TrainingData& d = datasets[k];
    // Test targets: as drawn, perturbed, and zero test features (a flat RMSE).
    const Eigen::MatrixXd perturbed = d.test.targets + 1e-2 * gaussian(1, 50, 40 + k);
    const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(7, 50);
    const std::vector<std::pair<const Eigen::MatrixXd*, const Eigen::MatrixXd*>> tests{
        {&d.test.features, &d.test.targets}, {&d.test.features, &perturbed}, {&zero, &perturbed}};
    const ngrc::AlphaSearchFactor factor(d.train.features, d.train.targets);
    // Every (test set, options) pair twice, the second pass in reverse.
    for (int pass = 0; pass < 2; ++pass) {
      for (std::size_t i = 0; i < tests.size() * options.size(); ++i) {
        const std::size_t j = pass == 0 ? i : tests.size() * options.size() - 1 - i;
        const auto& [features, targets] = tests[j / options.size()];
        const ngrc::AlphaSearchOptions& o = options[j % options.size()];
        expect_same_search(
            factor.search(*features, *targets, o),
            ngrc::select_alpha(d.train.features, d.train.targets, *features, *targets, o),
            "dataset " + std::to_string(k) + ", case " + std::to_string(j));
      }
    }
  }
}

// A projection of one set of test features serves searches for any test
// targets and options on it (Fig. 3's readings share one): each equals a
// fresh select_alpha, bit for bit, in any order. The paper's 7 features
// (fixed-order kernels) and 20 random features (Eigen's path); the targets
// as drawn, perturbed, with two outputs, and non-finite (fit_ridge's verdict,
// a NaN RMSE).
TEST(AlphaSearchFactor, AProjectionServesSearchesForEveryTargetBitForBit) {
  ngrc::AlphaSearchOptions coarse;
  coarse.points_per_decade = 1;
  coarse.refine_iterations = 3;
  const std::vector<ngrc::AlphaSearchOptions> options{{}, coarse};
  const ngrc::TrainingData d = henon_data(10, 50, 4, {1e-3, 1e-3});
  struct Case {
    Eigen::MatrixXd train_features, train_targets, test_features;
    std::vector<Eigen::MatrixXd> test_targets;
  };
  std::vector<Case> cases;
  cases.push_back({d.train.features,
                   d.train.targets,
                   d.test.features,
                   {d.test.targets, d.test.targets + 1e-2 * gaussian(1, 50, 41)}});
  const Eigen::MatrixXd w = gaussian(2, 20, 42);
  const Eigen::MatrixXd wide_train = gaussian(20, 60, 43);
  const Eigen::MatrixXd wide_test = gaussian(20, 30, 44);
  cases.push_back({wide_train,
                   w * wide_train + 0.3 * gaussian(2, 60, 45),
                   wide_test,
                   {w * wide_test, 0.8 * w * wide_test + 0.1 * gaussian(2, 30, 46)}});
  for (std::size_t k = 0; k < cases.size(); ++k) {
    Case& c = cases[k];
    Eigen::MatrixXd non_finite = c.test_targets.front();
    non_finite(0, 1) = std::numeric_limits<double>::quiet_NaN();
    c.test_targets.push_back(non_finite);
    const ngrc::AlphaSearchFactor factor(c.train_features, c.train_targets);
    const ngrc::AlphaSearchFactor::Projection projection = factor.project(c.test_features);
    for (int pass = 0; pass < 2; ++pass) {
      for (std::size_t i = 0; i < c.test_targets.size() * options.size(); ++i) {
        const std::size_t j = pass == 0 ? i : c.test_targets.size() * options.size() - 1 - i;
        const Eigen::MatrixXd& targets = c.test_targets[j / options.size()];
        const ngrc::AlphaSearchOptions& o = options[j % options.size()];
        const auto expected =
            ngrc::select_alpha(c.train_features, c.train_targets, c.test_features, targets, o);
        expect_same_search(factor.search(projection, targets, o), expected,
                           "case " + std::to_string(k) + ", search " + std::to_string(j));
        if (j / options.size() + 1 == c.test_targets.size()) {
          EXPECT_TRUE(std::isnan(expected.test_rmse));
        } else {
          EXPECT_TRUE(expected.fit.ok());
        }
      }
    }
  }
}

TEST(AlphaSearchFactor, AProjectionIsCheckedAgainstItsFactorAndTargets) {
  const auto d = henon_data(10, 5, 1);
  const ngrc::AlphaSearchFactor factor(d.train.features, d.train.targets);
  const ngrc::AlphaSearchFactor other(d.train.features, d.train.targets);
  const ngrc::AlphaSearchFactor::Projection projection = factor.project(d.test.features);
  try {
    (void)other.search(projection, d.test.targets);
    ADD_FAILURE() << "a projection of another factor was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "AlphaSearchFactor::search: the projection is of another factor");
  }
  const std::string sizes = "alpha search: training and test matrices have inconsistent sizes";
  for (const Eigen::MatrixXd& targets : {Eigen::MatrixXd(d.test.targets.leftCols(4)),
                                         Eigen::MatrixXd(Eigen::MatrixXd::Zero(2, 5))}) {
    try {
      (void)factor.search(projection, targets);
      ADD_FAILURE() << "test targets of " << targets.rows() << " x " << targets.cols()
                    << " were accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.what(), sizes);
    }
  }
  const Eigen::MatrixXd six_rows = d.test.features.topRows(6);
  try {
    (void)factor.project(six_rows);
    ADD_FAILURE() << "test features of 6 rows were accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.what(), sizes);
  }
  const Eigen::MatrixXd none(7, 0);
  try {
    (void)factor.project(none);
    ADD_FAILURE() << "test features without a sample were accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "alpha search: needs at least one test sample");
  }
  ngrc::AlphaSearchOptions o;
  o.points_per_decade = 0;
  EXPECT_THROW((void)factor.search(projection, d.test.targets, o), InputError);
}

TEST(AlphaSearchFactor, NonFiniteTrainingDataGiveFitRidgesStatusOnEverySearch) {
  auto d = henon_data(10, 5, 1);
  d.train.features(2, 3) = std::numeric_limits<double>::infinity();
  const ngrc::AlphaSearchFactor factor(d.train.features, d.train.targets);
  for (int i = 0; i < 2; ++i) {
    const auto r = factor.search(d.test.features, d.test.targets);
    EXPECT_EQ(r.fit.status, FitStatus::non_finite);
    EXPECT_TRUE(std::isnan(r.test_rmse));
  }
}

TEST(AlphaSearchFactor, SizesAndOptionsAreValidated) {
  const auto d = henon_data(10, 5, 1);
  const Eigen::MatrixXd short_targets = d.train.targets.leftCols(9);
  try {
    const ngrc::AlphaSearchFactor bad(d.train.features, short_targets);
    ADD_FAILURE() << "mismatched training sizes were accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("training features (7 x 10) and targets (1 x 9)"),
              std::string::npos)
        << e.what();
  }
  const ngrc::AlphaSearchFactor factor(d.train.features, d.train.targets);
  EXPECT_THROW((void)factor.search(d.test.features.topRows(6), d.test.targets), InputError);
  EXPECT_THROW((void)factor.search(d.test.features, Eigen::MatrixXd(2, 5)), InputError);
  EXPECT_THROW((void)factor.search(d.test.features, d.test.targets.leftCols(4)), InputError);
  EXPECT_THROW((void)factor.search(Eigen::MatrixXd(7, 0), Eigen::MatrixXd(1, 0)), InputError);
  ngrc::AlphaSearchOptions o;
  o.points_per_decade = 0;
  EXPECT_THROW((void)factor.search(d.test.features, d.test.targets, o), InputError);
  // The factor refers to its training data: temporaries do not compile.
  static_assert(
      !std::is_constructible_v<ngrc::AlphaSearchFactor, Eigen::MatrixXd, const Eigen::MatrixXd&>);
  static_assert(
      !std::is_constructible_v<ngrc::AlphaSearchFactor, const Eigen::MatrixXd&, Eigen::MatrixXd>);
  static_assert(
      std::is_constructible_v<ngrc::AlphaSearchFactor, Eigen::MatrixXd&, const Eigen::MatrixXd&>);
}

// ---- the alpha search on large designs ------------------------------------------------

// select_alpha takes fit_ridge's blocked path (R streamed, no copy of the
// design) from kBlockedFitValues on. The same least-squares problem just
// below the threshold (64 x 16383) and just above it (the same samples plus
// one zero sample, a zero row of the design that changes neither R nor
// Q^T Y^T) must give the same search: test RMSE to 1e-12 (rounding, kappa
// ~ 1), alpha to 1e-5 (the optimum of a smooth bowl located from RMSEs equal
// to rounding), weights to 1e-12 of those of the pivoted fit at the same
// alpha. The test targets are 0.8 times the
// training relation, so shrinkage helps and the optimum is an interior
// alpha > 0; with test targets of the same relation and no noise, alpha = 0
// wins over a grid from 0.1 and the fit is fit_ridge's (the blocked fit
// above), bit for bit.
TEST(SelectAlphaLarge, TheBlockedPathAgreesWithThePivotedOneAtTheThreshold) {
  constexpr int kN = 64;
  const int below = static_cast<int>(ngrc::kBlockedFitValues / kN) - 1;
  const Eigen::MatrixXd features = gaussian(kN, below, 5);
  const Eigen::RowVectorXd w = gaussian(1, kN, 6);
  const Eigen::MatrixXd noise = 0.5 * gaussian(1, below, 7);
  const Eigen::MatrixXd targets = w * features + noise;
  Eigen::MatrixXd features_up = Eigen::MatrixXd::Zero(kN, below + 1);
  Eigen::MatrixXd targets_up = Eigen::MatrixXd::Zero(1, below + 1);
  features_up.leftCols(below) = features;
  targets_up.leftCols(below) = targets;
  ASSERT_LT(features.size(), ngrc::kBlockedFitValues);
  ASSERT_GE(features_up.size(), ngrc::kBlockedFitValues);
  const Eigen::MatrixXd test_features = gaussian(kN, 50, 8);

  // The optimum shrinks by 0.8: alpha ~ sigma^2 / 4 ~ M / 4.
  ngrc::AlphaSearchOptions options;
  options.alpha_max = 1e6;
  const Eigen::MatrixXd shrunk = 0.8 * w * test_features;
  const auto a = ngrc::select_alpha(features, targets, test_features, shrunk, options);
  const auto b = ngrc::select_alpha(features_up, targets_up, test_features, shrunk, options);
  ASSERT_TRUE(a.fit.ok());
  ASSERT_TRUE(b.fit.ok());
  EXPECT_GT(a.alpha, 10.0);
  EXPECT_LT(a.alpha, 1e6);
  EXPECT_NEAR(b.alpha, a.alpha, 1e-5 * a.alpha);
  EXPECT_NEAR(b.test_rmse, a.test_rmse, 1e-12 * a.test_rmse);
  // The alphas differ at the golden section's last bracket (~1e-8), which
  // moves W by that times dW/dlog(alpha) ~ |W|: compare b's weights with the
  // pivoted fit at b's own alpha instead (rounding, kappa ~ 1).
  const auto at_b = ngrc::fit_ridge(features, targets, b.alpha);
  EXPECT_LT((b.fit.weights - at_b.weights).cwiseAbs().maxCoeff(),
            1e-12 * at_b.weights.cwiseAbs().maxCoeff());
  EXPECT_EQ(b.fit.rank, kN);
  EXPECT_EQ(b.fit.samples, below + 1);
  // One blocked factor searched twice (other targets first): the second
  // search is select_alpha's, bit for bit.
  const ngrc::AlphaSearchFactor factor(features_up, targets_up);
  (void)factor.search(test_features, w * test_features, options);
  expect_same_search(factor.search(test_features, shrunk, options), b, "blocked factor");

  const Eigen::MatrixXd exact = w * features;
  Eigen::MatrixXd exact_up = Eigen::MatrixXd::Zero(1, below + 1);
  exact_up.leftCols(below) = exact;
  const Eigen::MatrixXd exact_test = w * test_features;
  // Exact targets: alpha = 0 predicts the test set to rounding. Among alphas
  // near rounding level a tiny alpha can tie or beat it by rounding, so the
  // grid starts at 0.1 here, where shrinkage costs far more than rounding:
  // alpha = 0 must win, and its fit is fit_ridge's blocked fit.
  ngrc::AlphaSearchOptions coarse;
  coarse.log10_alpha_min = -1.0;
  const auto c = ngrc::select_alpha(features_up, exact_up, test_features, exact_test, coarse);
  const auto direct = ngrc::fit_ridge(features_up, exact_up, 0.0);
  ASSERT_EQ(c.alpha, 0.0);
  EXPECT_TRUE((c.fit.weights.array() == direct.weights.array()).all());
  EXPECT_EQ(c.fit.condition_number, direct.condition_number);
  EXPECT_EQ(c.fit.train_rmse, direct.train_rmse);
  EXPECT_LT((c.fit.weights - w).cwiseAbs().maxCoeff(), 1e-13);
}

// design_r_factor: R is upper triangular with R^T R = O O^T, to rounding
// (|R^T R - O O^T| <= c M eps |O|^2 for a backward-stable QR), over one
// block (M = 50) and over several (M = 5000: blocks of 1024 rows).
TEST(DesignRFactor, IsTheTriangularFactorOfTheGramMatrix) {
  for (int m : {50, 5000}) {
    SCOPED_TRACE(m);
    const Eigen::MatrixXd o = gaussian(7, m, 11);
    const Eigen::MatrixXd r = ngrc::design_r_factor(o);
    ASSERT_EQ(r.rows(), 7);
    ASSERT_EQ(r.cols(), 7);
    EXPECT_TRUE((r.triangularView<Eigen::StrictlyLower>().toDenseMatrix().array() == 0.0).all());
    const Eigen::MatrixXd gram = o * o.transpose();
    const double scale = o.squaredNorm();
    EXPECT_LT((r.transpose() * r - gram).cwiseAbs().maxCoeff(),
              10.0 * m * std::numeric_limits<double>::epsilon() * scale);
    // The tolerance is not vacuous: the Gram diagonal is O(M), about M.
    EXPECT_GT(gram.diagonal().minCoeff(), 0.5 * m);
  }
}

// ---- collinear features --------------------------------------------------------

// Features 0..4 with row 3 = 2.5 row 1 - row 0 and row 4 = 0: two relations,
// each expressing its earliest feature through later ones, found even when
// the rows differ in scale by 1e6.
TEST(CollinearFeatures, NamesTheExactRelations) {
  Eigen::MatrixXd o = gaussian(5, 40, 21);
  o.row(0) *= 1e-3;
  o.row(2) *= 1e3;
  o.row(3) = 2.5 * o.row(1) - o.row(0);
  o.row(4).setZero();
  const Eigen::MatrixXd y = gaussian(1, 40, 22);
  const auto fit = ngrc::fit_ridge(o, y, 0.0);
  ASSERT_EQ(fit.status, FitStatus::rank_deficient);
  EXPECT_EQ(fit.rank, 3);
  ASSERT_EQ(fit.relations.size(), 2U);
  // Row echelon over the pivots 0 and 4: f0 = 2.5 f1 - f3, and f4 = 0.
  const auto& r0 = fit.relations[0];
  EXPECT_EQ(r0.feature, 0);
  ASSERT_EQ(r0.terms.size(), 2U);
  EXPECT_EQ(r0.terms[0].first, 1);
  EXPECT_NEAR(r0.terms[0].second, 2.5, 1e-9);  // f0 is 1e-3 of f1, f3: cancellation
  EXPECT_EQ(r0.terms[1].first, 3);
  EXPECT_NEAR(r0.terms[1].second, -1.0, 1e-9);
  EXPECT_EQ(fit.relations[1].feature, 4);
  EXPECT_TRUE(fit.relations[1].terms.empty());
  const std::vector<std::string> names{"a", "b", "c", "d", "e"};
  EXPECT_EQ(r0.describe(names), "a = 2.5 * b - 1 * d");
  EXPECT_EQ(fit.relations[1].describe(names), "e = 0");
  EXPECT_EQ(r0.describe({}), "feature 0 = 2.5 * feature 1 - 1 * feature 3");
}

TEST(CollinearFeatures, FewerSamplesThanFeaturesNameNoRelation) {
  const auto fit = ngrc::fit_ridge(gaussian(7, 6, 23), gaussian(1, 6, 24), 0.0);
  ASSERT_EQ(fit.status, FitStatus::rank_deficient);
  EXPECT_TRUE(fit.relations.empty());
  // A full-rank design has none either.
  EXPECT_TRUE(ngrc::fit_ridge(gaussian(3, 20, 25), gaussian(1, 20, 26), 0.0).relations.empty());
}

// ---- the blocked fit of large designs -----------------------------------------
//
// fit_ridge_blocked on small problems, with blocks smaller than the design so
// that several R factors are stacked: the same weights, rank, condition
// number and relations as the pivoted QR of the whole design.

TEST(BlockedFit, RecoversTheHenonWeightsFromTenPointsForEveryBlockSize) {
  for (std::uint64_t seed : {1ULL, 2ULL, 3ULL, 42ULL}) {
    const auto data = henon_data(10, 0, seed);
    const auto whole = ngrc::fit_ridge(data.train.features, data.train.targets, 0.0);
    for (Eigen::Index block : {1, 3, 7, 10, 0}) {
      const auto fit = ngrc::fit_ridge_blocked(data.train.features, data.train.targets, 0.0, block);
      ASSERT_EQ(fit.status, FitStatus::ok) << fit.brief_report();
      EXPECT_EQ(fit.rank, 7);
      EXPECT_EQ(fit.samples, 10);
      // One-row blocks stack ten QRs, each rounding at kappa eps ~ 1e3 eps:
      // measured up to 3.5e-13 over seeds 1..100 (blocks of 3 or more and
      // the whole design stay within 1e-13, as the pivoted fit does).
      EXPECT_EIGEN_NEAR(fit.weights, henon_weights(), block == 1 ? 1e-12 : 1e-13);
      EXPECT_LT(fit.train_rmse, 1e-14);
      // kappa_1 of R2 = Q2^T R P against that of the pivoted QR of A: the
      // same matrix up to rounding of relative size kappa eps (kappa ~ 1e2).
      EXPECT_NEAR(fit.condition_number / whole.condition_number, 1.0, 1e-10) << block;
    }
  }
}

// O^T = U diag(s) V^T with orthonormal U (m x n), V (n x n) and s
// log-spaced from 1 to 1 / kappa.
Eigen::MatrixXd conditioned_design(int m, int n, double kappa, std::uint64_t seed) {
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr_u(gaussian(m, n, seed));
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr_v(gaussian(n, n, seed + 1));
  const Eigen::MatrixXd u = qr_u.householderQ() * Eigen::MatrixXd::Identity(m, n);
  const Eigen::MatrixXd v = qr_v.householderQ();
  Eigen::VectorXd s(n);
  for (int i = 0; i < n; ++i) s(i) = std::pow(kappa, -static_cast<double>(i) / (n - 1));
  return u * s.asDiagonal() * v.transpose();
}

TEST(BlockedFit, AnIllConditionedDesignGivesThePivotedFitsWeights) {
  // kappa_2 = 1e7 and consistent targets Y = W O: a backward-stable QR
  // solve has a forward error of order kappa eps |W| ~ 1e-9 |W|. Both fits
  // are held to 1e-8 |W| (measured: see the issue 9 report), far below the
  // 1e-2 |W| that the normal equations (kappa^2 eps ~ 1e-2) would leave.
  const int m = 600;
  const int n = 30;
  const double kappa = 1e7;
  const Eigen::MatrixXd ot = conditioned_design(m, n, kappa, 31);
  const Eigen::MatrixXd w_true = gaussian(3, n, 33);
  const Eigen::MatrixXd y = w_true * ot.transpose();
  const auto whole = ngrc::fit_ridge(ot.transpose(), y, 0.0);
  ASSERT_TRUE(whole.ok());
  const double scale = w_true.cwiseAbs().maxCoeff();
  EXPECT_EIGEN_NEAR(whole.weights, w_true, 1e-8 * scale);
  for (Eigen::Index block : {7, 64, 0}) {
    const auto fit = ngrc::fit_ridge_blocked(ot.transpose(), y, 0.0, block);
    ASSERT_TRUE(fit.ok()) << block;
    EXPECT_EQ(fit.rank, n);
    EXPECT_EIGEN_NEAR(fit.weights, w_true, 1e-8 * scale);
    // kappa_1 within a factor n of kappa_2 (ConditionNumberIsTheSingularValueRatio),
    // and the same as the whole design's to rounding times kappa.
    EXPECT_GE(fit.condition_number, kappa / n);
    EXPECT_LE(fit.condition_number, kappa * n);
    EXPECT_NEAR(fit.condition_number / whole.condition_number, 1.0, 1e-6);
  }
}

TEST(BlockedFit, PositiveAlphaMatchesTheNormalEquations) {
  // The rows of sqrt(alpha) I follow the samples; a block of 13 rows holds
  // samples and ridge rows together (40 samples + 7 rows: 13, 13, 13, 8).
  const Eigen::MatrixXd o = gaussian(7, 40, 11);
  const Eigen::MatrixXd y = gaussian(2, 40, 12);
  for (double alpha : {1e-8, 1e-3, 0.1, 1.0, 25.0}) {
    const Eigen::MatrixXd gram = o * o.transpose() + alpha * Eigen::MatrixXd::Identity(7, 7);
    const Eigen::MatrixXd expected = gram.ldlt().solve(o * y.transpose()).transpose();
    for (Eigen::Index block : {13, 0}) {
      const auto fit = ngrc::fit_ridge_blocked(o, y, alpha, block);
      ASSERT_TRUE(fit.ok());
      EXPECT_EQ(fit.alpha, alpha);
      EXPECT_EQ(fit.rank, 7);
      EXPECT_EIGEN_NEAR(fit.weights, expected, 1e-13 * expected.cwiseAbs().maxCoeff());
    }
  }
}

TEST(BlockedFit, RankDeficiencyAndRelationsAreThoseOfThePivotedFit) {
  Eigen::MatrixXd o = gaussian(5, 40, 21);
  o.row(0) *= 1e-3;
  o.row(2) *= 1e3;
  o.row(3) = 2.5 * o.row(1) - o.row(0);
  o.row(4).setZero();
  const Eigen::MatrixXd y = gaussian(1, 40, 22);
  const auto whole = ngrc::fit_ridge(o, y, 0.0);
  const auto fit = ngrc::fit_ridge_blocked(o, y, 0.0, 7);
  ASSERT_EQ(fit.status, FitStatus::rank_deficient);
  EXPECT_EQ(fit.rank, 3);
  EXPECT_EQ(fit.weights.size(), 0);
  EXPECT_TRUE(std::isinf(fit.condition_number));
  ASSERT_EQ(fit.relations.size(), whole.relations.size());
  for (std::size_t r = 0; r < fit.relations.size(); ++r) {
    EXPECT_EQ(fit.relations[r].feature, whole.relations[r].feature);
    ASSERT_EQ(fit.relations[r].terms.size(), whole.relations[r].terms.size());
    for (std::size_t t = 0; t < fit.relations[r].terms.size(); ++t) {
      EXPECT_EQ(fit.relations[r].terms[t].first, whole.relations[r].terms[t].first);
      EXPECT_NEAR(fit.relations[r].terms[t].second, whole.relations[r].terms[t].second, 1e-9);
    }
  }
  // Fewer samples than features: rank deficient, no relation.
  const auto few = ngrc::fit_ridge_blocked(gaussian(7, 6, 23), gaussian(1, 6, 24), 0.0, 4);
  EXPECT_EQ(few.status, FitStatus::rank_deficient);
  EXPECT_EQ(few.rank, 6);
  EXPECT_TRUE(few.relations.empty());
}

TEST(BlockedFit, StatusesAndErrorsAreThoseOfFitRidge) {
  EXPECT_EQ(ngrc::fit_ridge_blocked(Eigen::MatrixXd(7, 0), Eigen::MatrixXd(1, 0), 0.0).status,
            FitStatus::no_data);
  Eigen::MatrixXd o = gaussian(3, 5, 1);
  o(1, 2) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ngrc::fit_ridge_blocked(o, gaussian(1, 5, 2), 0.0).status, FitStatus::non_finite);
  EXPECT_THROW((void)ngrc::fit_ridge_blocked(gaussian(3, 5, 1), gaussian(1, 5, 2), -1.0),
               InputError);
  EXPECT_THROW((void)ngrc::fit_ridge_blocked(gaussian(3, 5, 1), gaussian(1, 4, 2), 0.0),
               InputError);
  EXPECT_THROW((void)ngrc::fit_ridge_blocked(gaussian(3, 5, 1), gaussian(1, 5, 2), 0.0, -1),
               InputError);
}

TEST(BlockedFit, FitRidgeUsesItFromTheThresholdOn) {
  // 64 features x 16384 samples = kBlockedFitValues: fit_ridge is the
  // blocked fit with its default blocks, bit for bit; one sample less is
  // the pivoted QR of the whole design, which rounds differently.
  const Eigen::MatrixXd o = gaussian(64, 16384, 41);
  const Eigen::MatrixXd y = gaussian(2, 16384, 42);
  ASSERT_EQ(o.size(), ngrc::kBlockedFitValues);
  const auto fit = ngrc::fit_ridge(o, y, 0.0);
  const auto blocked = ngrc::fit_ridge_blocked(o, y, 0.0);
  ASSERT_TRUE(fit.ok());
  EXPECT_EQ(fit.weights, blocked.weights);
  EXPECT_EQ(fit.condition_number, blocked.condition_number);
  const Eigen::Index m = o.cols() - 1;
  const auto below = ngrc::fit_ridge(o.leftCols(m), y.leftCols(m), 0.0);
  const auto below_blocked = ngrc::fit_ridge_blocked(o.leftCols(m), y.leftCols(m), 0.0);
  ASSERT_TRUE(below.ok());
  EXPECT_NE(below.weights, below_blocked.weights);
  EXPECT_EIGEN_NEAR(below.weights, below_blocked.weights, 1e-12);
}

// ---- the blocked fit's chunks and threads ---------------------------------------
//
// A tall design is cut into chunks of rows (blocked_fit_chunks), streamed on
// their own, on threads where set_fit_threads asks for them, and merged in a
// fixed tree: the same bits for every thread count, and the maths of one QR.

// Puts fit_threads() back to its start value, 1, when a test ends.
struct FitThreadsGuard {
  FitThreadsGuard() = default;
  FitThreadsGuard(const FitThreadsGuard&) = delete;
  FitThreadsGuard& operator=(const FitThreadsGuard&) = delete;
  ~FitThreadsGuard() { ngrc::set_fit_threads(1); }
};

TEST(BlockedFitChunks, AreFourFrom32RowsPerFeatureAndTwoFrom16) {
  EXPECT_EQ(ngrc::blocked_fit_chunks(16 * 7 - 1, 7), 1);
  EXPECT_EQ(ngrc::blocked_fit_chunks(16 * 7, 7), 2);
  EXPECT_EQ(ngrc::blocked_fit_chunks(32 * 7 - 1, 7), 2);
  EXPECT_EQ(ngrc::blocked_fit_chunks(32 * 7, 7), 4);
  EXPECT_EQ(ngrc::blocked_fit_chunks(0, 0), 1);
  // Lorenz-96's 861 features (bench/large_fit_bench.cpp): one chunk at 10^4
  // samples, four at 10^5.
  EXPECT_EQ(ngrc::blocked_fit_chunks(10'000, 861), 1);
  EXPECT_EQ(ngrc::blocked_fit_chunks(100'000, 861), 4);
}

TEST(BlockedFitChunks, EveryThreadCountGivesTheSameBits) {
  const FitThreadsGuard guard;
  // 701 samples of 6 features: 4 chunks of 176, 176, 176 and 173 rows (with
  // alpha > 0, 707 rows: the ridge rows in the last chunk); blocks of 1 row
  // (the first block of a chunk has fewer rows than R), 5, and the default
  // (one block per chunk).
  const Eigen::MatrixXd o = gaussian(6, 701, 51);
  const Eigen::MatrixXd y = gaussian(2, 701, 52);
  ASSERT_EQ(ngrc::blocked_fit_chunks(701, 6), 4);
  for (double alpha : {0.0, 0.5}) {
    for (Eigen::Index block : {1, 5, 0}) {
      SCOPED_TRACE(::testing::Message() << "alpha " << alpha << ", block " << block);
      ngrc::set_fit_threads(1);
      const auto one = ngrc::fit_ridge_blocked(o, y, alpha, block);
      ASSERT_TRUE(one.ok());
      // The merged R is that of one QR: the weights of the normal equations
      // (kappa ~ 1.2 here, so they are accurate to a few eps as well).
      const Eigen::MatrixXd gram = o * o.transpose() + alpha * Eigen::MatrixXd::Identity(6, 6);
      const Eigen::MatrixXd expected = gram.ldlt().solve(o * y.transpose()).transpose();
      EXPECT_EIGEN_NEAR(one.weights, expected, 1e-14 * expected.cwiseAbs().maxCoeff());
      for (int threads : {2, 3, 4, 8}) {
        ngrc::set_fit_threads(threads);
        ASSERT_EQ(ngrc::fit_threads(), threads);
        const auto fit = ngrc::fit_ridge_blocked(o, y, alpha, block);
        EXPECT_TRUE((fit.weights.array() == one.weights.array()).all()) << threads;
        EXPECT_EQ(fit.condition_number, one.condition_number) << threads;
        EXPECT_EQ(fit.train_rmse, one.train_rmse) << threads;
      }
    }
  }
  ngrc::set_fit_threads(1);
  const Eigen::MatrixXd r_one = ngrc::design_r_factor(o);
  ngrc::set_fit_threads(2);
  const Eigen::MatrixXd r_two = ngrc::design_r_factor(o);
  EXPECT_TRUE((r_one.array() == r_two.array()).all());
  EXPECT_LT((r_one.transpose() * r_one - o * o.transpose()).cwiseAbs().maxCoeff(),
            10.0 * 701 * std::numeric_limits<double>::epsilon() * o.squaredNorm());
}

TEST(BlockedFitChunks, RecoverTheHenonWeightsOnEveryThreadCount) {
  const FitThreadsGuard guard;
  // 300 points, 7 features: 4 chunks of 75 rows.
  const auto data = henon_data(300, 0, 7);
  ASSERT_EQ(ngrc::blocked_fit_chunks(300, 7), 4);
  for (int threads : {1, 2}) {
    ngrc::set_fit_threads(threads);
    for (Eigen::Index block : {1, 3, 0}) {
      const auto fit = ngrc::fit_ridge_blocked(data.train.features, data.train.targets, 0.0, block);
      ASSERT_EQ(fit.status, FitStatus::ok) << fit.brief_report();
      EXPECT_EQ(fit.rank, 7);
      // As RecoversTheHenonWeightsFromTenPointsForEveryBlockSize: one-row
      // blocks stack one QR per row.
      EXPECT_EIGEN_NEAR(fit.weights, henon_weights(), block == 1 ? 1e-12 : 1e-13);
      EXPECT_LT(fit.train_rmse, 1e-14);
    }
  }
}

TEST(BlockedFitChunks, ANegativeThreadCountIsRefusedAndZeroIsEveryHardwareThread) {
  const FitThreadsGuard guard;
  ngrc::set_fit_threads(3);
  EXPECT_THROW(ngrc::set_fit_threads(-1), InputError);
  EXPECT_EQ(ngrc::fit_threads(), 3);
  ngrc::set_fit_threads(0);
  EXPECT_EQ(ngrc::fit_threads(),
            static_cast<int>(std::max(1U, std::thread::hardware_concurrency())));
}

// ---- RidgeWorkspace ----------------------------------------------------------------

void expect_same_fit(const ngrc::RidgeFit& got, const ngrc::RidgeFit& want,
                     const std::string& where) {
  EXPECT_EQ(got.status, want.status) << where;
  EXPECT_EQ(got.rank, want.rank) << where;
  EXPECT_EQ(got.alpha, want.alpha) << where;
  EXPECT_EQ(got.samples, want.samples) << where;
  // Bit for bit (an infinite condition number compares equal to itself).
  EXPECT_EQ(got.condition_number, want.condition_number) << where;
  EXPECT_EQ(got.train_rmse, want.train_rmse) << where;
  ASSERT_EQ(got.weights.rows(), want.weights.rows()) << where;
  ASSERT_EQ(got.weights.cols(), want.weights.cols()) << where;
  EXPECT_EQ(got.weights, want.weights) << where;
  ASSERT_EQ(got.relations.size(), want.relations.size()) << where;
  for (std::size_t k = 0; k < got.relations.size(); ++k) {
    EXPECT_EQ(got.relations[k].feature, want.relations[k].feature) << where;
    EXPECT_EQ(got.relations[k].terms, want.relations[k].terms) << where;
  }
}

// One workspace and one RidgeFit reused across fits of changing shape and
// outcome, each compared with a fresh fit_ridge: nothing of a previous fit
// (its shape, weights, relations, status) leaks into the next.
TEST(RidgeWorkspace, ReusedStorageGivesFitRidgeForEveryShapeAndStatus) {
  const auto henon = henon_data(10, 0, 7);
  const auto few = henon_data(5, 0, 8);  // rank 5 < 7 at alpha 0
  Eigen::MatrixXd collinear = gaussian(4, 30, 5);
  collinear.row(3) = 2.0 * collinear.row(1);
  Eigen::MatrixXd non_finite = gaussian(3, 5, 1);
  non_finite(1, 2) = std::numeric_limits<double>::quiet_NaN();
  const Eigen::MatrixXd wide = gaussian(6, 40, 9);
  struct Case {
    std::string name;
    Eigen::MatrixXd features;
    Eigen::MatrixXd targets;
    double alpha;
  };
  const std::vector<Case> cases{
      {"henon alpha 0", henon.train.features, henon.train.targets, 0.0},
      {"henon alpha 1e-3", henon.train.features, henon.train.targets, 1e-3},
      {"5 points alpha 0", few.train.features, few.train.targets, 0.0},
      {"5 points alpha 1e-6", few.train.features, few.train.targets, 1e-6},
      {"collinear", collinear, gaussian(2, 30, 6), 0.0},
      {"non-finite", non_finite, gaussian(1, 5, 2), 0.0},
      {"no data", Eigen::MatrixXd(7, 0), Eigen::MatrixXd(1, 0), 0.0},
      {"6 x 40, 3 outputs", wide, gaussian(3, 40, 10), 0.0},
      {"6 x 40, 3 outputs, alpha 0.5", wide, gaussian(3, 40, 10), 0.5},
  };
  ngrc::RidgeWorkspace workspace;
  ngrc::RidgeFit fit;
  // Every case after every other (and after itself).
  for (std::size_t a = 0; a < cases.size(); ++a) {
    for (std::size_t b = 0; b < cases.size(); ++b) {
      for (const std::size_t k : {a, b}) {
        const Case& c = cases[k];
        workspace.fit(c.features, c.targets, c.alpha, fit);
        expect_same_fit(fit, ngrc::fit_ridge(c.features, c.targets, c.alpha),
                        cases[a].name + " then " + cases[b].name + ": " + c.name);
      }
    }
  }
  // The cases cover what they claim.
  const auto status = [&](std::size_t k) {
    return ngrc::fit_ridge(cases[k].features, cases[k].targets, cases[k].alpha).status;
  };
  EXPECT_EQ(status(0), FitStatus::ok);
  EXPECT_EQ(status(2), FitStatus::rank_deficient);
  EXPECT_EQ(status(3), FitStatus::ok);
  EXPECT_EQ(status(4), FitStatus::rank_deficient);
  EXPECT_FALSE(ngrc::fit_ridge(collinear, gaussian(2, 30, 6), 0.0).relations.empty());
  EXPECT_EQ(status(5), FitStatus::non_finite);
  EXPECT_EQ(status(6), FitStatus::no_data);
}

TEST(RidgeWorkspace, ErrorsAreFitRidgesAndLeaveTheWorkspaceUsable) {
  const auto henon = henon_data(10, 0, 7);
  ngrc::RidgeWorkspace workspace;
  ngrc::RidgeFit fit;
  workspace.fit(henon.train.features, henon.train.targets, 0.0, fit);
  for (double alpha : {-1.0, std::nan("")}) {
    std::string want;
    try {
      (void)ngrc::fit_ridge(henon.train.features, henon.train.targets, alpha);
    } catch (const InputError& e) {
      want = e.what();
    }
    ASSERT_FALSE(want.empty());
    try {
      workspace.fit(henon.train.features, henon.train.targets, alpha, fit);
      ADD_FAILURE() << "alpha " << alpha << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), want);
    }
  }
  EXPECT_THROW(workspace.fit(henon.train.features, henon.train.targets.leftCols(9), 0.0, fit),
               InputError);
  workspace.fit(henon.train.features, henon.train.targets, 0.0, fit);
  expect_same_fit(fit, ngrc::fit_ridge(henon.train.features, henon.train.targets, 0.0),
                  "after the errors");
  EXPECT_EIGEN_NEAR(fit.weights, henon_weights(), 1e-13);
}

// Designs of more than PivotedQr::kMaxCols features: fit_ridge solves by the
// steps of Eigen's ColPivHouseholderQR::solve on reused storage, so its
// weights are that solve's, bit for bit, on the stacked design
// [O^T; sqrt(alpha) I] and targets [Y^T; 0] with fit_ridge's rank threshold
// max(rows, n) eps. Smaller designs are factored by PivotedQr, whose
// rounding differs: there the weights agree with Eigen's solve to rounding
// (these designs have kappa_2 < 1e3, so 1e-12 relative is a wide margin),
// and the rank, the condition number kappa_1 and the training RMSE agree
// too.
TEST(RidgeWorkspace, WeightsAreEigensPivotedQrSolve) {
  const auto henon = henon_data(10, 0, 11);
  struct Case {
    Eigen::MatrixXd features;
    Eigen::MatrixXd targets;
  };
  const std::vector<Case> cases{
      {henon.train.features, henon.train.targets}, {gaussian(5, 12, 1), gaussian(2, 12, 2)},
      {gaussian(9, 200, 3), gaussian(3, 200, 4)},  {gaussian(16, 40, 5), gaussian(1, 40, 6)},
      {gaussian(17, 40, 7), gaussian(2, 40, 8)},   {gaussian(30, 90, 9), gaussian(1, 90, 10)}};
  ngrc::RidgeWorkspace workspace;
  ngrc::RidgeFit fit;
  for (const Case& c : cases) {
    for (double alpha : {0.0, 1e-8, 0.3}) {
      const Eigen::Index n = c.features.rows();
      const Eigen::Index m = c.features.cols();
      const Eigen::Index rows = alpha > 0.0 ? m + n : m;
      Eigen::MatrixXd design = Eigen::MatrixXd::Zero(rows, n);
      Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(rows, c.targets.rows());
      design.topRows(m) = c.features.transpose();
      rhs.topRows(m) = c.targets.transpose();
      if (alpha > 0.0) design.bottomRows(n).diagonal().setConstant(std::sqrt(alpha));
      Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr;
      qr.setThreshold(static_cast<double>(std::max(rows, n)) *
                      std::numeric_limits<double>::epsilon());
      qr.compute(design);
      ASSERT_EQ(qr.rank(), n);
      const Eigen::MatrixXd want = qr.solve(rhs).transpose();
      workspace.fit(c.features, c.targets, alpha, fit);
      ASSERT_TRUE(fit.ok());
      const auto label = ::testing::Message() << n << " x " << m << ", alpha " << alpha;
      if (n > ngrc::PivotedQr::kMaxCols) {
        EXPECT_EQ(fit.weights, want) << label;
        EXPECT_EQ(ngrc::fit_ridge(c.features, c.targets, alpha).weights, want) << label;
      } else {
        EXPECT_LE((fit.weights - want).cwiseAbs().maxCoeff(), 1e-12 * want.cwiseAbs().maxCoeff())
            << label;
        const Eigen::MatrixXd r = qr.matrixR().topLeftCorner(n, n).triangularView<Eigen::Upper>();
        const Eigen::MatrixXd r_inv = r.inverse();
        const double kappa =
            r.cwiseAbs().colwise().sum().maxCoeff() * r_inv.cwiseAbs().colwise().sum().maxCoeff();
        EXPECT_NEAR(fit.condition_number, kappa, 1e-10 * kappa) << label;
        EXPECT_NEAR(fit.train_rmse, ngrc::prediction_rmse(want, c.features, c.targets),
                    1e-12 * (1.0 + fit.train_rmse))
            << label;
      }
    }
  }
}

// ---- NRMSE -----------------------------------------------------------------------

TEST(PredictionNrmse, IsRmseOverTheStandardDeviationPerOutputAndPooled) {
  Eigen::MatrixXd o(1, 4);
  o << 1.0, 1.0, 1.0, 1.0;
  Eigen::MatrixXd y(2, 4);
  y << 1.0, 3.0, 1.0, 3.0,  // mean 2, std 1
      0.0, 0.0, 0.0, 4.0;   // mean 1, std sqrt(3)
  Eigen::MatrixXd w(2, 1);
  w << 2.0, 1.0;  // residuals: -1, 1, -1, 1 and 1, 1, 1, -3
  const auto e = ngrc::prediction_nrmse(w, o, y);
  ASSERT_EQ(e.per_output.size(), 2U);
  EXPECT_DOUBLE_EQ(e.per_output[0], 1.0);
  EXPECT_DOUBLE_EQ(e.per_output[1], 1.0);  // rmse sqrt(3) / std sqrt(3)
  EXPECT_DOUBLE_EQ(e.pooled, std::sqrt((4.0 + 12.0) / (4.0 + 12.0)));
  EXPECT_DOUBLE_EQ(e.rmse, std::sqrt((4.0 + 12.0) / 8.0));
  // Zero spread: 0 when exact, inf otherwise.
  const Eigen::MatrixXd flat = Eigen::MatrixXd::Constant(1, 4, 2.0);
  EXPECT_EQ(ngrc::prediction_nrmse(w.topRows(1), o, flat).pooled, 0.0);
  EXPECT_TRUE(std::isinf(ngrc::prediction_nrmse(w.bottomRows(1), o, flat).pooled));
  EXPECT_TRUE(ngrc::prediction_nrmse(w, o, Eigen::MatrixXd(2, 0)).per_output.empty());
}

// Up to 16 features the residual and its sums run in a fixed order, above
// through Eigen: on both sides of the bound the values agree with a long
// double evaluation to rounding, and rmse is prediction_rmse bit for bit.
TEST(PredictionNrmse, BothSumOrdersAgreeWithALongDoubleReference) {
  ngrc::Rng rng(5);
  for (const int n : {1, 7, 16, 17, 30}) {
    SCOPED_TRACE("features " + std::to_string(n));
    const int d = 3;
    const int m = 41;
    Eigen::MatrixXd w(d, n);
    Eigen::MatrixXd o(n, m);
    Eigen::MatrixXd y(d, m);
    for (double& x : w.reshaped()) x = rng.normal(1.0);
    for (double& x : o.reshaped()) x = rng.normal(1.0);
    for (double& x : y.reshaped()) x = rng.normal(1.0) + 2.0;
    long double err2 = 0.0L;
    long double var2 = 0.0L;
    std::vector<long double> err_q(d, 0.0L);
    std::vector<long double> var_q(d, 0.0L);
    for (int q = 0; q < d; ++q) {
      long double mean = 0.0L;
      for (int t = 0; t < m; ++t) mean += y(q, t);
      mean /= m;
      for (int t = 0; t < m; ++t) {
        long double p = 0.0L;
        for (int i = 0; i < n; ++i) p += static_cast<long double>(w(q, i)) * o(i, t);
        const long double r = p - y(q, t);
        const long double s = y(q, t) - mean;
        err_q[q] += r * r;
        var_q[q] += s * s;
      }
      err2 += err_q[q];
      var2 += var_q[q];
    }
    const auto e = ngrc::prediction_nrmse(w, o, y);
    const double tol = 1e-13;
    EXPECT_NEAR(e.pooled, static_cast<double>(std::sqrt(err2 / var2)), tol * e.pooled);
    EXPECT_NEAR(e.rmse, static_cast<double>(std::sqrt(err2 / (d * m))), tol * e.rmse);
    ASSERT_EQ(e.per_output.size(), static_cast<std::size_t>(d));
    for (int q = 0; q < d; ++q) {
      const double want = static_cast<double>(std::sqrt(err_q[q] / var_q[q]));
      EXPECT_NEAR(e.per_output[q], want, tol * want) << "output " << q;
    }
    EXPECT_EQ(e.rmse, ngrc::prediction_rmse(w, o, y));
  }
}

TEST(PredictionNrmse, AnExactFitIsAtRoundingLevel) {
  const ngrc::HenonMap henon({}, false);
  ngrc::TrainingDataOptions opt;
  opt.train_points = 50;
  opt.test_points = 50;
  ngrc::Rng rng(31);
  const auto d = ngrc::generate_training_data(henon, {}, opt, rng);
  const auto fit = ngrc::fit_ridge(d.train.features, d.train.targets, 0.0);
  ASSERT_TRUE(fit.ok());
  EXPECT_LT(ngrc::prediction_nrmse(fit.weights, d.test.features, d.test.targets).pooled, 1e-14);
}

}  // namespace
