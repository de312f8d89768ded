// Generic experiment kinds on top of ngrc::core: a config struct (aggregate,
// in-class defaults that suit any plant) in, a result struct out. The paper's
// figures are instances of these kinds, configured by the paper app's TOML
// files; this layer knows no figure.
//
//  - attractor:        the uncontrolled orbit from a random start, the fixed
//                      points, the orbits of one period and the sampling region.
//  - prediction_sweep: one-step prediction RMSE on M_test points against
//                      M_train, for several noise levels sigma_d, alpha
//                      optimised per trial on the test RMSE.
//  - control_task:     one model, trained once, controls the plant from one
//                      start toward one target for each gain K of a list.
//  - noise_sweep:      the same task with process noise sigma_d (and an
//                      optional modelling error dW ~ N(0, (model_error
//                      sigma_d)^2) on the weights) over a K grid, a new model
//                      per trial, many trials per (sigma_d, K).
//  - forecast:         an autonomous model of an uncontrolled plant, trained
//                      after a warm-up and run on its own predictions; NRMSE
//                      over a horizon (forecast.hpp), beside a published value.
//
// Every config reuses the core's option structs (FeatureSpec,
// TrainingDataOptions, AlphaSearchOptions, ControlMetrics) and has a field
// list, visit_fields(v) (fields.hpp), which calls v(key, member, limits, doc)
// for each setting and v.section(key, member) for each nested table. The same
// list drives TOML loading, the JSON written to run.json and `--set
// key=value` overrides; see experiment_config.hpp.
//
// Seeding: trial t at grid point g of an experiment with seed_stream e uses
// derive_seed(seed, {e, g, t}) (monte_carlo.hpp); a control task is the
// single trial (0, 0). Within a trial the training data use derive_seed(s,
// {0}), the process noise (or the measurement noise of a prediction sweep)
// derive_seed(s, {1}) and dW derive_seed(s, {2}). Alternative readings of the
// same experiment reuse the same streams (common random numbers), so the
// difference between readings is not sampling noise between different draws.
//
// Caps: every size a config can set is bounded (the constants below and the
// core's kMaxTrainPoints, kMaxRecordedSteps, ...), and every error names the
// key, so that no file can ask for unbounded memory or time.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/fields.hpp"
#include "ngrc/core/forecast.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/region.hpp"
#include "ngrc/core/ridge.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/core/training_data.hpp"
#include "ngrc/experiments/monte_carlo.hpp"

