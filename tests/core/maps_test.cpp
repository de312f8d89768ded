// The built-in maps (src/core/plants/): each map's step, its analytic facts
// (fixed points, multipliers), its default region (long uncontrolled runs from
// it stay bounded), its conformance declaration, and the acceptance check of
// issue 7: the logistic map controlled to x* = 1 - 1/r gives e_{i+1} = K e_i.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

std::vector<double> step(const ngrc::Plant& p, std::vector<double> x, std::vector<double> u) {
  std::vector<double> next(x.size());
  p.step(x, u, next);
  return next;
}

TEST(Maps, StepsAreTheDocumentedEquations) {
  const auto logistic = ngrc::make_plant("logistic", {{"r", 3.5}});
  EXPECT_DOUBLE_EQ(step(*logistic, {0.2}, {0.01})[0], 3.5 * 0.2 * 0.8 + 0.01);
  const auto lozi = ngrc::make_plant("lozi", {{"a", 1.5}, {"b", 0.4}});
  EXPECT_EQ(step(*lozi, {-0.5, 0.25}, {0.125}),
            (std::vector<double>{1.0 - 0.75 + 0.25 + 0.125, -0.2}));
  const auto tink = ngrc::make_plant("tinkerbell");
  const double x = -0.72, y = -0.64, u = 0.05;
  const auto t = step(*tink, {x, y}, {u});
  EXPECT_DOUBLE_EQ(t[0], x * x - y * y + 0.9 * x - 0.6013 * y + u);
  EXPECT_DOUBLE_EQ(t[1], 2 * x * y + 2.0 * x + 0.5 * y);
  const auto ikeda = ngrc::make_plant("ikeda", {{"mu", 0.8}});
  const double th = 0.4 - 6.0 / (1.0 + x * x + y * y);
  const auto k = step(*ikeda, {x, y}, {u});
  EXPECT_DOUBLE_EQ(k[0], 1.0 + 0.8 * (x * std::cos(th) - y * std::sin(th)) + u);
  EXPECT_DOUBLE_EQ(k[1], 0.8 * (x * std::sin(th) + y * std::cos(th)));
}

TEST(Maps, DefaultsAndReferencesAreDocumented) {
  EXPECT_EQ(ngrc::plant_info("logistic").parameters.at(0).default_value, 3.9);
  const auto& lozi = ngrc::plant_info("lozi").parameters;
  EXPECT_EQ(lozi.at(0).default_value, 1.7);
  EXPECT_EQ(lozi.at(1).default_value, 0.5);
  EXPECT_EQ(ngrc::plant_info("ikeda").parameters.at(0).default_value, 0.9);
  const auto& tink = ngrc::plant_info("tinkerbell").parameters;
  ASSERT_EQ(tink.size(), 4U);
  EXPECT_EQ(tink[0].default_value, 0.9);
  EXPECT_EQ(tink[1].default_value, -0.6013);
  EXPECT_EQ(tink[2].default_value, 2.0);
  EXPECT_EQ(tink[3].default_value, 0.5);
  for (const char* name : {"logistic", "lozi", "ikeda", "tinkerbell", "henon", "henon-mimo"}) {
    const auto& info = ngrc::plant_info(name);
    EXPECT_FALSE(info.reference.empty()) << name;
    EXPECT_FALSE(info.summary.empty()) << name;
    EXPECT_FALSE(info.control_note.empty()) << name;
    EXPECT_FALSE(info.conformance.exact.empty()) << name << " declares an exact feature set";
  }
}

// ---- fixed points -----------------------------------------------------------------

TEST(Maps, LogisticFixedPointsAreZeroAndOneMinusOneOverR) {
  for (const double r : {3.2, 3.9}) {
    const auto p = ngrc::make_plant("logistic", {{"r", r}});
    const auto orbits = ngrc::find_periodic_orbits(*p, {});
    ASSERT_EQ(orbits.size(), 2U) << r;
    // Newton stops at |F(x) - x| <= 1e-13, i.e. |x - x*| <= 1e-13 / |f'(x*) - 1|;
    // the multiplier comes from central differences (rounding ~ eps |F| / h).
    EXPECT_NEAR(orbits[0].points(0, 0), 1.0 - 1.0 / r, 1e-13);
    EXPECT_NEAR(orbits[0].multipliers[0].real(), 2.0 - r, 1e-10) << "f'(x*) = r (1 - 2 x*)";
    EXPECT_EQ(orbits[1].points(0, 0), 0.0);
    EXPECT_NEAR(orbits[1].multipliers[0].real(), r, 1e-9);
  }
}

