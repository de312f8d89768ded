// The logistic map with additive control (May, Nature 261, 459 (1976)):
//     x[i+1] = r x[i] (1 - x[i]) + u[i],     u acts on x.
// For r in [0, 4] the map sends [0, 1] into itself; r = 3.9 is in the
// chaotic range. The fixed points are 0 and x* = 1 - 1/r.
#include "ngrc/core/plant.hpp"

namespace ngrc {

class LogisticMap final : public PlantBase<LogisticMap> {
 public:
  static PlantInfo describe() {
    PlantInfo i{
        .name = "logistic",
        .summary = "x' = r x (1 - x) + u",
        .reference = "May, Nature 261, 459 (1976); r = 3.9 in the chaotic range",
        .states = {"x"},
        .controls = {"u"},
        .control_note = "u on x (additive)",
        .parameters = {{"r", 3.9, "growth rate; [0, 1] is invariant for r in [0, 4]", 0.0, 4.0}},
        .region = Region::box({0.0}, {1.0})};
    i.conformance.exact = {plant_features(i)};  // c, x, x^2: F = r x - r x^2 + u
    return i;
  }
  explicit LogisticMap(const ParameterMap& overrides) : PlantBase(describe(), overrides) {}
  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept override {
    next[0] = parameter(0) * x[0] * (1.0 - x[0]) + u[0];
  }
};

}  // namespace ngrc

NGRC_BUILTIN_PLANT(logistic, ngrc::LogisticMap)
