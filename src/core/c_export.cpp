// The C export (c_export.hpp). Every loop of the generated code mirrors one
// loop of the library, named in the comment above it, so that the C compiler
// sees the same operations on the same operands in the same order:
//   - ObservationHistory::fill/push/linear: the ring buffer (copies only);
//   - FeatureBuilder::state_features: c, O_lin, then each monomial as
//     lin[a] * lin[b] * ... left to right in its index order (the library's
//     quadratic fast path in[a] * in[b] is the same product), then the user
//     terms term-major, then taps, each a function emitted by
//     Expression::to_c from muparser's optimised program;
//   - Model::predict_free: per output row, even += w[j] o[j] and
//     odd += w[j+1] o[j+1] over pairs, the last odd feature into even, then
//     even + odd;
//   - Controller::compute: the SISO expression or the general loops (ke
//     summed from 0 over the columns of K, then u = W_u^+ r summed from 0);
//   - saturate(): lo = std::max(lo, prev - rate), hi = std::min(hi, prev +
//     rate) written as the ternaries libstdc++ defines them, then the clamp.
#include "ngrc/core/c_export.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <iterator>
#include <set>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc {
namespace {

constexpr std::size_t kMaxPrefixLength = 32;

}  // namespace

void check_c_prefix(const std::string& prefix) {
  const auto bad = [&](std::string_view why) {
    throw InputError(fmt::format("--prefix '{}': {}", abbreviate(prefix), why));
  };
  if (prefix.empty()) bad("must not be empty");
  if (prefix.size() > kMaxPrefixLength) {
    bad(fmt::format("must have at most {} characters", kMaxPrefixLength));
  }
  if (!std::isalpha(static_cast<unsigned char>(prefix[0]))) {
    bad("must start with a letter (it starts every C name in the header)");
  }
  for (const char c : prefix) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') {
      bad("must be a C identifier: letters, digits and '_' only");
    }
  }
}

namespace {

// Text safe inside a C block comment: no "*/", no trigraph "??", no control
// characters.
std::string comment_safe(std::string_view text) {
  std::string out;
  for (const char c : text) {
    const bool control = static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
    if (control) {
      out += ' ';
    } else if ((c == '/' && !out.empty() && out.back() == '*') ||
               (c == '?' && !out.empty() && out.back() == '?')) {
      out += ' ';
      out += c;
    } else {
      out += c;
    }
  }
  return out;
}

std::string join(const std::vector<std::string>& items, std::string_view sep) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += sep;
    out += items[i];
  }
  return out;
}

// All non-decreasing index tuples of length p over [0, n), in lexicographic
// order: the monomials of FeatureBuilder, in its order.
void append_monomials(int n, int p, std::vector<std::vector<int>>& out) {
  if (n == 0) return;
  std::vector<int> idx(static_cast<std::size_t>(p), 0);
  while (true) {
    out.push_back(idx);
    int pos = p - 1;
    while (pos >= 0 && idx[static_cast<std::size_t>(pos)] == n - 1) --pos;
    if (pos < 0) return;
    const int v = idx[static_cast<std::size_t>(pos)] + 1;
    for (int q = pos; q < p; ++q) idx[static_cast<std::size_t>(q)] = v;
  }
}

std::string literals(const std::vector<double>& values, int indent) {
  std::string out;
  std::size_t column = 0;
  const std::string pad(static_cast<std::size_t>(indent), ' ');
  for (std::size_t i = 0; i < values.size(); ++i) {
    const std::string text = c_double_literal(values[i]) + (i + 1 < values.size() ? "," : "");
    if (column == 0) {
      out += pad;
      column = pad.size();
    } else if (column + 1 + text.size() > 96) {
      out += "\n" + pad;
      column = pad.size();
    } else {
      out += ' ';
      ++column;
    }
    out += text;
    column += text.size();
  }
  return out;
}

std::string matrix_literal(const Eigen::MatrixXd& m) {
  std::string out = "{\n";
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    std::vector<double> row(static_cast<std::size_t>(m.cols()));
    for (Eigen::Index c = 0; c < m.cols(); ++c) row[static_cast<std::size_t>(c)] = m(r, c);
    out += "  {\n" + literals(row, 4) + "\n  }" + (r + 1 < m.rows() ? "," : "") + "\n";
  }
  return out + "}";
}

