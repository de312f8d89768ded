// Reproducing the paper: run the paper's experiments (paper.hpp: the
// embedded figures/*.toml), write one tidy CSV per experiment
// (figure_data.hpp) plus its gnuplot script and PNG/SVG (plot.hpp), and a
// side-by-side report of every claim (report.hpp).
//
// Output folder DIR:
//   <fig>.csv, <fig>.gp, <fig>.png, <fig>.svg   per figure (schemas in plot.hpp)
//   <fig>_<reading>.csv                         alternative readings (same schema)
//   report.md     claims table (paper, measured +- s.e., ratio) and interpretations
//   report.json   {"claims": [{"id", "paper", "measured", "stderr"}]}
//   run.json      version, git hash, resolved configurations, seed, threads,
//                 wall time per experiment (compute and plotting), command line
//
// Re-run policy (output_folder.hpp): everything is written into a fresh
// temporary sibling made with mkdtemp (DIR.tmp-XXXXXX, with the marker file
// .ngrc-output); only when all of it is written does it replace DIR. DIR is
// replaced only if it is empty or carries the marker (a folder this tool
// wrote); anything else is refused. An interrupted or failed run removes its
// temporary folder and leaves DIR exactly as it was.
//
// An experiment that produces nothing (a model that cannot be trained, no
// result at any grid point) is a failure: reproduce throws ExperimentFailed
// naming the experiment and the cause, and writes nothing.
//
// CSVs, report.json and report.md depend only on the configurations and the
// seed, not on the thread count; run.json records timings and threads.
//
// Scheduling: prediction sweeps that draw the same data (the base Fig. 3 and
// its clean_test and coarse_alpha readings) run jointly on one draw
// (run_prediction_sweeps); every other experiment is a job of its own. With
// threads = 1 the jobs run in plan order; otherwise they run as concurrent
// tasks in one arena of that many threads, which their Monte-Carlo runs share
// (monte_carlo.hpp). Each job writes only its own files; the results are
// gathered in plan order afterwards, then the figures are written (also
// concurrently), then the reports. Of several failing experiments, the first
// in plan order is reported.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ngrc/experiments/experiments.hpp"
#include "ngrc/experiments/monte_carlo.hpp"
#include "paper/paper.hpp"

namespace ngrc {

/// An experiment of the reproduction produced nothing to report; the message
/// names it and the cause ("experiment 'fig4' failed: ..."). Callers exit
/// non-zero.
class ExperimentFailed : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One number of the paper next to ours.
struct Claim {
  std::string id;      ///< e.g. "fig7.min_rmse.1e-03" (report.hpp lists the ids)
  double paper = 0.0;  ///< NaN when the paper has no value for it
  double measured = 0.0;
  std::optional<double> std_error;  ///< s.e. of `measured` where it is a mean
};

struct ReproduceOptions {
  std::filesystem::path out = "results";  ///< DIR
  /// The experiments to run. Empty: the paper's configurations (paper_config)
  /// for `only` (or for all of paper_figures()), with their alternative
  /// readings.
  std::vector<ExperimentConfig> experiments;
  std::vector<std::string> only;      ///< figure names; empty: all
  std::optional<int> trials;          ///< overrides trials of every sweep
  std::optional<std::uint64_t> seed;  ///< overrides every config's seed
  int threads = 0;                    ///< 0: all hardware threads
  bool alternatives = true;           ///< also run the alternative readings (defaults only)
  bool render = true;                 ///< render PNG/SVG when gnuplot is available
  const std::atomic<bool>* cancel = nullptr;
  /// Progress per experiment: (label, trials done, trials total). Readings
  /// computed jointly (run_prediction_sweeps) report under the first one's
  /// name; with threads != 1 experiments run concurrently and their calls
  /// interleave (one at a time, under a mutex).
  std::function<void(std::string_view, std::size_t, std::size_t)> progress;
  std::string command_line;  ///< recorded in run.json as the command to reproduce
  /// Throws InputError for unknown figure names or bad overrides.
  void validate() const;
};

struct ExperimentTiming {
  std::string name;              ///< figure or figure_reading
  double compute_seconds = 0.0;  ///< the experiment itself (a joint group's time split equally)
  double plot_seconds = 0.0;     ///< writing the script and rendering
};

struct ReproduceResult {
  RunOutcome outcome = RunOutcome::completed;
  std::filesystem::path out;  ///< where the results are (unset if cancelled)
  std::vector<Claim> claims;
  std::vector<ExperimentTiming> timings;
  double compute_seconds = 0.0;  ///< wall time of everything but plotting
  double plot_seconds = 0.0;     ///< wall time of gnuplot scripts and rendering
  double total_seconds = 0.0;
  std::vector<std::string> warnings;  ///< e.g. gnuplot missing
};

/// Runs the experiments and writes DIR (see above). Throws InputError for bad
/// options or an output folder that cannot be written or must not be
/// replaced, ExperimentFailed for an experiment that produced nothing; a
/// cancelled run returns outcome cancelled and leaves no output behind.
[[nodiscard]] ReproduceResult reproduce(const ReproduceOptions& options);

/// "1e-05" style text of a noise level, as used in claim ids.
[[nodiscard]] std::string sigma_label(double sigma);

}  // namespace ngrc