namespace ngrc {

// ---------------------------------------------------------------- caps --

/// Trials per grid point of a sweep.
inline constexpr int kMaxTrials = 1'000'000;
/// Trials x grid points of one sweep: the whole run's work, and the size of
/// its result table (tens of bytes per trial).
inline constexpr long long kMaxSweepTrials = 10'000'000;
/// Entries of a `sigmas` list.
inline constexpr int kMaxNoiseLevels = 1'000;
/// Entries of a `gains` list, and points of a K grid.
inline constexpr int kMaxGains = 10'000;
/// Points and transient iterations of an attractor.
inline constexpr int kMaxAttractorPoints = 10'000'000;
/// Characters of an experiment name.
inline constexpr std::size_t kMaxExperimentNameLength = 64;

// ------------------------------------------------------------- settings --

/// How an error names a setting: key -> "FILE:LINE: key 'k'" for a file,
/// "key 'k'" by default. Every validate() below prefixes its InputError with
/// it, so that a loader can add file and line.
using SettingLocator = std::function<std::string(std::string_view key)>;
/// "key 'K'".
[[nodiscard]] std::string key_only(std::string_view key);

/// Checks that `name` is a safe file stem: 1 to kMaxExperimentNameLength
/// characters, letters, digits, '_', '-' and '.', not starting with '.' (so
/// no path separator, no "..", no hidden file). Throws InputError "AT: ...",
/// with AT = at("name").
void check_experiment_name(std::string_view name, const SettingLocator& at = key_only);

/// Which plant, with parameter overrides. `parameters` holds only overrides:
/// a parameter not listed keeps the named plant's own default. Or a plant
/// from equations (expression_plant.hpp): `map` or `flow` lists "x = ..." in
/// state order, `name` is empty and `parameters` holds every parameter (a
/// flow's dt and substeps among them). In a file, `name` and `map`/`flow`
/// are exclusive; a file that gives equations and no name gets name "".
struct PlantConfig {
  std::string name = "henon";     ///< registry name (plant.hpp, plant_names())
  std::vector<std::string> map;   ///< X[i+1] equations, e.g. "x = 1 - a*x^2 + y + u"
  std::vector<std::string> flow;  ///< dX/dt equations, e.g. "x = s*(y - x) + u"
  ParameterMap parameters;        ///< overrides by name, e.g. a = 1.2
  template <class V>
  void visit_fields(V& v) {
    v("name", name, kAny, "plant registry name");
    v("map", map, kAny, "a plant from equations: X[i+1], one \"x = ...\" per state");
    v("flow", flow, kAny, "a plant from equations: dX/dt, one \"x = ...\" per state");
    v("parameters", parameters, kAny, "parameter overrides by name, e.g. a = 1.2");
  }
  /// The spec the plant is made from.
  [[nodiscard]] PlantSpec spec() const;
  /// Throws InputError at("plant.name") for an unknown plant,
  /// at("plant.parameters.q") "henon has no parameter 'q' (a, b, g)" for an
  /// unknown parameter, at("plant.parameters") for a value the plant refuses.
  void validate(const SettingLocator& at = key_only) const;
  /// validate(), then the plant.
  [[nodiscard]] std::unique_ptr<Plant> make(const SettingLocator& at = key_only) const;
};

/// The [features] section: a FeatureSpec whose state_dim and control_dim
/// (not visited) are taken from `plant`. Throws InputError at("features").
[[nodiscard]] FeatureSpec resolve_features(const FeatureSpec& features, const Plant& plant,
                                           const SettingLocator& at = key_only);

/// The [training] section of a control task or noise sweep: the data
/// generator's options (training_data.hpp) and the ridge parameter alpha.
struct TrainingSettings {
  TrainingDataOptions data;
  double alpha = 0.0;  ///< ridge parameter
  template <class V>
  void visit_fields(V& v) {
    data.visit_fields(v);
    v("alpha", alpha, kNonNegative, "ridge parameter alpha");
  }
  /// Throws InputError at("training.<field>").
  void validate(const Plant& plant, const FeatureSpec& spec,
                const SettingLocator& at = key_only) const;
  /// The TrainOptions of one model.
  [[nodiscard]] TrainOptions options(const FeatureSpec& spec, std::uint64_t seed) const;
};

/// A visitor adapter that hides some keys of a struct's field list, for a
/// section whose other fields an experiment sets itself (e.g. the sweep's
/// M_train). Hidden keys are then unknown keys to a reader.
template <class V>
struct HideKeys {
  V& v;
  std::span<const std::string_view> hidden;
  template <class T>
  void operator()(std::string_view key, T& member, Limits limits, std::string_view doc) {
    for (std::string_view h : hidden) {
      if (h == key) return;
    }
    v(key, member, limits, doc);
  }
  template <class S>
  void section(std::string_view key, S& member) {
    v.section(key, member);
  }
};

/// The kinds of experiment, as named by `kind` in a file.
enum class ExperimentKind { attractor, prediction_sweep, control_task, noise_sweep, forecast };
template <>
struct EnumNames<ExperimentKind> {
  static constexpr std::array<std::pair<ExperimentKind, std::string_view>, 5> list{
      {{ExperimentKind::attractor, "attractor"},
       {ExperimentKind::prediction_sweep, "prediction_sweep"},
       {ExperimentKind::control_task, "control_task"},
       {ExperimentKind::noise_sweep, "noise_sweep"},
       {ExperimentKind::forecast, "forecast"}}};
};

/// How an experiment ended.
///  - completed: every trial ran and the result holds what was asked for;
///  - cancelled: stopped through MonteCarloOptions::cancel, the result is
///    partial and must not be used;
///  - failed: the experiment produced nothing to report (e.g. the model of a
///    control task could not be trained); `message` names the experiment and
///    the cause, and callers exit non-zero.
enum class ExperimentStatus { completed, cancelled, failed };
template <>
struct EnumNames<ExperimentStatus> {
  static constexpr std::array<std::pair<ExperimentStatus, std::string_view>, 3> list{
      {{ExperimentStatus::completed, "completed"},
       {ExperimentStatus::cancelled, "cancelled"},
       {ExperimentStatus::failed, "failed"}}};
};

// The fields every kind starts with: its name (names the output files), the
// stream index e of derive_seed(seed, {e, g, t}) and the master seed.
template <class V>
void visit_experiment_header(V& v, std::string& name, std::uint64_t& seed_stream,
                             std::uint64_t& seed) {
  v("name", name, kAny, "names the output files: letters, digits, '_', '-', '.'");
  v("seed_stream", seed_stream, kNonNegative, "experiment index e in derive_seed(seed, {e, ...})");
  v("seed", seed, kAny, "master seed");
}

// ----------------------------------------------------------- attractor --

struct AttractorConfig {
  static constexpr ExperimentKind kind = ExperimentKind::attractor;
  std::string name = "attractor";
  std::uint64_t seed_stream = 0;
  std::uint64_t seed = 1;
  PlantConfig plant;
  int points = 500;      ///< attractor points kept
  int transient = 1000;  ///< iterations discarded first
  int period = 4;        ///< the higher orbit shown
  /// Where the orbit starts and fixed points and orbits are sought (OrbitOptions'
  /// box, widened by box_margin); empty: the plant's region.
  std::vector<double> box_lower, box_upper;
  template <class V>
  void visit_fields(V& v) {
    visit_experiment_header(v, name, seed_stream, seed);
    v.section("plant", plant);
    v("points", points, Limits{1, kMaxAttractorPoints}, "attractor points kept");
    v("transient", transient, Limits{0, kMaxAttractorPoints}, "iterations discarded first");
    v("period", period, Limits{2, kMaxOrbitPeriod}, "period of the orbits found");
    v("box_lower", box_lower, kAny,
      "lower corner of the box the orbit starts in and orbits are sought from (empty: the "
      "plant's region)");
    v("box_upper", box_upper, kAny, "upper corner of that box");
  }
  /// Throws InputError naming the key (see SettingLocator).
  void validate(const SettingLocator& at = key_only) const;
};

struct AttractorResult {
  ExperimentStatus status = ExperimentStatus::completed;
  std::string message;                       ///< why it failed (empty otherwise)
  Eigen::MatrixXd attractor;                 ///< points x d_s
  std::vector<PeriodicOrbit> fixed_points;   ///< in orbits.hpp order
  std::vector<PeriodicOrbit> period_orbits;  ///< orbits of `period`
  std::vector<Region::Vertex> region;        ///< sampling region vertices (not closed)
  [[nodiscard]] bool ok() const { return status == ExperimentStatus::completed; }
};

/// Fails (status failed) if the orbit leaves the finite numbers.
[[nodiscard]] AttractorResult run_attractor(const AttractorConfig& config);

// ---------------------------------------------------- prediction_sweep --

/// Where the noise sigma_d is in the data of a prediction sweep.
enum class NoiseReading {
  process,             ///< process noise in the map; train and test targets are noisy states
  process_clean_test,  ///< process noise in the map; test targets are the noise-free F(X_i, u_i)
  measurement,         ///< clean map; the measured states carry the noise (inputs and targets)
};
template <>
struct EnumNames<NoiseReading> {
  static constexpr std::array<std::pair<NoiseReading, std::string_view>, 3> list{
      {{NoiseReading::process, "process"},
       {NoiseReading::process_clean_test, "process_clean_test"},
       {NoiseReading::measurement, "measurement"}}};
};
/// enum_name(reading).
[[nodiscard]] inline std::string_view to_string(NoiseReading reading) {
  return enum_name(reading);
}

/// The [training] section of a prediction sweep: TrainingDataOptions without
/// points (M_train) and noise (sigma_d), which the sweep sets per grid point.
struct PredictionTrainingView {
  TrainingDataOptions& options;
  template <class V>
  void visit_fields(V& v) {
    static constexpr std::array<std::string_view, 2> kHidden{"points", "noise"};
    HideKeys<V> h{v, kHidden};
    options.visit_fields(h);
  }
};

struct PredictionSweepConfig {
  static constexpr ExperimentKind kind = ExperimentKind::prediction_sweep;
  std::string name = "prediction_sweep";
  std::uint64_t seed_stream = 0;
  std::uint64_t seed = 1;
  int trials = 100;
  PlantConfig plant;
  FeatureSpec features;
  std::vector<double> sigmas{1e-5, 1e-4, 1e-3, 1e-2, 1e-1};  ///< sigma_d on every component
  int m_train_min = 2;
  int m_train_max = 20;
  /// The data generator; train_points (= M_train, swept) and noise_sigma
  /// (= sigma_d, swept) are set per grid point and are not keys.
  TrainingDataOptions training = [] {
    TrainingDataOptions o;
    o.test_points = 50;  // M_test
    return o;
  }();
  NoiseReading noise = NoiseReading::process;
  AlphaSearchOptions alpha_search;
  int report_m_train = 10;  ///< M_train of the values a report quotes
  template <class V>
  void visit_fields(V& v) {
    visit_experiment_header(v, name, seed_stream, seed);
    v("trials", trials, Limits{1, kMaxTrials}, "trials per (sigma_d, M_train)");
    v.section("plant", plant);
    v.section("features", features);
    v("sigmas", sigmas, kNonNegative, "noise levels sigma_d");
    v("m_train_min", m_train_min, Limits{1, kMaxTrainPoints}, "smallest M_train");
    v("m_train_max", m_train_max, Limits{1, kMaxTrainPoints}, "largest M_train");
    PredictionTrainingView view{training};
    v.section("training", view);
    v("noise", noise, kAny, "process | process_clean_test | measurement");
    v.section("alpha_search", alpha_search);
    v("report_m_train", report_m_train, Limits{1, kMaxTrainPoints},
      "M_train of the values a report quotes");
  }
  void validate(const SettingLocator& at = key_only) const;
};

struct PredictionPoint {
  double sigma = 0.0;
  int m_train = 0;
  Summary rmse;            ///< test RMSE at the selected alpha; a failed fit counts as failed
  Summary alpha;           ///< the selected alpha
  double restarts = 0.0;   ///< mean number of discarded (escaped) trajectories per dataset
  double restarted = 0.0;  ///< fraction of datasets with at least one restart
};

struct PredictionSweepResult {
  ExperimentStatus status = ExperimentStatus::completed;
  std::string message;                  ///< why it failed (empty otherwise)
  std::vector<PredictionPoint> points;  ///< sigma-major, M_train minor
  [[nodiscard]] bool ok() const { return status == ExperimentStatus::completed; }
  [[nodiscard]] const PredictionPoint* find(double sigma, int m_train) const;
};

/// Fails (status failed) if no trial at any grid point gave an RMSE.
[[nodiscard]] PredictionSweepResult run_prediction_sweep(const PredictionSweepConfig& config,
                                                         const MonteCarloOptions& mc);

/// Whether two sweeps draw the same datasets: equal in everything but the
/// name, the alpha search, report_m_train and the reading of the noise, where
/// process and process_clean_test (noise in the map) count as equal and
/// measurement (a clean map) as different. Same seed, seed_stream, trials,
/// plant, features, sigmas, M_train range and [training] options give the
/// same dataset for trial t at grid point g.
[[nodiscard]] bool same_prediction_data(const PredictionSweepConfig& a,
                                        const PredictionSweepConfig& b);

/// The configs partitioned by same_prediction_data: indices into `configs`,
/// each group ascending, groups in the order of their first member.
[[nodiscard]] std::vector<std::vector<std::size_t>> prediction_sweep_groups(
    std::span<const PredictionSweepConfig> configs);

/// Runs every config, sharing the data draw within each group of
/// prediction_sweep_groups: every dataset is generated once and each reading
/// of the group is evaluated on it (its own test targets or measurement
/// noise, its own alpha search). results[i] is bit-identical to
/// run_prediction_sweep(configs[i], mc). Groups run one after the other, each
/// in one run_trials (mc.progress counts the trials of one group at a time);
/// once cancelled, every remaining result is cancelled.
[[nodiscard]] std::vector<PredictionSweepResult> run_prediction_sweeps(
    std::span<const PredictionSweepConfig> configs, const MonteCarloOptions& mc);

// -------------------------------------------------------- control_task --

struct ControlTaskConfig {
  static constexpr ExperimentKind kind = ExperimentKind::control_task;
  std::string name = "control_task";
  std::uint64_t seed_stream = 0;
  std::uint64_t seed = 1;
  PlantConfig plant;
  FeatureSpec features;
  TrainingSettings training;
  std::string target;  ///< required: target_syntax.hpp (fixed:N, orbit:P[@J], seq:..., file:PATH)
  std::string start;   ///< required: fixed:N or comma-separated values
  std::vector<double> gains{0.0, 0.3, 0.6, 0.9};  ///< at most kMaxGains
  /// Iterations N of each run; every run is recorded, so gains x (N + 1) is
  /// capped at kMaxRecordedSteps.
  int steps = 150;
  double divergence_bound = ClosedLoopOptions{}.divergence_bound;
  /// How callers score the runs (settled_at, rmse); a run shorter than
  /// metrics.rmse_end has no RMSE.
  ControlMetrics metrics;
  template <class V>
  void visit_fields(V& v) {
    visit_experiment_header(v, name, seed_stream, seed);
    v.section("plant", plant);
    v.section("features", features);
    v.section("training", training);
    v("target", target, kAny, "desired trajectory: fixed:N | orbit:P[@J] | seq:... | file:PATH");
    v("start", start, kAny, "start state: fixed:N or comma-separated values");
    v("gains", gains, kAny, "gains K (K = k I)");
    v("steps", steps, Limits{1, kMaxRecordedSteps}, "iterations N");
    v("divergence_bound", divergence_bound, kPositive, "|state| that ends a run");
    v.section("metrics", metrics);
  }
  /// Also parses target and start (errors at("target"), at("start")).
  void validate(const SettingLocator& at = key_only) const;
};

struct ControlTaskResult {
  ExperimentStatus status = ExperimentStatus::completed;
  std::string message;                     ///< why it failed (empty otherwise)
  TrainStatus training = TrainStatus::ok;  ///< runs is empty unless ok
  std::vector<double> gains;
  std::vector<ClosedLoopResult> runs;  ///< one per gain, same model
  RidgeFit fit;                        ///< the model's training fit
  [[nodiscard]] bool ok() const { return status == ExperimentStatus::completed; }
  [[nodiscard]] const ClosedLoopResult* at_gain(double k) const;
};

/// Fails (status failed, runs empty) if the model cannot be trained.
[[nodiscard]] ControlTaskResult run_control_task(const ControlTaskConfig& config);

// --------------------------------------------------------- noise_sweep --

struct NoiseSweepConfig {
  static constexpr ExperimentKind kind = ExperimentKind::noise_sweep;
  std::string name = "noise_sweep";
  std::uint64_t seed_stream = 0;
  std::uint64_t seed = 1;
  int trials = 100;
  PlantConfig plant;
  FeatureSpec features;
  TrainingSettings training;
  std::string target;                                        ///< required, as in ControlTaskConfig
  std::string start;                                         ///< required
  std::vector<double> sigmas{1e-5, 1e-4, 1e-3, 1e-2, 1e-1};  ///< process noise on every component
  double k_min = -1.0;
  double k_max = 1.0;
  double k_step = 0.1;
  int steps = 150;
  double divergence_bound = ClosedLoopOptions{}.divergence_bound;  ///< |state| that ends a run
  double model_error = 0.0;             ///< sigma_dW = model_error * sigma_d
  bool perturb_control_weights = true;  ///< dW also perturbs W_u
  ControlMetrics metrics;
  template <class V>
  void visit_fields(V& v) {
    visit_experiment_header(v, name, seed_stream, seed);
    v("trials", trials, Limits{1, kMaxTrials}, "trials per (sigma_d, K)");
    v.section("plant", plant);
    v.section("features", features);
    v.section("training", training);
    v("target", target, kAny, "desired trajectory");
    v("start", start, kAny, "start state");
    v("sigmas", sigmas, kNonNegative, "noise levels sigma_d during control");
    v("k_min", k_min, Limits{-10, 10}, "first gain K");
    v("k_max", k_max, Limits{-10, 10}, "last gain K");
    v("k_step", k_step, Limits{1e-6, 20}, "gain step");
    v("steps", steps, Limits{1, kMaxRecordedSteps}, "iterations N");
    v("divergence_bound", divergence_bound, kPositive, "|state| that ends a run");
    v("model_error", model_error, kNonNegative, "sigma_dW / sigma_d");
    v("perturb_control_weights", perturb_control_weights, kAny, "dW also perturbs W_u");
    v.section("metrics", metrics);
  }
  void validate(const SettingLocator& at = key_only) const;
  /// k_min, k_min + k_step, ... <= k_max, each rounded to 12 decimals
  /// (at most kMaxGains of them).
  [[nodiscard]] std::vector<double> gains() const;
};

struct SweepLevel {
  double sigma = 0.0;
  std::vector<Summary> rmse;  ///< one per gain
  int best_gain = -1;         ///< index of the smallest mean RMSE (-1: all failed)
  int runs_in_band = 0;       ///< runs with |K| <= metrics.failure_band
  int failures_in_band = 0;
  int failures_total = 0;
  [[nodiscard]] double failure_rate() const {
    return runs_in_band > 0 ? static_cast<double>(failures_in_band) / runs_in_band : 0.0;
  }
};

struct NoiseSweepResult {
  ExperimentStatus status = ExperimentStatus::completed;
  std::string message;  ///< why it failed (empty otherwise)
  std::vector<double> gains;
  std::vector<SweepLevel> levels;  ///< one per sigma
  int training_failures = 0;       ///< trials whose model could not be trained
  [[nodiscard]] bool ok() const { return status == ExperimentStatus::completed; }
};

/// How run_noise_sweep runs the closed loops. Both ways give the same result
/// bit for bit, for every thread count and block size.
struct NoiseSweepEngine {
  /// true: every trial's model is trained first (in parallel, one Trainer per
  /// thread), then all runs go through one BatchClosedLoop, its blocks in
  /// parallel; false: each trial trains and runs run_closed_loop on its own.
  bool batched = true;
  std::size_t block = 256;  ///< trajectories per block of the batch (>= 1)
};

/// Trial t at (sigma_d, K) trains a model from seed derive_seed(s, {0}) (s
/// the trial's Monte-Carlo seed), perturbs it by dW (model_error > 0) from
/// derive_seed(s, {2}) and runs the loop with noise from derive_seed(s, {1});
/// a perturbed W_u the controller cannot act through is a failed run.
/// Progress counts 2 x trials: the trainings, then the runs.
///
/// Fails (status failed) if the model of any trial cannot be trained: such a
/// trial is not a control run, and counting it as a failed run would bias
/// the failure rate. The levels are still filled (those trials counted as
/// failures) for inspection.
[[nodiscard]] NoiseSweepResult run_noise_sweep(const NoiseSweepConfig& config,
                                               const MonteCarloOptions& mc,
                                               const NoiseSweepEngine& engine = {});

// ------------------------------------------------------------ forecast --

/// A published value to report beside the measured NRMSE: data of the
/// experiment file, never of the code.
struct ForecastReference {
  double nrmse = 0.0;      ///< the published NRMSE (0: none)
  double std_error = 0.0;  ///< its standard error (0: none given)
  double alpha = 0.0;      ///< the ridge parameter it was published at (0: not given)
  std::string source;      ///< where it comes from
  template <class V>
  void visit_fields(V& v) {
    v("nrmse", nrmse, kNonNegative, "the published NRMSE to report beside ours (0: none)");
    v("std_error", std_error, kNonNegative, "its standard error (0: none given)");
    v("alpha", alpha, kNonNegative, "the ridge parameter it was published at (0: not given)");
    v("source", source, kAny, "where the published value comes from");
  }
};

/// Most ridge parameters one forecast experiment compares.
inline constexpr int kMaxForecastAlphas = 64;

/// The [training] section of a forecast: M_train, the ridge parameters and
/// the held-out choice among them (the data are the plant's own uncontrolled
/// trajectory, so no sigma_u or noise).
///
/// `alpha` is one number or a list; every trial is forecast once per alpha
/// (the same trajectory, so the alphas are compared on common data).
///
/// validation_time > 0 also chooses an alpha per trial without looking at
/// the test horizon. With V = round(validation_time / dt) points and the
/// test forecast starting at t0 = W + M - 1 (forecast.hpp), each alpha is
/// trained on the first M_v = M - V - 1 training samples only and forecast
/// autonomously over V points from the end of that shorter fit, states
/// t0 - V - 1 ... t0 - 2, inside the training window. The validation run
/// generates X_0 ... X_{W + M_v + V} = X_t0 (forecast.hpp's trajectory), so
/// no state after t0, the test forecast's given start, is generated, scored
/// or normalised by. The chosen alpha is
/// the one of smallest validation NRMSE (ties: the first in the list); when
/// every validation forecast diverges, the one that diverged latest. Its test
/// result is the forecast of that alpha trained on all M samples: the
/// per-alpha result, unchanged.
struct ForecastTraining {
  int points = 400;                ///< M_train
  std::vector<double> alpha{0.0};  ///< ridge parameters, at most kMaxForecastAlphas
  double validation_time = 0.0;    ///< 0: no choice, the first alpha is the headline
  template <class V>
  void visit_fields(V& v) {
    v("points", points, Limits{1, kMaxTrainPoints}, "M_train: training samples");
    v("alpha", alpha, kNonNegative,
      "ridge parameter alpha, or a list of them: one forecast per alpha and trial");
    v("validation_time", validation_time, kNonNegative,
      "> 0: choose alpha per trial by the NRMSE of a forecast over this time that ends inside "
      "the training window (never the test horizon)");
  }
};

/// An autonomous forecast (forecast.hpp) of an uncontrolled plant: train on
/// one trajectory after a warm-up, run the model on its own predictions from
/// the end of training and score the NRMSE over a horizon. Times are in the
/// plant's time unit (steps of its parameter dt; iterations for a map) and
/// become steps as round(time / dt). Trial t warms up for warmup_time + t
/// trial_spacing_time from the same start (the authors' ten trials), or, with
/// no `start`, from its own random start in the sampling region (seed
/// derive_seed(seed, {seed_stream, 0, t})).
struct ForecastConfig {
  static constexpr ExperimentKind kind = ExperimentKind::forecast;
  std::string name = "forecast";
  std::uint64_t seed_stream = 0;
  std::uint64_t seed = 1;
  int trials = 1;
  PlantConfig plant;
  FeatureSpec features = [] {
    FeatureSpec f;
    f.outputs = f.observed;  // every observed component is predicted
    return f;
  }();
  ForecastTraining training;
  std::string start;  ///< comma-separated X_0; empty: random in the sampling region per trial
  double warmup_time = 5.0;
  double trial_spacing_time = 0.0;
  double horizon_time = 1.104;
  double divergence_bound = 1e6;
  ForecastReference reference;
  template <class V>
  void visit_fields(V& v) {
    visit_experiment_header(v, name, seed_stream, seed);
    v("trials", trials, Limits{1, kMaxTrials}, "forecasts (warm-ups or random starts)");
    v.section("plant", plant);
    v.section("features", features);
    v.section("training", training);
    v("start", start, kAny, "X_0, comma-separated values (empty: random per trial)");
    v("warmup_time", warmup_time, kNonNegative, "time before the first training target");
    v("trial_spacing_time", trial_spacing_time, kNonNegative,
      "trial t warms up for warmup_time + t * this");
    v("horizon_time", horizon_time, kPositive,
      "the NRMSE horizon from the end of training, its start included");
    v("divergence_bound", divergence_bound, kPositive, "|forecast| that counts as diverged");
    v.section("reference", reference);
  }
  void validate(const SettingLocator& at = key_only) const;
  /// The core options of trial t (validated).
  [[nodiscard]] ForecastOptions options(const Plant& plant, int trial, std::size_t alpha = 0) const;
};

/// The trials of one ridge parameter.
struct ForecastAlphaRun {
  double alpha = 0.0;
  std::vector<ForecastResult> trials;  ///< one per trial
  Summary nrmse;                       ///< over the trials; a diverged one counts as failed
  int diverged = 0;                    ///< trials whose forecast diverged
};

/// The held-out choice of alpha (ForecastTraining::validation_time > 0).
struct ForecastSelection {
  int validation_steps = 0;  ///< V: points of each validation forecast, its start included
  int fit_points = 0;        ///< M - V - 1: samples the validation models train on
  /// Per trial: the state index of the validation forecast's start and of the
  /// last state the validation used (= the test forecast's start t0; every
  /// test point after it is unseen).
  std::vector<int> validation_start, last_state;
  /// [trial][alpha]: the validation NRMSE; absent if that forecast diverged
  /// (or its fit failed).
  std::vector<std::vector<std::optional<double>>> validation_nrmse;
  std::vector<int> chosen;             ///< per trial: the index of its alpha in `alphas`
  std::vector<ForecastResult> trials;  ///< per trial: alphas[chosen[t]].trials[t]
  Summary nrmse;                       ///< over the chosen forecasts
  int diverged = 0;
};

struct ForecastExperimentResult {
  ExperimentStatus status = ExperimentStatus::completed;
  std::string message;  ///< why it failed (empty otherwise)
  double dt = 1.0;      ///< the sampling interval the times were divided by
  int horizon_steps = 0;
  std::vector<int> warmup_steps;         ///< per trial
  std::vector<ForecastAlphaRun> alphas;  ///< one per training.alpha, in order
  std::optional<ForecastSelection> selection;
  /// The headline, what forecast.csv and the plot show: the chosen alphas'
  /// forecasts when selecting, else those of the first alpha.
  std::vector<ForecastResult> trials;  ///< one per trial
  Summary nrmse;                       ///< over the trials; a diverged one counts as failed
  int diverged = 0;                    ///< trials whose forecast diverged
  [[nodiscard]] bool ok() const { return status == ExperimentStatus::completed; }
};

/// Fails (status failed) if a trial's model cannot be trained or the plant's
/// own trajectory diverges; a diverged forecast is a result.
[[nodiscard]] ForecastExperimentResult run_forecast_experiment(const ForecastConfig& config);

// ------------------------------------------------------------- any --

using ExperimentConfig = std::variant<AttractorConfig, PredictionSweepConfig, ControlTaskConfig,
                                      NoiseSweepConfig, ForecastConfig>;

[[nodiscard]] ExperimentKind kind_of(const ExperimentConfig& config);
/// The config's name (names the output files).
[[nodiscard]] const std::string& name_of(const ExperimentConfig& config);

}  // namespace ngrc
