#include "common_options.hpp"

#include <fmt/format.h>
#include <charconv>
#include <cmath>
#include <ostream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc::cli {

namespace {

std::vector<int> parse_int_list(std::string_view text, std::string_view what, int min) {
  std::vector<int> values;
  for (auto part : split(text, ',')) values.push_back(parse_int(trim(part), what, min));
  return values;
}

// "henon: a=1.4, b=0.3, g=1; henon-mimo: ..." for the --param help.
std::string known_parameters() {
  std::string text;
  for (const auto& name : plant_names()) {
    const auto plant = make_plant(name);
    std::vector<std::string> items;
    for (const auto& p : plant->parameters())
      items.push_back(fmt::format("{}={}", p.name, format_double(p.value)));
    text += fmt::format("{}{}: {}", text.empty() ? "" : "; ", name, fmt::join(items, ", "));
  }
  return text;
}

}  // namespace

int parse_int(std::string_view text, std::string_view what, int min) {
  int value = 0;
  std::string_view digits = text;
  if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);
  const auto r = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (digits.empty() || r.ec != std::errc() || r.ptr != digits.data() + digits.size()) {
    throw InputError(fmt::format("{}: '{}' is not an integer", what, text));
  }
  if (value < min) throw InputError(fmt::format("{}: '{}' must be >= {}", what, text, min));
  return value;
}

std::uint64_t parse_seed(std::string_view text, std::string_view what) {
  std::uint64_t value = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size()) {
    throw InputError(fmt::format("{}: '{}' is not a non-negative integer below 2^64", what, text));
  }
  return value;
}

double parse_nonnegative(std::string_view text, std::string_view what) {
  const double value = parse_finite_double(text, what);
  if (value < 0.0) throw InputError(fmt::format("{}: '{}' must be >= 0", what, text));
  return value;
}

std::vector<double> parse_sigmas(std::string_view text, const Plant& plant, std::string_view what) {
  const auto parts = split(text, ',');
  std::vector<double> sigma;
  for (auto part : parts) sigma.push_back(parse_nonnegative(trim(part), what));
  const auto ds = static_cast<std::size_t>(plant.state_dim());
  if (sigma.size() == 1) {
    sigma.assign(ds, sigma[0]);
  } else if (sigma.size() != ds) {
    throw InputError(fmt::format(
        "{}: '{}' has {} values; give one (for every component) or {} (one per state component "
        "of plant '{}')",
        what, text, sigma.size(), ds, plant.name()));
  }
  bool any = false;
  for (double s : sigma) any = any || s != 0.0;
  if (!any) sigma.clear();
  return sigma;
}

std::vector<int> parse_components(std::string_view text, const Plant& plant,
                                  std::string_view what) {
  const auto names = plant.state_names();
  std::vector<int> indices;
  for (auto raw : split(text, ',')) {
    const std::string_view part = trim(raw);
    int index = -1;
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (names[k] == part) index = static_cast<int>(k);
    }
    if (index < 0) {
      int value = -1;
      const auto r = std::from_chars(part.data(), part.data() + part.size(), value);
      if (!part.empty() && r.ec == std::errc() && r.ptr == part.data() + part.size() &&
          value >= 0 && value < plant.state_dim()) {
        index = value;
      }
    }
    if (index < 0) {
      throw InputError(
          fmt::format("{}: '{}' is not a state component of plant '{}' (names {} or indices 0..{})",
                      what, part, plant.name(), fmt::join(names, ","), plant.state_dim() - 1));
    }
    indices.push_back(index);
  }
  return indices;
}

ParameterMap parse_parameters(const std::vector<std::string>& items, std::string_view what) {
  ParameterMap map;
  for (const auto& item : items) {
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw InputError(fmt::format("{}: '{}' is not NAME=VALUE", what, item));
    }
    const std::string name(trim(std::string_view(item).substr(0, eq)));
    map[name] = parse_finite_double(trim(std::string_view(item).substr(eq + 1)),
                                    fmt::format("{} {}", what, name));
  }
  return map;
}

// ---- PlantFlags -------------------------------------------------------------

void PlantFlags::add(CLI::App& cmd) {
  name_option = cmd.add_option("--plant", name,
                               fmt::format("the map to learn and control ({})",
                                           fmt::join(plant_names(), ", ")))
                    ->type_name("NAME")
                    ->capture_default_str();
  param_option = cmd.add_option("--param", params,
                                "a plant parameter, NAME=VALUE; repeat the flag or separate by "
                                "commas (defaults: " +
                                    known_parameters() + ")")
                     ->type_name("NAME=VALUE")
                     ->delimiter(',')
                     ->expected(1)
                     ->take_all();
}

std::unique_ptr<Plant> PlantFlags::make() const {
  const ParameterMap overrides = parse_parameters(params, "--param");
  return with_context("--plant", [&] { return make_plant(name, overrides); });
}

std::unique_ptr<Plant> PlantFlags::make_for(const Model& model, std::string_view where) const {
  const TrainingInfo& info = model.info();
  const bool named = name_option != nullptr && name_option->count() > 0;
  if (!named && info.plant.empty()) return make();
  const std::string plant_name = named ? name : info.plant;
  ParameterMap parameters;
  if (plant_name == info.plant) parameters = info.plant_parameters;
  for (const auto& [k, v] : parse_parameters(params, "--param")) parameters[k] = v;
  const std::string what =
      named ? std::string("--plant") : fmt::format("{}: the plant the model was trained on", where);
  return with_context(what, [&] { return make_plant(plant_name, parameters); });
}

