// The double-scroll circuit of Gauthier et al., Nat. Commun. 12, 5564 (2021) and Kent et al.,
// Nat. Commun. 15, 3886 (2024), sampled every dt with u held over the interval (flow.hpp):
//     dV1/dt = V1/R1 - dV/R2 - 2 Ir sinh(beta dV) + u,   dV = V1 - V2,
//     dV2/dt = dV/R2 + 2 Ir sinh(beta dV) - I,           dI/dt = V2 - R4 I.
// dt = 0.25 (2021), 10 substeps (RK4 stable to |dV| ~ 1.1): the region is |dV| <= 1 within
// |V1| <= 2.1, |V2| <= 1.2, |I| <= 2.5 (attractor 1.94, 1.10, 2.34, |dV| 0.96). Held-out NRMSE
// of V1 (cubic, 1000 points): worst of 10 seeds 1.9e-2, declared 3x.
#include "ngrc/core/plants/flow.hpp"

namespace ngrc {
namespace {
constexpr char kEquations[] =
    "V1' = V1/R1 - g + u, V2' = g - I, I' = V2 - R4 I, g = dV/R2 + 2 Ir sinh(beta dV), dV=V1-V2";
class DoubleScroll final : public FlowPlant<DoubleScroll> {
 public:
  static PlantInfo describe() {
    // clang-format off
    return flow_info({"double_scroll", kEquations, "Gauthier et al., Nat. Commun. 12, 5564 (2021)",
        {"V1", "V2", "I"}, {"u"}, "u on dV1/dt",
        {{"R1", 1.2, "ohm"}, {"R2", 3.44, "ohm"}, {"R4", 0.193, "ohm"},
         {"beta", 11.6, "diode exponent"}, {"Ir", 2.25e-5, "diode current"}},
        Region::polygon({{-2.1, -1.2}, {-0.2, -1.2}, {2.1, 1.1}, {2.1, 1.2}, {0.2, 1.2},
                         {-2.1, -1.1}}, {-2.5}, {2.5}), true,
        approximate(6e-2, 1000, 3, {0, 1, 2}, {2, 3})}, 0.25, 10);
    // clang-format on
  }
  explicit DoubleScroll(const ParameterMap& overrides) : FlowPlant(describe(), overrides) {}
  void derivative(std::span<const double> x, std::span<const double> u,
                  std::span<double> d) const noexcept override {
    const double dv = x[0] - x[1];
    const double g = dv / parameter(1) + 2.0 * parameter(4) * std::sinh(parameter(3) * dv);
    d[0] = x[0] / parameter(0) - g + u[0];
    d[1] = g - x[2];
    d[2] = x[1] - parameter(2) * x[2];
  }
};
}  // namespace
}  // namespace ngrc

NGRC_BUILTIN_PLANT(double_scroll, ngrc::DoubleScroll)
