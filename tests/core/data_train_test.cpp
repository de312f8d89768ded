// Training from recorded data (train.hpp, train_from_segments): the round
// trip simulate -> CSV -> train recovers the exact Henon weights, delay taps
// never span a segment boundary, and too little data is a clear error.
#include <gtest/gtest.h>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/simulate.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/core/trajectory.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::ColumnMapping;
using ngrc::DataTrainOptions;
using ngrc::TrainingSegment;

constexpr double kA = 1.4;
constexpr double kB = 0.3;

// Two-step exactness: an exact model fits to rounding. The features are O(1)
// (|x|, |y| < 1.5 in the trapping region, u ~ 0.1) and the condition number
// of the design is ~1e2, so the least-squares weights are exact to
// ~cond * eps * |w| ~ 1e-13; 1e-12 leaves a margin of ten.
constexpr double kExact = 1e-12;

ColumnMapping henon_mapping() {
  return {{"u"}, {"x", "y"}, {"x"}};
}

DataTrainOptions options_for(const ColumnMapping& mapping, ngrc::FeatureSpec base = {}) {
  DataTrainOptions o;
  o.features = mapping.apply(std::move(base));
  o.source = {{"mem.csv"}, mapping.controls, mapping.observe, mapping.outputs, 0};
  return o;
}

ngrc::SimulateResult record_henon(int steps, int segments, std::uint64_t seed,
                                  double sigma_u = 0.1) {
  ngrc::SimulateOptions o;
  o.steps = steps;
  o.segments = segments;
  o.seed = seed;
  o.sigma_u = sigma_u;
  return ngrc::simulate(*ngrc::make_plant("henon"), o);
}

TEST(TrainFromSegments, RoundTripThroughCsvRecoversTheExactHenonWeights) {
  const ScratchDir scratch("data_train_test");
  const auto recording = record_henon(400, 2, 3);
  const auto path = scratch.path() / "henon.csv";
  ngrc::save_trajectory(path, recording.trajectory);
  const auto segments = ngrc::training_segments({ngrc::read_trajectory(path)}, henon_mapping());
  DataTrainOptions o = options_for(henon_mapping());
  o.test_points = 100;
  const auto r = ngrc::train_from_segments(segments, o);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  // The spec of a simulated Henon model, so it drives the henon plant.
  const auto henon = ngrc::make_plant("henon");
  EXPECT_EQ(r.model->spec(), ngrc::default_feature_spec(*henon));
  EXPECT_NO_THROW(r.model->check_compatible(*henon));
  EXPECT_EQ(r.model->feature_names(),
            (std::vector<std::string>{"u", "c", "x", "y", "x^2", "x*y", "y^2"}));
  // x' = 1 - a x^2 + y + u: u:1, c:1, x:0, y:1, x^2:-a, x*y:0, y^2:0.
  EXPECT_EIGEN_NEAR(r.model->weights(), (Eigen::MatrixXd(1, 7) << 1, 1, 0, 1, -kA, 0, 0).finished(),
                    kExact);
  // Every sample not held out trains: S N steps, all usable with one tap.
  EXPECT_EQ(r.data.train.size() + r.data.test.size(), 800);
  EXPECT_EQ(r.data.test.size(), 100);
  EXPECT_EQ(r.model->info().train_points, 700);
  EXPECT_LT(*r.test_nrmse->per_output.data(), 1e-13);
  EXPECT_FALSE(r.warning.has_value());
  // The same weights as training on the simulation itself.
  EXPECT_EIGEN_NEAR(r.model->weights(), ngrc::train_model(*henon, {}).model->weights(), kExact);
}

