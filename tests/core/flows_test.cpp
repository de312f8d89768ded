// Continuous-time plants (plants/flow.hpp): the RK4 integrator with a
// zero-order hold, the sampling parameters dt and substeps, the built-in
// flows (Lorenz63, Rossler, the double-scroll circuit, the forced Duffing
// oscillator) and their steady states, and what a non-finite step becomes.
#include "ngrc/core/plants/flow.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

using Vec = std::vector<double>;

// Samples `steps` intervals of `plant` from x0 with u = 0.
Vec advance_free(const ngrc::Plant& plant, Vec x, int steps) {
  Vec next(x.size());
  const Vec u(static_cast<std::size_t>(plant.control_dim()), 0.0);
  for (int i = 0; i < steps; ++i) {
    plant.step(x, u, next);
    x.swap(next);
  }
  return x;
}

double max_abs_diff(const Vec& a, const Vec& b) {
  double d = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) d = std::max(d, std::abs(a[k] - b[k]));
  return d;
}

// A point on the Lorenz attractor: 20 time units from (1, 1, 1).
Vec lorenz_attractor_point() {
  return advance_free(*ngrc::make_plant("lorenz63"), {1.0, 1.0, 1.0}, 2000);
}

TEST(Rk4Zoh, IsFourthOrder) {
  // The global error of RK4 over a fixed horizon is C h^4 (1 + O(h)). Over
  // T = 0.5 of Lorenz63 from a point on the attractor, sampled at dt = 0.05
  // with h = dt/32 and dt/64, the error against h = dt/4096 (whose own error is
  // 2^-24 of the h = dt/64 one) must shrink by about 2^4 = 16 when h halves.
  // The O(h) correction is still visible: measured ratios are 12.5 (dt/8 ->
  // dt/16) and 15.3 (dt/32 -> dt/64), so we assert 14 < ratio < 18; a 3rd-order
  // method would give 8, a 5th-order one 32.
  const Vec x0 = lorenz_attractor_point();
  auto run = [&](int substeps) {
    const auto p = ngrc::make_plant("lorenz63", {{"dt", 0.05}, {"substeps", substeps}});
    return advance_free(*p, x0, 10);
  };
  const Vec reference = run(4096);
  const double coarse = max_abs_diff(run(32), reference);
  const double fine = max_abs_diff(run(64), reference);
  EXPECT_GT(fine, 1e-11);  // well above rounding, so the ratio measures truncation
  EXPECT_GT(coarse / fine, 14.0) << coarse << " " << fine;
  EXPECT_LT(coarse / fine, 18.0) << coarse << " " << fine;
}

TEST(Rk4Zoh, OneStepOfTheLinearDecayIsTheTaylorPolynomial) {
  // For dx/dt = -x one RK4 step multiplies x by 1 - h + h^2/2 - h^3/6 + h^4/24.
  const double h = 0.3;
  Vec next(1);
  ngrc::rk4_zoh([](auto x, auto, auto d) { d[0] = -x[0]; }, Vec{2.0}, Vec{}, h, 1, next);
  EXPECT_NEAR(next[0], 2.0 * (1 - h + h * h / 2 - h * h * h / 6 + h * h * h * h / 24), 1e-15);
}

TEST(Rk4Zoh, HoldsUConstantOverTheInterval) {
  // dx/dt = y, dy/dt = -x + u with u held at u0 over [0, dt] has the exact
  // solution x = u0 + (x0 - u0) cos t + y0 sin t, y = -(x0 - u0) sin t + y0 cos t.
  // Two intervals with different u are two such pieces, the second starting
  // where the first ended. RK4 with 200 substeps (h = 5e-3) has a global
  // error of about h^4 / 120 ~ 5e-12 here.
  auto f = [](std::span<const double> x, std::span<const double> u, std::span<double> d) {
    d[0] = x[1];
    d[1] = -x[0] + u[0];
  };
  auto exact = [](const Vec& x, double u, double t) {
    return Vec{u + (x[0] - u) * std::cos(t) + x[1] * std::sin(t),
               -(x[0] - u) * std::sin(t) + x[1] * std::cos(t)};
  };
  const double dt = 1.0;
  Vec x{0.3, -0.2}, next(2);
  Vec truth = x;
  for (double u : {1.5, -0.7, 0.0}) {
    ngrc::rk4_zoh(f, x, Vec{u}, dt, 200, next);
    truth = exact(truth, u, dt);
    EXPECT_LT(max_abs_diff(next, truth), 1e-10);
    x = next;
  }
}

