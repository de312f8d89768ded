// The plant: a controlled discrete-time map (Eq. 1 and Eq. 5 of the paper)
//
//     X[i+1] = F(X[i], u[i]) + d[i],     d[i] ~ N(0, diag(sigma^2)),
//
// with state X in R^{d_s} and control u in R^{d_u}. A plant knows its
// dimensions, its named parameters, F itself and its Jacobians, and the
// default region from which training initial conditions are drawn and orbits
// are sought (the data and orbit options may override it). The process noise
// d is not part of the plant: `advance()` adds it, so that one plant object
// can be shared, read-only, by many Monte-Carlo trials.
//
// Writing a plant. A built-in is one file src/core/plants/<id>.cpp (<id> a C
// identifier) holding a class that derives from PlantBase<Class>, with
//   static PlantInfo describe();                 // names, parameter table, region
//   explicit Class(const ParameterMap& overrides) : PlantBase(describe(), overrides) {}
//   void step(x, u, next) const noexcept override;  // F, reading parameter(k)
// and ending, at global scope, with  NGRC_BUILTIN_PLANT(<id>, ngrc::Class).
// CMake lists the stems of src/core/plants/*.cpp (except registry.cpp) in a
// generated file that calls ngrc::builtin_plants::register_<id>() for each at
// the registry's first use, so the static library cannot drop a plant, and a
// file that forgets NGRC_BUILTIN_PLANT is a link error (undefined reference to
// ngrc::builtin_plants::register_<id>()). Helper code that registers nothing
// does not belong in src/core/plants/. Code outside the library registers its
// own plants at run time with ngrc::register_plant<Class>().
#pragma once

#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ngrc/core/features.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/region.hpp"

namespace ngrc {

/// A named real parameter of a plant, with its current value.
struct PlantParameter {
  std::string name;
  double value;
  std::string description;
};

/// Parameter overrides by name, e.g. {{"a", 1.2}}.
using ParameterMap = std::map<std::string, double, std::less<>>;

/// One row of a plant's parameter table.
struct ParameterInfo {
  std::string name;
  double default_value = 0.0;
  std::string description;
  double min = -std::numeric_limits<double>::infinity();  ///< allowed closed range [min, max],
  double max = std::numeric_limits<double>::infinity();   ///< checked at construction
  bool integer = false;                                   ///< e.g. substeps
};

/// What the conformance suite checks for a plant (tests/core/conformance_test.cpp).
struct PlantConformance {
  /// Feature sets whose span contains F exactly: the exact-to-rounding checks
  /// (weights, one-step error, e_{i+1} = K e_i) apply to each.
  std::vector<FeatureSpec> exact;
  /// Otherwise (flows, or maps with no exact set): the held-out one-step NRMSE
  /// that the plant's default features with `approximate_features` reach when
  /// trained on `approximate_points` points.
  std::optional<double> approximate_nrmse;
  FeatureSpec approximate_features;
  int approximate_points = 0;
};

/// The static description of a plant kind: what `ngrc plants` lists.
struct PlantInfo {
  std::string name;                       ///< registry name, e.g. "lozi"
  std::string summary;                    ///< the equations in one line
  std::string reference;                  ///< where the defaults come from
  std::vector<std::string> states;        ///< state names, e.g. "x", "y"
  std::vector<std::string> controls;      ///< "u", or "u1", "u2"
  std::string control_note;               ///< which component each u acts on
  std::vector<ParameterInfo> parameters;  ///< the table, with defaults
  /// The DEFAULT region: training starts and escape test, orbit search box
  /// (TrainingDataOptions and OrbitOptions may override it).
  Region region{};
  bool continuous_time = false;    ///< a sampled flow
  PlantConformance conformance{};  ///< declaration for the conformance suite
};

/// What a plant is made from (CLI, TOML, model files): a registry name with
/// parameter overrides, or equations (see expression_plant.hpp).
struct PlantSpec {
  std::string name;                    ///< registry name; empty when `equations` is given
  std::vector<std::string> equations;  ///< "x = ..." in state order
  bool continuous_time = false;        ///< equations give dX/dt (a flow), else X[i+1] (a map)
  ParameterMap parameters;             ///< overrides; for equations all parameters (+dt, substeps)
  bool operator==(const PlantSpec&) const = default;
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
  /// The static description (defaults, region, conformance declaration).
  [[nodiscard]] virtual const PlantInfo& info() const = 0;
  /// How to rebuild this plant: by default {name(), parameters()}.
  [[nodiscard]] virtual PlantSpec spec() const;

  /// The noise-free map: next = F(x, u). Must not allocate.
  virtual void step(std::span<const double> x, std::span<const double> u,
                    std::span<double> next) const noexcept = 0;

  /// Jacobians of F: dF/dX (d_s x d_s) and dF/du (d_s x d_u), both stored
  /// column-major. The default is central differences,
  ///     dF/dz_k ~ (F(z + h_k e_k) - F(z - h_k e_k)) / (2 h_k),
  ///     h_k = cbrt(eps) * max(1, |z_k|)   (eps = 2^-52),
  /// whose truncation error is h_k^2 / 6 |d^3F/dz_k^3| (zero for a quadratic
  /// F) and whose rounding error is about eps |F| / h_k; the choice of h_k
  /// balances the two at O(eps^{2/3}) ~ 4e-11 relative. Override it with an
  /// analytic Jacobian where one is at hand.
  virtual void jacobian(std::span<const double> x, std::span<const double> u,
                        std::span<double> d_state, std::span<double> d_control) const;

