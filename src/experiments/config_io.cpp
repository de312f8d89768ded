// TOML loading, JSON output and overrides of the experiment configs, all
// through the configs' visit_fields() field lists.
#include <fmt/format.h>
#include <toml++/toml.h>
#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <type_traits>

#include "ngrc/core/error.hpp"
#include "ngrc/experiments/experiment_config.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc {
namespace {

template <class E>
concept ParsableEnum = std::is_enum_v<E> && requires(std::string_view s, E& e) {
  parse_enum(s, e);
  to_string(e);
};

std::string type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    default: return "a date or time";
  }
}

// Reads the fields of one table; records which keys it used so that the rest
// can be reported as unknown.
class TomlReader {
 public:
  TomlReader(const toml::table& table, std::string source, std::string prefix)
      : table_(table), source_(std::move(source)), prefix_(std::move(prefix)) {}

  template <class T>
  void operator()(std::string_view key, T& value, Limits limits, std::string_view /*doc*/) {
    const toml::node* node = table_.get(key);
    seen_.insert(std::string(key));
    if (node == nullptr) return;
    read(key, *node, value, limits);
  }

  template <class S>
  void section(std::string_view key, S& value) {
    const toml::node* node = table_.get(key);
    seen_.insert(std::string(key));
    if (node == nullptr) return;
    const toml::table* sub = node->as_table();
    if (sub == nullptr) fail(key, *node, "expected a table, got " + type_name(*node));
    TomlReader reader(*sub, source_, prefix_ + std::string(key) + ".");
    value.visit_fields(reader);
    reader.finish();
  }

  void finish() const {
    for (auto&& [k, node] : table_) {
      if (seen_.count(std::string(k.str())) == 0) {
        throw InputError(fmt::format("{}: unknown key '{}{}'", where(node), prefix_, k.str()));
      }
    }
  }

 private:
  [[nodiscard]] std::string where(const toml::node& node) const {
    const auto line = node.source().begin.line;
    return line > 0 ? fmt::format("{}:{}", source_, line) : source_;
  }
  [[noreturn]] void fail(std::string_view key, const toml::node& node,
                         const std::string& what) const {
    throw InputError(fmt::format("{}: key '{}{}': {}", where(node), prefix_, key, what));
  }

  double number(std::string_view key, const toml::node& node, Limits limits) const {
    double v = 0.0;
    if (const auto* i = node.as_integer()) {
      v = static_cast<double>(i->get());
    } else if (const auto* f = node.as_floating_point()) {
      v = f->get();
    } else {
      fail(key, node, "expected a number, got " + type_name(node));
    }
    if (!std::isfinite(v)) fail(key, node, "must be finite, got " + format_double(v));
    check(key, node, v, limits);
    return v;
  }
  std::int64_t integer(std::string_view key, const toml::node& node, Limits limits) const {
    const auto* i = node.as_integer();
    if (i == nullptr) fail(key, node, "expected an integer, got " + type_name(node));
    check(key, node, static_cast<double>(i->get()), limits);
    return i->get();
  }
  void check(std::string_view key, const toml::node& node, double v, Limits limits) const {
    if (v < limits.min) {
      fail(key, node,
           fmt::format("must be >= {}, got {}", format_double(limits.min), format_double(v)));
    }
    if (v > limits.max) {
      fail(key, node,
           fmt::format("must be <= {}, got {}", format_double(limits.max), format_double(v)));
    }
  }

