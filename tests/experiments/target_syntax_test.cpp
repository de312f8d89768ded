// The text syntax of targets, start states and gains (target_syntax.hpp):
// every error message starts with the source it was given.
#include "ngrc/experiments/target_syntax.hpp"

#include <gtest/gtest.h>
#include <unistd.h>
#include <Eigen/Core>
#include <filesystem>
#include <fstream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "test_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using ngrc::FeatureSpec;

const ngrc::HenonMap kHenon({}, false);

// Expects InputError whose message STARTS with `prefix` and contains `fragment`.
void expect_error_from(const std::function<void()>& f, const std::string& prefix,
                       const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "expected InputError starting with " << prefix;
  } catch (const ngrc::InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(prefix, 0), 0U) << what;
    EXPECT_NE(what.find(fragment), std::string::npos) << what;
  }
}

// ---- parse_target ---------------------------------------------------------------------------

TEST(ParseTarget, FixedPointsAndOrbits) {
  const FeatureSpec spec;
  const auto f1 = ngrc::parse_target("fixed:1", kHenon, spec, "--target");
  const auto f2 = ngrc::parse_target("fixed:2", kHenon, spec, "--target");
  EXPECT_EQ(f1.period(), 1);
  EXPECT_EQ(f1.description(), "fixed:1");
  EXPECT_NEAR(f1.points()(0, 0), 0.63135, 5e-6);
  EXPECT_NEAR(f2.points()(0, 0), -1.13135, 5e-6);
  // orbit:4 starts at P1, orbit:4@3 at P3 (Fig. 2's order).
  const auto o = ngrc::parse_target("orbit:4", kHenon, spec, "--target");
  const auto o3 = ngrc::parse_target("orbit:4@3", kHenon, spec, "--target");
  const Eigen::Vector4d x{0.638194, 0.217762, 1.12507, -0.706767};
  EXPECT_EIGEN_NEAR(o.points().col(0), x, 5e-6);
  EXPECT_EIGEN_NEAR(o3.points().col(0), Eigen::Vector4d(x(2), x(3), x(0), x(1)), 5e-6);
  EXPECT_EQ(o3.points(), ngrc::DesiredTrajectory::periodic_orbit(kHenon, spec, 4, 2).points());
}

TEST(ParseTarget, SequencesAndFiles) {
  const FeatureSpec spec;
  const auto s = ngrc::parse_target("seq:-1.5,1.5", kHenon, spec, "--target");
  EXPECT_EQ(s.points(), (Eigen::MatrixXd(2, 1) << -1.5, 1.5).finished());
  FeatureSpec two;
  two.control_dim = 2;
  two.outputs = {0, 1};
  const auto m = ngrc::parse_target("seq:1,2;3, 4", kHenon, two, "--target");
  EXPECT_EQ(m.points(), (Eigen::MatrixXd(2, 2) << 1, 2, 3, 4).finished());
  const fs::path p = fs::path(testing::TempDir()) /
                     ("ngrc_target_syntax_" + std::to_string(getpid()) + "_" +
                      testing::UnitTest::GetInstance()->current_test_info()->name() + ".csv");
  std::ofstream(p) << "x\n0.1\n0.2\n";
  const auto f = ngrc::parse_target("file:" + p.string(), kHenon, spec, "--target");
  fs::remove(p);
  EXPECT_EQ(f.period(), 2);
  EXPECT_EQ(f.points()(1, 0), 0.2);
}

TEST(ParseTarget, EveryErrorStartsWithTheSourceAndText) {
  auto bad = [&](const std::string& text, const std::string& fragment,
                 const FeatureSpec& s = FeatureSpec{}) {
    expect_error_from([&] { (void)ngrc::parse_target(text, kHenon, s, "--target"); },
                      "--target '" + text + "': ", fragment);
  };
  bad("bogus:1", "unknown target kind 'bogus'");
  bad("fixed", "expected fixed:N");
  bad("", "expected fixed:N");
  bad("fixed:0", "must be in 1..");
  bad("fixed:-1", "must be in 1..");
  bad("fixed:abc", "'abc' is not an integer");
  bad("fixed:1.5", "is not an integer");
  bad("fixed:+1", "is not an integer");
  bad("fixed:0x1", "is not an integer");
  bad("fixed:3", "plant 'henon' has 2 fixed point(s) of period 1, asked for number 3");
  bad("orbit:4@5", "start point must be in 1..4, got 5");
  bad("orbit:4@0", "start point must be in 1..4, got 0");
  bad("orbit:x", "is not an integer");
  bad("orbit:0", "period must be in 1..64, got 0");
  // Regression: was reported as "orbits: period must be ..." without the flag.
  bad("orbit:65", "period must be in 1..64, got 65");
  bad("orbit:2147483648", "period must be in 1..64, got 2147483648");
  bad("seq:", "is not a number");
  bad("seq:1,,2", "is not a number");
  bad("seq:1,nan", "is not a finite number");
  bad("seq:1,inf", "is not a finite number");
  bad("seq:1e400", "is not a finite number");
  bad("seq:0.5x", "is not a number");
  bad("seq:+-1", "is not a number");
  FeatureSpec two;
  two.control_dim = 2;
  two.outputs = {0, 1};
  bad("seq:1,2;3", "point 2 has 1 value(s), need 2 (one per output)", two);
  bad("file:", "missing file name");
  bad("file:/no/such/ngrc/file.csv", "/no/such/ngrc/file.csv");
}

