// Recording a plant (simulate.hpp): the rows follow the map exactly, escapes
// end segments, the inputs are what the options say (normal, low-pass kicks
// with the stated statistics, a given sequence).
#include "ngrc/core/simulate.hpp"

#include <gtest/gtest.h>
#include <cmath>
#include <memory>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plant.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::InputKind;
using ngrc::SimulateOptions;

std::unique_ptr<ngrc::Plant> henon() {
  return ngrc::make_plant("henon");
}

// x' = 0.5 x + u: contracting, so |u| <= 0.5 keeps it in [-1, 1] (the
// default region of an equations plant) from any start in it.
std::unique_ptr<ngrc::Plant> linear() {
  ngrc::PlantSpec spec;
  spec.equations = {"x = 0.5*x + u"};
  return ngrc::make_plant(spec);
}

// Every step inside a segment is X_{i+1} = F(X_i, u_i), bit for bit.
void expect_rows_follow_the_map(const ngrc::Plant& plant, const ngrc::Trajectory& t) {
  const int du = plant.control_dim();
  const int ds = plant.state_dim();
  std::vector<double> x(static_cast<std::size_t>(ds));
  std::vector<double> u(static_cast<std::size_t>(du));
  std::vector<double> next(static_cast<std::size_t>(ds));
  for (int s = 0; s < t.segment_count(); ++s) {
    for (Eigen::Index r = t.segment_begin(s); r + 1 < t.segment_end(s); ++r) {
      for (int k = 0; k < du; ++k) u[static_cast<std::size_t>(k)] = t.values(r, k);
      for (int k = 0; k < ds; ++k) x[static_cast<std::size_t>(k)] = t.values(r, du + k);
      plant.step(x, u, next);
      for (int k = 0; k < ds; ++k) {
        ASSERT_EQ(next[static_cast<std::size_t>(k)], t.values(r + 1, du + k))
            << "segment " << s << " row " << r;
      }
    }
  }
}

TEST(Simulate, ColumnsAreTheControlsThenTheStateAndRowsFollowTheMap) {
  const auto plant = henon();
  SimulateOptions o;
  o.steps = 300;
  o.segments = 3;
  const auto r = ngrc::simulate(*plant, o);
  const auto& t = r.trajectory;
  EXPECT_EQ(t.columns, (std::vector<std::string>{"u", "x", "y"}));
  EXPECT_NO_THROW(t.check());
  // Every step is recorded: S N transitions, one segment more per escape
  // (Henon with sigma_u = 0.1 leaves its trapping region often).
  EXPECT_GT(r.escapes, 0);
  EXPECT_EQ(t.segment_count(), o.segments + r.escapes);
  EXPECT_EQ(t.rows() - t.segment_count(), static_cast<Eigen::Index>(o.segments) * o.steps);
  for (int s = 0; s < t.segment_count(); ++s) {
    EXPECT_EQ(t.segment_labels[static_cast<std::size_t>(s)], s);
    EXPECT_GE(t.segment_end(s) - t.segment_begin(s), 2);  // at least one step each
  }
  expect_rows_follow_the_map(*plant, t);
  // Every recorded state lies in the region (the escape test).
  const auto region = plant->sampling_region();
  for (Eigen::Index row = 0; row < t.rows(); ++row) {
    const Eigen::VectorXd x = t.values.row(row).tail(2).transpose();
    EXPECT_TRUE(region.contains(std::span<const double>(x.data(), 2))) << row;
  }
  // A pure function of the options.
  EXPECT_EQ(ngrc::simulate(*plant, o).trajectory.values, t.values);
}

