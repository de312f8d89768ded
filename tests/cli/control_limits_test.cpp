// `ngrc control --u-min/--u-max/--u-rate` (actuator_limits.hpp), run in-process
// through ngrc::cli::run on the paper's task P_U1 -> P_U2 with K = 0.9:
// errors first (one message naming the flag and the value, exit 1, nothing
// written), then limits that never bind (the same trajectory.csv, byte for
// byte) and limits that do (the summary counts the clamped steps).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "cli/cli_runner.hpp"
#include "test_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using ngrc::test::CliResult;
using ngrc::test::run_cli;
using ngrc::test::slurp;

// The paper's P_U1 -> P_U2 task (Fig. 4) with extra flags.
std::vector<std::string> fig4(const std::vector<std::string>& extra) {
  std::vector<std::string> args{"control", "--target", "fixed:2", "--start",
                                "fixed:1", "--gain",   "0.9"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

// The u column of a trajectory.csv, read by hand: the last row's u is empty
// (no control after it), which the strict reader of csv.hpp refuses.
std::vector<double> controls_of(const fs::path& csv) {
  std::istringstream in(slurp(csv));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string cell; std::getline(hs, cell, ',');) header.push_back(cell);
  const auto col =
      static_cast<std::size_t>(std::find(header.begin(), header.end(), "u") - header.begin());
  EXPECT_LT(col, header.size()) << line;
  std::vector<double> u;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::string cell;
    for (std::size_t k = 0; k <= col; ++k) std::getline(ls, cell, ',');
    if (!cell.empty()) u.push_back(std::stod(cell));
  }
  return u;
}

TEST(ControlLimitsCli, BadLimitsNameTheFlagAndTheValueAndWriteNothing) {
  const ScratchDir dir("control_limits");
  const std::string out = (dir.path() / "run").string();
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases{
      {{"--u-min", "1,2"}, "--u-min needs 1 value (one control), got 2: 1,2"},
      {{"--u-max", "1,2,3"}, "--u-max needs 1 value (one control), got 3: 1,2,3"},
      {{"--u-min", "1", "--u-max", "0"}, "--u-max = 0 is below --u-min = 1"},
      {{"--u-rate", "0"}, "--u-rate: '0' is not a finite number > 0"},
      {{"--u-rate", "-0.5"}, "--u-rate: '-0.5' is not a finite number > 0"},
      {{"--u-max", "nan"}, "--u-max: 'nan' is not a finite number"},
      {{"--u-min", "inf"}, "--u-min: 'inf' is not a finite number"},
      {{"--u-min", "0,,1"}, "--u-min"},
  };
  for (const auto& [flags, message] : cases) {
    std::vector<std::string> args = flags;
    args.insert(args.end(), {"--out", out});
    const CliResult r = run_cli(fig4(args));
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("ngrc: error: " + message), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty());
    EXPECT_FALSE(fs::exists(out)) << flags[0];
  }
}

TEST(ControlLimitsCli, LimitsThatNeverBindWriteTheSameTrajectory) {
  const ScratchDir dir("control_limits");
  const fs::path free = dir.path() / "free";
  const fs::path wide = dir.path() / "wide";
  ASSERT_EQ(run_cli(fig4({"--out", free.string()})).code, 0);
  const CliResult r = run_cli(
      fig4({"--u-min", "-1e300", "--u-max", "1e300", "--u-rate", "1e300", "--out", wide.string()}));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(slurp(wide / "trajectory.csv"), slurp(free / "trajectory.csv"));
  EXPECT_NE(r.err.find("ngrc: actuator limits changed u at 0 of 150 steps"), std::string::npos)
      << r.err;
  const auto with = nlohmann::json::parse(slurp(wide / "summary.json"));
  const auto without = nlohmann::json::parse(slurp(free / "summary.json"));
  EXPECT_EQ(with["saturated_steps"], 0);
  EXPECT_EQ(with["actuator_limits"],
            (nlohmann::json{{"u_min", {-1e300}}, {"u_max", {1e300}}, {"u_rate", {1e300}}}));
  EXPECT_EQ(without["saturated_steps"], 0);
  EXPECT_TRUE(without["actuator_limits"].is_null());
  EXPECT_EQ(with["settled_at"], 48);
}

// --u-min -1 binds: the law asks for u down to -1.21 (run without limits),
// and the plant with u pinned at -1 has a fixed point x = 0
// (x = 1 - 1.4 x^2 + 0.3 x - 1), where the run stays, finite and unsettled.
TEST(ControlLimitsCli, BindingLimitsAreCountedInTheSummary) {
  const ScratchDir dir("control_limits");
  const fs::path free = dir.path() / "free";
  const fs::path held = dir.path() / "held";
  ASSERT_EQ(run_cli(fig4({"--out", free.string()})).code, 0);
  const std::vector<double> wanted = controls_of(free / "trajectory.csv");
  ASSERT_LT(*std::min_element(wanted.begin(), wanted.end()), -1.2);

  const CliResult r = run_cli(fig4({"--u-min", "-1", "--json", "--out", held.string()}));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const std::vector<double> u = controls_of(held / "trajectory.csv");
  ASSERT_EQ(u.size(), 150U);
  long at_bound = 0;
  for (double v : u) {
    EXPECT_GE(v, -1.0);
    if (v == -1.0) ++at_bound;  // a clamped u is exactly the bound
  }
  EXPECT_EQ(j["saturated_steps"], at_bound);
  EXPECT_GT(at_bound, 100);
  EXPECT_EQ(j["actuator_limits"], (nlohmann::json{{"u_min", {-1.0}},
                                                  {"u_max", nlohmann::json::array()},
                                                  {"u_rate", nlohmann::json::array()}}));
  EXPECT_EQ(j["status"], "ok");
  EXPECT_TRUE(j["settled_at"].is_null());
  EXPECT_NEAR(j["final_state"][0].get<double>(), 0.0, 1e-6);
  EXPECT_EQ(nlohmann::json::parse(slurp(held / "summary.json")), j);

  // The human summary says it too.
  const CliResult human = run_cli(fig4({"--u-min", "-1"}));
  ASSERT_EQ(human.code, 0) << human.err;
  EXPECT_NE(human.err.find("ngrc: actuator limits changed u at " + std::to_string(at_bound) +
                           " of 150 steps"),
            std::string::npos)
      << human.err;
}

TEST(ControlLimitsCli, HelpListsTheFlags) {
  const CliResult r = run_cli({"control", "--help"});
  EXPECT_EQ(r.code, 0);
  for (const char* flag : {"--u-min", "--u-max", "--u-rate", "saturated_steps"}) {
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
  }
}

}  // namespace
