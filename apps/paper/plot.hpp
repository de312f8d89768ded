// Figures of the paper as gnuplot scripts beside the CSV data the experiments
// write (Kent, Barbosa & Gauthier, Chaos 2024, Figs. 2-8).
//
// For a figure name such as "fig3", write_figure reads DIR/fig3.csv to find
// the series it holds (the noise levels sigma_d, the gains K), writes
// DIR/fig3.gp, a self-contained gnuplot script that refers to the CSV by its
// plain file name, and, when a gnuplot executable is on PATH, runs it with DIR
// as the working directory to render DIR/fig3.png and DIR/fig3.svg. The folder
// stays relocatable: `cd DIR && gnuplot fig3.gp` regenerates both images.
//
// CSV schemas (header row, comma-separated):
//   fig2:       set,index,x,y
//   fig3:       sigma_d,m_train,trials,rmse_mean,rmse_se,alpha_mean,alpha_se
//   fig4-fig6:  gain,iteration,x,y,u,x_des,relative_error
//   fig7, fig8: sigma_d,gain,trials,failures,rmse_mean,rmse_se
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace ngrc {

/// What write_figure did: `rendered` is true when both PNG and SVG were made;
/// otherwise `warning` says why not (no gnuplot on PATH, gnuplot failed).
struct PlotOutcome {
  bool rendered = false;  ///< PNG and SVG were written.
  /// If not rendered, the reason; if rendered, whatever gnuplot printed
  /// (usually empty).
  std::string warning;
};

/// Options for write_figure beyond the directory and figure name.
struct PlotOptions {
  /// Render PNG/SVG when gnuplot is found; false writes only the script (and
  /// no warning).
  bool render = true;
  /// The gnuplot executable: a bare name is looked up on PATH, a name with a
  /// '/' is used as is.
  std::string gnuplot = "gnuplot";
  /// Last iteration shown in the time-series figures fig4-fig6 (the paper
  /// shows the early transient).
  int max_iteration = 50;
};

/// The figure names write_figure accepts: fig2 ... fig8.
[[nodiscard]] const std::vector<std::string>& figure_names();

/// Writes DIR/<figure>.gp, a gnuplot script reading DIR/<figure>.csv, and, if
/// gnuplot is on PATH, renders DIR/<figure>.png and DIR/<figure>.svg. `figure`
/// is one of fig2..fig8. Never throws for a missing gnuplot or a failed render
/// (warning says so); throws ngrc::InputError for an unknown figure name, and
/// for a CSV that is missing or does not match the figure's schema.
PlotOutcome write_figure(const std::filesystem::path& dir, std::string_view figure);

/// As above, with options.
PlotOutcome write_figure(const std::filesystem::path& dir, std::string_view figure,
                         const PlotOptions& options);

/// The gnuplot script for `figure` given the text of its CSV (no files are
/// touched). Throws InputError as write_figure does.
[[nodiscard]] std::string figure_script(std::string_view figure, std::string_view csv_text,
                                        const PlotOptions& options = {});

/// True if a gnuplot executable is found on PATH.
[[nodiscard]] bool gnuplot_available();

/// True if `program` (a bare name looked up on PATH, or a path) is executable.
[[nodiscard]] bool gnuplot_available(const std::string& program);

}  // namespace ngrc
