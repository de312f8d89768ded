// Heap allocations in the inner loops of a sweep (issue 9, item 5): the
// batched closed loop's step loop, and training model after model with a
// reused Trainer / TrainingDataGenerator.
//
// Eigen allocates with std::malloc, not operator new, so this file counts at
// the C level: malloc, calloc and realloc are replaced by counting wrappers
// around glibc's own (operator new allocates through malloc, so it is
// counted too). A test executable is this one file, so the wrappers replace
// the allocator of this program only.
#include <gtest/gtest.h>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "heap_counter.hpp"
#include "ngrc/core/batch_closed_loop.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/ridge.hpp"
#include "ngrc/core/train.hpp"

namespace {

const ngrc::HenonMap kHenon({}, false);

template <class F>
long allocations(F&& f) {
  const long before = g_heap.load();
  f();
  return g_heap.load() - before;
}

TEST(SweepAllocations, TheCounterSeesEigenAndNew) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  // The counter must be able to fail: an Eigen matrix and a vector allocate.
  EXPECT_EQ(allocations([] {
              Eigen::MatrixXd m(3, 3);
              m.setZero();
              EXPECT_EQ(m.sum(), 0.0);
            }),
            1);
  EXPECT_EQ(allocations([] {
              std::vector<double> v(5, 1.0);
              EXPECT_EQ(v.size(), 5U);
            }),
            1);
}

// The batch's step loop allocates nothing: a block's allocations (its lane
// arrays and streams, made once per block) are the same for 10 steps as for
// 150, with noise and divergent lanes (K = 1.5) included.
TEST(SweepAllocations, BatchStepLoopDoesNotAllocate) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  ngrc::TrainOptions o;
  o.seed = 3;
  const ngrc::TrainResult trained = ngrc::train_model(kHenon, o);
  ASSERT_TRUE(trained.ok());
  const auto& spec = o.features;
  const ngrc::DesiredTrajectory target = ngrc::DesiredTrajectory::fixed_point(kHenon, spec, 2);
  const std::vector<double> x0{0.63, 0.19};
  const std::vector<double> sigma{1e-3, 1e-3};
  std::vector<long> counts;
  for (int steps : {10, 150}) {
    ngrc::ClosedLoopOptions options;
    options.steps = steps;
    ngrc::ControlMetrics metrics;
    metrics.rmse_begin = 0;
    metrics.rmse_end = steps;
    metrics.settle_threshold = 1e-3;
    ngrc::BatchClosedLoop batch(kHenon, spec, options, metrics);
    const int t = batch.add_target(target);
    std::vector<std::size_t> lanes;
    for (int l = 0; l < 64; ++l) {
      const double k = -1.5 + 3.0 * l / 63.0;
      lanes.push_back(
          batch.add(ngrc::Controller(*trained.model, Eigen::MatrixXd::Constant(1, 1, k)), t, x0,
                    sigma, 100 + static_cast<std::uint64_t>(l)));
    }
    std::vector<ngrc::BatchRunSummary> out(lanes.size());
    batch.run_lanes(lanes, out);  // warm-up (nothing is cached, but be fair)
    counts.push_back(allocations([&] { batch.run_lanes(lanes, out); }));
    int diverged = 0;
    for (const auto& s : out) diverged += s.status == ngrc::RunStatus::diverged ? 1 : 0;
    if (steps == 150) EXPECT_GT(diverged, 0);
  }
  EXPECT_EQ(counts[0], counts[1]);
  EXPECT_GT(counts[0], 0);  // the per-block setup is counted (the test could fail)
}

// Once its buffers have held a dataset of the shape, the generator writes
// the next one without allocating (discard rule: one segment of fixed length).
TEST(SweepAllocations, RepeatedDataGenerationDoesNotAllocate) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  ngrc::TrainOptions o;
  o.data.on_escape = ngrc::EscapeAction::discard;
  o.data.test_points = 5;
  ngrc::TrainingDataGenerator generator(kHenon, o.features, o.data);
  ngrc::TrainingData data;
  ngrc::Rng warm(1);
  generator.generate(warm, data);
  for (std::uint64_t seed = 2; seed < 40; ++seed) {
    ngrc::Rng rng(seed);
    EXPECT_EQ(allocations([&] { generator.generate(rng, data); }), 0) << "seed " << seed;
    ASSERT_TRUE(data.complete);
  }
}

// Fig. 3's measurement reading: the measured copy of a dataset, taken into
// kept storage, and its samples rewritten, without allocating once the
// storage has held a dataset of the shape.
TEST(SweepAllocations, RewritingMeasuredDataDoesNotAllocate) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  ngrc::TrainOptions o;
  o.data.on_escape = ngrc::EscapeAction::discard;
  o.data.test_points = 5;
  ngrc::TrainingDataGenerator generator(kHenon, o.features, o.data);
  ngrc::TrainingData data;
  ngrc::TrainingData measured;
  ngrc::Rng warm(1);
  generator.generate(warm, data);
  measured.segments = data.segments;
  generator.rewrite_datasets(measured);
  for (std::uint64_t seed = 2; seed < 20; ++seed) {
    ngrc::Rng rng(seed);
    generator.generate(rng, data);
    EXPECT_EQ(allocations([&] {
                measured.segments = data.segments;
                measured.segments.front().states(0, 0) += 1e-3;
                generator.rewrite_datasets(measured);
              }),
              0)
        << "seed " << seed;
  }
}

