#include "paper/paper.hpp"

#include <fmt/format.h>

#include <toml++/toml.h>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "ngrc/core/error.hpp"
#include "ngrc/experiments/experiment_config.hpp"
#include "paper/embedded.hpp"

namespace ngrc {
namespace {

constexpr std::string_view kFigureDir = "figures/";
constexpr std::string_view kFigureExt = ".toml";
constexpr std::string_view kValuesFile = "paper_values.toml";

// The embedded file at `path`; a missing one is a build defect.
std::string_view embedded(std::string_view path) {
  for (const auto& f : embedded_files()) {
    if (f.path == path) return f.text;
  }
  throw std::logic_error(fmt::format("apps/paper/{} was not embedded", path));
}

std::string where(std::string_view source, const toml::source_region& region) {
  return region.begin.line > 0 ? fmt::format("{}:{}", source, region.begin.line)
                               : std::string(source);
}

}  // namespace

const std::vector<std::string>& paper_figures() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& f : embedded_files()) {
      if (f.path.starts_with(kFigureDir) && f.path.ends_with(kFigureExt)) {
        out.emplace_back(f.path.substr(kFigureDir.size(),
                                       f.path.size() - kFigureDir.size() - kFigureExt.size()));
      }
    }
    // Natural order: fig2 < fig10.
    std::sort(out.begin(), out.end(), [](const std::string& a, const std::string& b) {
      return a.size() != b.size() ? a.size() < b.size() : a < b;
    });
    return out;
  }();
  return names;
}

std::string_view paper_config_text(std::string_view figure) {
  const auto& names = paper_figures();
  if (std::find(names.begin(), names.end(), figure) == names.end()) {
    throw InputError(fmt::format("unknown figure '{}' (expected {})", figure.substr(0, 60),
                                 fmt::join(names, ", ")));
  }
  return embedded(fmt::format("{}{}{}", kFigureDir, figure, kFigureExt));
}

ExperimentConfig paper_config(std::string_view figure) {
  const std::string_view text = paper_config_text(figure);
  return parse_experiment_config(text,
                                 fmt::format("apps/paper/{}{}{}", kFigureDir, figure, kFigureExt));
}

std::map<std::string, double, std::less<>> parse_paper_values(std::string_view toml_text,
                                                              std::string_view source) {
  toml::table doc;
  try {
    doc = toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}: {}", where(source, e.source()), e.description()));
  }
  std::map<std::string, double, std::less<>> out;
  for (const auto& [key, node] : doc) {
    if (key.str() != "values") {
      throw InputError(fmt::format("{}: unknown key '{}' (expected the table [values])",
                                   where(source, node.source()), key.str()));
    }
  }
  const toml::table* values = doc["values"].as_table();
  if (values == nullptr) throw InputError(fmt::format("{}: no table [values]", source));
  for (const auto& [key, node] : *values) {
    double v = std::numeric_limits<double>::quiet_NaN();
    if (const auto* i = node.as_integer()) {
      v = static_cast<double>(i->get());
    } else if (const auto* d = node.as_floating_point()) {
      v = d->get();
    }
    if (!std::isfinite(v)) {
      throw InputError(fmt::format("{}: key '{}': expected a finite number",
                                   where(source, node.source()), key.str()));
    }
    out.emplace(std::string(key.str()), v);
  }
  return out;
}

const std::map<std::string, double, std::less<>>& paper_values() {
  static const auto values =
      parse_paper_values(embedded(kValuesFile), fmt::format("apps/paper/{}", kValuesFile));
  return values;
}

double paper_value(std::string_view claim_id) {
  const auto& t = paper_values();
  const auto it = t.find(claim_id);
  return it == t.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
}

}  // namespace ngrc
