// The control law of Eq. 8, u_i = W_u^+ [Y_des,i+1 - F_hat(X_i) + K e_i].
#include "ngrc/core/controller.hpp"

#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::Controller;
using ngrc::FeatureSpec;
using ngrc::InputError;
using ngrc::Model;

Model make_model(const FeatureSpec& spec, const Eigen::MatrixXd& w) {
  return Model(spec, w, spec.feature_names({"x", "y"}), {});
}

// The paper's spec with weights W = [w_u | W_X].
Model paper_spec_model(double w_u) {
  Eigen::RowVectorXd w(7);
  w << w_u, 1.0, 0.0, 1.0, -1.4, 0.0, 0.0;
  return make_model(FeatureSpec{}, w);
}

// ---- error paths ----------------------------------------------------------------

TEST(ControllerErrors, GainMustBeSquareOfTheOutputDimensionAndFinite) {
  const Model m = paper_spec_model(1.0);
  expect_input_error([&] { Controller c(m, Eigen::MatrixXd::Identity(2, 2)); },
                     "gain K must be 1 x 1 for 1 output(s), got 2 x 2");
  expect_input_error([&] { Controller c(m, Eigen::MatrixXd(1, 2)); }, "got 1 x 2");
  expect_input_error([&] { Controller c(m, Eigen::MatrixXd::Constant(1, 1, std::nan(""))); },
                     "gain K must be finite");
}

TEST(ControllerErrors, ZeroControlWeightIsRefusedAtSetUp) {
  // A model whose W_u is exactly zero: u cannot act.
  const Model m = paper_spec_model(0.0);
  expect_input_error([&] { Controller c(m, Eigen::MatrixXd::Zero(1, 1)); },
                     "too small to act through");
}

TEST(ControllerErrors, TinyOrIllConditionedControlWeightsAreRefused) {
  expect_input_error([&] { Controller c(paper_spec_model(1e-9), Eigen::MatrixXd::Zero(1, 1)); },
                     "too small to act through");
  EXPECT_NO_THROW(Controller(paper_spec_model(1e-7), Eigen::MatrixXd::Zero(1, 1)));
  // Two controls, two outputs, W_u = diag(1, 1e-11): condition 1e11 > 1e10.
  FeatureSpec spec;
  spec.control_dim = 2;
  spec.outputs = {0, 1};
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(2, spec.total_dim());
  w(0, 0) = 1.0;
  w(1, 1) = 1e-11;
  expect_input_error([&] { Controller c(make_model(spec, w), Eigen::MatrixXd::Zero(2, 2)); },
                     "condition number");
  // Options move the limits.
  ngrc::ControllerOptions loose;
  loose.min_singular_value = 1e-12;
  loose.max_condition = 1e12;
  EXPECT_NO_THROW(Controller(make_model(spec, w), Eigen::MatrixXd::Zero(2, 2), loose));
}

TEST(ControllerErrors, PlantWithoutControlGainLearnsAnUnusableWu) {
  // g = 0: u does not enter the plant, the fit gives W_u at rounding level,
  // and the controller refuses it instead of dividing by ~1e-16.
  const auto plant = ngrc::make_plant("henon", {{"g", 0.0}});
  const auto r = ngrc::train_model(*plant, {});
  ASSERT_TRUE(r.ok()) << r.brief_report();
  EXPECT_LT(std::abs(r.model->control_weights()(0, 0)), 1e-12);
  expect_input_error([&] { Controller c(*r.model, Eigen::MatrixXd::Zero(1, 1)); },
                     "too small to act through");
}

// ---- the law ---------------------------------------------------------------------------

