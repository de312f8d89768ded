// Recorded trajectories (trajectory.hpp): the CSV reader and writer, the
// segments, and the mapping of columns to a model's controls and state.
#include "ngrc/core/trajectory.hpp"

#include <gtest/gtest.h>
#include <bit>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::ColumnMapping;
using ngrc::parse_trajectory;
using ngrc::Trajectory;

ColumnMapping henon_mapping() {
  return {{"u"}, {"x", "y"}, {"x"}};
}

TEST(ParseTrajectory, ColumnsRowsAndOneSegmentWithoutASegmentColumn) {
  const Trajectory t = parse_trajectory("# logged\ntime,u,x,y\n0,0.1,1,2\n1,0.2,3,4\n", "d.csv");
  EXPECT_EQ(t.source, "d.csv");
  EXPECT_EQ(t.columns, (std::vector<std::string>{"time", "u", "x", "y"}));
  EXPECT_EQ(t.values, (Eigen::MatrixXd(2, 4) << 0, 0.1, 1, 2, 1, 0.2, 3, 4).finished());
  EXPECT_EQ(t.lines, (std::vector<long>{3, 4}));
  EXPECT_EQ(t.segment_starts, (std::vector<Eigen::Index>{0}));
  EXPECT_EQ(t.segment_labels, (std::vector<long long>{0}));
  EXPECT_EQ(t.segment_column, -1);
  EXPECT_EQ(t.column("x"), 2);
  EXPECT_EQ(t.column("z"), -1);
  EXPECT_NO_THROW(t.check());
}

TEST(ParseTrajectory, AChangeOfLabelStartsASegmentAndALabelMayComeBack) {
  // Labels 3 3 -1 -1 -1 3 7: four segments (the second 3 is a new one).
  const Trajectory t = parse_trajectory(
      "x,segment,u\n1,3,0\n2,3,0\n3,-1,0\n4,-1,0\n5,-1,0\n6,3,0\n7,7,0\n", "s.csv");
  EXPECT_EQ(t.columns, (std::vector<std::string>{"x", "u"}));
  EXPECT_EQ(t.segment_starts, (std::vector<Eigen::Index>{0, 2, 5, 6}));
  EXPECT_EQ(t.segment_labels, (std::vector<long long>{3, -1, 3, 7}));
  EXPECT_EQ(t.segment_count(), 4);
  EXPECT_EQ(t.segment_begin(1), 2);
  EXPECT_EQ(t.segment_end(1), 5);
  EXPECT_EQ(t.segment_end(3), 7);
  // The file's column order, segment included.
  EXPECT_EQ(t.source_columns(), (std::vector<std::string>{"x", "segment", "u"}));
  EXPECT_EQ(t.values.col(0), (Eigen::VectorXd(7) << 1, 2, 3, 4, 5, 6, 7).finished());
}

TEST(ParseTrajectory, BadCellsNameFileLineColumnAndColumnName) {
  const std::string head = "segment,u,x,y\n0,0.1,0.2,0.3\n";
  expect_input_error([&] { (void)parse_trajectory(head + "0,0.1,,0.3\n", "d.csv"); },
                     "d.csv:3:3: '' is not a finite number (empty cell in column 'x')");
  expect_input_error([&] { (void)parse_trajectory(head + "0,0.1,nan,0.3\n", "d.csv"); },
                     "d.csv:3:3: 'nan' is not a finite number (column 'x')");
  expect_input_error([&] { (void)parse_trajectory(head + "0,inf,0.2,0.3\n", "d.csv"); },
                     "d.csv:3:2: 'inf' is not a finite number (column 'u')");
  expect_input_error([&] { (void)parse_trajectory(head + "0,0.1,0.2,1e999\n", "d.csv"); },
                     "d.csv:3:4: '1e999' is not a finite number (column 'y')");
  expect_input_error([&] { (void)parse_trajectory(head + "0,0.1,abc,0.3\n", "d.csv"); },
                     "d.csv:3:3: 'abc' is not a finite number (column 'x')");
  expect_input_error([&] { (void)parse_trajectory(head + "0,0.1,0.2\n", "d.csv"); },
                     "d.csv:3: expected 4 cell(s) (as in line 1), found 3");
}

TEST(ParseTrajectory, SegmentLabelsMustBeIntegers) {
  expect_input_error([] { (void)parse_trajectory("u,x,segment\n0,1,0\n0,1,1.5\n", "d.csv"); },
                     "d.csv:3:3: segment label '1.5' is not an integer");
  // Beyond 2^53 a double no longer holds every integer.
  expect_input_error([] { (void)parse_trajectory("segment,x\n1e300,1\n", "d.csv"); },
                     "d.csv:2:1: segment label '1e+300' is not an integer");
  // An integer written as a double is an integer.
  EXPECT_EQ(parse_trajectory("segment,x\n2.0,1\n2e0,1\n", "d.csv").segment_count(), 1);
}

