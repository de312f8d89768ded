// The reusable Trainer and TrainingDataGenerator (train.hpp,
// training_data.hpp): one of them trains model after model in the buffers of
// the previous one, and each result must be, bit for bit, what a fresh
// train_model / generate_training_data gives for that seed, whatever was
// trained before (datasets of other shapes: more or fewer segments, escapes,
// failed fits).
#include <gtest/gtest.h>
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/core/training_data.hpp"

namespace {

using ngrc::TrainOptions;
using ngrc::TrainResult;
using ngrc::TrainStatus;

const ngrc::HenonMap kHenon({}, false);

// Same bits (NaN-safe: == would fail on NaN, the memory compare does not).
bool same(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 || std::memcmp(a.data(), b.data(),
                                       sizeof(double) * static_cast<std::size_t>(a.size())) == 0);
}

void expect_same_data(const ngrc::TrainingData& a, const ngrc::TrainingData& b) {
  EXPECT_EQ(a.complete, b.complete);
  EXPECT_EQ(a.restarts, b.restarts);
  EXPECT_EQ(a.warmup, b.warmup);
  ASSERT_EQ(a.segments.size(), b.segments.size());
  for (std::size_t s = 0; s < a.segments.size(); ++s) {
    EXPECT_TRUE(same(a.segments[s].states, b.segments[s].states)) << "segment " << s;
    EXPECT_TRUE(same(a.segments[s].controls, b.segments[s].controls)) << "segment " << s;
    EXPECT_EQ(a.segments[s].escaped, b.segments[s].escaped) << "segment " << s;
  }
  EXPECT_TRUE(same(a.train.features, b.train.features));
  EXPECT_TRUE(same(a.train.targets, b.train.targets));
  EXPECT_TRUE(same(a.test.features, b.test.features));
  EXPECT_TRUE(same(a.test.targets, b.test.targets));
}

void expect_same(const TrainResult& a, const TrainResult& b) {
  EXPECT_EQ(a.status, b.status);
  expect_same_data(a.data, b.data);
  EXPECT_TRUE(same(a.fit.weights, b.fit.weights));
  EXPECT_EQ(a.fit.status, b.fit.status);
  EXPECT_EQ(a.fit.rank, b.fit.rank);
  EXPECT_EQ(a.fit.alpha, b.fit.alpha);
  EXPECT_EQ(a.fit.samples, b.fit.samples);
  EXPECT_EQ(a.fit.condition_number, b.fit.condition_number);
  EXPECT_EQ(a.fit.train_rmse, b.fit.train_rmse);
  EXPECT_EQ(a.test_rmse, b.test_rmse);
  EXPECT_EQ(a.train_nrmse.has_value(), b.train_nrmse.has_value());
  if (a.train_nrmse && b.train_nrmse) {
    EXPECT_EQ(a.train_nrmse->pooled, b.train_nrmse->pooled);
    EXPECT_EQ(a.train_nrmse->per_output, b.train_nrmse->per_output);
  }
  EXPECT_EQ(a.test_nrmse.has_value(), b.test_nrmse.has_value());
  if (a.test_nrmse && b.test_nrmse) {
    EXPECT_EQ(a.test_nrmse->pooled, b.test_nrmse->pooled);
    EXPECT_EQ(a.test_nrmse->per_output, b.test_nrmse->per_output);
  }
  EXPECT_EQ(a.collinear, b.collinear);
  EXPECT_EQ(a.warning, b.warning);
  EXPECT_EQ(a.brief_report(), b.brief_report());
  ASSERT_EQ(a.model.has_value(), b.model.has_value());
  if (!a.model) return;
  EXPECT_TRUE(same(a.model->weights(), b.model->weights()));
  EXPECT_TRUE(a.model->spec() == b.model->spec());
  EXPECT_EQ(a.model->feature_names(), b.model->feature_names());
  EXPECT_EQ(a.model->info().seed, b.model->info().seed);
  EXPECT_EQ(a.model->info().restarts, b.model->info().restarts);
  EXPECT_TRUE(a.model->info().plant == b.model->info().plant);
  // The whole model as its file records it: every field of the training info.
  EXPECT_EQ(a.model->to_json().dump(), b.model->to_json().dump());
}

// Options whose datasets differ in shape from seed to seed: a small box the
// map leaves often (segments of varying number and length, escapes), or the
// paper's discard rule.
TrainOptions escaping(ngrc::EscapeAction action, int taps, int test_points) {
  TrainOptions o;
  o.features.taps = taps;
  o.data.train_points = 12;
  o.data.test_points = test_points;
  o.data.sigma_u = 0.2;
  o.data.on_escape = action;
  o.data.box_lower = {-0.8, -0.3};
  o.data.box_upper = {0.9, 0.3};
  o.data.max_restarts = 1000;
  return o;
}

