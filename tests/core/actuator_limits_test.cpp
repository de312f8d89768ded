// Actuator limits (actuator_limits.hpp) on their own and in the closed loop.
//
// Error paths first (validate), then the clamp, then the loop on the paper's
// task P_U1 -> P_U2 with K = 0.9 (Sec. VI B): limits that never bind change
// nothing, bit for bit; binding limits keep every u within bounds and rate,
// and the tracking error of the (exact) paper model obeys
//     e_{i+1} = K e_i + W_u (u_sat,i - u_i)
// instead of Eq. 10's e_{i+1} = K e_i.
#include "ngrc/core/actuator_limits.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/online_controller.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"
#include "paper_henon.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::ActuatorLimits;
using ngrc::ClosedLoopOptions;
using ngrc::ClosedLoopResult;
using ngrc::Controller;
using ngrc::DesiredTrajectory;
using ngrc::Model;
using ngrc::OnlineController;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- validate ---------------------------------------------------------------

TEST(ActuatorLimitsValidate, AListNeedsOneValueOrOnePerControl) {
  expect_input_error(
      [] {
        ActuatorLimits{{1, 2, 3}, {}, {}}.validate(2);
      },
      "u_min needs 1 value (for every control) or 2 (one per control), got 3: 1,2,3");
  expect_input_error(
      [] {
        ActuatorLimits{{}, {1, 2}, {}}.validate(1);
      },
      "u_max needs 1 value (one control), got 2: 1,2");
  expect_input_error(
      [] {
        ActuatorLimits{{}, {}, {1, 2, 3}}.validate(2);
      },
      "u_rate needs 1 value (for every control) or 2");
  EXPECT_NO_THROW((ActuatorLimits{{-1}, {1, 2}, {0.5, 0.5}}.validate(2)));
  EXPECT_NO_THROW(ActuatorLimits{}.validate(3));
}

TEST(ActuatorLimitsValidate, RefusesNaNAndBoundsNoFiniteUFits) {
  expect_input_error(
      [] {
        ActuatorLimits{{0, kNaN}, {}, {}}.validate(2);
      },
      "u_min[1] must be a number below +inf, got nan");
  expect_input_error(
      [] {
        ActuatorLimits{{}, {kNaN}, {}}.validate(2);
      },
      "u_max must be a number above -inf, got nan");
  expect_input_error(
      [] {
        ActuatorLimits{{kInf}, {}, {}}.validate(1);
      },
      "u_min must be a number below +inf, got inf");
  expect_input_error(
      [] {
        ActuatorLimits{{}, {-kInf}, {}}.validate(1);
      },
      "u_max must be a number above -inf, got -inf");
  // The other infinities mean "no bound".
  EXPECT_NO_THROW((ActuatorLimits{{-kInf}, {kInf}, {kInf}}.validate(1)));
}

TEST(ActuatorLimitsValidate, RefusesAnUpperBoundBelowTheLowerOne) {
  expect_input_error(
      [] {
        ActuatorLimits{{1}, {0}, {}}.validate(1);
      },
      "u_max = 0 is below u_min = 1");
  expect_input_error(
      [] {
        ActuatorLimits{{0, 2}, {1}, {}}.validate(2);
      },
      "u_max = 1 is below u_min[1] = 2");
  expect_input_error(
      [] {
        ActuatorLimits{{-1}, {1, -3}, {}}.validate(2);
      },
      "u_max[1] = -3 is below u_min = -1");
  EXPECT_NO_THROW((ActuatorLimits{{0.5}, {0.5}, {}}.validate(1)));  // a fixed u is a limit too
}

TEST(ActuatorLimitsValidate, TheRateMustBePositive) {
  expect_input_error(
      [] {
        ActuatorLimits{{}, {}, {0}}.validate(1);
      },
      "u_rate must be > 0 (may be inf), got 0");
  expect_input_error(
      [] {
        ActuatorLimits{{}, {}, {1, -1}}.validate(2);
      },
      "u_rate[1] must be > 0 (may be inf), got -1");
  expect_input_error([] { ActuatorLimits{{}, {}, {kNaN}}.validate(1); }, "u_rate must be > 0");
}

TEST(ActuatorLimitsValidate, ErrorsUseTheGivenNames) {
  const ActuatorLimits::Names flags{"--u-min", "--u-max", "--u-rate"};
  expect_input_error(
      [&] {
        ActuatorLimits{{1}, {0}, {}}.validate(1, flags);
      },
      "--u-max = 0 is below --u-min = 1");
  expect_input_error(
      [&] {
        ActuatorLimits{{}, {}, {-2}}.validate(1, flags);
      },
      "--u-rate must be > 0 (may be inf), got -2");
}

TEST(ActuatorLimitsExpanded, BroadcastsOneValueAndFillsTheMissingWithInfinities) {
  const ActuatorLimits e = ActuatorLimits{{-1}, {}, {0.5, 0.25}}.expanded(2);
  EXPECT_EQ(e.lower, (std::vector<double>{-1, -1}));
  EXPECT_EQ(e.upper, (std::vector<double>{kInf, kInf}));
  EXPECT_EQ(e.rate, (std::vector<double>{0.5, 0.25}));
  expect_input_error([] { (void)ActuatorLimits{{1}, {0}, {}}.expanded(1); }, "u_max = 0");
}

