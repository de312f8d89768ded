// The paper's configuration and its values, as data.
//
// The figures of Kent, Barbosa & Gauthier (Chaos 2024) are the experiment
// files apps/paper/figures/figN.toml, and the numbers the paper states are
// apps/paper/paper_values.toml (claim id -> value, each with the section or
// caption it comes from). Both are embedded into the binary at build time, so
// reproducing the paper needs nothing from the source tree.
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "ngrc/experiments/experiments.hpp"

namespace ngrc {

/// The paper's figures, in order: the stems of the embedded figures/*.toml
/// (fig2 ... fig8).
[[nodiscard]] const std::vector<std::string>& paper_figures();

/// The embedded configuration of `figure`, parsed; errors name the file
/// ("apps/paper/figures/fig4.toml:LINE"). Throws InputError for a name that is
/// not in paper_figures(): "unknown figure 'fig9' (expected fig2, ..., fig8)".
[[nodiscard]] ExperimentConfig paper_config(std::string_view figure);

/// The TOML text of the embedded configuration of `figure` (InputError as
/// paper_config).
[[nodiscard]] std::string_view paper_config_text(std::string_view figure);

/// Every value of paper_values.toml by claim id.
[[nodiscard]] const std::map<std::string, double, std::less<>>& paper_values();

/// The paper's value for a claim id (NaN if the paper has none).
[[nodiscard]] double paper_value(std::string_view claim_id);

/// Parses a paper-values document (the format of paper_values.toml: a table
/// [values] of "claim id" = number). Throws InputError naming `source`, the
/// line and the key for anything else.
[[nodiscard]] std::map<std::string, double, std::less<>> parse_paper_values(
    std::string_view toml_text, std::string_view source);

}  // namespace ngrc
