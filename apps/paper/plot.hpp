// The figures as gnuplot scripts beside the CSV data (figure_data.hpp).
//
// Each script is a template kept in the repository, one per experiment kind
// (apps/paper/plots/<kind>.gp inside plots/frame.gp), embedded at build time.
// Its placeholders @NAME@ are filled only with values from the experiment's
// configuration (the RMSE window, M_test, the band of the failure rate) and
// from the result structs the run already holds (the series: the sigma_d
// levels or the gains, the counts of failed runs, the axis ranges); nothing is
// read back from the CSV. The script selects the rows of a series by the CSV
// text of its key cell, which is format_double of the same value, so the two
// always agree.
//
// A written DIR/<name>.gp reads DIR/<name>.csv by its plain file name and
// renders <name>.png and <name>.svg, so the folder stays relocatable:
// `cd DIR && gnuplot <name>.gp`. write_figure runs it when gnuplot is found.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <string_view>

#include "ngrc/experiments/experiments.hpp"

namespace ngrc {

/// What write_figure did: `rendered` is true when both PNG and SVG were made;
/// otherwise `warning` says why not (no gnuplot on PATH, gnuplot failed).
struct PlotOutcome {
  bool rendered = false;
  /// If not rendered, the reason; if rendered, whatever gnuplot printed
  /// (usually empty).
  std::string warning;
};

struct PlotOptions {
  /// Render PNG/SVG when gnuplot is found; false writes only the script (and
  /// no warning).
  bool render = true;
  /// The gnuplot executable: a bare name is looked up on PATH, a name with a
  /// '/' is used as is.
  std::string gnuplot = "gnuplot";
};

/// The gnuplot script of one experiment's figure, for the CSV `name`.csv.
/// Throws InputError for a result with nothing to plot.
[[nodiscard]] std::string figure_script(std::string_view name, const ExperimentConfig& config,
                                        const AttractorResult& result);
[[nodiscard]] std::string figure_script(std::string_view name, const ExperimentConfig& config,
                                        const PredictionSweepResult& result);
[[nodiscard]] std::string figure_script(std::string_view name, const ExperimentConfig& config,
                                        const ControlTaskResult& result);
[[nodiscard]] std::string figure_script(std::string_view name, const ExperimentConfig& config,
                                        const NoiseSweepResult& result);
[[nodiscard]] std::string figure_script(std::string_view name, const ExperimentConfig& config,
                                        const ForecastExperimentResult& result);

/// Writes DIR/<name>.gp and, if options.render and gnuplot is found, renders
/// DIR/<name>.png and DIR/<name>.svg. Never throws for a missing gnuplot or a
/// failed render (the outcome's warning says so).
PlotOutcome write_figure(const std::filesystem::path& dir, std::string_view name,
                         std::string_view script, const PlotOptions& options = {});

/// Replaces every @KEY@ of `text` (KEY: capitals, digits and '_') by
/// values[KEY]. Throws std::logic_error naming `source` for a placeholder
/// without a value and for a value that no placeholder uses.
[[nodiscard]] std::string fill_template(std::string_view text,
                                        const std::map<std::string, std::string>& values,
                                        std::string_view source);

/// A gnuplot double-quoted string literal showing `text` as is (quotes,
/// backslashes and the enhanced-text characters ^ _ @ & ~ { } escaped, line
/// breaks as spaces).
[[nodiscard]] std::string gnuplot_string(std::string_view text);

/// True if `program` (a bare name looked up on PATH, or a path) is executable.
[[nodiscard]] bool gnuplot_available(const std::string& program = "gnuplot");

}  // namespace ngrc
