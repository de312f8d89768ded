// The ngrc command line, run in-process through ngrc::cli::run: error paths
// first (one clear message, a non-zero exit, nothing written), then the
// paper's control tasks of Sec. VI B end to end.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <span>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli.hpp"
#include "cli/cli_runner.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/plant.hpp"
#include "test_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using ngrc::test::CliResult;
using ngrc::test::run_cli;
using ngrc::test::slurp;

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// A fresh, uniquely named directory per test, removed afterwards.
class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("ngrc_cli_test_" + std::to_string(::getpid()) + "_" +
                                        info->name() + "_" + std::to_string(counter++));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  [[nodiscard]] std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // Expects a failure with `code` whose stderr ends in a single
  // "ngrc: error:" line holding every one of `needles` (earlier lines may be
  // progress, e.g. the training report), and an empty stdout.
  static void expect_error(const CliResult& r, int code, const std::vector<std::string>& needles) {
    EXPECT_EQ(r.code, code) << r.err;
    const std::size_t at = r.err.find("ngrc: error: ");
    ASSERT_NE(at, std::string::npos) << r.err;
    EXPECT_TRUE(at == 0 || r.err[at - 1] == '\n') << r.err;
    EXPECT_EQ(r.err.find("ngrc: error: ", at + 1), std::string::npos) << r.err;
    const std::string message = r.err.substr(at);
    if (code == 1) EXPECT_EQ(message.find('\n'), message.size() - 1) << r.err;
    for (const auto& n : needles) EXPECT_NE(message.find(n), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }

  fs::path dir_;
};

