#include "common_options.hpp"

#include <fmt/format.h>
#include <cmath>
#include <ostream>
#include <tuple>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/plants/flow.hpp"
#include "ngrc/core/ridge.hpp"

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

void PlantFlags::add(CLI::App& cmd, bool box_flags) {
  name_option = cmd.add_option("--plant", name,
                               fmt::format("the map or flow to learn and control ({}); see `ngrc "
                                           "plants`",
                                           fmt::join(plant_names(), ", ")))
                    ->type_name("NAME")
                    ->capture_default_str();
  param_option = cmd.add_option("--param", params,
                                "a plant parameter, NAME=VALUE; repeat the flag or separate by "
                                "commas (defaults: " +
                                    known_parameters() +
                                    "; with --map/--flow: every name in the equations that is not "
                                    "a state or a control)")
                     ->type_name("NAME=VALUE")
                     ->delimiter(',')
                     ->expected(1)
                     ->take_all();
  const std::string region =
      "The default region of an equations plant (training starts and escape test, orbit search) "
      "is [-1, 1] in every component" +
      std::string(box_flags ? "; set another with --box-lower/--box-upper"
                            : " (random starts; --start gives another)");
  map_option = cmd.add_option("--map", map,
                              "a plant from equations instead of --plant: X[i+1] = EXPR, one "
                              "'x = EXPR' per state component in order (repeat the flag), e.g. "
                              "--map 'x = 1 - a*x^2 + y + u' --map 'y = b*x' --param a=1.4 "
                              "--param b=0.3. The controls are u, or u1, u2, ...; every other "
                              "name is a --param. " +
                                  region)
                   ->type_name("'x = EXPR'")
                   ->expected(1)
                   ->take_all()
                   ->check(non_empty());
  flow_option = cmd.add_option("--flow", flow,
                               "a plant from equations instead of --plant: dX/dt = EXPR, one "
                               "'x = EXPR' per state component (repeat the flag), e.g. --flow "
                               "'x = s*(y - x) + u' ... --dt 0.01; sampled every --dt with u held "
                               "over the interval, RK4 over --substeps. Names as for --map")
                    ->type_name("'x = EXPR'")
                    ->expected(1)
                    ->take_all()
                    ->check(non_empty());
  dt_option = add_real(cmd, "--dt", dt, Number::real(kPositive),
                       "sampling interval of a flow (--flow, required there, or a "
                       "continuous-time --plant: the same as --param dt=DT)",
                       false)
                  ->type_name("DT");
  substeps_option = add_int(cmd, "--substeps", substeps, Number::integer(1, kMaxFlowSubsteps),
                            "RK4 substeps per sampling interval of a flow (the same as --param "
                            "substeps=N; default 1 with --flow)",
                            false)
                        ->type_name("N");
}

bool PlantFlags::equations() const {
  return !map.empty() || !flow.empty();
}

namespace {

// The flag that gave the equations of `spec`.
std::string_view equations_flag(const PlantSpec& spec) {
  return spec.continuous_time ? "--flow" : "--map";
}

// make_plant(spec) with the errors naming the flags: the expression plant's
// messages start with "map"/"flow" (e.g. "map equation 2 'y = b*q': unknown
// name 'q' at position 7 ..."), which become "--map"/"--flow".
std::unique_ptr<Plant> make_from_flags(const PlantSpec& spec) {
  if (spec.equations.empty()) return with_context("--plant", [&] { return make_plant(spec); });
  try {
    return make_plant(spec);
  } catch (const InputError& e) {
    const std::string_view message = e.what();
    const std::string_view kind = spec.continuous_time ? "flow" : "map";
    if (message.starts_with(kind)) {
      throw InputError(std::string(equations_flag(spec)) +
                       std::string(message.substr(kind.size())));
    }
    throw InputError(fmt::format("{}: {}", equations_flag(spec), message));
  }
}

// --dt and --substeps on top of `spec`: only for a flow, and not twice.
// `given` are the --param overrides (a recorded parameter may be replaced).
void apply_sampling(const PlantFlags& f, PlantSpec& spec, const ParameterMap& given) {
  const bool dt_given = f.dt_option != nullptr && f.dt_option->count() > 0;
  const bool substeps_given = f.substeps_option != nullptr && f.substeps_option->count() > 0;
  if (!dt_given && !substeps_given) return;
  const bool flow =
      spec.equations.empty()
          ? with_context("--plant", [&] { return plant_info(spec.name); }).continuous_time
          : spec.continuous_time;
  const char* flag = dt_given ? "--dt" : "--substeps";
  if (!flow) {
    throw InputError(fmt::format(
        "{}: {} is a map; {} applies to a flow (--flow, or a continuous-time --plant such as "
        "lorenz63)",
        flag, spec.equations.empty() ? fmt::format("plant '{}'", spec.name) : "the --map plant",
        flag));
  }
  for (const auto& [given_flag, key, on] :
       {std::tuple{"--dt", "dt", dt_given}, std::tuple{"--substeps", "substeps", substeps_given}}) {
    if (on && given.count(key) != 0) {
      throw InputError(
          fmt::format("{} and --param {}=... give the same parameter; give one", given_flag, key));
    }
  }
  if (dt_given) spec.parameters["dt"] = f.dt;
  if (substeps_given) spec.parameters["substeps"] = f.substeps;
}

}  // namespace

