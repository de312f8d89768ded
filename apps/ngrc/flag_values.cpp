#include "flag_values.hpp"

#include <fmt/format.h>

#include <cmath>
#include <utility>

#include "ngrc/core/io.hpp"

namespace ngrc::cli {

namespace {

// "a finite number >= 0", "... > 0", "... in [a, b]" for the limits of a real.
std::string describe_limits(const Limits& limits) {
  const bool low = std::isfinite(limits.min);
  const bool high = std::isfinite(limits.max);
  if (low && limits.min == kPositive.min && !high) return "a finite number > 0";
  if (low && high) {
    return fmt::format("a number in [{}, {}]", format_double(limits.min),
                       format_double(limits.max));
  }
  if (low) return fmt::format("a finite number >= {}", format_double(limits.min));
  if (high) return fmt::format("a finite number <= {}", format_double(limits.max));
  return "a finite number";
}

}  // namespace

Number::Number(Kind kind, long long min, long long max, std::uint64_t umax, Limits limits)
    : kind_(kind), min_(min), max_(max), umax_(umax), limits_(limits) {}

CLI::Validator Number::validator() const {
  // CLI11 calls the function with the flag's text and puts "--flag: " before
  // a non-empty result. The check never changes the text. (No description:
  // CLI11 would glue it to the type name; the helpers below append it to the
  // help text instead.)
  CLI::Validator v([copy = *this](std::string& text) { return copy.check_text(text); },
                   std::string());
  v.non_modifying();
  return v;
}

Number Number::integer(long long min, long long max) {
  return Number(Kind::integer, min, max, 0, kAny);
}

Number Number::unsigned_integer(std::uint64_t max) {
  return Number(Kind::unsigned_integer, 0, 0, max, kAny);
}

Number Number::real(Limits limits) {
  return Number(Kind::real, 0, 0, 0, limits);
}

Number Number::or_word(std::string word) const {
  Number n(kind_, min_, max_, umax_, limits_);
  n.word_ = std::move(word);
  return n;
}

std::string Number::describe() const {
  std::string text;
  switch (kind_) {
    case Kind::integer: text = fmt::format("an integer in {}..{}", min_, max_); break;
    case Kind::unsigned_integer: text = fmt::format("an integer in 0..{}", umax_); break;
    case Kind::real: text = describe_limits(limits_); break;
  }
  if (!word_.empty()) text += fmt::format(" or '{}'", word_);
  return text;
}

std::string Number::check_text(const std::string& text) const {
  if (!word_.empty() && text == word_) return {};
  // Every failure gives the same message: the text and what is accepted. The
  // core parsers refuse hex, spaces, "+-1", nan, inf and trailing junk; a
  // leading '+' is refused here too, so that a number is written one way.
  bool ok = !text.empty() && text.front() != '+';
  if (ok) {
    try {
      switch (kind_) {
        case Kind::integer: (void)parse_integer(text, "", min_, max_); break;
        case Kind::unsigned_integer: (void)parse_unsigned(text, "", umax_); break;
        case Kind::real: {
          const double v = parse_finite_double(text, "");
          ok = v >= limits_.min && v <= limits_.max;
          break;
        }
      }
    } catch (const InputError&) {
      ok = false;
    }
  }
  if (ok) return {};
  return fmt::format("'{}' is not {}", abbreviate(text), describe());
}

long long Number::to_integer(std::string_view text, std::string_view what) const {
  const std::string message = check_text(std::string(text));
  if (!message.empty() || kind_ != Kind::integer) {
    throw InputError(fmt::format("{}: {}", what, message));
  }
  return parse_integer(text, what, min_, max_);
}

std::uint64_t Number::to_unsigned(std::string_view text, std::string_view what) const {
  const std::string message = check_text(std::string(text));
  if (!message.empty() || kind_ != Kind::unsigned_integer) {
    throw InputError(fmt::format("{}: {}", what, message));
  }
  return parse_unsigned(text, what, umax_);
}

double Number::to_real(std::string_view text, std::string_view what) const {
  const std::string message = check_text(std::string(text));
  if (!message.empty() || kind_ != Kind::real) {
    throw InputError(fmt::format("{}: {}", what, message));
  }
  return parse_finite_double(text, what);
}

// ---- Typed options ----------------------------------------------------------
// Each option is a text option checked by `number` (the message then names the
// flag) whose callback converts the accepted text into the target. The help
// text ends with what the flag accepts, so every range is documented.

namespace {
std::string with_range(const std::string& help, const Number& number) {
  return fmt::format("{} ({})", help, number.describe());
}
std::string with_each_range(const std::string& help, const Number& number) {
  return fmt::format("{} (each {})", help, number.describe());
}
}  // namespace

CLI::Option* add_int(CLI::App& cmd, const std::string& name, int& target, const Number& number,
                     const std::string& help, bool show_default) {
  CLI::Option* o = cmd.add_option_function<std::string>(
                          name,
                          [&target, number, name](const std::string& text) {
                            target = static_cast<int>(number.to_integer(text, name));
                          },
                          with_range(help, number))
                       ->check(number.validator());
  if (show_default) o->default_str(std::to_string(target));
  return o;
}

CLI::Option* add_seed(CLI::App& cmd, const std::string& name, std::uint64_t& target,
                      const std::string& help) {
  const Number number = Number::unsigned_integer();
  return cmd
      .add_option_function<std::string>(
          name,
          [&target, number, name](const std::string& text) {
            target = number.to_unsigned(text, name);
          },
          with_range(help, number))
      ->check(number.validator())
      ->default_str(std::to_string(target));
}

CLI::Option* add_real(CLI::App& cmd, const std::string& name, double& target, const Number& number,
                      const std::string& help, bool show_default) {
  CLI::Option* o = cmd.add_option_function<std::string>(
                          name,
                          [&target, number, name](const std::string& text) {
                            target = number.to_real(text, name);
                          },
                          with_range(help, number))
                       ->check(number.validator());
  if (show_default) o->default_str(format_double(target));
  return o;
}

// A list is one text, split at ',' by the core's splitter: every piece is
// checked, so "2,,3" is refused for its empty piece (CLI11's own delimiter
// would drop it silently).
CLI::Validator each_piece(const Number& number) {
  return CLI::Validator(
      [number](std::string& text) {
        for (auto piece : split(text, ',')) {
          std::string message = number(std::string(piece));
          if (!message.empty()) return message;
        }
        return std::string();
      },
      "", "list");
}

CLI::Option* add_ints(CLI::App& cmd, const std::string& name, std::vector<int>& target,
                      const Number& number, const std::string& help) {
  std::vector<std::string> shown;
  for (int v : target) shown.push_back(std::to_string(v));
  return cmd
      .add_option_function<std::string>(
          name,
          [&target, number, name](const std::string& text) {
            target.clear();
            for (auto piece : split(text, ','))
              target.push_back(static_cast<int>(number.to_integer(piece, name)));
          },
          with_each_range(help, number))
      ->check(each_piece(number))
      ->default_str(fmt::format("{}", fmt::join(shown, ",")));
}

CLI::Option* add_reals(CLI::App& cmd, const std::string& name, std::vector<double>& target,
                       const Number& number, const std::string& help) {
  return cmd
      .add_option_function<std::string>(
          name,
          [&target, number, name](const std::string& text) {
            target.clear();
            for (auto piece : split(text, ',')) target.push_back(number.to_real(piece, name));
          },
          with_each_range(help, number))
      ->check(each_piece(number));
}

CLI::Validator non_empty() {
  return CLI::Validator(
      [](std::string& text) { return text.empty() ? std::string("the value is empty") : ""; }, "",
      "non-empty");
}

}  // namespace ngrc::cli