TEST(Maps, LoziFixedPointsAreClosedForm) {
  const double a = 1.7, b = 0.5;
  const auto p = ngrc::make_plant("lozi");
  const auto orbits = ngrc::find_periodic_orbits(*p, {});
  ASSERT_EQ(orbits.size(), 2U);
  // x > 0: x = 1 - a x + b x; x < 0: x = 1 + a x + b x. y = b x.
  const double xp = 1.0 / (1.0 + a - b);
  const double xm = 1.0 / (1.0 - a - b);
  EXPECT_NEAR(orbits[0].points(0, 0), xp, 1e-15);
  EXPECT_NEAR(orbits[0].points(0, 1), b * xp, 1e-15);
  EXPECT_NEAR(orbits[1].points(0, 0), xm, 1e-15);
  EXPECT_NEAR(orbits[1].points(0, 1), b * xm, 1e-15);
  // Multipliers: lambda^2 +- a lambda - b = 0 (the Jacobian [[-+a, 1], [b, 0]]).
  const double lp = (-a - std::sqrt(a * a + 4 * b)) / 2;
  EXPECT_NEAR(orbits[0].multipliers[0].real(), lp, 1e-6) << "central differences of |x|";
}

TEST(Maps, IkedaAndTinkerbellFixedPointsSatisfyFOfXEqualsX) {
  for (const char* name : {"ikeda", "tinkerbell"}) {
    const auto p = ngrc::make_plant(name);
    const auto orbits = ngrc::find_periodic_orbits(*p, {});
    ASSERT_GE(orbits.size(), 2U) << name;
    for (const auto& o : orbits) {
      const std::vector<double> x{o.points(0, 0), o.points(0, 1)};
      const auto fx = step(*p, x, {0.0});
      EXPECT_NEAR(fx[0], x[0], 1e-12) << name;
      EXPECT_NEAR(fx[1], x[1], 1e-12) << name;
    }
  }
  // Tinkerbell's origin is a fixed point.
  const auto tink = ngrc::find_periodic_orbits(*ngrc::make_plant("tinkerbell"), {});
  EXPECT_TRUE(std::any_of(tink.begin(), tink.end(), [](const ngrc::PeriodicOrbit& o) {
    return o.points.row(0).norm() < 1e-12;
  }));
  // Ikeda: |z*|^2 = |1 + mu e^{it} z*|^2 ... checked through F above; the
  // map contracts areas by mu^2, so the multipliers multiply to mu^2.
  const auto ikeda = ngrc::find_periodic_orbits(*ngrc::make_plant("ikeda"), {});
  for (const auto& o : ikeda) {
    EXPECT_NEAR(std::abs(o.multipliers[0] * o.multipliers[1]), 0.81, 1e-7);
  }
}

// ---- default regions ----------------------------------------------------------------

// Long uncontrolled runs from a 21 x 21 grid over each map's default region
// stay finite and within a bound (measured while choosing the regions on a
// 101 x 101 grid over 20000 steps; Tinkerbell's basin has holes, so its box is
// a part of the attractor's basin, not the attractor's bounding box).
TEST(Maps, LongRunsFromTheDefaultRegionStayBounded) {
  for (const char* name : {"henon", "logistic", "lozi", "ikeda", "tinkerbell"}) {
    const auto p = ngrc::make_plant(name);
    const ngrc::Region region = p->sampling_region();
    const int ds = p->state_dim();
    const std::vector<double> u(static_cast<std::size_t>(p->control_dim()), 0.0);
    const int grid = 21;
    int started = 0;
    for (int a = 0; a < grid; ++a) {
      for (int b = 0; b < (ds > 1 ? grid : 1); ++b) {
        std::vector<double> x(static_cast<std::size_t>(ds));
        x[0] = region.lower()[0] + (region.upper()[0] - region.lower()[0]) * a / (grid - 1);
        if (ds > 1)
          x[1] = region.lower()[1] + (region.upper()[1] - region.lower()[1]) * b / (grid - 1);
        if (!region.contains(x)) continue;
        ++started;
        std::vector<double> next(x.size());
        double biggest = 0.0;
        for (int i = 0; i < 5000; ++i) {
          p->step(x, u, next);
          x = next;
          for (double v : x) biggest = std::max(biggest, std::isfinite(v) ? std::abs(v) : INFINITY);
        }
        EXPECT_LT(biggest, 10.0) << name << " from grid point " << a << "," << b;
      }
    }
    EXPECT_GT(started, ds > 1 ? 100 : 10) << name;
  }
}

