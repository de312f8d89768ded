// ngrc export, in-process through ngrc::cli::run: every refusal gives one
// clear message, exit code 1 (2 for a bad command line) and writes nothing;
// a good run writes the header atomically. What the header computes is
// tests/export/c_export_header_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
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

// The folder holds only the model files the test wrote.
std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

class ExportCli : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = (dir_.path() / "henon.json").string();
    ASSERT_EQ(run_cli({"train", "--out", model_}).code, 0);
  }
  // Runs export with `args` and expects a refusal that names `fragment` and
  // leaves the folder as it was.
  void expect_refused(const std::vector<std::string>& args, const std::string& fragment,
                      int code = 1) {
    const auto before = listing(dir_.path());
    const CliResult r = run_cli(args);
    EXPECT_EQ(r.code, code) << r.err;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
    EXPECT_EQ(listing(dir_.path()), before) << r.err;
  }
  std::string out() const { return (dir_.path() / "ctl.h").string(); }

  ScratchDir dir_{"export_cli"};
  std::string model_;
};

TEST_F(ExportCli, WritesTheHeaderAndSaysSo) {
  const CliResult r = run_cli({"export", "--model", model_, "--gain", "0.9", "--out", out(),
                               "--prefix", "ctl", "--u-max", "2"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("ngrc: wrote " + out() + " (ctl_step: 2 state(s) in, 1 control(s) out"),
            std::string::npos)
      << r.err;
  const std::string h = slurp(out());
  EXPECT_EQ(h.rfind("/* ctl.h: ", 0), 0U);
  EXPECT_NE(h.find("Model:     " + model_), std::string::npos);
  EXPECT_NE(h.find("static inline int ctl_step("), std::string::npos);
  EXPECT_NE(h.find("static const double ctl_u_max[CTL_CONTROL_DIM] = {\n  2.0\n};"),
            std::string::npos);
  // The default prefix.
  ASSERT_EQ(run_cli({"export", "--model", model_, "--gain", "0.9", "--out", out()}).code, 0);
  EXPECT_NE(slurp(out()).find("static inline int ngrc_step("), std::string::npos);
}

TEST_F(ExportCli, RefusesAnOutFolderThatDoesNotExist) {
  expect_refused({"export", "--model", model_, "--gain", "0.9", "--out",
                  (dir_.path() / "missing" / "ctl.h").string()},
                 "does not exist");
}

TEST_F(ExportCli, RefusesABadGain) {
  expect_refused({"export", "--model", model_, "--gain", "0.5,0.1;0,0.3", "--out", out()},
                 "--gain");
  expect_refused({"export", "--model", model_, "--gain", "fast", "--out", out()}, "--gain");
  expect_refused({"export", "--model", model_, "--gain", "inf", "--out", out()}, "--gain");
}

// The Henon model's file, edited (no training keeps what these tests need).
std::string edited_model(const std::string& model, const fs::path& to,
                         const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json j = nlohmann::json::parse(slurp(model));
  edit(j);
  std::ofstream(to, std::ios::binary) << j.dump(2);
  return to.string();
}

TEST_F(ExportCli, RefusesAModelWithoutControls) {
  const std::string autonomous =
      edited_model(model_, dir_.path() / "autonomous.json", [](nlohmann::json& j) {
        j["features"]["control_dim"] = 0;
        j["feature_names"].erase(0);  // "u"
        j["weights"][0].erase(0);     // W_u
      });
  expect_refused({"export", "--model", autonomous, "--gain", "0.9", "--out", out()},
                 "no control inputs");
}

TEST_F(ExportCli, RefusesAnUnsupportedTermNamingIt) {
  // muparser folds sqrt(-1) to NaN, which has no exact C literal.
  const std::string bad =
      edited_model(model_, dir_.path() / "nan_term.json", [](nlohmann::json& j) {
        j["features"]["terms"] = {"x + sqrt(-1)"};
        j["feature_names"].push_back("x + sqrt(-1)");
        j["weights"][0].push_back(0.5);
      });
  expect_refused({"export", "--model", bad, "--gain", "0.9", "--out", out()},
                 "term 'x + sqrt(-1)': folds to a NaN constant");
}

TEST_F(ExportCli, RefusesBadLimitsAndPrefixes) {
  expect_refused({"export", "--model", model_, "--gain", "0.9", "--out", out(), "--u-min", "1",
                  "--u-max", "0"},
                 "--u-max");
  expect_refused({"export", "--model", model_, "--gain", "0.9", "--out", out(), "--u-rate", "0"},
                 "--u-rate", 1);
  expect_refused(
      {"export", "--model", model_, "--gain", "0.9", "--out", out(), "--prefix", "9lives"},
      "--prefix '9lives': must start with a letter");
}

TEST_F(ExportCli, RefusesAMissingModelAndMissingFlags) {
  expect_refused(
      {"export", "--model", (dir_.path() / "none.json").string(), "--gain", "0.9", "--out", out()},
      "none.json");
  expect_refused({"export", "--model", model_, "--out", out()}, "--gain", 2);
}

TEST_F(ExportCli, AnErrorLeavesAnExistingHeaderAsItWas) {
  ASSERT_EQ(run_cli({"export", "--model", model_, "--gain", "0.9", "--out", out()}).code, 0);
  const std::string before = slurp(out());
  const CliResult r =
      run_cli({"export", "--model", model_, "--gain", "0.9", "--out", out(), "--prefix", "a b"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(slurp(out()), before);
}

}  // namespace
