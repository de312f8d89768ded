// The Lozi map with additive control (Lozi, J. Phys. Colloq. 39, C5-9 (1978)):
//     x[i+1] = 1 - a |x[i]| + y[i] + u[i],   y[i+1] = b x[i],   u acts on x.
// a = 1.7, b = 0.5 are Lozi's values. The fixed point with x > 0 is
// x* = 1 / (1 + a - b), y* = b x*. F is piecewise linear: it lies exactly in
// the span of c, x, y and the user term |x|, not in any polynomial span.
#include "ngrc/core/plant.hpp"

#include <cmath>

namespace ngrc {

class LoziMap final : public PlantBase<LoziMap> {
 public:
  static PlantInfo describe() {
    PlantInfo i{.name = "lozi",
                .summary = "x' = 1 - a |x| + y + u,  y' = b x",
                .reference = "Lozi, J. Phys. Colloq. 39, C5-9 (1978): a = 1.7, b = 0.5",
                .states = {"x", "y"},
                .controls = {"u"},
                .control_note = "u on x (additive)",
                .parameters = {{"a", 1.7, "slope of the tent |x|"}, {"b", 0.5, "contraction"}},
                .region = Region::box({-0.75, -0.37}, {0.8, 0.4})};
    // c, x, y and |x| span F; the quadratic monomials may be added.
    i.conformance.exact = {plant_features(i, {0}, {}, {"abs(x)"}),
                           plant_features(i, {0, 1}, {2}, {"abs(x)"})};
    return i;
  }
  explicit LoziMap(const ParameterMap& overrides) : PlantBase(describe(), overrides) {}
  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept override {
    next[0] = 1.0 - parameter(0) * std::abs(x[0]) + x[1] + u[0];
    next[1] = parameter(1) * x[0];
  }
};

}  // namespace ngrc

NGRC_BUILTIN_PLANT(lozi, ngrc::LoziMap)