TEST(ParseTrajectory, AHeaderIsRequiredAndNamesAreUnique) {
  expect_input_error([] { (void)parse_trajectory("# c\n0.1,0.2\n", "d.csv"); },
                     "d.csv:2: a header line of column names is required");
  expect_input_error([] { (void)parse_trajectory("u,x,y,x\n1,2,3,4\n", "d.csv"); },
                     "d.csv: column 'x' appears twice (columns 2 and 4)");
  expect_input_error([] { (void)parse_trajectory("u,x\n", "d.csv"); }, "d.csv: no data rows");
  expect_input_error([] { (void)parse_trajectory("segment\n1\n", "d.csv"); },
                     "d.csv: no columns besides 'segment'");
  // Found by fuzz_trajectory: the reader took a name the writer refuses.
  expect_input_error([] { (void)parse_trajectory("u,x\"y\n1,2\n", "d.csv"); },
                     "d.csv: column 2 name 'x\"y' contains '\"'");
}

TEST(WriteTrajectory, RoundTripsBitIdenticalWithTheSegments) {
  Trajectory t;
  t.columns = {"u", "x", "time"};
  ngrc::Rng rng(7);
  t.values.resize(9, 3);
  for (Eigen::Index r = 0; r < 9; ++r) {
    t.values(r, 0) = rng.normal(0.1);
    t.values(r, 1) = std::ldexp(rng.uniform(-1.0, 1.0), static_cast<int>(r) * 100 - 400);
    t.values(r, 2) = r == 4 ? std::numeric_limits<double>::denorm_min() : 1.0 / 3.0;
  }
  t.segment_starts = {0, 4, 5};
  t.segment_labels = {12, -3, 0};
  std::ostringstream text;
  ngrc::write_trajectory(text, t);
  EXPECT_EQ(text.str().substr(0, text.str().find('\n')), "segment,u,x,time");
  const Trajectory back = parse_trajectory(text.str(), "back.csv");
  EXPECT_EQ(back.columns, t.columns);
  EXPECT_EQ(back.segment_starts, t.segment_starts);
  EXPECT_EQ(back.segment_labels, t.segment_labels);
  ASSERT_EQ(back.values.rows(), 9);
  for (Eigen::Index r = 0; r < 9; ++r) {
    for (Eigen::Index c = 0; c < 3; ++c) {
      EXPECT_EQ(std::bit_cast<std::uint64_t>(back.values(r, c)),
                std::bit_cast<std::uint64_t>(t.values(r, c)))
          << r << "," << c;
    }
  }
}

TEST(SaveTrajectory, WritesAtomicallyAndRefusesAnInvalidTrajectory) {
  const ScratchDir scratch("trajectory_test");
  Trajectory t = parse_trajectory("u,x\n1,2\n3,4\n", "mem");
  const auto path = scratch.path() / "t.csv";
  ngrc::save_trajectory(path, t);
  EXPECT_EQ(ngrc::read_trajectory(path).values, t.values);
  // Invalid: nothing is written, the old file stays.
  Trajectory bad = t;
  bad.values(1, 1) = std::nan("");
  EXPECT_THROW(ngrc::save_trajectory(path, bad), std::invalid_argument);
  EXPECT_THROW(ngrc::save_trajectory(scratch.path() / "new.csv", bad), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(scratch.path() / "new.csv"));
  EXPECT_EQ(ngrc::read_trajectory(path).values, t.values);
  bad = t;
  bad.columns = {"u", "segment"};
  EXPECT_THROW(bad.check(), std::invalid_argument);
  bad = t;
  bad.segment_starts = {0, 2};  // an empty last segment
  bad.segment_labels = {0, 1};
  EXPECT_THROW(bad.check(), std::invalid_argument);
  // A folder is never replaced.
  expect_input_error([&] { ngrc::save_trajectory(scratch.path(), t); },
                     "exists and is not a regular file");
}

TEST(ColumnMapping, TheStateIsObserveThenTheOutputsNotObserved) {
  ColumnMapping m{{"u"}, {"y"}, {"x", "y", "z"}};
  EXPECT_EQ(m.state_columns(), (std::vector<std::string>{"y", "x", "z"}));
  const ngrc::FeatureSpec spec = m.apply(ngrc::FeatureSpec{});
  EXPECT_EQ(spec.state_dim, 3);
  EXPECT_EQ(spec.control_dim, 1);
  EXPECT_EQ(spec.state_names, (std::vector<std::string>{"y", "x", "z"}));
  EXPECT_EQ(spec.observed, (std::vector<int>{0}));
  EXPECT_EQ(spec.outputs, (std::vector<int>{1, 0, 2}));
}

