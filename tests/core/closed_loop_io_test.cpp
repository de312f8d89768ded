// ClosedLoopResult serialisers (closed_loop_io.hpp): the trajectory CSV of
// `ngrc control` and of the paper's fig4/5/6, and the run summary JSON.
#include "ngrc/core/closed_loop_io.hpp"

#include <gtest/gtest.h>
#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ngrc/core/controller.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::ClosedLoopResult;

const ngrc::HenonMap& henon() {
  static const ngrc::HenonMap plant({}, false);
  return plant;
}

const ngrc::Model& paper_model() {
  static const ngrc::Model model = [] {
    ngrc::TrainOptions o;
    o.seed = 1;
    auto r = ngrc::train_model(henon(), o);
    if (!r.ok()) throw std::runtime_error(r.brief_report());
    return *r.model;
  }();
  return model;
}

// P_U1 -> P_U2 with gain k (the paper's Fig. 4 task).
ClosedLoopResult fig4_run(double k, int steps = 150) {
  const ngrc::Controller controller(paper_model(), Eigen::MatrixXd::Constant(1, 1, k));
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), paper_model().spec(), 2);
  const Eigen::VectorXd x0 = ngrc::find_orbit(henon(), 1, 1).points.row(0).transpose();
  ngrc::ClosedLoopOptions o;
  o.steps = steps;
  return ngrc::run_closed_loop(henon(), paper_model(), controller, target,
                               {x0.data(), static_cast<std::size_t>(x0.size())}, o);
}

// The writer the paper application used before (apps/paper/reproduce.cpp,
// write_task), kept verbatim as the reference for its byte-exact schema.
std::string old_fig4_writer(const std::vector<double>& gains,
                            const std::vector<ClosedLoopResult>& runs) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  auto cell = [](double v) { return std::isfinite(v) ? ngrc::format_double(v) : std::string(); };
  std::ostringstream os;
  os << "gain,iteration,x,y,u,x_des,relative_error\n";
  for (std::size_t j = 0; j < runs.size(); ++j) {
    const auto& run = runs[j];
    for (Eigen::Index i = 0; i < run.states.rows(); ++i) {
      os << cell(gains[j]) << ',' << i << ',' << cell(run.states(i, 0)) << ','
         << cell(run.states.cols() > 1 ? run.states(i, 1) : kNaN) << ','
         << (i < run.controls.rows() ? cell(run.controls(i, 0)) : std::string()) << ','
         << cell(run.desired(i, 0)) << ',' << cell(run.relative_error[static_cast<std::size_t>(i)])
         << '\n';
    }
  }
  return os.str();
}

TEST(TrajectoryColumns, FollowThePlantAndTheOutputs) {
  const ngrc::FeatureSpec spec;
  EXPECT_EQ(
      ngrc::trajectory_columns(henon(), spec, true),
      (std::vector<std::string>{"gain", "iteration", "x", "y", "u", "x_des", "relative_error"}));
  EXPECT_EQ(ngrc::trajectory_columns(henon(), spec, false),
            (std::vector<std::string>{"iteration", "x", "y", "u", "x_des", "relative_error"}));
  const auto mimo = ngrc::make_plant("henon-mimo");
  ngrc::FeatureSpec two = ngrc::default_feature_spec(*mimo);
  two.outputs = {1, 0};
  EXPECT_EQ(ngrc::trajectory_columns(*mimo, two, false),
            (std::vector<std::string>{"iteration", "x", "y", "u1", "u2", "y_des", "x_des",
                                      "relative_error"}));
}

TEST(TrajectoryRows, AreByteIdenticalToThePapersFig4Csv) {
  const std::vector<double> gains{0.0, 0.5, 0.9, 1.0, 1.1};
  std::vector<ClosedLoopResult> runs;
  for (double k : gains) runs.push_back(fig4_run(k));
  std::ostringstream os;
  ngrc::CsvWriter w(os, ngrc::trajectory_columns(henon(), paper_model().spec(), true));
  for (std::size_t j = 0; j < runs.size(); ++j) ngrc::write_trajectory_rows(w, runs[j], gains[j]);
  EXPECT_EQ(os.str(), old_fig4_writer(gains, runs));
}

