// The Tinkerbell map, u on x (Nusse & Yorke, Dynamics: Numerical Explorations, 1994):
//     x[i+1] = x^2 - y^2 + a x + b y + u[i],   y[i+1] = 2 x y + c x + d y.
// Its basin has holes: the region is a box inside it, checked numerically (maps_test).
#include "ngrc/core/plant.hpp"

namespace ngrc {

class TinkerbellMap final : public PlantBase<TinkerbellMap> {
 public:
  static PlantInfo describe() {
    PlantInfo i{.name = "tinkerbell",
                .summary = "x' = x^2 - y^2 + a x + b y + u,  y' = 2 x y + c x + d y",
                .reference =
                    "Nusse & Yorke, Dynamics: Numerical Explorations (1994): "
                    "a = 0.9, b = -0.6013, c = 2.0, d = 0.5",
                .states = {"x", "y"},
                .controls = {"u"},
                .control_note = "u on x (additive)",
                .parameters = {{"a", 0.9, "x' coefficient of x"},
                               {"b", -0.6013, "x' coefficient of y"},
                               {"c", 2.0, "y' coefficient of x"},
                               {"d", 0.5, "y' coefficient of y"}},
                .region = Region::box({-0.8, -1.0}, {-0.2, -0.4})};
    // F is quadratic: c, x, y, x^2, x y, y^2 contain both components.
    i.conformance.exact = {plant_features(i), plant_features(i, {0, 1})};
    return i;
  }
  explicit TinkerbellMap(const ParameterMap& overrides) : PlantBase(describe(), overrides) {}
  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept override {
    const double a = parameter(0), b = parameter(1), c = parameter(2), d = parameter(3);
    next[0] = x[0] * x[0] - x[1] * x[1] + a * x[0] + b * x[1] + u[0];
    next[1] = 2.0 * x[0] * x[1] + c * x[0] + d * x[1];
  }
};

}  // namespace ngrc

NGRC_BUILTIN_PLANT(tinkerbell, ngrc::TinkerbellMap)
