// The online controller (online_controller.hpp): one object from a
// measurement to u, the code path shared by the simulated closed loop and a
// real-time loop.
//
// The paper's model (Henon, 10 clean points, alpha = 0) represents the plant
// exactly, so driving the map by hand with the controller's u gives
// e_i = K^i e_0 (Eq. 10): the relative error from P_U1 toward P_U2 with
// K = 0.9 first drops below 1 % at iteration 48 (Sec. VI B). And because the
// closed loop runs on this class, a hand-written loop reproduces
// run_closed_loop's controls bit for bit.
#include "ngrc/core/online_controller.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "heap_counter.hpp"
#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"
#include "paper_henon.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::ActuatorLimits;
using ngrc::ClosedLoopOptions;
using ngrc::Controller;
using ngrc::DesiredTrajectory;
using ngrc::Model;
using ngrc::OnlineController;

// The paper's plant and model (paper_henon.hpp).
using ngrc::test::henon;
using ngrc::test::paper_model;
const auto fixed_point = ngrc::test::henon_fixed_point;

// A model with two delay taps of x only: x[i+1] = 1 - a x[i]^2 + b x[i-1] + u[i]
// is the Henon map written in x alone, so the features represent it exactly
// and the delay line matters.
const Model& taps2_model() {
  static const Model model = [] {
    ngrc::TrainOptions o;
    o.features = ngrc::default_feature_spec(henon());
    o.features.observed = {0};
    o.features.taps = 2;
    o.data.train_points = 40;
    auto r = ngrc::train_model(henon(), o);
    if (!r.ok()) throw std::runtime_error(r.brief_report());
    return *r.model;
  }();
  return model;
}

Eigen::MatrixXd gain(double k) {
  return Eigen::MatrixXd::Constant(1, 1, k);
}

DesiredTrajectory p_u2(const Model& model = paper_model()) {
  return DesiredTrajectory::fixed_point(henon(), model.spec(), 2);
}

// The Henon map written out (Eq. 16-17 with a = 1.4, b = 0.3, g = 1), in the
// plant's order of operations.
void henon_step(std::vector<double>& x, double u) {
  const double xi = x[0];
  const double yi = x[1];
  x[0] = 1.0 - 1.4 * xi * xi + yi + 1.0 * u;
  x[1] = 0.3 * xi;
}

TEST(OnlineController, DrivesAHandWrittenHenonLoopToPU2AsThePaperSays) {
  OnlineController c(paper_model(), gain(0.9), p_u2());
  const Eigen::Vector2d start = fixed_point(1);
  const double x_des = p_u2().at(0)[0];
  std::vector<double> x{start(0), start(1)};
  const int steps = 150;
  std::vector<double> us;
  std::vector<std::vector<double>> states{x};
  int first_below = -1;
  for (int i = 0; i < steps; ++i) {
    const double u = c.step(x)[0];
    us.push_back(u);
    henon_step(x, u);
    states.push_back(x);
    if (first_below < 0 && std::abs(x[0] - x_des) / std::abs(x_des) < 0.01) first_below = i + 1;
  }
  // Eq. 10: |e_i| = 0.9^i |e_0|; the smallest i with 0.9^i |e_0| / |x_U2| < 1 %.
  const double e0 = std::abs(start(0) - x_des);
  const int expected =
      static_cast<int>(std::ceil(std::log(0.01 * std::abs(x_des) / e0) / std::log(0.9)));
  EXPECT_EQ(expected, 48);
  EXPECT_EQ(first_below, 48);
  EXPECT_EQ(c.steps(), steps);
  EXPECT_EQ(c.saturated_steps(), 0);

  // run_closed_loop runs on the same class: the same u, bit for bit.
  const Controller law(paper_model(), gain(0.9));
  const auto r = ngrc::run_closed_loop(henon(), paper_model(), law, p_u2(),
                                       std::span<const double>(start.data(), 2), {});
  ASSERT_EQ(r.controls.rows(), steps);
  for (int i = 0; i < steps; ++i) {
    ASSERT_EQ(r.controls(i, 0), us[static_cast<std::size_t>(i)]) << "iteration " << i;
    ASSERT_EQ(r.states(i + 1, 0), states[static_cast<std::size_t>(i) + 1][0]) << i;
    ASSERT_EQ(r.states(i + 1, 1), states[static_cast<std::size_t>(i) + 1][1]) << i;
  }
}

TEST(OnlineController, StepObserveAndResetDoNotAllocate) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  ActuatorLimits limits{{-0.5}, {0.5}, {0.1}};
  OnlineController c(taps2_model(), gain(0.9), p_u2(taps2_model()), limits);
  const Eigen::Vector2d start = fixed_point(1);
  std::vector<double> x{start(0), start(1)};
  const std::vector<double> y_des{0.5};
  std::vector<double> u(1);
  const long before = g_heap.load();
  for (int round = 0; round < 3; ++round) {
    c.observe(x);
    for (int i = 0; i < 200; ++i) {
      henon_step(x, c.step(x)[0]);
      c.step(x, y_des, y_des, u);
    }
    c.reset();
  }
  EXPECT_EQ(g_heap.load() - before, 0);
}