  void read(std::string_view key, const toml::node& node, double& out, Limits limits) const {
    out = number(key, node, limits);
  }
  void read(std::string_view key, const toml::node& node, int& out, Limits limits) const {
    Limits l = limits;
    l.min = std::max(l.min, -2147483647.0);
    l.max = std::min(l.max, 2147483647.0);
    out = static_cast<int>(integer(key, node, l));
  }
  void read(std::string_view key, const toml::node& node, std::uint64_t& out,
            Limits /*limits*/) const {
    out = static_cast<std::uint64_t>(integer(key, node, kNonNegative));
  }
  void read(std::string_view key, const toml::node& node, bool& out, Limits /*limits*/) const {
    const auto* b = node.as_boolean();
    if (b == nullptr) fail(key, node, "expected true or false, got " + type_name(node));
    out = b->get();
  }
  void read(std::string_view key, const toml::node& node, std::string& out,
            Limits /*limits*/) const {
    const auto* s = node.as_string();
    if (s == nullptr) fail(key, node, "expected a string, got " + type_name(node));
    out = s->get();
  }
  template <class E>
  requires ParsableEnum<E>
  void read(std::string_view key, const toml::node& node, E& out, Limits /*limits*/) const {
    const auto* s = node.as_string();
    if (s == nullptr) fail(key, node, "expected a string, got " + type_name(node));
    try {
      parse_enum(s->get(), out);
    } catch (const InputError& e) {
      fail(key, node, e.what());
    }
  }
  template <class T>
  void read(std::string_view key, const toml::node& node, std::vector<T>& out,
            Limits limits) const {
    const auto* a = node.as_array();
    if (a == nullptr) fail(key, node, "expected an array, got " + type_name(node));
    std::vector<T> values;
    for (std::size_t k = 0; k < a->size(); ++k) {
      T v{};
      read(fmt::format("{}[{}]", key, k), *a->get(k), v, limits);
      values.push_back(v);
    }
    out = std::move(values);
  }
  void read(std::string_view key, const toml::node& node, ParameterMap& out, Limits limits) const {
    const auto* t = node.as_table();
    if (t == nullptr) fail(key, node, "expected a table of numbers, got " + type_name(node));
    for (auto&& [k, v] : *t) {
      out[std::string(k.str())] = number(fmt::format("{}.{}", key, k.str()), v, limits);
    }
  }

  const toml::table& table_;
  std::string source_;
  std::string prefix_;
  std::set<std::string> seen_;
};

// Writes the fields as JSON.
class JsonWriter {
 public:
  explicit JsonWriter(nlohmann::json& j) : j_(j) {}
  template <class T>
  void operator()(std::string_view key, const T& value, Limits /*limits*/,
                  std::string_view /*doc*/) {
    if constexpr (ParsableEnum<T>) {
      j_[std::string(key)] = std::string(to_string(value));
    } else if constexpr (std::is_same_v<T, ParameterMap>) {
      nlohmann::json m = nlohmann::json::object();
      for (const auto& [k, v] : value) m[k] = v;
      j_[std::string(key)] = m;
    } else {
      j_[std::string(key)] = value;
    }
  }
  template <class S>
  void section(std::string_view key, S& value) {
    nlohmann::json sub = nlohmann::json::object();
    JsonWriter w(sub);
    value.visit_fields(w);
    j_[std::string(key)] = sub;
  }

 private:
  nlohmann::json& j_;
};

// Writes the fields as a TOML table.
class TomlWriter {
 public:
  explicit TomlWriter(toml::table& t) : t_(t) {}
  template <class T>
  void operator()(std::string_view key, const T& value, Limits /*limits*/,
                  std::string_view /*doc*/) {
    if constexpr (ParsableEnum<T>) {
      t_.insert_or_assign(key, std::string(to_string(value)));
    } else if constexpr (std::is_same_v<T, ParameterMap>) {
      toml::table m;
      for (const auto& [k, v] : value) m.insert_or_assign(k, v);
      t_.insert_or_assign(key, std::move(m));
    } else if constexpr (std::is_same_v<T, std::uint64_t>) {
      t_.insert_or_assign(key, static_cast<std::int64_t>(value));
    } else if constexpr (std::is_same_v<T, int>) {
      t_.insert_or_assign(key, static_cast<std::int64_t>(value));
    } else if constexpr (std::is_same_v<T, std::vector<int>>) {
      toml::array a;
      for (int v : value) a.push_back(static_cast<std::int64_t>(v));
      t_.insert_or_assign(key, std::move(a));
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      toml::array a;
      for (double v : value) a.push_back(v);
      t_.insert_or_assign(key, std::move(a));
    } else {
      t_.insert_or_assign(key, value);
    }
  }
  template <class S>
  void section(std::string_view key, S& value) {
    toml::table sub;
    TomlWriter w(sub);
    value.visit_fields(w);
    t_.insert_or_assign(key, std::move(sub));
  }

