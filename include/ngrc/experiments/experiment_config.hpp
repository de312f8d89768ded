// Experiment configurations as TOML files, JSON and `key=value` overrides,
// all driven by the configs' single field list (visit_fields in
// experiments.hpp), so the three never drift.
//
// A file names its kind and the experiment, and sets any of the kind's
// settings (omitted ones keep the config struct's defaults):
//
//     kind = "noise_sweep"  # attractor | prediction_sweep | control_task | noise_sweep | forecast
//     name = "fig7"            # names the output files
//     seed_stream = 7          # e in derive_seed(seed, {e, point, trial})
//     target = "fixed:2"
//     start = "fixed:1"
//     sigmas = [1e-5, 1e-4, 1e-3, 1e-2, 1e-1]
//     [plant]
//     name = "henon"
//     [plant.parameters]       # overrides of the plant's own defaults only
//     a = 1.4
//     [metrics]
//     rmse_begin = 50
//
// Unknown keys, values of the wrong type or out of range, an unknown plant
// parameter, and a target or start that does not parse are InputErrors of
// the form "FILE:LINE: key 'k_step': must be >= 1e-06, got 0".
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "ngrc/experiments/experiments.hpp"

namespace ngrc {

/// Parses and validates a configuration document; `source` (a file name)
/// prefixes errors.
[[nodiscard]] ExperimentConfig parse_experiment_config(std::string_view toml_text,
                                                       std::string_view source);

/// Reads, parses and validates a configuration file.
[[nodiscard]] ExperimentConfig load_experiment_config(const std::filesystem::path& path);

/// Applies one override "key=value", itself one line of TOML, with dotted
/// keys for nested tables, e.g. "trials=10", "plant.parameters.a=1.2",
/// "sigmas=[1e-3]", "noise=\"measurement\"" (a value that is not TOML is
/// taken as a string: "noise=measurement", "start=-1,0"). The key is checked
/// as TOML parsed it: exactly one key path, not `kind` or `name` (however
/// quoted); a newline or invalid UTF-8 is refused. The result is validated;
/// on error `config` is unchanged. `source` names it in errors ("--set").
void apply_override(ExperimentConfig& config, std::string_view assignment, std::string_view source);

/// The fully resolved configuration as JSON (kind and every field, defaults
/// included).
[[nodiscard]] nlohmann::json config_to_json(const ExperimentConfig& config);

/// The configuration as a TOML document that parse_experiment_config reads
/// back to the same configuration.
[[nodiscard]] std::string config_to_toml(const ExperimentConfig& config);

/// Validates a config (every key, caps and cross-field constraints, target
/// and start parsed); throws InputError "SOURCE: key 'k': ...".
void validate_config(const ExperimentConfig& config, std::string_view source);

}  // namespace ngrc
