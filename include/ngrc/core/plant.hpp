// The plant: a controlled discrete-time map (Eq. 1 and Eq. 5 of the paper)
//
//     X[i+1] = F(X[i], u[i]) + d[i],     d[i] ~ N(0, diag(sigma^2)),
//
// with state X in R^{d_s} and control u in R^{d_u}. A plant knows its
// dimensions, its named parameters, F itself and its Jacobians, and the region
// from which training initial conditions are drawn. The process noise d is not
// part of the plant: `advance()` adds it, so that one plant object can be
// shared, read-only, by many Monte-Carlo trials.
//
// To add a map: write one file in src/plants/ that derives from Plant and add
// its registration line to src/plants/registry.cpp (see README, "How to add a
// plant").
#pragma once

#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ngrc/core/random.hpp"
#include "ngrc/core/region.hpp"

namespace ngrc {

/// A named real parameter of a plant.
struct PlantParameter {
  std::string name;
  double value;
  std::string description;
};

class Plant {
 public:
  virtual ~Plant() = default;

  /// A copy of this plant (same parameters), for owners such as ControlLoop.
  [[nodiscard]] virtual std::unique_ptr<Plant> clone() const = 0;

  /// The registry name, e.g. "henon".
  [[nodiscard]] virtual std::string_view name() const = 0;
  [[nodiscard]] virtual int state_dim() const = 0;
  [[nodiscard]] virtual int control_dim() const = 0;
  /// One short name per state component, used in feature names ("x", "y").
  [[nodiscard]] virtual std::vector<std::string> state_names() const = 0;
  /// The parameters with their current values, in a fixed order.
  [[nodiscard]] virtual std::vector<PlantParameter> parameters() const = 0;

  /// The noise-free map: next = F(x, u). Must not allocate.
  virtual void step(std::span<const double> x, std::span<const double> u,
                    std::span<double> next) const noexcept = 0;

  /// Jacobians of F: dF/dX (d_s x d_s) and dF/du (d_s x d_u), both stored
  /// column-major.
  virtual void jacobian(std::span<const double> x, std::span<const double> u,
                        std::span<double> d_state, std::span<double> d_control) const = 0;

  /// Where training initial conditions are drawn uniformly, and outside of
  /// which a training trajectory counts as escaped (Sec. VI A).
  [[nodiscard]] virtual Region sampling_region() const = 0;
};

/// X[i+1] = F(X[i], u[i]) + d[i], with d_k ~ N(0, sigma_k^2). An empty
/// `sigma` means no noise; otherwise it has one entry per state component.
void advance(const Plant& plant, std::span<const double> x, std::span<const double> u,
             std::span<const double> sigma, Rng& rng, std::span<double> next) noexcept;

/// Parameter overrides by name, e.g. {{"a", 1.2}}.
using ParameterMap = std::map<std::string, double, std::less<>>;

/// A plant from the registry by name, with parameter overrides. Throws
/// InputError for an unknown name, an unknown parameter or a bad value.
[[nodiscard]] std::unique_ptr<Plant> make_plant(std::string_view name,
                                                const ParameterMap& parameters = {});

/// The names of all registered plants, sorted.
[[nodiscard]] std::vector<std::string> plant_names();

/// The value of a parameter by name (throws std::out_of_range if absent).
[[nodiscard]] double parameter_value(const Plant& plant, std::string_view name);

}  // namespace ngrc