TEST(ParseTarget, AFileAndLineAsTheSource) {
  expect_error_from(
      [] {
        (void)ngrc::parse_target("orbit:65", kHenon, FeatureSpec{}, "fig4.toml:7: key 'target'");
      },
      "fig4.toml:7: key 'target' 'orbit:65': ", "period must be in 1..64, got 65");
}

TEST(ParseTarget, LongTextIsAbbreviatedInMessages) {
  const std::string text = "seq:" + std::string(10000, '7') + "x";
  try {
    (void)ngrc::parse_target(text, kHenon, FeatureSpec{}, "--target");
    ADD_FAILURE();
  } catch (const ngrc::InputError& e) {
    EXPECT_LT(std::string(e.what()).size(), 300U) << e.what();
  }
}

// ---- parse_state ------------------------------------------------------------------------------

TEST(ParseState, ValuesAndFixedPoints) {
  EXPECT_EQ(ngrc::parse_state("-1, 0", kHenon, "--x0"), Eigen::Vector2d(-1.0, 0.0));
  EXPECT_EQ(ngrc::parse_state("+0.25,1e-3", kHenon, "--x0"), Eigen::Vector2d(0.25, 1e-3));
  const auto p = ngrc::parse_state("fixed:1", kHenon, "--start");
  EXPECT_NEAR(p(0), 0.63135, 5e-6);
  EXPECT_NEAR(p(1), 0.18941, 5e-6);
}

TEST(ParseState, ErrorsStartWithTheSource) {
  auto bad = [](const std::string& text, const std::string& fragment) {
    expect_error_from([&] { (void)ngrc::parse_state(text, kHenon, "--x0"); },
                      "--x0 '" + text + "': ", fragment);
  };
  bad("0.5", "1 value(s), plant 'henon' has state dimension 2");
  bad("1,2,3", "3 value(s)");
  bad("1,nan", "component 2: 'nan' is not a finite number");
  bad("a,b", "component 1: 'a' is not a number");
  bad("1,", "is not a number");
  bad("fixed:9", "asked for number 9");
  bad("fixed:x", "is not an integer");
}

// A target and a start state parsed on one catalog (as an experiment's
// setup is) read the plant's orbits from it: the same points as parsed on the
// plant, bit for bit, and the same errors, with the source first.
TEST(ParseOnACatalog, GivesWhatThePlantGives) {
  const FeatureSpec spec;
  ngrc::OrbitCatalog orbits(kHenon);
  for (const char* text : {"fixed:2", "fixed:1", "orbit:4@3", "seq:0.5,0.25"}) {
    EXPECT_EQ(ngrc::parse_target(text, orbits, spec, "--target").points(),
              ngrc::parse_target(text, kHenon, spec, "--target").points())
        << text;
  }
  for (const char* text : {"fixed:1", "fixed:2", "0.25,-1"}) {
    EXPECT_EQ(ngrc::parse_state(text, orbits, "--start"),
              ngrc::parse_state(text, kHenon, "--start"))
        << text;
  }
  expect_error_from(
      [&] { (void)ngrc::parse_state("fixed:3", orbits, "--start"); },
      "--start 'fixed:3': ", "plant 'henon' has 2 fixed point(s) of period 1, asked for number 3");
  expect_error_from([&] { (void)ngrc::parse_target("orbit:3", orbits, spec, "--target"); },
                    "--target 'orbit:3': ", "plant 'henon' has 0 orbit(s) of period 3");
  expect_error_from([&] { (void)ngrc::parse_state("1", orbits, "--start"); },
                    "--start '1': ", "1 value(s), plant 'henon' has state dimension 2");
}

// ---- parse_gain ------------------------------------------------------------------------

TEST(ParseGain, ScalarIsAMultipleOfTheIdentity) {
  EXPECT_EQ(ngrc::parse_gain("0.9", 1, "--gain"), Eigen::MatrixXd::Constant(1, 1, 0.9));
  EXPECT_EQ(ngrc::parse_gain("0.5", 2, "--gain"), 0.5 * Eigen::MatrixXd::Identity(2, 2));
  EXPECT_EQ(ngrc::parse_gain("-0.25", 1, "--gain")(0, 0), -0.25);
}

TEST(ParseGain, MatrixRowsAreSeparatedBySemicolons) {
  Eigen::MatrixXd k(2, 2);
  k << 0.5, 0.1, 0.0, 0.3;
  EXPECT_EQ(ngrc::parse_gain("0.5,0.1;0,0.3", 2, "--gain"), k);
  EXPECT_EQ(ngrc::parse_gain("0.5, 0.1; 0, 0.3", 2, "--gain"), k);
}

TEST(ParseGain, ErrorsStartWithTheSourceAndText) {
  auto bad = [](const std::string& text, int d, const std::string& fragment) {
    expect_error_from([&] { (void)ngrc::parse_gain(text, d, "--gain"); },
                      "--gain '" + text + "': ", fragment);
  };
  bad("0.5,0.1;0", 2, "not a square matrix");
  bad("0.5,0.1", 2, "not a square matrix");
  bad("0.5,0.1;0,0.3", 1, "2 x 2, but there are 1 output(s)");
  bad("nan", 1, "'nan' is not a finite number");
  bad("inf", 1, "not a finite number");
  bad("0.5,nan;0,1", 2, "not a finite number");
  bad("abc", 1, "'abc' is not a number");
  bad("", 1, "is not a number");
  bad("0.5;", 1, "is not a number");
  bad("0.9x", 1, "is not a number");
  bad("+-1", 1, "is not a number");
  bad("0x1p3", 1, "is not a number");
}

}  // namespace
