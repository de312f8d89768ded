// The closed loop (closed_loop.hpp) on the paper's control tasks (Sec. VI B).
//
// A model that represents the plant exactly (Henon, 10 clean points, alpha
// = 0) makes the tracking error obey e_{i+1} = K e_i (Eq. 10). So the
// iteration at which the relative error |e_i| / |Y_des,i| first drops below
// 1 % follows in closed form, e_i = K^i e_0, and every test below computes its
// expected count from that formula and compares it with the simulation and
// with the paper's number.
#include "ngrc/core/closed_loop.hpp"

#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <optional>

#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::ClosedLoopOptions;
using ngrc::ClosedLoopResult;
using ngrc::Controller;
using ngrc::DesiredTrajectory;
using ngrc::InputError;
using ngrc::Model;
using ngrc::RunStatus;

const ngrc::HenonMap& henon() {
  static const ngrc::HenonMap plant({}, false);
  return plant;
}

// The paper's model: Henon, M_train = 10, sigma_u = 0.1, alpha = 0.
const Model& paper_model() {
  static const Model model = [] {
    ngrc::TrainOptions o;
    o.seed = 1;
    auto r = ngrc::train_model(henon(), o);
    if (!r.ok()) throw std::runtime_error(r.brief_report());
    return *r.model;
  }();
  return model;
}

Eigen::Vector2d fixed_point(int n) {
  static const auto orbits = ngrc::find_periodic_orbits(henon(), {});
  return orbits.at(static_cast<std::size_t>(n - 1)).points.row(0).transpose();
}

ClosedLoopResult run(const Model& model, double k, const DesiredTrajectory& target,
                     const Eigen::VectorXd& x0, ClosedLoopOptions options = {},
                     const ngrc::Plant& plant = henon()) {
  Controller controller(
      model, k * Eigen::MatrixXd::Identity(model.spec().output_dim(), model.spec().output_dim()));
  return ngrc::run_closed_loop(plant, model, controller, target,
                               std::span<const double>(x0.data(), x0.size()), options);
}

// The smallest i >= 1 with |K|^i |e_0| / |Y_des,i| < 0.01 (Eq. 10), for a
// scalar output and the desired sequence `des` (repeating).
int expected_first_below(double k, double e0, const Eigen::VectorXd& des) {
  for (int i = 1; i < 100000; ++i) {
    if (std::pow(std::abs(k), i) * std::abs(e0) / std::abs(des(i % des.size())) < 0.01) return i;
  }
  return -1;
}

// max_i |e_i - K^i e_0| for a scalar output.
double max_deviation_from_eq10(const ClosedLoopResult& r, double k) {
  const double e0 = r.outputs(0, 0) - r.desired(0, 0);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < r.outputs.rows(); ++i) {
    const double e = r.outputs(i, 0) - r.desired(i, 0);
    worst = std::max(worst, std::abs(e - std::pow(k, static_cast<double>(i)) * e0));
  }
  return worst;
}

// ---- the model the tasks use -----------------------------------------------------------

TEST(PaperModel, IsTheHenonMapToRounding) {
  // Eq. 16 in the paper's features u, c, x, y, x^2, xy, y^2.
  Eigen::RowVectorXd exact(7);
  exact << 1.0, 1.0, 0.0, 1.0, -1.4, 0.0, 0.0;
  EXPECT_EIGEN_NEAR(paper_model().weights(), exact, 1e-13);
}

// ---- P_U1 -> P_U2 (Fig. 4) ----------------------------------------------------------------

TEST(FixedPointTask, KZeroReachesPU2InOneIteration) {
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  const auto r = run(paper_model(), 0.0, target, fixed_point(1));
  ASSERT_EQ(r.status, RunStatus::ok);
  // Paper: 4.5e-15 after a single iteration.
  std::printf("[measured] P_U1 -> P_U2, K = 0: relative error after one iteration %.3g\n",
              r.relative_error[1]);
  EXPECT_LE(r.relative_error[1], 1e-13);
  EXPECT_EQ(r.first_below(0.01), 1);
}

