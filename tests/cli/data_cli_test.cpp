// `ngrc simulate` and `ngrc train --data`, in-process through ngrc::cli::run
// and once through the real binary (${NGRC_BINARY_DIR}/bin/ngrc): the round
// trip recovers the exact Henon weights, and every bad input is one clear
// error that writes nothing.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "cli/cli_runner.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/trajectory.hpp"
#include "test_helpers.hpp"

namespace fs = std::filesystem;

namespace {

// See data_train_test.cpp: an exact model fits to ~cond * eps ~ 1e-13.
constexpr double kExact = 1e-12;
// x' = 1 - a x^2 + y + u over (u, c, x, y, x^2, x*y, y^2).
const std::vector<double> kHenonWeights{1, 1, 0, 1, -1.4, 0, 0};
// With --observe x --taps 2, y_i = b x_{i-1}: over (u, c, x, x[-1], x^2,
// x*x[-1], x[-1]^2).
const std::vector<double> kHenonTapWeights{1, 1, 0, 0.3, -1.4, 0, 0};

using ngrc::test::CliResult;
using ngrc::test::run_cli;

// Single-quoted for /bin/sh.
std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs the real binary; its exit status, stderr in `err_file`.
int run_binary(const std::vector<std::string>& args, const fs::path& err_file) {
  std::string command = quoted(std::string(NGRC_BINARY_DIR) + "/bin/ngrc");
  for (const auto& a : args) command += " " + quoted(a);
  command += " >/dev/null 2>" + quoted(err_file.string());
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class DataCliTest : public ::testing::Test {
 protected:
  void SetUp() override { scratch_ = std::make_unique<ScratchDir>("data_cli_test"); }
  [[nodiscard]] std::string path(const std::string& name) const {
    return (scratch_->path() / name).string();
  }
  std::string write(const std::string& name, const std::string& text) const {
    return scratch_->write(name, text).string();
  }
  // The recording of the round trip: Henon, u ~ N(0, 0.1^2), two segments.
  std::string henon_csv() {
    const auto csv = path("henon.csv");
    const auto r = run_cli({"simulate", "--plant", "henon", "--steps", "300", "--segments", "2",
                            "--seed", "3", "--out", csv});
    EXPECT_EQ(r.code, 0) << r.err;
    return csv;
  }
  // Exit 1, one "ngrc: error:" line holding every needle, nothing on stdout,
  // and `out` not written.
  static void expect_refused(const CliResult& r, const std::vector<std::string>& needles,
                             const std::string& out) {
    EXPECT_EQ(r.code, 1) << r.err;
    const auto at = r.err.find("ngrc: error: ");
    ASSERT_NE(at, std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("ngrc: error: ", at + 1), std::string::npos) << r.err;
    for (const auto& n : needles) EXPECT_NE(r.err.find(n), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_FALSE(fs::exists(out)) << out;
  }
  std::unique_ptr<ScratchDir> scratch_;
};

std::vector<std::string> train_args(const std::vector<std::string>& data, const std::string& out,
                                    std::vector<std::string> extra = {}) {
  std::vector<std::string> args{"train"};
  for (const auto& d : data) {
    args.push_back("--data");
    args.push_back(d);
  }
  for (const auto& a :
       {"--controls", "u", "--observe", "x,y", "--outputs", "x", "--out", out.c_str()})
    args.emplace_back(a);
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

void expect_henon_weights(const ngrc::Model& m) {
  ASSERT_EQ(m.weights().cols(), 7);
  for (int c = 0; c < 7; ++c)
    EXPECT_NEAR(m.weights()(0, c), kHenonWeights[static_cast<std::size_t>(c)], kExact) << c;
}

TEST_F(DataCliTest, RoundTripInProcessRecoversTheExactHenonWeights) {
  const auto csv = henon_csv();
  const auto model = path("m.json");
  const auto r = run_cli(train_args({csv}, model, {"--test-points", "100", "--json"}));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto m = ngrc::Model::load(model);
  expect_henon_weights(m);
  EXPECT_EQ(m.feature_names(), (std::vector<std::string>{"u", "c", "x", "y", "x^2", "x*y", "y^2"}));
  ASSERT_TRUE(m.info().data.has_value());
  EXPECT_EQ(m.info().data->files, (std::vector<std::string>{csv}));
  EXPECT_EQ(m.info().data->observe, (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(m.info().test_points, 100);
  EXPECT_EQ(m.info().train_points, 500);  // 600 steps, 100 held out
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["plant"].is_null());
  EXPECT_EQ(j["training"]["data"]["controls"], nlohmann::json({"u"}));
  EXPECT_NE(r.err.find("500 points from"), std::string::npos) << r.err;
}

TEST_F(DataCliTest, RoundTripThroughTheBinaryRecoversTheExactHenonWeights) {
  const auto csv = path("bin.csv");
  const auto model = path("bin.json");
  const auto err = scratch_->path() / "err.txt";
  ASSERT_EQ(
      run_binary({"simulate", "--plant", "henon", "--steps", "500", "--seed", "8", "--out", csv},
                 err),
      0);
  ASSERT_EQ(run_binary(train_args({csv}, model), err), 0);
  expect_henon_weights(ngrc::Model::load(model));
}

TEST_F(DataCliTest, ADataModelControlsTheSimulatedHenonPlant) {
  const auto model = path("m.json");
  ASSERT_EQ(run_cli(train_args({henon_csv()}, model)).code, 0);
  // Without --plant the model names none; with it, the paper's task (Fig. 4)
  // settles at iteration 48 as with a simulated model.
  const std::vector<std::string> task{"--target", "fixed:2", "--start", "fixed:1",
                                      "--gain",   "0.9",     "--json"};
  std::vector<std::string> args{"control", "--model", model};
  args.insert(args.end(), task.begin(), task.end());
  const auto no_plant = run_cli(args);
  EXPECT_EQ(no_plant.code, 1);
  EXPECT_NE(no_plant.err.find("the model records no plant"), std::string::npos) << no_plant.err;
  args.insert(args.end(), {"--plant", "henon"});
  const auto r = run_cli(args);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["settled_at"], 48);
}

TEST_F(DataCliTest, TapsOverTwoFilesMatchASegmentColumn) {
  // Two segments in one file (the segment column) and the same two as files.
  const auto both = path("both.csv");
  ASSERT_EQ(run_cli({"simulate", "--steps", "80", "--segments", "2", "--sigma-u", "0.01", "--seed",
                     "5", "--out", both})
                .code,
            0);
  const auto t = ngrc::read_trajectory(both);
  ASSERT_EQ(t.segment_count(), 2);  // no escape
  std::vector<std::string> parts;
  for (int s = 0; s < 2; ++s) {
    ngrc::Trajectory part;
    part.columns = t.columns;
    part.values = t.values.middleRows(t.segment_begin(s), t.segment_end(s) - t.segment_begin(s));
    part.segment_starts = {0};
    part.segment_labels = {0};
    parts.push_back(path("part" + std::to_string(s) + ".csv"));
    ngrc::save_trajectory(parts.back(), part);
  }
  const std::vector<std::string> x_taps{"--taps", "2", "--json"};
  auto args_for = [&](const std::vector<std::string>& data, const std::string& out) {
    auto args = train_args(data, out, x_taps);
    // --observe x: x[-1] carries y = b x[-1].
    for (std::size_t k = 0; k + 1 < args.size(); ++k)
      if (args[k] == "--observe") args[k + 1] = "x";
    return args;
  };
  const auto a = run_cli(args_for({both}, path("a.json")));
  const auto b = run_cli(args_for(parts, path("b.json")));
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  const auto ma = ngrc::Model::load(path("a.json"));
  const auto mb = ngrc::Model::load(path("b.json"));
  EXPECT_EQ(ma.weights(), mb.weights());  // bit-identical
  EXPECT_EQ(ma.info().train_points, 2 * (80 - 1));
  EXPECT_EQ(ma.feature_names(),
            (std::vector<std::string>{"u", "c", "x", "x[-1]", "x^2", "x*x[-1]", "x[-1]^2"}));
  for (int c = 0; c < 7; ++c)
    EXPECT_NEAR(ma.weights()(0, c), kHenonTapWeights[static_cast<std::size_t>(c)], kExact) << c;
}

TEST_F(DataCliTest, BadDataIsOneErrorAndWritesNothing) {
  const auto model = path("m.json");
  const std::string head = "segment,u,x,y\n0,0.1,0.5,0.1\n";
  // A missing column.
  const auto no_y = write("no_y.csv", "segment,u,x\n0,0.1,0.5\n0,0.2,0.3\n");
  expect_refused(run_cli(train_args({no_y}, model)),
                 {no_y + ": no column 'y' (columns: segment, u, x)"}, model);
  // Too few rows for the features: 3 rows give 2 samples for 7 features.
  const auto few = write("few.csv", head + "0,0.1,0.4,0.15\n0,0.1,0.3,0.12\n");
  expect_refused(run_cli(train_args({few}, model)),
                 {few + ": too few rows: 3 row(s) in 1 segment(s) give 2 sample(s)", "7 features"},
                 model);
  // No sample at all: three taps and two rows per segment.
  expect_refused(run_cli(train_args({few}, model, {"--taps", "3"})), {"give 0 sample(s)"}, model);
  // Non-finite values, an empty cell, text: file:line:column and the column.
  const auto inf = write("inf.csv", head + "0,0.1,inf,0.1\n");
  expect_refused(run_cli(train_args({inf}, model)),
                 {inf + ":3:3: 'inf' is not a finite number (column 'x')"}, model);
  const auto nan = write("nan.csv", head + "0,nan,0.5,0.1\n");
  expect_refused(run_cli(train_args({nan}, model)),
                 {nan + ":3:2: 'nan' is not a finite number (column 'u')"}, model);
  const auto empty = write("empty.csv", head + "0,0.1,0.5,\n");
  expect_refused(run_cli(train_args({empty}, model)),
                 {empty + ":3:4: '' is not a finite number (empty cell in column 'y')"}, model);
  // A non-integer segment label.
  const auto label = write("label.csv", head + "0.5,0.1,0.5,0.1\n");
  expect_refused(run_cli(train_args({label}, model)),
                 {label + ":3:1: segment label '0.5' is not an integer"}, model);
  // The second file is bad: nothing is written either.
  const auto good = henon_csv();
  expect_refused(run_cli(train_args({good, inf}, model)), {inf + ":3:3:"}, model);
  // No header, a repeated column, a missing file.
  const auto bare = write("bare.csv", "0,0.1,0.5,0.1\n");
  expect_refused(run_cli(train_args({bare}, model)), {bare + ":1: a header line"}, model);
  const auto twice = write("twice.csv", "u,x,y,x\n0,1,2,3\n");
  expect_refused(run_cli(train_args({twice}, model)), {"column 'x' appears twice"}, model);
  expect_refused(run_cli(train_args({path("absent.csv")}, model)), {"absent.csv"}, model);
}

TEST_F(DataCliTest, AModelColumnNotInTheDataIsRefused) {
  const auto csv = henon_csv();
  const auto model = path("m.json");
  auto with = [&](const std::string& flag, const std::string& value) {
    auto args = train_args({csv}, model);
    for (std::size_t k = 0; k + 1 < args.size(); ++k)
      if (args[k] == flag) args[k + 1] = value;
    return args;
  };
  const std::string columns = "(columns: segment, u, x, y)";
  expect_refused(run_cli(with("--observe", "x,z")), {"no column 'z' " + columns}, model);
  expect_refused(run_cli(with("--outputs", "v")), {"no column 'v' " + columns}, model);
  expect_refused(run_cli(with("--controls", "u1,u2")), {"no column 'u1' " + columns}, model);
  expect_refused(run_cli(with("--controls", "x")),
                 {"column 'x' cannot be both a control and a state component"}, model);
  expect_refused(run_cli(with("--observe", "x,,y")), {"--observe: an empty column name"}, model);
}

TEST_F(DataCliTest, SimulationFlagsAreRefusedWithData) {
  const auto csv = henon_csv();
  const auto model = path("m.json");
  for (const auto& extra :
       std::vector<std::vector<std::string>>{{"--plant", "henon"},
                                             {"--param", "a=1.2"},
                                             {"--map", "x = 1 - x^2 + y + u", "--map", "y = 0.3*x"},
                                             {"--sigma-u", "0.2"},
                                             {"--noise", "1e-3"},
                                             {"--box-lower", "-1,-1", "--box-upper", "1,1"},
                                             {"--on-escape", "discard"},
                                             {"--seed", "4"}}) {
    expect_refused(run_cli(train_args({csv}, model, extra)),
                   {extra[0], "cannot be combined with --data"}, model);
  }
  // The mapping is required with --data, and --controls needs --data.
  expect_refused(
      run_cli({"train", "--data", csv, "--observe", "x,y", "--outputs", "x", "--out", model}),
      {"--data needs --controls"}, model);
  expect_refused(
      run_cli({"train", "--data", csv, "--controls", "u", "--outputs", "x", "--out", model}),
      {"--data needs --observe"}, model);
  expect_refused(run_cli({"train", "--controls", "u", "--out", model}),
                 {"--controls names data columns and needs --data"}, model);
}

TEST_F(DataCliTest, HeldOutSplitAndAutoAlphaWithData) {
  const auto csv = henon_csv();
  const auto model = path("m.json");
  auto r = run_cli(train_args({csv}, model, {"--points", "40", "--test-points", "30"}));
  ASSERT_EQ(r.code, 0) << r.err;
  auto m = ngrc::Model::load(model);
  EXPECT_EQ(m.info().train_points, 40);
  EXPECT_EQ(m.info().test_points, 30);
  expect_henon_weights(m);
  // --alpha auto holds out 50 by default.
  r = run_cli(train_args({csv}, model, {"--alpha", "auto"}));
  ASSERT_EQ(r.code, 0) << r.err;
  m = ngrc::Model::load(model);
  EXPECT_EQ(m.info().alpha_mode, "auto");
  EXPECT_EQ(m.info().test_points, 50);
  EXPECT_EQ(m.info().train_points, 550);
  // A model without x^2 warns.
  r = run_cli(train_args({csv}, model, {"--orders", "none", "--test-points", "50"}));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("ngrc: warning: the held-out one-step NRMSE"), std::string::npos) << r.err;
}

TEST_F(DataCliTest, SimulateWritesTheDocumentedFormat) {
  const auto csv = path("s.csv");
  auto r = run_cli({"simulate", "--plant", "henon-mimo", "--steps", "5", "--segments", "2",
                    "--sigma-u", "0.001", "--x0", "0.5,0.1", "--out", csv});
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "segment,u1,u2,x,y");
  const auto t = ngrc::read_trajectory(csv);
  ASSERT_EQ(t.segment_count(), 2);
  EXPECT_EQ(t.rows(), 12);
  EXPECT_EQ(t.values(0, 2), 0.5);
  EXPECT_EQ(t.values(6, 3), 0.1);
  EXPECT_NE(r.err.find("2 segment(s), 12 rows, 10 steps"), std::string::npos) << r.err;

  // A given u sequence: the file's u column, row by row.
  const auto u_file = write("u.csv", "time,u\n0,0.01\n1,-0.02\n2,0.03\n3,0\n");
  r = run_cli({"simulate", "--input", "file", "--u-file", u_file, "--x0", "0.5,0.1", "--out", csv});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto f = ngrc::read_trajectory(csv);
  ASSERT_EQ(f.rows(), 4);  // N = rows - 1 = 3 steps
  EXPECT_EQ(f.values.col(0), (Eigen::VectorXd(4) << 0.01, -0.02, 0.03, 0).finished());

  // Low-pass kicks run; the flags that do not apply are refused.
  r = run_cli({"simulate", "--input", "lowpass", "--tau", "20", "--steps", "50", "--out", csv});
  ASSERT_EQ(r.code, 0) << r.err;
}

TEST_F(DataCliTest, SimulateBadInputWritesNothing) {
  const auto out = path("s.csv");
  const auto u_file = write("u.csv", "time,v\n0,0.01\n1,0.02\n");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases{
      {{"--input", "file"}, "--input file needs --u-file"},
      {{"--u-file", u_file}, "--u-file needs --input file"},
      {{"--tau", "3"}, "--tau is the time constant of --input lowpass"},
      {{"--input", "file", "--u-file", u_file}, "no column 'u' (columns: time, v)"},
      {{"--input", "file", "--u-file", u_file, "--sigma-u", "0.1"}, "--sigma-u sets random"},
      {{"--x0", "1"}, "--x0: needs 2 values (one per state component: x, y), got 1"},
      {{"--box-lower", "0,0"}, "--box-lower and --box-upper go together"},
      {{"--noise", "1,2,3"}, "--noise: 3 values given"},
      {{"--x0", "5,5"}, "segments escaped in their first step (x0 outside the region"},
  };
  for (const auto& [extra, message] : cases) {
    std::vector<std::string> args{"simulate", "--out", out};
    args.insert(args.end(), extra.begin(), extra.end());
    expect_refused(run_cli(args), {message}, out);
  }
  // A u file too short for the steps asked.
  const auto short_u = write("short.csv", "u\n0\n0\n");
  expect_refused(
      run_cli({"simulate", "--input", "file", "--u-file", short_u, "--steps", "5", "--out", out}),
      {"the input sequence has 2 rows; 1 segment(s) of 5 steps need 6"}, out);
}

}  // namespace
