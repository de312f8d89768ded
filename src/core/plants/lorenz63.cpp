// Lorenz (1963), sampled every dt with u held over the interval (flow.hpp):
//     dx/dt = sigma (y - x) + u,   dy/dt = x (rho - z) - y,   dz/dt = x y - beta z.
// Defaults sigma = 10, rho = 28, beta = 8/3 (Lorenz, J. Atmos. Sci. 20, 130, 1963); dt = 0.01.
// Fixed points: the origin and C+- = (+-sqrt(beta (rho - 1)), +-sqrt(beta (rho - 1)), rho - 1).
#include "ngrc/core/plants/flow.hpp"

namespace ngrc {
namespace {
class Lorenz63 final : public FlowPlant<Lorenz63> {
 public:
  static PlantInfo describe() {
    // The region holds the attractor. Held-out one-step NRMSE of x, c + linear + quadratic:
    // measured worst over seeds 1..10 3.0e-4 (1000 points, 1000 held out); declared about 3x that.
    return flow_info({"lorenz63",
                      "dx/dt = sigma (y - x) + u, dy/dt = x (rho - z) - y, dz/dt = x y - beta z",
                      "Lorenz, J. Atmos. Sci. 20, 130 (1963)",
                      {"x", "y", "z"},
                      {"u"},
                      "u on dx/dt",
                      {{"sigma", 10.0, "Prandtl number"},
                       {"rho", 28.0, "Rayleigh ratio"},
                       {"beta", 8.0 / 3.0, "aspect factor"}},
                      Region::box({-20.0, -30.0, 0.0}, {20.0, 30.0, 50.0}),
                      true,
                      approximate(1e-3, 1000, 3, {0, 1, 2}, {2})},
                     0.01, 1);
  }
  explicit Lorenz63(const ParameterMap& overrides) : FlowPlant(describe(), overrides) {}
  void derivative(std::span<const double> x, std::span<const double> u,
                  std::span<double> d) const noexcept override {
    d[0] = parameter(0) * (x[1] - x[0]) + u[0];
    d[1] = x[0] * (parameter(1) - x[2]) - x[1];
    d[2] = x[0] * x[1] - parameter(2) * x[2];
  }
};
}  // namespace
}  // namespace ngrc

NGRC_BUILTIN_PLANT(lorenz63, ngrc::Lorenz63)