PlantSpec PlantFlags::spec() const {
  const bool named = name_option != nullptr && name_option->count() > 0;
  if (!map.empty() && !flow.empty()) {
    throw InputError(
        "--map and --flow cannot be combined: the equations give X[i+1] (--map) or dX/dt "
        "(--flow)");
  }
  if (named && equations()) {
    throw InputError(fmt::format(
        "{} and --plant cannot be combined: a plant is a registry name (--plant) or equations "
        "(--map or --flow)",
        map.empty() ? "--flow" : "--map"));
  }
  PlantSpec spec;
  const ParameterMap given = parse_parameters(params, "--param");
  spec.parameters = given;
  if (equations()) {
    spec.continuous_time = !flow.empty();
    spec.equations = flow.empty() ? map : flow;
  } else {
    spec.name = name;
  }
  apply_sampling(*this, spec, given);
  if (spec.continuous_time && spec.parameters.count("dt") == 0) {
    throw InputError("--flow: give the sampling interval with --dt (> 0), e.g. --dt 0.01");
  }
  return spec;
}

std::unique_ptr<Plant> PlantFlags::make() const {
  return make_from_flags(spec());
}

std::unique_ptr<Plant> PlantFlags::make_for(const Model& model, std::string_view where) const {
  const TrainingInfo& info = model.info();
  const bool named = name_option != nullptr && name_option->count() > 0;
  // --plant NAME or --map/--flow: the flags' plant (--plant with the recorded
  // name keeps the recorded parameters under the overrides).
  if (named || equations()) {
    PlantSpec spec = this->spec();
    if (named && spec.name == info.plant.name && info.plant.equations.empty()) {
      ParameterMap merged = info.plant.parameters;
      for (const auto& [k, v] : spec.parameters) merged[k] = v;
      spec.parameters = std::move(merged);
    }
    return make_from_flags(spec);
  }
  if (info.plant.name.empty() && info.plant.equations.empty()) {
    throw InputError(fmt::format(
        "{}: the model records no plant (no training.plant); give the plant it was trained on "
        "with --plant (and --param), or --map/--flow",
        where));
  }
  // The recorded plant (a name or its equations), with the overrides.
  PlantSpec spec = info.plant;
  const ParameterMap given = parse_parameters(params, "--param");
  for (const auto& [k, v] : given) spec.parameters[k] = v;
  const std::string what = fmt::format("{}: the plant the model was trained on", where);
  with_context(what, [&] { apply_sampling(*this, spec, given); });
  return with_context(what, [&] { return make_plant(spec); });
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
  // "--orders none" is the empty list: no monomials (e.g. with --feature).
  const Number order = limits("orders");
  options.push_back(cmd.add_option_function<std::string>(
                           "--orders",
                           [this, order](const std::string& text) {
                             given.orders.clear();
                             if (trim(text) == "none") return;
                             for (auto piece : split(text, ','))
                               given.orders.push_back(
                                   static_cast<int>(order.to_integer(piece, "--orders")));
                           },
                           "monomial orders of the nonlinear features, e.g. 2,3, or 'none' for "
                           "no monomials (each " +
                               order.describe() + ")")
                        ->check(CLI::Validator(
                            [order](std::string& text) -> std::string {
                              if (trim(text) == "none") return {};
                              for (auto piece : split(text, ',')) {
                                std::string message = order(std::string(piece));
                                if (!message.empty()) return message;
                              }
                              return {};
                            },
                            "", "list"))
                        ->type_name("LIST|none")
                        ->default_str("2"));
  options.push_back(
      cmd.add_flag("--no-constant", no_constant, "leave out the constant feature c = 1"));
  options.push_back(cmd.add_option("--feature", given.terms,
                                   "a user feature term: an expression of the observed components, "
                                   "evaluated at every tap, e.g. 'abs(x)' or 'sin(x)*y'; repeat "
                                   "the flag for several terms")
                        ->type_name("EXPR")
                        ->expected(1)
                        ->take_all()
                        ->check(non_empty()));
  options.push_back(cmd.add_flag("--increment", given.increment,
                                 "predict the step dY = Y[i+1] - Y[i] (the NG-RC of Gauthier et "
                                 "al. 2021) instead of Y[i+1]"));
}

FeatureSpec FeatureFlags::resolve(const Plant& plant) const {
  FeatureSpec spec = default_feature_spec(plant);
  if (!observe.empty()) spec.observed = parse_components(observe, plant, "--observe");
  if (!outputs.empty()) spec.outputs = parse_components(outputs, plant, "--outputs");
  return apply(std::move(spec));
}

