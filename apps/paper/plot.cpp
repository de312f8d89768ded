// gnuplot scripts for the paper's figures, and rendering them (see plot.hpp).
//
// Each script is generated from the CSV it plots: the C++ side reads the CSV
// to find the series (the sigma_d or K values, the x_des levels, the labelled
// points) and writes one explicit plot clause per series, selecting its rows
// by comparing the CSV text of the key column (`strcol(1) eq "1e-05"`), so no
// floating-point equality is involved. The script loops over the two
// terminals, so one run of `gnuplot figN.gp` writes figN.png and figN.svg.
#include "paper/plot.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <ostream>
#include <sstream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc {
namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------- CSV -----

// A CSV file split into cells, with the header checked against a schema.
struct Table {
  std::string source;  // for error messages
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> line;  // 1-based source line of each row

  [[nodiscard]] int column(std::string_view name) const {
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c] == name) return static_cast<int>(c);
    throw InputError(source + ": no column '" + std::string(name) + "'");
  }
  [[nodiscard]] const std::string& cell(std::size_t row, int col) const { return rows[row][col]; }
  [[nodiscard]] std::string where(std::size_t row) const {
    return source + ":" + std::to_string(line[row]);
  }
};

std::vector<std::string> split_csv_line(std::string_view text) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    std::string_view cell = text.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    while (!cell.empty() && (cell.front() == ' ' || cell.front() == '\t')) cell.remove_prefix(1);
    while (!cell.empty() && (cell.back() == ' ' || cell.back() == '\t')) cell.remove_suffix(1);
    cells.emplace_back(cell);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return cells;
}

Table parse_table(std::string_view text, std::string source,
                  const std::vector<std::string>& schema) {
  Table table;
  table.source = std::move(source);
  int line_no = 0;
  bool have_header = false;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty() || line.front() == '#') {
      if (end == text.size()) break;
      continue;
    }
    auto cells = split_csv_line(line);
    if (!have_header) {
      if (cells != schema) {
        std::string expected;
        for (const auto& name : schema) expected += (expected.empty() ? "" : ",") + name;
        throw InputError(table.source + ":" + std::to_string(line_no) + ": header '" +
                         std::string(line) + "' is not the expected '" + expected + "'");
      }
      table.header = std::move(cells);
      have_header = true;
    } else {
      if (cells.size() != schema.size()) {
        throw InputError(table.source + ":" + std::to_string(line_no) + ": " +
                         std::to_string(cells.size()) + " fields, expected " +
                         std::to_string(schema.size()));
      }
      table.rows.push_back(std::move(cells));
      table.line.push_back(line_no);
    }
    if (end == text.size()) break;
  }
  if (!have_header) throw InputError(table.source + ": empty file (no header row)");
  if (table.rows.empty()) throw InputError(table.source + ": no data rows");
  return table;
}

// A number from the CSV, keeping its text: the text is what the script
// compares against, the value is for ordering and labels. Only characters of
// a decimal number are accepted, so the text is safe inside a gnuplot string.
struct Number {
  std::string text;
  double value = 0.0;
};

Number number_cell(const Table& table, std::size_t row, int col) {
  const std::string& text = table.cell(row, col);
  const std::string what = table.where(row) + ": column '" + table.header[col] + "'";
  if (text.empty() || text.find_first_not_of("0123456789+-.eE") != std::string::npos) {
    throw InputError(what + ": '" + text + "' is not a number");
  }
  return {text, parse_finite_double(text, what)};
}

// A finite number in a cell, or nothing for an empty, "nan" or "inf" cell.
std::optional<double> optional_number(const Table& table, std::size_t row, int col) {
  const std::string& text = table.cell(row, col);
  if (text.empty() || text == "nan" || text == "inf" || text == "-inf") return std::nullopt;
  return number_cell(table, row, col).value;
}

// The distinct values of a numeric column, in order of first appearance.
std::vector<Number> distinct_numbers(const Table& table, std::string_view column) {
  const int col = table.column(column);
  std::vector<Number> out;
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    Number n = number_cell(table, r, col);
    const bool seen =
        std::any_of(out.begin(), out.end(), [&](const Number& m) { return m.text == n.text; });
    if (!seen) out.push_back(std::move(n));
  }
  return out;
}

