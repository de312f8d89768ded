// Experiment configurations as TOML files, JSON and `key=value` overrides,
// all driven by the configs' single field list (visit_fields in
// experiments.hpp), so the three never drift.
//
// A file names its figure and overrides any of the paper's defaults:
//
//     figure = "fig7"
//     trials = 100
//     sigmas = [1e-5, 1e-4, 1e-3, 1e-2, 1e-1]
//     [plant.parameters]
//     a = 1.4
//
// Unknown keys, values of the wrong type and values out of range are
// InputErrors of the form "FILE:LINE: key 'k_step': must be >= 1e-06, got 0".
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "ngrc/experiments/experiments.hpp"

namespace ngrc {

/// Parses a configuration document; `source` (a file name) prefixes errors.
[[nodiscard]] ExperimentConfig parse_experiment_config(std::string_view toml_text,
                                                       std::string_view source);

/// Reads and parses a configuration file.
[[nodiscard]] ExperimentConfig load_experiment_config(const std::filesystem::path& path);

/// Applies one override "key=value", with the value in TOML syntax and
/// dotted keys for nested tables, e.g. "trials=10", "plant.parameters.a=1.2",
/// "sigmas=[1e-3]", "noise=\"measurement\"" (a bare word is taken as a
/// string). `source` names it in errors (e.g. "--set").
void apply_override(ExperimentConfig& config, std::string_view assignment, std::string_view source);

/// The fully resolved configuration as JSON (every field, defaults included).
[[nodiscard]] nlohmann::json config_to_json(const ExperimentConfig& config);

/// The configuration as a TOML document that parse_experiment_config reads
/// back to the same configuration.
[[nodiscard]] std::string config_to_toml(const ExperimentConfig& config);

/// Checks the cross-field constraints of a config (e.g. m_train_min <=
/// m_train_max); throws InputError prefixed with `source`.
void validate_config(const ExperimentConfig& config, std::string_view source);

}  // namespace ngrc