TEST(Simulate, WithoutEscapesEachSegmentHasStepsPlusOneRowsFromX0) {
  const auto plant = linear();
  SimulateOptions o;
  o.steps = 50;
  o.segments = 4;
  o.sigma_u = 0.05;  // an escape needs |u| > 0.5, a 10-sigma draw
  o.x0 = {0.25};
  const auto r = ngrc::simulate(*plant, o);
  ASSERT_EQ(r.escapes, 0);
  const auto& t = r.trajectory;
  EXPECT_EQ(t.columns, (std::vector<std::string>{"u", "x"}));
  ASSERT_EQ(t.segment_count(), 4);
  for (int s = 0; s < 4; ++s) {
    EXPECT_EQ(t.segment_end(s) - t.segment_begin(s), 51);
    EXPECT_EQ(t.values(t.segment_begin(s), 1), 0.25);
  }
  expect_rows_follow_the_map(*plant, t);
}

TEST(Simulate, AGivenInputSequenceIsRecordedAsIs) {
  const auto plant = linear();
  SimulateOptions o;
  o.input = InputKind::file;
  o.steps = 9;
  o.segments = 2;
  o.inputs.resize(20, 1);
  for (Eigen::Index i = 0; i < 20; ++i) o.inputs(i, 0) = 0.01 * static_cast<double>(i);
  const auto r = ngrc::simulate(*plant, o);
  ASSERT_EQ(r.escapes, 0);
  EXPECT_EQ(r.trajectory.values.col(0), o.inputs.col(0));
  expect_rows_follow_the_map(*plant, r.trajectory);
  // Too short a sequence, or the wrong width.
  o.inputs.conservativeResize(19, 1);
  expect_input_error([&] { (void)ngrc::simulate(*plant, o); },
                     "the input sequence has 19 rows; 2 segment(s) of 9 steps need 20");
  o.inputs.resize(20, 2);
  o.inputs.setZero();
  expect_input_error([&] { (void)ngrc::simulate(*plant, o); },
                     "the input sequence has 2 columns, plant 'map' has 1 control(s)");
}

// Low-pass kicks u_i = a u_{i-1} + sqrt(1 - a^2) sigma_u w_i: an AR(1) process
// with std sigma_u and lag-1 autocorrelation a. For n samples the standard
// errors are (asymptotically)
//   SE(s)   = sigma_u sqrt((1 + a^2) / (2 n (1 - a^2)))   (the sample std),
//   SE(r_1) = sqrt((1 - a^2) / n)                          (Bartlett),
// and the test allows 5 of them (a fixed seed: the draw is fixed, the bound
// says what a correct filter must meet).
TEST(Simulate, LowpassKicksHaveTheirStdAndAutocorrelation) {
  const auto plant = linear();
  SimulateOptions o;
  o.input = InputKind::lowpass;
  o.sigma_u = 0.1;
  o.tau = 10.0;
  o.steps = 200'000;
  o.escape = ngrc::EscapeTest::diverge;  // |x| <= |u| / 0.5 stays far below 1e3
  const auto r = ngrc::simulate(*plant, o);
  ASSERT_EQ(r.trajectory.segment_count(), 1);
  const Eigen::VectorXd u = r.trajectory.values.col(0);
  const auto n = static_cast<double>(u.size());
  const double mean = u.mean();
  const Eigen::VectorXd d = u.array() - mean;
  const double var = d.squaredNorm() / (n - 1.0);
  const double r1 = d.head(u.size() - 1).dot(d.tail(u.size() - 1)) / d.squaredNorm();
  const double a = ngrc::lowpass_coefficient(o.tau);
  EXPECT_DOUBLE_EQ(a, std::exp(-0.1));
  const double se_std = o.sigma_u * std::sqrt((1.0 + a * a) / (2.0 * n * (1.0 - a * a)));
  const double se_r1 = std::sqrt((1.0 - a * a) / n);
  EXPECT_NEAR(std::sqrt(var), o.sigma_u, 5.0 * se_std);
  EXPECT_NEAR(r1, a, 5.0 * se_r1);
  // The mean of an AR(1) has SE sigma_u sqrt((1 + a) / (n (1 - a))).
  EXPECT_NEAR(mean, 0.0, 5.0 * o.sigma_u * std::sqrt((1.0 + a) / (n * (1.0 - a))));
  // Normal inputs are uncorrelated: r_1 within 5 / sqrt(n) of 0.
  o.input = InputKind::normal;
  const Eigen::VectorXd w = ngrc::simulate(*plant, o).trajectory.values.col(0);
  const Eigen::VectorXd dw = w.array() - w.mean();
  EXPECT_NEAR(dw.head(w.size() - 1).dot(dw.tail(w.size() - 1)) / dw.squaredNorm(), 0.0,
              5.0 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(dw.squaredNorm() / (n - 1.0)), o.sigma_u,
              5.0 * o.sigma_u / std::sqrt(2.0 * n));
}