void check_sequence(const TrainOptions& options, int seeds, int* escaped_runs = nullptr) {
  ngrc::Trainer trainer(kHenon, options);
  int segments_seen_max = 0;
  for (int s = 0; s < seeds; ++s) {
    // Seeds out of order, some twice: the reused buffers must not matter.
    const std::uint64_t seed = 1 + static_cast<std::uint64_t>((s * 7) % seeds);
    TrainOptions fresh = options;
    fresh.seed = seed;
    const TrainResult expected = ngrc::train_model(kHenon, fresh);
    const TrainResult& got = trainer.train(seed);
    SCOPED_TRACE("seed " + std::to_string(seed));
    expect_same(got, expected);
    segments_seen_max = std::max(segments_seen_max, static_cast<int>(got.data.segments.size()));
    if (escaped_runs != nullptr && got.data.restarts > 0) ++*escaped_runs;
  }
  EXPECT_GE(segments_seen_max, 1);
}

TEST(Trainer, SegmentsOfVaryingShapeMatchFreshTraining) {
  int escaped = 0;
  check_sequence(escaping(ngrc::EscapeAction::segment, 1, 5), 40, &escaped);
  EXPECT_GT(escaped, 10);  // the shapes did change from seed to seed
  check_sequence(escaping(ngrc::EscapeAction::segment, 2, 0), 30);
}

TEST(Trainer, DiscardRuleMatchesFreshTraining) {
  int escaped = 0;
  check_sequence(escaping(ngrc::EscapeAction::discard, 1, 3), 40, &escaped);
  EXPECT_GT(escaped, 10);
}

TEST(Trainer, FailuresBetweenSuccessesLeaveNothingBehind) {
  // Escapes that exhaust max_restarts for some seeds, rank-deficient fits
  // (6 samples, 7 features) for none: mixed with good fits the statuses and
  // everything reset must come out as from a fresh train_model.
  TrainOptions o = escaping(ngrc::EscapeAction::discard, 1, 0);
  o.data.max_restarts = 400;  // about half the seeds need more restarts
  int failed = 0;
  int ok = 0;
  ngrc::Trainer trainer(kHenon, o);
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    TrainOptions fresh = o;
    fresh.seed = seed;
    const TrainResult expected = ngrc::train_model(kHenon, fresh);
    const TrainResult& got = trainer.train(seed);
    SCOPED_TRACE("seed " + std::to_string(seed));
    expect_same(got, expected);
    (got.status == TrainStatus::escaped ? failed : ok) += 1;
  }
  EXPECT_GT(failed, 3) << ok;
  EXPECT_GT(ok, 3) << failed;

  TrainOptions few;
  few.data.train_points = 6;
  ngrc::Trainer rank(kHenon, few);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    TrainOptions fresh = few;
    fresh.seed = seed;
    expect_same(rank.train(seed), ngrc::train_model(kHenon, fresh));
    EXPECT_EQ(rank.result().status, TrainStatus::rank_deficient);
  }
}

TEST(Trainer, AutoAlphaAndNoiseMatchFreshTraining) {
  TrainOptions o;
  o.data.train_points = 20;
  o.data.test_points = 10;
  o.data.noise_sigma = {1e-3, 1e-3};
  o.auto_alpha = true;
  check_sequence(o, 10);
}

TEST(Trainer, FixedAlphaWithHeldOutSamplesMatchesFreshTraining) {
  TrainOptions o;
  o.data.train_points = 15;
  o.data.test_points = 8;
  o.data.noise_sigma = {1e-4, 0.0};
  o.alpha = 1e-9;
  check_sequence(o, 12);
}

// The Trainer reuses the previous result's model only while the result still
// holds it: a model moved out (from the optional, or out of it) stays the
// caller's, and the next training is still a fresh train_model's.
TEST(Trainer, ModelsMovedOutOfTheResultStayIntact) {
  const TrainOptions o;
  ngrc::Trainer trainer(kHenon, o);
  const auto fresh = [&](std::uint64_t seed) {
    TrainOptions f = o;
    f.seed = seed;
    return ngrc::train_model(kHenon, f);
  };
  std::vector<ngrc::Model> kept;
  for (std::uint64_t seed = 1; seed <= 9; ++seed) {
    TrainResult& got = trainer.train(seed);
    SCOPED_TRACE("seed " + std::to_string(seed));
    const TrainResult expected = fresh(seed);
    expect_same(got, expected);
    ASSERT_TRUE(got.model.has_value());
    if (seed % 3 == 1) kept.push_back(std::move(*got.model));  // the optional stays engaged
    if (seed % 3 == 2) {
      std::optional<ngrc::Model> taken = std::move(got.model);
      kept.push_back(std::move(*taken));
    }
  }
  ASSERT_EQ(kept.size(), 6U);
  const std::vector<std::uint64_t> seeds{1, 2, 4, 5, 7, 8};
  for (std::size_t k = 0; k < kept.size(); ++k) {
    const TrainResult expected = fresh(seeds[k]);
    EXPECT_EQ(kept[k].to_json().dump(), expected.model->to_json().dump()) << "seed " << seeds[k];
  }
}