TEST(FixedPointTask, KPointNineFirstBelowOnePercentAt48) {
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  const Eigen::Vector2d x0 = fixed_point(1);
  const auto r = run(paper_model(), 0.9, target, x0);
  ASSERT_EQ(r.status, RunStatus::ok);
  ASSERT_EQ(r.relative_error.size(), 151U);
  // Paper: initial error x_0 - x_U2 = 1.7627.
  const double e0 = x0(0) - fixed_point(2)(0);
  EXPECT_NEAR(e0, 1.7627, 5e-5);
  const int expected =
      expected_first_below(0.9, e0, Eigen::VectorXd::Constant(1, fixed_point(2)(0)));
  EXPECT_EQ(expected, 48) << "Eq. 10 gives the paper's count";
  EXPECT_EQ(r.first_below(0.01), expected);
  // y is driven to y_U2 = b x_U2 although only x is controlled.
  EXPECT_NEAR(r.states(150, 1), fixed_point(2)(1), 1e-6);
}

TEST(FixedPointTask, WholeErrorSequenceFollowsEq10) {
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  for (double k : {0.3, 0.6, 0.9}) {
    const auto r = run(paper_model(), k, target, fixed_point(1));
    ASSERT_EQ(r.status, RunStatus::ok);
    const double dev = max_deviation_from_eq10(r, k);
    // Paper: agreement to 6.8e-13.
    std::printf("[measured] P_U1 -> P_U2, K = %.1f: max |e_i - K^i e_0| = %.3g\n", k, dev);
    EXPECT_LE(dev, 1e-11) << "K = " << k;
  }
}

TEST(FixedPointTask, RmseOverIterations50To150MatchesEq10) {
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  const auto r = run(paper_model(), 0.9, target, fixed_point(1));
  const double e0 = fixed_point(1)(0) - fixed_point(2)(0);
  double sum = 0.0;
  for (int i = 50; i <= 150; ++i) sum += std::pow(0.9 * 0.9, i) * e0 * e0;
  const auto rmse = r.rmse(50, 150);
  ASSERT_TRUE(rmse.has_value());
  EXPECT_NEAR(*rmse, std::sqrt(sum / 101.0), 1e-12);
  EXPECT_FALSE(r.rmse(50, 151).has_value()) << "the run records iterations 0..150 only";
}

// ---- period 4 (Fig. 5) ----------------------------------------------------------------------

TEST(PeriodFourTask, KZeroInOneIterationAndKPointNineAt50) {
  // x_des = x1, x2, x3, x4, x1, ... from iteration 0; start (-1, 0).
  const auto target = ngrc::DesiredTrajectory::periodic_orbit(henon(), paper_model().spec(), 4, 0);
  ASSERT_EQ(target.period(), 4);
  EXPECT_NEAR(target.points()(0, 0), 0.638194, 5e-6);
  const Eigen::Vector2d x0(-1.0, 0.0);
  const auto r0 = run(paper_model(), 0.0, target, x0);
  ASSERT_EQ(r0.status, RunStatus::ok);
  // Paper: 1.8e-12.
  std::printf("[measured] period 4, K = 0: relative error after one iteration %.3g\n",
              r0.relative_error[1]);
  EXPECT_LE(r0.relative_error[1], 1e-12);

  const auto r9 = run(paper_model(), 0.9, target, x0);
  ASSERT_EQ(r9.status, RunStatus::ok);
  const Eigen::VectorXd des = target.points().col(0);
  const int expected = expected_first_below(0.9, x0(0) - des(0), des);
  EXPECT_EQ(expected, 50) << "Eq. 10 gives the paper's count";
  EXPECT_EQ(r9.first_below(0.01), expected);
  const double dev = max_deviation_from_eq10(r9, 0.9);
  std::printf("[measured] period 4, K = 0.9: max |e_i - K^i e_0| = %.3g\n", dev);
  EXPECT_LE(dev, 1e-11);
  // y follows the orbit's y values although it is not controlled: at
  // iterations 144..147 (= 0..3 mod 4) the state is near P1..P4.
  const auto orbit = ngrc::find_periodic_orbits(henon(), {.period = 4}).at(0);
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(r9.states(144 + j, 1), orbit.points(j, 1), 1e-6);
}

// ---- arbitrary +-1.5 (Fig. 6) ---------------------------------------------------------------