TEST(OnlineController, AnExplicitTargetDoesNotAdvanceTheTrajectory) {
  // A period-2 target, so that its index shows.
  const auto orbit = DesiredTrajectory::periodic_orbit(henon(), paper_model().spec(), 2, 0);
  OnlineController explicit_c(paper_model(), gain(0.5), orbit);
  OnlineController stored_c(paper_model(), gain(0.5), orbit);
  const Eigen::Vector2d start = fixed_point(1);
  const std::vector<double> x{start(0), start(1)};
  std::vector<double> u(1);
  explicit_c.step(x, orbit.row(0), orbit.row(1), u);
  EXPECT_EQ(explicit_c.target_index(), 0);
  EXPECT_EQ(explicit_c.steps(), 1);
  EXPECT_EQ(u[0], explicit_c.last_control()[0]);
  // Given the target's own points 0 and 1, it is the stored target's first u.
  EXPECT_EQ(stored_c.step(x)[0], u[0]);
  EXPECT_EQ(stored_c.target_index(), 1);
  // Other points give another u: the explicit ones are used.
  explicit_c.reset();
  explicit_c.step(x, orbit.row(1), orbit.row(0), u);
  EXPECT_NE(u[0], stored_c.last_control()[0]);
}

TEST(OnlineController, ResetRewindsEverything) {
  const auto orbit = DesiredTrajectory::periodic_orbit(henon(), taps2_model().spec(), 2, 0);
  OnlineController c(taps2_model(), gain(0.5), orbit, ActuatorLimits{{-0.3}, {0.3}, {0.05}});
  const Eigen::Vector2d start = fixed_point(1);
  auto run = [&] {
    std::vector<double> x{start(0), start(1)};
    std::vector<double> us;
    for (int i = 0; i < 30; ++i) {
      us.push_back(c.step(x)[0]);
      henon_step(x, us.back());
    }
    return us;
  };
  const std::vector<double> first = run();
  ASSERT_GT(c.saturated_steps(), 0) << "the limits must bind for the test to show anything";
  EXPECT_EQ(c.target_index(), 0);         // 30 steps of a period-2 target
  c.step(std::vector<double>{0.1, 0.2});  // leave it mid-orbit, off the path
  EXPECT_EQ(c.target_index(), 1);
  c.reset();
  EXPECT_EQ(c.steps(), 0);
  EXPECT_EQ(c.saturated_steps(), 0);
  EXPECT_FALSE(c.last_saturated());
  EXPECT_EQ(c.target_index(), 0);
  EXPECT_EQ(c.last_control()[0], 0.0);
  // The delay line is empty again (the next measurement fills it) and the
  // rate limit has no previous u: the run repeats bit for bit.
  EXPECT_EQ(run(), first);
}

// The controller on the taps-2 model, driven by hand after observe()ing a
// warm-up, reproduces HistoryInit::warmup of the closed loop.
TEST(OnlineController, ObservedWarmupEqualsHistoryInitWarmup) {
  const Model& model = taps2_model();
  ASSERT_EQ(model.spec().history_length(), 2);
  const DesiredTrajectory target = p_u2(model);
  const Eigen::Vector2d start(0.1, -0.2);  // not a fixed point: hold and warm-up differ
  ClosedLoopOptions options;
  options.steps = 60;
  options.history = ngrc::HistoryInit::warmup;
  const auto r = ngrc::run_closed_loop(henon(), model, Controller(model, gain(0.8)), target,
                                       std::span<const double>(start.data(), 2), options);
  ASSERT_EQ(r.status, ngrc::RunStatus::ok);

  OnlineController c(model, gain(0.8), target);
  std::vector<double> x{start(0), start(1)};
  c.observe(x);
  henon_step(x, 0.0);  // the (k-1)s = 1 uncontrolled warm-up step
  EXPECT_EQ(x[0], r.states(0, 0));
  EXPECT_EQ(x[1], r.states(0, 1));
  for (int i = 0; i < options.steps; ++i) {
    const double u = c.step(x)[0];
    ASSERT_EQ(u, r.controls(i, 0)) << "iteration " << i;
    henon_step(x, u);
  }

  // Without the observe() the first measurement is held instead: another u_0.
  OnlineController held(model, gain(0.8), target);
  const std::vector<double> x0{r.states(0, 0), r.states(0, 1)};
  EXPECT_NE(held.step(x0)[0], r.controls(0, 0));
}

TEST(OnlineController, ConstructionErrors) {
  const Eigen::MatrixXd two_points = Eigen::MatrixXd::Zero(1, 2);
  expect_input_error(
      [&] { OnlineController c(paper_model(), gain(0.9), DesiredTrajectory(two_points)); },
      "the target has 2 component(s) per point, the model has 1 output(s)");
  expect_input_error(
      [&] {
        OnlineController c(paper_model(), gain(0.9), p_u2(), {{1.0, 2.0}});
      },
      "u_min needs 1 value (one control), got 2");
  expect_input_error(
      [&] {
        OnlineController c(paper_model(), gain(0.9), p_u2(), {{}, {}, {0.0}});
      },
      "u_rate must be > 0");
  expect_input_error([&] { OnlineController c(paper_model(), Eigen::MatrixXd(2, 2), p_u2()); },
                     "gain K must be 1 x 1");
}

}  // namespace