TEST(TrainingDataGenerator, MatchesGenerateTrainingData) {
  const TrainOptions o = escaping(ngrc::EscapeAction::segment, 2, 4);
  ngrc::TrainingDataGenerator generator(kHenon, o.features, o.data);
  ngrc::TrainingData reused;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    ngrc::Rng a(seed);
    ngrc::Rng b(seed);
    generator.generate(a, reused);
    const ngrc::TrainingData fresh = ngrc::generate_training_data(kHenon, o.features, o.data, b);
    SCOPED_TRACE("seed " + std::to_string(seed));
    expect_same_data(reused, fresh);
    EXPECT_EQ(a.next(), b.next());  // the same draws were taken
  }
}

// rewrite_datasets after measurement noise on every state (Fig. 3's
// measurement reading): the samples are those of dataset_from_segments on the
// changed segments, the first train_points the training set, bit for bit;
// with the states unchanged it writes what generate() wrote. Segments with
// escapes (several per dataset) and two delay taps, whose samples read the
// states before them.
TEST(TrainingDataGenerator, RewriteGivesTheSamplesOfTheChangedSegments) {
  const TrainOptions o = escaping(ngrc::EscapeAction::segment, 2, 4);
  ngrc::TrainingDataGenerator generator(kHenon, o.features, o.data);
  ngrc::TrainingData data;
  std::size_t most_segments = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    ngrc::Rng rng(seed);
    generator.generate(rng, data);
    ASSERT_TRUE(data.complete);
    most_segments = std::max(most_segments, data.segments.size());
    const ngrc::TrainingData generated = data;
    generator.rewrite_datasets(data);
    expect_same_data(data, generated);
    ngrc::Rng noise(seed + 100);
    for (ngrc::TrainingSegment& piece : data.segments) {
      for (Eigen::Index i = 0; i < piece.states.size(); ++i) piece.states(i) += noise.normal(1e-3);
    }
    generator.rewrite_datasets(data);
    const ngrc::Dataset all = ngrc::dataset_from_segments(o.features, data.segments);
    const Eigen::Index m = o.data.train_points;
    EXPECT_TRUE(same(data.train.features, all.features.leftCols(m)));
    EXPECT_TRUE(same(data.train.targets, all.targets.leftCols(m)));
    EXPECT_TRUE(same(data.test.features, all.features.rightCols(all.size() - m)));
    EXPECT_TRUE(same(data.test.targets, all.targets.rightCols(all.size() - m)));
    EXPECT_FALSE(same(data.train.features, generated.train.features));
  }
  EXPECT_GT(most_segments, 1U);  // escapes did split some datasets
}

TEST(TrainingDataGenerator, RewriteRefusesSegmentsThatDoNotFit) {
  TrainOptions o;  // M_train = 10
  o.data.on_escape = ngrc::EscapeAction::discard;
  o.data.test_points = 4;
  ngrc::TrainingDataGenerator generator(kHenon, o.features, o.data);
  ngrc::TrainingData data;
  ngrc::Rng rng(1);
  generator.generate(rng, data);
  ASSERT_EQ(data.segments.size(), 1U);
  const ngrc::TrainingData generated = data;

  // Refused before anything is written: the samples stay those of generate().
  const auto expect_refused = [&](ngrc::TrainingData& bad, const std::string& message) {
    try {
      generator.rewrite_datasets(bad);
      ADD_FAILURE() << "accepted; expected: " << message;
    } catch (const ngrc::InputError& e) {
      EXPECT_EQ(e.what(), message);
    }
    EXPECT_TRUE(same(bad.train.features, generated.train.features));
    EXPECT_TRUE(same(bad.test.targets, generated.test.targets));
  };
  ngrc::TrainingData short_one = generated;
  ngrc::TrainingSegment& piece = short_one.segments.front();
  piece.states.conservativeResize(piece.states.rows() - 1, Eigen::NoChange);
  piece.controls.conservativeResize(piece.controls.rows() - 1, Eigen::NoChange);
  expect_refused(short_one,
                 "training data: the segments hold 13 samples, the generator writes "
                 "train_points + test_points = 14");
  ngrc::TrainingData wide = generated;
  wide.segments.front().states.conservativeResize(Eigen::NoChange, 3);
  expect_refused(wide,
                 "training data: segment 0 has states 15 x 3 and controls 14 x 1; this plant "
                 "needs 2 state and 1 control columns and one more state row than control rows");
}

}  // namespace
