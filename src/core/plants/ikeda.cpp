// The Ikeda map with u on x (the summary); |z'| <= 1 + mu |z|, so for mu < 1 every orbit
// is bounded: the disk |z| <= 1/(1 - mu) traps.
#include <cmath>

#include "ngrc/core/plant.hpp"

namespace ngrc {
class IkedaMap final : public PlantBase<IkedaMap> {
 public:
  static PlantInfo describe() {
    PlantInfo i{.name = "ikeda",
                .summary =
                    "x' = 1 + mu (x cos t - y sin t) + u,  y' = mu (x sin t + y cos t),  "
                    "t = 0.4 - 6/(1 + x^2 + y^2)",
                .reference =
                    "Ikeda, Opt. Commun. 30, 257 (1979); Hammel, Jones & Moloney, "
                    "JOSA B 2, 552 (1985): mu = 0.9",
                .states = {"x", "y"},
                .controls = {"u"},
                .control_note = "u on x (additive)",
                .parameters = {{"mu", 0.9, "dissipation; orbits are bounded for mu < 1", 0.0, 1.0}},
                .region = Region::box({-0.5, -2.5}, {2.0, 1.0})};
    const std::string t = "(0.4 - 6/(1 + x^2 + y^2))";  // x cos t, y sin t, ... span F
    i.conformance.exact = {
        plant_features(i, {0, 1}, {}, {"x*cos" + t, "y*sin" + t, "x*sin" + t, "y*cos" + t})};
    return i;
  }
  explicit IkedaMap(const ParameterMap& overrides) : PlantBase(describe(), overrides) {}
  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept override {
    const double mu = parameter(0), t = 0.4 - 6.0 / (1.0 + x[0] * x[0] + x[1] * x[1]);
    const double c = std::cos(t), s = std::sin(t);  // x' = 1 + mu Re(z e^{it}) + u
    next[0] = 1.0 + mu * (x[0] * c - x[1] * s) + u[0];
    next[1] = mu * (x[0] * s + x[1] * c);
  }
};
}  // namespace ngrc

NGRC_BUILTIN_PLANT(ikeda, ngrc::IkedaMap)
