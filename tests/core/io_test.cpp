// The one splitter and the strict number parsers of ngrc (io.hpp).
#include "ngrc/core/io.hpp"

#include <gtest/gtest.h>
#include <climits>
#include <cstdint>

#include "ngrc/core/error.hpp"
#include "test_helpers.hpp"

namespace {

TEST(Split, PiecesBetweenSeparatorsUntrimmed) {
  EXPECT_EQ(ngrc::split("a,b, c", ','), (std::vector<std::string_view>{"a", "b", " c"}));
  EXPECT_EQ(ngrc::split("", ','), (std::vector<std::string_view>{""}));
  EXPECT_EQ(ngrc::split(",", ','), (std::vector<std::string_view>{"", ""}));
  EXPECT_EQ(ngrc::trim(" \t x y \r"), "x y");
}

TEST(ParseFiniteDouble, AcceptsDecimalAndScientific) {
  EXPECT_EQ(ngrc::parse_finite_double("0.9", "--gain"), 0.9);
  EXPECT_EQ(ngrc::parse_finite_double("-1e-3", "--gain"), -1e-3);
  EXPECT_EQ(ngrc::parse_finite_double("+2.5", "--gain"), 2.5);
  EXPECT_EQ(ngrc::parse_finite_double("1E3", "--gain"), 1000.0);
}

TEST(ParseFiniteDouble, RefusesEverythingElseNamingTheSource) {
  auto bad = [](const std::string& text, const std::string& fragment) {
    expect_input_error([&] { (void)ngrc::parse_finite_double(text, "--gain"); }, fragment);
  };
  bad("", "--gain: '' is not a number");
  bad("abc", "--gain: 'abc' is not a number");
  // Regression: "+-1" was read as -1 (the '+' was skipped before from_chars).
  bad("+-1", "--gain: '+-1' is not a number");
  bad("++1", "is not a number");
  bad("+", "is not a number");
  bad("0x10", "is not a number");
  bad(" 1", "is not a number");
  bad("1 ", "is not a number");
  bad("1 2", "is not a number");
  bad("nan", "--gain: 'nan' is not a finite number");
  bad("-inf", "is not a finite number");
  bad("infinity", "is not a finite number");
  bad("1e999", "--gain: '1e999' is not a finite number");
}

TEST(ParseInteger, ExactDigitsInRange) {
  EXPECT_EQ(ngrc::parse_integer("42", "--steps", 0, 100), 42);
  EXPECT_EQ(ngrc::parse_integer("-7", "n", -10, 10), -7);
  EXPECT_EQ(ngrc::parse_integer("9223372036854775807", "n", LLONG_MIN, LLONG_MAX), LLONG_MAX);
  EXPECT_EQ(ngrc::parse_integer("-9223372036854775808", "n", LLONG_MIN, LLONG_MAX), LLONG_MIN);
}

TEST(ParseInteger, RefusesSignsSpacesHexAndFractions) {
  auto bad = [](const std::string& text, const std::string& fragment) {
    expect_input_error([&] { (void)ngrc::parse_integer(text, "--steps", 0, 1000); }, fragment);
  };
  bad("", "--steps: '' is not an integer");
  bad("+1", "--steps: '+1' is not an integer");
  bad("+-1", "is not an integer");
  bad("--1", "is not an integer");
  bad("0x10", "is not an integer");
  bad("1.0", "is not an integer");
  bad("1e3", "is not an integer");
  bad(" 1", "is not an integer");
  bad("1 ", "is not an integer");
  bad("1 0", "is not an integer");
  bad("inf", "is not an integer");
  bad("nan", "is not an integer");
  bad("-", "is not an integer");
  bad("1001", "--steps: must be in 0..1000, got 1001");
  bad("-1", "--steps: must be in 0..1000, got -1");
  // Out of the 64-bit range: the text itself is reported, never a wrapped value.
  bad("99999999999999999999", "must be in 0..1000, got 99999999999999999999");
  expect_input_error([] { (void)ngrc::parse_integer("2147483648", "taps", 1, INT_MAX); },
                     "taps: must be in 1..2147483647, got 2147483648");
}

TEST(ParseUnsigned, SeedsUpTo2To64Minus1) {
  EXPECT_EQ(ngrc::parse_unsigned("18446744073709551615", "--seed"), UINT64_MAX);
  EXPECT_EQ(ngrc::parse_unsigned("0", "--seed"), 0U);
  // Regression: --seed -1 was taken as 2^64 - 1.
  expect_input_error([] { (void)ngrc::parse_unsigned("-1", "--seed"); },
                     "--seed: must be in 0..18446744073709551615, got -1");
  expect_input_error([] { (void)ngrc::parse_unsigned("18446744073709551616", "--seed"); },
                     "got 18446744073709551616");
  expect_input_error([] { (void)ngrc::parse_unsigned("+1", "--seed"); }, "is not an integer");
  expect_input_error([] { (void)ngrc::parse_unsigned("1.5", "--seed"); }, "is not an integer");
  expect_input_error([] { (void)ngrc::parse_unsigned("11", "--n", 10); },
                     "must be in 0..10, got 11");
}

TEST(ReadFile, RefusesDevicesDirectoriesAndMissingFiles) {
  // Regression: `--target file:/dev/zero` read without end.
  expect_input_error([] { (void)ngrc::read_file("/dev/zero"); }, "'/dev/zero': not a regular file");
  expect_input_error([] { (void)ngrc::read_file("/"); }, "'/': it is a directory");
  expect_input_error([] { (void)ngrc::read_file("/no/such/file"); }, "no such file");
}

TEST(Abbreviate, CutsLongText) {
  EXPECT_EQ(ngrc::abbreviate("short"), "short");
  EXPECT_EQ(ngrc::abbreviate(std::string(100, 'a'), 5), "aaaaa...");
  expect_input_error([] { (void)ngrc::parse_integer(std::string(10000, '1') + "x", "n", 0, 1); },
                     "...' is not an integer");
}

}  // namespace
