// Shared pieces of the experiments: names, plant, features and training
// settings, and the configs' validation.
#include <fmt/format.h>
#include <algorithm>
#include <cmath>

#include "control_setup.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/experiments/experiments.hpp"
#include "ngrc/experiments/target_syntax.hpp"

namespace ngrc {
namespace {

[[noreturn]] void fail(const SettingLocator& at, std::string_view key, const std::string& why) {
  throw InputError(fmt::format("{}: {}", at(key), why));
}

// Runs `body`; an InputError from the core (which names the core's field) is
// re-thrown prefixed with at(key).
template <class F>
auto prefixed(const SettingLocator& at, std::string_view key, F&& body) {
  try {
    return body();
  } catch (const InputError& e) {
    fail(at, key, e.what());
  }
}

void check_list_size(const SettingLocator& at, std::string_view key, std::size_t size,
                     long long cap) {
  if (size == 0) fail(at, key, "must not be empty");
  if (static_cast<long long>(size) > cap) {
    fail(at, key, fmt::format("at most {} values, got {}", cap, size));
  }
}

// The number of points of the grid first, first + step, ... <= last, without
// building it (a cap check must not allocate what it refuses).
long long grid_count(double first, double last, double step) {
  const double n = std::floor((last - first) / step + 1e-9);
  return n < 0.0 ? 0 : n > 1e15 ? static_cast<long long>(1e15) : static_cast<long long>(n) + 1;
}

void check_sweep_work(const SettingLocator& at, int trials, long long grid_points) {
  const long long total = static_cast<long long>(trials) * grid_points;
  if (total > kMaxSweepTrials) {
    fail(at, "trials",
         fmt::format("{} trials x {} grid points = {} trials, more than the cap of {} per sweep",
                     trials, grid_points, total, kMaxSweepTrials));
  }
}

void check_window(const SettingLocator& at, const ControlMetrics& metrics, int steps) {
  prefixed(at, "metrics", [&] { metrics.validate(); });
  if (metrics.rmse_end > steps) {
    fail(at, "metrics.rmse_end",
         fmt::format("must be <= steps ({}), got {}", steps, metrics.rmse_end));
  }
}

// The plant, features, target and start of a control experiment, checked
// and made (the training settings checked in between, as before).
ControlSetup check_task(const SettingLocator& at, const PlantConfig& plant_config,
                        const FeatureSpec& features, const TrainingSettings& training,
                        const std::string& target, const std::string& start) {
  auto plant = plant_config.make(at);
  FeatureSpec spec = resolve_features(features, *plant, at);
  training.validate(*plant, spec, at);
  if (target.empty()) {
    fail(at, "target", "required: fixed:N | orbit:P[@J] | seq:v1,v2,... | file:PATH");
  }
  // One orbit search per period for both (a target fixed:2 and a start
  // fixed:1 read the same fixed points).
  OrbitCatalog orbits(*plant);
  DesiredTrajectory desired = parse_target(target, orbits, spec, at("target"));
  if (start.empty()) fail(at, "start", "required: fixed:N or comma-separated values");
  Eigen::VectorXd x0 = parse_state(start, orbits, at("start"));
  return ControlSetup{std::move(plant), std::move(spec), std::move(desired), std::move(x0)};
}

}  // namespace

std::string key_only(std::string_view key) {
  return fmt::format("key '{}'", key);
}

void check_experiment_name(std::string_view name, const SettingLocator& at) {
  if (name.empty()) fail(at, "name", "must not be empty");
  if (name.size() > kMaxExperimentNameLength) {
    fail(at, "name",
         fmt::format("at most {} characters, got {}", kMaxExperimentNameLength, name.size()));
  }
  const bool safe = std::all_of(name.begin(), name.end(), [](char ch) {
    const auto c = static_cast<unsigned char>(ch);
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.';
  });
  if (!safe || name.front() == '.') {
    fail(at, "name",
         fmt::format("'{}' is not a safe file name: use letters, digits, '_', '-' and '.' "
                     "(not first)",
                     abbreviate(name)));
  }
}

// ---------------------------------------------------------------- plant --

PlantSpec PlantConfig::spec() const {
  PlantSpec s;
  s.name = name;
  s.continuous_time = !flow.empty();
  s.equations = flow.empty() ? map : flow;
  s.parameters = parameters;
  return s;
}

void PlantConfig::validate(const SettingLocator& at) const {
  if (!map.empty() || !flow.empty()) {
    const std::string key = map.empty() ? "plant.flow" : "plant.map";
    if (!map.empty() && !flow.empty()) fail(at, "plant.flow", "give map or flow, not both");
    if (!name.empty()) {
      fail(at, "plant.name", fmt::format("give a plant name or {}, not both", key));
    }
    prefixed(at, key, [&] { (void)make_plant(spec()); });
    return;
  }
  const auto names = plant_names();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    std::string known;
    for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
    fail(at, "plant.name", fmt::format("unknown plant '{}' (known: {})", abbreviate(name), known));
  }
  // The plant's own parameters, at their defaults; overrides must name one.
  const auto defaults = make_plant(name)->parameters();
  std::string known;
  for (const auto& p : defaults) known += (known.empty() ? "" : ", ") + p.name;
  for (const auto& [key, value] : parameters) {
    const bool found = std::any_of(defaults.begin(), defaults.end(),
                                   [&key = key](const PlantParameter& p) { return p.name == key; });
    if (!found) {
      fail(at, "plant.parameters." + key,
           fmt::format("{} has no parameter '{}' ({})", name, abbreviate(key), known));
    }
  }
  prefixed(at, "plant.parameters", [&] { (void)make_plant(name, parameters); });
}

