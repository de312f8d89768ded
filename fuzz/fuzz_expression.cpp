// Fuzzes the expression compiler (core expression.hpp) and the plants from
// equations built on it (expression_plant.hpp).
//
// Input: byte 0 chooses what the rest is: 0 one expression over x, y, u with
// the parameters a, b; 1 the equations of a map, 2 of a flow, one per line.
// Only ngrc::InputError may escape. Checked on every expression that compiles:
//  - it evaluates, on a few fixed slot values (ordinary, huge, tiny, signed
//    zero, inf and NaN), to the value muparser's own Parser::Eval gives for
//    the same text, bit for bit (NaN equals NaN), wherever muparser
//    evaluates it too;
//  - text() is the text given, and evaluating twice gives the same bits.
// Checked on every plant that builds: its dimensions and names agree with
// the equations, it steps (without crashing) from a few fixed states,
// spec() rebuilds an identical plant through make_plant, and a clone steps
// bit-identically.
#include <muParser.h>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_common.hpp"
#include "ngrc/core/expression.hpp"
#include "ngrc/core/expression_plant.hpp"
#include "ngrc/core/plant.hpp"

namespace {

using ngrc_fuzz::finding;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Slot values (x, y, u) every compiled expression is evaluated at.
constexpr std::array<std::array<double, 3>, 6> kSlots{{{0.0, 0.0, 0.0},
                                                       {1.0, -1.0, 0.5},
                                                       {-2.5, 3.75, -0.125},
                                                       {1e300, -1e-310, -0.0},
                                                       {kInf, -kInf, 2.0},
                                                       {kNaN, 1.0, -3.0}}};

bool same(double a, double b) {
  if (std::isnan(a) && std::isnan(b)) return true;
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

const ngrc::ParameterMap& constants() {
  static const ngrc::ParameterMap c{{"a", 1.4}, {"b", 0.3}};
  return c;
}

void check_expression(const std::string& text) {
  const std::vector<std::string> variables{"x", "y", "u"};
  std::optional<ngrc::Expression> e;
  if (!ngrc_fuzz::accepts([&] { e.emplace(text, variables, constants(), "fuzz"); })) return;
  if (e->text() != text) finding("text() is not the text given");

  // muparser's own evaluation of the same text, variables at `values`.
  std::array<double, 3> values{};
  mu::Parser parser;
  bool muparser_ok = true;
  try {
    for (std::size_t j = 0; j < variables.size(); ++j) parser.DefineVar(variables[j], &values[j]);
    for (const auto& [name, value] : constants()) parser.DefineConst(name, value);
    parser.SetExpr(text);
  } catch (const mu::ParserError&) {
    muparser_ok = false;
  }
  for (const auto& slots : kSlots) {
    const double ours = (*e)(slots.data());
    if (!same(ours, (*e)(slots.data()))) finding("two evaluations differ: '" + text + "'");
    if (!muparser_ok) continue;
    values = slots;
    double theirs = 0.0;
    try {
      theirs = parser.Eval();
    } catch (const mu::ParserError&) {
      continue;  // muparser refuses to evaluate it: nothing to compare
    }
    if (!same(ours, theirs)) {
      finding("'" + text + "' at (" + std::to_string(slots[0]) + ", " + std::to_string(slots[1]) +
              ", " + std::to_string(slots[2]) + "): " + std::to_string(ours) + " (" +
              std::to_string(std::bit_cast<std::uint64_t>(ours)) + "), muparser " +
              std::to_string(theirs) + " (" + std::to_string(std::bit_cast<std::uint64_t>(theirs)) +
              ")");
    }
  }
}

std::vector<std::string> lines(std::string_view text) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const auto end = text.find('\n', begin);
    const auto stop = end == std::string_view::npos ? text.size() : end;
    out.emplace_back(text.substr(begin, stop - begin));
    if (end == std::string_view::npos) break;
    begin = end + 1;
  }
  return out;
}

// Steps `plant` from a few fixed states; returns the next states, in order.
std::vector<double> steps(const ngrc::Plant& plant) {
  const auto n = static_cast<std::size_t>(plant.state_dim());
  const auto m = static_cast<std::size_t>(plant.control_dim());
  std::vector<double> out;
  std::vector<double> x(n), u(m), next(n);
  for (const auto& slots : kSlots) {
    for (std::size_t j = 0; j < n; ++j) x[j] = slots[j % 3];
    for (std::size_t j = 0; j < m; ++j) u[j] = slots[(j + 2) % 3];
    plant.step(x, u, next);
    out.insert(out.end(), next.begin(), next.end());
  }
  return out;
}

void check_plant(std::string_view text, bool flow) {
  ngrc::PlantSpec spec;
  spec.continuous_time = flow;
  spec.equations = lines(text);
  // The parameters a and b where the text names them (so that most inputs
  // do not fail on "parameter used in no equation"); a flow samples at 0.01.
  for (const auto& [name, value] : constants()) {
    if (text.find(name) != std::string_view::npos) spec.parameters[name] = value;
  }
  if (flow) spec.parameters["dt"] = 0.01;
  std::unique_ptr<ngrc::Plant> plant;
  if (!ngrc_fuzz::accepts([&] { plant = ngrc::make_expression_plant(spec); })) return;

  if (plant->state_dim() != static_cast<int>(spec.equations.size())) {
    finding("the state dimension is not the number of equations");
  }
  if (static_cast<int>(plant->state_names().size()) != plant->state_dim()) {
    finding("state_names() does not name every state");
  }
  if (plant->info().continuous_time != flow) finding("continuous_time is not what was asked");
  const std::vector<double> first = steps(*plant);

  const ngrc::PlantSpec recorded = plant->spec();
  if (recorded.equations != spec.equations || recorded.continuous_time != flow) {
    finding("spec() does not record the equations");
  }
  std::unique_ptr<ngrc::Plant> rebuilt;
  if (!ngrc_fuzz::accepts([&] { rebuilt = ngrc::make_plant(recorded); })) {
    finding("make_plant refuses the spec() of a plant it built");
  }
  if (!(rebuilt->spec() == recorded)) finding("the spec() round trip changed the spec");
  const auto clone = plant->clone();
  for (const ngrc::Plant* other : {rebuilt.get(), clone.get()}) {
    const std::vector<double> again = steps(*other);
    for (std::size_t k = 0; k < first.size(); ++k) {
      if (!same(first[k], again[k])) finding("a rebuilt or cloned plant steps differently");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int mode = data[0] % 3;
  const std::string_view text = ngrc_fuzz::as_text(data + 1, size - 1);
  if (mode == 0) {
    check_expression(std::string(text));
  } else {
    check_plant(text, mode == 2);
  }
  return 0;
}