TEST(Rk4Zoh, MayWriteInPlaceAndStopsAtANonFiniteState) {
  Vec x{1.0, 2.0};
  auto grow = [](std::span<const double> s, std::span<const double>, std::span<double> d) {
    d[0] = s[0] * s[0];
    d[1] = 1.0;
  };
  ngrc::rk4_zoh(grow, x, Vec{}, 0.01, 1, x);  // next aliases x
  EXPECT_GT(x[0], 1.0);
  EXPECT_NEAR(x[1], 2.01, 1e-15);
  // x' = x^2 from 1 blows up at t = 1: a step of 10 overflows.
  Vec y{1.0, 2.0};
  ngrc::rk4_zoh(grow, y, Vec{}, 10.0, 1000, y);
  EXPECT_TRUE(std::isnan(y[0]));
  EXPECT_TRUE(std::isnan(y[1]));
}

TEST(FlowPlant, LorenzStepIsRk4OfItsEquations) {
  // The plant's one substep against RK4 written out for the Lorenz equations
  // with sigma = 10, rho = 28, beta = 8/3 and u on dx/dt.
  const auto p = ngrc::make_plant("lorenz63");
  const Vec x{1.0, -2.0, 20.0};
  const double u = 3.0;
  const double h = 0.01;
  auto f = [&](const Vec& s) {
    return Vec{10.0 * (s[1] - s[0]) + u, s[0] * (28.0 - s[2]) - s[1],
               s[0] * s[1] - 8.0 / 3.0 * s[2]};
  };
  auto axpy = [](const Vec& a, double c, const Vec& b) {
    return Vec{a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2]};
  };
  const Vec k1 = f(x), k2 = f(axpy(x, h / 2, k1)), k3 = f(axpy(x, h / 2, k2)),
            k4 = f(axpy(x, h, k3));
  Vec want(3), got(3);
  for (int j = 0; j < 3; ++j) want[j] = x[j] + h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
  p->step(x, Vec{u}, got);
  EXPECT_LT(max_abs_diff(got, want), 1e-13);
}

TEST(FlowPlant, TheBuiltInFlowsAreRegisteredWithDtAndSubsteps) {
  for (const char* name : {"lorenz63", "rossler", "double_scroll", "duffing"}) {
    SCOPED_TRACE(name);
    const ngrc::PlantInfo& info = ngrc::plant_info(name);
    EXPECT_TRUE(info.continuous_time);
    ASSERT_GE(info.parameters.size(), 2u);
    EXPECT_EQ(info.parameters[info.parameters.size() - 2].name, "dt");
    EXPECT_EQ(info.parameters.back().name, "substeps");
    EXPECT_TRUE(info.parameters.back().integer);
    EXPECT_TRUE(info.conformance.approximate_nrmse.has_value());
    const auto p = ngrc::make_plant(name, {{"dt", 0.02}, {"substeps", 3}});
    EXPECT_EQ(ngrc::parameter_value(*p, "dt"), 0.02);
    EXPECT_EQ(ngrc::parameter_value(*p, "substeps"), 3.0);
    const auto copy = p->clone();
    EXPECT_EQ(ngrc::parameter_value(*copy, "dt"), 0.02);
    // The default region holds a long free trajectory from its centre.
    const ngrc::Region region = p->sampling_region();
    Vec x(region.lower().size());
    for (std::size_t k = 0; k < x.size(); ++k)
      x[k] = 0.5 * (region.lower()[k] + region.upper()[k]) + 0.1;
    if (std::string(name) == "duffing") x = {0.1, 0.0, 1.0, 0.0};  // the drive on its circle
    const auto q = ngrc::make_plant(name);
    Vec next(x.size());
    for (int i = 0; i < 20000; ++i) {
      q->step(x, Vec{0.0}, next);
      x.swap(next);
      if (i > 1000) ASSERT_TRUE(region.contains(x)) << "step " << i;
    }
  }
}

TEST(FlowPlant, RefusesBadSamplingParameters) {
  expect_input_error(
      [] {
        (void)ngrc::make_plant("lorenz63", {{"dt", 0.0}});
      },
      "plant lorenz63: parameter 'dt' must be > 0, got 0");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("rossler", {{"dt", -0.5}});
      },
      "plant rossler: parameter 'dt' must be > 0, got -0.5");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("lorenz63", {{"dt", std::nan("")}});
      },
      "parameter 'dt' must be finite");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("double_scroll", {{"substeps", 0}});
      },
      "plant double_scroll: parameter 'substeps' must be in [1, 10000], got 0");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("duffing", {{"substeps", 2.5}});
      },
      "parameter 'substeps' must be an integer, got 2.5");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("lorenz63", {{"substeps", 20000}});
      },
      "must be in [1, 10000], got 20000");
}

