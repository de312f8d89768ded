// Training data (Sec. VI A): initial condition uniform in the trapping region
// (or a given box), u ~ N(0, sigma_u = 0.1), optional noise d, an escape ends
// a segment (or discards the trajectory), split into M_train and M_test
// samples (O_total,i, Y_{i+1}).
#include "ngrc/core/training_data.hpp"

#include <gtest/gtest.h>
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <ios>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/train.hpp"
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

TrainingDataOptions discard() {
  TrainingDataOptions o;
  o.on_escape = ngrc::EscapeAction::discard;
  return o;
}

// Every state of every segment inside `region`, and X_{i+1} = F(X_i, u_i)
// within each segment (noise-free).
void expect_segments_follow_the_map(const ngrc::TrainingData& d, const ngrc::Region& region) {
  for (std::size_t s = 0; s < d.segments.size(); ++s) {
    const auto& seg = d.segments[s];
    ASSERT_EQ(seg.states.rows(), seg.controls.rows() + 1);
    for (Eigen::Index i = 0; i < seg.states.rows(); ++i) {
      const std::array<double, 2> p{seg.states(i, 0), seg.states(i, 1)};
      EXPECT_TRUE(region.contains(p)) << "segment " << s << " state " << i;
    }
    for (Eigen::Index i = 0; i < seg.controls.rows(); ++i) {
      EXPECT_EIGEN_NEAR(seg.states.row(i + 1), henon(seg.states.row(i), seg.controls(i, 0)), 1e-15);
    }
  }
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
  for (const auto& o0 : {TrainingDataOptions{}, discard()}) {
    TrainingDataOptions o = o0;
    o.train_points = 10;
    o.test_points = 50;
    const auto d = generate(o, 1);
    ASSERT_TRUE(d.complete);
    Eigen::Index steps = 0;
    for (const auto& seg : d.segments) steps += seg.controls.rows();
    EXPECT_EQ(steps, 60);  // k = 1: one sample per step
    expect_segments_follow_the_map(d, ngrc::henon_trapping_region());
  }
  const auto kept = generate(
      [] {
        auto o = discard();
        o.test_points = 50;
        return o;
      }(),
      1);
  ASSERT_EQ(kept.segments.size(), 1U);
  EXPECT_EQ(kept.segments[0].states.rows(), 61);
}

