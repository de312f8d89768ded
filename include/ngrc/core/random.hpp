// Random numbers whose algorithms are written down here, so that a seed gives
// bit-identical streams on every standard library (std::normal_distribution
// is implementation-defined and therefore not used anywhere in ngrc).
//
//  - Engine: xoshiro256** (Blackman & Vigna 2018), seeded through splitmix64.
//  - uniform(): the top 53 bits of a draw, scaled to [0, 1).
//  - normal(): Marsaglia's polar method; the second variate of each pair is
//    kept for the next call.
//  - derive_seed(): splitmix64 chaining over (seed, indices...), used to give
//    every Monte-Carlo trial its own stream before any parallel work starts.
#pragma once

#include <cstdint>
#include <initializer_list>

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
  std::uint64_t next() noexcept;
  /// Uniform on [0, 1) with 53 random bits.
  double uniform() noexcept;
  /// Uniform on [lo, hi).
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }
  /// Standard normal N(0, 1), Marsaglia polar method.
  double normal() noexcept;
  /// N(0, sigma^2).
  double normal(double sigma) noexcept { return sigma * normal(); }

 private:
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace ngrc
