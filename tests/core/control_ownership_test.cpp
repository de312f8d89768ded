// Controller and ControlLoop own what they use (issue 6): a temporary model,
// controller, target or plant passed to them cannot dangle, and the control
// step stays allocation-free.
//
// The regression tests replace the caller's object after construction (an
// std::optional re-emplaced in place, so the old address now holds other
// values): with the old raw pointers the loop would read the new values and
// the comparison with an untouched reference run would fail.
#include <gtest/gtest.h>
#include <Eigen/Core>
#include <array>
#include <atomic>
#include <cstdlib>
#include <new>
#include <optional>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

#include "heap_counter.hpp"

namespace {

using ngrc::ClosedLoopOptions;
using ngrc::Controller;
using ngrc::ControlLoop;
using ngrc::DesiredTrajectory;
using ngrc::HenonMap;
using ngrc::Model;

const Model& paper_model() {
  static const Model model = [] {
    const HenonMap plant({}, false);
    ngrc::TrainOptions o;
    o.seed = 1;
    auto r = ngrc::train_model(plant, o);
    if (!r.ok()) throw std::runtime_error(r.brief_report());
    return *r.model;
  }();
  return model;
}

Eigen::Vector2d start() {
  const HenonMap plant({}, false);
  return ngrc::find_orbit(plant, 1, 1).points.row(0).transpose();
}

Eigen::MatrixXd gain(double k) {
  return Eigen::MatrixXd::Constant(1, 1, k);
}

// The states of `steps` iterations of `loop`.
Eigen::MatrixXd trajectory(ControlLoop& loop, int steps) {
  Eigen::MatrixXd x(steps + 1, 2);
  x.row(0) << loop.state()[0], loop.state()[1];
  for (int i = 0; i < steps; ++i) {
    EXPECT_TRUE(loop.step());
    x.row(i + 1) << loop.state()[0], loop.state()[1];
  }
  return x;
}

// The reference: everything named and alive for the whole run.
Eigen::MatrixXd reference_run(int steps) {
  const HenonMap plant({}, false);
  const Controller controller(paper_model(), gain(0.9));
  const auto target = DesiredTrajectory::fixed_point(plant, paper_model().spec(), 2);
  const Eigen::Vector2d x0 = start();
  ControlLoop loop(plant, paper_model(), controller, target, {x0.data(), 2}, {});
  return trajectory(loop, steps);
}

TEST(ControllerOwnership, KeepsItsOwnCopyOfTheModel) {
  std::optional<Model> model(paper_model());
  const Controller controller(*model, gain(0.9));
  // Overwrite the caller's model in place with very different weights.
  Eigen::MatrixXd w = Eigen::MatrixXd::Constant(1, 7, 3.0);
  model.emplace(paper_model().spec(), w, paper_model().feature_names(), ngrc::TrainingInfo{});
  EXPECT_EQ(controller.model().weights(), paper_model().weights());
  const std::array<double, 6> o_x{1.0, 0.3, 0.1, 0.09, 0.03, 0.01};
  const std::array<double, 1> y{0.3};
  const std::array<double, 1> y_des{-1.13135};
  std::array<double, 1> u{};
  Controller copy = controller;
  copy.compute(o_x, y, y_des, y_des, u);
  std::array<double, 1> expected{};
  Controller fresh(paper_model(), gain(0.9));
  fresh.compute(o_x, y, y_des, y_des, expected);
  EXPECT_EQ(u[0], expected[0]);
}

TEST(ControllerOwnership, ATemporaryModelIsSafe) {
  // The call of the issue: Controller c(model.perturbed(...), K).
  ngrc::Rng rng(3);
  const Controller c(paper_model().perturbed(0.0, rng, true), gain(0.9));
  EXPECT_EQ(c.model().weights(), paper_model().weights());
}

TEST(ControlLoopOwnership, OutlivesTheControllerTargetAndPlantItWasGiven) {
  const int steps = 60;
  const Eigen::MatrixXd expected = reference_run(steps);
  std::optional<HenonMap> plant(std::in_place, HenonMap::Parameters{}, false);
  std::optional<Controller> controller(std::in_place, paper_model(), gain(0.9));
  std::optional<DesiredTrajectory> target(
      DesiredTrajectory::fixed_point(*plant, paper_model().spec(), 2));
  const Eigen::Vector2d x0 = start();
  ControlLoop loop(*plant, paper_model(), *controller, *target, {x0.data(), 2}, {});
  // Replace all three in place: another map, another gain, another target.
  plant.emplace(HenonMap::Parameters{1.2, 0.2, 0.5, 1.0}, false);
  controller.emplace(paper_model(), gain(-0.5));
  target.emplace(Eigen::MatrixXd::Constant(1, 1, 0.25));
  EXPECT_EQ(trajectory(loop, steps), expected);
}

TEST(ControlLoopOwnership, TemporariesCanBePassedDirectly) {
  const int steps = 60;
  const Eigen::MatrixXd expected = reference_run(steps);
  const Eigen::Vector2d x0 = start();
  ControlLoop loop(HenonMap({}, false), paper_model(), Controller(paper_model(), gain(0.9)),
                   DesiredTrajectory::fixed_point(HenonMap({}, false), paper_model().spec(), 2),
                   {x0.data(), 2}, {});
  EXPECT_EQ(trajectory(loop, steps), expected);
}

TEST(ControlLoopOwnership, ACopyStepsIndependently) {
  const Eigen::MatrixXd expected = reference_run(40);
  const HenonMap plant({}, false);
  const auto target = DesiredTrajectory::fixed_point(plant, paper_model().spec(), 2);
  const Eigen::Vector2d x0 = start();
  ControlLoop a(plant, paper_model(), Controller(paper_model(), gain(0.9)), target, {x0.data(), 2},
                {});
  (void)trajectory(a, 20);
  ControlLoop b = a;  // at iteration 20
  const Eigen::MatrixXd rest_a = trajectory(a, 20);
  const Eigen::MatrixXd rest_b = trajectory(b, 20);
  EXPECT_EQ(rest_a, rest_b);
  EXPECT_EQ(rest_a, expected.bottomRows(21));
  EXPECT_EQ(a.iteration(), 40);
  EXPECT_EQ(b.iteration(), 40);
}

TEST(ControlLoopOwnership, TheControllerMustBeForTheModelsFeatures) {
  ngrc::FeatureSpec spec;
  spec.orders = {2, 3};
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(1, spec.total_dim());
  w(0, 0) = 1.0;
  const Model other(spec, w, spec.feature_names({"x", "y"}), {});
  const HenonMap plant({}, false);
  const Eigen::Vector2d x0 = start();
  expect_input_error(
      [&] {
        ControlLoop loop(plant, paper_model(), Controller(other, gain(0.5)),
                         DesiredTrajectory(Eigen::MatrixXd::Zero(1, 1)), {x0.data(), 2}, {});
      },
      "the controller was built for a model with other features");
}

TEST(ControlLoopAllocation, StepAndResetDoNotAllocate) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  const HenonMap plant({}, false);
  const auto target = DesiredTrajectory::fixed_point(plant, paper_model().spec(), 2);
  const Eigen::Vector2d x0 = start();
  ClosedLoopOptions noisy;
  noisy.process_noise = {1e-6, 1e-6};
  for (const ClosedLoopOptions& options : {ClosedLoopOptions{}, noisy}) {
    ControlLoop loop(plant, paper_model(), Controller(paper_model(), gain(0.9)), target,
                     {x0.data(), 2}, options);
    const long before = g_heap.load();
    for (int i = 0; i < 1000; ++i) ASSERT_TRUE(loop.step());
    loop.reset({x0.data(), 2});
    for (int i = 0; i < 10; ++i) ASSERT_TRUE(loop.step());
    EXPECT_EQ(g_heap.load() - before, 0);
  }
}

}  // namespace
