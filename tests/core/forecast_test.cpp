// Autonomous forecasts (forecast.hpp): an exact model tracks the true map to
// rounding, the NRMSE is the authors' formula, divergence is a status, and bad
// options are refused.
#include "ngrc/core/forecast.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ngrc/core/plant.hpp"
#include "test_helpers.hpp"

namespace ngrc {
namespace {

// The Henon map with x and y both predicted and observed, k = 1, constant,
// linear and quadratic features: x' = 1 - a x^2 + y and y' = b x lie in their
// span, so the least-squares weights are exact to rounding.
ForecastOptions henon_options(bool increment) {
  const auto plant = make_plant("henon");
  ForecastOptions o;
  o.features.state_dim = plant->state_dim();
  o.features.control_dim = 0;
  o.features.state_names = plant->state_names();
  o.features.observed = {0, 1};
  o.features.outputs = {0, 1};
  o.features.taps = 1;
  o.features.orders = {2};
  o.features.increment = increment;
  o.warmup_steps = 50;
  o.train_points = 40;
  o.horizon_steps = 26;
  o.alpha = 0.0;
  o.initial_state = {0.1, 0.1};
  return o;
}

class ExactForecast : public ::testing::TestWithParam<bool> {};

// Rounding enters every step as a local error delta (the weights are exact to
// about cond(O) eps, and each step evaluates O_X and W O_X in floating
// point); the map then stretches what is already there by at most its
// Jacobian. So, to first order, e_j <= |J(X_{j-1})|_inf e_{j-1} + delta along
// the true orbit: the error grows like rounding times the product of the
// stretching factors (on average exp(lambda j), lambda = 0.42 for Henon), and
// 25 steps keep it far below the attractor's size. delta = 1e-13 allows
// cond(O) ~ 1e2 and |O| ~ 3 with a factor 10 of margin; a model that is not
// exact (e.g. alpha > 0), or a delay line fed with anything but the model's
// own predictions, misses the bound at the first step.
TEST_P(ExactForecast, HenonTracksTheTrueMapToRounding) {
  const auto plant = make_plant("henon");
  const ForecastOptions o = henon_options(GetParam());
  const ForecastResult r = run_forecast(*plant, o);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_TRUE(r.nrmse.has_value());
  ASSERT_EQ(r.forecast.rows(), o.horizon_steps);
  ASSERT_EQ(r.truth.rows(), o.horizon_steps);
  EXPECT_EQ(r.start_index, o.warmup_steps + o.train_points - 1);
  const double a = parameter_value(*plant, "a"), b = parameter_value(*plant, "b");
  constexpr double kDelta = 1e-13;
  double bound = 0.0;
  for (int j = 1; j < o.horizon_steps; ++j) {
    const double x = r.truth(j - 1, 0);
    const double stretch = std::max(std::abs(-2.0 * a * x) + 1.0, std::abs(b));
    bound = stretch * bound + kDelta;
    const double error = (r.forecast.row(j) - r.truth.row(j)).cwiseAbs().maxCoeff();
    EXPECT_LE(error, bound) << "step " << j;
  }
  EXPECT_LT(*r.nrmse, 1e-6);
  EXPECT_GT(bound, 1e-10);  // the horizon is long enough for the growth to matter
  // The weights are the map's own: x' = 1 + y - a x^2, y' = b x (minus Y_i in
  // the increment form). Features: c, x, y, x^2, x*y, y^2.
  Eigen::MatrixXd expected(2, 6);
  expected << 1.0, 0.0, 1.0, -a, 0.0, 0.0,  //
      0.0, b, 0.0, 0.0, 0.0, 0.0;
  if (o.features.increment) {
    expected(0, 1) -= 1.0;
    expected(1, 2) -= 1.0;
  }
  EXPECT_EIGEN_NEAR(r.model->weights(), expected, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(BothForms, ExactForecast, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "increment" : "next_state"; });

// A model that is not exact (alpha > 0) does not track the map to rounding:
// the rounding bound above is not met trivially.
TEST(Forecast, RegularisedModelIsNotExact) {
  const auto plant = make_plant("henon");
  ForecastOptions o = henon_options(false);
  o.alpha = 1e-3;
  const ForecastResult r = run_forecast(*plant, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_GT((r.forecast.row(1) - r.truth.row(1)).cwiseAbs().maxCoeff(), 1e-10);
}

// By hand: squared errors 0, 0, 0, 4 (mean 1); truth values 0, 2, 4, 6 pooled
// have mean 3 and variance (9 + 1 + 1 + 9) / 4 = 5 (np.var, ddof 0).
TEST(Forecast, NrmseIsTheAuthorsFormula) {
  Eigen::MatrixXd truth(2, 2), predicted(2, 2);
  truth << 0.0, 2.0, 4.0, 6.0;
  predicted << 0.0, 2.0, 4.0, 8.0;
  EXPECT_DOUBLE_EQ(pooled_variance(truth), 5.0);
  EXPECT_DOUBLE_EQ(forecast_nrmse(predicted, truth, pooled_variance(truth)), std::sqrt(1.0 / 5.0));
  // Pooled, not per component: the columns' own variances (4 and 4) would give 1/sqrt(8).
  expect_input_error([&] { (void)forecast_nrmse(predicted, truth, 0.0); }, "variance");
  expect_input_error([&] { (void)forecast_nrmse(predicted.topRows(1), truth, 5.0); }, "truth");
}

TEST(Forecast, TheNrmseOfARunIsOverItsHorizon) {
  const auto plant = make_plant("henon");
  ForecastOptions o = henon_options(false);
  o.alpha = 1e-3;
  const ForecastResult r = run_forecast(*plant, o);
  ASSERT_TRUE(r.ok() && r.nrmse);
  // Recomputed from the returned series and the pooled variance of the whole
  // trajectory (X_0 ... X_{W+M+N}).
  EXPECT_DOUBLE_EQ(*r.nrmse, forecast_nrmse(r.forecast, r.truth, r.variance));
  EXPECT_EQ(r.forecast.row(0), r.truth.row(0));  // j = 0 is the true start
}

TEST(Forecast, DivergenceIsAStatusWithoutNan) {
  const auto plant = make_plant("henon");
  ForecastOptions o = henon_options(false);
  o.alpha = 1e-3;
  o.divergence_bound = 0.2;  // the Henon attractor reaches |x| ~ 1.3
  const ForecastResult r = run_forecast(*plant, o);
  EXPECT_EQ(r.status, ForecastStatus::diverged);
  ASSERT_TRUE(r.diverged_at.has_value());
  EXPECT_FALSE(r.nrmse.has_value());
  EXPECT_EQ(r.forecast.rows(), *r.diverged_at);
  EXPECT_TRUE(r.forecast.allFinite());
  EXPECT_NE(r.message.find("diverged at step"), std::string::npos) << r.message;
}

TEST(Forecast, RandomStartIsSeeded) {
  const auto plant = make_plant("henon");
  ForecastOptions o = henon_options(false);
  o.initial_state.clear();
  o.seed = 7;
  const ForecastResult a = run_forecast(*plant, o), b = run_forecast(*plant, o);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a.truth, b.truth);
  o.seed = 8;
  EXPECT_NE(run_forecast(*plant, o).truth, a.truth);
}

TEST(Forecast, BadOptionsAreRefused) {
  const auto plant = make_plant("henon");
  auto with = [&](auto change) {
    ForecastOptions o = henon_options(false);
    change(o);
    return o;
  };
  expect_input_error(
      [&] { (void)run_forecast(*plant, with([](auto& o) { o.horizon_steps = 0; })); },
      "horizon must span at least 2 points");
  expect_input_error(
      [&] { (void)run_forecast(*plant, with([](auto& o) { o.horizon_steps = 1; })); }, "got 1");
  expect_input_error([&] { (void)run_forecast(*plant, with([](auto& o) { o.train_points = 5; })); },
                     "fewer than the 6 features");
  expect_input_error(
      [&] { (void)run_forecast(*plant, with([](auto& o) { o.features.control_dim = 1; })); },
      "control_dim must be 0");
  expect_input_error(
      [&] { (void)run_forecast(*plant, with([](auto& o) { o.features.outputs = {0}; })); },
      "must be the observed components [0,1]");
  expect_input_error(
      [&] {
        (void)run_forecast(*plant, with([](auto& o) {
          o.features.taps = 3;
          o.warmup_steps = 2;
        }));
      },
      "(k-1)s + 1 = 3 states, got 2");
  expect_input_error(
      [&] { (void)run_forecast(*plant, with([](auto& o) { o.initial_state = {1.0}; })); },
      "has 1 values");
  expect_input_error([&] { (void)run_forecast(*plant, with([](auto& o) { o.alpha = -1.0; })); },
                     "alpha must be finite and >= 0");
}

TEST(Forecast, TimesBecomeStepsAsTheAuthorsRoundThem) {
  EXPECT_EQ(time_to_steps(1.104, 0.025, "--horizon-time"), 44);
  EXPECT_EQ(time_to_steps(5.0, 0.025, "--warmup-time"), 200);
  expect_input_error([] { (void)time_to_steps(-1.0, 0.025, "--horizon-time"); },
                     "--horizon-time: must be finite and >= 0");
  EXPECT_EQ(sample_interval(*make_plant("henon")), 1.0);
}

}  // namespace
}  // namespace ngrc
