// Plants from equations: parsing the equations "name = expression", deciding
// the state, control and parameter names, and the two plant classes (a map and
// an RK4-sampled flow) that evaluate the compiled right-hand sides.
#include "ngrc/core/expression_plant.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <set>

#include "ngrc/core/error.hpp"
#include "ngrc/core/expression.hpp"
#include "ngrc/core/plants/flow.hpp"

namespace ngrc {
namespace {

// The most state components and controls of an expression plant: a step keeps
// its slot table (states, then controls) on the stack.
constexpr int kMaxExpressionStates = kMaxFlowStateDim;
constexpr int kMaxExpressionControls = 64;

bool is_name_start(char c) {
  return std::isalpha(static_cast<unsigned char>(c)) || c == '_';
}
bool is_name_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
}

std::string trim(std::string_view s) {
  std::size_t b = 0;
  std::size_t e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return std::string(s.substr(b, e - b));
}

bool is_identifier(std::string_view s) {
  return !s.empty() && is_name_start(s[0]) && std::all_of(s.begin(), s.end(), is_name_char);
}

// The identifiers of an expression text with their 1-based positions, skipping
// the exponents of numbers such as 1e-3.
std::vector<std::pair<std::string, int>> identifiers(std::string_view text, int offset) {
  std::vector<std::pair<std::string, int>> out;
  for (std::size_t i = 0; i < text.size();) {
    const bool after_number =
        i > 0 && (std::isdigit(static_cast<unsigned char>(text[i - 1])) || text[i - 1] == '.');
    if (is_name_start(text[i]) && !after_number) {
      std::size_t j = i;
      while (j < text.size() && is_name_char(text[j])) ++j;
      out.emplace_back(std::string(text.substr(i, j - i)), static_cast<int>(i) + offset + 1);
      i = j;
    } else {
      ++i;
    }
  }
  return out;
}

// 0 for "u", k for "u<k>" (k >= 1, no leading zero), -1 otherwise.
int control_index(std::string_view name) {
  if (name == "u") return 0;
  if (name.size() < 2 || name[0] != 'u' || name[1] == '0') return -1;
  int k = 0;
  for (char c : name.substr(1)) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return -1;
    if (k > 1'000'000) return -1;
    k = 10 * k + (c - '0');
  }
  return k;
}

std::string join(const std::vector<std::string>& v, std::string_view sep) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : std::string(sep)) + s;
  return out;
}

// Everything an expression plant is made of, shared (read-only) by clones.
struct Equations {
  std::vector<std::string> states;
  std::vector<std::string> controls;
  std::vector<Expression> rhs;  // one per state, over slots (states..., controls...)
  PlantSpec spec;               // as given, parameters completed (substeps for a flow)

  // Evaluates every right-hand side at (x, u) into out. Allocation-free.
  void evaluate(std::span<const double> x, std::span<const double> u,
                std::span<double> out) const noexcept {
    std::array<double, kMaxExpressionStates + kMaxExpressionControls> slots;
    std::copy(x.begin(), x.end(), slots.begin());
    std::copy(u.begin(), u.end(), slots.begin() + static_cast<std::ptrdiff_t>(x.size()));
    for (std::size_t k = 0; k < rhs.size(); ++k) out[k] = rhs[k](slots.data());
  }
};

// The parameter table: every given parameter, its value as the default.
std::vector<ParameterInfo> parameter_table(const ParameterMap& parameters,
                                           const std::set<std::string>& reserved) {
  std::vector<ParameterInfo> table;
  for (const auto& [name, value] : parameters) {
    if (reserved.count(name) != 0) continue;
    table.push_back({name, value, "given with the equations"});
  }
  return table;
}