// x_{i+1} = 1 - a x_i^2 + b x_{i-1} + u_i: with --observe x --taps 2 the map
// lies in the span of (u, c, x, x[-1], x^2, x*x[-1], x[-1]^2), but only if no
// sample has x[-1] from another segment.
TEST(TrainFromSegments, DelayTapsNeverSpanASegmentBoundary) {
  const ColumnMapping x_only{{"u"}, {"x"}, {"x"}};
  ngrc::FeatureSpec taps2;
  taps2.taps = 2;
  const auto expected = (Eigen::MatrixXd(1, 7) << 1, 1, 0, kB, -kA, 0, 0).finished();
  // sigma_u = 0.01: for these seeds no segment escapes, so the segments are
  // exactly two of N = 60 steps and one of 2N.
  constexpr int kN = 60;
  const auto two = record_henon(kN, 2, 11, 0.01);
  const auto one = record_henon(2 * kN, 1, 12, 0.01);
  ASSERT_EQ(two.escapes, 0);
  ASSERT_EQ(one.escapes, 0);
  const auto r2 = ngrc::train_from_segments(ngrc::training_segments({two.trajectory}, x_only),
                                            options_for(x_only, taps2));
  const auto r1 = ngrc::train_from_segments(ngrc::training_segments({one.trajectory}, x_only),
                                            options_for(x_only, taps2));
  ASSERT_TRUE(r2.ok()) << r2.brief_report();
  ASSERT_TRUE(r1.ok()) << r1.brief_report();
  // N steps with one warm-up step each: 2 (N - 1) samples vs 2N - 1.
  EXPECT_EQ(r2.data.train.size(), 2 * (kN - 1));
  EXPECT_EQ(r1.data.train.size(), 2 * kN - 1);
  EXPECT_EQ(r2.data.warmup, 1);
  EXPECT_EIGEN_NEAR(r2.model->weights(), expected, kExact);
  EXPECT_EIGEN_NEAR(r1.model->weights(), expected, kExact);
  EXPECT_EIGEN_NEAR(r2.model->weights(), r1.model->weights(), kExact);

  // The same rows as one segment (the segment column dropped): one sample
  // now has x[-1] from the other segment, the map is no longer in the span,
  // and the fit says so.
  ngrc::Trajectory joined = two.trajectory;
  joined.segment_starts = {0};
  joined.segment_labels = {0};
  const auto rj = ngrc::train_from_segments(ngrc::training_segments({joined}, x_only),
                                            options_for(x_only, taps2));
  ASSERT_TRUE(rj.ok());
  EXPECT_EQ(rj.data.train.size(), 2 * kN);  // 2N + 1 steps, one warm-up
  EXPECT_GT(rj.fit.train_rmse, 1e-6);
}

TEST(TrainFromSegments, ASegmentColumnIsEquivalentToTwoFiles) {
  const ScratchDir scratch("data_train_test");
  const auto two = record_henon(100, 2, 5, 0.01);
  ASSERT_EQ(two.escapes, 0);
  const auto& t = two.trajectory;
  ngrc::save_trajectory(scratch.path() / "both.csv", t);
  for (int s = 0; s < 2; ++s) {
    ngrc::Trajectory part;
    part.columns = t.columns;
    part.values = t.values.middleRows(t.segment_begin(s), t.segment_end(s) - t.segment_begin(s));
    part.segment_starts = {0};
    part.segment_labels = {0};
    ngrc::save_trajectory(scratch.path() / ("part" + std::to_string(s) + ".csv"), part);
  }
  ngrc::FeatureSpec taps2;
  taps2.taps = 2;
  const ColumnMapping m = henon_mapping();
  const auto a = ngrc::train_from_segments(
      ngrc::training_segments({ngrc::read_trajectory(scratch.path() / "both.csv")}, m),
      options_for(m, taps2));
  const auto b = ngrc::train_from_segments(
      ngrc::training_segments({ngrc::read_trajectory(scratch.path() / "part0.csv"),
                               ngrc::read_trajectory(scratch.path() / "part1.csv")},
                              m),
      options_for(m, taps2));
  // Bit-identical data and weights. (Henon observed with x, y and 2 taps has
  // y = b x[-1]: the relation is reported, the same for both.)
  EXPECT_EQ(a.data.train.features, b.data.train.features);
  EXPECT_EQ(a.data.train.targets, b.data.train.targets);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.collinear, b.collinear);
  ASSERT_EQ(a.status, ngrc::TrainStatus::rank_deficient);
  ASSERT_FALSE(a.collinear.empty());
  EXPECT_EQ(a.collinear.front(), "y = 0.3 * x[-1]");
}

