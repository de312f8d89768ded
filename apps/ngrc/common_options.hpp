// Flag groups shared by the subcommands.
//
// Numbers are read by the one validator of flag_values.hpp; the flags fill the
// core's own option structs (TrainOptions, FeatureSpec, TrainingDataOptions)
// and take their ranges from those structs' visit_fields, so a flag accepts
// exactly what the struct documents. Syntax that depends on the plant (state
// component names, one sigma per component) is resolved once the plant is
// known. Errors are ngrc::InputError naming the flag, which cli.cpp turns
// into "ngrc: error: <message>" and exit code 1.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "flag_values.hpp"
#include "ngrc/core/actuator_limits.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"

namespace ngrc::cli {

// ---- Plant-dependent values (each throws InputError naming `what`) --------

/// Standard deviations per state component: one value (applied to every
/// component) or one value per component (each already checked finite and
/// >= 0 by the flag's validator). All zeros give an empty list (no noise).
[[nodiscard]] std::vector<double> expand_sigmas(const std::vector<double>& sigma,
                                                const Plant& plant, std::string_view what);
/// Comma-separated state components, each a name from the plant ("x,y") or a
/// 0-based index ("0,1").
[[nodiscard]] std::vector<int> parse_components(std::string_view text, const Plant& plant,
                                                std::string_view what);
/// NAME=VALUE items, values finite.
[[nodiscard]] ParameterMap parse_parameters(const std::vector<std::string>& items,
                                            std::string_view what);

/// Calls `f`; an InputError it throws is re-thrown prefixed with "what: ".
template <class F>
auto with_context(std::string_view what, F&& f) -> decltype(f());

// ---- Flag groups ----------------------------------------------------------

/// The plant: --plant NAME (a registry plant), or equations: repeatable
/// --map 'x = EXPR' (X[i+1]) or --flow 'x = EXPR' (dX/dt, sampled every --dt
/// with --substeps RK4 substeps), see expression_plant.hpp. --plant, --map and
/// --flow exclude one another. Repeatable --param NAME=VALUE overrides a
/// registry plant's parameter, or gives an equations parameter.
///
/// --dt and --substeps are the sampling parameters of a flow, dt and
/// substeps: the same as --param dt=... / --param substeps=..., accepted with
/// --flow and with a continuous-time --plant (e.g. lorenz63), refused with a
/// map and when --param gives the same parameter. --flow needs a dt.
struct PlantFlags {
  std::string name = "henon";
  std::vector<std::string> params;
  std::vector<std::string> map;
  std::vector<std::string> flow;
  double dt = 0.0;
  int substeps = 1;
  CLI::Option* name_option = nullptr;
  CLI::Option* param_option = nullptr;
  CLI::Option* map_option = nullptr;
  CLI::Option* flow_option = nullptr;
  CLI::Option* dt_option = nullptr;
  CLI::Option* substeps_option = nullptr;

  /// `box_flags`: the command has --box-lower/--box-upper (the help of
  /// --map/--flow points at them for the default region [-1, 1]^n).
  void add(CLI::App& cmd, bool box_flags = true);
  /// Whether --map or --flow was given.
  [[nodiscard]] bool equations() const;
  /// What the flags name: a registry name with overrides, or equations with
  /// their parameters (--dt and --substeps included). Throws InputError
  /// naming the flags (e.g. --map with --plant, --flow without --dt).
  [[nodiscard]] PlantSpec spec() const;
  /// The plant named by the flags: make_plant(spec()), errors naming the flag.
  [[nodiscard]] std::unique_ptr<Plant> make() const;
  /// The plant a loaded model was trained on (its training info records a
  /// registry name and parameters, or equations), with --param, --dt and
  /// --substeps applied on top; --plant with another name starts from that
  /// plant's defaults, and --map/--flow replace the recorded plant. Without
  /// any of them, a model that records no plant is refused (InputError naming
  /// `where`, the model file): ngrc never guesses the plant. `where` names
  /// the file in errors about its recorded plant.
  [[nodiscard]] std::unique_ptr<Plant> make_for(const Model& model, std::string_view where) const;
};

/// --observe, --outputs, --taps, --skip, --orders (a list, or "none" for no
/// monomials), --no-constant, repeatable --feature EXPR (user terms) and
/// --increment.
struct FeatureFlags {
  std::string observe;
  std::string outputs;
  /// taps, skip, orders, terms and increment as given (the rest comes from
  /// the plant).
  FeatureSpec given;
  bool no_constant = false;
  std::vector<CLI::Option*> options;

