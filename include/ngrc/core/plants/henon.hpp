// The controlled Henon map (Eq. 16-17 of the paper; Henon 1976):
//
//     x[i+1] = 1 - a x[i]^2 + y[i] + g u[i] + d_x[i]
//     y[i+1] = b x[i]                        + d_y[i]
//
// and its two-input variant "henon-mimo", in which a second control acts on
// y:  y[i+1] = b x[i] + h u_2[i] + d_y[i]. The class is public so that tests
// and examples can build the paper's plant directly.
#pragma once

#include <memory>

#include "ngrc/core/plant.hpp"

namespace ngrc {

class HenonMap final : public PlantBase<HenonMap> {
 public:
  struct Parameters {
    double a = 1.4;  ///< quadratic coefficient (Henon's chaotic value)
    double b = 0.3;  ///< contraction coefficient
    double g = 1.0;  ///< gain of the control u_1 on x
    double h = 1.0;  ///< gain of the control u_2 on y (henon-mimo only)
  };

  /// "henon" (or "henon-mimo" when `two_controls`): names a, b, g (, h), the
  /// region (Henon's trapping quadrilateral) and the conformance declaration.
  [[nodiscard]] static PlantInfo describe(bool two_controls = false);
  /// "henon" with parameter overrides.
  explicit HenonMap(const ParameterMap& overrides = {}) : HenonMap(overrides, false, 0) {}
  /// `two_controls` selects the MIMO variant (u in R^2).
  HenonMap(Parameters parameters, bool two_controls);
  /// "henon-mimo" with parameter overrides.
  [[nodiscard]] static std::unique_ptr<Plant> make_mimo(const ParameterMap& overrides);

  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept override;
  /// Analytic: dF/dX = [[-2 a x, 1], [b, 0]], dF/du = diag(g, h).
  void jacobian(std::span<const double> x, std::span<const double> u, std::span<double> d_state,
                std::span<double> d_control) const override;

  [[nodiscard]] Parameters values() const;

 private:
  HenonMap(const ParameterMap& overrides, bool two_controls, int /*tag*/);
  bool two_controls_;
};

/// Henon's trapping quadrilateral for a = 1.4, b = 0.3, with vertices
/// (-1.33, 0.42), (1.32, 0.133), (1.245, -0.14), (-1.06, -0.5) (Henon 1976,
/// Fig. 3). For other (a, b) it is no longer guaranteed to trap orbits and
/// is used only as the region from which initial conditions are drawn.
[[nodiscard]] Region henon_trapping_region();

}  // namespace ngrc
