#include "ngrc/core/plant.hpp"

#include <stdexcept>

namespace ngrc {

void advance(const Plant& plant, std::span<const double> x, std::span<const double> u,
             std::span<const double> sigma, Rng& rng, std::span<double> next) noexcept {
  plant.step(x, u, next);
  for (std::size_t k = 0; k < sigma.size(); ++k) {
    if (sigma[k] != 0.0) next[k] += rng.normal(sigma[k]);
  }
}

double parameter_value(const Plant& plant, std::string_view name) {
  for (const auto& p : plant.parameters()) {
    if (p.name == name) return p.value;
  }
  throw std::out_of_range("plant has no parameter '" + std::string(name) + "'");
}

}  // namespace ngrc