TEST(Controller, ScalarLawIsEq8) {
  // W = [2 | 0.5, -1, 3, 0.25, 0, 1]: W_u = 2.
  Eigen::RowVectorXd w(7);
  w << 2.0, 0.5, -1.0, 3.0, 0.25, 0.0, 1.0;
  const Model m = make_model(FeatureSpec{}, w);
  Controller c(m, Eigen::MatrixXd::Constant(1, 1, 0.7));
  EXPECT_DOUBLE_EQ(c.control_pseudo_inverse()(0, 0), 0.5);
  EXPECT_DOUBLE_EQ(c.control_condition_number(), 1.0);
  const double x = 0.3;
  const double y = -0.2;
  const std::array<double, 6> o_x{1.0, x, y, x * x, x * y, y * y};
  const double f_hat = 0.5 - 1.0 * x + 3.0 * y + 0.25 * x * x + 1.0 * y * y;
  const std::array<double, 1> y_now{x};
  const std::array<double, 1> des{0.1};
  const std::array<double, 1> des_next{-0.4};
  std::array<double, 1> u{};
  c.compute(o_x, y_now, des, des_next, u);
  EXPECT_NEAR(u[0], (-0.4 - f_hat + 0.7 * (x - 0.1)) / 2.0, 1e-15);
  // The model then predicts exactly Y_des,i+1 + K e_i.
  std::array<double, 1> y_hat{};
  m.predict(o_x, u, y_hat);
  EXPECT_NEAR(y_hat[0], -0.4 + 0.7 * (x - 0.1), 1e-15);
}

TEST(Controller, SquareMimoLawSolvesWu) {
  FeatureSpec spec;
  spec.control_dim = 2;
  spec.outputs = {0, 1};
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(2, spec.total_dim());
  w.leftCols(2) << 1.0, 2.0, 0.5, -1.0;  // W_u, det = -2
  w(0, 2) = 0.3;                         // a constant in F_hat
  w(1, 3) = -0.7;                        // and an x term
  const Model m = make_model(spec, w);
  Eigen::Matrix2d k;
  k << 0.5, 0.2, -0.1, 0.3;
  Controller c(m, k);
  const Eigen::Matrix2d wu = w.leftCols(2);
  EXPECT_EIGEN_NEAR(c.control_pseudo_inverse(), wu.inverse(), 1e-15);
  std::vector<double> o_x(static_cast<std::size_t>(spec.state_feature_dim()), 0.0);
  o_x[0] = 1.0;
  o_x[1] = 0.4;  // x
  const std::array<double, 2> y{0.4, 0.1};
  const std::array<double, 2> des{0.0, 0.2};
  const std::array<double, 2> des_next{1.0, -1.0};
  std::array<double, 2> u{};
  c.compute(o_x, y, des, des_next, u);
  const Eigen::Vector2d f_hat(0.3, -0.7 * 0.4);
  const Eigen::Vector2d e(0.4, -0.1);
  const Eigen::Vector2d expected = wu.lu().solve(Eigen::Vector2d(1.0, -1.0) - f_hat + k * e);
  EXPECT_NEAR(u[0], expected(0), 1e-14);
  EXPECT_NEAR(u[1], expected(1), 1e-14);
}

