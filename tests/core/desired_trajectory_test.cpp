// Desired trajectories as data (desired_trajectory.hpp): sequences, the
// plant's fixed points and orbits, and CSV files.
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
  fs::path write(const std::string& name, const std::string& text) {
    return scratch_.write(name, text);
  }
  ScratchDir scratch_{"target_test"};
  const fs::path& dir_ = scratch_.path();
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

// ---- structured constructors ------------------------------------------------------------

TEST(DesiredTrajectory, FixedPointsAndOrbitsOfThePlant) {
  const FeatureSpec spec;
  const auto f1 = DesiredTrajectory::fixed_point(kHenon, spec, 1);
  const auto f2 = DesiredTrajectory::fixed_point(kHenon, spec, 2);
  EXPECT_EQ(f1.period(), 1);
  EXPECT_NEAR(f1.points()(0, 0), 0.63135, 5e-6);
  EXPECT_NEAR(f2.points()(0, 0), -1.13135, 5e-6);
  // The period-4 orbit from P1, and from P3 with phase 2 (Fig. 2's order).
  const auto o = DesiredTrajectory::periodic_orbit(kHenon, spec, 4, 0);
  const auto o3 = DesiredTrajectory::periodic_orbit(kHenon, spec, 4, 2);
  const Eigen::Vector4d x{0.638194, 0.217762, 1.12507, -0.706767};
  EXPECT_EIGEN_NEAR(o.points().col(0), x, 5e-6);
  EXPECT_EIGEN_NEAR(o3.points().col(0), Eigen::Vector4d(x(2), x(3), x(0), x(1)), 5e-6);
  // Several outputs take every output component, in the spec's order.
  FeatureSpec yx;
  yx.outputs = {1, 0};
  const auto fy = DesiredTrajectory::fixed_point(kHenon, yx, 2);
  EXPECT_EQ(fy.output_dim(), 2);
  EXPECT_NEAR(fy.points()(0, 0), -0.33941, 5e-6);
  EXPECT_NEAR(fy.points()(0, 1), -1.13135, 5e-6);
}

TEST(DesiredTrajectory, StructuredConstructorsRefuseWhatDoesNotExist) {
  const FeatureSpec spec;
  expect_input_error([&] { (void)DesiredTrajectory::fixed_point(kHenon, spec, 3); },
                     "plant 'henon' has 2 fixed point(s) of period 1, asked for number 3");
  expect_input_error([&] { (void)DesiredTrajectory::fixed_point(kHenon, spec, 0); },
                     "asked for number 0");
  expect_input_error([&] { (void)DesiredTrajectory::periodic_orbit(kHenon, spec, 65, 0); },
                     "period must be in 1..64, got 65");
  expect_input_error([&] { (void)DesiredTrajectory::periodic_orbit(kHenon, spec, 4, 4); },
                     "the orbit has 4 point(s), asked to start at point 5");
  expect_input_error([&] { (void)DesiredTrajectory::periodic_orbit(kHenon, spec, 4, -1); },
                     "asked to start at point 0");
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
                     bad.string() + ":3:1: 'abc' is not a finite number");
  const auto nan = write("nan.csv", "0.5\nnan\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(nan, 1); }, nan.string() + ":2:1:");
  const auto cols = write("cols.csv", "x,y\n1,2\n3\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(cols, 2); },
                     cols.string() + ":3: expected 2 cell(s) (as in line 1), found 1");
  const auto wide = write("wide.csv", "1,2\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(wide, 1); },
                     wide.string() + ":1: expected 1 value(s)");
  // A truncated last line: "3," leaves an empty cell.
  const auto cut = write("cut.csv", "1,2\n3,");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(cut, 2); }, cut.string() + ":2:2:");
  const auto empty = write("empty.csv", "x_des\n# nothing\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(empty, 1); },
                     empty.string() + ": no data rows");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(dir_ / "none.csv", 1); },
                     (dir_ / "none.csv").string());
  // Only the first content line may be a header.
  const auto two_headers = write("hh.csv", "x\ny\n1\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(two_headers, 1); },
                     two_headers.string() + ":2:1:");
}

// Regression: the old reader took any first line that did not parse as a
// header, so a typo there silently dropped the first point.
TEST_F(TargetFiles, ATypoInTheFirstDataLineIsAnErrorNotAHeader) {
  const auto typo = write("typo.csv", "0.5,O.3\n1,2\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(typo, 2); },
                     typo.string() + ":1:2: 'O.3' is not a finite number");
  const auto one = write("one.csv", "1.5x\n2\n");
  expect_input_error([&] { (void)DesiredTrajectory::from_csv(one, 1); },
                     one.string() + ":1:1: '1.5x' is not a finite number");
}

}  // namespace
