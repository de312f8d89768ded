// Acceptance of issue 7 for flows: NG-RC control of sampled continuous-time
// plants through the public API (train_model, Controller, run_closed_loop,
// DesiredTrajectory::fixed_point), with partial control and, for the double
// scroll, partial observation. The numbers asserted are measured bounds with
// a margin (docs/systems.md lists the measurements).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"

namespace {

using Vec = std::vector<double>;

// x0 advanced `steps` intervals with u = 0: a start on the attractor.
Vec free_run(const ngrc::Plant& plant, Vec x, int steps) {
  Vec next(x.size());
  const Vec u{0.0};
  for (int i = 0; i < steps; ++i) {
    plant.step(x, u, next);
    x.swap(next);
  }
  return x;
}

struct Outcome {
  ngrc::RunStatus status = ngrc::RunStatus::diverged;
  Vec final_error;  // |X_N - X*| per component
};

// Trains on `points` points, then drives the plant from x0 toward fixed point
// `number` (orbits.hpp order) with gain K for `steps` iterations.
Outcome control(const ngrc::Plant& plant, ngrc::FeatureSpec features, int points, double sigma_u,
                std::uint64_t seed, int number, double gain, const Vec& x0, int steps) {
  ngrc::TrainOptions options;
  options.features = std::move(features);
  options.data.train_points = points;
  options.data.sigma_u = sigma_u;
  // Escape = divergence only: a flow's default box is not invariant, only
  // its starts matter here.
  options.data.escape = ngrc::EscapeTest::diverge;
  options.seed = seed;
  const ngrc::TrainResult trained = ngrc::train_model(plant, options);
  EXPECT_TRUE(trained.ok()) << trained.brief_report();
  if (!trained.ok()) return {};
  const ngrc::Controller controller(*trained.model, Eigen::MatrixXd::Constant(1, 1, gain));
  const auto target = ngrc::DesiredTrajectory::fixed_point(plant, trained.model->spec(), number);
  ngrc::ClosedLoopOptions loop;
  loop.steps = steps;
  const auto run = ngrc::run_closed_loop(plant, *trained.model, controller, target, x0, loop);
  Outcome out;
  out.status = run.status;
  if (run.status != ngrc::RunStatus::ok) return out;
  const ngrc::PeriodicOrbit fixed = ngrc::find_orbit(plant, 1, number);
  const Eigen::Index last = run.states.rows() - 1;
  for (Eigen::Index k = 0; k < run.states.cols(); ++k)
    out.final_error.push_back(std::abs(run.states(last, k) - fixed.points(0, k)));
  return out;
}

TEST(FlowControl, Lorenz63CPlusIsStabilisedThroughXAlone) {
  // dt = 0.01 (the default). Controlling x alone (u on dx/dt, output x) with
  // all of x, y, z observed; once x is held at x* the (y, z) dynamics are
  // linear with eigenvalues -1.83 +- 8.4i, so y and z settle with it. K = 0
  // (dead-beat in x), 2000 iterations (20 time units) from a point on the
  // attractor, sigma_u = 1, features c + linear + quadratic + cubic (k = 1).
  // The steady error is the model's one-step bias at C+, which falls as the
  // training set grows; measured worst over seeds 1..10 (docs/systems.md):
  //   points   100      400      1000     4000
  //   |x-x*|   3.3e-2   5.6e-4   4.5e-5   3.0e-6
  // We assert the error falls with the points (seeds 1..3, each M) and that
  // at 1000 points x, y and z are within 1.5e-4 (3x the measured worst).
  const auto plant = ngrc::make_plant("lorenz63");
  ngrc::FeatureSpec features = ngrc::default_feature_spec(*plant);
  features.observed = {0, 1, 2};
  features.outputs = {0};
  features.orders = {2, 3};
  const Vec x0 = free_run(*plant, {0.1, 0.1, 0.1}, 2000);
  const ngrc::PeriodicOrbit c_plus = ngrc::find_orbit(*plant, 1, 1);
  ASSERT_GT(c_plus.points(0, 0), 8.0);  // C+, not the origin
  ASSERT_GT((Eigen::Vector3d(x0[0], x0[1], x0[2]) - c_plus.points.row(0).transpose()).norm(), 5.0);
  double previous = INFINITY;
  for (int points : {100, 400, 1000, 4000}) {
    double worst = 0.0;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      SCOPED_TRACE(::testing::Message() << points << " points, seed " << seed);
      const Outcome o = control(*plant, features, points, 1.0, seed, 1, 0.0, x0, 2000);
      ASSERT_EQ(o.status, ngrc::RunStatus::ok);
      worst = std::max(worst, *std::max_element(o.final_error.begin(), o.final_error.end()));
      if (points == 1000) {
        EXPECT_LT(o.final_error[0], 1.5e-4);
        EXPECT_LT(o.final_error[1], 1.5e-4);
        EXPECT_LT(o.final_error[2], 1.5e-4);
      }
    }
    EXPECT_LT(worst, previous) << points << " points";
    previous = worst;
  }
}

TEST(FlowControl, DoubleScrollOriginIsStabilisedFromV1AndV2) {
  // The origin is a steady state with a real multiplier 1.156 > 1 per dt =
  // 0.25 (unstable). Control acts on dV1/dt with output V1; only V1 and V2
  // are measured (observed = {V1, V2}; I is not). Holding V1 fixed leaves
  // (V2, I) with the stable matrix [[-g', -1], [1, -R4]] (g' > 0), so V2 and
  // I settle with V1. K = 0.8 keeps the kicks gentle: a dead-beat kick pushes
  // dV = V1 - V2 past ~1.1, where the diode term makes RK4 at h = dt/10
  // unstable. Features c + linear + quadratic + cubic of (V1, V2), k = 1,
  // 4000 points, sigma_u = 0.1. The polynomial fits sinh only approximately,
  // so a bias remains: measured worst over seeds 1..10 after 600 iterations,
  // |V1| 1.1e-2, |V2| 6.1e-4, |I| 3.1e-3 (asserted: 4e-2, 2.5e-3, 1.2e-2).
  const auto plant = ngrc::make_plant("double_scroll");
  const ngrc::PeriodicOrbit origin = ngrc::find_orbit(*plant, 1, 2);
  ASSERT_LT(origin.points.norm(), 1e-9);
  ASSERT_GT(std::abs(origin.multipliers[0]), 1.1);
  ngrc::FeatureSpec features = ngrc::default_feature_spec(*plant);
  features.observed = {0, 1};
  features.outputs = {0};
  features.orders = {2, 3};
  const Vec x0 = free_run(*plant, {0.1, 0.1, 0.1}, 2000);
  ASSERT_GT(std::hypot(x0[0], x0[1], x0[2]), 0.3);
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    const Outcome o = control(*plant, features, 4000, 0.1, seed, 2, 0.8, x0, 600);
    ASSERT_EQ(o.status, ngrc::RunStatus::ok);
    EXPECT_LT(o.final_error[0], 4e-2);
    EXPECT_LT(o.final_error[1], 2.5e-3);
    EXPECT_LT(o.final_error[2], 1.2e-2);
  }
  // Without control the same start does not stay near the origin.
  const Vec later = free_run(*plant, x0, 600);
  EXPECT_GT(std::hypot(later[0], later[1], later[2]), 0.1);
}

}  // namespace