// ---- saturate ---------------------------------------------------------------

TEST(Saturate, ClampsIntoTheBoundsAndReportsAChange) {
  const ActuatorLimits l = ActuatorLimits{{-1}, {1}, {}}.expanded(3);
  std::vector<double> u{-2.0, 0.1 + 0.2, 3.0};
  EXPECT_TRUE(ngrc::saturate(l, {}, u));
  EXPECT_EQ(u, (std::vector<double>{-1.0, 0.1 + 0.2, 1.0}));
  std::vector<double> inside{-1.0, 0.1 + 0.2, 1.0};  // on the bounds counts as inside
  EXPECT_FALSE(ngrc::saturate(l, {}, inside));
  EXPECT_EQ(inside, (std::vector<double>{-1.0, 0.1 + 0.2, 1.0}));
}

TEST(Saturate, TheRateLimitNeedsAPreviousU) {
  const ActuatorLimits l = ActuatorLimits{{-1}, {1}, {0.1}}.expanded(1);
  std::vector<double> u{0.5};
  EXPECT_FALSE(ngrc::saturate(l, {}, u)) << "first step: only the bounds apply";
  EXPECT_EQ(u[0], 0.5);
  const std::vector<double> previous{0.25};
  EXPECT_TRUE(ngrc::saturate(l, previous, u));
  EXPECT_EQ(u[0], 0.25 + 0.1);
  u[0] = -0.5;
  EXPECT_TRUE(ngrc::saturate(l, previous, u));
  EXPECT_EQ(u[0], 0.25 - 0.1);
  // Near a bound the bound wins: [max(-1, 0.95 - 0.1), min(1, 0.95 + 0.1)].
  const std::vector<double> near{0.95};
  u[0] = 2.0;
  EXPECT_TRUE(ngrc::saturate(l, near, u));
  EXPECT_EQ(u[0], 1.0);
}

TEST(Saturate, NoLimitsAndNaNPassThrough) {
  const ActuatorLimits l = ActuatorLimits{}.expanded(2);
  std::vector<double> u{-1e308, 1e308};
  const std::vector<double> previous{0.0, 0.0};
  EXPECT_FALSE(ngrc::saturate(l, previous, u));
  EXPECT_EQ(u, (std::vector<double>{-1e308, 1e308}));
  const ActuatorLimits b = ActuatorLimits{{-1}, {1}, {}}.expanded(1);
  std::vector<double> nan{kNaN};
  EXPECT_FALSE(ngrc::saturate(b, {}, nan));  // a non-finite state ends the loop anyway
  EXPECT_TRUE(std::isnan(nan[0]));
}

// ---- In the closed loop -----------------------------------------------------

// The paper's plant and model (paper_henon.hpp).
using ngrc::test::henon;
using ngrc::test::paper_model;

Eigen::MatrixXd gain(double k) {
  return Eigen::MatrixXd::Constant(1, 1, k);
}

const DesiredTrajectory& p_u2() {
  static const auto t = DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  return t;
}

const Eigen::Vector2d& p_u1() {
  static const Eigen::Vector2d x = ngrc::test::henon_fixed_point(1);
  return x;
}

ClosedLoopResult run(const ActuatorLimits& limits, int steps = 150) {
  ClosedLoopOptions o;
  o.steps = steps;
  o.limits = limits;
  return ngrc::run_closed_loop(henon(), paper_model(), Controller(paper_model(), gain(0.9)), p_u2(),
                               std::span<const double>(p_u1().data(), 2), o);
}

void expect_bitwise_equal(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const char* what) {
  ASSERT_EQ(a.rows(), b.rows()) << what;
  ASSERT_EQ(a.cols(), b.cols()) << what;
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    for (Eigen::Index k = 0; k < a.cols(); ++k) ASSERT_EQ(a(i, k), b(i, k)) << what << i << k;
  }
}

TEST(ClosedLoopLimits, LimitsThatNeverBindChangeNothing) {
  const ClosedLoopResult free = run({});
  for (const ActuatorLimits& l :
       {ActuatorLimits{{-1e300}, {1e300}, {1e300}}, ActuatorLimits{{-kInf}, {kInf}, {kInf}}}) {
    const ClosedLoopResult r = run(l);
    EXPECT_EQ(r.status, free.status);
    EXPECT_EQ(r.saturated_steps, 0);
    expect_bitwise_equal(r.states, free.states, "states");
    expect_bitwise_equal(r.controls, free.controls, "controls");
    expect_bitwise_equal(r.outputs, free.outputs, "outputs");
    expect_bitwise_equal(r.desired, free.desired, "desired");
    EXPECT_EQ(r.relative_error, free.relative_error);
  }
  EXPECT_EQ(free.settled_at(ngrc::ControlMetrics{}), 48);
}

