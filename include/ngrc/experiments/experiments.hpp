// The experiments of the paper's Sec. IV and VI, one library function per
// figure: a config struct (aggregate, in-class defaults = the paper's
// settings) in, a result struct out.
//
//  - fig2: the Henon attractor, its fixed points, the period-4 orbit and the
//    trapping region (Fig. 2).
//  - fig3: one-step prediction RMSE on M_test points against M_train, for
//    several noise levels, alpha optimised per trial (Fig. 3, Sec. VI A).
//  - fig4/5/6: the noise-free control tasks for several gains K (Sec. VI B).
//  - fig7/8: P_U1 -> P_U2 with process noise, and with modelling error dW,
//    over a K grid, many trials per point (Sec. VI C).
//
// Every config has a field list, visit_fields(v), which calls
// v(key, member, limits, doc) for each setting and v.section(key, member)
// for each nested table. The same list drives TOML loading (unknown keys,
// wrong types and out-of-range values are errors naming file, line and key),
// the JSON written to run.json, and `--set key=value` overrides; see
// experiment_config.hpp.
//
// Seeding: trial t at grid point g of figure N uses
// derive_seed(seed, {N, g, t}) (monte_carlo.hpp); within a trial the
// training data use derive_seed(s, {0}), the process noise derive_seed(s,
// {1}) and dW derive_seed(s, {2}). Alternative readings of the same figure
// reuse the same streams (common random numbers), so the difference between
// readings is not sampling noise between different draws.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/experiments/monte_carlo.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/region.hpp"
#include "ngrc/core/ridge.hpp"
#include "ngrc/core/train.hpp"