  void add(CLI::App& cmd);
  /// default_feature_spec(plant) with the flags applied; throws InputError.
  [[nodiscard]] FeatureSpec resolve(const Plant& plant) const;
  /// `spec` with the flags other than --observe and --outputs applied (taps,
  /// skip, orders, constant, terms, increment), checked; throws InputError.
  /// For data columns (train --data), where `spec` comes from ColumnMapping.
  [[nodiscard]] FeatureSpec apply(FeatureSpec spec) const;
};

/// The most worker threads a command may ask for (--threads): far more than
/// any machine this runs on, and few enough that TBB can make them.
inline constexpr int kMaxThreads = 1024;

/// --points, --test-points, --seed, the training-noise flag, --sigma-u,
/// --on-escape, --box-lower, --box-upper, --nrmse-warn, --threads, --alpha. `noise_flag` is
/// "--noise" in `train` and "--train-noise" in `control` (where --noise is the process noise during
/// control).
struct TrainFlags {
  /// The options the flags fill (features are set by resolve()).
  TrainOptions given;
  std::vector<double> noise;  ///< one sigma, or one per state component
  std::string noise_flag = "--noise";
  CLI::Option* seed_option = nullptr;
  CLI::Option* test_points_option = nullptr;
  /// --threads of a large fit (set_fit_threads; 0: all hardware threads).
  int threads = 0;
  /// The flags that only make sense when training (not --seed).
  std::vector<CLI::Option*> options;

  /// `seed_help` describes --seed (its meaning differs between subcommands).
  void add(CLI::App& cmd, std::string noise_flag_name, const std::string& seed_help);
  [[nodiscard]] std::uint64_t seed() const { return given.seed; }
  [[nodiscard]] TrainOptions resolve(const Plant& plant, FeatureSpec features) const;
  /// Gives --threads to the fits of this process (set_fit_threads).
  void apply_threads() const;
};

/// --u-min, --u-max, --u-rate: actuator limits (actuator_limits.hpp), each one
/// value for every control or one value per control (finite numbers; the rate
/// > 0). Not given: unbounded.
struct ActuatorFlags {
  std::vector<double> u_min;
  std::vector<double> u_max;
  std::vector<double> u_rate;
  std::vector<CLI::Option*> options;

  void add(CLI::App& cmd);
  /// The limits, validated for `control_dim` controls; errors name the flag
  /// and the value (e.g. "--u-max = -1 is below --u-min = 0").
  [[nodiscard]] ActuatorLimits resolve(int control_dim) const;
};

/// Trains; prints a one-line report on `log` (with the one-step NRMSEs), and
/// the quality warning of train.hpp on a line of its own. Throws InputError
/// (with the report) when training fails, e.g. a rank-deficient design matrix
/// (naming the collinear features when that is the cause).
[[nodiscard]] TrainResult train_or_throw(const Plant& plant, const TrainOptions& options,
                                         std::ostream& log);

/// "name (a=1.4, b=0.3, g=1)".
[[nodiscard]] std::string describe_plant(const Plant& plant);

// ---- Implementation of the template ---------------------------------------

template <class F>
auto with_context(std::string_view what, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const InputError& e) {
    throw InputError(std::string(what) + ": " + e.what());
  }
}

}  // namespace ngrc::cli