TEST(TrainFromSegments, TheHeldOutSplitAndAutoAlphaWorkAsForSimulatedData) {
  const auto rec = record_henon(300, 1, 9);
  const auto segments = ngrc::training_segments({rec.trajectory}, henon_mapping());
  DataTrainOptions o = options_for(henon_mapping());
  o.train_points = 50;
  o.test_points = 40;
  o.auto_alpha = true;
  const auto r = ngrc::train_from_segments(segments, o);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  EXPECT_EQ(r.data.train.size(), 50);
  EXPECT_EQ(r.data.test.size(), 40);
  // The first 50 samples train and the next 40 test (of 300).
  const auto all = ngrc::dataset_from_segments(o.features, segments);
  EXPECT_EQ(r.data.train.features, all.features.leftCols(50));
  EXPECT_EQ(r.data.test.features, all.features.middleCols(50, 40));
  EXPECT_EQ(r.model->info().alpha_mode, "auto");
  ASSERT_TRUE(r.test_rmse.has_value());
  // Exact data: alpha 0 (or tiny) keeps the exact weights.
  EXPECT_LT(*r.test_rmse, 1e-12);
  EXPECT_EQ(r.model->info().test_points, 40);
}

TEST(TrainFromSegments, MissingFeaturesWarnAsForSimulatedData) {
  const auto rec = record_henon(300, 1, 9);
  ngrc::FeatureSpec linear_only;
  linear_only.orders = {};  // no x^2: Henon is not in the span
  DataTrainOptions o = options_for(henon_mapping(), linear_only);
  o.test_points = 50;
  const auto r =
      ngrc::train_from_segments(ngrc::training_segments({rec.trajectory}, henon_mapping()), o);
  ASSERT_TRUE(r.ok());
  ASSERT_TRUE(r.warning.has_value());
  EXPECT_NE(r.warning->find("the held-out one-step NRMSE is"), std::string::npos) << *r.warning;
}

TEST(TrainFromSegments, TooFewRowsNameTheFilesAndTheCounts) {
  const ColumnMapping m = henon_mapping();
  // A 3-row segment and a 1-row segment: 2 samples with one tap.
  TrainingSegment a;
  a.states = Eigen::MatrixXd::Constant(3, 2, 0.5);
  a.controls = Eigen::MatrixXd::Zero(2, 1);
  TrainingSegment b;
  b.states = Eigen::MatrixXd::Constant(1, 2, 0.5);
  b.controls.resize(0, 1);
  DataTrainOptions o = options_for(m);
  o.source.files = {"a.csv", "b.csv"};
  expect_input_error(
      [&] {
        (void)ngrc::train_from_segments({a, b}, o);
      },
      "a.csv, b.csv: too few rows: 4 row(s) in 2 segment(s) give 2 sample(s)");
  expect_input_error(
      [&] {
        (void)ngrc::train_from_segments({a, b}, o);
      },
      "M_train = 2 training samples for 7 features, and a fit with alpha 0 needs "
      "at least 7");
  // With 3 taps neither segment fills the delay line: no sample at all.
  ngrc::FeatureSpec taps3;
  taps3.taps = 3;
  DataTrainOptions o3 = options_for(m, taps3);
  o3.source.files = {"a.csv"};
  expect_input_error(
      [&] {
        (void)ngrc::train_from_segments({a, b}, o3);
      },
      "a.csv: too few rows: 4 row(s) in 2 segment(s) give 0 sample(s) (a segment "
      "of R rows gives R - 3");
  // More held out than there are samples.
  const auto rec = record_henon(20, 1, 2);
  DataTrainOptions big = options_for(m);
  big.test_points = 20;
  expect_input_error(
      [&] { (void)ngrc::train_from_segments(ngrc::training_segments({rec.trajectory}, m), big); },
      "give 20 sample(s)");
  big.test_points = 5;
  big.train_points = 16;
  expect_input_error(
      [&] { (void)ngrc::train_from_segments(ngrc::training_segments({rec.trajectory}, m), big); },
      "M_train = 16 and M_test = 5 need 21");
  // No segments at all.
  expect_input_error([&] { (void)ngrc::train_from_segments({}, options_for(m)); },
                     "mem.csv: too few rows: 0 row(s) in 0 segment(s) give 0 sample(s)");
}