// The paper's P_U1 -> P_U2 task (Fig. 4) with extra flags.
std::vector<std::string> fig4(std::vector<std::string> extra, const std::string& gain = "0.9") {
  std::vector<std::string> args{"control", "--target", "fixed:2", "--start",
                                "fixed:1", "--gain",   gain};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

nlohmann::json json_of(const CliResult& r) {
  EXPECT_EQ(r.code, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

// ---------------------------------------------------------------- errors ----

TEST_F(CliTest, NoSubcommandOrUnknownSubcommandIsAUsageError) {
  EXPECT_EQ(run_cli({}).code, 2);
  const auto r = run_cli({"fly"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown subcommand 'fly'"), std::string::npos) << r.err;
}

TEST_F(CliTest, UnknownFlagIsAUsageErrorNamingTheFlag) {
  const auto model = path("m.json");
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"orbits", "--bogus", "1"},
           {"train", "--out", model, "--bogus"},
           {"control", "--target", "fixed:2", "--gain", "0.9", "--noize", "1e-3"}}) {
    const auto r = run_cli(args);
    EXPECT_EQ(r.code, 2) << args[0];
    EXPECT_NE(r.err.find(args[0] == "control" ? "--noize" : "--bogus"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(model));
}

TEST_F(CliTest, MissingRequiredFlagsAreUsageErrors) {
  auto r = run_cli({"train"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
  r = run_cli({"control", "--gain", "0.9"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--target"), std::string::npos) << r.err;
}

TEST_F(CliTest, UnknownPlantOrParameter) {
  expect_error(run_cli({"orbits", "--plant", "lorenz"}), 1, {"--plant", "lorenz", "henon"});
  const auto model = path("m.json");
  expect_error(run_cli({"train", "--param", "q=1", "--out", model}), 1, {"'q'"});
  EXPECT_FALSE(fs::exists(model));
  expect_error(run_cli(fig4({"--param", "a"})), 1, {"--param", "'a'", "NAME=VALUE"});
  expect_error(run_cli(fig4({"--plant", "nope"})), 1, {"--plant", "nope"});
}

TEST_F(CliTest, MalformedNumbersNameTheFlagAndValue) {
  expect_error(run_cli({"orbits", "--period", "abc"}), 1, {"--period", "'abc'"});
  expect_error(run_cli({"orbits", "--period", "0"}), 1, {"--period", "'0'"});
  const auto model = path("m.json");
  expect_error(run_cli({"train", "--points", "1x", "--out", model}), 1, {"--points", "'1x'"});
  expect_error(run_cli({"train", "--seed", "-3", "--out", model}), 1, {"--seed", "'-3'"});
  expect_error(run_cli({"train", "--taps", "two", "--out", model}), 1, {"--taps", "'two'"});
  expect_error(run_cli({"train", "--outputs", "z", "--out", model}), 1, {"--outputs", "'z'"});
  EXPECT_FALSE(fs::exists(model));
  expect_error(run_cli({"control", "--target", "fixed:2", "--gain", "abc"}), 1,
               {"--gain", "'abc'"});
  expect_error(run_cli(fig4({"--steps", "1.5"})), 1, {"--steps", "'1.5'"});
  expect_error(run_cli(fig4({"--divergence-bound", "0"})), 1, {"--divergence-bound"});
  expect_error(run_cli(fig4({"--history", "later"})), 1, {"--history", "later"});
}

TEST_F(CliTest, NanAndInfAreRejectedWhereANumberIsNeeded) {
  const auto model = path("m.json");
  expect_error(run_cli({"train", "--sigma-u", "inf", "--out", model}), 1,
               {"--sigma-u", "'inf'", "finite"});
  expect_error(run_cli({"train", "--alpha", "nan", "--out", model}), 1, {"--alpha", "'nan'"});
  expect_error(run_cli({"train", "--param", "a=inf", "--out", model}), 1, {"--param", "'inf'"});
  expect_error(run_cli({"train", "--noise", "nan", "--out", model}), 1, {"--noise", "'nan'"});
  EXPECT_FALSE(fs::exists(model));
  expect_error(run_cli({"control", "--target", "fixed:2", "--gain", "nan"}), 1,
               {"--gain", "'nan'"});
  expect_error(run_cli({"control", "--target", "fixed:2", "--gain", "0.9,inf;0,1"}), 1,
               {"--gain", "'inf'"});
  expect_error(run_cli(fig4({"--noise", "NaN"})), 1, {"--noise", "'NaN'"});
  expect_error(run_cli(fig4({"--model-error", "inf"})), 1, {"--model-error", "'inf'"});
  expect_error(run_cli({"control", "--target", "seq:1,nan", "--gain", "0.9"}), 1,
               {"--target", "nan"});
  expect_error(run_cli({"control", "--target", "fixed:2", "--x0", "nan,0", "--gain", "0.9"}), 1,
               {"--x0", "'nan'"});
}

TEST_F(CliTest, StartStateOfTheWrongDimension) {
  expect_error(run_cli({"control", "--target", "fixed:2", "--x0", "1,2,3", "--gain", "0.9"}), 1,
               {"--x0", "1,2,3", "state dimension 2"});
  expect_error(run_cli({"control", "--target", "fixed:2", "--x0", "1", "--gain", "0.9"}), 1,
               {"--x0"});
  // --x0 and --start are alternatives.
  const auto r = run_cli(fig4({"--x0", "0,0"}));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--x0"), std::string::npos) << r.err;
}

TEST_F(CliTest, NegativeSigmaOrSteps) {
  const auto model = path("m.json");
  expect_error(run_cli({"train", "--noise", "-0.1", "--out", model}), 1, {"--noise", "'-0.1'"});
  expect_error(run_cli({"train", "--noise", "0.1,-1", "--out", model}), 1, {"--noise", "'-1'"});
  expect_error(run_cli({"train", "--noise", "0.1,0.1,0.1", "--out", model}), 1,
               {"--noise", "3 values"});
  expect_error(run_cli({"train", "--sigma-u", "-1", "--out", model}), 1, {"--sigma-u", "'-1'"});
  expect_error(run_cli({"train", "--alpha", "-1e-3", "--out", model}), 1, {"--alpha"});
  expect_error(run_cli({"train", "--points", "-1", "--out", model}), 1, {"--points", "'-1'"});
  EXPECT_FALSE(fs::exists(model));
  expect_error(run_cli(fig4({"--noise", "-1e-3"})), 1, {"--noise", "'-1e-3'"});
  expect_error(run_cli(fig4({"--train-noise", "-1e-3"})), 1, {"--train-noise", "'-1e-3'"});
  expect_error(run_cli(fig4({"--model-error", "-1"})), 1, {"--model-error", "'-1'"});
  expect_error(run_cli(fig4({"--steps", "-5"})), 1, {"--steps", "'-5'"});
}

TEST_F(CliTest, UnknownOrImpossibleTarget) {
  expect_error(run_cli({"control", "--target", "foo:1", "--gain", "0.9"}), 1,
               {"--target 'foo:1'", "unknown target kind"});
  expect_error(run_cli({"control", "--target", "fixed:9", "--gain", "0.9"}), 1,
               {"--target 'fixed:9'"});
  expect_error(run_cli({"control", "--target", "2", "--gain", "0.9"}), 1, {"--target '2'"});
}

TEST_F(CliTest, TargetCsvUnreadableOrMalformedNamesFileAndLine) {
  const auto missing = path("missing.csv");
  expect_error(run_cli({"control", "--target", "file:" + missing, "--gain", "0.9"}), 1, {missing});
  const auto bad = path("bad.csv");
  write_text(bad, "x_des\n1.0\n0.5x\n");
  expect_error(run_cli({"control", "--target", "file:" + bad, "--gain", "0.9"}), 1,
               {bad + ":3", "0.5x"});
  const auto wide = path("wide.csv");
  write_text(wide, "1.0,2.0\n");
  expect_error(run_cli({"control", "--target", "file:" + wide, "--gain", "0.9"}), 1, {wide + ":1"});
}

TEST_F(CliTest, ModelFileUnreadableTruncatedOrMalformedNamesTheFile) {
  const auto missing = path("missing.json");
  expect_error(run_cli({"control", "--model", missing, "--target", "fixed:2", "--gain", "0.9"}), 1,
               {missing});
  const auto model = path("m.json");
  ASSERT_EQ(run_cli({"train", "--out", model}).code, 0);
  const std::string text = slurp(model);

  const auto truncated = path("truncated.json");
  write_text(truncated, text.substr(0, text.size() / 2));
  expect_error(run_cli({"control", "--model", truncated, "--target", "fixed:2", "--gain", "0.9"}),
               1, {truncated + ":", "truncated"});

  const auto garbage = path("garbage.json");
  write_text(garbage, "{\n  \"format\": \"ngrc-model\",\n  oops\n}\n");
  expect_error(run_cli({"control", "--model", garbage, "--target", "fixed:2", "--gain", "0.9"}), 1,
               {garbage + ":3", "malformed"});

  auto j = nlohmann::json::parse(text);
  j["weights"][0][0] = "x";
  const auto wrong = path("wrong.json");
  write_text(wrong, j.dump());
  expect_error(run_cli({"control", "--model", wrong, "--target", "fixed:2", "--gain", "0.9"}), 1,
               {wrong, "weights[0][0]"});
}

TEST_F(CliTest, ModelWhoseFeaturesDoNotMatchThePlant) {
  const auto model = path("m.json");
  ASSERT_EQ(run_cli({"train", "--out", model}).code, 0);
  expect_error(run_cli({"control", "--model", model, "--plant", "henon-mimo", "--target", "fixed:2",
                        "--gain", "0.9"}),
               1, {"--model '" + model + "'", "henon-mimo", "control_dim"});
  // Training flags cannot be combined with --model.
  const auto r = run_cli(
      {"control", "--model", model, "--points", "20", "--target", "fixed:2", "--gain", "0.9"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--points"), std::string::npos) << r.err;
}

TEST_F(CliTest, ControlWeightTooSmallToActThrough) {
  for (const char* g : {"g=0", "g=1e-12"}) {
    const auto out = path(std::string("run_") + g);
    expect_error(run_cli(fig4({"--param", g, "--out", out})), 1, {"W_u", "too small", g});
    EXPECT_FALSE(fs::exists(out)) << g;
  }
}

TEST_F(CliTest, RankDeficientTrainingWritesNothingAndKeepsAnExistingFile) {
  const auto model = path("m.json");
  expect_error(run_cli({"train", "--points", "3", "--out", model}), 1, {"rank 3", "7 features"});
  EXPECT_FALSE(fs::exists(model));
  write_text(model, "previous content\n");
  expect_error(run_cli({"train", "--points", "3", "--out", model}), 1, {"rank"});
  EXPECT_EQ(slurp(model), "previous content\n");
  // No temporary file is left behind either.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
  // control trains the same way and fails the same way, writing nothing.
  const auto out = path("run");
  expect_error(run_cli(fig4({"--points", "3", "--out", out})), 1, {"rank 3"});
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, AlphaAutoNeedsTestPoints) {
  const auto model = path("m.json");
  expect_error(run_cli({"train", "--alpha", "auto", "--test-points", "0", "--out", model}), 1,
               {"--alpha auto", "--test-points"});
  EXPECT_FALSE(fs::exists(model));
}

TEST_F(CliTest, OutputIntoAMissingDirectoryFailsCleanly) {
  const auto model = path("no/such/dir/m.json");
  expect_error(run_cli({"train", "--out", model}), 1, {model});
}

TEST_F(CliTest, BadInputLeavesExistingControlOutputUnchanged) {
  const auto out = path("run");
  ASSERT_EQ(run_cli(fig4({"--steps", "10", "--out", out})).code, 0);
  const std::string before = slurp(fs::path(out) / "summary.json");
  expect_error(run_cli(fig4({"--steps", "-1", "--out", out})), 1, {"--steps"});
  expect_error(run_cli({"control", "--target", "fixed:7", "--gain", "0.9", "--out", out}), 1,
               {"--target"});
  EXPECT_EQ(slurp(fs::path(out) / "summary.json"), before);
  // trajectory.csv, summary.json and the marker of a folder ngrc wrote.
  EXPECT_EQ(std::distance(fs::directory_iterator(out), fs::directory_iterator()), 3);
  EXPECT_TRUE(fs::is_regular_file(fs::path(out) / ".ngrc-output"));
}

// ---------------------------------------------------------------- help ------

TEST_F(CliTest, EverySubcommandHasHelp) {
  for (const char* cmd : {"orbits", "train", "control"}) {
    const auto r = run_cli({cmd, "--help"});
    EXPECT_EQ(r.code, 0) << cmd;
    EXPECT_NE(r.out.find(cmd), std::string::npos) << r.out;
  }
  const auto r = run_cli({"control", "--help"});
  for (const char* flag :
       {"--target", "--x0", "--start", "--gain", "--steps", "--noise", "--model-error", "--seed",
        "--out", "--json", "--train-noise", "--points", "--alpha", "--model", "Exit codes"}) {
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
  }
  EXPECT_NE(run_cli({"train", "--help"}).out.find("50 with --alpha auto"), std::string::npos);
}

// ---------------------------------------------------------------- orbits ----

TEST_F(CliTest, OrbitsPeriodOneGivesThePaperFixedPoints) {
  const auto j = json_of(run_cli({"orbits", "--period", "1", "--json"}));
  ASSERT_EQ(j["count"], 2);
  const auto& p1 = j["orbits"][0]["points"][0];
  const auto& p2 = j["orbits"][1]["points"][0];
  EXPECT_NEAR(p1[0].get<double>(), 0.63135, 5e-6);
  EXPECT_NEAR(p1[1].get<double>(), 0.18941, 5e-6);
  EXPECT_NEAR(p2[0].get<double>(), -1.13135, 5e-6);
  EXPECT_NEAR(p2[1].get<double>(), -0.33941, 5e-6);
  EXPECT_FALSE(j["orbits"][0]["stable"].get<bool>());
  EXPECT_FALSE(j["orbits"][1]["stable"].get<bool>());
  EXPECT_EQ(j["orbits"][0]["multipliers"].size(), 2u);
}

TEST_F(CliTest, OrbitsTableAndPeriodFour) {
  const auto r = run_cli({"orbits", "--period", "4"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("minimal period 4"), std::string::npos) << r.out;
  const auto j = json_of(run_cli({"orbits", "--period", "4", "--json"}));
  ASSERT_GE(j["count"].get<int>(), 1);
  EXPECT_EQ(j["orbits"][0]["points"].size(), 4u);
  EXPECT_LE(j["orbits"][0]["residual"].get<double>(), 1e-12);
  // Other parameters change the orbits: a = 1.2 moves the fixed points.
  const auto k = json_of(run_cli({"orbits", "--param", "a=1.2", "--json"}));
  EXPECT_EQ(k["parameters"]["a"], 1.2);
  const double x = k["orbits"][0]["points"][0][0].get<double>();
  EXPECT_NEAR(1.0 - 1.2 * x * x + 0.3 * x, x, 1e-12);
}

// ---------------------------------------------------------------- control ---

TEST_F(CliTest, FixedPointTaskWithGainPointNineTakes48Iterations) {
  const auto j = json_of(run_cli(fig4({"--json"})));
  EXPECT_EQ(j["status"], "ok");
  EXPECT_TRUE(j["diverged_at"].is_null());
  EXPECT_EQ(j["settled_at"], 48);
  const auto e = j["relative_error"].get<std::vector<double>>();
  ASSERT_EQ(e.size(), 151u);
  // Eq. 10: e_{i+1} = K e_i for a perfectly learned model.
  for (std::size_t i = 0; i < e.size(); ++i)
    EXPECT_NEAR(e[i], e[0] * std::pow(0.9, static_cast<double>(i)), 1e-11) << i;
  EXPECT_NEAR(e[0] * 1.13135, 1.7627, 1e-4);  // |x_0 - x_U2| = 1.7627 (Sec. VI B)
  EXPECT_TRUE(j["rmse"].is_number());
  EXPECT_EQ(j["feature_names"],
            (std::vector<std::string>{"u", "c", "x", "y", "x^2", "x*y", "y^2"}));
  EXPECT_EQ(j["weights"].size(), 1u);
  EXPECT_EQ(j["weights"][0].size(), 7u);
  EXPECT_EQ(j["gain"][0][0], 0.9);
  EXPECT_EQ(j["model"]["training"]["train_points"], 10);
}

TEST_F(CliTest, GainZeroReachesTheTargetInOneStep) {
  const auto j = json_of(
      run_cli({"control", "--target", "fixed:2", "--start", "fixed:1", "--gain", "0", "--json"}));
  EXPECT_LE(j["relative_error"][1].get<double>(), 1e-13);
  EXPECT_EQ(j["settled_at"], 1);
}

TEST_F(CliTest, PeriodFourTaskTakes50Iterations) {
  const auto j = json_of(
      run_cli({"control", "--target", "orbit:4", "--x0", "-1,0", "--gain", "0.9", "--json"}));
  EXPECT_EQ(j["settled_at"], 50);
  EXPECT_EQ(j["target"]["points"].size(), 4u);
  const auto k =
      json_of(run_cli({"control", "--target", "orbit:4", "--x0", "-1,0", "--gain", "0", "--json"}));
  EXPECT_LE(k["relative_error"][1].get<double>(), 1e-12);
}

TEST_F(CliTest, ArbitraryPlusMinusOnePointFiveTakes44Iterations) {
  const auto j = json_of(
      run_cli({"control", "--target", "seq:-1.5,1.5", "--x0", "0,0", "--gain", "0.9", "--json"}));
  EXPECT_EQ(j["settled_at"], 44);
  EXPECT_EQ(j["target"]["points"][0][0], -1.5);
}

TEST_F(CliTest, TargetFromCsvFileEqualsTheSameSequence) {
  const auto csv = path("target.csv");
  write_text(csv, "x_des\n# the two values of Fig. 7\n-1.5\n\n1.5\n");
  const auto f = json_of(
      run_cli({"control", "--target", "file:" + csv, "--x0", "0,0", "--gain", "0.9", "--json"}));
  const auto s = json_of(
      run_cli({"control", "--target", "seq:-1.5,1.5", "--x0", "0,0", "--gain", "0.9", "--json"}));
  EXPECT_EQ(f["relative_error"], s["relative_error"]);
  EXPECT_EQ(f["settled_at"], 44);
}

TEST_F(CliTest, TrainThenControlWithTheModelReproducesTheRun) {
  const auto model = path("m.json");
  const auto t = run_cli({"train", "--seed", "7", "--out", model, "--json"});
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.err.find("rank 7/7"), std::string::npos) << t.err;
  const auto report = nlohmann::json::parse(t.out);
  EXPECT_EQ(report["training"]["rank"], 7);
  EXPECT_EQ(report["training"]["seed"], 7);

  const auto direct = json_of(run_cli(fig4({"--seed", "7", "--json"})));
  const auto loaded = json_of(run_cli(fig4({"--seed", "7", "--model", model, "--json"})));
  EXPECT_EQ(direct["relative_error"], loaded["relative_error"]);
  EXPECT_EQ(direct["weights"], loaded["weights"]);
  EXPECT_EQ(direct["settled_at"], 48);
  EXPECT_EQ(loaded["model"]["source"], model);

  // A model trained on other parameters controls that plant by default.
  const auto other = path("a12.json");
  ASSERT_EQ(run_cli({"train", "--param", "a=1.2", "--out", other}).code, 0);
  const auto j = json_of(run_cli(fig4({"--model", other, "--json"})));
  EXPECT_EQ(j["plant"]["parameters"]["a"], 1.2);
  EXPECT_EQ(j["settled_at"], 48);
}

TEST_F(CliTest, OutDirectoryHoldsTrajectoryAndSummary) {
  const auto out = path("new/run");  // created, parents included
  const auto r = run_cli(fig4({"--out", out, "--json"}));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto summary = nlohmann::json::parse(slurp(fs::path(out) / "summary.json"));
  EXPECT_EQ(summary, nlohmann::json::parse(r.out));

  std::istringstream csv(slurp(fs::path(out) / "trajectory.csv"));
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(line, "iteration,x,y,u,x_des,relative_error");
  std::vector<std::vector<std::string>> rows;
  while (std::getline(csv, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    rows.push_back(cells);
  }
  ASSERT_EQ(rows.size(), 151u);
  const auto e = summary["relative_error"].get<std::vector<double>>();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), 6u) << i;
    EXPECT_EQ(std::stoi(rows[i][0]), static_cast<int>(i));
    // Round-trip exact numbers.
    EXPECT_EQ(ngrc::parse_finite_double(rows[i][5], "csv"), e[i]) << i;
    if (i + 1 < rows.size()) {
      EXPECT_FALSE(rows[i][3].empty()) << i;
      (void)ngrc::parse_finite_double(rows[i][3], "u");
    }
  }
  EXPECT_TRUE(rows.back()[3].empty());  // no u after the last state
  EXPECT_EQ(ngrc::parse_finite_double(rows[0][1], "x"), summary["x0"][0].get<double>());
  EXPECT_EQ(ngrc::parse_finite_double(rows[0][4], "x_des"),
            summary["target"]["points"][0][0].get<double>());
}

TEST_F(CliTest, HumanSummaryGoesToStderrAndStdoutStaysEmpty) {
  const auto r = run_cli(fig4({}));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find("iteration 48"), std::string::npos) << r.err;
}

TEST_F(CliTest, DivergedRunIsAResultNotAnError) {
  const auto out = path("run");
  const auto j = json_of(run_cli(fig4({"--out", out, "--json"}, "1.5")));
  EXPECT_EQ(j["status"], "diverged");
  ASSERT_TRUE(j["diverged_at"].is_number());
  const int at = j["diverged_at"].get<int>();
  EXPECT_GT(at, 1);
  EXPECT_LT(at, 150);
  EXPECT_EQ(j["relative_error"].size(), static_cast<std::size_t>(at));
  EXPECT_TRUE(j["rmse"].is_null());
  const std::string csv = slurp(fs::path(out) / "trajectory.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), at + 1);  // header + iterations 0..at-1
  EXPECT_EQ(csv.find("nan"), std::string::npos);
  EXPECT_EQ(csv.find("inf"), std::string::npos);
}

TEST_F(CliTest, ShortRunHasNoRmseAndNoiseAndModelErrorAreSeeded) {
  const auto s = json_of(run_cli(fig4({"--steps", "20", "--json"})));
  EXPECT_TRUE(s["rmse"].is_null());
  EXPECT_EQ(s["relative_error"].size(), 21u);

  const auto a =
      json_of(run_cli(fig4({"--noise", "1e-3", "--model-error", "1e-3", "--seed", "3", "--json"})));
  const auto b =
      json_of(run_cli(fig4({"--noise", "1e-3", "--model-error", "1e-3", "--seed", "3", "--json"})));
  const auto c =
      json_of(run_cli(fig4({"--noise", "1e-3", "--model-error", "1e-3", "--seed", "4", "--json"})));
  EXPECT_EQ(a["relative_error"], b["relative_error"]);
  EXPECT_NE(a["relative_error"], c["relative_error"]);
  EXPECT_NE(a["weights"], a["learned_weights"]);
  EXPECT_EQ(a["noise_sigma"], (std::vector<double>{1e-3, 1e-3}));
  EXPECT_EQ(a["status"], "ok");
  // With K = 0 the tracking error is the noise, so the RMSE is at the noise
  // level (Fig. 6, K -> 0).
  const auto n = json_of(run_cli(fig4({"--noise", "1e-3", "--json"}, "0")));
  EXPECT_GT(n["rmse"].get<double>(), 0.7e-3);
  EXPECT_LT(n["rmse"].get<double>(), 1.3e-3);

  // --model-error-keep-wu leaves W_u (the first weight) as learned.
  const auto k =
      json_of(run_cli(fig4({"--model-error", "1e-3", "--model-error-keep-wu", "--json"})));
  EXPECT_EQ(k["weights"][0][0], k["learned_weights"][0][0]);
  EXPECT_NE(k["weights"][0][1], k["learned_weights"][0][1]);
}

TEST_F(CliTest, TrainingAndFeatureFlagsReachTheModel) {
  const auto model = path("m.json");
  const auto r = run_cli({"train", "--alpha", "auto", "--noise", "1e-4", "--observe", "x", "--taps",
                          "2", "--orders", "2,3", "--out", model, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(model));
  EXPECT_EQ(j["training"]["alpha_mode"], "auto");
  EXPECT_EQ(j["training"]["test_points"], 50);
  EXPECT_EQ(j["training"]["noise_sigma"], (std::vector<double>{1e-4, 1e-4}));
  EXPECT_EQ(j["features"]["taps"], 2);
  EXPECT_EQ(j["feature_names"][2], "x");
  EXPECT_EQ(j["feature_names"][3], "x[-1]");

  // Partial observation with two taps: the P_U1 -> P_U2 task still takes 48.
  const auto p =
      json_of(run_cli(fig4({"--observe", "x", "--taps", "2", "--points", "20", "--json"})));
  EXPECT_EQ(p["settled_at"], 48);
}

TEST_F(CliTest, MimoPlantWithMatrixGain) {
  const auto j = json_of(run_cli({"control", "--plant", "henon-mimo", "--target", "seq:0.5,0.1",
                                  "--x0", "0,0", "--gain", "0.5,0.2;-0.1,0.3", "--json"}));
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["feature_names"][0], "u1");
  EXPECT_EQ(j["gain"][0][1], 0.2);
  EXPECT_LT(j["final_relative_error"].get<double>(), 1e-10);
  expect_error(
      run_cli({"control", "--plant", "henon-mimo", "--target", "seq:0.5,0.1", "--gain", "0.5,0.2"}),
      1, {"--gain", "square"});
}

// ------------------------------------------------- hostile command lines ----
// Each test below failed on the code before the layered library (issue 6).

std::string fig4_toml() {
  return std::string(NGRC_SOURCE_DIR) + "/apps/paper/figures/fig4.toml";
}

// The folders beside `dir` whose name starts with "<name of dir>.tmp-".
std::vector<fs::path> temporaries_of(const fs::path& dir) {
  std::vector<fs::path> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir.parent_path(), ec)) {
    if (e.path().filename().string().rfind(dir.filename().string() + ".tmp-", 0) == 0)
      found.push_back(e.path());
  }
  return found;
}

TEST_F(CliTest, EverySubcommandRefusesTheSameMalformedNumbersWithOneMessage) {
  const auto model = path("m.json");
  const auto out = path("r");
  // (arguments before the flag, flag, arguments after)
  struct Case {
    std::vector<std::string> args;
    std::string flag;
  };
  const std::vector<Case> cases{
      {{"orbits"}, "--period"},
      {{"orbits"}, "--starts"},
      {{"train", "--out", model}, "--points"},
      {{"train", "--out", model}, "--test-points"},
      {{"train", "--out", model}, "--seed"},
      {{"train", "--out", model}, "--taps"},
      {{"train", "--out", model}, "--skip"},
      {{"train", "--out", model}, "--orders"},
      {{"train", "--out", model}, "--sigma-u"},
      {{"train", "--out", model}, "--noise"},
      {{"train", "--out", model}, "--alpha"},
      {fig4({}), "--steps"},
      {fig4({}), "--seed"},
      {fig4({}), "--noise"},
      {fig4({}), "--train-noise"},
      {fig4({}), "--model-error"},
      {fig4({}), "--divergence-bound"},
      {{"reproduce", "--out", out, "--only", "nosuchfig"}, "--seed"},
      {{"reproduce", "--out", out, "--only", "nosuchfig"}, "--trials"},
      {{"reproduce", "--out", out, "--only", "nosuchfig"}, "--threads"},
      {{"run", "no-such-file.toml", "--out", out}, "--seed"},
      {{"run", "no-such-file.toml", "--out", out}, "--trials"},
      {{"run", "no-such-file.toml", "--out", out}, "--threads"},
  };
  for (const auto& c : cases) {
    for (const std::string bad : {"nan", "inf", "+-1", "+1", "0x10", "1x", "1 ", "", "-1e999"}) {
      auto args = c.args;
      args.push_back(c.flag);
      args.push_back(bad);
      const auto r = run_cli(args);
      SCOPED_TRACE(c.flag + " '" + bad + "'");
      expect_error(r, 1, {c.flag + ": '" + bad + "' is not "});
    }
  }
  EXPECT_FALSE(fs::exists(model));
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, SeedMinusOneIsRefusedNotReadAs2To64MinusOne) {
  const auto out = path("r");
  const std::string message = "--seed: '-1' is not an integer in 0..18446744073709551615";
  expect_error(run_cli({"reproduce", "--seed", "-1", "--only", "fig4", "--out", out}), 1,
               {message});
  expect_error(run_cli({"run", fig4_toml(), "--seed", "-1", "--out", out}), 1, {message});
  expect_error(run_cli({"train", "--seed", "-1", "--out", path("m.json")}), 1, {message});
  expect_error(run_cli(fig4({"--seed", "-1"})), 1, {message});
  EXPECT_FALSE(fs::exists(out));
  // The largest seed is accepted.
  EXPECT_EQ(run_cli(fig4({"--seed", "18446744073709551615", "--steps", "5"})).code, 0);
  expect_error(run_cli(fig4({"--seed", "18446744073709551616"})), 1,
               {"--seed: '18446744073709551616' is not an integer"});
}

TEST_F(CliTest, ThreadsHaveAnUpperBoundAndLeaveNoTemporary) {
  const auto out = path("r");
  for (const std::string n : {"1073741824", "100000000", "1025", "-1"}) {
    expect_error(
        run_cli({"reproduce", "--only", "fig4", "--no-render", "--threads", n, "--out", out}), 1,
        {"--threads: '" + n + "' is not an integer in 0..1024"});
    expect_error(run_cli({"run", fig4_toml(), "--no-render", "--threads", n, "--out", out}), 1,
                 {"--threads: '" + n + "'"});
    expect_error(run_cli({"train", "--threads", n, "--out", path("m.json")}), 1,
                 {"--threads: '" + n + "' is not an integer in 0..1024"});
    expect_error(run_cli(fig4({"--threads", n})), 1, {"--threads: '" + n + "'"});
  }
  EXPECT_FALSE(fs::exists(path("m.json")));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(temporaries_of(out).empty());
  EXPECT_NE(run_cli({"reproduce", "--help"}).out.find("0..1024"), std::string::npos);
  EXPECT_NE(run_cli({"run", "--help"}).out.find("0..1024"), std::string::npos);
}

// A design of 2^20 values or more is fitted in chunks of rows on --threads
// threads: 21 features x 60000 samples (Lorenz-63, orders 2 and 3) is 4
// chunks, and every thread count writes the same model, byte for byte.
TEST_F(CliTest, TrainThreadsWriteTheSameModel) {
  std::string first;
  for (const std::string n : {"1", "2", "3"}) {
    const auto model = path("m" + n + ".json");
    const auto r = run_cli({"train", "--plant", "lorenz63", "--orders", "2,3", "--points", "60000",
                            "--sigma-u", "1", "--threads", n, "--out", model});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("rank 21/21"), std::string::npos) << r.err;
    const std::string text = slurp(model);
    if (first.empty()) first = text;
    EXPECT_EQ(text, first) << n;
  }
  // Without training (--model) the flag is refused like every training flag.
  const auto r = run_cli({"control", "--model", path("m1.json"), "--plant", "lorenz63", "--threads",
                          "2", "--target", "fixed:1", "--gain", "0.5"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--threads"), std::string::npos) << r.err;
}

TEST_F(CliTest, EmptyModelOutAndOnlyAreRefused) {
  expect_error(run_cli(fig4({"--model", ""})), 1, {"--model", "empty"});
  expect_error(run_cli(fig4({"--out", ""})), 1, {"--out", "empty"});
  expect_error(run_cli({"train", "--out", ""}), 1, {"--out", "empty"});
  const auto out = path("r");
  for (const std::string only : {"", ",", "fig4,", "fig4,,fig2", " "}) {
    expect_error(run_cli({"reproduce", "--only", only, "--out", out}), 1,
                 {"--only: '" + only + "'", "empty figure name"});
  }
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, EverySizeFlagHasACapNamedInItsMessage) {
  const auto model = path("m.json");
  expect_error(run_cli({"train", "--test-points", "2147483647", "--out", model}), 1,
               {"--test-points: '2147483647' is not an integer in 0..10000000"});
  expect_error(run_cli({"train", "--points", "2147483647", "--out", model}), 1,
               {"--points: '2147483647' is not an integer in 1..10000000"});
  expect_error(run_cli({"train", "--taps", "2147483647", "--out", model}), 1, {"--taps"});
  expect_error(run_cli({"train", "--orders", "2,99", "--out", model}), 1,
               {"--orders: '99' is not an integer in 2..8"});
  expect_error(run_cli({"train", "--orders", "2,,3", "--out", model}), 1,
               {"--orders: '' is not an integer in 2..8"});
  expect_error(run_cli({"train", "--noise", "1e-3,", "--out", model}), 1,
               {"--noise: '' is not a finite number >= 0"});
  // Within the caps of each flag, but too large a dataset together: refused
  // before any allocation, naming what is too large.
  const auto big = run_cli({"train", "--points", "10000000", "--test-points", "10000000", "--taps",
                            "20", "--out", model});
  EXPECT_EQ(big.code, 1) << big.err;
  EXPECT_EQ(big.err.find("bad_alloc"), std::string::npos) << big.err;
  EXPECT_FALSE(fs::exists(model));
  expect_error(run_cli(fig4({"--steps", "10000001"})), 1,
               {"--steps: '10000001' is not an integer in 0..10000000"});
  expect_error(run_cli({"orbits", "--starts", "2147483647"}), 1,
               {"--starts: '2147483647' is not an integer in 1..1000000"});
  expect_error(run_cli({"orbits", "--period", "65"}), 1,
               {"--period: '65' is not an integer in 1..64"});
  const auto out = path("r");
  expect_error(run_cli({"reproduce", "--trials", "1000001", "--out", out}), 1,
               {"--trials: '1000001' is not an integer in 1..1000000"});
  expect_error(run_cli({"run", fig4_toml(), "--trials", "2147483648", "--out", out}), 1,
               {"--trials: '2147483648'"});
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, TrainOutRefusesASymlinkADeviceAndADirectory) {
  const auto target = path("precious.txt");
  write_text(target, "keep me\n");
  const auto link = path("link.json");
  fs::create_symlink(target, link);
  expect_error(run_cli({"train", "--out", link}), 1,
               {"--out '" + link + "'", "not a regular file"});
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(slurp(target), "keep me\n");

  expect_error(run_cli({"train", "--out", "/dev/null"}), 1, {"'/dev/null'", "not a regular file"});
  EXPECT_TRUE(fs::is_character_file("/dev/null"));

  const auto folder = path("folder");
  fs::create_directory(folder);
  expect_error(run_cli({"train", "--out", folder}), 1, {"not a regular file"});
  EXPECT_TRUE(fs::is_directory(folder));
  // A regular file is replaced (atomically), as before.
  const auto model = path("m.json");
  write_text(model, "old\n");
  ASSERT_EQ(run_cli({"train", "--out", model}).code, 0);
  EXPECT_NE(slurp(model), "old\n");
}

TEST_F(CliTest, ControlSummaryFinalStateIsTheLastTrajectoryRow) {
  const auto out = path("run");
  const auto r = run_cli(fig4({"--out", out, "--json"}));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  // The last row (u is empty there: no control after the last state).
  std::istringstream lines(slurp(fs::path(out) / "trajectory.csv"));
  std::string header;
  std::string line;
  std::string last;
  ASSERT_TRUE(std::getline(lines, header));
  EXPECT_EQ(header, "iteration,x,y,u,x_des,relative_error");
  while (std::getline(lines, line)) last = line;
  const auto cells = ngrc::split(last, ',');
  ASSERT_EQ(cells.size(), 6u) << last;
  EXPECT_EQ(cells[0], "150");
  const double x = ngrc::parse_finite_double(cells[1], "x");
  const double y = ngrc::parse_finite_double(cells[2], "y");
  ASSERT_EQ(summary["final_state"].size(), 2u);
  EXPECT_EQ(summary["final_state"][0].get<double>(), x);
  EXPECT_EQ(summary["final_state"][1].get<double>(), y);
  // At P_U2 (Sec. VI B): y = b x = -0.33941, not the start's 0.18941.
  EXPECT_NEAR(y, -0.33941, 5e-6);
  EXPECT_EQ(summary["final_output"][0].get<double>(), x);
  EXPECT_EQ(summary["steps"], 150);
}

TEST_F(CliTest, ControlOutIsWrittenAsOneUnitAndRefusesForeignFolders) {
  const auto out = path("run");
  ASSERT_EQ(run_cli(fig4({"--steps", "10", "--out", out})).code, 0);
  EXPECT_TRUE(fs::is_regular_file(fs::path(out) / ".ngrc-output"));
  EXPECT_TRUE(temporaries_of(out).empty());
  // Re-running replaces a folder ngrc wrote.
  ASSERT_EQ(run_cli(fig4({"--steps", "20", "--out", out})).code, 0);
  EXPECT_EQ(nlohmann::json::parse(slurp(fs::path(out) / "summary.json"))["steps"], 20);

  // A folder that ngrc did not write is never replaced.
  const auto mine = path("mine");
  fs::create_directory(mine);
  write_text(fs::path(mine) / "notes.txt", "mine\n");
  expect_error(run_cli(fig4({"--out", mine})), 1, {"--out", "not written by ngrc"});
  EXPECT_EQ(slurp(fs::path(mine) / "notes.txt"), "mine\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(mine), fs::directory_iterator()), 1);
  EXPECT_TRUE(temporaries_of(mine).empty());

  // A temporary left by a killed run (its marker's pid is gone) is removed by
  // the next run beside it.
  const fs::path stale = fs::path(out).string() + ".tmp-killed";
  fs::create_directory(stale);
  write_text(stale / ".ngrc-output", "ngrc-output\npid 999999999\n");
  write_text(stale / "trajectory.csv", "partial\n");
  ASSERT_EQ(run_cli(fig4({"--steps", "5", "--out", out})).code, 0);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(temporaries_of(out).empty());
}

TEST_F(CliTest, ControlWithAModelUsesItsPlantOrRefusesAModelWithoutOne) {
  const auto model = path("m.json");
  ASSERT_EQ(run_cli({"train", "--plant", "henon-mimo", "--out", model}).code, 0);
  // No --plant: the plant the model records (henon-mimo, two controls).
  const auto j = json_of(run_cli({"control", "--model", model, "--target", "seq:0.5,0.1", "--x0",
                                  "0,0", "--gain", "0.5", "--json"}));
  EXPECT_EQ(j["plant"]["name"], "henon-mimo");

  auto doc = nlohmann::json::parse(slurp(model));
  doc["training"].erase("plant");
  doc["training"].erase("plant_parameters");
  const auto anonymous = path("anonymous.json");
  write_text(anonymous, doc.dump(2));
  expect_error(run_cli({"control", "--model", anonymous, "--target", "seq:0.5,0.1", "--x0", "0,0",
                        "--gain", "0.5"}),
               1, {"--model '" + anonymous + "'", "records no plant", "--plant"});
  // Naming the plant makes it usable.
  EXPECT_EQ(run_cli({"control", "--model", anonymous, "--plant", "henon-mimo", "--target",
                     "seq:0.5,0.1", "--x0", "0,0", "--gain", "0.5"})
                .code,
            0);
}

TEST_F(CliTest, TargetStartAndGainErrorsNameTheFlagAndText) {
  expect_error(run_cli({"control", "--target", "orbit:65", "--gain", "0.9"}), 1,
               {"--target 'orbit:65': "});
  const auto r = run_cli({"control", "--target", "orbit:65", "--gain", "0.9"});
  EXPECT_EQ(r.err.find("orbits:"), std::string::npos) << r.err;
  expect_error(run_cli({"control", "--target", "fixed:2", "--start", "fixed:0", "--gain", "0.9"}),
               1, {"--start 'fixed:0'"});
  expect_error(run_cli({"control", "--target", "fixed:2", "--gain", "0x1"}), 1, {"--gain"});
}

TEST_F(CliTest, RunJsonRecordsTheCommandThatReproducesTheRun) {
  const auto out = path("with space");
  const std::vector<std::string> args{"run",    fig4_toml(), "--no-render", "--set", "steps=60",
                                      "--seed", "5",         "--out",       out};
  const auto r = run_cli(args);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto run = nlohmann::json::parse(slurp(fs::path(out) / "run.json"));
  std::vector<const char*> argv{"ngrc"};
  for (const auto& a : args) argv.push_back(a.c_str());
  EXPECT_EQ(run["command_line"],
            ngrc::cli::shell_command_line(static_cast<int>(argv.size()), argv.data()));
  EXPECT_NE(run["command_line"].get<std::string>().find("--out '" + out + "'"), std::string::npos)
      << run["command_line"];
}

TEST(ShellCommandLine, QuotesOnlyWhatAShellWouldSplitOrExpand) {
  const char* argv[] = {"/usr/bin/ngrc", "run",   "a.toml", "--set",
                        "name=\"x y\"",  "--out", "it's",   ""};
  EXPECT_EQ(ngrc::cli::shell_command_line(8, argv),
            "ngrc run a.toml --set 'name=\"x y\"' --out 'it'\\''s' ''");
}

TEST_F(CliTest, SigtermStopsAReproductionAndRemovesItsTemporary) {
  const auto out = path("r");
  // A run far longer than the time it takes to see its temporary folder: the
  // signal always arrives while it runs (fig7: 105 grid points x 10^4 trials).
  std::atomic<bool> done{false};
  std::thread killer([&] {
    while (!done.load()) {
      if (!temporaries_of(out).empty()) {
        ::kill(::getpid(), SIGTERM);
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  const auto r = run_cli({"run", std::string(NGRC_SOURCE_DIR) + "/apps/paper/figures/fig7.toml",
                          "--no-render", "--threads", "1", "--trials", "10000", "--out", out});
  done.store(true);
  killer.join();
  EXPECT_EQ(r.code, 128 + SIGTERM) << r.err;
  EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(temporaries_of(out).empty());
}

// ------------------------------------------ training data and quality ----
// Issue 7: segments, collinear features, one-step NRMSE.

// The Lozi map: piecewise linear, so the default monomial features cannot
// represent it.
std::string lozi_plant() {
  return "lozi";
}

std::size_t count_of(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (auto at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

// Regression: "--points 150" failed with "100001 trajectories escaped" at the
// paper's sigma_u = 0.1; an escape now ends a segment and keeps its data.
TEST_F(CliTest, LongTrainingSetsWorkAndThePapersRuleIsAFlag) {
  const auto model = path("m.json");
  const auto r = run_cli({"train", "--points", "150", "--out", model, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GT(json_of(r)["training"]["restarts"].get<int>(), 0);
  EXPECT_EQ(count_of(r.err, "warning"), 0U) << r.err;
  // The paper's rule gives up after 1e5 escapes. The restarts until one
  // trajectory of M points stays in the region are geometric, with mean 47,
  // 2516, 80585 for M = 50, 100, 150 (measured over 60, 60, 30 seeds): at M =
  // 150 a kept trajectory within 1e5 restarts has probability 71 % (the polar
  // stream failed there by chance). The mean grows by >= 32 per 50 points, so
  // at M = 300 it is >= 2.6e9 and P(no error) <= 1e5 / 2.6e9 ~ 4e-5.
  expect_error(
      run_cli({"train", "--points", "300", "--on-escape", "discard", "--out", path("d.json")}), 1,
      {"100001 trajectories escaped"});
}

TEST_F(CliTest, RankDeficiencyNamesTheCollinearFeatures) {
  const auto model = path("m.json");
  const auto r = run_cli({"train", "--taps", "2", "--points", "100", "--out", model});
  expect_error(r, 1, {"collinear", "y = 0.3 * x[-1]", "16 features"});
  EXPECT_EQ(r.err.find("use at least"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(model));
  // Too few points is still named as such.
  expect_error(run_cli({"train", "--points", "5", "--out", model}), 1,
               {"only 5 training points", "use at least 7 points"});
}

TEST_F(CliTest, TrainReportsNrmseAndWarnsOnceWhenTheFeaturesMissATerm) {
  const std::string lozi_name = lozi_plant();
  const auto model = path("m.json");
  const auto lozi = run_cli({"train", "--plant", lozi_name, "--points", "200", "--test-points",
                             "200", "--out", model, "--json"});
  ASSERT_EQ(lozi.code, 0) << lozi.err;
  EXPECT_EQ(count_of(lozi.err, "ngrc: warning: "), 1U) << lozi.err;
  EXPECT_NE(lozi.err.find("do not represent the system"), std::string::npos) << lozi.err;
  const auto j = json_of(lozi);
  EXPECT_GT(j["training"]["test_nrmse"].get<double>(), 0.05);
  EXPECT_EQ(j["nrmse"]["test"].size(), 1U);
  EXPECT_TRUE(j["warning"].is_string());
  EXPECT_TRUE(fs::exists(model));  // a warning, not an error
  // The threshold is a flag.
  const auto lenient = run_cli({"train", "--plant", lozi_name, "--points", "200", "--test-points",
                                "200", "--nrmse-warn", "1", "--out", model});
  ASSERT_EQ(lenient.code, 0) << lenient.err;
  EXPECT_EQ(count_of(lenient.err, "warning"), 0U) << lenient.err;
  // Henon with the paper's features, clean or with process noise: no warning.
  for (const std::string noise : {"0", "1e-2"}) {
    const auto henon = run_cli(
        {"train", "--points", "30", "--test-points", "200", "--noise", noise, "--out", model});
    ASSERT_EQ(henon.code, 0) << henon.err;
    EXPECT_NE(henon.err.find("test nrmse"), std::string::npos) << henon.err;
    EXPECT_EQ(count_of(henon.err, "warning"), 0U) << henon.err;
  }
}

TEST_F(CliTest, BadBoxOrEscapeActionNamesTheFlagAndValue) {
  const auto model = path("m.json");
  expect_error(run_cli({"train", "--box-lower", "-1", "--box-upper", "1", "--out", model}), 1,
               {"--box-lower", "needs 2 values", "got 1"});
  expect_error(run_cli({"train", "--box-lower", "-1,1", "--box-upper", "1,0.5", "--out", model}), 1,
               {"--box-lower must be below --box-upper", "1 >= 0.5", "for y"});
  expect_error(run_cli({"train", "--box-upper", "1,1", "--out", model}), 1,
               {"--box-lower and --box-upper go together"});
  expect_error(run_cli({"train", "--on-escape", "drop", "--out", model}), 1,
               {"--on-escape", "'drop'", "segment", "discard"});
  EXPECT_FALSE(fs::exists(model));
  // In an experiment file the key is named.
  const auto r = run_cli({"run", fig4_toml(), "--no-render", "--set", "training.on_escape=\"drop\"",
                          "--out", path("r")});
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("on_escape"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("drop"), std::string::npos) << r.err;
  std::string toml = slurp(fig4_toml());
  const std::string key = "on_escape = \"discard\"";
  ASSERT_NE(toml.find(key), std::string::npos);
  toml.replace(toml.find(key), key.size(),
               key + "\nbox_lower = [0.0, 0.0]\nbox_upper = [1.0, 0.0]");
  write_text(path("box.toml"), toml);
  const auto box = run_cli({"run", path("box.toml"), "--no-render", "--out", path("r")});
  EXPECT_EQ(box.code, 1);
  EXPECT_NE(box.err.find("box_lower must be below box_upper"), std::string::npos) << box.err;
  EXPECT_NE(box.err.find("0 >= 0 for component 1 (y)"), std::string::npos) << box.err;
  // A valid box reaches the training.
  const auto ok = run_cli({"train", "--box-lower", "-0.5,-0.2", "--box-upper", "0.6,0.25",
                           "--points", "50", "--out", model});
  EXPECT_EQ(ok.code, 0) << ok.err;
}

// ---------------------------------------------------- plants from equations --

// Henon as --map equations ("x = 1 - a*x^2 + y + u", "y = b*x").
std::vector<std::string> henon_map_flags(const std::string& x_equation = "x = 1 - a*x^2 + y + u") {
  return {"--map", x_equation, "--map", "y = b*x", "--param", "a=1.4", "--param", "b=0.3"};
}

std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Acceptance (issue 7): Henon given as --map equations, trained with `train`
// and controlled from the model file alone (the model records the
// equations), reaches the built-in's 48 iterations for P_U1 -> P_U2 at
// K = 0.9. Its training starts come from [-1, 1]^2, the built-in's from the
// trapping polygon, so the weights agree to rounding; with the same box and
// the equation written in the built-in's order (a*x*x) every bit agrees.
TEST_F(CliTest, HenonAsMapEquationsTrainsAndControlsAsTheBuiltIn) {
  const auto model = path("m.json");
  const auto t = run_cli(concat({"train", "--out", model, "--json"}, henon_map_flags()));
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.err.find("rank 7/7"), std::string::npos) << t.err;
  const auto doc = nlohmann::json::parse(slurp(model));
  EXPECT_EQ(doc["training"]["plant_equations"],
            (std::vector<std::string>{"x = 1 - a*x^2 + y + u", "y = b*x"}));
  EXPECT_EQ(doc["training"]["plant_parameters"]["a"], 1.4);

  // No --plant and no --map: the model's equations are rebuilt.
  const auto loaded = json_of(run_cli(fig4({"--model", model, "--json"})));
  EXPECT_EQ(loaded["status"], "ok");
  EXPECT_EQ(loaded["settled_at"], 48);
  EXPECT_EQ(loaded["plant"]["name"], "map");
  EXPECT_EQ(loaded["plant"]["equations"], doc["training"]["plant_equations"]);
  const auto builtin = json_of(run_cli(fig4({"--json"})));
  ASSERT_EQ(builtin["settled_at"], 48);
  EXPECT_EQ(loaded["feature_names"], builtin["feature_names"]);
  const auto w = loaded["weights"][0].get<std::vector<double>>();
  const auto w_builtin = builtin["weights"][0].get<std::vector<double>>();
  ASSERT_EQ(w.size(), w_builtin.size());
  for (std::size_t k = 0; k < w.size(); ++k) EXPECT_NEAR(w[k], w_builtin[k], 1e-12) << k;

  // Training and control in one command, with the other two tasks' counts.
  EXPECT_EQ(json_of(run_cli(concat(fig4({"--json"}), henon_map_flags())))["settled_at"], 48);
  EXPECT_EQ(json_of(run_cli(concat(
                {"control", "--target", "orbit:4", "--x0", "-1,0", "--gain", "0.9", "--json"},
                henon_map_flags())))["settled_at"],
            50);
  EXPECT_EQ(json_of(run_cli(concat(
                {"control", "--target", "seq:-1.5,1.5", "--x0", "0,0", "--gain", "0.9", "--json"},
                henon_map_flags())))["settled_at"],
            44);

  // The same box for both and the built-in's operation order: identical
  // weights, and on a task whose start and target do not come from the orbit
  // search (which starts from each plant's own region), an identical run.
  const std::vector<std::string> box{"--box-lower", "-1.33,-0.5", "--box-upper", "1.32,0.42"};
  const std::vector<std::string> seq{"control", "--target", "seq:-1.5,1.5", "--x0",
                                     "0,0",     "--gain",   "0.9",          "--json"};
  const auto same_box =
      json_of(run_cli(concat(concat(seq, box), henon_map_flags("x = 1 - a*x*x + y + u"))));
  const auto builtin_box = json_of(run_cli(concat(seq, box)));
  EXPECT_EQ(same_box["weights"], builtin_box["weights"]);
  EXPECT_EQ(same_box["relative_error"], builtin_box["relative_error"]);
  EXPECT_EQ(same_box["settled_at"], 44);

  // orbits finds the built-in's fixed points from the equations' box.
  const auto orbits = run_cli(concat({"orbits", "--period", "1", "--json"}, henon_map_flags()));
  ASSERT_EQ(orbits.code, 0) << orbits.err;
  const auto builtin_orbits = run_cli({"orbits", "--period", "1", "--json"});
  ASSERT_EQ(builtin_orbits.code, 0) << builtin_orbits.err;
  auto points = [](const CliResult& r) {
    auto j = nlohmann::json::parse(r.out);
    j.erase("plant");
    return j;
  };
  const auto a = points(orbits).dump();
  const auto b = points(builtin_orbits).dump();
  EXPECT_NE(a.find("0.631354"), std::string::npos) << a;
  EXPECT_NE(b.find("0.631354"), std::string::npos) << b;
}

// --flow equations, sampled with --dt/--substeps, are the built-in flow when
// written in its operation order; --dt is also the dt of a flow --plant.
TEST_F(CliTest, FlowEquationsWithDtAreTheBuiltInFlow) {
  const std::vector<std::string> lorenz{
      "--flow", "x = sigma*(y - x) + u", "--flow",  "y = x*(rho - z) - y",
      "--flow", "z = x*y - beta*z",      "--param", "sigma=10,rho=28,beta=2.6666666666666665"};
  const std::vector<std::string> task{
      "forecast", "--start", "17.67715816276679,12.931379185960404,43.91404334248268", "--json"};
  auto without_plant = [](nlohmann::json j) {
    j.erase("plant");  // the description: "flow (...)" or "lorenz63 (...)"
    return j;
  };
  const auto equations =
      json_of(run_cli(concat(concat(task, lorenz), {"--dt", "0.025", "--substeps", "2"})));
  const auto builtin =
      json_of(run_cli(concat(task, {"--plant", "lorenz63", "--param", "dt=0.025,substeps=2"})));
  const auto shorthand =
      json_of(run_cli(concat(task, {"--plant", "lorenz63", "--dt", "0.025", "--substeps", "2"})));
  ASSERT_EQ(builtin["status"], "ok") << builtin.dump();
  ASSERT_TRUE(builtin["nrmse"].is_number()) << builtin.dump();
  EXPECT_EQ(without_plant(equations), without_plant(builtin));
  EXPECT_EQ(shorthand, builtin);
  EXPECT_EQ(equations["dt"], 0.025);

  // The model of a flow records it; control --model rebuilds it.
  const auto model = path("flow.json");
  const auto t = run_cli(
      concat(concat({"train", "--points", "200", "--out", model}, lorenz), {"--dt", "0.01"}));
  ASSERT_EQ(t.code, 0) << t.err;
  const auto doc = nlohmann::json::parse(slurp(model));
  EXPECT_EQ(doc["training"]["plant_continuous_time"], true);
  EXPECT_EQ(doc["training"]["plant_parameters"]["dt"], 0.01);
  const auto c = json_of(run_cli({"control", "--model", model, "--target", "seq:1", "--x0",
                                  "1,1,20", "--gain", "0.5", "--steps", "20", "--json"}));
  EXPECT_EQ(c["plant"]["name"], "flow");
  EXPECT_EQ(c["plant"]["parameters"]["dt"], 0.01);
}

// Every bad input: exit != 0, one message naming the flag and, for an
// equation, which one and where; no model file, no results folder.
TEST_F(CliTest, BadEquationsNameTheFlagEquationAndPositionAndWriteNothing) {
  const auto model = path("m.json");
  const auto out = path("run");
  auto train = [&](std::vector<std::string> flags) {
    return run_cli(concat({"train", "--out", model}, flags));
  };
  auto control = [&](std::vector<std::string> flags) {
    return run_cli(concat(fig4({"--out", out}), flags));
  };
  for (const auto& run : {std::function<CliResult(std::vector<std::string>)>(train),
                          std::function<CliResult(std::vector<std::string>)>(control)}) {
    // A syntax error: muparser's message, the equation and the position.
    expect_error(run({"--map", "x = 1 - * x + u"}), 1,
                 {"--map equation 1 'x = 1 - * x + u': syntax error", "position 9"});
    // An unknown name, with the names that are known.
    expect_error(run({"--map", "x = y + u", "--map", "y = b*q", "--param", "b=0.3"}), 1,
                 {"--map equation 2 'y = b*q': unknown name 'q' at position 7",
                  "variables: x, y, u", "parameters: b"});
    // A state named twice.
    expect_error(run({"--map", "x = x + u", "--map", "x = 2*x"}), 1,
                 {"--map equation 2 'x = 2*x'", "the state 'x' is already named by equation 1"});
    // A control that appears in no equation.
    expect_error(run({"--map", "x = x + u2", "--map", "y = x"}), 1,
                 {"--map", "control u1 appears in no equation"});
    // dt <= 0, by --dt or by --param; and a flow without dt.
    expect_error(run({"--flow", "x = -x + u", "--dt", "0"}), 1, {"--dt", "'0'", "> 0"});
    expect_error(run({"--flow", "x = -x + u", "--dt", "-0.01"}), 1, {"--dt", "'-0.01'"});
    expect_error(run({"--flow", "x = -x + u", "--param", "dt=0"}), 1,
                 {"--flow", "dt must be > 0", "got 0"});
    expect_error(run({"--flow", "x = -x + u"}), 1, {"--flow", "--dt"});
    // The plant is a registry name or equations, never both.
    expect_error(run({"--map", "x = x + u", "--plant", "henon"}), 1,
                 {"--map and --plant cannot be combined"});
    expect_error(run({"--flow", "x = -x + u", "--dt", "0.1", "--plant", "lorenz63"}), 1,
                 {"--flow and --plant cannot be combined"});
    expect_error(run({"--map", "x = x + u", "--flow", "x = -x + u"}), 1,
                 {"--map and --flow cannot be combined"});
    // --dt and --substeps belong to flows, and say a parameter once.
    expect_error(run({"--map", "x = x + u", "--dt", "0.1"}), 1, {"--dt", "is a map"});
    expect_error(run({"--plant", "henon", "--substeps", "2"}), 1,
                 {"--substeps", "plant 'henon' is a map"});
    expect_error(run({"--flow", "x = -x + u", "--dt", "0.1", "--param", "dt=0.2"}), 1,
                 {"--dt and --param dt=... give the same parameter"});
    // A parameter no equation uses.
    expect_error(run({"--map", "x = x + u", "--param", "c=1"}), 1,
                 {"--map", "parameter 'c' is used in no equation"});
    EXPECT_FALSE(fs::exists(model));
    EXPECT_FALSE(fs::exists(out));
  }
  // A model's recorded equations may not be combined with --dt for a map.
  ASSERT_EQ(train(henon_map_flags()).code, 0);
  expect_error(run_cli(fig4({"--model", model, "--dt", "0.1", "--out", out})), 1,
               {"--model '" + model + "'", "--dt", "is a map"});
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, HelpDescribesEquationPlantsAndTheirRegion) {
  for (const std::string command : {"train", "control", "orbits", "forecast"}) {
    const auto r = run_cli({command, "--help"});
    ASSERT_EQ(r.code, 0) << command;
    for (const std::string flag : {"--map", "--flow", "--dt", "--substeps"}) {
      EXPECT_NE(r.out.find(flag), std::string::npos) << command << " " << flag;
    }
    EXPECT_NE(r.out.find("[-1, 1]"), std::string::npos) << command << r.out;
    const bool box = command != "forecast";
    EXPECT_EQ(r.out.find("set another with --box-lower/--box-upper") != std::string::npos, box)
        << command;
  }
}

// ---------------------------------------------------------------- plants ----

TEST_F(CliTest, PlantsListsEveryPlantWithItsParametersAndRegion) {
  const auto r = run_cli({"plants"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  const auto names = ngrc::plant_names();
  std::size_t at = 0;  // each plant's first line, in sorted order
  for (const auto& name : names) {
    const std::size_t found = ("\n" + r.out).find("\n" + name + ": ", at);
    EXPECT_NE(found, std::string::npos) << name << " (in order)\n" << r.out;
    if (found != std::string::npos) at = found + 1;
  }
  // Lozi: summary, states, controls and what they act on, parameters with
  // default, range and description, the region and the reference.
  const auto one = run_cli({"plants", "lozi"});
  ASSERT_EQ(one.code, 0) << one.err;
  EXPECT_EQ(one.out,
            "lozi: x' = 1 - a |x| + y + u,  y' = b x\n"
            "  time:       discrete (a map)\n"
            "  states:     x, y\n"
            "  controls:   u (u on x (additive))\n"
            "  parameters:\n"
            "    a          1.7          [-inf, inf]          slope of the tent |x|\n"
            "    b          0.5          [-inf, inf]          contraction\n"
            "  region:     box [-0.75, 0.8] x [-0.37, 0.4]\n"
            "  reference:  Lozi, J. Phys. Colloq. 39, C5-9 (1978): a = 1.7, b = 0.5\n");
  const auto logistic = run_cli({"plants", "logistic"});
  EXPECT_NE(logistic.out.find("    r          3.9          [0, 4]"), std::string::npos)
      << logistic.out;
  const auto henon = run_cli({"plants", "henon"});
  EXPECT_NE(henon.out.find("region:     polygon (-1.33, 0.42) (1.32, 0.133)"), std::string::npos)
      << henon.out;
}

TEST_F(CliTest, PlantsJsonHoldsTheSameDescription) {
  const auto all = json_of(run_cli({"plants", "--json"}));
  ASSERT_TRUE(all.is_array());
  EXPECT_EQ(all.size(), ngrc::plant_names().size());
  const auto j = json_of(run_cli({"plants", "logistic", "--json"}));
  EXPECT_EQ(j["name"], "logistic");
  EXPECT_EQ(j["time"], "discrete");
  EXPECT_EQ(j["states"], nlohmann::json::array({"x"}));
  EXPECT_EQ(j["controls"], nlohmann::json::array({"u"}));
  EXPECT_EQ(j["control_note"], "u on x (additive)");
  ASSERT_EQ(j["parameters"].size(), 1U);
  EXPECT_EQ(j["parameters"][0]["name"], "r");
  EXPECT_EQ(j["parameters"][0]["default"], 3.9);
  EXPECT_EQ(j["parameters"][0]["min"], 0.0);
  EXPECT_EQ(j["parameters"][0]["max"], 4.0);
  EXPECT_EQ(j["parameters"][0]["integer"], false);
  EXPECT_EQ(j["region"]["kind"], "box");
  EXPECT_EQ(j["region"]["lower"], nlohmann::json::array({0.0}));
  EXPECT_EQ(j["region"]["upper"], nlohmann::json::array({1.0}));
  EXPECT_NE(j["reference"].get<std::string>().find("May"), std::string::npos);
  const auto lozi = json_of(run_cli({"plants", "lozi", "--json"}));
  EXPECT_TRUE(lozi["parameters"][0]["min"].is_null()) << "unbounded: null";
  const auto henon = json_of(run_cli({"plants", "henon", "--json"}));
  EXPECT_EQ(henon["region"]["kind"], "polygon");
  EXPECT_EQ(henon["region"]["vertices"].size(), 4U);
}

TEST_F(CliTest, PlantsRefusesAnUnknownName) {
  expect_error(run_cli({"plants", "nope"}), 1,
               {"unknown plant 'nope'", "henon", "logistic", "lozi", "tinkerbell"});
  expect_error(run_cli({"plants", "nope", "--json"}), 1, {"unknown plant 'nope'"});
}

TEST_F(CliTest, OrbitsBoxFlagsMoveTheSearchAndAreChecked) {
  const auto all = json_of(run_cli({"orbits", "--starts", "16", "--json"}));
  EXPECT_EQ(all["count"], 2);
  // A box around P_U2 (widened by half its width on each side): P_U2 only.
  const auto u2 = json_of(run_cli(
      {"orbits", "--starts", "16", "--box-lower=-1.2,-0.4", "--box-upper=-1.05,-0.3", "--json"}));
  ASSERT_EQ(u2["count"], 1) << u2.dump();
  EXPECT_NEAR(u2["orbits"][0]["points"][0][0].get<double>(), -1.13135447708950, 1e-9);
  expect_error(run_cli({"orbits", "--box-lower=0,0"}), 1,
               {"--box-lower/--box-upper", "need 2 value(s) each", "got 2 and 0"});
  expect_error(run_cli({"orbits", "--box-lower=0,1", "--box-upper=1,1"}), 1,
               {"--box-lower/--box-upper", "box component 2", "lower 1 and upper 1"});
  expect_error(run_cli({"orbits", "--box-lower=0,nan", "--box-upper=1,1"}), 1,
               {"--box-lower", "'nan'"});
}

}  // namespace

namespace {

// ngrc forecast on the Henon map: --out writes the results folder; a list of
// alphas with --validation-time reports every alpha and the chosen one; bad
// input exits 1 with one message naming the flag and writes nothing.
TEST_F(CliTest, ForecastWritesItsFolderAndRefusesBadInput) {
  const std::vector<std::string> henon{"forecast", "--plant",        "henon", "--start",
                                       "0.1,0.1",  "--points",       "100",   "--warmup-time",
                                       "50",       "--horizon-time", "20"};
  const auto out = path("forecast");
  const auto r = run_cli(concat(
      henon, {"--alpha", "1e-10,1e-2", "--validation-time", "10", "--out", out, "--no-render"}));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const std::string f : {"forecast.csv", "summary.json", "run.json", "forecast.gp"}) {
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  }
  const std::string csv = slurp(fs::path(out) / "forecast.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "trial,step,time,x,x_forecast,y,y_forecast");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 21);  // header + 20 points
  const auto summary = nlohmann::json::parse(slurp(fs::path(out) / "summary.json"));
  EXPECT_EQ(summary["status"], "ok");
  ASSERT_EQ(summary["alphas"].size(), 2u);
  // The quadratic features hold the Henon map exactly: the smaller alpha
  // validates (and forecasts) far better and is chosen.
  EXPECT_EQ(summary["alpha"], 1e-10);
  EXPECT_LT(summary["alphas"][0]["validation_nrmse"].get<double>(),
            summary["alphas"][1]["validation_nrmse"].get<double>());
  EXPECT_EQ(summary["nrmse"], summary["alphas"][0]["nrmse"]);
  // W = 50, M = 100, V = 10: the validation forecast starts at 50 + 89 - 1
  // and ends at t0 - 2 = 147, before the test forecast's start 149.
  EXPECT_EQ(summary["validation_steps"], 10);
  EXPECT_EQ(summary["validation_start_index"], 138);
  EXPECT_EQ(summary["start_index"], 149);
  const auto run = nlohmann::json::parse(slurp(fs::path(out) / "run.json"));
  EXPECT_EQ(run["config"]["training"]["alpha"], nlohmann::json::array({1e-10, 1e-2}));
  EXPECT_EQ(run["config"]["training"]["validation_time"], 10.0);

  const auto bad = path("bad");
  auto refused = [&](std::vector<std::string> extra, std::vector<std::string> needles) {
    expect_error(run_cli(concat(concat(henon, extra), {"--out", bad})), 1, needles);
    EXPECT_FALSE(fs::exists(bad));
  };
  refused({"--alpha", "-1"}, {"--alpha", "'-1'", ">= 0"});
  refused({"--alpha", "1e-3,"}, {"--alpha", "''"});
  refused({"--alpha", "1e-3", "--validation-time", "1"},
          {"--validation-time", "at least 2 points"});
  refused({"--alpha", "1e-3", "--validation-time", "100"},
          {"--validation-time", "M - V - 1 = -1 of the 100 training samples"});
  // A plant whose own trajectory diverges has nothing to forecast.
  refused({"--param", "a=9"}, {"(data_diverged)", "henon left the finite numbers at step"});
}

}  // namespace