// True if some row has a positive number in `column` (empty, "nan" and
// "inf" cells skipped: gnuplot skips them too).
bool any_positive(const Table& table, std::string_view column) {
  const int col = table.column(column);
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    const auto value = optional_number(table, r, col);
    if (value && *value > 0.0) return true;
  }
  return false;
}

// The lower end of a log y axis that shows every error bar's lower end (as
// drawn: clamped to a tenth of the mean) and every reference level, with a
// margin, so that a dashed level never sits on the border.
double log_axis_floor(const Table& t, std::string_view mean_col, std::string_view se_col,
                      const std::vector<Number>& levels) {
  const int m = t.column(mean_col), e = t.column(se_col);
  double lo = std::numeric_limits<double>::infinity();
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const auto mean = optional_number(t, r, m);
    if (!mean || *mean <= 0.0) continue;
    const double se = optional_number(t, r, e).value_or(0.0);
    lo = std::min(lo, *mean - se > 0.0 ? *mean - se : *mean / 10.0);
  }
  for (const auto& level : levels)
    if (level.value > 0.0) lo = std::min(lo, level.value);
  return std::isfinite(lo) ? lo / 2.5 : 1e-6;
}

// -------------------------------------------------------- script text -----

// The default colour cycle of matplotlib (tab10), which the paper's figures use.
const char* colour(std::size_t i) {
  static const char* const kColours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                         "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  return kColours[i % 10];
}

// "10^{-5}" for an exact power of ten, otherwise "m×10^{e}" or the CSV text.
std::string power_of_ten_label(const Number& n) {
  if (n.value > 0.0) {
    const double e = std::round(std::log10(n.value));
    const double p = std::pow(10.0, e);
    if (std::abs(n.value - p) <= 1e-9 * p) {
      return e == 0.0 ? "1" : "10^{" + std::to_string(static_cast<int>(e)) + "}";
    }
  }
  return n.text;
}

// A gnuplot expression for the value of column `col` on the rows whose
// column `key_col` reads `key` (and 1/0, i.e. skipped, elsewhere).
std::string select(int key_col, const std::string& key, const std::string& value) {
  return "(strcol(" + std::to_string(key_col + 1) + ") eq \"" + key + "\" ? " + value + " : 1/0)";
}

std::string col(const Table& table, std::string_view name) {
  std::string text = "$";
  text += std::to_string(table.column(name) + 1);
  return text;
}

// Gnuplot text for a number (the CSV text when it came from the CSV).
std::string num(double v) {
  return format_double(v);
}

struct Canvas {
  int width = 1000;
  int height = 750;
};

struct FigureSpec {
  const char* name;
  const char* title;  // the paper's figure, in words
  std::vector<std::string> schema;
};

const std::vector<FigureSpec>& figure_specs() {
  static const std::vector<FigureSpec> specs = {
      {"fig2",
       "Fig. 2: the Henon attractor, its fixed points, period-4 orbit and trapping region",
       {"set", "index", "x", "y"}},
      {"fig3",
       "Fig. 3: one-step prediction RMSE against M_train for each noise level sigma_d",
       {"sigma_d", "m_train", "trials", "rmse_mean", "rmse_se", "alpha_mean", "alpha_se"}},
      {"fig4",
       "Fig. 4: control from P_U1 to P_U2, x, y and u against iteration for each K",
       {"gain", "iteration", "x", "y", "u", "x_des", "relative_error"}},
      {"fig5",
       "Fig. 5: control to the period-4 orbit, x, y and u against iteration for each K",
       {"gain", "iteration", "x", "y", "u", "x_des", "relative_error"}},
      {"fig6",
       "Fig. 6: control between x = -1.5 and 1.5, x, y and u against iteration for each K",
       {"gain", "iteration", "x", "y", "u", "x_des", "relative_error"}},
      {"fig7",
       "Fig. 7: mean RMSE of x - x_des (iterations 50-150) against K, noise sigma_d",
       {"sigma_d", "gain", "trials", "failures", "rmse_mean", "rmse_se"}},
      {"fig8",
       "Fig. 8: mean RMSE of x - x_des against K, noise sigma_d and modelling error "
       "sigma_dW = sigma_d",
       {"sigma_d", "gain", "trials", "failures", "rmse_mean", "rmse_se"}},
  };
  return specs;
}

