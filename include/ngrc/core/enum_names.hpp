// The one enum <-> string helper. Each named enum specialises EnumNames beside
// its declaration with the list of (value, name) pairs:
//
//     template <>
//     struct EnumNames<HistoryInit> {
//       static constexpr std::array<std::pair<HistoryInit, std::string_view>, 2> list{
//           {{HistoryInit::hold, "hold"}, {HistoryInit::warmup, "warmup"}}};
//     };
//
// and enum_name / enum_from_name / enum_choices then work for it. Messages of
// enum_from_name do not name the source: callers prefix the key or flag.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <utility>

#include "ngrc/core/error.hpp"

namespace ngrc {

template <class E>
struct EnumNames;

template <class E>
concept NamedEnum = requires {
  EnumNames<E>::list;
};

/// The name of `value`; "unknown" for a value outside the list (a cast).
template <NamedEnum E>
[[nodiscard]] constexpr std::string_view enum_name(E value) {
  for (const auto& [v, name] : EnumNames<E>::list) {
    if (v == value) return name;
  }
  return "unknown";
}

/// The names in list order: "a" / "a or b" / "a, b or c".
template <NamedEnum E>
[[nodiscard]] std::string enum_choices() {
  const auto& list = EnumNames<E>::list;
  std::string out;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (i > 0) out += i + 1 == list.size() ? " or " : ", ";
    out += list[i].second;
  }
  return out;
}

/// The value named `text` (exact, case-sensitive). Throws InputError
/// "unknown value 'x' (expected a or b)".
template <NamedEnum E>
[[nodiscard]] E enum_from_name(std::string_view text) {
  for (const auto& [v, name] : EnumNames<E>::list) {
    if (name == text) return v;
  }
  // Cap what is echoed, so that a long value cannot flood the message.
  constexpr std::size_t kEcho = 60;
  std::string shown(text.substr(0, kEcho));
  if (text.size() > kEcho) shown += "...";
  throw InputError("unknown value '" + shown + "' (expected " + enum_choices<E>() + ")");
}

}  // namespace ngrc