// reset() against a new controller: W_u^+, kappa, K, the model and the law's
// output bit for bit, for the paper's scalar case, a square MIMO one and a
// switch between them; refused resets leave the controller as it was.
TEST(Controller, ResetIsANewControllerAndARefusalChangesNothing) {
  FeatureSpec mimo;
  mimo.control_dim = 2;
  mimo.outputs = {0, 1};
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(2, mimo.total_dim());
  w.leftCols(2) << 1.0, 2.0, 0.5, -1.0;
  w(0, 2) = 0.3;
  w(1, 3) = -0.7;
  Eigen::Matrix2d k2;
  k2 << 0.5, 0.2, -0.1, 0.3;
  struct Case {
    Model model;
    Eigen::MatrixXd gain;
  };
  const std::vector<Case> cases{{paper_spec_model(0.8), Eigen::MatrixXd::Constant(1, 1, -0.3)},
                                {paper_spec_model(-1.7), Eigen::MatrixXd::Constant(1, 1, 0.9)},
                                {make_model(mimo, w), k2},
                                {paper_spec_model(1.1), Eigen::MatrixXd::Constant(1, 1, 0.2)}};
  Controller kept(paper_spec_model(1.0), Eigen::MatrixXd::Constant(1, 1, 0.5));
  const auto expect_same = [](Controller& a, Controller& b) {
    EXPECT_EQ(a.control_pseudo_inverse(), b.control_pseudo_inverse());
    EXPECT_EQ(a.control_condition_number(), b.control_condition_number());
    EXPECT_EQ(a.gain(), b.gain());
    EXPECT_EQ(a.model().weights(), b.model().weights());
    EXPECT_EQ(a.model().spec(), b.model().spec());
    const auto d = static_cast<std::size_t>(a.model().spec().output_dim());
    std::vector<double> o_x(static_cast<std::size_t>(a.model().spec().state_feature_dim()), 0.25);
    const std::vector<double> y(d, 0.4);
    const std::vector<double> des(d, -0.1);
    const std::vector<double> next(d, 0.7);
    std::vector<double> ua(static_cast<std::size_t>(a.model().spec().control_dim));
    std::vector<double> ub(ua.size());
    a.compute(o_x, y, des, next, ua);
    b.compute(o_x, y, des, next, ub);
    EXPECT_EQ(ua, ub);
  };
  for (const Case& c : cases) {
    kept.reset(c.model, c.gain);
    Controller fresh(c.model, c.gain);
    expect_same(kept, fresh);
  }
  // Refused: a W_u too small, a K of the wrong shape, an autonomous model.
  const Controller before = kept;
  expect_input_error([&] { kept.reset(paper_spec_model(1e-9), Eigen::MatrixXd::Zero(1, 1)); },
                     "too small to act through");
  expect_input_error([&] { kept.reset(paper_spec_model(2.0), Eigen::MatrixXd::Zero(2, 2)); },
                     "gain K must be 1 x 1");
  FeatureSpec autonomous;
  autonomous.control_dim = 0;
  expect_input_error(
      [&] {
        kept.reset(make_model(autonomous, Eigen::MatrixXd::Zero(1, autonomous.total_dim())),
                   Eigen::MatrixXd::Zero(1, 1));
      },
      "no control inputs");
  Controller restored = before;
  expect_same(kept, restored);
  // The options are the controller's own: loose limits accept what the
  // defaults refuse.
  ngrc::ControllerOptions loose;
  loose.min_singular_value = 1e-12;
  Controller tolerant(paper_spec_model(1.0), Eigen::MatrixXd::Zero(1, 1), loose);
  EXPECT_NO_THROW(tolerant.reset(paper_spec_model(1e-9), Eigen::MatrixXd::Zero(1, 1)));
  EXPECT_EQ(tolerant.control_pseudo_inverse()(0, 0), 1.0 / 1e-9);
}

TEST(Controller, MoreOutputsThanControlsIsLeastSquares) {
  // W_u = [2; 1] (2 outputs, 1 control): u minimises |W_u u - r|, i.e.
  // u = (W_u^T r) / (W_u^T W_u).
  FeatureSpec spec;
  spec.outputs = {0, 1};
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(2, spec.total_dim());
  w(0, 0) = 2.0;
  w(1, 0) = 1.0;
  const Model m = make_model(spec, w);
  Controller c(m, Eigen::MatrixXd::Zero(2, 2));
  std::vector<double> o_x(static_cast<std::size_t>(spec.state_feature_dim()), 0.0);
  const std::array<double, 2> y{0.0, 0.0};
  const std::array<double, 2> des{0.0, 0.0};
  const std::array<double, 2> des_next{1.0, 3.0};
  std::array<double, 1> u{};
  c.compute(o_x, y, des, des_next, u);
  EXPECT_NEAR(u[0], (2.0 * 1.0 + 1.0 * 3.0) / 5.0, 1e-15);
}

TEST(Controller, FewerOutputsThanControlsIsMinimumNorm) {
  // W_u = [1, 1] (1 output, 2 controls): u = W_u^T r / 2.
  FeatureSpec spec;
  spec.control_dim = 2;
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(1, spec.total_dim());
  w(0, 0) = 1.0;
  w(0, 1) = 1.0;
  const Model m = make_model(spec, w);
  Controller c(m, Eigen::MatrixXd::Zero(1, 1));
  std::vector<double> o_x(static_cast<std::size_t>(spec.state_feature_dim()), 0.0);
  const std::array<double, 1> zero{0.0};
  const std::array<double, 1> des_next{3.0};
  std::array<double, 2> u{};
  c.compute(o_x, zero, zero, des_next, u);
  EXPECT_NEAR(u[0], 1.5, 1e-15);
  EXPECT_NEAR(u[1], 1.5, 1e-15);
}

// ---- autonomous and increment models (issue 7) ------------------------------------

TEST(ControllerErrors, AnAutonomousModelIsRefused) {
  FeatureSpec spec;
  spec.control_dim = 0;
  const Model m = make_model(spec, Eigen::MatrixXd::Ones(1, spec.total_dim()));
  expect_input_error([&] { Controller c(m, Eigen::MatrixXd::Zero(1, 1)); },
                     "the model has no control inputs (control_dim 0)");
}