const FigureSpec& find_spec(std::string_view figure) {
  for (const auto& spec : figure_specs())
    if (figure == spec.name) return spec;
  std::string known;
  for (const auto& spec : figure_specs())
    known += (known.empty() ? "" : ", ") + std::string(spec.name);
  throw InputError("unknown figure '" + std::string(figure) + "' (known: " + known + ")");
}

// ------------------------------------------------------------- fig2 -------

std::string body_fig2(const Table& t) {
  const int set_col = t.column("set");
  const int index_col = t.column("index");
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  std::map<std::string, double> min_index;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const double x = number_cell(t, r, t.column("x")).value;
    const double y = number_cell(t, r, t.column("y")).value;
    const double idx = number_cell(t, r, index_col).value;
    xmin = std::min(xmin, x), xmax = std::max(xmax, x);
    ymin = std::min(ymin, y), ymax = std::max(ymax, y);
    const std::string& set = t.cell(r, set_col);
    auto it = min_index.find(set);
    if (it == min_index.end() || idx < it->second) min_index[set] = idx;
  }
  const double mx = 0.06 * (xmax - xmin), my = 0.08 * (ymax - ymin);
  std::ostringstream s;
  s << "set xlabel \"x\"\nset ylabel \"y\"\n"
    << "set xrange [" << num(xmin - mx) << ":" << num(xmax + mx) << "]\n"
    << "set yrange [" << num(ymin - my) << ":" << num(ymax + my) << "]\n"
    << "set key bottom right box opaque\n"
    << "set style textbox opaque noborder margins 1,1\n"
    << "set grid lc rgb \"#dddddd\"\n";
  std::vector<std::string> clauses;
  const std::string y = "$4";
  auto has = [&](const char* set) { return min_index.count(set) != 0; };
  if (has("trapping_region")) {
    clauses.push_back("datafile using 3:" + select(set_col, "trapping_region", y) +
                      " with lines dt 2 lw 2 lc rgb \"black\" title \"trapping region\"");
  }
  if (has("attractor")) {
    clauses.push_back("datafile using 3:" + select(set_col, "attractor", y) +
                      " with points pt 2 ps 0.8 lc rgb \"" + colour(0) +
                      "\" title \"attractor (500 points)\"");
  }
  if (has("fixed_point")) {
    clauses.push_back("datafile using 3:" + select(set_col, "fixed_point", y) +
                      " with points pt 5 ps 2 lc rgb \"" + colour(1) +
                      "\" title \"fixed points P_{U1}, P_{U2}\"");
    clauses.push_back("datafile using 3:" + select(set_col, "fixed_point", y) +
                      ":(sprintf(\"P_{U%d}\", $2 - " + num(min_index["fixed_point"]) +
                      " + 1)) with labels boxed offset char 2.2,1.1 font \",16\" notitle");
  }
  if (has("period4")) {
    clauses.push_back("datafile using 3:" + select(set_col, "period4", y) +
                      " with points pt 7 ps 2 lc rgb \"" + colour(3) +
                      "\" title \"period-4 orbit P_1 … P_4\"");
    clauses.push_back("datafile using 3:" + select(set_col, "period4", y) +
                      ":(sprintf(\"P_{%d}\", $2 - " + num(min_index["period4"]) +
                      " + 1)) with labels boxed offset char 1.6,1.1 font \",16\" notitle");
  }
  s << "plot ";
  for (std::size_t i = 0; i < clauses.size(); ++i) {
    s << (i ? ", \\\n     " : "") << clauses[i];
  }
  s << "\n";
  return s.str();
}

// ------------------------------------------------------------- fig3 -------

// The clauses of one mean +- s.e. series: error bars (drawn first), then the
// line with points on top, and optionally a dashed reference line. `value`
// and `se` are gnuplot expressions for the mean and the standard error; on a
// log axis a bar longer than its mean is clamped to a tenth of the mean below.
std::string mean_se_series(int key_col, const Number& key, const std::string& value,
                           const std::string& se, std::size_t index, const std::string& title,
                           bool reference_line) {
  const std::string c = colour(index);
  std::ostringstream s;
  s << "datafile using 2:" << select(key_col, key.text, value) << ":"
    << select(key_col, key.text,
              "(" + value + "-" + se + " > 0 ? " + value + "-" + se + " : " + value + "/10)")
    << ":" << select(key_col, key.text, "(" + value + "+" + se + ")")
    << " with yerrorbars pt 0 lw 1.2 lc rgb \"" << c << "\" notitle, \\\n     "
    << "datafile using 2:" << select(key_col, key.text, value)
    << " with linespoints pt 7 ps 0.8 lw 1.5 lc rgb \"" << c << "\" title \"" << title << "\"";
  if (reference_line) {
    s << ", \\\n     " << key.text << " with lines dt 2 lw 1 lc rgb \"" << c << "\" notitle";
  }
  return s.str();
}