PlantInfo describe(const Equations& eq) {
  PlantInfo info;
  const bool flow = eq.spec.continuous_time;
  info.name = flow ? "flow" : "map";
  std::vector<std::string> lines;
  for (std::size_t k = 0; k < eq.states.size(); ++k) {
    lines.push_back((flow ? "d" + eq.states[k] + "/dt = " : eq.states[k] + "' = ") +
                    eq.rhs[k].text());
  }
  info.summary = join(lines, "; ");
  info.reference = "given as equations";
  info.states = eq.states;
  info.controls = eq.controls;
  info.control_note = eq.controls.empty() ? "no control (autonomous)"
                                          : "the controls act as the equations write them";
  info.parameters = parameter_table(
      eq.spec.parameters, flow ? std::set<std::string>{"dt", "substeps"} : std::set<std::string>{});
  const auto n = eq.states.size();
  info.region = Region::box(std::vector<double>(n, -kExpressionPlantDefaultBox),
                            std::vector<double>(n, kExpressionPlantDefaultBox));
  info.continuous_time = flow;
  return info;
}

class ExpressionMap final : public PlantBase<ExpressionMap> {
 public:
  explicit ExpressionMap(std::shared_ptr<const Equations> eq)
      : PlantBase(describe(*eq), {}), eq_(std::move(eq)) {}
  [[nodiscard]] PlantSpec spec() const override { return eq_->spec; }
  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept override {
    eq_->evaluate(x, u, next);
  }

 private:
  std::shared_ptr<const Equations> eq_;
};

class ExpressionFlow final : public FlowPlant<ExpressionFlow> {
 public:
  explicit ExpressionFlow(std::shared_ptr<const Equations> eq)
      : FlowPlant(flow_info(describe(*eq), eq->spec.parameters.at("dt"),
                            static_cast<int>(eq->spec.parameters.at("substeps"))),
                  {}),
        eq_(std::move(eq)) {}
  [[nodiscard]] PlantSpec spec() const override { return eq_->spec; }
  void derivative(std::span<const double> x, std::span<const double> u,
                  std::span<double> dxdt) const noexcept override {
    eq_->evaluate(x, u, dxdt);
  }

 private:
  std::shared_ptr<const Equations> eq_;
};

}  // namespace