// After its first fit, a RidgeWorkspace fits new data of the same shape
// without allocating into a reused RidgeFit, and with exactly one
// allocation (the weights) into a fresh one: the QR, the condition number,
// the solve and the training RMSE run in its storage. The Trainer's fits
// (alpha 0 and alpha > 0) and a three-output fit.
TEST(SweepAllocations, RidgeWorkspaceAllocatesOnlyFreshWeights) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  ngrc::TrainOptions o;
  ngrc::TrainingDataGenerator generator(kHenon, o.features, o.data);
  ngrc::TrainingData data;
  ngrc::Rng warm_rng(1);
  generator.generate(warm_rng, data);
  Eigen::MatrixXd wide_targets(3, data.train.size());
  for (const double alpha : {0.0, 1e-6}) {
    for (const int outputs : {1, 3}) {
      ngrc::RidgeWorkspace workspace;
      ngrc::RidgeFit fit;
      const auto targets = [&]() -> const Eigen::MatrixXd& {
        if (outputs == 1) return data.train.targets;
        for (int q = 0; q < 3; ++q) wide_targets.row(q) = (q + 1.0) * data.train.targets;
        return wide_targets;
      };
      workspace.fit(data.train.features, targets(), alpha, fit);
      EXPECT_GT(allocations([&] {
                  ngrc::RidgeWorkspace cold;
                  ngrc::RidgeFit first;
                  cold.fit(data.train.features, targets(), alpha, first);
                }),
                1)
          << "a first fit allocates its storage (the test could fail)";
      for (std::uint64_t seed = 2; seed < 20; ++seed) {
        ngrc::Rng rng(seed);
        generator.generate(rng, data);
        const Eigen::MatrixXd& y = targets();
        EXPECT_EQ(allocations([&] { workspace.fit(data.train.features, y, alpha, fit); }), 0)
            << "alpha " << alpha << ", seed " << seed;
        ASSERT_TRUE(fit.ok());
        ngrc::RidgeFit fresh;
        EXPECT_EQ(allocations([&] { workspace.fit(data.train.features, y, alpha, fresh); }), 1)
            << "alpha " << alpha << ", seed " << seed;
      }
    }
  }
}

// Once warm, a Trainer trains model after model without allocating: the
// data (TrainingDataGenerator), the fit (RidgeWorkspace), the NRMSEs
// (NrmseStorage), the training info and the model (Model::set_training) all
// reuse the storage of the previous training. The paper's sweep settings (10
// points, alpha 0, no test points, the discard rule), and 15 + 8 points at
// alpha 1e-9 with held-out samples. Not covered: trainings with process
// noise and held-out samples, whose warning bound factors the design.
TEST(SweepAllocations, AWarmTrainerDoesNotAllocate) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  ngrc::TrainOptions paper;
  paper.data.on_escape = ngrc::EscapeAction::discard;
  ngrc::TrainOptions held_out;
  held_out.data.train_points = 15;
  held_out.data.test_points = 8;
  held_out.data.on_escape = ngrc::EscapeAction::discard;
  held_out.alpha = 1e-9;
  for (const ngrc::TrainOptions& o : {paper, held_out}) {
    ngrc::Trainer trainer(kHenon, o);
    (void)trainer.train(1);
    (void)trainer.train(2);
    for (std::uint64_t seed = 3; seed < 40; ++seed) {
      EXPECT_EQ(allocations([&] { (void)trainer.train(seed); }), 0) << "seed " << seed;
      const ngrc::TrainResult& r = trainer.result();
      ASSERT_TRUE(r.ok()) << "seed " << seed;
      ASSERT_TRUE(r.model.has_value());
      EXPECT_EQ(r.model->info().seed, seed);
      EXPECT_EQ(r.test_nrmse.has_value(), o.data.test_points > 0);
    }
  }
  // The count can fail: a trainer whose model is moved out allocates the
  // next one.
  ngrc::Trainer trainer(kHenon, paper);
  (void)trainer.train(1);
  (void)trainer.train(2);
  const ngrc::Model taken = std::move(*trainer.result().model);
  EXPECT_GT(allocations([&] { (void)trainer.train(3); }), 0);
  EXPECT_EQ(taken.info().seed, 2U);
}

// A noise-sweep trial's setup after its training (control_experiments.cpp):
// the perturbed model copied into a kept one and perturbed in place, K, and
// the kept controller reset. Warm, none of it allocates.
TEST(SweepAllocations, AWarmTrialSetupDoesNotAllocate) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  ngrc::TrainOptions paper;
  paper.data.on_escape = ngrc::EscapeAction::discard;
  ngrc::Trainer trainer(kHenon, paper);
  std::optional<ngrc::Model> perturbed;
  Eigen::MatrixXd gain;
  std::optional<ngrc::Controller> controller;
  auto setup = [&](std::uint64_t seed, double k) {
    const ngrc::TrainResult& r = trainer.train(seed);
    ASSERT_TRUE(r.ok());
    const long n = allocations([&] {
      ngrc::Rng rng(seed);
      if (perturbed) {
        *perturbed = *r.model;
      } else {
        perturbed.emplace(*r.model);
      }
      perturbed->perturb(1e-3, rng, true);
      gain = k * Eigen::MatrixXd::Identity(1, 1);
      if (controller) {
        controller->reset(*perturbed, gain);
      } else {
        controller.emplace(*perturbed, gain);
      }
    });
    if (seed > 1) {
      EXPECT_EQ(n, 0) << "seed " << seed;
    } else {
      EXPECT_GT(n, 0);  // the first trial makes the kept objects
    }
    EXPECT_EQ(controller->model().weights(), perturbed->weights());
    EXPECT_EQ(controller->gain()(0, 0), k);
  };
  for (std::uint64_t seed = 1; seed < 30; ++seed)
    setup(seed, -0.5 + 0.05 * static_cast<double>(seed));
}

}  // namespace
