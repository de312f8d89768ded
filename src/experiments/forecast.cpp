// The forecast kind: autonomous NG-RC forecasts of an uncontrolled plant
// (forecast.hpp), one per trial, scored by the NRMSE over a horizon.
#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <limits>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/experiments/experiments.hpp"
#include "ngrc/experiments/target_syntax.hpp"

namespace ngrc {
namespace {

/// Work cap of one forecast experiment: trials x states generated.
constexpr long long kMaxForecastWork = 100'000'000;

[[noreturn]] void fail(const SettingLocator& at, std::string_view key, const std::string& why) {
  throw InputError(fmt::format("{}: {}", at(key), why));
}

// The [features] section for an autonomous model: control_dim 0.
FeatureSpec autonomous_features(const FeatureSpec& features, const Plant& plant,
                                const SettingLocator& at) {
  FeatureSpec spec = resolve_features(features, plant, at);
  spec.control_dim = 0;
  spec.state_names = plant.state_names();
  try {
    spec.validate();
  } catch (const InputError& e) {
    fail(at, "features", e.what());
  }
  return spec;
}

int steps_of(const SettingLocator& at, std::string_view key, double time, double dt) {
  try {
    return time_to_steps(time, dt, "time");
  } catch (const InputError& e) {
    fail(at, key, e.what());
  }
}

}  // namespace

void ForecastConfig::validate(const SettingLocator& at) const {
  check_experiment_name(name, at);
  if (trials < 1 || trials > kMaxTrials) {
    fail(at, "trials", fmt::format("must be in 1..{}, got {}", kMaxTrials, trials));
  }
  const auto p = plant.make(at);
  const FeatureSpec spec = autonomous_features(features, *p, at);
  {
    std::vector<int> observed = spec.observed, outputs = spec.outputs;
    std::sort(observed.begin(), observed.end());
    std::sort(outputs.begin(), outputs.end());
    if (observed != outputs) {
      fail(at, "features.outputs",
           fmt::format("must be the observed components [{}] (the model runs on its own "
                       "predictions), got [{}]",
                       fmt::join(spec.observed, ", "), fmt::join(spec.outputs, ", ")));
    }
  }
  const double dt = sample_interval(*p);
  for (auto [key, value] :
       {std::pair{"warmup_time", warmup_time}, std::pair{"trial_spacing_time", trial_spacing_time},
        std::pair{"horizon_time", horizon_time}, std::pair{"divergence_bound", divergence_bound},
        std::pair{"training.validation_time", training.validation_time},
        std::pair{"reference.nrmse", reference.nrmse},
        std::pair{"reference.std_error", reference.std_error},
        std::pair{"reference.alpha", reference.alpha}}) {
    if (!std::isfinite(value) || value < 0.0) {
      fail(at, key, fmt::format("must be finite and >= 0, got {}", format_double(value)));
    }
  }
  const int horizon = steps_of(at, "horizon_time", horizon_time, dt);
  if (horizon < 2) {
    fail(at, "horizon_time",
         fmt::format("{} is {} steps of dt = {}; the horizon needs at least 2 points (the start "
                     "and one forecast step)",
                     format_double(horizon_time), horizon, format_double(dt)));
  }
  const int warmup = steps_of(at, "warmup_time", warmup_time, dt);
  if (warmup < spec.history_length()) {
    fail(at, "warmup_time",
         fmt::format("{} is {} steps of dt = {}; the delay line needs (k-1)s + 1 = {} states "
                     "before the first sample",
                     format_double(warmup_time), warmup, format_double(dt), spec.history_length()));
  }
  if (training.points < 1 || training.points > kMaxTrainPoints) {
    fail(at, "training.points",
         fmt::format("must be in 1..{}, got {}", kMaxTrainPoints, training.points));
  }
  if (training.alpha.empty() || training.alpha.size() > kMaxForecastAlphas) {
    fail(at, "training.alpha",
         fmt::format("give 1..{} ridge parameters, got {}", kMaxForecastAlphas,
                     training.alpha.size()));
  }
  for (std::size_t a = 0; a < training.alpha.size(); ++a) {
    const double alpha = training.alpha[a];
    const std::string key = training.alpha.size() == 1 ? std::string("training.alpha")
                                                       : fmt::format("training.alpha[{}]", a);
    if (!std::isfinite(alpha) || alpha < 0.0) {
      fail(at, key, fmt::format("must be finite and >= 0, got {}", format_double(alpha)));
    }
  }
  const bool any_zero =
      std::any_of(training.alpha.begin(), training.alpha.end(), [](double a) { return a == 0.0; });
  if (any_zero && training.points < spec.total_dim()) {
    fail(at, "training.points",
         fmt::format("{} points are fewer than the {} features: with alpha = 0 the fit needs at "
                     "least as many",
                     training.points, spec.total_dim()));
  }
  if (training.validation_time > 0.0) {
    // The validation forecast: V points after M - V - 1 fitting samples, all
    // inside the training window (experiments.hpp, ForecastTraining).
    const int v = steps_of(at, "training.validation_time", training.validation_time, dt);
    const long long fit = static_cast<long long>(training.points) - v - 1;
    const long long need = any_zero ? spec.total_dim() : 1;
    if (v < 2) {
      fail(at, "training.validation_time",
           fmt::format("{} is {} steps of dt = {}; the validation forecast needs at least 2 "
                       "points (its start and one forecast step)",
                       format_double(training.validation_time), v, format_double(dt)));
    }
    if (fit < need) {
      fail(at, "training.validation_time",
           fmt::format("{} is {} steps of dt = {}; the validation models would fit M - V - 1 = "
                       "{} of the {} training samples, fewer than {}",
                       format_double(training.validation_time), v, format_double(dt), fit,
                       training.points, need));
    }
  }
  if (!(divergence_bound > 0.0)) {
    fail(at, "divergence_bound",
         fmt::format("must be > 0, got {}", format_double(divergence_bound)));
  }
  if (!start.empty()) (void)parse_state(start, *p, at("start"));
  const int last_warmup =
      steps_of(at, "trial_spacing_time", warmup_time + (trials - 1) * trial_spacing_time, dt);
  const long long states = static_cast<long long>(last_warmup) + training.points + horizon + 1;
  if (states > kMaxForecastSteps) {
    fail(at, "trials",
         fmt::format("the last trial generates {} states, more than the cap of {}", states,
                     kMaxForecastSteps));
  }
  // Every alpha regenerates the trajectory, twice when selecting.
  const long long runs = static_cast<long long>(training.alpha.size()) *
                         (training.validation_time > 0.0 ? 2 : 1) * trials;
  if (states * runs > kMaxForecastWork) {
    fail(at, "trials",
         fmt::format("{} forecasts ({} trials x {} alphas{}) of up to {} states are more than the "
                     "cap of {} states",
                     runs, trials, training.alpha.size(),
                     training.validation_time > 0.0 ? " x 2 for the validation" : "", states,
                     kMaxForecastWork));
  }
  // The core's own checks, as a backstop (they name the core's field).
  try {
    for (std::size_t a = 0; a < training.alpha.size(); ++a) {
      (void)options(*p, trials - 1, a).validate(*p);
    }
  } catch (const InputError& e) {
    fail(at, "features", e.what());
  }
}

ForecastOptions ForecastConfig::options(const Plant& p, int trial, std::size_t alpha) const {
  const double dt = sample_interval(p);
  ForecastOptions o;
  o.features = autonomous_features(features, p, key_only);
  o.warmup_steps = time_to_steps(warmup_time + trial * trial_spacing_time, dt, "warmup_time");
  o.train_points = training.points;
  o.horizon_steps = time_to_steps(horizon_time, dt, "horizon_time");
  o.alpha = training.alpha.at(alpha);
  o.divergence_bound = divergence_bound;
  if (!start.empty()) {
    const Eigen::VectorXd x0 = parse_state(start, p, "start");
    o.initial_state.assign(x0.data(), x0.data() + x0.size());
  }
  o.seed = derive_seed(seed, {seed_stream, 0, static_cast<std::uint64_t>(trial)});
  return o;
}

namespace {

// The validation forecast of `test` (experiments.hpp, ForecastTraining): the
// same start and warm-up, M_v = M - V - 1 samples, V points; its trajectory
// X_0 ... X_{W + M_v + V} ends at the test forecast's start t0 = W + M - 1.
ForecastOptions validation_options(const ForecastOptions& test, int validation_steps) {
  ForecastOptions v = test;
  v.train_points = test.train_points - validation_steps - 1;
  v.horizon_steps = validation_steps;
  return v;
}

// The chosen alpha of one trial: the smallest validation NRMSE (ties: the
// first); if none is finite, the latest divergence (ties: the first).
int choose_alpha(const std::vector<ForecastResult>& validation) {
  int best = -1;
  for (std::size_t a = 0; a < validation.size(); ++a) {
    const auto& r = validation[a];
    if (r.nrmse && (best < 0 || *r.nrmse < *validation[static_cast<std::size_t>(best)].nrmse)) {
      best = static_cast<int>(a);
    }
  }
  if (best >= 0) return best;
  int latest = -1;
  best = 0;
  for (std::size_t a = 0; a < validation.size(); ++a) {
    const int at = validation[a].diverged_at.value_or(-1);
    if (at > latest) {
      latest = at;
      best = static_cast<int>(a);
    }
  }
  return best;
}

Summary summarize_trials(const std::vector<ForecastResult>& trials, int& diverged) {
  std::vector<double> nrmse;
  diverged = 0;
  for (const auto& r : trials) {
    if (r.status == ForecastStatus::diverged) ++diverged;
    nrmse.push_back(r.nrmse ? *r.nrmse : std::numeric_limits<double>::quiet_NaN());
  }
  return summarize(nrmse);
}

}  // namespace

ForecastExperimentResult run_forecast_experiment(const ForecastConfig& config) {
  config.validate();
  const auto plant = config.plant.make();
  ForecastExperimentResult result;
  result.dt = sample_interval(*plant);
  const std::size_t n_alpha = config.training.alpha.size();
  const bool select = config.training.validation_time > 0.0;
  for (double alpha : config.training.alpha) {
    ForecastAlphaRun run;
    run.alpha = alpha;
    result.alphas.push_back(std::move(run));
  }
  if (select) {
    result.selection.emplace();
    result.selection->validation_steps =
        time_to_steps(config.training.validation_time, result.dt, "training.validation_time");
    result.selection->fit_points = config.training.points - result.selection->validation_steps - 1;
  }
  auto failed = [&](int t, double alpha, std::string_view what, const ForecastResult& r) {
    result.status = ExperimentStatus::failed;
    result.message = fmt::format("forecast '{}', trial {}, alpha {}{} ({}): {}", config.name, t,
                                 format_double(alpha), what, enum_name(r.status), r.message);
  };
  for (int t = 0; t < config.trials; ++t) {
    std::vector<ForecastResult> validation;
    for (std::size_t a = 0; a < n_alpha; ++a) {
      const ForecastOptions o = config.options(*plant, t, a);
      if (a == 0) {
        result.horizon_steps = o.horizon_steps;
        result.warmup_steps.push_back(o.warmup_steps);
      }
      ForecastResult r = run_forecast(*plant, o);
      if (r.status == ForecastStatus::rank_deficient || r.status == ForecastStatus::data_diverged) {
        failed(t, o.alpha, "", r);
        return result;
      }
      if (select) {
        ForecastResult v =
            run_forecast(*plant, validation_options(o, result.selection->validation_steps));
        if (v.status == ForecastStatus::data_diverged) {
          failed(t, o.alpha, ", validation", v);
          return result;
        }
        if (a == 0) result.selection->validation_start.push_back(v.start_index);
        validation.push_back(std::move(v));
      }
      result.alphas[a].trials.push_back(std::move(r));
    }
    if (select) {
      ForecastSelection& s = *result.selection;
      std::vector<std::optional<double>> scores;
      for (const auto& v : validation) scores.push_back(v.nrmse);
      s.validation_nrmse.push_back(std::move(scores));
      const int chosen = choose_alpha(validation);
      s.chosen.push_back(chosen);
      s.trials.push_back(result.alphas[static_cast<std::size_t>(chosen)].trials.back());
    }
  }
  for (auto& run : result.alphas) run.nrmse = summarize_trials(run.trials, run.diverged);
  if (select) {
    ForecastSelection& s = *result.selection;
    s.nrmse = summarize_trials(s.trials, s.diverged);
    // The last state a validation run generated: X_{W + M_v + V} (its trajectory's end).
    for (int w : result.warmup_steps) {
      s.last_state.push_back(w + s.fit_points + s.validation_steps);
    }
    result.trials = s.trials;
    result.nrmse = s.nrmse;
    result.diverged = s.diverged;
  } else {
    result.trials = result.alphas.front().trials;
    result.nrmse = result.alphas.front().nrmse;
    result.diverged = result.alphas.front().diverged;
  }
  return result;
}

}  // namespace ngrc