std::unique_ptr<Plant> PlantConfig::make(const SettingLocator& at) const {
  validate(at);
  return make_plant(spec());
}

FeatureSpec resolve_features(const FeatureSpec& features, const Plant& plant,
                             const SettingLocator& at) {
  FeatureSpec spec = features;
  spec.state_dim = plant.state_dim();
  spec.control_dim = plant.control_dim();
  spec.state_names = plant.state_names();
  prefixed(at, "features", [&] { spec.validate(); });
  return spec;
}

void TrainingSettings::validate(const Plant& plant, const FeatureSpec& spec,
                                const SettingLocator& at) const {
  prefixed(at, "training", [&] { data.validate(plant, spec); });
  if (!std::isfinite(alpha) || alpha < 0.0) {
    fail(at, "training.alpha", fmt::format("must be finite and >= 0, got {}", alpha));
  }
}

TrainOptions TrainingSettings::options(const FeatureSpec& spec, std::uint64_t seed) const {
  TrainOptions o;
  o.features = spec;
  o.data = data;
  o.alpha = alpha;
  o.seed = seed;
  return o;
}

// -------------------------------------------------------------- configs --

void AttractorConfig::validate(const SettingLocator& at) const {
  check_experiment_name(name, at);
  const auto p = plant.make(at);
  OrbitOptions box;
  box.box_lower = box_lower;
  box.box_upper = box_upper;
  try {
    box.validate(*p);
  } catch (const InputError& e) {
    fail(at, box_lower.size() == box_upper.size() ? "box_upper" : "box_lower", e.what());
  }
  if (points < 1 || points > kMaxAttractorPoints) {
    fail(at, "points", fmt::format("must be in 1..{}, got {}", kMaxAttractorPoints, points));
  }
  if (transient < 0 || transient > kMaxAttractorPoints) {
    fail(at, "transient", fmt::format("must be in 0..{}, got {}", kMaxAttractorPoints, transient));
  }
  if (period < 2 || period > kMaxOrbitPeriod) {
    fail(at, "period", fmt::format("must be in 2..{}, got {}", kMaxOrbitPeriod, period));
  }
}