FeatureSpec FeatureFlags::apply(FeatureSpec spec) const {
  spec.taps = given.taps;
  spec.skip = given.skip;
  spec.orders = given.orders;
  spec.constant = !no_constant;
  spec.terms = given.terms;
  spec.increment = given.increment;
  // Terms first, so that a bad one is reported as the flag that gave it.
  (void)compile_terms(spec, "--feature");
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
  options.push_back(add_enum(cmd, "--on-escape", given.data.on_escape,
                             "what an escape of the training trajectory does: 'segment' ends the "
                             "segment and keeps its data (a new initial condition starts the "
                             "next), 'discard' throws the whole trajectory away (the paper's "
                             "rule, Sec. VI A)"));
  options.push_back(add_reals(cmd, "--box-lower", given.data.box_lower, Number::real(kAny),
                              "lower corner of the box training starts are drawn from and "
                              "escapes are tested against, one value per state component, e.g. "
                              "-1.5,-0.5 (default: the plant's sampling region)")
                        ->type_name("LIST"));
  options.push_back(add_reals(cmd, "--box-upper", given.data.box_upper, Number::real(kAny),
                              "upper corner of that box, one value per state component")
                        ->type_name("LIST"));
  options.push_back(add_real(cmd, "--nrmse-warn", given.nrmse_warning, Number::real(kPositive),
                             "warn when the held-out one-step NRMSE exceeds this (or the NRMSE "
                             "the training noise explains, if larger)")
                        ->type_name("NRMSE"));
  options.push_back(add_int(cmd, "--threads", threads, Number::integer(0, kMaxThreads),
                            "threads of a large fit (a design of 2^20 values or more, cut into "
                            "up to 4 chunks of rows); the model is the same for every count (0: "
                            "all hardware threads)")
                        ->type_name("N"));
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

void TrainFlags::apply_threads() const {
  set_fit_threads(threads);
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
  // The box, checked here to name the flags (the core names the keys).
  const auto& lower = options.data.box_lower;
  const auto& upper = options.data.box_upper;
  if (lower.empty() != upper.empty()) {
    throw InputError(fmt::format("--box-lower and --box-upper go together, got {}",
                                 lower.empty() ? "only --box-upper" : "only --box-lower"));
  }
  const auto n = static_cast<std::size_t>(plant.state_dim());
  for (const auto& [flag, box] :
       {std::pair{"--box-lower", &lower}, std::pair{"--box-upper", &upper}}) {
    if (!box->empty() && box->size() != n) {
      throw InputError(fmt::format("{}: needs {} values (one per state component: {}), got {}",
                                   flag, n, fmt::join(plant.state_names(), ", "), box->size()));
    }
  }
  for (std::size_t k = 0; k < lower.size(); ++k) {
    if (!(lower[k] < upper[k])) {
      throw InputError(fmt::format(
          "--box-lower must be below --box-upper in every component, got {} >= {} for {}",
          format_double(lower[k]), format_double(upper[k]), plant.state_names()[k]));
    }
  }
  options.validate(plant);
  options.data.validate(plant, options.features);
  return options;
}

// ---- ActuatorFlags ----------------------------------------------------------

void ActuatorFlags::add(CLI::App& cmd) {
  options.push_back(add_reals(cmd, "--u-min", u_min, Number::real(kAny),
                              "actuator lower bound: u is clamped to >= this, one value for "
                              "every control or one per control (default: none)")
                        ->type_name("U"));
  options.push_back(add_reals(cmd, "--u-max", u_max, Number::real(kAny),
                              "actuator upper bound: u is clamped to <= this, one value for "
                              "every control or one per control (default: none)")
                        ->type_name("U"));
  options.push_back(add_reals(cmd, "--u-rate", u_rate, Number::real(kPositive),
                              "actuator rate limit: |u_i - u_i-1| is clamped to <= this from the "
                              "second step on, one value for every control or one per control "
                              "(default: none)")
                        ->type_name("R"));
}

ActuatorLimits ActuatorFlags::resolve(int control_dim) const {
  ActuatorLimits limits{u_min, u_max, u_rate};
  limits.validate(control_dim, {"--u-min", "--u-max", "--u-rate"});
  return limits;
}

TrainResult train_or_throw(const Plant& plant, const TrainOptions& options, std::ostream& log) {
  TrainResult result = train_model(plant, options);
  if (!result.ok()) {
    throw InputError(fmt::format("{} ({} on {} training points, seed {})", result.brief_report(),
                                 describe_plant(plant), options.data.train_points, options.seed));
  }
  log << fmt::format("ngrc: {} ({} points, seed {})\n", result.brief_report(),
                     options.data.train_points, options.seed);
  if (result.warning) log << fmt::format("ngrc: warning: {}\n", *result.warning);
  return result;
}

std::string describe_plant(const Plant& plant) {
  std::vector<std::string> items;
  for (const auto& p : plant.parameters())
    items.push_back(fmt::format("{}={}", p.name, format_double(p.value)));
  return fmt::format("{} ({})", plant.name(), fmt::join(items, ", "));
}

}  // namespace ngrc::cli
