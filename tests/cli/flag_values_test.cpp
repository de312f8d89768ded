// The one validator of the CLI's numeric flags (flag_values.hpp), on its own:
// what it accepts, what it refuses and the message it gives.
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "flag_values.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/training_data.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::cli::Number;

// The validator's message for `text` (empty: accepted).
std::string check(const Number& n, std::string text) {
  return n(text);
}

TEST(Number, RefusesEveryOtherSpellingOfANumber) {
  const std::vector<Number> numbers{Number::integer(-5, 5), Number::unsigned_integer(),
                                    Number::real(ngrc::kAny)};
  for (const auto& n : numbers) {
    for (const std::string bad : {"", " 1", "1 ", "+1", "+-1", "-+1", "0x10", "1x", "1,2", "nan",
                                  "inf", "-inf", "NaN", "1e999", "--1", "1..2"}) {
      EXPECT_EQ(check(n, bad), "'" + bad + "' is not " + n.describe()) << bad;
    }
  }
}

TEST(Number, IntegersAreExactAndInRange) {
  const Number n = Number::integer(0, 10);
  EXPECT_EQ(check(n, "0"), "");
  EXPECT_EQ(check(n, "10"), "");
  EXPECT_EQ(check(n, "11"), "'11' is not an integer in 0..10");
  EXPECT_EQ(check(n, "-1"), "'-1' is not an integer in 0..10");
  EXPECT_EQ(check(n, "1.0"), "'1.0' is not an integer in 0..10");
  EXPECT_EQ(check(n, "1e1"), "'1e1' is not an integer in 0..10");
  // "010" is ten, not octal eight (CLI11's own conversion would read 8).
  EXPECT_EQ(n.to_integer("010", "--n"), 10);
  // Far beyond long long: refused, not wrapped.
  EXPECT_NE(check(n, "99999999999999999999"), "");
  expect_input_error([&] { (void)n.to_integer("11", "--n"); }, "--n: '11' is not an integer");
}

TEST(Number, SeedsCoverAllOf64BitsAndNothingNegative) {
  const Number n = Number::unsigned_integer();
  EXPECT_EQ(n.to_unsigned("18446744073709551615", "--seed"), UINT64_MAX);
  EXPECT_EQ(check(n, "-1"), "'-1' is not an integer in 0..18446744073709551615");
  EXPECT_EQ(check(n, "-0"), "'-0' is not an integer in 0..18446744073709551615");
  EXPECT_NE(check(n, "18446744073709551616"), "");
}

TEST(Number, RealsAreFiniteAndWithinTheirLimits) {
  EXPECT_EQ(Number::real(ngrc::kNonNegative).describe(), "a finite number >= 0");
  EXPECT_EQ(Number::real(ngrc::kPositive).describe(), "a finite number > 0");
  EXPECT_EQ(Number::real(ngrc::Limits{0, 1}).describe(), "a number in [0, 1]");
  const Number n = Number::real(ngrc::kPositive);
  EXPECT_EQ(check(n, "0"), "'0' is not a finite number > 0");
  EXPECT_EQ(check(n, "-0"), "'-0' is not a finite number > 0");
  EXPECT_EQ(check(n, "1e-300"), "");
  EXPECT_EQ(n.to_real("1e3", "--b"), 1000.0);
  EXPECT_EQ(n.to_real("0.1", "--b"), 0.1);  // exactly the double nearest 0.1
}

TEST(Number, OrWordAcceptsOneWordMore) {
  const Number n = Number::real(ngrc::kNonNegative).or_word("auto");
  EXPECT_EQ(check(n, "auto"), "");
  EXPECT_EQ(check(n, "Auto"), "'Auto' is not a finite number >= 0 or 'auto'");
  EXPECT_EQ(check(Number::real(ngrc::kNonNegative), "auto"), "'auto' is not a finite number >= 0");
}

TEST(FieldLimits, FlagsTakeTheRangesTheCoreStructsDeclare) {
  const auto points = ngrc::cli::field_limits<ngrc::TrainingDataOptions>("points");
  EXPECT_EQ(points.min, 1);
  EXPECT_EQ(points.max, ngrc::kMaxTrainPoints);
  EXPECT_EQ(ngrc::cli::integer_range<int>(points).describe(), "an integer in 1..10000000");
  // An unbounded side is clipped to what the flag's type holds.
  EXPECT_EQ(ngrc::cli::integer_range<int>(ngrc::kAtLeastOne).describe(),
            "an integer in 1..2147483647");
  EXPECT_THROW((void)ngrc::cli::field_limits<ngrc::FeatureSpec>("nope"), std::logic_error);
}

TEST(TypedOptions, AValidatorMessageNamesTheFlag) {
  CLI::App app;
  int steps = 150;
  ngrc::cli::add_int(app, "--steps", steps, Number::integer(0, 10), "iterations");
  const char* bad[] = {"app", "--steps", "0x10"};
  try {
    app.parse(3, bad);
    ADD_FAILURE() << "accepted 0x10";
  } catch (const CLI::ValidationError& e) {
    EXPECT_STREQ(e.what(), "--steps: '0x10' is not an integer in 0..10");
  }
  EXPECT_EQ(steps, 150);
  CLI::App ok;
  ngrc::cli::add_int(ok, "--steps", steps, Number::integer(0, 10), "iterations");
  const char* good[] = {"app", "--steps", "7"};
  ok.parse(3, good);
  EXPECT_EQ(steps, 7);
}

}  // namespace