TEST(ArbitraryTask, KPointNineAt44AndKZeroOneStepError) {
  const auto target = ngrc::DesiredTrajectory((Eigen::MatrixXd(2, 1) << -1.5, 1.5).finished());
  const Eigen::Vector2d x0(0.0, 0.0);
  const auto r9 = run(paper_model(), 0.9, target, x0);
  ASSERT_EQ(r9.status, RunStatus::ok);
  const Eigen::VectorXd des = target.points().col(0);
  const int expected = expected_first_below(0.9, x0(0) - des(0), des);
  EXPECT_EQ(expected, 44) << "Eq. 10: 0.9^i < 0.01 first at i = 44";
  EXPECT_EQ(r9.first_below(0.01), expected);
  EXPECT_LE(max_deviation_from_eq10(r9, 0.9), 1e-11);

  // K = 0. The paper reports 2.88e-5 after one iteration. With a model that is
  // exact to rounding, Eq. 10 gives e_1 = 0 whatever the target, so the
  // measured error is at rounding level (about 1e-16); the paper's value
  // must come from an imperfect model in their numerics, not from the law.
  const auto r0 = run(paper_model(), 0.0, target, x0);
  ASSERT_EQ(r0.status, RunStatus::ok);
  std::printf("[measured] arbitrary +-1.5, K = 0: relative error after one iteration %.3g\n",
              r0.relative_error[1]);
  EXPECT_LE(r0.relative_error[1], 1e-13);
  for (std::size_t i = 1; i < r0.relative_error.size(); ++i) EXPECT_LE(r0.relative_error[i], 1e-13);
}

// ---- MIMO -------------------------------------------------------------------------------------

TEST(MimoTask, NonDiagonalGainGivesMatrixEq10) {
  // henon-mimo: u_1 acts on x, u_2 on y; both components are outputs.
  const auto plant = ngrc::make_plant("henon-mimo");
  ngrc::TrainOptions o;
  o.features = ngrc::default_feature_spec(*plant);
  ASSERT_EQ(o.features.outputs, (std::vector<int>{0, 1}));
  ASSERT_EQ(o.features.control_dim, 2);
  const auto trained = ngrc::train_model(*plant, o);
  ASSERT_TRUE(trained.ok()) << trained.brief_report();
  const Model& model = *trained.model;
  // x' = u1 + 1 + y - 1.4 x^2; y' = u2 + 0.3 x, in u1, u2, c, x, y, x^2, xy, y^2.
  Eigen::MatrixXd exact(2, 8);
  exact << 1, 0, 1, 0, 1, -1.4, 0, 0, 0, 1, 0, 0.3, 0, 0, 0, 0;
  EXPECT_EIGEN_NEAR(model.weights(), exact, 1e-13);

  Eigen::Matrix2d k;
  k << 0.5, 0.3, -0.2, 0.4;  // eigenvalues 0.45 +- 0.236i, |lambda| = sqrt(0.26)
  const double radius = Eigen::EigenSolver<Eigen::Matrix2d>(k).eigenvalues().cwiseAbs().maxCoeff();
  ASSERT_LT(radius, 1.0);
  EXPECT_NEAR(radius, std::sqrt(0.26), 1e-14);

  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant, model.spec(), 2);
  ASSERT_EQ(target.output_dim(), 2);
  Controller controller(model, k);
  const Eigen::Vector2d x0 = fixed_point(1);
  const auto r = ngrc::run_closed_loop(*plant, model, controller, target,
                                       std::span<const double>(x0.data(), 2), {});
  ASSERT_EQ(r.status, RunStatus::ok);
  const Eigen::Vector2d e0 = (r.outputs.row(0) - r.desired.row(0)).transpose();
  Eigen::Matrix2d kpow = Eigen::Matrix2d::Identity();
  double worst = 0.0;
  for (Eigen::Index i = 0; i < r.outputs.rows(); ++i) {
    const Eigen::Vector2d e = (r.outputs.row(i) - r.desired.row(i)).transpose();
    worst = std::max(worst, (e - kpow * e0).cwiseAbs().maxCoeff());
    kpow = k * kpow;
  }
  std::printf("[measured] MIMO, K = [0.5 0.3; -0.2 0.4]: max |e_i - K^i e_0| = %.3g\n", worst);
  EXPECT_LE(worst, 1e-11);
}

// ---- partial observation: x only, k = 2 taps ---------------------------------------------------

const Model& partial_model() {
  static const Model model = [] {
    ngrc::TrainOptions o;
    o.features.observed = {0};
    o.features.taps = 2;
    auto r = ngrc::train_model(henon(), o);
    if (!r.ok()) throw std::runtime_error(r.brief_report());
    return *r.model;
  }();
  return model;
}