// The closed loop under binding limits against a naive re-implementation:
// the unlimited law's u (an OnlineController without limits sees the same
// states, so it computes the u the limited one clamps), clamped here by hand,
// applied to the Henon map written out.
TEST(ClosedLoopLimits, BindingLimitsMatchANaiveClamp) {
  const double lo = -0.9;
  const double hi = 0.5;
  const double rate = 0.25;
  const int steps = 150;
  const ClosedLoopResult r = run(ActuatorLimits{{lo}, {hi}, {rate}}, steps);
  ASSERT_EQ(r.status, ngrc::RunStatus::ok);
  ASSERT_EQ(r.controls.rows(), steps);
  EXPECT_TRUE(r.states.allFinite());

  OnlineController law(paper_model(), gain(0.9), p_u2());
  std::vector<double> x{p_u1()(0), p_u1()(1)};
  long saturated = 0;
  double previous = 0.0;
  for (int i = 0; i < steps; ++i) {
    const double u = law.step(x)[0];
    double bottom = lo;
    double top = hi;
    if (i > 0) {
      if (previous - rate > bottom) bottom = previous - rate;
      if (previous + rate < top) top = previous + rate;
    }
    double u_sat = u;
    if (u < bottom) u_sat = bottom;
    if (u > top) u_sat = top;
    if (u_sat != u) ++saturated;
    ASSERT_EQ(r.controls(i, 0), u_sat) << "iteration " << i;
    // Within the bounds and the rate: the clamp rounds prev +- rate once, and
    // the difference below once more, half an ulp of |prev| + rate each.
    EXPECT_GE(u_sat, lo);
    EXPECT_LE(u_sat, hi);
    const double slack = std::numeric_limits<double>::epsilon() * (std::abs(previous) + rate);
    if (i > 0) EXPECT_LE(std::abs(u_sat - previous), rate + slack) << i;
    previous = u_sat;
    const double xi = x[0];
    x[0] = 1.0 - 1.4 * xi * xi + x[1] + 1.0 * u_sat;
    x[1] = 0.3 * xi;
    ASSERT_EQ(r.states(i + 1, 0), x[0]) << i;
  }
  EXPECT_EQ(r.saturated_steps, saturated);
  EXPECT_GT(saturated, 10) << "the limits must bind for the test to show anything";
  EXPECT_LT(saturated, steps);
}

TEST(ClosedLoopLimits, TheRateLimitAppliesFromTheSecondStep) {
  const ClosedLoopResult free = run({}, 5);
  const double rate = 0.1;
  ASSERT_GT(std::abs(free.controls(0, 0)), rate) << "a rate from u = 0 would clamp u_0";
  ASSERT_LT(free.controls(1, 0), free.controls(0, 0) - rate);
  const ClosedLoopResult r = run(ActuatorLimits{{}, {}, {rate}}, 5);
  EXPECT_EQ(r.controls(0, 0), free.controls(0, 0));  // no previous u: unclamped
  EXPECT_EQ(r.controls(1, 0), free.controls(0, 0) - rate);
  EXPECT_GE(r.saturated_steps, 1);
}

// Eq. 10 with saturation: the exact model predicts x_1 = F(x_0) + W_u u_sat,0,
// and the law chose u_0 so that F(x_0) + W_u u_0 = x_des + K e_0; so
// e_1 = K e_0 + W_u (u_sat,0 - u_0).
TEST(ClosedLoopLimits, SaturationAddsTheClippedPartToEq10) {
  OnlineController law(paper_model(), gain(0.9), p_u2());
  const std::vector<double> x0{p_u1()(0), p_u1()(1)};
  const double u = law.step(x0)[0];
  const double u_min = u / 2;  // binds: u_0 < 0 here
  ASSERT_LT(u, u_min);
  const ClosedLoopResult r = run(ActuatorLimits{{u_min}, {}, {}}, 1);
  ASSERT_EQ(r.controls(0, 0), u_min);
  const double w_u = paper_model().control_weights()(0, 0);
  const double x_des = p_u2().at(0)[0];
  const double e0 = r.states(0, 0) - x_des;
  const double e1 = r.states(1, 0) - x_des;
  const double predicted = 0.9 * e0 + w_u * (u_min - u);
  // The model equals the map to rounding (train rmse ~5e-16) and the terms
  // are O(1): a few ulps of 2. The saturation term itself is ~0.09.
  EXPECT_NEAR(e1, predicted, 1e-14);
  EXPECT_GT(std::abs(e1 - 0.9 * e0), 0.05) << "Eq. 10 alone does not hold";
  EXPECT_EQ(r.saturated_steps, 1);
}

TEST(ClosedLoopLimits, OptionsValidateTheLimitsAgainstThePlant) {
  ClosedLoopOptions o;
  o.limits = ActuatorLimits{{0, 0}, {}, {}};
  expect_input_error([&] { o.validate(henon()); }, "u_min needs 1 value (one control), got 2");
  expect_input_error(
      [&] {
        (void)ngrc::run_closed_loop(henon(), paper_model(), Controller(paper_model(), gain(0.9)),
                                    p_u2(), std::span<const double>(p_u1().data(), 2), o);
      },
      "u_min needs 1 value");
}

}  // namespace