TEST(ColumnMapping, HenonColumnsGiveTheSimulatedHenonSpec) {
  EXPECT_EQ(henon_mapping().apply(ngrc::FeatureSpec{}),
            ngrc::default_feature_spec(*ngrc::make_plant("henon")));
}

TEST(ColumnMapping, ValidateRefusesAmbiguousMappings) {
  expect_input_error([] { ColumnMapping{{"u"}, {}, {"x"}}.validate(); }, "no observed column");
  expect_input_error([] { ColumnMapping{{"u"}, {"x"}, {}}.validate(); }, "no output column");
  expect_input_error(
      [] {
        ColumnMapping{{"u"}, {"x", "x"}, {"x"}}.validate();
      },
      "observe: column 'x' is named twice");
  expect_input_error(
      [] {
        ColumnMapping{{"x"}, {"x"}, {"x"}}.validate();
      },
      "column 'x' cannot be both a control and a state component");
  expect_input_error(
      [] {
        ColumnMapping{{"u"}, {"x"}, {"segment"}}.validate();
      },
      "'segment' marks the segments");
  expect_input_error(
      [] {
        ColumnMapping{{""}, {"x"}, {"x"}}.validate();
      },
      "controls: an empty column name");
}

TEST(TrainingSegments, OneSegmentPerSegmentWithoutTheLastInput) {
  const Trajectory t = parse_trajectory(
      "segment,time,x,u,y\n0,0,1,10,-1\n0,1,2,20,-2\n0,2,3,30,-3\n1,3,4,40,-4\n1,4,5,50,-5\n",
      "d.csv");
  const auto segments = ngrc::training_segments({t}, henon_mapping());
  ASSERT_EQ(segments.size(), 2U);
  EXPECT_EQ(segments[0].states, (Eigen::MatrixXd(3, 2) << 1, -1, 2, -2, 3, -3).finished());
  EXPECT_EQ(segments[0].controls, (Eigen::MatrixXd(2, 1) << 10, 20).finished());
  EXPECT_EQ(segments[1].states, (Eigen::MatrixXd(2, 2) << 4, -4, 5, -5).finished());
  EXPECT_EQ(segments[1].controls, (Eigen::MatrixXd(1, 1) << 40).finished());
  EXPECT_FALSE(segments[0].escaped);
}

TEST(TrainingSegments, ASegmentColumnIsTheSameAsTwoFiles) {
  const Trajectory one =
      parse_trajectory("segment,u,x,y\n0,1,2,3\n0,4,5,6\n1,7,8,9\n1,1,2,4\n", "one.csv");
  const Trajectory first = parse_trajectory("u,x,y\n1,2,3\n4,5,6\n", "a.csv");
  const Trajectory second = parse_trajectory("u,x,y\n7,8,9\n1,2,4\n", "b.csv");
  const auto a = ngrc::training_segments({one}, henon_mapping());
  const auto b = ngrc::training_segments({first, second}, henon_mapping());
  ASSERT_EQ(a.size(), 2U);
  ASSERT_EQ(b.size(), 2U);
  for (std::size_t s = 0; s < 2; ++s) {
    EXPECT_EQ(a[s].states, b[s].states);
    EXPECT_EQ(a[s].controls, b[s].controls);
  }
}

TEST(TrainingSegments, AMissingColumnNamesTheFileAndItsColumns) {
  const Trajectory t = parse_trajectory("segment,u,x,y\n0,1,2,3\n", "d.csv");
  expect_input_error(
      [&] {
        (void)ngrc::training_segments({t}, ColumnMapping{{"u"}, {"x", "z"}, {"x"}});
      },
      "d.csv: no column 'z' (columns: segment, u, x, y)");
  expect_input_error(
      [&] {
        (void)ngrc::training_segments({t}, ColumnMapping{{"v"}, {"x"}, {"x"}});
      },
      "d.csv: no column 'v' (columns: segment, u, x, y)");
  // Every file must have the columns: the second one lacks y.
  const Trajectory u_x = parse_trajectory("u,x\n1,2\n", "e.csv");
  expect_input_error(
      [&] {
        (void)ngrc::training_segments({t, u_x}, henon_mapping());
      },
      "e.csv: no column 'y' (columns: u, x)");
}

}  // namespace