TEST(TrajectoryRows, LastControlAndNonFiniteValuesAreEmpty) {
  ClosedLoopResult r;
  r.states = (Eigen::MatrixXd(2, 2) << 0.5, 0.25, 1.0, std::nan("")).finished();
  r.controls = Eigen::MatrixXd::Constant(1, 1, -0.125);
  r.desired = Eigen::MatrixXd::Constant(2, 1, 1.0);
  r.outputs = r.states.leftCols(1);
  r.relative_error = {0.5, INFINITY};
  std::ostringstream os;
  ngrc::CsvWriter w(os, ngrc::trajectory_columns(henon(), ngrc::FeatureSpec{}, false));
  ngrc::write_trajectory_rows(w, r, std::nullopt);
  EXPECT_EQ(os.str(), "iteration,x,y,u,x_des,relative_error\n0,0.5,0.25,-0.125,1,0.5\n1,1,,,1,\n");
  // A gain for a header without the column is a shape error, not a silent shift.
  std::ostringstream bad;
  ngrc::CsvWriter wb(bad, ngrc::trajectory_columns(henon(), ngrc::FeatureSpec{}, false));
  EXPECT_THROW(ngrc::write_trajectory_rows(wb, r, 0.9), std::logic_error);
}

// Regression: the control summary took .row(last).data() of a column-major
// matrix, so final_state mixed x of the last row with y of the first.
TEST(RunSummary, FinalStateIsTheWholeLastRow) {
  const auto r = fig4_run(0.9);
  const auto j = ngrc::run_summary_json(r, ngrc::ControlMetrics{});
  const Eigen::Index last = r.states.rows() - 1;
  ASSERT_EQ(j["final_state"].size(), 2U);
  EXPECT_EQ(j["final_state"][0].get<double>(), r.states(last, 0));
  EXPECT_EQ(j["final_state"][1].get<double>(), r.states(last, 1));
  EXPECT_NEAR(j["final_state"][1].get<double>(), -0.33941, 1e-4) << "y at P_U2, not at P_U1";
  EXPECT_EQ(j["final_output"], nlohmann::json::array({r.outputs(last, 0)}));
  EXPECT_EQ(j["status"], "ok");
  EXPECT_TRUE(j["diverged_at"].is_null());
  EXPECT_EQ(j["steps"], 150);
  EXPECT_EQ(j["settled_at"], 48);  // Eq. 10: 0.9^i |e_0| / |x_U2| < 1 %
  EXPECT_EQ(j["rmse"].get<double>(), *r.rmse(50, 150));
}

TEST(RunSummary, MetricsComeFromControlMetrics) {
  const auto r = fig4_run(0.9, 100);
  ngrc::ControlMetrics m;
  EXPECT_TRUE(ngrc::run_summary_json(r, m)["rmse"].is_null()) << "window 50..150 not recorded";
  m.rmse_begin = 10;
  m.rmse_end = 100;
  m.settle_threshold = 0.1;
  const auto j = ngrc::run_summary_json(r, m);
  EXPECT_EQ(j["rmse"].get<double>(), *r.rmse(10, 100));
  EXPECT_EQ(j["settled_at"], *r.first_below(0.1));
  EXPECT_LT(j["settled_at"].get<int>(), 48);
}

TEST(RunSummary, ADivergedRun) {
  const auto r = fig4_run(1.5);  // |K| > 1: e_i grows until the state leaves the bound
  ASSERT_EQ(r.status, ngrc::RunStatus::diverged);
  const auto j = ngrc::run_summary_json(r, ngrc::ControlMetrics{});
  EXPECT_EQ(j["status"], "diverged");
  EXPECT_EQ(j["diverged_at"], *r.diverged_at);
  EXPECT_TRUE(j["rmse"].is_null());
  EXPECT_TRUE(j["settled_at"].is_null());
  EXPECT_EQ(j["steps"], r.states.rows() - 1);
}

}  // namespace
