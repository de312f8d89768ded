// Random numbers whose algorithms are written down here, so that a seed gives
// bit-identical streams on every standard library and libm
// (std::normal_distribution is implementation-defined and therefore not used
// anywhere in ngrc).
//
//  - Engine: xoshiro256** (Blackman & Vigna 2018), seeded through splitmix64.
//  - uniform(): the top 53 bits of a draw, scaled to [0, 1).
//  - normal(): the ziggurat method (Marsaglia & Tsang, J. Stat. Softw. 5(8),
//    2000) with 128 layers in Doornik's double form (Doornik 2005, "An
//    improved ziggurat method to generate normal random samples"); tables
//    x_i, f(x_i) = exp(-x_i^2 / 2), r = x_1 and the layer area v in
//    ziggurat.hpp. One normal:
//      1. b = next(); layer i = b & 127 (bits 0-6), sign = bit 7,
//         z = (b >> 11) 2^-53 x_i (bits 11-63: a uniform on [0, 1) times x_i).
//      2. If z < x_{i+1}, return +-z (the box under the curve: about 98.8 %
//         of draws; inline, one draw, one table entry, no function call).
//      3. Layer 0 (then z >= r): the tail (Marsaglia 1964): repeat
//         a = -log(1 - U1) / r, c = -log(1 - U2) until 2c >= a^2, with
//         U1, U2 = uniform(); return +-(r + a).
//      4. Otherwise (a wedge): with U = uniform(), accept +-z if
//         f(x_i) + U (f(x_{i+1}) - f(x_i)) < f(z); else go to 1. (Most
//         points get this comparison's answer from a chord and a tangent
//         that bound f on the layer, without the exponential:
//         ziggurat::under_curve.)
//    exp and log in steps 3-4 are ziggurat::portable_exp / portable_log
//    (only +, -, *, / and exact scalings), not the libm's, so a stream is the
//    same bits on every IEEE-754 platform; step 1-2 uses one multiply.
//  - derive_seed(): splitmix64 chaining over (seed, indices...), used to give
//    every Monte-Carlo trial its own stream before any parallel work starts.
#pragma once

#include <bit>
#include <cstdint>
#include <initializer_list>

#include "ngrc/core/ziggurat.hpp"

namespace ngrc {

/// One step of splitmix64: a bijective 64-bit mixer.
[[nodiscard]] std::uint64_t splitmix64(std::uint64_t& state) noexcept;

/// A seed for the stream identified by `seed` and a path of indices, e.g.
/// derive_seed(seed, {experiment, grid_point, trial}). Distinct paths give
/// unrelated streams.
[[nodiscard]] std::uint64_t derive_seed(std::uint64_t seed,
                                        std::initializer_list<std::uint64_t> path) noexcept;

class Rng {
 public:
  explicit Rng(std::uint64_t seed) noexcept;

  /// A raw 64-bit draw (xoshiro256**).
  std::uint64_t next() noexcept {
    const std::uint64_t result = std::rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17U;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = std::rotl(s_[3], 45);
    return result;
  }
  /// Uniform on [0, 1) with 53 random bits.
  double uniform() noexcept { return static_cast<double>(next() >> 11U) * 0x1.0p-53; }
  /// Uniform on [lo, hi).
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }
  /// Standard normal N(0, 1), the ziggurat (steps 1-4 above).
  double normal() noexcept {
    const std::uint64_t b = next();
    const ziggurat::Layer& layer = ziggurat::kTables.layer[b & 127U];
    const double z = static_cast<double>(b >> 11U) * layer.scale;
    if (z < layer.bound) [[likely]]
      return ziggurat::with_sign(z, b);
    return normal_rare(b, z);
  }
  /// N(0, sigma^2).
  double normal(double sigma) noexcept { return sigma * normal(); }

 private:
  // Steps 3-4 for the draw b whose z failed step 2; a redraw starts at 1.
  double normal_rare(std::uint64_t b, double z) noexcept;
  std::uint64_t s_[4];
};

}  // namespace ngrc
