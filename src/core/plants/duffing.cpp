// The forced double-well Duffing oscillator, sampled every dt with u held over the interval:
//     dx/dt = v,  dv/dt = -delta v - alpha x - beta x^3 + gamma c + u,  dc/dt = -omega s,
//     ds/dt = omega c:  (c, s) = (cos omega t, sin omega t) makes the drive autonomous (a start
// off the unit circle scales it). Defaults delta = 0.25, alpha = -1, beta = 1, gamma = 0.3,
// omega = 1 (chaotic; Guckenheimer & Holmes 1983, Sec. 2.2); dt = 0.1. Held-out one-step NRMSE
// of v (c + lin + quad + cubic, 1000 points): measured worst of 10 seeds 2.7e-3, declared 3x.
#include "ngrc/core/plants/flow.hpp"

namespace ngrc {
namespace {
constexpr char kEquations[] =
    "x' = v, v' = -delta v - alpha x - beta x^3 + gamma c + u, c' = -omega s, s' = omega c";
class Duffing final : public FlowPlant<Duffing> {
 public:
  static PlantInfo describe() {
    // clang-format off
    return flow_info({"duffing", kEquations, "Guckenheimer & Holmes, Nonlinear Oscillations "
        "(1983), Sec. 2.2", {"x", "v", "c", "s"}, {"u"}, "u on dv/dt (a force)",
        {{"delta", 0.25, "damping"}, {"alpha", -1.0, "linear stiffness"},
         {"beta", 1.0, "cubic stiffness"}, {"gamma", 0.3, "drive amplitude"},
         {"omega", 1.0, "drive frequency"}},
        Region::box({-2.0, -2.0, -1.0, -1.0}, {2.0, 2.0, 1.0, 1.0}), true,
        approximate(8e-3, 1000, 4, {0, 1, 2, 3}, {2, 3}, {1})}, 0.1, 2);
    // clang-format on
  }
  explicit Duffing(const ParameterMap& overrides) : FlowPlant(describe(), overrides) {}
  void derivative(std::span<const double> x, std::span<const double> u,
                  std::span<double> d) const noexcept override {
    d[0] = x[1];
    d[1] = -parameter(0) * x[1] - parameter(1) * x[0] - parameter(2) * x[0] * x[0] * x[0] +
           parameter(3) * x[2] + u[0];
    d[2] = -parameter(4) * x[3];
    d[3] = parameter(4) * x[2];
  }
};
}  // namespace
}  // namespace ngrc

NGRC_BUILTIN_PLANT(duffing, ngrc::Duffing)
