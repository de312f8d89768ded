// Acceptance of issue 7 for composable features: the Lozi map
//     x' = 1 - a |x| + y + u,   y' = b x      (a = 1.7, b = 0.5)
// is piecewise linear. With the user term abs(x) its F lies exactly in the
// span of u, c, x, y, abs(x): the learned weights are exact and the control
// law's one-step error vanishes (Eq. 10 with K = 0). With monomials only the
// features cannot represent |x| and the held-out error stays large.
#include <gtest/gtest.h>
#include <Eigen/Core>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

constexpr double kA = 1.7;
constexpr double kB = 0.5;

const ngrc::Plant& lozi() {
  static const auto plant = ngrc::make_plant("lozi");
  return *plant;
}

// c, x, y and abs(x), no monomials; `increment` picks the form.
ngrc::TrainOptions lozi_options(bool increment) {
  ngrc::TrainOptions o;
  o.features = ngrc::default_feature_spec(lozi());
  o.features.orders = {};
  o.features.terms = {"abs(x)"};
  o.features.increment = increment;
  o.data.train_points = 20;
  o.data.test_points = 50;
  o.seed = 3;
  return o;
}

ngrc::Model train(const ngrc::TrainOptions& o) {
  const auto r = ngrc::train_model(lozi(), o);
  if (!r.ok()) throw std::runtime_error(r.brief_report());
  return *r.model;
}

// max_i |e_i| for i >= 1 of a K = 0 run toward `target` from x0.
double one_step_error(const ngrc::Model& model, const ngrc::DesiredTrajectory& target,
                      std::array<double, 2> x0) {
  const ngrc::Controller c(model, Eigen::MatrixXd::Zero(1, 1));
  ngrc::ClosedLoopOptions options;
  options.steps = 40;
  const auto run = ngrc::run_closed_loop(lozi(), model, c, target, x0, options);
  EXPECT_EQ(run.status, ngrc::RunStatus::ok);
  EXPECT_EQ(run.outputs.rows(), 41);
  double worst = 0.0;
  for (Eigen::Index i = 1; i < run.outputs.rows(); ++i) {
    worst = std::max(worst, std::abs(run.outputs(i, 0) - run.desired(i, 0)));
  }
  return worst;
}

TEST(Lozi, TheAbsTermMakesTheWeightsExact) {
  const ngrc::Model m = train(lozi_options(false));
  EXPECT_EQ(m.feature_names(), (std::vector<std::string>{"u", "c", "x", "y", "abs(x)"}));
  Eigen::RowVectorXd exact(5);
  exact << 1.0, 1.0, 0.0, 1.0, -kA;  // x' = u + 1 + 0 x + y - a |x|
  EXPECT_EIGEN_NEAR(m.weights(), exact, 1e-12);
  ASSERT_TRUE(m.info().test_rmse.has_value());
  EXPECT_LT(*m.info().test_rmse, 1e-12);
}

TEST(Lozi, TheIncrementFormIsExactToo) {
  const ngrc::Model m = train(lozi_options(true));
  Eigen::RowVectorXd exact(5);
  exact << 1.0, 1.0, -1.0, 1.0, -kA;  // dx = u + 1 - x + y - a |x|
  EXPECT_EIGEN_NEAR(m.weights(), exact, 1e-12);
}

TEST(Lozi, TheOneStepErrorOfTheClosedLoopVanishesAtKZero) {
  for (const bool increment : {false, true}) {
    const ngrc::Model m = train(lozi_options(increment));
    // Both fixed points (x* = 1/(1 + a - b) > 0 and x* = -1/(a + b - 1) < 0)
    // and the period-2 orbit, which visits both sides of the kink.
    for (int n : {1, 2}) {
      const auto target = ngrc::DesiredTrajectory::fixed_point(lozi(), m.spec(), n);
      EXPECT_LE(one_step_error(m, target, {0.1, 0.2}), 1e-12)
          << "fixed point " << n << ", increment " << increment;
    }
    const auto orbit = ngrc::DesiredTrajectory::periodic_orbit(lozi(), m.spec(), 2, 0);
    EXPECT_LE(one_step_error(m, orbit, {-0.3, 0.1}), 1e-12) << "increment " << increment;
  }
  // The fixed point with x > 0 is where the map says.
  const auto target =
      ngrc::DesiredTrajectory::fixed_point(lozi(), train(lozi_options(false)).spec(), 1);
  const double x_plus = 1.0 / (1.0 + kA - kB);
  const double x_minus = -1.0 / (kA + kB - 1.0);
  const double x1 = target.at(0)[0];
  EXPECT_TRUE(std::abs(x1 - x_plus) < 1e-12 || std::abs(x1 - x_minus) < 1e-12) << x1;
}

TEST(Lozi, WithoutTheAbsTermTheHeldOutErrorIsLarge) {
  // The paper's features (c, x, y, x^2, x*y, y^2): |x| is not in their span.
  ngrc::TrainOptions o = lozi_options(false);
  o.features = ngrc::default_feature_spec(lozi());
  const auto r = ngrc::train_model(lozi(), o);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  ASSERT_TRUE(r.test_rmse.has_value());
  EXPECT_GT(*r.test_rmse, 1e-3);
  // And the exact model's held-out error is twelve orders smaller.
  const ngrc::Model exact = train(lozi_options(false));
  EXPECT_LT(*exact.info().test_rmse * 1e9, *r.test_rmse);
}

TEST(Lozi, ASavedModelEvaluatesItsTermAndControlsIdentically) {
  const ngrc::Model m = train(lozi_options(false));
  ScratchDir dir("lozi_test");
  const auto path = dir.path() / "lozi.json";
  m.save(path);
  const ngrc::Model loaded = ngrc::Model::load(path);
  EXPECT_EQ(loaded.spec().terms, std::vector<std::string>{"abs(x)"});
  const auto rebuilt = ngrc::make_plant(loaded.info().plant);
  EXPECT_EQ(rebuilt->name(), "lozi");
  const auto target = ngrc::DesiredTrajectory::periodic_orbit(lozi(), m.spec(), 2, 0);
  const std::array<double, 2> x0{0.4, -0.1};
  ngrc::ClosedLoopOptions options;
  options.steps = 30;
  const ngrc::Controller ca(m, Eigen::MatrixXd::Constant(1, 1, 0.5));
  const ngrc::Controller cb(loaded, Eigen::MatrixXd::Constant(1, 1, 0.5));
  const auto a = ngrc::run_closed_loop(lozi(), m, ca, target, x0, options);
  const auto b = ngrc::run_closed_loop(*rebuilt, loaded, cb, target, x0, options);
  ASSERT_EQ(a.controls.rows(), b.controls.rows());
  for (Eigen::Index i = 0; i < a.controls.rows(); ++i) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.controls(i, 0)),
              std::bit_cast<std::uint64_t>(b.controls(i, 0)))
        << i;
  }
}

}  // namespace
