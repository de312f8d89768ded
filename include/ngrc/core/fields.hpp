// The field-visitor protocol shared by every settings struct.
//
// A struct with settings has
//
//     template <class V> void visit_fields(V& v);
//
// which calls v(key, member, limits, doc) once per setting, in a fixed order,
// and v.section(key, member) once per nested settings struct. One list per
// struct then drives every reader and writer of those settings: experiment
// TOML (unknown keys, wrong types and out-of-range values are errors naming
// file, line and key), the JSON written beside results, `--set key=value`
// overrides and the CLI's flags. Each visitor decides what it does with a
// member (read it, write it, document it).
#pragma once

#include <limits>

namespace ngrc {

/// Bounds of a numeric setting (inclusive), for the setting itself or for each
/// element of a list setting; checked on load and by validate().
struct Limits {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
};
inline constexpr Limits kAny{};
inline constexpr Limits kNonNegative{0.0, std::numeric_limits<double>::infinity()};
inline constexpr Limits kPositive{std::numeric_limits<double>::min(),
                                  std::numeric_limits<double>::infinity()};
inline constexpr Limits kAtLeastOne{1.0, std::numeric_limits<double>::infinity()};

}  // namespace ngrc
