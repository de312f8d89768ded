// A finiteness test of many doubles at once (internal to ngrc::core).
//
// Eigen's allFinite() evaluates (x - x) == (x - x), a floating-point
// subtraction and comparison per value. The fits and the alpha search test
// every design they are given, so they use this integer test instead: a
// double is inf or NaN exactly when its 11 exponent bits are all ones, i.e.
// when adding 1 to the exponent field carries into the sign bit. The carries
// of all values are OR-ed together without a branch, which the compiler
// vectorises with SSE2's 64-bit integer adds. The answer is allFinite()'s.
#pragma once

#include <Eigen/Core>
#include <bit>
#include <cstdint>

namespace ngrc::detail {

/// True when none of x[0], ..., x[len - 1] is inf or NaN (len <= 0: true).
inline bool all_finite(const double* x, Eigen::Index len) noexcept {
  constexpr std::uint64_t kExponent = 0x7ff0000000000000ULL;
  constexpr std::uint64_t kExponentOne = 0x0010000000000000ULL;
  constexpr std::uint64_t kSign = 0x8000000000000000ULL;
  std::uint64_t carries = 0;
  for (Eigen::Index i = 0; i < len; ++i) {
    carries |= (std::bit_cast<std::uint64_t>(x[i]) & kExponent) + kExponentOne;
  }
  return (carries & kSign) == 0;
}

/// all_finite of every coefficient of a dense matrix or vector.
template <class Derived>
bool all_finite(const Eigen::PlainObjectBase<Derived>& m) noexcept {
  return all_finite(m.data(), m.size());
}

}  // namespace ngrc::detail
