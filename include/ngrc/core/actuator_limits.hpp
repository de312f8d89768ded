// Actuator limits: what a real actuator can deliver, applied to the u of the
// control law (Eq. 8) after it is computed.
//
//   bounds:  u_min,k <= u_k <= u_max,k                  (per control k)
//   rate:    |u_k,i - u_k,i-1| <= r_k                   (from the second step on)
//
// Both are applied together as one clamp into the interval
//   [ max(u_min,k, u_k,i-1 - r_k),  min(u_max,k, u_k,i-1 + r_k) ],
// which is never empty because u_k,i-1 itself lies within the bounds. The first
// step has no previous u, so only the bounds apply to it.
//
// What saturation does to Eq. 10: the law asks for u_i with
// W_u u_i = r_i (controller.hpp); the actuator delivers u_sat,i instead, so a
// perfectly learned model gives
//     e_{i+1} = K e_i + W_u (u_sat,i - u_i),
// not e_{i+1} = K e_i. While a limit binds, the error no longer decays at the
// rate K: it is driven by the clipped part of u. Once the limits stop binding,
// Eq. 10 holds again from the error then reached. Limits that never bind
// change nothing: the clamp returns u unchanged, bit for bit.
#pragma once

#include <span>
#include <string_view>
#include <vector>

namespace ngrc {

struct ActuatorLimits {
  /// Per control component; empty: unbounded. One value applies to every
  /// component. -inf / +inf are allowed and mean "no bound".
  std::vector<double> lower;
  std::vector<double> upper;
  /// Largest |u_i - u_{i-1}| per control component (> 0, may be +inf); empty:
  /// no rate limit. One value applies to every component.
  std::vector<double> rate;

  /// True if any bound or rate is given.
  [[nodiscard]] bool active() const { return !lower.empty() || !upper.empty() || !rate.empty(); }

  /// What errors call the three lists: the keys of a settings file, or the
  /// flags of the CLI ("--u-min", ...).
  struct Names {
    std::string_view lower = "u_min";
    std::string_view upper = "u_max";
    std::string_view rate = "u_rate";
  };

  /// Throws InputError (naming u_min / u_max / u_rate, or `names`, and the
  /// value) for a list that has neither 1 nor control_dim entries, a NaN, a
  /// lower bound of +inf or an upper bound of -inf (no finite u fits), an
  /// upper bound below the lower one, or a rate that is not > 0.
  void validate(int control_dim, const Names& names) const;
  void validate(int control_dim) const { validate(control_dim, Names{}); }

  /// The limits with every list expanded to control_dim entries (-inf, +inf,
  /// +inf where not given). Calls validate(control_dim).
  [[nodiscard]] ActuatorLimits expanded(int control_dim) const;
};

/// Clamps `u` in place into the limits (`limits` must be expanded() to
/// u.size()). `previous` is u_{i-1}, or empty at the first step (no rate
/// limit then). Returns true if any component changed. No allocation.
bool saturate(const ActuatorLimits& limits, std::span<const double> previous,
              std::span<double> u) noexcept;

}  // namespace ngrc
