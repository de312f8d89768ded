// The values of the CLI's flags: one CLI11 validator for every number, and
// typed option helpers built on it, so that every subcommand reads numbers the
// same way and a bad value always gives one message naming the flag and text:
//   --seed: '-1' is not an integer in 0..18446744073709551615
//   --sigma-u: 'nan' is not a finite number >= 0
//
// Numbers are parsed by the core's strict parsers (ngrc/core/io.hpp): decimal
// only, the whole text, no '+', no "+-1", no hex, no nan or inf; the range is
// checked on the exact value before it is narrowed to the flag's type. (CLI11's
// own conversion accepts "nan", "0x10" and reads "010" as octal: ngrc never
// lets it convert a number.)
//
// A value refused by a validator is bad input: cli.cpp reports it as
// "ngrc: error: <message>" with exit code 1.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/fields.hpp"

namespace ngrc::cli {

/// The validator of numeric flags: an integer in [min, max], an unsigned
/// 64-bit integer in [0, max] (seeds), or a finite number within Limits
/// (inclusive; kPositive reads "> 0"). Optionally one word is accepted as
/// well ("auto").
class Number {
 public:
  [[nodiscard]] static Number integer(long long min, long long max);
  [[nodiscard]] static Number unsigned_integer(
      std::uint64_t max = std::numeric_limits<std::uint64_t>::max());
  [[nodiscard]] static Number real(Limits limits);
  /// The same check, accepting `word` too.
  [[nodiscard]] Number or_word(std::string word) const;

  /// The CLI11 validator of this check (it holds its own copy of it), for
  /// CLI::Option::check.
  [[nodiscard]] CLI::Validator validator() const;
  /// Empty if `text` is accepted, else the message (without the flag name,
  /// which CLI11 puts in front).
  [[nodiscard]] std::string operator()(const std::string& text) const { return check_text(text); }
  /// What the flag accepts, e.g. "an integer in 1..64", "a finite number >= 0".
  [[nodiscard]] std::string describe() const;
  /// The value of accepted text; throws InputError "WHAT: message" otherwise.
  [[nodiscard]] long long to_integer(std::string_view text, std::string_view what) const;
  [[nodiscard]] std::uint64_t to_unsigned(std::string_view text, std::string_view what) const;
  [[nodiscard]] double to_real(std::string_view text, std::string_view what) const;

 private:
  enum class Kind { integer, unsigned_integer, real };
  Number(Kind kind, long long min, long long max, std::uint64_t umax, Limits limits);
  /// Empty if `text` is accepted, else the message (without the flag name,
  /// which CLI11 puts in front).
  [[nodiscard]] std::string check_text(const std::string& text) const;

  Kind kind_;
  long long min_;
  long long max_;
  std::uint64_t umax_;
  Limits limits_;
  std::string word_;
};

/// The limits a core settings struct declares for `key` (its visit_fields),
/// so that a flag's range is the one the struct documents and validates.
template <class Settings>
[[nodiscard]] Limits field_limits(std::string_view key);

/// A bounded integer: [min, max] clipped to what T holds.
template <class T>
[[nodiscard]] Number integer_range(Limits limits);

// ---- Typed options (each bound to its target, checked by Number) ----------
// The target keeps its value when the flag is not given; its value is shown
// as the default in --help when `show_default` is set.

CLI::Option* add_int(CLI::App& cmd, const std::string& name, int& target, const Number& number,
                     const std::string& help, bool show_default = true);
CLI::Option* add_seed(CLI::App& cmd, const std::string& name, std::uint64_t& target,
                      const std::string& help);
CLI::Option* add_real(CLI::App& cmd, const std::string& name, double& target, const Number& number,
                      const std::string& help, bool show_default = true);
/// A comma-separated list, every piece checked ("2,,3" is refused).
CLI::Option* add_ints(CLI::App& cmd, const std::string& name, std::vector<int>& target,
                      const Number& number, const std::string& help);
CLI::Option* add_reals(CLI::App& cmd, const std::string& name, std::vector<double>& target,
                       const Number& number, const std::string& help);

/// A text flag that cannot be empty ("--model: the value is empty").
[[nodiscard]] CLI::Validator non_empty();

/// A flag naming a value of enum E (enum_names.hpp), e.g. --history hold|warmup.
template <NamedEnum E>
CLI::Option* add_enum(CLI::App& cmd, const std::string& name, E& target, const std::string& help);

// ---- Implementation of the templates ---------------------------------------

namespace detail {
// Records the Limits of one key (ignores sections: flags name top-level keys).
struct LimitsFinder {
  std::string_view key;
  std::optional<Limits> found;
  template <class K, class T, class D>
  void operator()(const K& k, T& /*member*/, const Limits& limits, const D& /*doc*/) {
    if (std::string_view(k) == key) found = limits;
  }
  template <class K, class T>
  void section(const K& /*key*/, T& /*member*/) {}
};
}  // namespace detail

template <class Settings>
Limits field_limits(std::string_view key) {
  Settings settings{};
  detail::LimitsFinder finder{key, std::nullopt};
  settings.visit_fields(finder);
  if (!finder.found) throw std::logic_error("field_limits: no setting '" + std::string(key) + "'");
  return *finder.found;
}

template <class T>
Number integer_range(Limits limits) {
  // Limits are doubles (an unbounded side is +-inf): clip to T before the cast.
  const auto lo = static_cast<double>(std::numeric_limits<T>::min());
  const auto hi = static_cast<double>(std::numeric_limits<T>::max());
  return Number::integer(static_cast<long long>(limits.min < lo ? lo : limits.min),
                         static_cast<long long>(limits.max > hi ? hi : limits.max));
}

template <NamedEnum E>
CLI::Option* add_enum(CLI::App& cmd, const std::string& name, E& target, const std::string& help) {
  CLI::Validator check(
      [](std::string& text) {
        try {
          (void)enum_from_name<E>(text);
          return std::string();
        } catch (const InputError& e) {
          return std::string(e.what());
        }
      },
      "", "enum");
  return cmd
      .add_option_function<std::string>(
          name, [&target](const std::string& text) { target = enum_from_name<E>(text); }, help)
      ->check(check)
      ->type_name([] {
        std::string names;
        for (const auto& [value, text] : EnumNames<E>::list)
          names += (names.empty() ? "" : "|") + std::string(text);
        return names;
      }())
      ->default_str(std::string(enum_name(target)));
}

}  // namespace ngrc::cli
