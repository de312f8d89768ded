#include "common_options.hpp"

#include <fmt/format.h>
#include <cmath>
#include <ostream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc::cli {

namespace {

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

std::vector<double> expand_sigmas(const std::vector<double>& given, const Plant& plant,
                                  std::string_view what) {
  std::vector<double> sigma = given;
  const auto ds = static_cast<std::size_t>(plant.state_dim());
  if (sigma.size() == 1) {
    sigma.assign(ds, sigma[0]);
  } else if (sigma.size() != ds) {
    throw InputError(fmt::format(
        "{}: {} values given; give one (for every component) or {} (one per state component "
        "of plant '{}')",
        what, sigma.size(), ds, plant.name()));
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
      try {
        index = static_cast<int>(parse_integer(part, what, 0, plant.state_dim() - 1));
      } catch (const InputError&) {
        index = -1;  // reported below with the names and the index range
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
    // The value is read like every numeric flag (flag_values.hpp).
    map[name] = Number::real(kAny).to_real(trim(std::string_view(item).substr(eq + 1)),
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
  if (!named && info.plant.empty()) {
    throw InputError(fmt::format(
        "{}: the model records no plant (no training.plant); give the plant it was trained on "
        "with --plant (and --param)",
        where));
  }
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
  const auto limits = [](std::string_view key) {
    return integer_range<int>(field_limits<FeatureSpec>(key));
  };
  options.push_back(cmd.add_option("--observe", observe,
                                   "observed state components X (inputs), as names or 0-based "
                                   "indices, e.g. x,y or 0 (default: all)")
                        ->type_name("LIST")
                        ->check(non_empty()));
  options.push_back(cmd.add_option("--outputs", outputs,
                                   "predicted and controlled components Y, e.g. x (default: the "
                                   "first d_u components, x for henon)")
                        ->type_name("LIST")
                        ->check(non_empty()));
  options.push_back(add_int(cmd, "--taps", given.taps, limits("taps"),
                            "k: time-delay taps of the linear features")
                        ->type_name("K"));
  options.push_back(
      add_int(cmd, "--skip", given.skip, limits("skip"), "s: spacing of the taps in iterations")
          ->type_name("S"));
  options.push_back(add_ints(cmd, "--orders", given.orders, limits("orders"),
                             "monomial orders of the nonlinear features, e.g. 2,3")
                        ->type_name("LIST"));
  options.push_back(
      cmd.add_flag("--no-constant", no_constant, "leave out the constant feature c = 1"));
}

FeatureSpec FeatureFlags::resolve(const Plant& plant) const {
  FeatureSpec spec = default_feature_spec(plant);
  if (!observe.empty()) spec.observed = parse_components(observe, plant, "--observe");
  if (!outputs.empty()) spec.outputs = parse_components(outputs, plant, "--outputs");
  spec.taps = given.taps;
  spec.skip = given.skip;
  spec.orders = given.orders;
  spec.constant = !no_constant;
  spec.validate();
  return spec;
}

// ---- TrainFlags -------------------------------------------------------------

void TrainFlags::add(CLI::App& cmd, std::string noise_flag_name, const std::string& seed_help) {
  noise_flag = std::move(noise_flag_name);
  const auto limits = [](std::string_view key) {
    return integer_range<int>(field_limits<TrainingDataOptions>(key));
  };
  options.push_back(add_int(cmd, "--points", given.data.train_points, limits("points"),
                            "M_train: training samples (the paper uses 10)")
                        ->type_name("M"));
  test_points_option = add_int(cmd, "--test-points", given.data.test_points, limits("test_points"),
                               "M_test: held-out samples after the training ones (default 0, or "
                               "50 with --alpha auto)",
                               false)
                           ->type_name("M");
  options.push_back(test_points_option);
  seed_option = add_seed(cmd, "--seed", given.seed, seed_help)->type_name("S");
  options.push_back(add_reals(cmd, noise_flag, noise, Number::real(kNonNegative),
                              "process noise sigma_d in the training data: one value for every "
                              "state component or one per component, e.g. 1e-3 or 1e-3,0 "
                              "(default: none)")
                        ->type_name("SIGMA"));
  options.push_back(add_real(cmd, "--sigma-u", given.data.sigma_u, Number::real(kNonNegative),
                             "sigma_u: standard deviation of the training input u")
                        ->type_name("SIGMA"));
  const Number alpha = Number::real(kNonNegative).or_word("auto");
  options.push_back(cmd.add_option_function<std::string>(
                           "--alpha",
                           [this, alpha](const std::string& text) {
                             given.auto_alpha = text == "auto";
                             if (!given.auto_alpha) given.alpha = alpha.to_real(text, "--alpha");
                           },
                           "ridge parameter alpha, or 'auto' to pick alpha in [0, 1] minimising "
                           "the RMSE on the test points (" +
                               alpha.describe() + ")")
                        ->check(alpha.validator())
                        ->type_name("ALPHA|auto")
                        ->default_str("0"));
}

TrainOptions TrainFlags::resolve(const Plant& plant, FeatureSpec features) const {
  TrainOptions options = given;
  options.features = std::move(features);
  if (options.auto_alpha && test_points_option->count() == 0) options.data.test_points = 50;
  if (options.auto_alpha && options.data.test_points < 1) {
    throw InputError("--alpha auto selects alpha on the test points and needs --test-points >= 1");
  }
  options.data.noise_sigma =
      noise.empty() ? std::vector<double>{} : expand_sigmas(noise, plant, noise_flag);
  options.validate(plant);
  options.data.validate(plant, options.features);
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
