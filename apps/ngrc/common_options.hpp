// Flag groups and value parsers shared by the subcommands.
//
// Every flag is read by CLI11 as text and converted here, so that a bad value
// always gives one message that names the flag and the text, e.g.
//   --steps: 'ten' is not an integer
//   --noise: 'nan' is not a finite number
// (CLI11's own number parsing accepts "nan" and "inf"; ngrc never does). All
// of these throw ngrc::InputError, which cli.cpp turns into
// "ngrc: error: <message>" and exit code 1.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"

namespace ngrc::cli {

// ---- Value parsers (each throws InputError naming `what`) -----------------

/// A whole-string integer >= `min`.
[[nodiscard]] int parse_int(std::string_view text, std::string_view what, int min);
/// A whole-string unsigned 64-bit integer (a seed).
[[nodiscard]] std::uint64_t parse_seed(std::string_view text, std::string_view what);
/// A finite double >= 0.
[[nodiscard]] double parse_nonnegative(std::string_view text, std::string_view what);
/// Standard deviations per state component: one value (applied to every
/// component) or a comma-separated list with one value per component, each
/// finite and >= 0. All zeros give an empty list (no noise).
[[nodiscard]] std::vector<double> parse_sigmas(std::string_view text, const Plant& plant,
                                               std::string_view what);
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
  /// another name starts from that plant's defaults. `where` names the model
  /// file in errors about its recorded plant.
  [[nodiscard]] std::unique_ptr<Plant> make_for(const Model& model, std::string_view where) const;
};

/// --observe, --outputs, --taps, --skip, --orders, --no-constant.
struct FeatureFlags {
  std::string observe;
  std::string outputs;
  std::string taps = "1";
  std::string skip = "1";
  std::string orders = "2";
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
  std::string points = "10";
  std::string test_points;
  std::string seed = "1";
  std::string noise;
  std::string sigma_u = "0.1";
  std::string alpha = "0";
  std::string noise_flag = "--noise";
  CLI::Option* seed_option = nullptr;
  /// The flags that only make sense when training (not --seed).
  std::vector<CLI::Option*> options;

  /// `seed_help` describes --seed (its meaning differs between subcommands).
  void add(CLI::App& cmd, std::string noise_flag_name, const std::string& seed_help);
  [[nodiscard]] std::uint64_t resolve_seed() const;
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