std::string vector_literal(const std::vector<double>& v) {
  return "{\n" + literals(v, 2) + "\n}";
}

std::string matrix_text(const Eigen::MatrixXd& m) {
  std::vector<std::string> rows;
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    std::vector<std::string> row;
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(format_double(m(r, c)));
    rows.push_back(join(row, ", "));
  }
  if (rows.size() == 1) return rows[0];
  std::string text = "[";
  text += join(rows, "; ");
  text += ']';
  return text;
}

std::string list_text(const std::vector<double>& v) {
  std::vector<std::string> items;
  for (const double x : v) items.push_back(format_double(x));
  return join(items, ", ");
}

std::string plant_text(const PlantSpec& plant) {
  if (!plant.equations.empty()) {
    return fmt::format("the {} [{}]", plant.continuous_time ? "flow" : "map",
                       join(plant.equations, "; "));
  }
  if (plant.name.empty()) return "none recorded";
  std::vector<std::string> items;
  for (const auto& [name, value] : plant.parameters) {
    items.push_back(name + "=" + format_double(value));
  }
  return items.empty() ? plant.name : plant.name + " (" + join(items, ", ") + ")";
}

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// One comment line " * TEXT", wrapped at about 96 columns on spaces; the
// continuation keeps the text's indentation plus `hang`.
std::string comment_line(const std::string& text, std::size_t hang = 0) {
  const std::string safe = comment_safe(text);
  const std::size_t lead = safe.find_first_not_of(' ');
  if (lead == std::string::npos) return " *\n";
  std::string out;
  std::string line = " * " + safe.substr(0, lead);
  bool empty = true;  // no word on the line yet
  std::size_t pos = lead;
  while (pos <= safe.size()) {
    std::size_t next = safe.find(' ', pos);
    if (next == std::string::npos) next = safe.size();
    const std::string word = safe.substr(pos, next - pos);
    if (!empty && line.size() + 1 + word.size() > 96) {
      out += line + "\n";
      line = " * " + std::string(lead + hang, ' ') + word;
    } else {
      line += (empty ? "" : " ") + word;
    }
    empty = false;
    pos = next + 1;
  }
  return out + line + "\n";
}

}  // namespace

std::string c_double_literal(double value) {
  if (std::isnan(value)) throw InputError("C export: NaN has no exact C literal");
  if (std::isinf(value)) return value > 0 ? "HUGE_VAL" : "(-HUGE_VAL)";
  std::string text = format_double(value);
  if (text.find_first_of(".eE") == std::string::npos) text += ".0";
  return std::signbit(value) ? "(" + text + ")" : text;
}

std::string export_c_header(const Model& model, const Eigen::MatrixXd& gain,
                            const ActuatorLimits& limits, const CExportOptions& options) {
  return export_c_header(Controller(model, gain), limits, options);
}

