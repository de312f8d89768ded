// The one enum <-> string helper (enum_names.hpp), and every core enum on it.
#include "ngrc/core/enum_names.hpp"

#include <gtest/gtest.h>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/ridge.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/core/training_data.hpp"
#include "test_helpers.hpp"

namespace {

enum class Colour { red, green, blue };
enum class Single { only };

}  // namespace

template <>
struct ngrc::EnumNames<Colour> {
  static constexpr std::array<std::pair<Colour, std::string_view>, 3> list{
      {{Colour::red, "red"}, {Colour::green, "green"}, {Colour::blue, "blue"}}};
};
template <>
struct ngrc::EnumNames<Single> {
  static constexpr std::array<std::pair<Single, std::string_view>, 1> list{
      {{Single::only, "only"}}};
};

namespace {

static_assert(ngrc::NamedEnum<Colour>);
static_assert(!ngrc::NamedEnum<int>);
static_assert(ngrc::enum_name(Colour::green) == "green");  // usable at compile time

TEST(EnumNames, NamesAndValuesRoundTrip) {
  for (auto c : {Colour::red, Colour::green, Colour::blue}) {
    EXPECT_EQ(ngrc::enum_from_name<Colour>(ngrc::enum_name(c)), c);
  }
  EXPECT_EQ(ngrc::enum_name(static_cast<Colour>(17)), "unknown");
}

TEST(EnumNames, ChoicesReadAsAList) {
  EXPECT_EQ(ngrc::enum_choices<Colour>(), "red, green or blue");
  EXPECT_EQ(ngrc::enum_choices<Single>(), "only");
  EXPECT_EQ(ngrc::enum_choices<ngrc::HistoryInit>(), "hold or warmup");
}

TEST(EnumNames, UnknownNamesListTheChoices) {
  expect_input_error([] { (void)ngrc::enum_from_name<Colour>("Red"); },
                     "unknown value 'Red' (expected red, green or blue)");
  expect_input_error([] { (void)ngrc::enum_from_name<Colour>(""); }, "unknown value ''");
  expect_input_error([] { (void)ngrc::enum_from_name<Colour>(" red"); }, "unknown value ' red'");
  // A long value is cut in the message.
  try {
    (void)ngrc::enum_from_name<Colour>(std::string(10000, 'x'));
    ADD_FAILURE();
  } catch (const ngrc::InputError& e) {
    EXPECT_LT(std::string(e.what()).size(), 200U);
  }
}

template <class E>
void expect_round_trip(std::initializer_list<E> values,
                       std::initializer_list<std::string_view> names) {
  auto name = names.begin();
  for (E v : values) {
    EXPECT_EQ(ngrc::enum_name(v), *name);
    EXPECT_EQ(ngrc::enum_from_name<E>(*name), v);
    ++name;
  }
  EXPECT_EQ(ngrc::EnumNames<E>::list.size(), values.size()) << "every value is listed";
}

TEST(EnumNames, CoreEnumsUseTheHelper) {
  using ngrc::EscapeTest, ngrc::FitStatus, ngrc::HistoryInit, ngrc::RunStatus, ngrc::TrainStatus;
  expect_round_trip({HistoryInit::hold, HistoryInit::warmup}, {"hold", "warmup"});
  expect_round_trip({RunStatus::ok, RunStatus::diverged}, {"ok", "diverged"});
  expect_round_trip(
      {TrainStatus::ok, TrainStatus::rank_deficient, TrainStatus::non_finite, TrainStatus::escaped},
      {"ok", "rank_deficient", "non_finite", "escaped"});
  expect_round_trip(
      {FitStatus::ok, FitStatus::rank_deficient, FitStatus::non_finite, FitStatus::no_data},
      {"ok", "rank_deficient", "non_finite", "no_data"});
  expect_round_trip({EscapeTest::diverge, EscapeTest::region}, {"diverge", "region"});
  // The to_string kept for printing forwards to enum_name.
  EXPECT_EQ(ngrc::to_string(TrainStatus::escaped), "escaped");
  EXPECT_EQ(ngrc::to_string(RunStatus::diverged), "diverged");
}

}  // namespace