std::unique_ptr<Plant> make_expression_plant(const PlantSpec& spec) {
  const bool flow = spec.continuous_time;
  const std::string kind = flow ? "flow" : "map";
  if (!spec.name.empty()) {
    throw InputError("plant '" + spec.name + "': give a plant name or equations, not both");
  }
  if (spec.equations.empty()) throw InputError(kind + ": no equations");
  if (spec.equations.size() > static_cast<std::size_t>(kMaxExpressionStates)) {
    throw InputError(fmt::format("{}: {} equations; at most {} are supported", kind,
                                 spec.equations.size(), kMaxExpressionStates));
  }
  auto where = [&](std::size_t k) {
    return fmt::format("{} equation {} '{}'", kind, k + 1, spec.equations[k]);
  };

  auto eq = std::make_shared<Equations>();
  eq->spec = spec;
  ParameterMap constants = spec.parameters;
  if (flow) {
    const auto dt = spec.parameters.find("dt");
    if (dt == spec.parameters.end()) throw InputError("flow: no sampling interval dt given");
    if (!(dt->second > 0.0) || !std::isfinite(dt->second)) {
      throw InputError(fmt::format("flow: dt must be > 0 and finite, got {}", dt->second));
    }
    eq->spec.parameters.try_emplace("substeps", 1.0);
    const double substeps = eq->spec.parameters.at("substeps");
    if (!(substeps >= 1 && substeps <= kMaxFlowSubsteps) || substeps != std::round(substeps)) {
      throw InputError(fmt::format("flow: substeps must be an integer in [1, {}], got {}",
                                   kMaxFlowSubsteps, substeps));
    }
    constants.erase("dt");
    constants.erase("substeps");
  }
  for (const auto& [name, value] : constants) {
    if (!is_identifier(name)) {
      throw InputError(fmt::format("{}: '{}' is not a valid parameter name", kind, name));
    }
    if (!std::isfinite(value)) {
      throw InputError(fmt::format("{}: parameter '{}' must be finite, got {}", kind, name, value));
    }
  }

  // Left-hand sides: the state names, in order.
  std::vector<std::string> rhs_text;
  std::vector<int> rhs_offset;
  for (std::size_t k = 0; k < spec.equations.size(); ++k) {
    const std::string& e = spec.equations[k];
    const auto eq_pos = e.find('=');
    if (eq_pos == std::string::npos) {
      throw InputError(where(k) + ": no '=' (write 'x = expression')");
    }
    const std::string lhs = trim(std::string_view(e).substr(0, eq_pos));
    if (!is_identifier(lhs)) {
      throw InputError(where(k) + ": the left-hand side '" + lhs +
                       "' is not a name (write 'x = expression')");
    }
    if (control_index(lhs) >= 0) {
      throw InputError(where(k) + ": '" + lhs + "' names a control; choose another state name");
    }
    for (std::size_t j = 0; j < k; ++j) {
      if (eq->states[j] == lhs) {
        throw InputError(fmt::format("{}: the state '{}' is already named by equation {}", where(k),
                                     lhs, j + 1));
      }
    }
    if (constants.count(lhs) != 0) {
      throw InputError(fmt::format("{}: parameter '{}' shadows the state {}", kind, lhs, lhs));
    }
    eq->states.push_back(lhs);
    rhs_text.push_back(e.substr(eq_pos + 1));
    rhs_offset.push_back(static_cast<int>(eq_pos + 1));
  }

  // Controls: u, or u1, u2, ... contiguous from 1, as they appear.
  std::set<int> indices;
  std::vector<std::pair<std::string, std::size_t>> first_use;
  for (std::size_t k = 0; k < rhs_text.size(); ++k) {
    for (const auto& [name, pos] : identifiers(rhs_text[k], rhs_offset[k])) {
      const int c = control_index(name);
      if (c < 0) continue;
      if (constants.count(name) != 0) {
        throw InputError(
            fmt::format("{}: parameter '{}' shadows the control {}", kind, name, name));
      }
      if (c > kMaxExpressionControls) {
        throw InputError(fmt::format("{} at position {}: control '{}'; at most {} are supported",
                                     where(k), pos, name, kMaxExpressionControls));
      }
      indices.insert(c);
    }
  }
  if (indices.count(0) != 0 && indices.size() > 1) {
    throw InputError(kind + ": the equations use both 'u' and 'u" +
                     std::to_string(*indices.rbegin()) +
                     "'; name one control u, or several u1, u2, ...");
  }
  if (indices.count(0) != 0) {
    eq->controls = {"u"};
  } else if (!indices.empty()) {
    const int last = *indices.rbegin();
    for (int c = 1; c <= last; ++c) {
      if (indices.count(c) == 0) {
        throw InputError(fmt::format(
            "{}: control u{} appears in no equation (the controls are u1 .. u{}, contiguous)", kind,
            c, last));
      }
      eq->controls.push_back("u" + std::to_string(c));
    }
  }

  // Compile the right-hand sides over (states..., controls...).
  std::vector<std::string> variables = eq->states;
  variables.insert(variables.end(), eq->controls.begin(), eq->controls.end());
  std::set<std::string> used_constants;
  for (std::size_t k = 0; k < rhs_text.size(); ++k) {
    eq->rhs.emplace_back(rhs_text[k], variables, constants, where(k), rhs_offset[k]);
    for (const auto& c : eq->rhs.back().constants_used()) used_constants.insert(c);
  }
  for (const auto& [name, value] : constants) {
    if (used_constants.count(name) == 0) {
      throw InputError(fmt::format("{}: parameter '{}' is used in no equation", kind, name));
    }
  }

  if (flow) return std::make_unique<ExpressionFlow>(std::move(eq));
  return std::make_unique<ExpressionMap>(std::move(eq));
}

}  // namespace ngrc
