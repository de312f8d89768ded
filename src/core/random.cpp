#include "ngrc/core/random.hpp"

namespace ngrc {

std::uint64_t splitmix64(std::uint64_t& state) noexcept {
  std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30U)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27U)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31U);
}

std::uint64_t derive_seed(std::uint64_t seed, std::initializer_list<std::uint64_t> path) noexcept {
  std::uint64_t state = seed;
  std::uint64_t out = splitmix64(state);
  for (std::uint64_t index : path) {
    state = out ^ (index + 0x632be59bd9b4e019ULL);
    out = splitmix64(state);
  }
  return out;
}

Rng::Rng(std::uint64_t seed) noexcept {
  std::uint64_t state = seed;
  for (auto& word : s_) word = splitmix64(state);
}

double Rng::normal_rare(std::uint64_t b, double z) noexcept {
  const ziggurat::Tables& t = ziggurat::kTables;
  for (;;) {
    const auto i = static_cast<int>(b & 127U);
    if (i == 0) {
      // The tail beyond r: r + a with a ~ Exp(r) accepted with probability
      // exp(-a^2 / 2) (Marsaglia 1964). 1 - U lies in (0, 1], a normal number.
      double a = 0.0;
      double c = 0.0;
      do {
        a = -ziggurat::portable_log(1.0 - uniform()) / ziggurat::kR;
        c = -ziggurat::portable_log(1.0 - uniform());
      } while (2.0 * c < a * a);
      return ziggurat::with_sign(ziggurat::kR + a, b);
    }
    // A wedge: the point (z, y) of the box lies under the curve.
    const double y = t.f[i] + uniform() * (t.f[i + 1] - t.f[i]);
    if (ziggurat::under_curve(i, z, y)) return ziggurat::with_sign(z, b);
    b = next();
    const ziggurat::Layer& layer = t.layer[b & 127U];
    z = static_cast<double>(b >> 11U) * layer.scale;
    if (z < layer.bound) return ziggurat::with_sign(z, b);
  }
}

}  // namespace ngrc
