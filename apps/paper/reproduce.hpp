// Reproducing the paper: run experiments (experiments.hpp), write one tidy
// CSV per figure plus its gnuplot script and PNG/SVG (plot.hpp), and a
// side-by-side report of every claim.
//
// Output folder DIR:
//   <fig>.csv, <fig>.gp, <fig>.png, <fig>.svg   per figure (schemas in plot.hpp)
//   <fig>_<reading>.csv                         alternative readings (same schema)
//   report.md     claims table (paper, measured +- s.e., ratio) and interpretations
//   report.json   {"claims": [{"id", "paper", "measured", "stderr"}]}
//   run.json      version, git hash, resolved configurations, seed, threads,
//                 wall time per experiment (compute and plotting), command line
//
// Re-run policy: everything is written into a fresh temporary sibling folder
// (DIR.tmp-<random>); only when all of it is written is the old DIR (if any)
// renamed to DIR.old-<random>, the new folder renamed to DIR, and the old one
// deleted. An interrupted or failed run removes its temporary folder and
// leaves DIR exactly as it was. (A crash between the two renames leaves the
// complete old results in DIR.old-<random>.)
//
// CSVs, report.json and report.md depend only on the configurations and the
// seed, not on the thread count; run.json records timings and threads.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ngrc/experiments/experiments.hpp"
#include "ngrc/experiments/monte_carlo.hpp"

namespace ngrc {

/// One number of the paper next to ours.
struct Claim {
  std::string id;      ///< e.g. "fig7.min_rmse.1e-03"
  double paper = 0.0;  ///< NaN when the paper has no value for it
  double measured = 0.0;
  std::optional<double> std_error;  ///< s.e. of `measured` where it is a mean
};

struct ReproduceOptions {
  std::filesystem::path out = "results";  ///< DIR
  /// The experiments to run. Empty: the paper's defaults for `only` (or for
  /// all of fig2 ... fig8).
  std::vector<ExperimentConfig> experiments;
  std::vector<std::string> only;      ///< figure names; empty: all
  std::optional<int> trials;          ///< overrides trials of fig3, fig7, fig8
  std::optional<std::uint64_t> seed;  ///< overrides every config's seed
  int threads = 0;                    ///< 0: all hardware threads
  bool alternatives = true;           ///< also run the alternative readings (defaults only)
  bool render = true;                 ///< render PNG/SVG when gnuplot is available
  const std::atomic<bool>* cancel = nullptr;
  /// Progress per experiment: (label, trials done, trials total).
  std::function<void(std::string_view, std::size_t, std::size_t)> progress;
  std::string command_line;  ///< recorded in run.json as the command to reproduce
  /// Throws InputError for unknown figure names or bad overrides.
  void validate() const;
};

struct ExperimentTiming {
  std::string name;              ///< figure or figure_reading
  double compute_seconds = 0.0;  ///< the experiment itself
  double plot_seconds = 0.0;     ///< writing the script and rendering
};

struct ReproduceResult {
  RunOutcome outcome = RunOutcome::completed;
  std::filesystem::path out;  ///< where the results are (unset if cancelled)
  std::vector<Claim> claims;
  std::vector<ExperimentTiming> timings;
  double compute_seconds = 0.0;  ///< experiments, CSVs and reports (no plotting)
  double plot_seconds = 0.0;     ///< gnuplot scripts and rendering
  double total_seconds = 0.0;
  std::vector<std::string> warnings;  ///< e.g. gnuplot missing
};

/// Runs the experiments and writes DIR (see above). Throws InputError for bad
/// options or an output folder that cannot be written; a cancelled run
/// returns outcome cancelled and leaves no output behind.
[[nodiscard]] ReproduceResult reproduce(const ReproduceOptions& options);

/// The paper's value for a claim id (NaN if the paper has none).
[[nodiscard]] double paper_value(std::string_view claim_id);

/// "1e-05" style text of a noise level, as used in claim ids.
[[nodiscard]] std::string sigma_label(double sigma);

}  // namespace ngrc