  /// The default region where training initial conditions are drawn
  /// uniformly, and outside of which a training trajectory counts as escaped
  /// (Sec. VI A); info().region for a PlantBase.
  [[nodiscard]] virtual Region sampling_region() const = 0;
};

namespace detail {
/// The non-template part of PlantBase: the parameter table and the
/// description (shared between clones).
class TablePlant : public Plant {
 public:
  [[nodiscard]] std::string_view name() const override { return info_->name; }
  [[nodiscard]] int state_dim() const override { return static_cast<int>(info_->states.size()); }
  [[nodiscard]] int control_dim() const override {
    return static_cast<int>(info_->controls.size());
  }
  [[nodiscard]] std::vector<std::string> state_names() const override { return info_->states; }
  [[nodiscard]] std::vector<PlantParameter> parameters() const override;
  [[nodiscard]] const PlantInfo& info() const override { return *info_; }
  [[nodiscard]] Region sampling_region() const override { return info_->region; }

 protected:
  /// Checks `info` (std::logic_error: a programming error in the plant) and
  /// the overrides (InputError, e.g. "plant lozi: parameter 'a' must be in
  /// [0, 2], got 3", "plant lozi: no parameter 'q' (a, b)").
  TablePlant(PlantInfo info, const ParameterMap& overrides);
  /// The value of parameter `index`, in table order (no lookup).
  [[nodiscard]] double parameter(std::size_t index) const { return values_[index]; }

 private:
  std::shared_ptr<const PlantInfo> info_;
  std::vector<double> values_;
};
}  // namespace detail

/// A plant with a parameter table: construction from overrides, validation
/// (known name, finite, in range, integer), listing, name, dimensions, region
/// and clone() come for free; Derived writes step() and, optionally, an
/// analytic jacobian().
template <class Derived>
class PlantBase : public detail::TablePlant {
 public:
  [[nodiscard]] std::unique_ptr<Plant> clone() const override {
    return std::make_unique<Derived>(static_cast<const Derived&>(*this));
  }

 protected:
  PlantBase(PlantInfo info, const ParameterMap& overrides)
      : detail::TablePlant(std::move(info), overrides) {}
};

/// Features for a conformance declaration: every state of `info` observed
/// with one tap, a constant, monomials of `orders` and user `terms`,
/// predicting `outputs` (dimensions and state names from `info`).
[[nodiscard]] FeatureSpec plant_features(const PlantInfo& info, std::vector<int> outputs = {0},
                                         std::vector<int> orders = {2},
                                         std::vector<std::string> terms = {});

/// X[i+1] = F(X[i], u[i]) + d[i], with d_k ~ N(0, sigma_k^2). An empty
/// `sigma` means no noise; otherwise it has one entry per state component.
void advance(const Plant& plant, std::span<const double> x, std::span<const double> u,
             std::span<const double> sigma, Rng& rng, std::span<double> next) noexcept;

// ---- The registry (run time; thread-safe) ----

using PlantFactory = std::function<std::unique_ptr<Plant>(const ParameterMap&)>;

/// Registers a plant kind by info.name. Throws std::logic_error for a name
/// already registered (the built-ins are registered first) or an empty one.
void register_plant(PlantInfo info, PlantFactory make);

/// Registers P, which has `static PlantInfo P::describe()` and a constructor
/// P(const ParameterMap&).
template <class P>
void register_plant() {
  register_plant(P::describe(),
                 [](const ParameterMap& overrides) { return std::make_unique<P>(overrides); });
}

/// A plant from the registry by name, with parameter overrides. Throws
/// InputError for an unknown name (listing the known ones), an unknown
/// parameter or a bad value.
[[nodiscard]] std::unique_ptr<Plant> make_plant(std::string_view name,
                                                const ParameterMap& parameters = {});

/// A plant from a spec: by name, or from equations (make_expression_plant).
[[nodiscard]] std::unique_ptr<Plant> make_plant(const PlantSpec& spec);

/// The description of a registered plant; InputError if unknown.
[[nodiscard]] const PlantInfo& plant_info(std::string_view name);

/// The names of all registered plants, sorted.
[[nodiscard]] std::vector<std::string> plant_names();

/// The value of a parameter by name (throws std::out_of_range if absent).
[[nodiscard]] double parameter_value(const Plant& plant, std::string_view name);

}  // namespace ngrc

/// Defines the registration function of built-in plant file
/// src/core/plants/<id>.cpp; use at global scope, once per file. The body
/// that follows registers the file's plants:
///     NGRC_BUILTIN_PLANTS(henon) { ngrc::register_plant<ngrc::HenonMap>(); ... }
#define NGRC_BUILTIN_PLANTS(id)    \
  namespace ngrc::builtin_plants { \
  void register_##id();            \
  }                                \
  void ngrc::builtin_plants::register_##id()

/// The usual one-plant file: NGRC_BUILTIN_PLANT(lozi, ngrc::LoziMap)
#define NGRC_BUILTIN_PLANT(id, Class) \
  NGRC_BUILTIN_PLANTS(id) {           \
    ::ngrc::register_plant<Class>();  \
  }