// ---- FeatureFlags -----------------------------------------------------------

void FeatureFlags::add(CLI::App& cmd) {
  options.push_back(cmd.add_option("--observe", observe,
                                   "observed state components X (inputs), as names or 0-based "
                                   "indices, e.g. x,y or 0 (default: all)")
                        ->type_name("LIST"));
  options.push_back(cmd.add_option("--outputs", outputs,
                                   "predicted and controlled components Y, e.g. x (default: the "
                                   "first d_u components, x for henon)")
                        ->type_name("LIST"));
  options.push_back(cmd.add_option("--taps", taps, "k: time-delay taps of the linear features")
                        ->type_name("K")
                        ->capture_default_str());
  options.push_back(cmd.add_option("--skip", skip, "s: spacing of the taps in iterations")
                        ->type_name("S")
                        ->capture_default_str());
  options.push_back(
      cmd.add_option("--orders", orders, "monomial orders of the nonlinear features, e.g. 2,3")
          ->type_name("LIST")
          ->capture_default_str());
  options.push_back(
      cmd.add_flag("--no-constant", no_constant, "leave out the constant feature c = 1"));
}

FeatureSpec FeatureFlags::resolve(const Plant& plant) const {
  FeatureSpec spec = default_feature_spec(plant);
  if (!observe.empty()) spec.observed = parse_components(observe, plant, "--observe");
  if (!outputs.empty()) spec.outputs = parse_components(outputs, plant, "--outputs");
  spec.taps = parse_int(taps, "--taps", 1);
  spec.skip = parse_int(skip, "--skip", 1);
  spec.orders = parse_int_list(orders, "--orders", 2);
  spec.constant = !no_constant;
  spec.validate();
  return spec;
}

// ---- TrainFlags -------------------------------------------------------------

void TrainFlags::add(CLI::App& cmd, std::string noise_flag_name, const std::string& seed_help) {
  noise_flag = std::move(noise_flag_name);
  options.push_back(
      cmd.add_option("--points", points, "M_train: training samples (the paper uses 10)")
          ->type_name("M")
          ->capture_default_str());
  options.push_back(cmd.add_option("--test-points", test_points,
                                   "M_test: held-out samples after the training ones (default 0, "
                                   "or 50 with --alpha auto)")
                        ->type_name("M"));
  seed_option = cmd.add_option("--seed", seed, seed_help)->type_name("S")->capture_default_str();
  options.push_back(cmd.add_option(noise_flag, noise,
                                   "process noise sigma_d in the training data: one value for "
                                   "every state component or one per component, e.g. 1e-3 or "
                                   "1e-3,0 (default: none)")
                        ->type_name("SIGMA"));
  options.push_back(
      cmd.add_option("--sigma-u", sigma_u, "sigma_u: standard deviation of the training input u")
          ->type_name("SIGMA")
          ->capture_default_str());
  options.push_back(cmd.add_option("--alpha", alpha,
                                   "ridge parameter alpha >= 0, or 'auto' to pick alpha in [0, 1] "
                                   "minimising the RMSE on the test points")
                        ->type_name("ALPHA|auto")
                        ->capture_default_str());
}

std::uint64_t TrainFlags::resolve_seed() const {
  return parse_seed(seed, "--seed");
}

TrainOptions TrainFlags::resolve(const Plant& plant, FeatureSpec features) const {
  TrainOptions options;
  options.features = std::move(features);
  options.seed = resolve_seed();
  options.data.train_points = parse_int(points, "--points", 1);
  options.auto_alpha = alpha == "auto";
  if (!options.auto_alpha) options.alpha = parse_nonnegative(alpha, "--alpha");
  if (!test_points.empty()) {
    options.data.test_points = parse_int(test_points, "--test-points", 0);
  } else if (options.auto_alpha) {
    options.data.test_points = 50;
  }
  if (options.auto_alpha && options.data.test_points < 1) {
    throw InputError("--alpha auto selects alpha on the test points and needs --test-points >= 1");
  }
  options.data.sigma_u = parse_nonnegative(sigma_u, "--sigma-u");
  if (!noise.empty()) options.data.noise_sigma = parse_sigmas(noise, plant, noise_flag);
  options.validate(plant);
  return options;
}

TrainResult train_or_throw(const Plant& plant, const TrainOptions& options, std::ostream& log) {
  TrainResult result = train_model(plant, options);
  if (!result.ok()) {
    throw InputError(fmt::format("{} ({} on {} training points, seed {})", result.brief_report(),
                                 describe_plant(plant), options.data.train_points, options.seed));
  }
  log << fmt::format("ngrc: {} ({} points, seed {})\n", result.brief_report(),
                     options.data.train_points, options.seed);
  return result;
}

std::string describe_plant(const Plant& plant) {
  std::vector<std::string> items;
  for (const auto& p : plant.parameters())
    items.push_back(fmt::format("{}={}", p.name, format_double(p.value)));
  return fmt::format("{} ({})", plant.name(), fmt::join(items, ", "));
}

}  // namespace ngrc::cli