TEST(PartialObservation, TwoTapsOfXRepresentHenonExactly) {
  // y_i = b x_{i-1}, so x_{i+1} = u + 1 + b x[-1] - a x^2 in
  // u, c, x, x[-1], x^2, x*x[-1], x[-1]^2.
  EXPECT_EQ(partial_model().feature_names(),
            (std::vector<std::string>{"u", "c", "x", "x[-1]", "x^2", "x*x[-1]", "x[-1]^2"}));
  Eigen::RowVectorXd exact(7);
  exact << 1.0, 1.0, 0.0, 0.3, -1.4, 0.0, 0.0;
  EXPECT_EIGEN_NEAR(partial_model().weights(), exact, 1e-13);
}

TEST(PartialObservation, FixedPointTaskStillTakes48WithHold) {
  // HistoryInit::hold fills the delay line with x_0; from the fixed point
  // P_U1 that is the true past, so Eq. 10 holds from iteration 0.
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), partial_model().spec(), 2);
  const auto r = run(partial_model(), 0.9, target, fixed_point(1));
  ASSERT_EQ(r.status, RunStatus::ok);
  EXPECT_EQ(r.first_below(0.01), 48);
  EXPECT_LE(max_deviation_from_eq10(r, 0.9), 1e-11);
}

TEST(PartialObservation, HoldFromANonFixedPointMissesOnlyTheFirstStep) {
  // From (x0, y0) the held past is x_{-1} := x0, while the plant's is
  // y0 / b. The model therefore mispredicts the first step by
  // b (y0/b - x0) = y0 - b x0, and is exact afterwards:
  //   e_1 = K e_0 + (y0 - b x0),   e_{i+1} = K e_i for i >= 1.
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), partial_model().spec(), 2);
  const Eigen::Vector2d x0(0.1, 0.2);
  const double k = 0.5;
  const auto r = run(partial_model(), k, target, x0);
  ASSERT_EQ(r.status, RunStatus::ok);
  auto e = [&](int i) { return r.outputs(i, 0) - r.desired(i, 0); };
  EXPECT_NEAR(e(1) - k * e(0), 0.2 - 0.3 * 0.1, 1e-13);
  for (int i = 1; i < 150; ++i) EXPECT_NEAR(e(i + 1), k * e(i), 1e-13) << "i = " << i;
}

TEST(PartialObservation, WarmupRunsTheUncontrolledPlantFirst) {
  // HistoryInit::warmup: (k-1)s = 1 uncontrolled step from the given start;
  // iteration 0 is F(x0, 0), the delay line holds the true past, and Eq. 10
  // holds from iteration 0.
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), partial_model().spec(), 2);
  const Eigen::Vector2d start(0.1, 0.2);
  ClosedLoopOptions o;
  o.history = ngrc::HistoryInit::warmup;
  const double k = 0.5;
  const auto r = run(partial_model(), k, target, start, o);
  ASSERT_EQ(r.status, RunStatus::ok);
  EXPECT_DOUBLE_EQ(r.states(0, 0), 1.0 - 1.4 * 0.01 + 0.2);
  EXPECT_DOUBLE_EQ(r.states(0, 1), 0.3 * 0.1);
  EXPECT_LE(max_deviation_from_eq10(r, k), 1e-12);
  // With k = 1 tap there is nothing to warm up: warmup equals hold.
  ClosedLoopOptions hold;
  const auto paper_target = ngrc::DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  const auto a = run(paper_model(), k, paper_target, start, o);
  const auto b = run(paper_model(), k, paper_target, start, hold);
  EXPECT_EQ(a.states, b.states);
}

TEST(HistoryInitNames, RoundTripAndUnknownThrows) {
  for (auto h : {ngrc::HistoryInit::hold, ngrc::HistoryInit::warmup}) {
    EXPECT_EQ(ngrc::enum_from_name<ngrc::HistoryInit>(ngrc::enum_name(h)), h);
  }
  expect_input_error([] { (void)ngrc::enum_from_name<ngrc::HistoryInit>("zero"); },
                     "unknown value 'zero' (expected hold or warmup)");
  EXPECT_EQ(ngrc::to_string(RunStatus::ok), "ok");
  EXPECT_EQ(ngrc::to_string(RunStatus::diverged), "diverged");
}

// ---- divergence is a status
// ----------------------------------------------------------------------

