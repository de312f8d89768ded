// Training end to end (train.hpp): data (Sec. VI A), ridge fit (Appendix),
// the model and its metadata.
#include "ngrc/core/train.hpp"

#include <gtest/gtest.h>
#include <cmath>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::InputError;
using ngrc::TrainOptions;
using ngrc::TrainStatus;

const ngrc::HenonMap kHenon({}, false);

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
  EXPECT_EQ(ngrc::default_feature_spec(kHenon), ngrc::FeatureSpec{});
  const auto mimo = ngrc::default_feature_spec(*ngrc::make_plant("henon-mimo"));
  EXPECT_EQ(mimo.control_dim, 2);
  EXPECT_EQ(mimo.outputs, (std::vector<int>{0, 1}));
  EXPECT_EQ(mimo.observed, (std::vector<int>{0, 1}));
  EXPECT_EQ(mimo.orders, (std::vector<int>{2}));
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
  const auto& info = r.model->info();
  EXPECT_EQ(info.plant, "henon");
  EXPECT_EQ(info.seed, 7U);
  EXPECT_EQ(info.train_points, 10);
  EXPECT_EQ(info.test_points, 50);
  EXPECT_EQ(info.sigma_u, 0.1);
  EXPECT_EQ(info.alpha, 0.0);
  EXPECT_EQ(info.alpha_mode, "fixed");
  EXPECT_EQ(info.rank, 7);
  EXPECT_EQ(info.plant_parameters.at("a"), 1.4);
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

}  // namespace