TEST(TrainingData, SamplesArePaperFeaturesAndNextX) {
  TrainingDataOptions o;
  o.train_points = 10;
  o.test_points = 5;
  o.sigma_u = 0.3;  // several segments
  const auto d = generate(o, 2);
  ASSERT_EQ(d.train.size(), 10);
  ASSERT_EQ(d.test.size(), 5);
  ASSERT_EQ(d.train.features.rows(), 7);
  ASSERT_EQ(d.train.targets.rows(), 1);
  EXPECT_GT(d.segments.size(), 1U);
  for (int i = 0; i < 15; ++i) {
    const auto& set = i < 10 ? d.train : d.test;
    const int col = i < 10 ? i : i - 10;
    const auto [s, row] = d.sample_origin(i);
    const auto& seg = d.segments[static_cast<std::size_t>(s)];
    const double x = seg.states(row, 0);
    const double y = seg.states(row, 1);
    Eigen::VectorXd expected(7);
    expected << seg.controls(row, 0), 1.0, x, y, x * x, x * y, y * y;
    SCOPED_TRACE("sample " + std::to_string(i));
    EXPECT_EIGEN_NEAR(set.features.col(col), expected, 0.0);
    EXPECT_EQ(set.targets(0, col), seg.states(row + 1, 0));
  }
  EXPECT_THROW((void)d.sample_origin(15), std::out_of_range);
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
    for (const auto& seg : d.segments) {
      for (Eigen::Index i = 0; i < seg.controls.rows(); ++i) {
        sum += seg.controls(i, 0);
        sum2 += seg.controls(i, 0) * seg.controls(i, 0);
        ++n;
      }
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
  for (const auto& seg : d.segments) EXPECT_EQ(seg.controls.cwiseAbs().maxCoeff(), 0.0);
}

TEST(TrainingData, ProcessNoiseIsAddedToEveryComponent) {
  TrainingDataOptions o;
  o.train_points = 400;
  o.sigma_u = 0.0;
  o.noise_sigma = {1e-3, 2e-3};
  const auto d = generate(o, 4);
  ASSERT_TRUE(d.complete);
  Eigen::Vector2d sum2 = Eigen::Vector2d::Zero();
  double n = 0.0;
  for (const auto& seg : d.segments) {
    for (Eigen::Index i = 0; i < seg.controls.rows(); ++i) {
      const Eigen::RowVector2d noise = seg.states.row(i + 1) - henon(seg.states.row(i), 0.0);
      sum2 += noise.cwiseAbs2().transpose();
      n += 1.0;
    }
  }
  EXPECT_EQ(n, 400.0);
  // Sample standard deviation within ~5 standard errors (sigma/sqrt(2n)).
  EXPECT_NEAR(std::sqrt(sum2(0) / n), 1e-3, 5.0 * 1e-3 / std::sqrt(2 * n));
  EXPECT_NEAR(std::sqrt(sum2(1) / n), 2e-3, 5.0 * 2e-3 / std::sqrt(2 * n));
}

TEST(TrainingData, EscapedTrajectoriesRestartFromANewInitialCondition) {
  // sigma_u = 0.5 pushes most trajectories out of the trapping region; what
  // is kept nevertheless stays inside, and the escapes are counted.
  for (const auto& o0 : {TrainingDataOptions{}, discard()}) {
    TrainingDataOptions o = o0;
    o.sigma_u = 0.5;
    const auto d = generate(o, 6);
    ASSERT_TRUE(d.complete);
    EXPECT_GT(d.restarts, 0);
    expect_segments_follow_the_map(d, ngrc::henon_trapping_region());
  }
}

TEST(TrainingData, GivingUpIsReportedAsIncomplete) {
  for (const auto& o0 : {TrainingDataOptions{}, discard()}) {
    TrainingDataOptions o = o0;
    o.sigma_u = 10.0;  // every trajectory escapes at once
    o.max_restarts = 3;
    const auto d = generate(o, 7);
    EXPECT_FALSE(d.complete);
    EXPECT_EQ(d.restarts, 4);
    EXPECT_EQ(d.train.size(), 0);
  }
}

TEST(TrainingData, SameSeedGivesBitIdenticalData) {
  TrainingDataOptions o;
  o.test_points = 20;
  o.noise_sigma = {1e-4, 1e-4};
  const auto a = generate(o, 99);
  const auto b = generate(o, 99);
  const auto c = generate(o, 100);
  ASSERT_EQ(a.segments.size(), b.segments.size());
  for (std::size_t s = 0; s < a.segments.size(); ++s) {
    EXPECT_EQ(a.segments[s].states, b.segments[s].states);
    EXPECT_EQ(a.segments[s].controls, b.segments[s].controls);
  }
  EXPECT_EQ(a.train.features, b.train.features);
  EXPECT_EQ(a.test.targets, b.test.targets);
  EXPECT_NE(a.train.features, c.train.features);  // same shape; segments may differ in length
}

// The Henon map behind the Plant interface only: not a HenonMap, so the
// generator takes its general path (the virtual step, then advance()).
class ForwardedHenon final : public ngrc::Plant {
 public:
  explicit ForwardedHenon(const ngrc::ParameterMap& overrides) : henon_(overrides) {}
  [[nodiscard]] std::unique_ptr<Plant> clone() const override {
    return std::make_unique<ForwardedHenon>(*this);
  }
  [[nodiscard]] std::string_view name() const override { return "forwarded-henon"; }
  [[nodiscard]] int state_dim() const override { return 2; }
  [[nodiscard]] int control_dim() const override { return 1; }
  [[nodiscard]] std::vector<std::string> state_names() const override {
    return henon_.state_names();
  }
  [[nodiscard]] std::vector<ngrc::PlantParameter> parameters() const override {
    return henon_.parameters();
  }
  [[nodiscard]] const ngrc::PlantInfo& info() const override { return henon_.info(); }
  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept override {
    henon_.step(x, u, next);
  }
  [[nodiscard]] ngrc::Region sampling_region() const override { return henon_.sampling_region(); }

 private:
  ngrc::HenonMap henon_;
};

// The HenonMap's inline step (TrainingDataGenerator::step_henon, and the
// discard rule's whole trajectory, henon_trajectory) against the general path
// on the same map: the same draws in the same order, so the same
// segments, restarts and samples bit for bit, with and without process noise
// (also on one component only), for both escape tests and both actions.
TEST(TrainingData, TheHenonMapsInlineStepIsTheGeneralPathBitForBit) {
  const ngrc::ParameterMap overrides{{"g", 0.7}};
  const ngrc::HenonMap henon(overrides);
  const ForwardedHenon forwarded(overrides);
  const FeatureSpec spec;
  struct Case {
    std::vector<double> noise;
    ngrc::EscapeTest escape;
    ngrc::EscapeAction action;
    double sigma_u;
  };
  const std::vector<Case> cases{
      {{}, ngrc::EscapeTest::region, ngrc::EscapeAction::discard, 0.05},
      {{1e-3, 1e-3}, ngrc::EscapeTest::region, ngrc::EscapeAction::discard, 0.05},
      {{0.0, 2e-2}, ngrc::EscapeTest::region, ngrc::EscapeAction::segment, 0.1},
      {{3e-2, 0.0}, ngrc::EscapeTest::diverge, ngrc::EscapeAction::segment, 0.5},
      {{0.0, 1e-2}, ngrc::EscapeTest::diverge, ngrc::EscapeAction::discard, 0.05},
  };
  int restarts = 0;
  for (const Case& c : cases) {
    TrainingDataOptions o;
    o.train_points = 40;
    o.test_points = 60;
    o.noise_sigma = c.noise;
    o.escape = c.escape;
    o.on_escape = c.action;
    o.sigma_u = c.sigma_u;
    o.escape_bound = 5.0;
    o.max_restarts = 100000;
    for (std::uint64_t seed : {1U, 2U, 3U}) {
      ngrc::Rng ra(seed);
      ngrc::Rng rb(seed);
      const auto a = ngrc::generate_training_data(henon, spec, o, ra);
      const auto b = ngrc::generate_training_data(forwarded, spec, o, rb);
      ASSERT_TRUE(a.complete) << "case " << (&c - cases.data()) << ", seed " << seed;
      ASSERT_TRUE(b.complete);
      EXPECT_EQ(a.restarts, b.restarts);
      restarts += a.restarts;
      ASSERT_EQ(a.segments.size(), b.segments.size());
      for (std::size_t s = 0; s < a.segments.size(); ++s) {
        EXPECT_EQ(a.segments[s].states, b.segments[s].states);
        EXPECT_EQ(a.segments[s].controls, b.segments[s].controls);
        EXPECT_EQ(a.segments[s].escaped, b.segments[s].escaped);
      }
      EXPECT_EQ(a.train.features, b.train.features);
      EXPECT_EQ(a.train.targets, b.train.targets);
      EXPECT_EQ(a.test.features, b.test.features);
      EXPECT_EQ(a.test.targets, b.test.targets);
      EXPECT_EQ(ra.next(), rb.next());  // both streams are at the same place
    }
  }
  EXPECT_GT(restarts, 0);  // the escape paths were taken
}

// ---- segments ------------------------------------------------------------------------

// Regression (issue 7): `ngrc train --points 150` at the paper's sigma_u = 0.1
// failed ("100001 trajectories escaped"): an escape threw away the whole
// trajectory, so a run of M steps had to survive all of them. With segments,
// long data sets are routine.
TEST(TrainingSegments, LongDataSetsAtThePapersSigmaU) {
  TrainingDataOptions o;
  o.train_points = 20000;
  o.test_points = 1000;
  o.max_restarts = 100;  // counts only escapes that add no sample
  const auto d = generate(o, 1);
  ASSERT_TRUE(d.complete);
  EXPECT_EQ(d.train.size(), 20000);
  EXPECT_EQ(d.test.size(), 1000);
  EXPECT_GT(d.restarts, 100);  // hundreds of escapes, each keeping its prefix
  EXPECT_EQ(static_cast<int>(d.segments.size()), d.restarts + 1);
  // The old rule cannot do 150 points.
  auto old = discard();
  old.train_points = 150;
  old.max_restarts = 10000;
  EXPECT_FALSE(generate(old, 1).complete);
}

// The first segment is the prefix of the first trajectory, up to (not
// including) the state that escaped: the same draws as the paper's rule, with
// the data before the escape kept.
TEST(TrainingSegments, AnEscapeKeepsThePrefix) {
  TrainingDataOptions o;
  o.train_points = 500;
  const auto d = generate(o, 11);
  ASSERT_TRUE(d.complete);
  ASSERT_GT(d.segments.size(), 1U);
  ASSERT_TRUE(d.segments[0].escaped);
  EXPECT_FALSE(d.segments.back().escaped);
  // Replay the first trajectory by hand.
  ngrc::Rng rng(11);
  const ngrc::Region region = ngrc::henon_trapping_region();
  std::array<double, 2> x{};
  region.sample(rng, x);
  std::vector<std::array<double, 2>> states{x};
  std::vector<double> controls;
  for (;;) {
    const double u = rng.normal(0.1);
    const std::array<double, 2> next{1.0 - 1.4 * x[0] * x[0] + x[1] + u, 0.3 * x[0]};
    if (!region.contains(next)) break;
    controls.push_back(u);
    states.push_back(next);
    x = next;
  }
  const auto& first = d.segments[0];
  ASSERT_EQ(first.states.rows(), static_cast<Eigen::Index>(states.size()));
  ASSERT_GT(first.controls.rows(), 0);
  for (std::size_t i = 0; i < states.size(); ++i) {
    EXPECT_EQ(first.states(static_cast<Eigen::Index>(i), 0), states[i][0]) << i;
    EXPECT_EQ(first.states(static_cast<Eigen::Index>(i), 1), states[i][1]) << i;
  }
  for (std::size_t i = 0; i < controls.size(); ++i) {
    EXPECT_EQ(first.controls(static_cast<Eigen::Index>(i), 0), controls[i]);
  }
  // Its samples lead the training set.
  const auto alone = ngrc::dataset_from_trajectory(FeatureSpec{}, first.states, first.controls);
  EXPECT_EQ(d.train.features.leftCols(alone.size()), alone.features);
}

// Delay taps never span a boundary: the data set of two segments is the two
// data sets built separately, side by side, bit for bit; a segment no longer
// than the delay line adds nothing.
TEST(TrainingSegments, TapsNeverSpanABoundary) {
  FeatureSpec spec;
  spec.taps = 3;
  spec.skip = 2;  // four warm-up steps per segment
  ngrc::TrainingSegment a;
  ngrc::TrainingSegment b;
  ngrc::TrainingSegment short_one;
  a.states.resize(9, 2);
  a.controls.resize(8, 1);
  b.states.resize(7, 2);
  b.controls.resize(6, 1);
  short_one.states.resize(5, 2);  // 4 steps: all warm-up
  short_one.controls.resize(4, 1);
  for (int i = 0; i < 9; ++i) a.states.row(i) << 0.1 * i, -0.05 * i * i;
  for (int i = 0; i < 8; ++i) a.controls(i, 0) = 1.0 + i;
  for (int i = 0; i < 7; ++i) b.states.row(i) << 5.0 - i, 0.3 * i;
  for (int i = 0; i < 6; ++i) b.controls(i, 0) = -2.0 * i;
  short_one.states.setConstant(9.0);
  short_one.controls.setConstant(9.0);
  const auto da = ngrc::dataset_from_trajectory(spec, a.states, a.controls);
  const auto db = ngrc::dataset_from_trajectory(spec, b.states, b.controls);
  ASSERT_EQ(da.size(), 4);
  ASSERT_EQ(db.size(), 2);
  const auto both = ngrc::dataset_from_segments(spec, {a, short_one, b});
  ASSERT_EQ(both.size(), 6);
  EXPECT_EQ(both.features.leftCols(4), da.features);
  EXPECT_EQ(both.features.rightCols(2), db.features);
  EXPECT_EQ(both.targets.leftCols(4), da.targets);
  EXPECT_EQ(both.targets.rightCols(2), db.targets);
  EXPECT_EQ(ngrc::dataset_from_segments(spec, {short_one}).size(), 0);
  // Building over the joined trajectory would have mixed them: four more
  // samples, whose taps reach back into a.
  Eigen::MatrixXd joined_states(15, 2);
  joined_states << a.states.topRows(8), b.states;
  Eigen::MatrixXd joined_controls(14, 1);
  joined_controls << a.controls, b.controls;
  EXPECT_EQ(ngrc::dataset_from_trajectory(spec, joined_states, joined_controls).size(), 10);
  // Shapes are checked per segment.
  b.controls.resize(5, 1);
  EXPECT_THROW((void)ngrc::dataset_from_segments(spec, {a, b}), InputError);
}

// The generator's train and test sets are exactly dataset_from_segments of
// its segments, with delay taps (k = 2, s = 2) and many escapes.
TEST(TrainingSegments, GeneratedDataAreTheUnionOfTheSegments) {
  FeatureSpec spec;
  spec.taps = 2;
  spec.skip = 2;
  TrainingDataOptions o;
  o.train_points = 300;
  o.test_points = 100;
  o.sigma_u = 0.2;
  const auto d = generate(o, 12, spec);
  ASSERT_TRUE(d.complete);
  EXPECT_EQ(d.warmup, 2);
  ASSERT_GT(d.segments.size(), 5U);
  const auto all = ngrc::dataset_from_segments(spec, d.segments);
  ASSERT_EQ(all.size(), 400);
  EXPECT_EQ(all.features.leftCols(300), d.train.features);
  EXPECT_EQ(all.targets.rightCols(100), d.test.targets);
  // Every segment but the last ended in an escape; the last stops at 400.
  for (std::size_t s = 0; s + 1 < d.segments.size(); ++s) EXPECT_TRUE(d.segments[s].escaped);
  EXPECT_GE(d.segments.back().controls.rows(), d.warmup + 1);
}

// The paper's rule (on_escape = discard) keeps the random stream of the code
// before segments existed. These values pin that stream: they are regression
// values, not derived ones, recorded from this code with Rng::normal the
// ziggurat (random.hpp; the polar method's values, recorded from commit
// cb00cdc, were restarts 10368 / 139). The restarts pin the stream alone; the
// weights and test RMSE pin it together with the fit's rounding, and were
// recorded again when designs of up to 16 features moved to PivotedQr
// (pivoted_qr.hpp; the weights moved by at most 1.6e-12 relative, the
// rounding of these designs). The test RMSE was recorded again when the
// residual of designs of up to 16 features moved to one fixed order
// (fixed_order.hpp): 1.72e-16 -> 1.68e-16 for the exact model (its residual
// is rounding), 3.6e-13 relative for the noisy one (the residual, about
// 1e-3, cancels W O of order 1). They must stay bit-identical until the
// generator, the fit's factorisation or the residual's order changes again.
TEST(TrainingSegments, DiscardReproducesThePapersStream) {
  // M_train = 100, M_test = 20, seed 7: the paper's features, then two taps
  // with process noise and the divergence test.
  const std::vector<double> paper{0x1.fffffffffffffp-1,  0x1p+0,
                                  0x1.7e87b3724ed6dp-53, 0x1.ffffffffffffcp-1,
                                  -0x1.6666666666667p+0, 0x1.b72773bf2c3b1p-52,
                                  0x1.b7920b1121b98p-49};
  const std::vector<double> noisy{
      0x1.0023d2477ca53p+0, 0x1.000ad400b2396p+0,   -0x1.62ee47fa17964p-11, 0x1.f8556a6ebb079p-1,
      0x1.493df1101cf89p-8, 0x1.cac7926dd6669p-10,  -0x1.666d49a17386dp+0,  -0x1.7026db692fd92p-4,
      0x1.b616d70c2cc4ap-6, -0x1.cf6b40ed74bcdp-12, -0x1.0922917d5a951p+7,  0x1.3e6efc73325b8p+6,
      0x1.285c772314ed3p-3, -0x1.7e7b7ea90e0bdp+3,  -0x1.66d34542bdd3ap-5,  0x1.72b9a0ae2c7bep-8};
  for (int variant = 0; variant < 2; ++variant) {
    SCOPED_TRACE("variant " + std::to_string(variant));
    ngrc::TrainOptions o;
    o.features = ngrc::default_feature_spec(kHenon);
    o.data.on_escape = ngrc::EscapeAction::discard;
    o.data.train_points = 100;
    o.data.test_points = 20;
    o.seed = 7;
    if (variant == 1) {
      o.data.noise_sigma = {1e-3, 1e-3};
      o.features.taps = 2;
      o.data.escape = ngrc::EscapeTest::diverge;
      o.data.escape_bound = 2.0;
    }
    const auto r = ngrc::train_model(kHenon, o);
    ASSERT_TRUE(r.ok()) << r.brief_report();
    EXPECT_EQ(r.data.restarts, variant == 0 ? 4898 : 72);
    ASSERT_EQ(r.data.segments.size(), 1U);
    const auto& expected = variant == 0 ? paper : noisy;
    ASSERT_EQ(r.fit.weights.cols(), static_cast<Eigen::Index>(expected.size()));
    for (std::size_t j = 0; j < expected.size(); ++j) {
      const double w = r.fit.weights(0, static_cast<Eigen::Index>(j));
      EXPECT_EQ(w, expected[j]) << "weight " << j << ": " << std::hexfloat << w;
    }
    EXPECT_EQ(*r.test_rmse, variant == 0 ? 0x1.843e43d85e5b1p-53 : 0x1.4317b1cdeacfp-10)
        << std::hexfloat << *r.test_rmse;
  }
}

TEST(TrainingSegments, TheBoxOverridesTheRegionForStartsAndEscapes) {
  // A box well inside the attractor: starts from the trapping region would
  // fall outside it, and the attractor leaves it all the time.
  TrainingDataOptions o;
  o.box_lower = {-0.5, -0.2};
  o.box_upper = {0.6, 0.25};
  o.train_points = 200;
  const auto d = generate(o, 13);
  ASSERT_TRUE(d.complete);
  EXPECT_GT(d.restarts, 10);
  const ngrc::Region box = ngrc::Region::box(o.box_lower, o.box_upper);
  expect_segments_follow_the_map(d, box);
  for (const auto& seg : d.segments) {
    const std::array<double, 2> start{seg.states(0, 0), seg.states(0, 1)};
    EXPECT_TRUE(box.contains(start));
  }
  // The same with the paper's rule: the one kept trajectory stays inside.
  // Staying in this box is rare: the restarts until a trajectory of M points
  // stays are geometric, with mean 1/p_M = 8, 34, 636, 6157, 63619 for M = 1
  // .. 5 (measured over seeds 1-200, s.e. 7 %), so max_restarts = 1e5 fails
  // with probability exp(-1e5 p_M): 21 % for M = 5 (which the polar stream
  // passed by chance), e^-157 for M = 3.
  o.on_escape = ngrc::EscapeAction::discard;
  o.train_points = 3;
  const auto kept = generate(o, 13);
  ASSERT_TRUE(kept.complete);
  expect_segments_follow_the_map(kept, box);
  // Without the region test only divergence ends a segment: the states leave
  // the box, the starts are still drawn from it.
  o = {};
  o.box_lower = {-0.5, -0.2};
  o.box_upper = {0.6, 0.25};
  o.escape = ngrc::EscapeTest::diverge;
  o.train_points = 200;
  const auto loose = generate(o, 13);
  ASSERT_TRUE(loose.complete);
  bool left = false;
  for (const auto& seg : loose.segments) {
    const std::array<double, 2> start{seg.states(0, 0), seg.states(0, 1)};
    EXPECT_TRUE(box.contains(start));
    for (Eigen::Index i = 0; i < seg.states.rows(); ++i) {
      const std::array<double, 2> p{seg.states(i, 0), seg.states(i, 1)};
      left = left || !box.contains(p);
    }
  }
  EXPECT_TRUE(left);
}

TEST(TrainingSegments, BadBoxesAreRefusedNamingTheKey) {
  TrainingDataOptions o;
  o.box_lower = {-1.0};
  o.box_upper = {1.0};
  expect_invalid(o, "box_lower needs 2 values (one per state component of 'henon': x, y), got 1");
  o.box_lower = {-1.0, -1.0};
  expect_invalid(o, "box_upper needs 2 values");
  o.box_upper = {1.0, -1.0};
  expect_invalid(o,
                 "box_lower must be below box_upper in every component, got -1 >= -1 for "
                 "component 1 (y)");
  o.box_upper = {1.0, NAN};
  expect_invalid(o, "box_upper must be finite, got nan");
  o.box_upper = {};
  expect_invalid(o, "box_lower and box_upper go together, got 2 and 0 values");
  EXPECT_THROW((void)ngrc::enum_from_name<ngrc::EscapeAction>("drop"), InputError);
  try {
    (void)ngrc::enum_from_name<ngrc::EscapeAction>("drop");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("drop"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("segment"), std::string::npos) << e.what();
  }
}

TEST(TrainingData, DelayTapsSpendTheirWarmupBeforeTheFirstSample) {
  // Observe x only, k = 2 taps: the first sample is (u_1, c, x_1, x_0, ...)
  // with target x_2.
  FeatureSpec spec;
  spec.observed = {0};
  spec.taps = 2;
  TrainingDataOptions o = discard();
  o.train_points = 10;
  const auto d = generate(o, 8, spec);
  ASSERT_TRUE(d.complete);
  ASSERT_EQ(d.segments.size(), 1U);
  const auto& states = d.segments[0].states;
  const auto& controls = d.segments[0].controls;
  ASSERT_EQ(states.rows(), 12);
  ASSERT_EQ(d.train.size(), 10);
  for (int j = 0; j < 10; ++j) {
    const int i = j + 1;
    const double x = states(i, 0);
    const double xm = states(i - 1, 0);
    Eigen::VectorXd expected(7);
    expected << controls(i, 0), 1.0, x, xm, x * x, x * xm, xm * xm;
    EXPECT_EIGEN_NEAR(d.train.features.col(j), expected, 0.0);
    EXPECT_EQ(d.train.targets(0, j), states(i + 1, 0));
    // Why two taps of x suffice: y_i = b x_{i-1} on the noise-free plant.
    EXPECT_DOUBLE_EQ(states(i, 1), 0.3 * xm);
  }
}

// Without delay taps the linear part is read from the states directly (no
// delay line): the observed components in the spec's order, also a subset.
TEST(DatasetFromTrajectory, WithoutTapsTheLinearPartIsTheObservedStateInOrder) {
  Eigen::MatrixXd states(4, 3);
  Eigen::MatrixXd controls(3, 1);
  for (int i = 0; i < 4; ++i) states.row(i) << 0.5 + i, -0.25 * i, 3.0 - i;
  for (int i = 0; i < 3; ++i) controls(i, 0) = 7.0 + i;
  FeatureSpec spec;
  spec.state_dim = 3;
  spec.observed = {2, 0};
  spec.outputs = {1};
  const auto data = ngrc::dataset_from_trajectory(spec, states, controls);
  ASSERT_EQ(data.size(), 3);
  ASSERT_EQ(data.features.rows(), 7);  // u, c, z, x, z^2, z*x, x^2
  for (int i = 0; i < 3; ++i) {
    const double x = states(i, 0);
    const double z = states(i, 2);
    const Eigen::VectorXd expected =
        (Eigen::VectorXd(7) << 7.0 + i, 1.0, z, x, z * z, z * x, x * x).finished();
    EXPECT_EQ(data.features.col(i), expected) << "sample " << i;
    EXPECT_EQ(data.targets(0, i), states(i + 1, 1));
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