std::string export_c_header(const Controller& controller, const ActuatorLimits& limits,
                            const CExportOptions& options) {
  check_c_prefix(options.prefix);
  const Model& model = controller.model();
  const FeatureSpec& spec = model.spec();
  const int d_u = spec.control_dim;
  const int d_out = spec.output_dim();
  const int n_obs = static_cast<int>(spec.observed.size());
  const int n_lin = spec.linear_dim();
  const int n_x = spec.state_feature_dim();
  const ActuatorLimits expanded = limits.expanded(d_u);  // validates
  const bool limited = limits.active();
  const std::string p = options.prefix;
  const std::string P = upper(p);
  std::set<std::string> math;

  // The clang pragma keeps a*b + c as two roundings inside these functions
  // only (it ends with the compound statement); gcc would warn about it.
  const std::string no_contract = "#if defined(__clang__)\n#pragma STDC FP_CONTRACT OFF\n#endif\n";

  // --- The user terms as C functions (refused here if one cannot be written).
  const std::vector<Expression> terms = compile_terms(spec, "features: term");
  std::vector<std::string> term_functions;
  for (std::size_t t = 0; t < terms.size(); ++t) {
    const Expression::CCode code =
        terms[t].to_c("v", fmt::format("term '{}'", abbreviate(terms[t].text())));
    math.insert(code.math.begin(), code.math.end());
    std::string variables;
    const std::vector<std::string> names = spec.observed_names();
    for (std::size_t j = 0; j < names.size(); ++j) {
      variables += fmt::format("{}{} = v[{}]", j == 0 ? "" : ", ", names[j], j);
    }
    term_functions.push_back(fmt::format(
        "/* User term {}: {}  ({}, one tap of O_lin). */\n"
        "static inline double {}_term_{}(const double* v) {{\n{}{}}}\n",
        t, comment_safe(terms[t].text()), comment_safe(variables), p, t, no_contract, code.body));
  }
  if (limited) {
    for (std::size_t k = 0; k < expanded.lower.size(); ++k) {
      if (std::isinf(expanded.lower[k]) || std::isinf(expanded.upper[k]) ||
          std::isinf(expanded.rate[k])) {
        math.insert("HUGE_VAL");
      }
    }
  }
  std::vector<std::string> functions;
  for (const auto& m : math) {
    if (m != "HUGE_VAL") functions.push_back(m);
  }

  // --- The weights.
  const Eigen::MatrixXd w_x = model.state_weights();
  const Eigen::MatrixXd w_u = model.control_weights();
  const Eigen::MatrixXd& pinv = controller.control_pseudo_inverse();
  const Eigen::MatrixXd& k = controller.gain();
  const bool siso = d_out == 1 && pinv.rows() == 1;  // Controller::compute's fast path

  std::string h;
  auto out = std::back_inserter(h);
  const std::string file = options.file_name.empty() ? p + "_controller.h" : options.file_name;

  // --- The comment block.
  h += "/*";
  h += comment_line(file + ": an NG-RC controller (Eq. 8), exported as C99 by `ngrc export`.")
           .substr(2);
  h += " *\n";
  h += comment_line(
      fmt::format("Generated by ngrc {} (git {}); do not edit.", version(), git_hash()));
  h += comment_line("Model:     " + (options.model_source.empty() ? std::string("(in memory)")
                                                                  : options.model_source),
                    11);
  h += comment_line("Plant:     " + plant_text(model.info().plant), 11);
  const std::vector<std::string> state_names = [&] {
    std::vector<std::string> names;
    for (int s = 0; s < spec.state_dim; ++s) {
      names.push_back(s < static_cast<int>(spec.state_names.size())
                          ? spec.state_names[static_cast<std::size_t>(s)]
                          : "X" + std::to_string(s));
    }
    return names;
  }();
  std::vector<std::string> output_names;
  for (const int o : spec.outputs) output_names.push_back(state_names[static_cast<std::size_t>(o)]);
  h += comment_line(fmt::format("State:     {} (the measurement X_i: {}_STATE_DIM values, in "
                                "this order)",
                                join(state_names, ", "), P),
                    11);
  h += comment_line(fmt::format("Observed:  {}; outputs Y (y_des, y_des_next): {}; controls u: {}",
                                join(spec.observed_names(), ", "), join(output_names, ", "), d_u),
                    11);
  std::vector<std::string> orders;
  for (const int o : spec.orders) orders.push_back(std::to_string(o));
  h += comment_line(
      fmt::format(
          "Features:  k = {} taps, skip s = {}, monomial orders {}, {}, {}; {}", spec.taps,
          spec.skip, orders.empty() ? "none" : join(orders, ","),
          spec.constant ? "constant c = " + format_double(spec.constant_value) : "no constant",
          spec.terms.empty() ? std::string("no user terms")
                             : "user terms " + join(spec.terms, ", "),
          spec.increment ? "increment form (the model predicts Y[i+1] - Y[i])"
                         : "direct form (the model predicts Y[i+1])"),
      11);
  h += comment_line("O_total:   " + join(model.feature_names(), ", "), 11);
  h += comment_line("W_u:       " + matrix_text(w_u) + "  (" + p + "_w_u_pinv holds W_u^+)", 11);
  h += comment_line("Gain K:    " + matrix_text(k), 11);
  if (limited) {
    h += comment_line(
        fmt::format("Limits:    u_min [{}], u_max [{}], u_rate [{}]", list_text(expanded.lower),
                    list_text(expanded.upper), list_text(expanded.rate)),
        11);
  } else {
    h += comment_line("Limits:    none");
  }
  h += " *\n";
  h += comment_line("The law, with e_i = Y_i - Y_des,i and F_hat(X_i) = W_X O_X,i:");
  h += comment_line(spec.increment ? "  u_i = W_u^+ [ Y_des,i+1 - Y_i - F_hat(X_i) + K e_i ]"
                                   : "  u_i = W_u^+ [ Y_des,i+1 - F_hat(X_i) + K e_i ]");
  if (limited) {
    h += comment_line(
        "then clamped into [max(u_min, u_{i-1} - u_rate), min(u_max, u_{i-1} + u_rate)] "
        "(the rate only from the second step on).",
        2);
  }
  h += " *\n";
  h += comment_line("Use (no malloc, no global mutable state: the state is the caller's):");
  h += comment_line(fmt::format("  {}_state s;", p));
  h += comment_line(fmt::format("  {}_init(&s);", p));
  h += comment_line("  for (;;) {");
  h += comment_line("    read_sensors(measurement);                  X_i, the model's state");
  h +=
      comment_line(fmt::format("    changed = {}_step(&s, measurement, y_des, y_des_next, u);", p));
  h += comment_line("    apply(u);");
  h += comment_line("  }");
  h += comment_line(
      fmt::format("{}_step returns 1 if the limits changed u, else 0. The first measurement "
                  "fills the delay line (the plant is taken to have rested there); "
                  "{}_observe(&s, measurement) pushes one without computing u. Same semantics as "
                  "ngrc::OnlineController::step(measurement, y_des, y_des_next, u).",
                  p, p));
  h += comment_line(functions.empty() ? "<math.h>: not needed."
                                      : "<math.h> functions used: " + join(functions, ", ") + ".");
  h += " *\n";
  h += comment_line(
      "Numerics: the same IEEE double operations in the same order as the library "
      "(ObservationHistory, FeatureBuilder, Model::predict_free, Controller::compute, "
      "saturate), so the result is bit-identical (0 ulps; the ngrc test suite checks 10^4 random "
      "steps on x86-64 with gcc, compiled as C99 and as C++). Two things change the last bits: "
      "a compiler that contracts a*b + c into a fused multiply-add (gcc's default "
      "-ffp-contract=fast in GNU modes on a target with FMA, e.g. -march=haswell or an ARM "
      "core with a double-precision FPU; clang's -ffp-contract=on, which this header switches "
      "off with #pragma STDC FP_CONTRACT OFF) - build with -ffp-contract=off to forbid it - and "
      "a <math.h> other than the one ngrc was built against, for user terms that call it. "
      "-ffast-math breaks the order altogether.");
  h += " */\n";

  // --- Guard, includes, dimensions.
  fmt::format_to(out, "#ifndef {0}_CONTROLLER_H\n#define {0}_CONTROLLER_H\n\n", P);
  if (!math.empty()) h += "#include <math.h>\n\n";
  fmt::format_to(out,
                 "#define {0}_STATE_DIM {1}      /* the measurement X_i */\n"
                 "#define {0}_OUTPUT_DIM {2}     /* Y, y_des, y_des_next */\n"
                 "#define {0}_CONTROL_DIM {3}    /* u */\n"
                 "#define {0}_OBSERVED_DIM {4}   /* the observed components of X_i */\n"
                 "#define {0}_TAPS {5}           /* k */\n"
                 "#define {0}_SKIP {6}           /* s */\n"
                 "#define {0}_HISTORY_LENGTH {7} /* (k - 1) s + 1 observations */\n"
                 "#define {0}_LINEAR_DIM {8}     /* O_lin */\n"
                 "#define {0}_FEATURE_DIM {9}    /* O_X = c (+) O_lin (+) O_nonlin (+) O_terms */\n"
                 "#define {0}_LIMITED {10}        /* actuator limits applied */\n\n",
                 P, spec.state_dim, d_out, d_u, n_obs, spec.taps, spec.skip, spec.history_length(),
                 n_lin, n_x, limited ? 1 : 0);

  // --- Constants.
  std::vector<std::string> obs_idx;
  for (const int o : spec.observed) obs_idx.push_back(std::to_string(o));
  std::vector<std::string> out_idx;
  for (const int o : spec.outputs) out_idx.push_back(std::to_string(o));
  fmt::format_to(out,
                 "/* Indices into the measurement: the observed components, the outputs. */\n"
                 "static const int {0}_observed[{1}_OBSERVED_DIM] = {{{2}}};\n"
                 "static const int {0}_outputs[{1}_OUTPUT_DIM] = {{{3}}};\n\n",
                 p, P, join(obs_idx, ", "), join(out_idx, ", "));
  fmt::format_to(out,
                 "/* W_X: F_hat(X_i) = W_X O_X,i (one row per output). */\n"
                 "static const double {0}_w_x[{1}_OUTPUT_DIM][{1}_FEATURE_DIM] = {2};\n\n",
                 p, P, matrix_literal(w_x));
  fmt::format_to(out,
                 "/* W_u^+: the pseudo-inverse of W_u, as ngrc::Controller computed it. */\n"
                 "static const double {0}_w_u_pinv[{1}_CONTROL_DIM][{1}_OUTPUT_DIM] = {2};\n\n",
                 p, P, matrix_literal(pinv));
  fmt::format_to(out,
                 "/* K: the gain of Eq. 8 (e_i+1 = K e_i, Eq. 10). */\n"
                 "static const double {0}_gain[{1}_OUTPUT_DIM][{1}_OUTPUT_DIM] = {2};\n\n",
                 p, P, matrix_literal(k));
  if (limited) {
    fmt::format_to(out,
                   "/* Actuator limits per control (HUGE_VAL: none). */\n"
                   "static const double {0}_u_min[{1}_CONTROL_DIM] = {2};\n"
                   "static const double {0}_u_max[{1}_CONTROL_DIM] = {3};\n"
                   "static const double {0}_u_rate[{1}_CONTROL_DIM] = {4};\n\n",
                   p, P, vector_literal(expanded.lower), vector_literal(expanded.upper),
                   vector_literal(expanded.rate));
  }

  // --- The state.
  fmt::format_to(
      out,
      "/* The controller's state: the delay line, a ring buffer of the last\n"
      " * {1}_HISTORY_LENGTH observations ({1}_OBSERVED_DIM values each; slot newest\n"
      " * holds X_i), and u_i-1 for the rate limit. Initialise with {0}_init. */\n"
      "typedef struct {0}_state {{\n"
      "  double history[{1}_HISTORY_LENGTH * {1}_OBSERVED_DIM];\n"
      "  int newest;                            /* slot of the newest observation */\n"
      "  int primed;                            /* the delay line holds a measurement */\n"
      "  long steps;                            /* u computed since {0}_init */\n"
      "  long saturated_steps;                  /* how many the limits changed */\n"
      "  double previous_u[{1}_CONTROL_DIM];    /* the last u (zeros before the first) */\n"
      "}} {0}_state;\n\n",
      p, P);

  fmt::format_to(out,
                 "/* Empties the delay line and forgets u (OnlineController::reset). */\n"
                 "static inline void {0}_init({0}_state* s) {{\n"
                 "  for (int j = 0; j < {1}_HISTORY_LENGTH * {1}_OBSERVED_DIM; ++j) "
                 "s->history[j] = 0.0;\n"
                 "  for (int k = 0; k < {1}_CONTROL_DIM; ++k) s->previous_u[k] = 0.0;\n"
                 "  s->newest = 0;\n  s->primed = 0;\n  s->steps = 0;\n"
                 "  s->saturated_steps = 0;\n}}\n\n",
                 p, P);
  fmt::format_to(
      out,
      "/* Pushes X_i into the delay line; the first measurement fills it\n"
      " * (ObservationHistory::fill, ::push). */\n"
      "static inline void {0}_observe({0}_state* s, const double* measurement) {{\n"
      "  if (s->primed) {{\n"
      "    s->newest = s->newest + 1 == {1}_HISTORY_LENGTH ? 0 : s->newest + 1;\n"
      "    for (int q = 0; q < {1}_OBSERVED_DIM; ++q) {{\n"
      "      s->history[s->newest * {1}_OBSERVED_DIM + q] = measurement[{0}_observed[q]];\n"
      "    }}\n"
      "  }} else {{\n"
      "    for (int j = 0; j < {1}_HISTORY_LENGTH; ++j) {{\n"
      "      for (int q = 0; q < {1}_OBSERVED_DIM; ++q) {{\n"
      "        s->history[j * {1}_OBSERVED_DIM + q] = measurement[{0}_observed[q]];\n"
      "      }}\n"
      "    }}\n"
      "    s->newest = 0;\n"
      "    s->primed = 1;\n"
      "  }}\n}}\n\n",
      p, P);
  for (const auto& f : term_functions) h += f + "\n";

  // --- O_X.
  fmt::format_to(out,
                 "/* O_X,i from the delay line (ObservationHistory::linear, then\n"
                 " * FeatureBuilder::state_features). */\n"
                 "static inline void {0}_features(const {0}_state* s, double* o_x) {{\n"
                 "{2}"
                 "  double lin[{1}_LINEAR_DIM];\n"
                 "  for (int j = 0; j < {1}_TAPS; ++j) {{\n"
                 "    int slot = s->newest - j * {1}_SKIP;\n"
                 "    if (slot < 0) slot += {1}_HISTORY_LENGTH;\n"
                 "    for (int q = 0; q < {1}_OBSERVED_DIM; ++q) {{\n"
                 "      lin[j * {1}_OBSERVED_DIM + q] = s->history[slot * {1}_OBSERVED_DIM + q];\n"
                 "    }}\n"
                 "  }}\n",
                 p, P, no_contract);
  const std::vector<std::string>& names = model.feature_names();
  int f = 0;                                     // index into O_X
  auto name_at = static_cast<std::size_t>(d_u);  // index into O_total names
  auto name = [&] { return comment_safe(names[name_at++]); };
  if (spec.constant) {
    fmt::format_to(out, "  o_x[{}] = {};  /* {} */\n", f++, c_double_literal(spec.constant_value),
                   name());
  }
  fmt::format_to(out, "  for (int j = 0; j < {}_LINEAR_DIM; ++j) o_x[{} + j] = lin[j];\n", P, f);
  f += n_lin;
  name_at += static_cast<std::size_t>(n_lin);
  std::vector<std::vector<int>> monomials;
  for (const int order : spec.orders) append_monomials(n_lin, order, monomials);
  for (const auto& idx : monomials) {
    std::string product;
    for (std::size_t q = 0; q < idx.size(); ++q) {
      product += (q == 0 ? "lin[" : " * lin[") + std::to_string(idx[q]) + "]";
    }
    fmt::format_to(out, "  o_x[{}] = {};  /* {} */\n", f++, product, name());
  }
  for (std::size_t t = 0; t < terms.size(); ++t) {
    for (int j = 0; j < spec.taps; ++j) {
      fmt::format_to(out, "  o_x[{}] = {}_term_{}(lin + {});  /* {} */\n", f++, p, t, j * n_obs,
                     name());
    }
  }
  if (f != n_x || name_at != names.size()) {
    throw std::logic_error("C export: the feature count does not match the model's");
  }
  h += "}\n\n";

  // --- The step.
  fmt::format_to(
      out,
      "/* u_i for the measurement X_i ({1}_STATE_DIM values) with Y_des,i = y_des and\n"
      " * Y_des,i+1 = y_des_next ({1}_OUTPUT_DIM values each); writes {1}_CONTROL_DIM\n"
      " * values to u. Returns 1 if the actuator limits changed u, else 0. */\n"
      "static inline int {0}_step({0}_state* s, const double* measurement, const double* y_des,\n"
      "                           const double* y_des_next, double* u) {{\n"
      "{2}"
      "  double o_x[{1}_FEATURE_DIM];\n"
      "  double y[{1}_OUTPUT_DIM];\n"
      "  double f_hat[{1}_OUTPUT_DIM];\n"
      "  double u_i[{1}_CONTROL_DIM];\n"
      "  int changed = 0;\n"
      "  {0}_observe(s, measurement);\n"
      "  {0}_features(s, o_x);\n"
      "  for (int r = 0; r < {1}_OUTPUT_DIM; ++r) y[r] = measurement[{0}_outputs[r]];\n"
      "  /* F_hat = W_X O_X: two accumulators (Model::predict_free). */\n"
      "  for (int r = 0; r < {1}_OUTPUT_DIM; ++r) {{\n"
      "    const double* row = {0}_w_x[r];\n"
      "    double even = 0.0;\n"
      "    double odd = 0.0;\n"
      "    int j = 0;\n"
      "    for (; j + 1 < {1}_FEATURE_DIM; j += 2) {{\n"
      "      even += row[j] * o_x[j];\n"
      "      odd += row[j + 1] * o_x[j + 1];\n"
      "    }}\n"
      "    if (j < {1}_FEATURE_DIM) even += row[j] * o_x[j];\n"
      "    f_hat[r] = even + odd;\n"
      "  }}\n",
      p, P, no_contract);
  if (siso) {
    fmt::format_to(out,
                   "  /* Eq. 8, one output and one control (Controller::compute). */\n"
                   "  {{\n"
                   "    const double ke = {0}_gain[0][0] * (y[0] - y_des[0]);\n"
                   "    u_i[0] = {0}_w_u_pinv[0][0] * (y_des_next[0] - {1}f_hat[0] + ke);\n"
                   "  }}\n",
                   p, spec.increment ? "y[0] - " : "");
  } else {
    fmt::format_to(
        out,
        "  /* Eq. 8 (Controller::compute): r = Y_des,i+1 - {2}F_hat + K e, u = W_u^+ r. */\n"
        "  {{\n"
        "    double residual[{1}_OUTPUT_DIM];\n"
        "    for (int r = 0; r < {1}_OUTPUT_DIM; ++r) {{\n"
        "      double ke = 0.0;\n"
        "      for (int c = 0; c < {1}_OUTPUT_DIM; ++c) "
        "ke += {0}_gain[r][c] * (y[c] - y_des[c]);\n"
        "      residual[r] = y_des_next[r] - {3}f_hat[r] + ke;\n"
        "    }}\n"
        "    for (int k = 0; k < {1}_CONTROL_DIM; ++k) {{\n"
        "      double acc = 0.0;\n"
        "      for (int r = 0; r < {1}_OUTPUT_DIM; ++r) "
        "acc += {0}_w_u_pinv[k][r] * residual[r];\n"
        "      u_i[k] = acc;\n"
        "    }}\n"
        "  }}\n",
        p, P, spec.increment ? "Y_i - " : "", spec.increment ? "y[r] - " : "");
  }
  if (limited) {
    fmt::format_to(out,
                   "  /* Actuator limits (saturate): the rate limit from the second step on. */\n"
                   "  for (int k = 0; k < {1}_CONTROL_DIM; ++k) {{\n"
                   "    double lo = {0}_u_min[k];\n"
                   "    double hi = {0}_u_max[k];\n"
                   "    if (s->steps > 0) {{\n"
                   "      const double down = s->previous_u[k] - {0}_u_rate[k];\n"
                   "      const double up = s->previous_u[k] + {0}_u_rate[k];\n"
                   "      lo = (lo < down) ? down : lo; /* std::max(lo, down) */\n"
                   "      hi = (up < hi) ? up : hi;     /* std::min(hi, up) */\n"
                   "    }}\n"
                   "    if (u_i[k] < lo) {{\n"
                   "      u_i[k] = lo;\n"
                   "      changed = 1;\n"
                   "    }} else if (u_i[k] > hi) {{\n"
                   "      u_i[k] = hi;\n"
                   "      changed = 1;\n"
                   "    }}\n"
                   "  }}\n"
                   "  if (changed) ++s->saturated_steps;\n",
                   p, P);
  }
  fmt::format_to(out,
                 "  for (int k = 0; k < {1}_CONTROL_DIM; ++k) {{\n"
                 "    s->previous_u[k] = u_i[k];\n"
                 "    u[k] = u_i[k];\n"
                 "  }}\n"
                 "  ++s->steps;\n"
                 "  return changed;\n}}\n\n"
                 "#endif /* {1}_CONTROLLER_H */\n",
                 p, P);
  return h;
}

}  // namespace ngrc