void expect_all_finite(const ClosedLoopResult& r) {
  EXPECT_TRUE(r.states.allFinite());
  EXPECT_TRUE(r.controls.allFinite());
  EXPECT_TRUE(r.outputs.allFinite());
  for (double v : r.relative_error) EXPECT_TRUE(std::isfinite(v));
}

TEST(Divergence, GainAboveOneDivergesAtThePredictedIteration) {
  // |K| > 1: e_i = 1.5^i e_0 grows; x_i = x_U2 + 1.5^i e_0 first exceeds the
  // bound 1e3 at the iteration computed here (|y_i| = 0.3 |x_{i-1}| is
  // smaller).
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  const Eigen::Vector2d x0 = fixed_point(1);
  const double e0 = x0(0) - fixed_point(2)(0);
  int expected = 1;
  while (std::abs(fixed_point(2)(0) + std::pow(1.5, expected) * e0) <= 1e3) ++expected;
  const auto r = run(paper_model(), 1.5, target, x0);
  EXPECT_EQ(r.status, RunStatus::diverged);
  ASSERT_TRUE(r.diverged_at.has_value());
  EXPECT_EQ(*r.diverged_at, expected);
  EXPECT_EQ(r.states.rows(), expected) << "iterations 0 .. diverged_at - 1 are recorded";
  EXPECT_EQ(r.controls.rows(), expected - 1);
  EXPECT_EQ(r.relative_error.size(), static_cast<std::size_t>(expected));
  expect_all_finite(r);
  EXPECT_FALSE(r.rmse(50, 150).has_value());
}

TEST(Divergence, TargetFarOutsideDivergesAtTheFirstStep) {
  const auto target = ngrc::DesiredTrajectory(Eigen::MatrixXd::Constant(1, 1, 1e6));
  const auto r = run(paper_model(), 0.0, target, Eigen::Vector2d(0.0, 0.0));
  EXPECT_EQ(r.status, RunStatus::diverged);
  EXPECT_EQ(r.diverged_at, 1);
  EXPECT_EQ(r.states.rows(), 1);
  expect_all_finite(r);
  EXPECT_EQ(r.first_below(0.01), std::nullopt);
}

TEST(Divergence, OverflowToInfinityIsCaughtToo) {
  // A bound of 1e308 lets the state overflow to inf before it "exceeds" it.
  const auto target = ngrc::DesiredTrajectory(Eigen::MatrixXd::Constant(1, 1, 1e200));
  ClosedLoopOptions o;
  o.divergence_bound = 1e308;
  const auto r = run(paper_model(), 0.0, target, Eigen::Vector2d(0.0, 0.0), o);
  EXPECT_EQ(r.status, RunStatus::diverged);
  ASSERT_TRUE(r.diverged_at.has_value());
  expect_all_finite(r);
}

TEST(Divergence, ControlLoopStopsAndStaysPut) {
  const auto target = ngrc::DesiredTrajectory(Eigen::MatrixXd::Constant(1, 1, 1e6));
  Controller controller(paper_model(), Eigen::MatrixXd::Zero(1, 1));
  const Eigen::Vector2d x0(0.0, 0.0);
  ngrc::ControlLoop loop(henon(), paper_model(), controller, target,
                         std::span<const double>(x0.data(), 2), {});
  EXPECT_FALSE(loop.step());
  EXPECT_TRUE(loop.diverged());
  EXPECT_EQ(loop.iteration(), 0);
  EXPECT_EQ(loop.state()[0], 0.0);
  EXPECT_FALSE(loop.step());
}

// ---- noise
// ----------------------------------------------------------------------------------------

TEST(ProcessNoise, ErrorResidualIsTheNoiseOnX) {
  // With d_i the exact model still predicts F(X_i) from the measured X_i, so
  // e_{i+1} - K e_i = d_x,i: its sample standard deviation is sigma_x.
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  ClosedLoopOptions o;
  o.steps = 2000;
  o.process_noise = {1e-3, 1e-3};
  o.seed = 17;
  const double k = 0.5;
  const auto r = run(paper_model(), k, target, fixed_point(1), o);
  ASSERT_EQ(r.status, RunStatus::ok);
  double sum = 0.0;
  double sum2 = 0.0;
  for (int i = 0; i < o.steps; ++i) {
    const double d =
        (r.outputs(i + 1, 0) - r.desired(i + 1, 0)) - k * (r.outputs(i, 0) - r.desired(i, 0));
    sum += d;
    sum2 += d * d;
  }
  const double n = o.steps;
  EXPECT_NEAR(sum / n, 0.0, 5.0 * 1e-3 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(sum2 / n), 1e-3, 5.0 * 1e-3 / std::sqrt(2.0 * n));
  // Same seed, same run; another seed, another run.
  EXPECT_EQ(run(paper_model(), k, target, fixed_point(1), o).states, r.states);
  o.seed = 18;
  EXPECT_NE(run(paper_model(), k, target, fixed_point(1), o).states, r.states);
}

