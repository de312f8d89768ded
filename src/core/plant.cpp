#include "ngrc/core/plant.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

#include "ngrc/core/error.hpp"

namespace ngrc {

void advance(const Plant& plant, std::span<const double> x, std::span<const double> u,
             std::span<const double> sigma, Rng& rng, std::span<double> next) noexcept {
  plant.step(x, u, next);
  for (std::size_t k = 0; k < sigma.size(); ++k) {
    if (sigma[k] != 0.0) next[k] += rng.normal(sigma[k]);
  }
}

double parameter_value(const Plant& plant, std::string_view name) {
  for (const auto& p : plant.parameters()) {
    if (p.name == name) return p.value;
  }
  throw std::out_of_range("plant has no parameter '" + std::string(name) + "'");
}

FeatureSpec plant_features(const PlantInfo& info, std::vector<int> outputs, std::vector<int> orders,
                           std::vector<std::string> terms) {
  FeatureSpec f;
  f.state_dim = static_cast<int>(info.states.size());
  f.control_dim = static_cast<int>(info.controls.size());
  f.state_names = info.states;
  f.observed.clear();
  for (int k = 0; k < f.state_dim; ++k) f.observed.push_back(k);
  f.outputs = std::move(outputs);
  f.orders = std::move(orders);
  f.terms = std::move(terms);
  return f;
}

PlantSpec Plant::spec() const {
  PlantSpec s;
  s.name = std::string(name());
  for (const auto& p : parameters()) s.parameters[p.name] = p.value;
  return s;
}

void Plant::jacobian(std::span<const double> x, std::span<const double> u,
                     std::span<double> d_state, std::span<double> d_control) const {
  // Central differences in each state and control component in turn (see
  // plant.hpp for the step and its error). One scratch copy of (x, u).
  const std::size_t ds = x.size();
  const std::size_t du = u.size();
  static const double kCbrtEps = std::cbrt(std::numeric_limits<double>::epsilon());
  std::vector<double> xs(x.begin(), x.end()), us(u.begin(), u.end()), plus(ds), minus(ds);
  auto column = [&](double& z, std::span<double> out) {
    const double z0 = z;
    const double h = kCbrtEps * std::max(1.0, std::abs(z0));
    // The step actually taken, (z0 + h) - (z0 - h), rounds like z does; using
    // it rather than 2h removes the representation error of the step.
    const double zp = z0 + h;
    const double zm = z0 - h;
    z = zp;
    step(xs, us, plus);
    z = zm;
    step(xs, us, minus);
    z = z0;
    for (std::size_t r = 0; r < ds; ++r) out[r] = (plus[r] - minus[r]) / (zp - zm);
  };
  for (std::size_t k = 0; k < ds; ++k) column(xs[k], d_state.subspan(k * ds, ds));
  for (std::size_t k = 0; k < du; ++k) column(us[k], d_control.subspan(k * ds, ds));
}

namespace detail {

namespace {

std::string names_of(const std::vector<ParameterInfo>& table) {
  std::string out;
  for (const auto& p : table) out += (out.empty() ? "" : ", ") + p.name;
  return out.empty() ? "none" : out;
}

// The allowed range in words: "in [0, 2]", ">= 1", "<= 3"; empty if unbounded.
std::string range_of(const ParameterInfo& p) {
  const bool lo = std::isfinite(p.min);
  const bool hi = std::isfinite(p.max);
  if (lo && hi) return fmt::format("in [{}, {}]", p.min, p.max);
  if (lo) return fmt::format(">= {}", p.min);
  if (hi) return fmt::format("<= {}", p.max);
  return {};
}

// Empty if `value` is allowed for `p`, else what is wrong ("must be ...").
std::string check_value(const ParameterInfo& p, double value) {
  if (!std::isfinite(value)) return fmt::format("must be finite, got {}", value);
  if (value < p.min || value > p.max) return fmt::format("must be {}, got {}", range_of(p), value);
  if (p.integer && value != std::round(value))
    return fmt::format("must be an integer, got {}", value);
  return {};
}

}  // namespace

TablePlant::TablePlant(PlantInfo info, const ParameterMap& overrides) {
  const std::string& plant = info.name;
  auto bad_info = [&](const std::string& what) {
    throw std::logic_error(fmt::format("plant '{}': invalid PlantInfo: {}", plant, what));
  };
  if (plant.empty()) bad_info("empty name");
  if (info.states.empty()) bad_info("no states");
  if (info.region.dimension() != static_cast<int>(info.states.size()))
    bad_info(fmt::format("region has dimension {}, the state {}", info.region.dimension(),
                         info.states.size()));
  values_.reserve(info.parameters.size());
  for (std::size_t k = 0; k < info.parameters.size(); ++k) {
    const ParameterInfo& p = info.parameters[k];
    for (std::size_t j = 0; j < k; ++j) {
      if (info.parameters[j].name == p.name) bad_info("parameter '" + p.name + "' listed twice");
    }
    if (!(p.min <= p.max)) bad_info("parameter '" + p.name + "' has an empty range");
    if (const std::string why = check_value(p, p.default_value); !why.empty())
      bad_info("default of parameter '" + p.name + "' " + why);
    values_.push_back(p.default_value);
  }
  for (const auto& [name, value] : overrides) {
    std::size_t k = 0;
    while (k < info.parameters.size() && info.parameters[k].name != name) ++k;
    if (k == info.parameters.size()) {
      throw InputError(
          fmt::format("plant {}: no parameter '{}' ({})", plant, name, names_of(info.parameters)));
    }
    if (const std::string why = check_value(info.parameters[k], value); !why.empty())
      throw InputError(fmt::format("plant {}: parameter '{}' {}", plant, name, why));
    values_[k] = value;
  }
  info_ = std::make_shared<const PlantInfo>(std::move(info));
}

std::vector<PlantParameter> TablePlant::parameters() const {
  std::vector<PlantParameter> out;
  out.reserve(values_.size());
  for (std::size_t k = 0; k < values_.size(); ++k)
    out.push_back({info_->parameters[k].name, values_[k], info_->parameters[k].description});
  return out;
}

}  // namespace detail
}  // namespace ngrc