TEST(FlowPlant, LorenzFixedPointsAreTheOriginAndCPlusMinus) {
  // C+- = (+-sqrt(beta (rho - 1)), +-sqrt(beta (rho - 1)), rho - 1), all
  // three unstable; orbits.hpp orders them by x, largest first.
  const auto p = ngrc::make_plant("lorenz63");
  const auto fixed = ngrc::find_periodic_orbits(*p, ngrc::OrbitOptions{});
  ASSERT_EQ(fixed.size(), 3u);
  const double c = std::sqrt(8.0 / 3.0 * 27.0);
  EXPECT_EIGEN_NEAR(fixed[0].points, (Eigen::RowVector3d(c, c, 27.0)), 1e-9);
  EXPECT_EIGEN_NEAR(fixed[1].points, (Eigen::RowVector3d(0.0, 0.0, 0.0)), 1e-9);
  EXPECT_EIGEN_NEAR(fixed[2].points, (Eigen::RowVector3d(-c, -c, 27.0)), 1e-9);
  for (const auto& o : fixed) EXPECT_FALSE(o.stable());
}

TEST(FlowPlant, DoubleScrollSteadyStates) {
  // Steady states: dI/dt = 0 gives V2 = R4 I, dV1/dt + dV2/dt = 0 gives
  // V1 = R1 I, and dV2/dt = 0 leaves (R1 - R4) I / R2 + 2 I_r sinh(beta (R1 -
  // R4) I) = I: the origin and a symmetric pair (I ~ +-0.875). All unstable.
  const auto p = ngrc::make_plant("double_scroll");
  const auto fixed = ngrc::find_periodic_orbits(*p, ngrc::OrbitOptions{});
  ASSERT_EQ(fixed.size(), 3u);
  EXPECT_LT(fixed[1].points.norm(), 1e-9);
  for (int j : {0, 2}) {
    const double v1 = fixed[static_cast<std::size_t>(j)].points(0, 0);
    const double v2 = fixed[static_cast<std::size_t>(j)].points(0, 1);
    const double current = fixed[static_cast<std::size_t>(j)].points(0, 2);
    EXPECT_NEAR(v2, 0.193 / 1.2 * v1, 1e-9);
    EXPECT_NEAR(current, v2 / 0.193, 1e-9);
    const double dv = (1.2 - 0.193) * current;
    EXPECT_NEAR(dv / 3.44 + 2 * 2.25e-5 * std::sinh(11.6 * dv), current, 1e-9);
  }
  EXPECT_NEAR(fixed[0].points(0, 2), 0.8751, 1e-3);
  EXPECT_NEAR(fixed[0].points(0, 0), -fixed[2].points(0, 0), 1e-9);
  for (const auto& o : fixed) EXPECT_FALSE(o.stable());
}

TEST(FlowPlant, ANonFiniteStepIsADivergedRunNotACrash) {
  // A model trained at the default dt drives the same flow sampled at dt =
  // 1e3 with 100 substeps (h = 10): the first step overflows, the plant returns NaN, and the closed
  // loop ends with status diverged at iteration 1, recording nothing non-finite.
  const auto p = ngrc::make_plant("lorenz63");
  ngrc::TrainOptions options;
  options.features = ngrc::default_feature_spec(*p);
  options.data.train_points = 200;
  options.data.sigma_u = 1.0;
  const ngrc::TrainResult trained = ngrc::train_model(*p, options);
  ASSERT_TRUE(trained.ok()) << trained.brief_report();
  const ngrc::Controller controller(*trained.model, Eigen::MatrixXd::Constant(1, 1, 0.5));
  const auto target = ngrc::DesiredTrajectory::fixed_point(*p, trained.model->spec(), 1);
  const auto huge = ngrc::make_plant("lorenz63", {{"dt", 1e3}, {"substeps", 100}});
  Vec next(3);
  huge->step(Vec{1.0, 1.0, 1.0}, Vec{0.0}, next);
  for (double v : next) EXPECT_TRUE(std::isnan(v));
  ngrc::ClosedLoopOptions loop;
  loop.steps = 50;
  const auto run =
      ngrc::run_closed_loop(*huge, *trained.model, controller, target, Vec{1.0, 1.0, 1.0}, loop);
  EXPECT_EQ(run.status, ngrc::RunStatus::diverged);
  ASSERT_TRUE(run.diverged_at.has_value());
  EXPECT_EQ(*run.diverged_at, 1);
  EXPECT_TRUE(run.states.allFinite());
}

}  // namespace