TEST(Controller, IncrementLawSubtractsTheCurrentOutput) {
  // The model predicts dY: Y_hat[i+1] = Y_i + F_hat + W_u u, so
  // u = W_u^+ [Y_des,i+1 - Y_i - F_hat + K e_i].
  FeatureSpec spec;
  spec.increment = true;
  Eigen::RowVectorXd w(7);
  w << 2.0, 0.5, -1.0, 3.0, 0.25, 0.0, 1.0;
  const Model m = make_model(spec, w);
  Controller c(m, Eigen::MatrixXd::Constant(1, 1, 0.7));
  const double x = 0.3;
  const double y = -0.2;
  const std::array<double, 6> o_x{1.0, x, y, x * x, x * y, y * y};
  const double f_hat = 0.5 - 1.0 * x + 3.0 * y + 0.25 * x * x + 1.0 * y * y;
  const std::array<double, 1> y_now{x};
  const std::array<double, 1> des{0.1};
  const std::array<double, 1> des_next{-0.4};
  std::array<double, 1> u{};
  c.compute(o_x, y_now, des, des_next, u);
  EXPECT_NEAR(u[0], (-0.4 - x - f_hat + 0.7 * (x - 0.1)) / 2.0, 1e-15);
  // predict_next adds Y_i back: the model lands on Y_des,i+1 + K e_i.
  std::array<double, 1> y_hat{};
  m.predict_next(o_x, u, y_now, y_hat);
  EXPECT_NEAR(y_hat[0], -0.4 + 0.7 * (x - 0.1), 1e-15);
  // The same law through the MIMO path (two outputs, one control, W_u = [2; 0]).
  FeatureSpec two = spec;
  two.outputs = {0, 1};
  Eigen::MatrixXd w2 = Eigen::MatrixXd::Zero(2, 7);
  w2.row(0) = w;
  const Model m2 = make_model(two, w2);
  Controller c2(m2, Eigen::MatrixXd::Identity(2, 2) * 0.7);
  const std::array<double, 2> y2{x, y};
  const std::array<double, 2> des2{0.1, y};
  const std::array<double, 2> next2{-0.4, y};
  c2.compute(o_x, y2, des2, next2, u);
  EXPECT_NEAR(u[0], (-0.4 - x - f_hat + 0.7 * (x - 0.1)) / 2.0, 1e-15);
}

TEST(Controller, HenonTrainedInIncrementFormObeysEq10) {
  // dx = 1 - a x^2 + y - x + u lies in the span of u, c, x, y, x^2: the
  // increment model is exact and the law gives e_{i+1} = K e_i.
  const ngrc::HenonMap plant({}, false);
  ngrc::TrainOptions o;
  o.features = ngrc::default_feature_spec(plant);
  o.features.increment = true;
  o.data.train_points = 12;
  const auto r = ngrc::train_model(plant, o);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  Eigen::RowVectorXd exact(7);
  exact << 1.0, 1.0, -1.0, 1.0, -1.4, 0.0, 0.0;  // u, c, x, y, x^2, x*y, y^2
  EXPECT_EIGEN_NEAR(r.model->weights(), exact, 1e-12);
  const auto target = ngrc::DesiredTrajectory::periodic_orbit(plant, r.model->spec(), 2, 0);
  for (const double k : {0.0, 0.5, -0.8}) {
    const Controller c(*r.model, Eigen::MatrixXd::Constant(1, 1, k));
    ngrc::ClosedLoopOptions options;
    options.steps = 30;
    const std::array<double, 2> x0{0.2, 0.1};
    const auto run = ngrc::run_closed_loop(plant, *r.model, c, target, x0, options);
    ASSERT_EQ(run.status, ngrc::RunStatus::ok);
    for (Eigen::Index i = 0; i + 1 < run.outputs.rows(); ++i) {
      const double e = run.outputs(i, 0) - run.desired(i, 0);
      const double e_next = run.outputs(i + 1, 0) - run.desired(i + 1, 0);
      EXPECT_NEAR(e_next, k * e, 1e-12) << "K = " << k << ", i = " << i;
    }
  }
}

}  // namespace
