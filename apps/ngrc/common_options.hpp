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

/// --plant NAME and repeatable --param NAME=VALUE.
struct PlantFlags {
  std::string name = "henon";
  std::vector<std::string> params;
  CLI::Option* name_option = nullptr;
  CLI::Option* param_option = nullptr;

  void add(CLI::App& cmd);
  /// The plant named by the flags.
  [[nodiscard]] std::unique_ptr<Plant> make() const;
  /// The plant a loaded model was trained on (name and parameters from its
  /// training info), with --plant and --param applied on top; --plant with
  /// another name starts from that plant's defaults. Without --plant, a model
  /// that records no plant is refused (InputError naming `where`, the model
  /// file): ngrc never guesses the plant. `where` names the file in errors
  /// about its recorded plant.
  [[nodiscard]] std::unique_ptr<Plant> make_for(const Model& model, std::string_view where) const;
};

/// --observe, --outputs, --taps, --skip, --orders, --no-constant.
struct FeatureFlags {
  std::string observe;
  std::string outputs;
  /// taps, skip, orders and constant as given (the rest comes from the plant).
  FeatureSpec given;
  bool no_constant = false;
  std::vector<CLI::Option*> options;

  void add(CLI::App& cmd);
  /// default_feature_spec(plant) with the flags applied; throws InputError.
  [[nodiscard]] FeatureSpec resolve(const Plant& plant) const;
};

/// --points, --test-points, --seed, the training-noise flag, --sigma-u,
/// --alpha. `noise_flag` is "--noise" in `train` and "--train-noise" in
/// `control` (where --noise is the process noise during control).
struct TrainFlags {
  /// The options the flags fill (features are set by resolve()).
  TrainOptions given;
  std::vector<double> noise;  ///< one sigma, or one per state component
  std::string noise_flag = "--noise";
  CLI::Option* seed_option = nullptr;
  CLI::Option* test_points_option = nullptr;
  /// The flags that only make sense when training (not --seed).
  std::vector<CLI::Option*> options;

  /// `seed_help` describes --seed (its meaning differs between subcommands).
  void add(CLI::App& cmd, std::string noise_flag_name, const std::string& seed_help);
  [[nodiscard]] std::uint64_t seed() const { return given.seed; }
  [[nodiscard]] TrainOptions resolve(const Plant& plant, FeatureSpec features) const;
};

/// Trains; prints a one-line report on `log`. Throws InputError (with the
/// report) when training fails, e.g. a rank-deficient design matrix.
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