void PredictionSweepConfig::validate(const SettingLocator& at) const {
  check_experiment_name(name, at);
  if (trials < 1 || trials > kMaxTrials) {
    fail(at, "trials", fmt::format("must be in 1..{}, got {}", kMaxTrials, trials));
  }
  const auto p = plant.make(at);
  const FeatureSpec spec = resolve_features(features, *p, at);
  check_list_size(at, "sigmas", sigmas.size(), kMaxNoiseLevels);
  for (std::size_t s = 0; s < sigmas.size(); ++s) {
    if (!std::isfinite(sigmas[s]) || sigmas[s] < 0.0) {
      fail(at, fmt::format("sigmas[{}]", s),
           fmt::format("must be finite and >= 0, got {}", sigmas[s]));
    }
  }
  if (m_train_min < 1) fail(at, "m_train_min", fmt::format("must be >= 1, got {}", m_train_min));
  if (m_train_max < m_train_min) {
    fail(at, "m_train_max",
         fmt::format("must be >= m_train_min ({}), got {}", m_train_min, m_train_max));
  }
  if (m_train_max > kMaxTrainPoints) {
    fail(at, "m_train_max", fmt::format("must be <= {}, got {}", kMaxTrainPoints, m_train_max));
  }
  if (training.test_points < 1) {
    fail(at, "training.test_points",
         fmt::format("must be >= 1 (the sweep scores on the test points), got {}",
                     training.test_points));
  }
  // The largest dataset of the sweep, with noise on every component.
  TrainingDataOptions largest = training;
  largest.train_points = m_train_max;
  largest.noise_sigma.clear();
  prefixed(at, "training", [&] { largest.validate(*p, spec); });
  prefixed(at, "alpha_search", [&] { alpha_search.validate(); });
  check_sweep_work(at, trials,
                   static_cast<long long>(sigmas.size()) * (m_train_max - m_train_min + 1));
}

void ControlTaskConfig::validate(const SettingLocator& at) const {
  (void)validated_setup(*this, at);
}

ControlSetup validated_setup(const ControlTaskConfig& c, const SettingLocator& at) {
  check_experiment_name(c.name, at);
  ControlSetup setup = check_task(at, c.plant, c.features, c.training, c.target, c.start);
  check_list_size(at, "gains", c.gains.size(), kMaxGains);
  for (std::size_t j = 0; j < c.gains.size(); ++j) {
    if (!std::isfinite(c.gains[j])) {
      fail(at, fmt::format("gains[{}]", j), fmt::format("must be finite, got {}", c.gains[j]));
    }
  }
  if (c.steps < 1 || c.steps > kMaxRecordedSteps) {
    fail(at, "steps", fmt::format("must be in 1..{}, got {}", kMaxRecordedSteps, c.steps));
  }
  if (!std::isfinite(c.divergence_bound) || !(c.divergence_bound > 0.0)) {
    fail(at, "divergence_bound", fmt::format("must be finite and > 0, got {}", c.divergence_bound));
  }
  // Every run is recorded whole (closed_loop.hpp): the task keeps gains x
  // (steps + 1) iterations.
  const long long recorded = static_cast<long long>(c.gains.size()) * (c.steps + 1LL);
  if (recorded > kMaxRecordedSteps) {
    fail(at, "steps",
         fmt::format("{} gains x {} recorded iterations = {}, more than the cap of {} per "
                     "control task",
                     c.gains.size(), c.steps + 1LL, recorded, kMaxRecordedSteps));
  }
  // The task itself scores nothing over the window; a run shorter than
  // rmse_end simply has no RMSE (ClosedLoopResult::rmse).
  prefixed(at, "metrics", [&] { c.metrics.validate(); });
  return setup;
}

void NoiseSweepConfig::validate(const SettingLocator& at) const {
  (void)validated_setup(*this, at);
}