TEST(Simulate, TheLowpassFilterRestartsStationaryInEverySegment) {
  // With tau -> 0 the kicks are independent: a = exp(-1/tau) underflows to 0.
  EXPECT_EQ(ngrc::lowpass_coefficient(1e-3), 0.0);
  const auto plant = linear();
  SimulateOptions o;
  o.input = InputKind::lowpass;
  o.sigma_u = 0.02;
  o.tau = 5.0;
  o.steps = 5;
  o.segments = 2;
  o.x0 = {0.0};
  const auto t = ngrc::simulate(*plant, o).trajectory;
  ASSERT_EQ(t.segment_count(), 2);
  // Within a segment: u_i - a u_{i-1} is a kick; the first row of each
  // segment is a fresh N(0, sigma_u^2) draw (not a u_{-1} continuation), so
  // replaying the draws reproduces the column exactly.
  ngrc::Rng rng(o.seed);
  const double a = ngrc::lowpass_coefficient(o.tau);
  const double kick = std::sqrt(-std::expm1(-2.0 / o.tau)) * o.sigma_u;
  for (int s = 0; s < 2; ++s) {
    double u = 0.0;
    for (Eigen::Index i = 0; i < 6; ++i) {
      u = i == 0 ? rng.normal(o.sigma_u) : a * u + kick * rng.normal();
      EXPECT_EQ(t.values(t.segment_begin(s) + i, 0), u) << s << " " << i;
    }
  }
}

TEST(Simulate, StartsThatEscapeAtOnceAreRefusedAfterMaxRestarts) {
  const auto plant = henon();
  SimulateOptions o;
  o.x0 = {5.0, 5.0};  // outside the trapping region: the next state is too
  o.max_restarts = 10;
  expect_input_error([&] { (void)ngrc::simulate(*plant, o); },
                     "simulate: 11 segments escaped in their first step (x0 outside the region");
}

TEST(SimulateOptions, ValidateNamesTheField) {
  const auto plant = henon();
  const auto bad = [&](SimulateOptions o, const std::string& fragment) {
    expect_input_error([&] { o.validate(*plant); }, fragment);
  };
  SimulateOptions o;
  o.steps = 0;
  bad(o, "simulate: steps must be in 1..");
  o = {};
  o.segments = 0;
  bad(o, "simulate: segments must be in 1..");
  o = {};
  o.segments = 1'000'000;
  o.steps = 1000;
  bad(o, "more than the 100000000 one recording may hold");
  o = {};
  o.tau = 0.0;
  bad(o, "simulate: tau must be finite and > 0, got 0");
  o = {};
  o.sigma_u = -1.0;
  bad(o, "simulate: sigma_u must be finite and >= 0, got -1");
  o = {};
  o.x0 = {1.0};
  bad(o, "simulate: x0 needs 2 values (one per state component of 'henon': x, y), got 1");
  o = {};
  o.noise_sigma = {0.1, -0.1};
  bad(o, "simulate: noise sigma must be finite and >= 0, got -0.1");
  o = {};
  o.box_lower = {0, 0};
  bad(o, "box_lower and box_upper go together");
  o.box_upper = {1, 0};
  bad(o, "finite box_lower < box_upper in every component, got 0 and 0 for y");
}

}  // namespace
