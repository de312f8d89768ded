// Desired trajectories (target.hpp) and the target / start-state parsers.
#include "ngrc/core/desired_trajectory.hpp"

#include <gtest/gtest.h>
#include <unistd.h>
#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using ngrc::DesiredTrajectory;
using ngrc::FeatureSpec;
using ngrc::InputError;

const ngrc::HenonMap kHenon({}, false);

class TargetFiles : public testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() / ("ngrc_target_test_" + std::to_string(getpid()) + "_" +
                                     testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }
  fs::path dir_;
};

// ---- DesiredTrajectory ---------------------------------------------------------------

TEST(DesiredTrajectory, EmptyOrNonFiniteSequencesAreRejected) {
  EXPECT_THROW(DesiredTrajectory(Eigen::MatrixXd(0, 1)), InputError);
  EXPECT_THROW(DesiredTrajectory(Eigen::MatrixXd(2, 0)), InputError);
  Eigen::MatrixXd p = Eigen::MatrixXd::Ones(3, 1);
  p(1, 0) = std::nan("");
  EXPECT_THROW(DesiredTrajectory{p}, InputError);
  p(1, 0) = -INFINITY;
  EXPECT_THROW(DesiredTrajectory{p}, InputError);
}

TEST(DesiredTrajectory, RepeatsItsPointsInOrder) {
  Eigen::MatrixXd p(3, 2);
  p << 1, 10, 2, 20, 3, 30;
  const DesiredTrajectory t(p, "three");
  EXPECT_EQ(t.period(), 3);
  EXPECT_EQ(t.output_dim(), 2);
  EXPECT_EQ(t.description(), "three");
  for (long i = -6; i < 12; ++i) {
    const long r = ((i % 3) + 3) % 3;
    ASSERT_EQ(t.at(i).size(), 2U);
    EXPECT_EQ(t.at(i)[0], p(r, 0)) << i;
    EXPECT_EQ(t.at(i)[1], p(r, 1)) << i;
    EXPECT_EQ(t.row(static_cast<int>(r))[1], p(r, 1));
  }
}

// ---- CSV files --------------------------------------------------------------------------

TEST_F(TargetFiles, ReadsHeaderCommentsAndBlankLines) {
  const auto p = write("t.csv", "x_des\n# a comment\n\n-1.5\n 1.5 \r\n0.25\n");
  const auto t = DesiredTrajectory::from_csv(p, 1);
  EXPECT_EQ(t.points(), (Eigen::MatrixXd(3, 1) << -1.5, 1.5, 0.25).finished());
  EXPECT_EQ(t.description(), "file:" + p.string());
  const auto two = DesiredTrajectory::from_csv(write("t2.csv", "1,2\n3,4\n"), 2);
  EXPECT_EQ(two.points(), (Eigen::MatrixXd(2, 2) << 1, 2, 3, 4).finished());
}

TEST_F(TargetFiles, ErrorsNameFileAndLine) {
  const auto bad = write("bad.csv", "x\n0.5\nabc\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(bad, 1); },
                     bad.string() + ":3: value: 'abc' is not a number");
  const auto nan = write("nan.csv", "0.5\nnan\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(nan, 1); }, nan.string() + ":2:");
  const auto cols = write("cols.csv", "x,y\n1,2\n3\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(cols, 2); },
                     cols.string() + ":3: expected 2 value(s) per line (one per output), got 1");
  const auto wide = write("wide.csv", "1,2\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(wide, 1); },
                     wide.string() + ":1: expected 1 value(s)");
  // A truncated last line: "3," leaves an empty cell.
  const auto cut = write("cut.csv", "1,2\n3,");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(cut, 2); }, cut.string() + ":2:");
  const auto empty = write("empty.csv", "x_des\n# nothing\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(empty, 1); },
                     empty.string() + ": no target values");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(dir_ / "none.csv", 1); },
                     (dir_ / "none.csv").string());
  // Only the first content line may be a header.
  const auto two_headers = write("hh.csv", "x\ny\n1\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(two_headers, 1); },
                     two_headers.string() + ":2:");
}

// ---- parse_target ---------------------------------------------------------------------------

