// A fast standard normal generator: the ziggurat method of Marsaglia & Tsang
// (J. Stat. Softw. 5, 8, 2000) with 128 layers, in the double-precision form
// of Doornik (2005, "An improved ziggurat method"), drawing from ngrc::Rng.
// It is NOT used by the experiments (their streams are Rng::normal's polar
// method); it is here to be measured, and to replace it once (issue 9).
//
// The algorithm, written down so that a seed gives one stream:
//  - Tables (built once): r = 3.442619855899, v = 9.91256303526217e-3,
//    f(x) = exp(-x^2 / 2); x_0 = v / f(r), x_1 = r,
//    x_{i+1} = sqrt(-2 log(v / x_i + f(x_i))) for i = 1..126, x_128 = 0.
//    Layer i (0..127) is the box [0, x_i] x [f(x_i), f(x_{i+1})] (layer 0:
//    the base strip with the tail beyond r), all of area v.
//  - One draw b = rng.next(): layer i = b & 127, sign = bit 7 of b, and
//    u = (b >> 11) 2^-53 in [0, 1). z = u x_i. If z < x_{i+1} (about 98.8 %
//    of draws), return +-z.
//  - Layer 0, z >= r (the tail, Marsaglia 1964): repeat a = -log(1 - U1) / r,
//    c = -log(1 - U2) until 2c >= a^2, with U1, U2 = rng.uniform(); return
//    +-(r + a).
//  - Otherwise (a wedge): with U = rng.uniform(), accept +-z if
//    f(x_i) + U (f(x_{i+1}) - f(x_i)) < f(z); else start again with a new b.
// The tables and the rare paths use std::exp, std::log and std::sqrt, as the
// polar method uses std::log and std::sqrt: a stream is reproducible on every
// platform whose libm rounds these alike (glibc does on every target).
#pragma once

#include <cstdint>

#include "ngrc/core/random.hpp"

namespace ngrc {

class ZigguratNormal {
 public:
  static constexpr int kLayers = 128;
  static constexpr double kR = 3.442619855899;
  static constexpr double kV = 9.91256303526217e-3;

  /// N(0, 1) from `rng`.
  double operator()(Rng& rng) const noexcept {
    for (;;) {
      const std::uint64_t b = rng.next();
      const auto i = static_cast<int>(b & 127U);
      const double u = static_cast<double>(b >> 11U) * 0x1.0p-53;
      const double z = u * x_[i];
      const bool negative = ((b >> 7U) & 1U) != 0;
      if (z < x_[i + 1]) return negative ? -z : z;
      const double accepted = slow(rng, i, z);
      if (accepted >= 0.0) return negative ? -accepted : accepted;
    }
  }

  /// The shared tables (built on first use, thread-safe).
  static const ZigguratNormal& instance();
  /// x_i, i = 0..128 (see above).
  [[nodiscard]] double x(int i) const { return x_[i]; }
  /// f(x_i).
  [[nodiscard]] double f(int i) const { return f_[i]; }

 private:
  ZigguratNormal();
  // The tail (layer 0) or a wedge: |value| >= 0 if accepted, -1 to redraw.
  double slow(Rng& rng, int i, double z) const noexcept;
  double x_[kLayers + 1];
  double f_[kLayers + 1];
};

/// ZigguratNormal::instance()(rng).
inline double normal_ziggurat(Rng& rng) noexcept {
  return ZigguratNormal::instance()(rng);
}

}  // namespace ngrc
