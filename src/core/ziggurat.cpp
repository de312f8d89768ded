#include "ngrc/core/ziggurat.hpp"

#include <cmath>

namespace ngrc {

namespace {
double density(double x) {
  return std::exp(-0.5 * x * x);
}
}  // namespace

ZigguratNormal::ZigguratNormal() {
  x_[0] = kV / density(kR);
  x_[1] = kR;
  for (int i = 1; i < kLayers - 1; ++i)
    x_[i + 1] = std::sqrt(-2.0 * std::log(kV / x_[i] + density(x_[i])));
  x_[kLayers] = 0.0;
  for (int i = 0; i <= kLayers; ++i) f_[i] = density(x_[i]);
}

const ZigguratNormal& ZigguratNormal::instance() {
  static const ZigguratNormal tables;
  return tables;
}

double ZigguratNormal::slow(Rng& rng, int i, double z) const noexcept {
  if (i == 0) {
    double a = 0.0;
    double c = 0.0;
    do {
      a = -std::log(1.0 - rng.uniform()) / kR;
      c = -std::log(1.0 - rng.uniform());
    } while (2.0 * c < a * a);
    return kR + a;
  }
  const double y = f_[i] + rng.uniform() * (f_[i + 1] - f_[i]);
  return y < density(z) ? z : -1.0;
}

}  // namespace ngrc