ControlSetup validated_setup(const NoiseSweepConfig& c, const SettingLocator& at) {
  check_experiment_name(c.name, at);
  if (c.trials < 1 || c.trials > kMaxTrials) {
    fail(at, "trials", fmt::format("must be in 1..{}, got {}", kMaxTrials, c.trials));
  }
  ControlSetup setup = check_task(at, c.plant, c.features, c.training, c.target, c.start);
  check_list_size(at, "sigmas", c.sigmas.size(), kMaxNoiseLevels);
  for (std::size_t s = 0; s < c.sigmas.size(); ++s) {
    if (!std::isfinite(c.sigmas[s]) || c.sigmas[s] < 0.0) {
      fail(at, fmt::format("sigmas[{}]", s),
           fmt::format("must be finite and >= 0, got {}", c.sigmas[s]));
    }
  }
  for (auto [key, value] : {std::pair{"k_min", c.k_min}, std::pair{"k_max", c.k_max}}) {
    if (!std::isfinite(value)) fail(at, key, fmt::format("must be finite, got {}", value));
  }
  if (!std::isfinite(c.k_step) || !(c.k_step > 0.0)) {
    fail(at, "k_step", fmt::format("must be finite and > 0, got {}", c.k_step));
  }
  if (c.k_max < c.k_min) {
    fail(at, "k_max",
         fmt::format("must be >= k_min ({}), got {}", format_double(c.k_min),
                     format_double(c.k_max)));
  }
  const long long n_k = grid_count(c.k_min, c.k_max, c.k_step);
  if (n_k > kMaxGains) {
    fail(at, "k_step",
         fmt::format("the K grid {} ... {} in steps of {} has {} points, at most {}",
                     format_double(c.k_min), format_double(c.k_max), format_double(c.k_step), n_k,
                     kMaxGains));
  }
  if (c.steps < 1 || c.steps > kMaxRecordedSteps) {
    fail(at, "steps", fmt::format("must be in 1..{}, got {}", kMaxRecordedSteps, c.steps));
  }
  if (!std::isfinite(c.divergence_bound) || !(c.divergence_bound > 0.0)) {
    fail(at, "divergence_bound", fmt::format("must be finite and > 0, got {}", c.divergence_bound));
  }
  if (!std::isfinite(c.model_error) || c.model_error < 0.0) {
    fail(at, "model_error", fmt::format("must be finite and >= 0, got {}", c.model_error));
  }
  check_window(at, c.metrics, c.steps);
  check_sweep_work(at, c.trials, static_cast<long long>(c.sigmas.size()) * n_k);
  return setup;
}

std::vector<double> NoiseSweepConfig::gains() const {
  std::vector<double> out;
  const long long n = std::min<long long>(grid_count(k_min, k_max, k_step), kMaxGains);
  out.reserve(static_cast<std::size_t>(std::max<long long>(n, 0)));
  for (long long j = 0; j < n; ++j) {
    const double k = k_min + static_cast<double>(j) * k_step;
    out.push_back(std::round(k * 1e12) / 1e12);
  }
  return out;
}

ExperimentKind kind_of(const ExperimentConfig& config) {
  return std::visit([](const auto& c) { return c.kind; }, config);
}

const std::string& name_of(const ExperimentConfig& config) {
  return std::visit([](const auto& c) -> const std::string& { return c.name; }, config);
}

const PredictionPoint* PredictionSweepResult::find(double sigma, int m_train) const {
  for (const auto& p : points) {
    if (p.sigma == sigma && p.m_train == m_train) return &p;
  }
  return nullptr;
}

const ClosedLoopResult* ControlTaskResult::at_gain(double k) const {
  for (std::size_t j = 0; j < gains.size() && j < runs.size(); ++j) {
    if (std::abs(gains[j] - k) < 1e-12) return &runs[j];
  }
  return nullptr;
}

}  // namespace ngrc
