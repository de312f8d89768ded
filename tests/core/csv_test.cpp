// The one CSV reader and writer (csv.hpp).
#include "ngrc/core/csv.hpp"

#include <gtest/gtest.h>
#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::parse_csv;

TEST(ParseCsv, HeaderCommentsBlankLinesAndTrimming) {
  const auto t = parse_csv("# a comment\n\n x , y_des\n1, 2\r\n  # more\n-3.5,4e-3\n\n", "t.csv");
  EXPECT_EQ(t.header, (std::vector<std::string>{"x", "y_des"}));
  EXPECT_EQ(t.values, (Eigen::MatrixXd(2, 2) << 1, 2, -3.5, 4e-3).finished());
  EXPECT_EQ(t.lines, (std::vector<long>{4, 6}));
}

TEST(ParseCsv, WithoutAHeaderEveryLineIsData) {
  const auto t = parse_csv("1\n2\n3", "t.csv");
  EXPECT_TRUE(t.header.empty());
  EXPECT_EQ(t.values, (Eigen::MatrixXd(3, 1) << 1, 2, 3).finished());
  EXPECT_EQ(t.lines, (std::vector<long>{1, 2, 3}));
}

TEST(ParseCsv, AHeaderIsALineOfNamesOnly) {
  // "_a" and "b1" are names; "inf" and "nan" read as numbers and are not.
  EXPECT_EQ(parse_csv("_a,b1\n1,2\n", "s").header, (std::vector<std::string>{"_a", "b1"}));
  expect_input_error([] { (void)parse_csv("inf\n1\n", "s"); },
                     "s:1:1: 'inf' is not a finite number");
  expect_input_error([] { (void)parse_csv("nan,x\n1,2\n", "s"); },
                     "s:1:1: 'nan' is not a finite number");
  // Regression: a typo in the first data line was taken as a header.
  expect_input_error([] { (void)parse_csv("0.5,O.3\n1,2\n", "s"); },
                     "s:1:2: 'O.3' is not a finite number");
  expect_input_error([] { (void)parse_csv("1.0x\n2\n", "s"); },
                     "s:1:1: '1.0x' is not a finite number");
  // A cell with a control character is not a name (CsvWriter could not write
  // it back), so the line is data and the cell is reported.
  expect_input_error([] { (void)parse_csv(std::string("a\rb,c\n1,2\n"), "s"); }, "s:1:1:");
}

TEST(ParseCsv, ErrorsNameSourceLineAndColumn) {
  expect_input_error([] { (void)parse_csv("x,y\n1,2\n3,abc\n", "f.csv"); },
                     "f.csv:3:2: 'abc' is not a finite number");
  expect_input_error([] { (void)parse_csv("1,2\n3,\n", "f.csv"); }, "f.csv:2:2: '' is not");
  expect_input_error([] { (void)parse_csv("1,2\n1e999,0\n", "f.csv"); },
                     "f.csv:2:1: '1e999' is not a finite number");
  expect_input_error([] { (void)parse_csv("1\n0x10\n", "f.csv"); }, "f.csv:2:1: '0x10'");
  expect_input_error([] { (void)parse_csv("1\n+-1\n", "f.csv"); }, "f.csv:2:1: '+-1'");
  expect_input_error([] { (void)parse_csv("1\n1 2\n", "f.csv"); }, "f.csv:2:1: '1 2'");
  expect_input_error([] { (void)parse_csv("1,2\n\n3\n", "f.csv"); },
                     "f.csv:3: expected 2 cell(s) (as in line 1), found 1");
  expect_input_error([] { (void)parse_csv("a,b\n1,2,3\n", "f.csv"); },
                     "f.csv:2: expected 2 cell(s) (as in line 1), found 3");
  expect_input_error([] { (void)parse_csv("", "f.csv"); }, "f.csv: no data rows");
  expect_input_error([] { (void)parse_csv("x\n# only a header\n", "f.csv"); },
                     "f.csv: no data rows");
  // A long cell is cut in the message.
  try {
    (void)parse_csv("1\n" + std::string(5000, '9') + "z\n", "f.csv");
    ADD_FAILURE();
  } catch (const ngrc::InputError& e) {
    EXPECT_LT(std::string(e.what()).size(), 200U) << e.what();
  }
}

TEST(ReadCsv, NamesThePath) {
  const ScratchDir scratch("csv_test");
  const auto& dir = scratch.path();
  const auto p = scratch.write("d.csv", "a\n1\nq\n");
  expect_input_error([&] { (void)ngrc::read_csv(p); }, p.string() + ":3:1: 'q'");
  expect_input_error([&] { (void)ngrc::read_csv(dir / "missing.csv"); },
                     (dir / "missing.csv").string());
}

TEST(CsvWriter, NumbersRoundTripAndNonFiniteIsEmpty) {
  std::ostringstream os;
  ngrc::CsvWriter w(os, {"a", "b", "c", "d"});
  const double third = 1.0 / 3.0;
  w.cell(third).cell(std::numeric_limits<double>::quiet_NaN()).cell(7).cell("label");
  w.end_row();
  w.cell(-INFINITY).empty().cell(12345678901234LL).cell(1e-300);
  w.end_row();
  EXPECT_EQ(os.str(),
            "a,b,c,d\n" + ngrc::format_double(third) + ",,7,label\n,,12345678901234,1e-300\n");
  // What it writes, parse_csv reads back exactly (where finite).
  std::ostringstream os2;
  ngrc::CsvWriter w2(os2, {"x", "y"});
  w2.cell(third).cell(-2.5e-17);
  w2.end_row();
  const auto t = parse_csv(os2.str(), "s");
  EXPECT_EQ(t.values(0, 0), third);
  EXPECT_EQ(t.values(0, 1), -2.5e-17);
}

TEST(CsvWriter, RowsMustMatchTheHeaderAndTextMustNotBreakTheFormat) {
  std::ostringstream os;
  ngrc::CsvWriter w(os, {"a", "b"});
  w.cell(1.0);
  EXPECT_THROW(w.end_row(), std::logic_error);
  ngrc::CsvWriter free(os, {});
  free.cell(1).cell(2).cell(3);
  EXPECT_NO_THROW(free.end_row());
  EXPECT_THROW(free.cell("a,b"), std::invalid_argument);
  EXPECT_THROW(free.cell("line\nbreak"), std::invalid_argument);
  EXPECT_THROW(free.cell("\"quoted\""), std::invalid_argument);
}

}  // namespace