TEST(ParseTarget, FixedPointsAndOrbits) {
  const FeatureSpec spec;
  const auto f1 = ngrc::parse_target("fixed:1", kHenon, spec);
  const auto f2 = ngrc::parse_target("fixed:2", kHenon, spec);
  EXPECT_EQ(f1.period(), 1);
  EXPECT_NEAR(f1.points()(0, 0), 0.63135, 5e-6);
  EXPECT_NEAR(f2.points()(0, 0), -1.13135, 5e-6);
  // orbit:4 starts at P1, orbit:4@3 at P3 (Fig. 2's order).
  const auto o = ngrc::parse_target("orbit:4", kHenon, spec);
  const auto o3 = ngrc::parse_target("orbit:4@3", kHenon, spec);
  const Eigen::Vector4d x{0.638194, 0.217762, 1.12507, -0.706767};
  EXPECT_EIGEN_NEAR(o.points().col(0), x, 5e-6);
  EXPECT_EIGEN_NEAR(o3.points().col(0), Eigen::Vector4d(x(2), x(3), x(0), x(1)), 5e-6);
  // Several outputs take every output component.
  FeatureSpec xy;
  xy.outputs = {1, 0};
  const auto fy = ngrc::parse_target("fixed:2", kHenon, xy);
  EXPECT_EQ(fy.output_dim(), 2);
  EXPECT_NEAR(fy.points()(0, 0), -0.33941, 5e-6);
  EXPECT_NEAR(fy.points()(0, 1), -1.13135, 5e-6);
}

TEST(ParseTarget, SequencesAndFiles) {
  const FeatureSpec spec;
  const auto s = ngrc::parse_target("seq:-1.5,1.5", kHenon, spec);
  EXPECT_EQ(s.points(), (Eigen::MatrixXd(2, 1) << -1.5, 1.5).finished());
  FeatureSpec two;
  two.control_dim = 2;
  two.outputs = {0, 1};
  const auto m = ngrc::parse_target("seq:1,2;3, 4", kHenon, two);
  EXPECT_EQ(m.points(), (Eigen::MatrixXd(2, 2) << 1, 2, 3, 4).finished());
  const fs::path p =
      fs::temp_directory_path() / ("ngrc_target_" + std::to_string(getpid()) + ".csv");
  std::ofstream(p) << "x\n0.1\n0.2\n";
  const auto f = ngrc::parse_target("file:" + p.string(), kHenon, spec);
  fs::remove(p);
  EXPECT_EQ(f.period(), 2);
  EXPECT_EQ(f.points()(1, 0), 0.2);
}

TEST(ParseTarget, ErrorsNameTheSpecification) {
  const FeatureSpec spec;
  auto bad = [&](const std::string& text, const std::string& fragment,
                 const FeatureSpec& s = FeatureSpec{}) {
    expect_input_error([&] { (void)ngrc::parse_target(text, kHenon, s); }, fragment);
  };
  bad("bogus:1", "--target 'bogus:1': unknown target kind 'bogus'");
  bad("fixed", "--target 'fixed': expected fixed:N");
  bad("", "expected fixed:N");
  bad("fixed:0", "'0' is not a positive integer");
  bad("fixed:-1", "is not a positive integer");
  bad("fixed:abc", "'abc' is not a positive integer");
  bad("fixed:1.5", "is not a positive integer");
  bad("fixed:3", "plant 'henon' has 2 fixed point(s) of period 1, asked for number 3");
  bad("orbit:4@5", "the orbit has 4 points, asked to start at point 5");
  bad("orbit:4@0", "is not a positive integer");
  bad("orbit:x", "is not a positive integer");
  bad("orbit:0", "is not a positive integer");
  bad("seq:", "is not a number");
  bad("seq:1,,2", "is not a number");
  bad("seq:1,nan", "is not a finite number");
  bad("seq:1,inf", "is not a finite number");
  bad("seq:1e400", "is not");
  bad("seq:0.5x", "is not a number");
  FeatureSpec two;
  two.control_dim = 2;
  two.outputs = {0, 1};
  bad("seq:1,2;3", "point 2 has 1 value(s), need 2 (one per output)", two);
  bad("file:", "missing file name");
  bad("file:/no/such/ngrc/file.csv", "/no/such/ngrc/file.csv");
}

// ---- parse_state ------------------------------------------------------------------------------

TEST(ParseState, ValuesAndFixedPoints) {
  EXPECT_EQ(ngrc::parse_state("-1, 0", kHenon, "--x0"), Eigen::Vector2d(-1.0, 0.0));
  EXPECT_EQ(ngrc::parse_state("+0.25,1e-3", kHenon, "--x0"), Eigen::Vector2d(0.25, 1e-3));
  const auto p = ngrc::parse_state("fixed:1", kHenon, "--start");
  EXPECT_NEAR(p(0), 0.63135, 5e-6);
  EXPECT_NEAR(p(1), 0.18941, 5e-6);
}

TEST(ParseState, ErrorsNameTheSourceAndDimension) {
  auto bad = [](const std::string& text, const std::string& fragment) {
    expect_input_error([&] { (void)ngrc::parse_state(text, kHenon, "--x0"); }, fragment);
  };
  bad("0.5", "--x0: '0.5' has 1 value(s), plant 'henon' has state dimension 2");
  bad("1,2,3", "has 3 value(s)");
  bad("1,nan", "--x0: 'nan' is not a finite number");
  bad("a,b", "--x0: 'a' is not a number");
  bad("1,", "is not a number");
  bad("fixed:9", "asked for number 9");
  bad("fixed:x", "is not a positive integer");
}

}  // namespace
