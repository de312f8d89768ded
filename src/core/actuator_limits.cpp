#include "ngrc/core/actuator_limits.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>

#include "ngrc/core/error.hpp"

namespace ngrc {
namespace {

// "u_min" for a single value, "u_min[2]" for component 2 of a per-control list.
std::string entry_name(std::string_view name, const std::vector<double>& list, std::size_t k) {
  return list.size() == 1 ? std::string(name) : fmt::format("{}[{}]", name, k);
}

void check_count(std::string_view name, const std::vector<double>& list, int control_dim) {
  if (list.empty() || list.size() == 1 || static_cast<int>(list.size()) == control_dim) return;
  std::string values;
  for (std::size_t k = 0; k < list.size(); ++k) {
    values += fmt::format("{}{}", k == 0 ? "" : ",", list[k]);
  }
  if (control_dim == 1) {
    throw InputError(
        fmt::format("{} needs 1 value (one control), got {}: {}", name, list.size(), values));
  }
  throw InputError(
      fmt::format("{} needs 1 value (for every control) or {} (one per control), got {}: {}", name,
                  control_dim, list.size(), values));
}

// Component k of a list broadcast to every control, or `fallback` if empty.
double component(const std::vector<double>& list, std::size_t k, double fallback) {
  if (list.empty()) return fallback;
  return list.size() == 1 ? list[0] : list[k];
}

}  // namespace

void ActuatorLimits::validate(int control_dim, const Names& names) const {
  check_count(names.lower, lower, control_dim);
  check_count(names.upper, upper, control_dim);
  check_count(names.rate, rate, control_dim);
  for (std::size_t k = 0; k < lower.size(); ++k) {
    // +inf as a lower bound admits no finite u: the actuator would be told inf.
    if (std::isnan(lower[k]) || lower[k] == std::numeric_limits<double>::infinity()) {
      throw InputError(fmt::format("{} must be a number below +inf, got {}",
                                   entry_name(names.lower, lower, k), lower[k]));
    }
  }
  for (std::size_t k = 0; k < upper.size(); ++k) {
    if (std::isnan(upper[k]) || upper[k] == -std::numeric_limits<double>::infinity()) {
      throw InputError(fmt::format("{} must be a number above -inf, got {}",
                                   entry_name(names.upper, upper, k), upper[k]));
    }
  }
  for (std::size_t k = 0; k < rate.size(); ++k) {
    if (!(rate[k] > 0.0)) {  // also refuses NaN
      throw InputError(fmt::format("{} must be > 0 (may be inf), got {}",
                                   entry_name(names.rate, rate, k), rate[k]));
    }
  }
  if (lower.empty() || upper.empty()) return;
  const std::size_t n = std::max(lower.size(), upper.size());
  for (std::size_t k = 0; k < n; ++k) {
    const double lo = component(lower, k, 0.0);
    const double hi = component(upper, k, 0.0);
    if (hi < lo) {
      throw InputError(fmt::format("{} = {} is below {} = {}", entry_name(names.upper, upper, k),
                                   hi, entry_name(names.lower, lower, k), lo));
    }
  }
}

ActuatorLimits ActuatorLimits::expanded(int control_dim) const {
  validate(control_dim);
  constexpr double inf = std::numeric_limits<double>::infinity();
  ActuatorLimits out;
  const auto n = static_cast<std::size_t>(control_dim);
  out.lower.resize(n);
  out.upper.resize(n);
  out.rate.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    out.lower[k] = component(lower, k, -inf);
    out.upper[k] = component(upper, k, inf);
    out.rate[k] = component(rate, k, inf);
  }
  return out;
}

bool saturate(const ActuatorLimits& limits, std::span<const double> previous,
              std::span<double> u) noexcept {
  bool changed = false;
  for (std::size_t k = 0; k < u.size(); ++k) {
    double lo = limits.lower[k];
    double hi = limits.upper[k];
    if (!previous.empty()) {
      // previous[k] lies in [lower, upper], so lo <= previous[k] <= hi: never empty.
      lo = std::max(lo, previous[k] - limits.rate[k]);
      hi = std::min(hi, previous[k] + limits.rate[k]);
    }
    // Only a u outside [lo, hi] is touched, so limits that never bind return
    // u bit for bit. A NaN u (a non-finite state) passes through unchanged.
    if (u[k] < lo) {
      u[k] = lo;
      changed = true;
    } else if (u[k] > hi) {
      u[k] = hi;
      changed = true;
    }
  }
  return changed;
}

}  // namespace ngrc
