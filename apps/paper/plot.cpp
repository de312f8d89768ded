// gnuplot scripts for the figures, from embedded templates filled from the
// results and configurations (see plot.hpp), and rendering them.
#include "paper/plot.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <set>
#include <stdexcept>
#include <vector>

#include "ngrc/core/closed_loop_io.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "paper/embedded.hpp"
#include "paper/figure_data.hpp"

namespace ngrc {
namespace {

namespace fs = std::filesystem;

// -------------------------------------------------------- templates -----

std::string_view embedded_template(std::string_view kind) {
  const std::string path = fmt::format("plots/{}.gp", kind);
  for (const auto& f : embedded_files()) {
    if (f.path == path) return f.text;
  }
  throw std::logic_error(fmt::format("apps/paper/{} was not embedded", path));
}

// A string literal of gnuplot markup we wrote ourselves (enhanced text such
// as "σ_d = 10^{-5}", no quotes or backslashes).
std::string markup(std::string_view text) {
  return fmt::format("\"{}\"", text);
}

// A gnuplot number: the exact round-trip text (the CSV's text of the value).
std::string num(double v) {
  return format_double(v);
}

// Gnuplot array initialisers: "a", "b" / 1, 2.
std::string string_list(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

// "10^{-5}" for an exact power of ten, else the round-trip text.
std::string power_of_ten_label(double v) {
  if (v > 0.0) {
    const double e = std::round(std::log10(v));
    const double p = std::pow(10.0, e);
    if (std::abs(v - p) <= 1e-9 * p) {
      return e == 0.0 ? "1" : fmt::format("10^{{{}}}", static_cast<int>(e));
    }
  }
  return num(v);
}

// The lower end of a log axis that shows every error bar's lower end (as
// drawn: clamped to a tenth of the mean), every reference level, with a
// margin so that a dashed level never sits on the border.
double log_axis_floor(const std::vector<Summary>& values, const std::vector<double>& levels) {
  double lo = std::numeric_limits<double>::infinity();
  for (const auto& s : values) {
    if (!std::isfinite(s.mean) || s.mean <= 0.0) continue;
    const double se = std::isfinite(s.std_error) ? s.std_error : 0.0;
    lo = std::min(lo, s.mean - se > 0.0 ? s.mean - se : s.mean / 10.0);
  }
  for (double level : levels) {
    if (level > 0.0) lo = std::min(lo, level);
  }
  return std::isfinite(lo) ? lo / 2.5 : 1e-6;
}

std::string script(std::string_view kind, std::string_view name, std::string_view description,
                   int width, int height, std::map<std::string, std::string> body_values) {
  const std::string body = fill_template(embedded_template(kind), body_values,
                                         fmt::format("apps/paper/plots/{}.gp", kind));
  return fill_template(embedded_template("frame"),
                       {{"NAME", std::string(name)},
                        {"DESCRIPTION", std::string(description)},
                        {"VERSION", std::string(version())},
                        {"TEMPLATE", std::string(kind)},
                        {"WIDTH", std::to_string(width)},
                        {"HEIGHT", std::to_string(height)},
                        {"BODY", body}},
                       "apps/paper/plots/frame.gp");
}

std::string plant_label(const PlantConfig& plant) {
  return std::string(plant.make()->name());
}

void require(bool ok, std::string_view name, std::string_view what) {
  if (!ok) throw InputError(fmt::format("{}: nothing to plot ({})", name, what));
}

// ----------------------------------------------------------- rendering ----

// The executable for `program`: itself if it contains '/', else the first
// executable regular file of that name on PATH; empty if none.
std::string find_executable(const std::string& program) {
  auto executable = [](const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
  };
  if (program.empty()) return {};
  if (program.find('/') != std::string::npos) return executable(program) ? program : "";
  const char* path_env = std::getenv("PATH");
  const std::string path = path_env ? path_env : "/usr/local/bin:/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= path.size()) {
    std::size_t end = path.find(':', start);
    if (end == std::string::npos) end = path.size();
    const std::string dir = path.substr(start, end - start);
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / program;
    if (executable(candidate)) return candidate.string();
    start = end + 1;
  }
  return {};
}

struct ProcessResult {
  bool started = false;
  int exit_code = -1;  // -1 if killed by a signal
  std::string output;  // stdout and stderr together
  std::string error;   // why it could not be started
};

// Runs argv[0] (a path) with `cwd` as working directory, stdin from
// /dev/null, and captures its stdout and stderr. No shell is involved.
ProcessResult run_process(const std::vector<std::string>& argv, const fs::path& cwd) {
  ProcessResult result;
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const std::string dir = cwd.string();

  int pipe_fd[2];
  if (::pipe2(pipe_fd, O_CLOEXEC) != 0) {
    result.error = std::string("pipe: ") + std::strerror(errno);
    return result;
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    result.error = std::string("fork: ") + std::strerror(errno);
    ::close(pipe_fd[0]);
    ::close(pipe_fd[1]);
    return result;
  }
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    ::dup2(pipe_fd[1], STDOUT_FILENO);
    ::dup2(pipe_fd[1], STDERR_FILENO);
    if (::chdir(dir.c_str()) != 0) {
      static const char msg[] = "cannot change to the figure's directory\n";
      [[maybe_unused]] auto n = ::write(STDERR_FILENO, msg, sizeof(msg) - 1);
      ::_exit(126);
    }
    ::execv(args[0], args.data());
    static const char msg[] = "cannot execute gnuplot\n";
    [[maybe_unused]] auto n = ::write(STDERR_FILENO, msg, sizeof(msg) - 1);
    ::_exit(127);
  }
  ::close(pipe_fd[1]);
  result.started = true;
  char buf[4096];
  while (true) {
    const ssize_t n = ::read(pipe_fd[0], buf, sizeof(buf));
    if (n > 0) {
      if (result.output.size() < (1u << 16)) result.output.append(buf, static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    break;
  }
  ::close(pipe_fd[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      result.error = std::string("waitpid: ") + std::strerror(errno);
      return result;
    }
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

std::string trim(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

}  // namespace

std::string fill_template(std::string_view text, const std::map<std::string, std::string>& values,
                          std::string_view source) {
  auto key_char = [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  };
  std::string out;
  std::set<std::string> used;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t at = text.find('@', pos);
    if (at == std::string_view::npos) break;
    std::size_t end = at + 1;
    while (end < text.size() && key_char(text[end])) ++end;
    if (end == at + 1 || end >= text.size() || text[end] != '@') {
      out.append(text.substr(pos, at + 1 - pos));  // a lone '@'
      pos = at + 1;
      continue;
    }
    const std::string key(text.substr(at + 1, end - at - 1));
    const auto it = values.find(key);
    if (it == values.end()) {
      throw std::logic_error(fmt::format("{}: no value for the placeholder @{}@", source, key));
    }
    out.append(text.substr(pos, at - pos));
    out += it->second;
    used.insert(key);
    pos = end + 1;
  }
  out.append(text.substr(std::min(pos, text.size())));
  for (const auto& [key, value] : values) {
    if (used.count(key) == 0) {
      throw std::logic_error(fmt::format("{}: no placeholder @{}@ for its value", source, key));
    }
  }
  return out;
}

std::string gnuplot_string(std::string_view text) {
  std::string out = "\"";
  for (char c : text) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\\\\\"; break;
      case '\n':
      case '\r': out += ' '; break;
      case '^':
      case '_':
      case '@':
      case '&':
      case '~':
      case '{':
      case '}':
        out += "\\\\";
        out += c;
        break;
      default: out += c;
    }
  }
  return out + "\"";
}

std::string figure_script(std::string_view name, const ExperimentConfig& config,
                          const AttractorResult& r) {
  const auto& c = std::get<AttractorConfig>(config);
  require(r.ok() && r.attractor.rows() > 0 && r.attractor.cols() >= 2, name,
          "no attractor points in two dimensions");
  const auto plant = c.plant.make();
  const auto names = plant->state_names();
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  auto extend = [&](double x, double y) {
    xmin = std::min(xmin, x), xmax = std::max(xmax, x);
    ymin = std::min(ymin, y), ymax = std::max(ymax, y);
  };
  for (Eigen::Index i = 0; i < r.attractor.rows(); ++i)
    extend(r.attractor(i, 0), r.attractor(i, 1));
  for (const auto& p : r.fixed_points) extend(p.points(0, 0), p.points(0, 1));
  if (!r.period_orbits.empty()) {
    const auto& p = r.period_orbits.front().points;
    for (Eigen::Index k = 0; k < p.rows(); ++k) extend(p(k, 0), p(k, 1));
  }
  for (const auto& v : r.region) extend(v.x, v.y);
  const double mx = 0.06 * (xmax - xmin), my = 0.08 * (ymax - ymin);
  const std::string orbit = AttractorSets::orbit(c.period);
  return script(
      "attractor", name,
      fmt::format("the attractor of {} with its fixed points, the period-{} orbit and the "
                  "sampling region",
                  plant->name(), c.period),
      1000, 760,
      {{"X_LABEL", gnuplot_string(names[0])},
       {"Y_LABEL", gnuplot_string(names[1])},
       {"X_MIN", num(xmin - mx)},
       {"X_MAX", num(xmax + mx)},
       {"Y_MIN", num(ymin - my)},
       {"Y_MAX", num(ymax + my)},
       {"HAS_REGION", r.region.empty() ? "0" : "1"},
       {"REGION_SET", AttractorSets::region},
       {"REGION_TITLE", markup("trapping region")},
       {"HAS_ATTRACTOR", "1"},
       {"ATTRACTOR_SET", AttractorSets::attractor},
       {"ATTRACTOR_TITLE", markup(fmt::format("attractor ({} points)", r.attractor.rows()))},
       {"HAS_FIXED", r.fixed_points.empty() ? "0" : "1"},
       {"FIXED_SET", AttractorSets::fixed_point},
       {"FIXED_TITLE",
        markup(r.fixed_points.size() == 1
                   ? std::string("fixed point P_{U1}")
                   : fmt::format("fixed points P_{{U1}} … P_{{U{}}}", r.fixed_points.size()))},
       {"HAS_ORBIT", r.period_orbits.empty() ? "0" : "1"},
       {"ORBIT_SET", orbit},
       {"ORBIT_TITLE", markup(fmt::format("period-{} orbit P_1 … P_{}", c.period, c.period))}});
}

std::string figure_script(std::string_view name, const ExperimentConfig& config,
                          const PredictionSweepResult& r) {
  const auto& c = std::get<PredictionSweepConfig>(config);
  require(r.ok() && !r.points.empty(), name, "no grid points");
  std::vector<std::string> keys, values, rmse_titles, alpha_titles;
  std::vector<Summary> rmse, alpha;
  std::vector<double> sigmas;
  bool any_alpha = false;
  for (double s : c.sigmas) {
    bool any_rmse = false, any_level_alpha = false;
    for (const auto& p : r.points) {
      if (p.sigma != s) continue;
      rmse.push_back(p.rmse);
      alpha.push_back(p.alpha);
      any_rmse = any_rmse || (std::isfinite(p.rmse.mean) && p.rmse.mean > 0.0);
      any_level_alpha = any_level_alpha || (std::isfinite(p.alpha.mean) && p.alpha.mean > 0.0);
    }
    any_alpha = any_alpha || any_level_alpha;
    sigmas.push_back(s);
    keys.push_back(markup(num(s)));
    values.push_back(num(s));
    // A series none of whose points can be drawn says so in the legend.
    const std::string label = "σ_d = " + power_of_ten_label(s);
    rmse_titles.push_back(markup(label + (any_rmse ? "" : " (no data)")));
    alpha_titles.push_back(markup(label + (any_level_alpha ? "" : " (no data)")));
  }
  const int tic = std::max(1, (c.m_train_max - c.m_train_min) / 9);
  return script("prediction_sweep", name,
                fmt::format("one-step prediction RMSE against M_train for each noise level "
                            "sigma_d ({})",
                            plant_label(c.plant)),
                1000, any_alpha ? 1100 : 680,
                {{"SERIES", std::to_string(keys.size())},
                 {"SIGMA_KEYS", string_list(keys)},
                 {"SIGMA_VALUES", string_list(values)},
                 {"RMSE_TITLES", string_list(rmse_titles)},
                 {"ALPHA_TITLES", string_list(alpha_titles)},
                 {"ALPHA_PANEL", any_alpha ? "1" : "0"},
                 {"M_MIN", std::to_string(c.m_train_min)},
                 {"M_MAX", std::to_string(c.m_train_max)},
                 {"M_TICS", fmt::format("{},{},{}", c.m_train_min, tic, c.m_train_max)},
                 {"M_TEST", std::to_string(c.training.test_points)},
                 {"RMSE_FLOOR", num(log_axis_floor(rmse, sigmas))},
                 {"ALPHA_FLOOR", num(log_axis_floor(alpha, {}))}});
}

std::string figure_script(std::string_view name, const ExperimentConfig& config,
                          const ControlTaskResult& r) {
  const auto& c = std::get<ControlTaskConfig>(config);
  require(r.ok() && !r.runs.empty(), name, "no controlled runs");
  const auto plant = c.plant.make();
  const FeatureSpec spec = resolve_features(c.features, *plant);
  const auto names = plant->state_names();
  std::vector<std::string> keys, titles;
  int last = 0;
  for (std::size_t j = 0; j < r.runs.size(); ++j) {
    keys.push_back(markup(num(r.gains[j])));
    titles.push_back(markup("K = " + num(r.gains[j])));
    last = std::max(last, static_cast<int>(r.runs[j].states.rows()) - 1);
  }
  // Panels: every state component, then every control (CSV columns 3, 4, ...).
  const auto columns = trajectory_columns(*plant, spec, /*with_gain=*/true);
  std::vector<std::string> panel_columns, panel_labels;
  const int panels = plant->state_dim() + plant->control_dim();
  for (int k = 0; k < panels; ++k) {
    panel_columns.push_back(std::to_string(3 + k));
    panel_labels.push_back(gnuplot_string(columns[static_cast<std::size_t>(2 + k)]));
  }
  // The distinct desired values of the first output (to 1e-9 relative), sorted.
  std::vector<double> levels;
  for (const auto& run : r.runs) {
    for (Eigen::Index i = 0; i < run.desired.rows(); ++i) {
      const double v = run.desired(i, 0);
      if (!std::isfinite(v)) continue;
      const bool close = std::any_of(levels.begin(), levels.end(), [&](double u) {
        return std::abs(u - v) <= 1e-9 * std::max(1.0, std::abs(u));
      });
      if (!close) levels.push_back(v);
    }
  }
  std::sort(levels.begin(), levels.end());
  require(!levels.empty(), name, "no finite desired values");
  std::vector<std::string> level_text;
  for (double v : levels) level_text.push_back(num(v));
  const std::string& output = names[static_cast<std::size_t>(spec.outputs.front())];
  return script(
      "control_task", name,
      fmt::format("control of {} from {} to {}, states and control against the iteration "
                  "for each gain K",
                  plant->name(), c.start, c.target),
      1000, 350 + 233 * panels,
      {{"SERIES", std::to_string(keys.size())},
       {"GAIN_KEYS", string_list(keys)},
       {"GAIN_TITLES", string_list(titles)},
       {"PANELS", std::to_string(panels)},
       {"PANEL_COLUMNS", string_list(panel_columns)},
       {"PANEL_LABELS", string_list(panel_labels)},
       {"LEVELS", std::to_string(levels.size())},
       {"DESIRED_LEVELS", string_list(level_text)},
       {"LAST_ITERATION", std::to_string(last)},
       {"TASK_TITLE", gnuplot_string(fmt::format("control from {} to {}", c.start, c.target))},
       {"DESIRED_TITLE", markup(output + "_{des}")}});
}

std::string figure_script(std::string_view name, const ExperimentConfig& config,
                          const NoiseSweepResult& r) {
  const auto& c = std::get<NoiseSweepConfig>(config);
  require(r.ok() && !r.levels.empty() && !r.gains.empty(), name, "no noise levels or gains");
  const auto plant = c.plant.make();
  const FeatureSpec spec = resolve_features(c.features, *plant);
  const std::string output = plant->state_names()[static_cast<std::size_t>(spec.outputs.front())];
  std::vector<std::string> keys, values, titles;
  std::vector<Summary> all;
  std::vector<double> sigmas;
  long long failed = 0, runs = 0, failed_in_band = 0, runs_in_band = 0;
  for (const auto& level : r.levels) {
    bool any = false;
    for (const auto& s : level.rmse) {
      all.push_back(s);
      any = any || (std::isfinite(s.mean) && s.mean > 0.0);
      runs += s.trials;
    }
    failed += level.failures_total;
    failed_in_band += level.failures_in_band;
    runs_in_band += level.runs_in_band;
    sigmas.push_back(level.sigma);
    keys.push_back(markup(num(level.sigma)));
    values.push_back(num(level.sigma));
    titles.push_back(
        markup("σ_d = " + power_of_ten_label(level.sigma) + (any ? "" : " (no data)")));
  }
  const bool modelling = c.model_error > 0.0;
  const std::string dw = c.model_error == 1.0 ? "σ_d" : fmt::format("{} σ_d", num(c.model_error));
  const std::string title =
      fmt::format("Control {} → {}: noise σ_d{} (mean ± s.e.; dashed: σ_d)",
                  gnuplot_string(c.start).substr(1, gnuplot_string(c.start).size() - 2),
                  gnuplot_string(c.target).substr(1, gnuplot_string(c.target).size() - 2),
                  modelling ? ", modelling error σ_{δW} = " + dw : "");
  return script("noise_sweep", name,
                fmt::format("mean RMSE of {} - {}_des against K for each noise level sigma_d{}",
                            output, output, modelling ? " with modelling error" : ""),
                1000, 680,
                {{"SERIES", std::to_string(keys.size())},
                 {"SIGMA_KEYS", string_list(keys)},
                 {"SIGMA_VALUES", string_list(values)},
                 {"SIGMA_TITLES", string_list(titles)},
                 {"K_MIN", num(r.gains.front())},
                 {"K_MAX", num(r.gains.back())},
                 {"OUTPUT", output},
                 {"RMSE_BEGIN", std::to_string(c.metrics.rmse_begin)},
                 {"RMSE_END", std::to_string(c.metrics.rmse_end)},
                 {"KEY_TITLE", markup(modelling ? "σ_{δW} = " + dw : "noise level")},
                 {"TITLE", "\"" + title + "\""},
                 {"FAILED", std::to_string(failed)},
                 {"RUNS", std::to_string(runs)},
                 {"FAILED_IN_BAND", std::to_string(failed_in_band)},
                 {"RUNS_IN_BAND", std::to_string(runs_in_band)},
                 {"BAND", num(c.metrics.failure_band)},
                 {"RMSE_FLOOR", num(log_axis_floor(all, sigmas))}});
}

std::string figure_script(std::string_view name, const ExperimentConfig& config,
                          const ForecastExperimentResult& r) {
  const auto& c = std::get<ForecastConfig>(config);
  require(r.ok() && !r.trials.empty() && r.trials.front().truth.rows() > 0, name, "no forecast");
  const ForecastResult& first = r.trials.front();
  const auto plant = c.plant.make();
  const auto names = plant->state_names();
  std::vector<std::string> truth_columns, forecast_columns, labels;
  for (std::size_t q = 0; q < first.outputs.size(); ++q) {
    truth_columns.push_back(std::to_string(4 + 2 * q));
    forecast_columns.push_back(std::to_string(5 + 2 * q));
    labels.push_back(gnuplot_string(names[static_cast<std::size_t>(first.outputs[q])]));
  }
  const std::string score = first.nrmse
                                ? fmt::format("NRMSE {:.3g}", *first.nrmse)
                                : fmt::format("diverged at step {}", first.diverged_at.value_or(0));
  const std::string title =
      fmt::format("{}: forecast from the end of training, trial 0 ({}, {} points)", plant->name(),
                  score, first.truth.rows());
  const bool flow = r.dt != 1.0 || sample_interval(*plant) != 1.0;
  return script("forecast", name,
                fmt::format("autonomous NG-RC forecast of {} against the truth", plant->name()),
                1000, 350 + 233 * static_cast<int>(first.outputs.size()),
                {{"PANELS", std::to_string(first.outputs.size())},
                 {"TRUTH_COLUMNS", string_list(truth_columns)},
                 {"FORECAST_COLUMNS", string_list(forecast_columns)},
                 {"PANEL_LABELS", string_list(labels)},
                 {"TRIAL_KEY", "0"},
                 {"TITLE", gnuplot_string(title)},
                 {"TIME_MAX", num(static_cast<double>(first.truth.rows() - 1) * r.dt)},
                 {"TIME_LABEL", markup(flow ? "time since the end of training"
                                            : "iterations since the end of training")}});
}

bool gnuplot_available(const std::string& program) {
  return !find_executable(program).empty();
}

PlotOutcome write_figure(const fs::path& dir, std::string_view figure, std::string_view script,
                         const PlotOptions& options) {
  const std::string name(figure);
  write_file_atomically(dir / (name + ".gp"), [&](std::ostream& out) { out << script; });

  PlotOutcome outcome;
  if (!options.render) return outcome;  // asked for: not a warning
  const std::string gnuplot = find_executable(options.gnuplot);
  if (gnuplot.empty()) {
    outcome.warning = "'" + options.gnuplot +
                      "' not found on PATH; wrote the data and the script only (install "
                      "gnuplot, then run: cd " +
                      dir.string() + " && gnuplot " + name + ".gp)";
    return outcome;
  }

  // Render to temporary names in the same folder, then rename over the final
  // ones, so a reader never sees a half-written image.
  static std::atomic<unsigned> counter{0};
  const std::string base =
      "." + name + ".render." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  const fs::path tmp_png = dir / (base + ".png"), tmp_svg = dir / (base + ".svg");
  const ProcessResult run =
      run_process({gnuplot, "-e", "outbase=\"" + base + "\"", name + ".gp"}, dir);
  std::error_code ec;
  auto cleanup = [&] {
    fs::remove(tmp_png, ec);
    fs::remove(tmp_svg, ec);
  };
  const std::string output = trim(run.output);
  if (!run.started || run.exit_code != 0) {
    cleanup();
    outcome.warning =
        "gnuplot failed (" +
        (run.started ? (run.exit_code < 0 ? std::string("killed by a signal")
                                          : "exit status " + std::to_string(run.exit_code))
                     : run.error) +
        ")" + (output.empty() ? "" : ": " + output);
    return outcome;
  }
  for (const auto& f : {tmp_png, tmp_svg}) {
    if (!fs::is_regular_file(f, ec) || fs::file_size(f, ec) == 0) {
      cleanup();
      outcome.warning =
          "gnuplot did not write " + f.filename().string() + (output.empty() ? "" : ": " + output);
      return outcome;
    }
  }
  fs::rename(tmp_png, dir / (name + ".png"), ec);
  if (!ec) fs::rename(tmp_svg, dir / (name + ".svg"), ec);
  if (ec) {
    cleanup();
    outcome.warning = "cannot move the rendered images into place: " + ec.message();
    return outcome;
  }
  outcome.rendered = true;
  outcome.warning = output;  // gnuplot's own warnings, if it printed any
  return outcome;
}

}  // namespace ngrc