// ---- conformance declarations ---------------------------------------------------------

// Every declared exact set learns its map to rounding (alpha = 0, noise-free).
TEST(Maps, DeclaredExactFeatureSetsLearnTheMapToRounding) {
  for (const char* name : {"logistic", "lozi", "ikeda", "tinkerbell"}) {
    const auto p = ngrc::make_plant(name);
    for (const auto& features : p->info().conformance.exact) {
      ngrc::TrainOptions o;
      o.features = features;
      o.data.train_points = features.total_dim() + 10;
      o.data.test_points = 20;
      o.data.sigma_u = 0.02;
      o.seed = 7;
      const auto r = ngrc::train_model(*p, o);
      ASSERT_TRUE(r.ok()) << name << ": " << r.brief_report();
      ASSERT_TRUE(r.test_rmse.has_value());
      EXPECT_LT(*r.test_rmse, 1e-12) << name << ": " << r.brief_report();
    }
  }
}

// Lozi with the user term |x|: the weights are the map's coefficients.
TEST(Maps, LoziWithAbsXLearnsItsCoefficientsExactly) {
  const auto p = ngrc::make_plant("lozi");
  ngrc::TrainOptions o;
  o.features = p->info().conformance.exact.at(0);
  o.data.train_points = 30;
  o.data.sigma_u = 0.02;
  const auto r = ngrc::train_model(*p, o);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  const auto& names = r.model->feature_names();
  const std::vector<std::pair<std::string, double>> want{
      {"u", 1.0}, {"c", 1.0}, {"x", 0.0}, {"y", 1.0}, {"abs(x)", -1.7}};
  ASSERT_EQ(names.size(), want.size());
  for (std::size_t j = 0; j < want.size(); ++j) {
    EXPECT_EQ(names[j], want[j].first);
    EXPECT_NEAR(r.model->weights()(0, static_cast<Eigen::Index>(j)), want[j].second, 1e-12)
        << names[j];
  }
}

// ---- acceptance: the logistic map, controlled -------------------------------------------

// r = 3.9, target x* = 1 - 1/r (unstable: f'(x*) = -1.9), K = 0.5. The
// polynomial features c, x, x^2 represent F = r x - r x^2 + u exactly, so the
// learned model is F to rounding and the law gives e_{i+1} = K e_i (Eq. 10).
TEST(Maps, LogisticControlledToItsFixedPointHalvesTheErrorEachStep) {
  const double r = 3.9;
  const auto plant = ngrc::make_plant("logistic");
  ngrc::TrainOptions o;
  o.features = ngrc::default_feature_spec(*plant);
  o.data.train_points = 20;
  o.data.test_points = 10;
  o.data.sigma_u = 0.02;
  const auto trained = ngrc::train_model(*plant, o);
  ASSERT_TRUE(trained.ok()) << trained.brief_report();
  const ngrc::Model& model = *trained.model;
  const ngrc::Controller controller(model, Eigen::MatrixXd::Constant(1, 1, 0.5));
  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant, model.spec(), 1);
  ngrc::ClosedLoopOptions loop;
  loop.steps = 40;
  const std::array<double, 1> start{0.2};
  const auto res = ngrc::run_closed_loop(*plant, model, controller, target, start, loop);
  ASSERT_EQ(res.status, ngrc::RunStatus::ok);
  ASSERT_EQ(res.outputs.rows(), 41);
  EXPECT_NEAR(res.desired(0, 0), 1.0 - 1.0 / r, 1e-15);
  const double e0 = res.outputs(0, 0) - res.desired(0, 0);
  EXPECT_NEAR(e0, 0.2 - (1.0 - 1.0 / r), 1e-15);
  double k_pow = 1.0;
  for (Eigen::Index i = 1; i < res.outputs.rows(); ++i) {
    const double e = res.outputs(i, 0) - res.desired(i, 0);
    const double e_prev = res.outputs(i - 1, 0) - res.desired(i - 1, 0);
    k_pow *= 0.5;
    EXPECT_NEAR(e, 0.5 * e_prev, 1e-12) << "iteration " << i;
    EXPECT_NEAR(e, k_pow * e0, 1e-12) << "iteration " << i;
  }
  // Without control the fixed point repels (|f'(x*)| = 1.9).
  std::vector<double> x{1.0 - 1.0 / r + 1e-6};
  for (int i = 0; i < 10; ++i) x = step(*plant, x, {0.0});
  EXPECT_GT(std::abs(x[0] - (1.0 - 1.0 / r)), 1e-4);
}

}  // namespace