// "σ_d = 10^{-5}", with " (no data)" when none of the series' rows has a
// value to plot (e.g. every trial failed), so an empty legend entry explains
// itself.
std::string series_title(const Table& t, int key_col, const Number& key,
                         std::string_view mean_col) {
  const int m = t.column(mean_col);
  bool any = false;
  for (std::size_t r = 0; r < t.rows.size() && !any; ++r) {
    if (t.cell(r, key_col) != key.text) continue;
    const auto v = optional_number(t, r, m);
    any = v && *v > 0.0;
  }
  return "σ_d = " + power_of_ten_label(key) + (any ? "" : " (no data)");
}

std::string body_fig3(const Table& t) {
  const int key = t.column("sigma_d");
  const auto sigmas = distinct_numbers(t, "sigma_d");
  const std::string rmse = col(t, "rmse_mean"), rse = col(t, "rmse_se"),
                    alpha = col(t, "alpha_mean"), ase = col(t, "alpha_se");
  const bool alpha_panel = any_positive(t, "alpha_mean");
  std::ostringstream s;
  s << "set logscale y\nset format y \"10^{%L}\"\n"
    << "set grid lc rgb \"#dddddd\"\nset xrange [1.5:20.5]\nset xtics 2,2,20\nset mxtics 2\n"
    << "set key outside right top title \"noise level\"\n";
  // Fixed margins, so both panels have the same width whatever the key.
  s << "set lmargin 12\nset rmargin 30\n";
  if (alpha_panel) s << "set multiplot layout 2,1\n";
  s << "set yrange [" << num(log_axis_floor(t, "rmse_mean", "rmse_se", sigmas)) << ":*]\n"
    << "set ylabel \"RMSE\"\nset xlabel \"M_{train}\"\n"
    << "set title \"One-step prediction RMSE on M_{test} = 50 (mean ± s.e.; dashed: σ_d)\"\n"
    << "plot ";
  for (std::size_t i = 0; i < sigmas.size(); ++i) {
    if (i) s << ", \\\n     ";
    s << mean_se_series(key, sigmas[i], rmse, rse, i, series_title(t, key, sigmas[i], "rmse_mean"),
                        true);
  }
  s << "\n";
  if (alpha_panel) {
    const std::string positive = "(" + alpha + " > 0 ? " + alpha + " : 1/0)";
    s << "unset key\nset ylabel \"optimal α\"\n"
      << "set yrange [" << num(log_axis_floor(t, "alpha_mean", "alpha_se", {})) << ":*]\n"
      << "set title \"Optimal ridge parameter α (mean ± s.e.; α = 0 is off the log axis)\"\n"
      << "plot ";
    for (std::size_t i = 0; i < sigmas.size(); ++i) {
      if (i) s << ", \\\n     ";
      s << mean_se_series(key, sigmas[i], positive, ase, i,
                          series_title(t, key, sigmas[i], "alpha_mean"), false);
    }
    s << "\nunset multiplot\n";
  }
  return s.str();
}

// --------------------------------------------------------- fig4 - fig6 ----

