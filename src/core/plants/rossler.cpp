// Rossler (1976), sampled every dt with u held over the interval (flow.hpp):
//     dx/dt = -y - z + u,   dy/dt = x + a y,   dz/dt = b + z (x - c).
// Defaults a = b = 0.2, c = 5.7 (Rossler, Phys. Lett. A 57, 397, 1976); dt = 0.05.
#include "ngrc/core/plants/flow.hpp"

namespace ngrc {
namespace {
class Rossler final : public FlowPlant<Rossler> {
 public:
  static PlantInfo describe() {
    // The region holds the attractor. Held-out one-step NRMSE of x, c + linear + quadratic:
    // measured worst over seeds 1..10 1.6e-4 (1000 points, 1000 held out); declared about 3x that.
    return flow_info(
        {"rossler",
         "dx/dt = -y - z + u, dy/dt = x + a y, dz/dt = b + z (x - c)",
         "Rossler, Phys. Lett. A 57, 397 (1976)",
         {"x", "y", "z"},
         {"u"},
         "u on dx/dt",
         {{"a", 0.2, "feedback of y"}, {"b", 0.2, "drive of z"}, {"c", 5.7, "z threshold"}},
         Region::box({-12.0, -12.0, 0.0}, {12.0, 12.0, 25.0}),
         true,
         approximate(5e-4, 1000, 3, {0, 1, 2}, {2})},
        0.05, 1);
  }
  explicit Rossler(const ParameterMap& overrides) : FlowPlant(describe(), overrides) {}
  void derivative(std::span<const double> x, std::span<const double> u,
                  std::span<double> d) const noexcept override {
    d[0] = -x[1] - x[2] + u[0];
    d[1] = x[0] + parameter(0) * x[1];
    d[2] = parameter(1) + x[2] * (x[0] - parameter(2));
  }
};
}  // namespace
}  // namespace ngrc

NGRC_BUILTIN_PLANT(rossler, ngrc::Rossler)