TEST(TrainFromSegments, SegmentsOfTheWrongShapeAreRefused) {
  TrainingSegment s;
  s.states = Eigen::MatrixXd::Zero(5, 3);
  s.controls = Eigen::MatrixXd::Zero(4, 1);
  expect_input_error(
      [&] { (void)ngrc::train_from_segments({s}, options_for(henon_mapping())); },
      "a segment has states 5 x 3 and controls 4 x 1; the features need N+1 x 2 and N x 1");
}

TEST(DataTrainOptions, ValidateNamesTheField) {
  DataTrainOptions o = options_for(henon_mapping());
  o.alpha = -1;
  expect_input_error([&] { o.validate(); }, "alpha must be finite and >= 0, got -1");
  o = options_for(henon_mapping());
  o.auto_alpha = true;
  expect_input_error([&] { o.validate(); }, "alpha auto needs test points");
  o = options_for(henon_mapping());
  o.train_points = -1;
  expect_input_error([&] { o.validate(); }, "points (M_train) must be in 0..10000000 (0: all)");
  o = options_for(henon_mapping());
  o.nrmse_warning = 0;
  expect_input_error([&] { o.validate(); }, "nrmse_warning must be finite and > 0");
}

TEST(DataModel, RecordsItsDataSourceAndRoundTripsThroughJson) {
  const ScratchDir scratch("data_train_test");
  const auto rec = record_henon(100, 1, 4);
  DataTrainOptions o = options_for(henon_mapping());
  o.source.files = {"run1.csv"};
  const auto r =
      ngrc::train_from_segments(ngrc::training_segments({rec.trajectory}, henon_mapping()), o);
  ASSERT_TRUE(r.ok());
  const auto& info = r.model->info();
  ASSERT_TRUE(info.data.has_value());
  EXPECT_EQ(info.data->files, (std::vector<std::string>{"run1.csv"}));
  EXPECT_EQ(info.data->controls, (std::vector<std::string>{"u"}));
  EXPECT_EQ(info.data->observe, (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(info.data->outputs, (std::vector<std::string>{"x"}));
  EXPECT_EQ(info.data->segments, rec.trajectory.segment_count());
  EXPECT_TRUE(info.plant.name.empty());
  EXPECT_TRUE(info.plant.equations.empty());
  const auto path = scratch.path() / "m.json";
  r.model->save(path);
  const auto back = ngrc::Model::load(path);
  EXPECT_EQ(back.info().data, info.data);
  EXPECT_EQ(back.weights(), r.model->weights());
  nlohmann::json j = r.model->to_json();
  EXPECT_EQ(j["version"], 2);
  EXPECT_EQ(j["training"]["data"]["files"], nlohmann::json({"run1.csv"}));
  // Unknown and missing keys inside training.data are refused.
  j["training"]["data"]["comment"] = "x";
  scratch.write("u.json", j.dump());
  expect_input_error([&] { (void)ngrc::Model::load(scratch.path() / "u.json"); },
                     "unknown key 'training.data.comment'");
  j["training"]["data"].erase("comment");
  j["training"]["data"].erase("observe");
  scratch.write("m2.json", j.dump());
  expect_input_error([&] { (void)ngrc::Model::load(scratch.path() / "m2.json"); },
                     "missing key 'training.data.observe'");
  j["training"]["data"]["observe"] = {1};
  scratch.write("m3.json", j.dump());
  expect_input_error([&] { (void)ngrc::Model::load(scratch.path() / "m3.json"); },
                     "training.data.observe");
  // A simulated model has no data object, as before.
  EXPECT_FALSE(ngrc::train_model(*ngrc::make_plant("henon"), {})
                   .model->to_json()["training"]
                   .contains("data"));
}

}  // namespace
