#include "ngrc/core/plants/henon.hpp"

#include <cmath>

#include "ngrc/core/error.hpp"

namespace ngrc {

HenonMap::HenonMap(Parameters parameters, bool two_controls)
    : p_(parameters), two_controls_(two_controls) {
  for (const auto& [name, value, description] : this->parameters()) {
    if (!std::isfinite(value)) {
      throw InputError("plant " + std::string(this->name()) + ": parameter '" + name +
                       "' must be finite");
    }
  }
}

namespace {
HenonMap::Parameters apply_overrides(const ParameterMap& overrides, bool two_controls) {
  HenonMap::Parameters p;
  const std::string plant = two_controls ? "henon-mimo" : "henon";
  for (const auto& [name, value] : overrides) {
    if (name == "a") {
      p.a = value;
    } else if (name == "b") {
      p.b = value;
    } else if (name == "g") {
      p.g = value;
    } else if (name == "h" && two_controls) {
      p.h = value;
    } else {
      throw InputError("plant " + plant + ": unknown parameter '" + name + "' (known: a, b, g" +
                       (two_controls ? ", h)" : ")"));
    }
  }
  return p;
}
}  // namespace

std::unique_ptr<Plant> HenonMap::make(const ParameterMap& overrides) {
  return std::make_unique<HenonMap>(apply_overrides(overrides, false), false);
}

std::unique_ptr<Plant> HenonMap::make_mimo(const ParameterMap& overrides) {
  return std::make_unique<HenonMap>(apply_overrides(overrides, true), true);
}

std::string_view HenonMap::name() const {
  return two_controls_ ? "henon-mimo" : "henon";
}

std::vector<PlantParameter> HenonMap::parameters() const {
  std::vector<PlantParameter> out{
      {"a", p_.a, "quadratic coefficient"},
      {"b", p_.b, "contraction coefficient"},
      {"g", p_.g, "gain of u_1 on x"},
  };
  if (two_controls_) out.push_back({"h", p_.h, "gain of u_2 on y"});
  return out;
}

void HenonMap::step(std::span<const double> x, std::span<const double> u,
                    std::span<double> next) const noexcept {
  const double xi = x[0];
  const double yi = x[1];
  next[0] = 1.0 - p_.a * xi * xi + yi + p_.g * u[0];
  next[1] = p_.b * xi + (two_controls_ ? p_.h * u[1] : 0.0);
}

void HenonMap::jacobian(std::span<const double> x, std::span<const double> /*u*/,
                        std::span<double> d_state, std::span<double> d_control) const {
  // Column-major: d_state = [[-2 a x, 1], [b, 0]].
  d_state[0] = -2.0 * p_.a * x[0];
  d_state[1] = p_.b;
  d_state[2] = 1.0;
  d_state[3] = 0.0;
  d_control[0] = p_.g;
  d_control[1] = 0.0;
  if (two_controls_) {
    d_control[2] = 0.0;
    d_control[3] = p_.h;
  }
}

Region henon_trapping_region() {
  return Region::polygon({{-1.33, 0.42}, {1.32, 0.133}, {1.245, -0.14}, {-1.06, -0.5}});
}

Region HenonMap::sampling_region() const {
  return henon_trapping_region();
}

}  // namespace ngrc