std::string body_control(const Table& t, std::string_view figure, int max_iteration) {
  const int key = t.column("gain");
  const auto gains = distinct_numbers(t, "gain");
  // The dashed x_des levels: distinct values (to 1e-9 relative), sorted.
  std::vector<double> levels;
  for (const auto& n : distinct_numbers(t, "x_des")) {
    const bool close = std::any_of(levels.begin(), levels.end(), [&](double v) {
      return std::abs(v - n.value) <= 1e-9 * std::max(1.0, std::abs(v));
    });
    if (!close) levels.push_back(n.value);
  }
  std::sort(levels.begin(), levels.end());
  int last = 0;
  for (std::size_t r = 0; r < t.rows.size(); ++r)
    last = std::max(last, static_cast<int>(number_cell(t, r, t.column("iteration")).value));
  const int xmax = std::max(1, std::min(last, max_iteration));

  std::string task = "control from P_{U1} to x_{des} = x_{U2}";
  if (figure == "fig5") task = "control to the period-4 orbit P_1 → P_2 → P_3 → P_4";
  if (figure == "fig6") task = "control between x = −1.5 and x = 1.5";

  std::ostringstream s;
  s << "set multiplot layout 3,1 title \"" << task << " (iterations 0–" << xmax
    << "; dashed: x_{des})\" font \",15\"\n"
    << "set lmargin 12\nset rmargin 4\n"
    << "set xrange [0:" << xmax << "]\nset grid lc rgb \"#dddddd\"\n"
    << "set format x \"\"\nunset xlabel\n"
    << "set key outside horizontal center top samplen 2 spacing 1 font \",13\"\n"
    << "set tmargin 3.5\nset bmargin 0.6\n";
  const struct {
    const char* column;
    const char* label;
  } panels[] = {{"x", "x"}, {"y", "y"}, {"u", "u"}};
  for (int p = 0; p < 3; ++p) {
    if (p == 1) s << "unset key\nset tmargin 0.6\n";
    if (p == 2) s << "set format x \"%g\"\nset xlabel \"iteration\"\nset bmargin 3.5\n";
    s << "set ylabel \"" << panels[p].label << "\"\n";
    const std::string v = col(t, panels[p].column);
    s << "plot ";
    for (std::size_t i = 0; i < gains.size(); ++i) {
      if (i) s << ", \\\n     ";
      s << "datafile using 2:" << select(key, gains[i].text, v)
        << " with linespoints pt 7 ps 0.6 lw 1.5 lc rgb \"" << colour(i)
        << "\" title \"K = " << gains[i].text << "\"";
    }
    if (p == 0) {
      for (std::size_t l = 0; l < levels.size(); ++l) {
        s << ", \\\n     " << num(levels[l]) << " with lines dt 2 lw 1.5 lc rgb \"black\" "
          << (l == 0 ? "title \"x_{des}\"" : "notitle");
      }
    }
    s << "\n";
  }
  s << "unset multiplot\n";
  return s.str();
}

// --------------------------------------------------------- fig7, fig8 -----

std::string body_gain_sweep(const Table& t, std::string_view figure) {
  const int key = t.column("sigma_d");
  const auto sigmas = distinct_numbers(t, "sigma_d");
  const std::string rmse = col(t, "rmse_mean"), se = col(t, "rmse_se");
  const bool modelling = figure == "fig8";
  // Failed trials, in all and for |K| <= 0.9 (the paper's failure rates).
  long failed = 0, trials = 0, failed_inner = 0, trials_inner = 0;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const double n = number_cell(t, r, t.column("trials")).value;
    const double f = number_cell(t, r, t.column("failures")).value;
    const double gain = number_cell(t, r, t.column("gain")).value;
    trials += static_cast<long>(n);
    failed += static_cast<long>(f);
    if (std::abs(gain) <= 0.9 + 1e-12) {
      trials_inner += static_cast<long>(n);
      failed_inner += static_cast<long>(f);
    }
  }
  std::ostringstream s;
  s << "set logscale y\nset format y \"10^{%L}\"\n"
    << "set grid lc rgb \"#dddddd\"\nset xrange [-1.05:1.05]\nset xtics 0.25\nset mxtics 5\n"
    << "set xlabel \"K\"\nset ylabel \"mean RMSE of x − x_{des} (iterations 50–150)\"\n"
    << "set key outside right top title \"" << (modelling ? "σ_{δW} = σ_d" : "noise level")
    << "\"\n"
    << "set title \"Control P_{U1} → P_{U2}"
    << (modelling ? " with noise σ_d and modelling error σ_{δW} = σ_d" : " with noise σ_d")
    << " (mean ± s.e.; dashed: σ_d)\\n"
    << "{/*0.85 failed trials (excluded from the means): " << failed << " of " << trials
    << " in all, " << failed_inner << " of " << trials_inner << " with |K| ≤ 0.9}\"\n"
    << "set yrange [" << num(log_axis_floor(t, "rmse_mean", "rmse_se", sigmas)) << ":*]\n"
    << "plot ";
  for (std::size_t i = 0; i < sigmas.size(); ++i) {
    if (i) s << ", \\\n     ";
    s << mean_se_series(key, sigmas[i], rmse, se, i, series_title(t, key, sigmas[i], "rmse_mean"),
                        true);
  }
  s << "\n";
  return s.str();
}