namespace ngrc {

/// Bounds of a numeric setting (inclusive); checked on load and by validate().
struct Limits {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
};
inline constexpr Limits kAny{};
inline constexpr Limits kNonNegative{0.0, std::numeric_limits<double>::infinity()};
inline constexpr Limits kPositive{std::numeric_limits<double>::min(),
                                  std::numeric_limits<double>::infinity()};
inline constexpr Limits kAtLeastOne{1.0, std::numeric_limits<double>::infinity()};

/// Which plant, with parameter overrides (e.g. a = 1.2).
struct PlantConfig {
  std::string name = "henon";                                   ///< registry name
  ParameterMap parameters{{"a", 1.4}, {"b", 0.3}, {"g", 1.0}};  ///< parameter values by name
  template <class V>
  void visit_fields(V& v) {
    v("name", name, kAny, "plant registry name");
    v("parameters", parameters, kAny, "parameter overrides by name, e.g. a = 1.4");
  }
  /// Throws InputError (unknown plant or parameter).
  [[nodiscard]] std::unique_ptr<Plant> make() const;
};

/// The NG-RC features (features.hpp) without the dimensions, which come from
/// the plant.
struct FeatureConfig {
  std::vector<int> observed{0, 1};  ///< state components in X
  std::vector<int> outputs{0};      ///< state components in Y
  int taps = 1;                     ///< k
  int skip = 1;                     ///< s
  std::vector<int> orders{2};       ///< monomial orders
  bool constant = true;             ///< include c
  double constant_value = 1.0;      ///< c
  template <class V>
  void visit_fields(V& v) {
    v("observed", observed, kNonNegative, "observed state components (inputs X)");
    v("outputs", outputs, kNonNegative, "predicted and controlled components (Y)");
    v("taps", taps, kAtLeastOne, "time-delay taps k");
    v("skip", skip, kAtLeastOne, "tap spacing s");
    v("orders", orders, Limits{2, 16}, "monomial orders of O_nonlin");
    v("constant", constant, kAny, "include the constant feature c");
    v("constant_value", constant_value, kAny, "c");
  }
  /// The full spec for `plant`; throws InputError if it does not fit.
  [[nodiscard]] FeatureSpec resolve(const Plant& plant) const;
};

/// Training of the controller's model (Sec. VI: M_train = 10, no noise, alpha = 0).
struct TrainingConfig {
  int points = 10;       ///< M_train
  double sigma_u = 0.1;  ///< perturbation during training
  double noise = 0.0;    ///< process noise sigma on every state component during training
  double alpha = 0.0;    ///< ridge parameter
  template <class V>
  void visit_fields(V& v) {
    v("points", points, kAtLeastOne, "M_train");
    v("sigma_u", sigma_u, kNonNegative, "sigma_u of the training perturbation");
    v("noise", noise, kNonNegative, "process noise sigma_d during training");
    v("alpha", alpha, kNonNegative, "ridge parameter alpha");
  }
};

// ---------------------------------------------------------------- fig2 --

struct Fig2Config {
  std::string figure = "fig2";
  std::uint64_t seed = 1;
  PlantConfig plant;
  int points = 500;      ///< attractor points kept
  int transient = 1000;  ///< iterations discarded first
  int period = 4;        ///< the higher orbit shown
  template <class V>
  void visit_fields(V& v) {
    v("figure", figure, kAny, "which figure");
    v("seed", seed, kAny, "master seed");
    v.section("plant", plant);
    v("points", points, kAtLeastOne, "attractor points kept");
    v("transient", transient, kNonNegative, "iterations discarded before them");
    v("period", period, Limits{2, 64}, "period of the orbit shown");
  }
};

struct Fig2Result {
  Eigen::MatrixXd attractor;                 ///< points x 2
  std::vector<PeriodicOrbit> fixed_points;   ///< P_U1, P_U2 in orbits.hpp order
  std::vector<PeriodicOrbit> period_orbits;  ///< orbits of `period`, first = P1..P4
  std::vector<Region::Vertex> region;        ///< trapping region vertices (not closed)
};

[[nodiscard]] Fig2Result run_fig2(const Fig2Config& config);

// ---------------------------------------------------------------- fig3 --

/// Where the noise sigma_d is in Fig. 3's data (the paper: "we inject noise
/// into the map through d_x and d_y").
enum class NoiseReading {
  process,             ///< process noise in the map; train and test targets are noisy states
  process_clean_test,  ///< process noise in the map; test targets are the noise-free F(X_i, u_i)
  measurement,         ///< clean map; the measured x, y carry the noise (inputs and targets)
};
[[nodiscard]] std::string_view to_string(NoiseReading reading);
/// Throws InputError for an unknown name.
void parse_enum(std::string_view text, NoiseReading& out);

// EscapeTest (when a Fig. 3 data trajectory is discarded) is defined in
// training_data.hpp.
[[nodiscard]] std::string_view to_string(EscapeTest test);
/// Throws InputError for an unknown name.
void parse_enum(std::string_view text, EscapeTest& out);

struct AlphaSearchConfig {
  double alpha_max = 1.0;
  double log10_alpha_min = -16.0;
  int points_per_decade = 4;
  int refine_iterations = 40;
  bool include_zero = true;
  template <class V>
  void visit_fields(V& v) {
    v("alpha_max", alpha_max, kPositive, "upper end of the alpha interval");
    v("log10_alpha_min", log10_alpha_min, Limits{-300, 0}, "smallest non-zero alpha, 10^this");
    v("points_per_decade", points_per_decade, kAtLeastOne, "log grid density");
    v("refine_iterations", refine_iterations, kNonNegative, "golden-section steps");
    v("include_zero", include_zero, kAny, "also try alpha = 0");
  }
  [[nodiscard]] AlphaSearchOptions options() const;
};

struct Fig3Config {
  std::string figure = "fig3";
  std::uint64_t seed = 1;
  int trials = 100;
  PlantConfig plant;
  FeatureConfig features;
  std::vector<double> sigmas{1e-5, 1e-4, 1e-3, 1e-2, 1e-1};  ///< sigma_d on x and y
  int m_train_min = 2;
  int m_train_max = 20;
  int m_test = 50;
  double sigma_u = 0.1;
  NoiseReading noise = NoiseReading::process;
  AlphaSearchConfig alpha_search;
  int report_m_train = 10;                  ///< M_train of the reported claims
  EscapeTest escape = EscapeTest::diverge;  ///< see EscapeTest and report.md
  double escape_bound = 1e3;
  int max_restarts = 100000;
  template <class V>
  void visit_fields(V& v) {
    v("figure", figure, kAny, "which figure");
    v("seed", seed, kAny, "master seed");
    v("trials", trials, kAtLeastOne, "trials per (sigma_d, M_train)");
    v.section("plant", plant);
    v.section("features", features);
    v("sigmas", sigmas, kNonNegative, "noise levels sigma_d");
    v("m_train_min", m_train_min, kAtLeastOne, "smallest M_train");
    v("m_train_max", m_train_max, kAtLeastOne, "largest M_train");
    v("m_test", m_test, kAtLeastOne, "M_test");
    v("sigma_u", sigma_u, kNonNegative, "sigma_u of the training perturbation");
    v("noise", noise, kAny, "process | process_clean_test | measurement");
    v.section("alpha_search", alpha_search);
    v("report_m_train", report_m_train, kAtLeastOne, "M_train of the reported values");
    v("escape", escape, kAny, "diverge | region: when a data trajectory is discarded");
    v("escape_bound", escape_bound, kPositive, "|state| beyond this counts as diverged");
    v("max_restarts", max_restarts, kNonNegative, "escapes before a dataset is given up");
  }
  void validate() const;
};

struct Fig3Point {
  double sigma = 0.0;
  int m_train = 0;
  Summary rmse;            ///< test RMSE at the selected alpha; a failed fit counts as failed
  Summary alpha;           ///< the selected alpha
  double restarts = 0.0;   ///< mean number of discarded (escaped) trajectories per dataset
  double restarted = 0.0;  ///< fraction of datasets with at least one restart
};

struct Fig3Result {
  RunOutcome outcome = RunOutcome::completed;
  std::vector<Fig3Point> points;  ///< sigma-major, M_train minor
  [[nodiscard]] const Fig3Point* find(double sigma, int m_train) const;
};

[[nodiscard]] Fig3Result run_fig3(const Fig3Config& config, const MonteCarloOptions& mc);

// ------------------------------------------------------------ fig4/5/6 --

struct ControlTaskConfig {
  std::string figure = "fig4";
  std::uint64_t seed = 1;
  PlantConfig plant;
  FeatureConfig features;
  TrainingConfig training;
  std::string target = "fixed:2";  ///< target.hpp syntax
  std::string start = "fixed:1";   ///< "fixed:N" or "x,y"
  std::vector<double> gains{0.0, 0.3, 0.6, 0.9};
  int steps = 100;
  double threshold = 0.01;  ///< first_below threshold for the relative error
  template <class V>
  void visit_fields(V& v) {
    v("figure", figure, kAny, "which figure");
    v("seed", seed, kAny, "master seed");
    v.section("plant", plant);
    v.section("features", features);
    v.section("training", training);
    v("target", target, kAny, "desired trajectory: fixed:N | orbit:P[@J] | seq:... | file:PATH");
    v("start", start, kAny, "start state: fixed:N or comma-separated values");
    v("gains", gains, kAny, "gains K");
    v("steps", steps, kAtLeastOne, "iterations N");
    v("threshold", threshold, kPositive, "relative-error threshold for first_below");
  }
};
/// The paper's three tasks: fig4 (P_U1 -> P_U2), fig5 (period 4 from (-1, 0)),
/// fig6 (+-1.5 from (0, 0), first target -1.5).
[[nodiscard]] ControlTaskConfig control_task_defaults(std::string_view figure);

struct ControlTaskResult {
  TrainStatus training = TrainStatus::ok;  ///< runs is empty unless ok
  std::vector<double> gains;
  std::vector<ClosedLoopResult> runs;  ///< one per gain, same model
  RidgeFit fit;                        ///< the model's training fit
  [[nodiscard]] const ClosedLoopResult* at_gain(double k) const;
};

[[nodiscard]] ControlTaskResult run_control_task(const ControlTaskConfig& config);

// -------------------------------------------------------------- fig7/8 --

struct NoiseSweepConfig {
  std::string figure = "fig7";
  std::uint64_t seed = 1;
  int trials = 100;
  PlantConfig plant;
  FeatureConfig features;
  TrainingConfig training;
  std::string target = "fixed:2";
  std::string start = "fixed:1";
  std::vector<double> sigmas{1e-5, 1e-4, 1e-3, 1e-2, 1e-1};  ///< process noise on x and y
  double k_min = -1.0;
  double k_max = 1.0;
  double k_step = 0.1;
  int steps = 150;
  int rmse_begin = 50;
  int rmse_end = 150;
  double failure_threshold = 1e3;       ///< RMSE above this (or non-finite) is a failure
  double divergence_bound = 1e3;        ///< |state| above this ends the run (a failure)
  double model_error = 0.0;             ///< sigma_dW = model_error * sigma_d (fig8: 1)
  bool perturb_control_weights = true;  ///< dW also perturbs W_u
  double failure_k_max = 0.9;           ///< failure rates count runs with |K| <= this
  template <class V>
  void visit_fields(V& v) {
    v("figure", figure, kAny, "which figure");
    v("seed", seed, kAny, "master seed");
    v("trials", trials, kAtLeastOne, "trials per (sigma_d, K)");
    v.section("plant", plant);
    v.section("features", features);
    v.section("training", training);
    v("target", target, kAny, "desired trajectory");
    v("start", start, kAny, "start state");
    v("sigmas", sigmas, kNonNegative, "noise levels sigma_d during control");
    v("k_min", k_min, Limits{-10, 10}, "first gain K");
    v("k_max", k_max, Limits{-10, 10}, "last gain K");
    v("k_step", k_step, Limits{1e-6, 20}, "gain step");
    v("steps", steps, kAtLeastOne, "iterations N");
    v("rmse_begin", rmse_begin, kNonNegative, "first iteration of the RMSE window");
    v("rmse_end", rmse_end, kNonNegative, "last iteration of the RMSE window");
    v("failure_threshold", failure_threshold, kPositive, "RMSE counted as failure above this");
    v("divergence_bound", divergence_bound, kPositive, "|state| that ends a run");
    v("model_error", model_error, kNonNegative, "sigma_dW / sigma_d");
    v("perturb_control_weights", perturb_control_weights, kAny, "dW also perturbs W_u");
    v("failure_k_max", failure_k_max, kNonNegative, "failure rates over |K| <= this");
  }
  void validate() const;
  /// k_min, k_min + k_step, ... <= k_max, each rounded to 12 decimals.
  [[nodiscard]] std::vector<double> gains() const;
};
[[nodiscard]] NoiseSweepConfig noise_sweep_defaults(std::string_view figure);

struct SweepLevel {
  double sigma = 0.0;
  std::vector<Summary> rmse;  ///< one per gain
  int best_gain = -1;         ///< index of the smallest mean RMSE (-1: all failed)
  int runs_in_band = 0;       ///< runs with |K| <= failure_k_max
  int failures_in_band = 0;
  int failures_total = 0;
  [[nodiscard]] double failure_rate() const {
    return runs_in_band > 0 ? static_cast<double>(failures_in_band) / runs_in_band : 0.0;
  }
};

struct NoiseSweepResult {
  RunOutcome outcome = RunOutcome::completed;
  std::vector<double> gains;
  std::vector<SweepLevel> levels;  ///< one per sigma
};

[[nodiscard]] NoiseSweepResult run_noise_sweep(const NoiseSweepConfig& config,
                                               const MonteCarloOptions& mc);

// ------------------------------------------------------------- any --

using ExperimentConfig = std::variant<Fig2Config, Fig3Config, ControlTaskConfig, NoiseSweepConfig>;

/// The paper's settings for fig2 ... fig8 (the same as experiments/<fig>.toml).
[[nodiscard]] ExperimentConfig default_config(std::string_view figure);
[[nodiscard]] std::string_view figure_of(const ExperimentConfig& config);
/// The figure number N of "figN" (the experiment index in derive_seed).
[[nodiscard]] int figure_number(std::string_view figure);
/// All figure names the experiments know: fig2 ... fig8.
[[nodiscard]] const std::vector<std::string>& experiment_names();

}  // namespace ngrc