// ---- error paths
// ----------------------------------------------------------------------------------

TEST(ClosedLoopErrors, OptionsAreValidated) {
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  auto expect_bad = [&](const ClosedLoopOptions& o, const std::string& fragment) {
    try {
      (void)run(paper_model(), 0.5, target, fixed_point(1), o);
      ADD_FAILURE() << "expected InputError mentioning " << fragment;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  ClosedLoopOptions o;
  o.steps = -1;
  expect_bad(o, "got -1");
  o.steps = -1;
  expect_bad(o, "steps must be");
  o = {};
  o.process_noise = {0.1};
  expect_bad(o, "noise needs 2 values");
  o = {};
  o.process_noise = {0.1, -0.1};
  expect_bad(o, "noise sigma must be finite and >= 0");
  o = {};
  o.process_noise = {std::nan(""), 0.1};
  expect_bad(o, "noise sigma must be finite and >= 0");
  o = {};
  o.divergence_bound = 0.0;
  expect_bad(o, "divergence bound must be > 0");
  o = {};
  o.divergence_bound = std::nan("");
  expect_bad(o, "divergence bound must be > 0");
}

TEST(ControlMetrics, ValidateNamesTheField) {
  auto expect_bad = [](ngrc::ControlMetrics m, const std::string& fragment) {
    expect_input_error([&] { m.validate(); }, fragment);
  };
  EXPECT_NO_THROW(ngrc::ControlMetrics{}.validate());
  ngrc::ControlMetrics m;
  m.rmse_begin = 100;
  m.rmse_end = 50;
  expect_bad(m, "rmse_end must be in rmse_begin (100)..");
  m = {};
  m.rmse_begin = -1;
  expect_bad(m, "rmse_begin must be in 0..");
  m = {};
  m.rmse_end = ngrc::kMaxRecordedSteps + 1;
  expect_bad(m, "rmse_end must be in");
  m = {};
  m.settle_threshold = 0.0;
  expect_bad(m, "settle_threshold must be finite and > 0");
  m = {};
  m.failure_threshold = std::nan("");
  expect_bad(m, "failure_threshold must be finite and > 0");
  m = {};
  m.failure_band = -0.1;
  expect_bad(m, "failure_band must be finite and >= 0");
}

TEST(ControlMetrics, FailedRunsAreNonFiniteOrAboveTheThreshold) {
  const ngrc::ControlMetrics m;
  EXPECT_FALSE(ngrc::is_failed_run(0.5, m));
  EXPECT_FALSE(ngrc::is_failed_run(1e3, m));
  EXPECT_TRUE(ngrc::is_failed_run(1e3 * (1 + 1e-15), m));
  EXPECT_TRUE(ngrc::is_failed_run(INFINITY, m));
  EXPECT_TRUE(ngrc::is_failed_run(std::nan(""), m));
  ngrc::ControlMetrics strict;
  strict.failure_threshold = 0.1;
  EXPECT_TRUE(ngrc::is_failed_run(0.5, strict));
}

TEST(ClosedLoopErrors, ShapesMustFit) {
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  // x0 of the wrong dimension.
  try {
    (void)run(paper_model(), 0.5, target, Eigen::Vector3d(0, 0, 0));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the start state has 3 value(s)"), std::string::npos)
        << e.what();
  }
  // A target with two components for a model with one output.
  const DesiredTrajectory two(Eigen::MatrixXd::Ones(1, 2));
  EXPECT_THROW((void)run(paper_model(), 0.5, two, fixed_point(1)), InputError);
  // A model that does not fit the plant.
  const auto mimo = ngrc::make_plant("henon-mimo");
  EXPECT_THROW((void)run(paper_model(), 0.5, target, fixed_point(1), {}, *mimo), InputError);
}

TEST(ClosedLoopResult, FirstBelowSkipsIterationZero) {
  ClosedLoopResult r;
  r.relative_error = {0.0, 0.5, 0.005};
  EXPECT_EQ(r.first_below(0.01), 2);
  EXPECT_EQ(r.first_below(0.001), std::nullopt);
}

TEST(ControlLoop, SteppingByHandEqualsRunClosedLoop) {
  const auto target = ngrc::DesiredTrajectory::periodic_orbit(henon(), paper_model().spec(), 4, 0);
  Controller controller(paper_model(), Eigen::MatrixXd::Constant(1, 1, 0.7));
  const Eigen::Vector2d x0(-1.0, 0.0);
  ClosedLoopOptions o;
  o.steps = 20;
  ngrc::ControlLoop loop(henon(), paper_model(), controller, target,
                         std::span<const double>(x0.data(), 2), o);
  const auto r = ngrc::run_closed_loop(henon(), paper_model(), controller, target,
                                       std::span<const double>(x0.data(), 2), o);
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(loop.step());
    EXPECT_EQ(loop.iteration(), i + 1);
    EXPECT_EQ(loop.last_control()[0], r.controls(i, 0));
    EXPECT_EQ(loop.state()[0], r.states(i + 1, 0));
    EXPECT_EQ(loop.state()[1], r.states(i + 1, 1));
  }
}

// reset(x1) on a used loop, even a diverged one, must give what a new loop
// built from x1 gives, bit for bit: the general path with two taps, history
// warmup and noise (the stream restarts at the seed), and the paper's
// fixed-size path.
TEST(ControlLoop, ResetStartsAgainAsANewLoopWould) {
  const Eigen::Vector2d x0(-1.0, 0.0);
  const Eigen::Vector2d x1(0.1, 0.2);
  ClosedLoopOptions warm;
  warm.history = ngrc::HistoryInit::warmup;
  warm.process_noise = {1e-3, 1e-3};
  warm.seed = 17;
  struct Setup {
    const Model* model;
    double k;
    ClosedLoopOptions options;
  };
  for (const Setup& s : {Setup{&partial_model(), 0.5, warm}, Setup{&paper_model(), 0.7, {}},
                         Setup{&paper_model(), 3.0, {}}}) {
    const auto target = DesiredTrajectory::periodic_orbit(henon(), s.model->spec(), 2, 0);
    const Controller controller(*s.model, Eigen::MatrixXd::Constant(1, 1, s.k));
    ngrc::ControlLoop used(henon(), *s.model, controller, target, {x0.data(), 2}, s.options);
    int stepped = 0;
    while (stepped < 40 && used.step()) ++stepped;
    EXPECT_EQ(used.diverged(), s.k > 1.0) << "K = " << s.k;
    used.reset({x1.data(), 2});
    ngrc::ControlLoop fresh(henon(), *s.model, controller, target, {x1.data(), 2}, s.options);
    EXPECT_FALSE(used.diverged());
    EXPECT_EQ(used.iteration(), 0);
    EXPECT_EQ(used.controller().steps(), 0);
    EXPECT_EQ(used.controller().target_index(), 0);
    for (int i = 0; i < 30; ++i) {
      SCOPED_TRACE(testing::Message() << "K = " << s.k << ", step " << i);
      ASSERT_EQ(used.state()[0], fresh.state()[0]);
      ASSERT_EQ(used.state()[1], fresh.state()[1]);
      const bool a = used.step();
      ASSERT_EQ(a, fresh.step());
      if (!a) break;
      ASSERT_EQ(used.last_control()[0], fresh.last_control()[0]);
    }
  }
}

TEST(ControlLoop, ResetRefusesAStartStateOfTheWrongSize) {
  const auto target = DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  const Controller controller(paper_model(), Eigen::MatrixXd::Constant(1, 1, 0.7));
  const Eigen::Vector2d x0(-1.0, 0.0);
  ngrc::ControlLoop loop(henon(), paper_model(), controller, target, {x0.data(), 2}, {});
  ASSERT_TRUE(loop.step());
  const double x = loop.state()[0];
  const Eigen::Vector3d three(0.0, 0.0, 0.0);
  expect_input_error(
      [&] {
        loop.reset({three.data(), 3});
      },
      "the start state has 3 value(s), plant 'henon' has state dimension 2");
  EXPECT_EQ(loop.iteration(), 1);
  EXPECT_EQ(loop.state()[0], x);
}

}  // namespace