// ----------------------------------------------------------- the script ---

Canvas canvas_for(std::string_view figure, bool tall) {
  if (figure == "fig2") return {1000, 760};
  if (figure == "fig3") return tall ? Canvas{1000, 1100} : Canvas{1000, 680};
  if (figure == "fig7" || figure == "fig8") return {1000, 680};
  return {1000, 1050};  // fig4 - fig6: three stacked panels
}

std::string script_for(const FigureSpec& spec, const Table& table, const PlotOptions& options) {
  const std::string name = spec.name;
  std::string body;
  bool tall = false;
  if (name == "fig2") {
    body = body_fig2(table);
  } else if (name == "fig3") {
    body = body_fig3(table);
    tall = any_positive(table, "alpha_mean");
  } else if (name == "fig7" || name == "fig8") {
    body = body_gain_sweep(table, name);
  } else {
    body = body_control(table, name, options.max_iteration);
  }
  const Canvas c = canvas_for(name, tall);

  std::ostringstream s;
  s << "# " << name << ".gp: " << spec.title << "\n"
    << "# (Kent, Barbosa & Gauthier, Chaos 2024). Written by ngrc " << version() << " from " << name
    << ".csv.\n"
    << "#\n"
    << "# Regenerate both images by hand, from this folder:\n"
    << "#     cd DIR && gnuplot " << name << ".gp\n"
    << "# writes " << name << ".png and " << name << ".svg beside " << name << ".csv. To write\n"
    << "# them under another base name:  gnuplot -e 'outbase=\"NAME\"' " << name << ".gp\n"
    << "# The series below were listed from the CSV when the script was written; rows\n"
    << "# are selected by the text of their key column.\n"
    << "\n"
    << "if (!exists(\"outbase\")) outbase = \"" << name << "\"\n"
    << "datafile = \"" << name << ".csv\"\n"
    << "set encoding utf8\n"
    << "do for [fmt in \"png svg\"] {\n"
    << "if (fmt eq \"png\") {\n"
    << "  set terminal pngcairo size " << c.width << "," << c.height
    << " enhanced font \"DejaVu Sans,13\" background rgb \"white\"\n"
    << "} else {\n"
    << "  set terminal svg size " << c.width << "," << c.height
    << " dynamic enhanced font \"DejaVu Sans,13\" background rgb \"white\"\n"
    << "}\n"
    << "reset\n"
    << "set datafile separator \",\"\n"
    << "set output outbase . \".\" . fmt\n"
    << body << "set output\n"
    << "}\n";
  return s.str();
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

const std::vector<std::string>& figure_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& spec : figure_specs()) out.emplace_back(spec.name);
    return out;
  }();
  return names;
}

std::string figure_script(std::string_view figure, std::string_view csv_text,
                          const PlotOptions& options) {
  const FigureSpec& spec = find_spec(figure);
  const Table table = parse_table(csv_text, std::string(spec.name) + ".csv", spec.schema);
  return script_for(spec, table, options);
}

bool gnuplot_available(const std::string& program) {
  return !find_executable(program).empty();
}

bool gnuplot_available() {
  return gnuplot_available(std::string("gnuplot"));
}

PlotOutcome write_figure(const fs::path& dir, std::string_view figure) {
  return write_figure(dir, figure, PlotOptions{});
}

PlotOutcome write_figure(const fs::path& dir, std::string_view figure, const PlotOptions& options) {
  const FigureSpec& spec = find_spec(figure);
  if (options.max_iteration < 1) {
    throw InputError("plot option max_iteration must be at least 1, got " +
                     std::to_string(options.max_iteration));
  }
  const std::string name = spec.name;
  const fs::path csv = dir / (name + ".csv");
  const Table table = parse_table(read_file(csv), csv.string(), spec.schema);
  const std::string script = script_for(spec, table, options);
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