 private:
  toml::table& t_;
};

toml::table parse_toml(std::string_view text, std::string_view source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}: {}", source, e.source().begin.line, e.description()));
  }
}

void read_into(ExperimentConfig& config, const toml::table& table, std::string_view source) {
  std::visit(
      [&](auto& c) {
        TomlReader reader(table, std::string(source), "");
        c.visit_fields(reader);
        reader.finish();
      },
      config);
}

}  // namespace

ExperimentConfig parse_experiment_config(std::string_view toml_text, std::string_view source) {
  const toml::table table = parse_toml(toml_text, source);
  const toml::node* figure = table.get("figure");
  if (figure == nullptr) {
    throw InputError(fmt::format("{}: missing key 'figure' (one of fig2 ... fig8)", source));
  }
  const auto* name = figure->as_string();
  if (name == nullptr) {
    throw InputError(
        fmt::format("{}:{}: key 'figure': expected a string", source, figure->source().begin.line));
  }
  ExperimentConfig config;
  try {
    config = default_config(name->get());
  } catch (const InputError& e) {
    throw InputError(
        fmt::format("{}:{}: key 'figure': {}", source, figure->source().begin.line, e.what()));
  }
  read_into(config, table, source);
  if (figure_of(config) != name->get()) {
    throw InputError(fmt::format("{}: key 'figure' cannot change", source));
  }
  validate_config(config, source);
  return config;
}

ExperimentConfig load_experiment_config(const std::filesystem::path& path) {
  return parse_experiment_config(read_file(path), path.string());
}

void apply_override(ExperimentConfig& config, std::string_view assignment,
                    std::string_view source) {
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos || eq == 0) {
    throw InputError(fmt::format("{} '{}': expected key=value", source, assignment));
  }
  std::string key(assignment.substr(0, eq));
  std::string value(assignment.substr(eq + 1));
  while (!key.empty() && key.back() == ' ') key.pop_back();
  while (!value.empty() && value.front() == ' ') value.erase(value.begin());
  if (key == "figure") throw InputError(fmt::format("{} '{}': figure cannot change", source, key));
  const std::string where = fmt::format("{} '{}'", source, assignment);
  toml::table table;
  try {
    table = toml::parse(key + " = " + value, where);
  } catch (const toml::parse_error&) {
    // A bare word: take it as a string (e.g. noise=measurement).
    nlohmann::json quoted = value;
    table = parse_toml(key + " = " + quoted.dump(), where);
  }
  read_into(config, table, where);
  validate_config(config, where);
}

nlohmann::json config_to_json(const ExperimentConfig& config) {
  nlohmann::json j = nlohmann::json::object();
  std::visit(
      [&](const auto& c) {
        auto copy = c;
        JsonWriter w(j);
        copy.visit_fields(w);
      },
      config);
  return j;
}

std::string config_to_toml(const ExperimentConfig& config) {
  toml::table t;
  std::visit(
      [&](const auto& c) {
        auto copy = c;
        TomlWriter w(t);
        copy.visit_fields(w);
      },
      config);
  std::ostringstream os;
  os << toml::toml_formatter(t) << "\n";
  return os.str();
}

void validate_config(const ExperimentConfig& config, std::string_view source) {
  try {
    std::visit(
        [&](const auto& c) {
          using C = std::decay_t<decltype(c)>;
          const auto plant = c.plant.make();
          if constexpr (std::is_same_v<C, Fig3Config>) {
            c.validate();
            (void)c.features.resolve(*plant);
          } else if constexpr (std::is_same_v<C, NoiseSweepConfig>) {
            c.validate();
            (void)c.features.resolve(*plant);
          } else if constexpr (std::is_same_v<C, ControlTaskConfig>) {
            (void)c.features.resolve(*plant);
          }
        },
        config);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", source, e.what()));
  }
}

}  // namespace ngrc
