// TOML loading, JSON output and overrides of the experiment configs, all
// through the configs' visit_fields() field lists.
#include <fmt/format.h>
#include <toml++/toml.h>
#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <type_traits>

#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/experiments/experiment_config.hpp"

namespace ngrc {
namespace {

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

// A bound as text: integers as integers ("1000000", not "1e+06").
std::string bound_text(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e18) {
    return fmt::format("{}", static_cast<long long>(v));
  }
  return format_double(v);
}

// Reads the fields of one table; records which keys it used so that the rest
// can be reported as unknown. `lines` is false for an override, whose "line"
// is always 1.
class TomlReader {
 public:
  TomlReader(const toml::table& table, std::string source, std::string prefix, bool lines)
      : table_(table), source_(std::move(source)), prefix_(std::move(prefix)), lines_(lines) {}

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
    TomlReader reader(*sub, source_, prefix_ + std::string(key) + ".", lines_);
    value.visit_fields(reader);
    reader.finish();
    if constexpr (std::is_same_v<S, PlantConfig>) plant_equations(*sub, value);
  }

  // [plant]: `name` and `map`/`flow` are exclusive; equations without a name
  // clear the default name.
  void plant_equations(const toml::table& sub, PlantConfig& plant) const {
    const char* eq_key = !plant.map.empty() ? "map" : !plant.flow.empty() ? "flow" : nullptr;
    if (eq_key == nullptr) return;
    if (!plant.map.empty() && !plant.flow.empty()) {
      fail("plant.flow", *sub.get("flow"), "give map or flow, not both");
    }
    const toml::node* name = sub.get("name");
    if (name != nullptr && !plant.name.empty()) {
      fail("plant.name", *name, fmt::format("give a plant name or plant.{}, not both", eq_key));
    }
    plant.name.clear();
  }

  /// Marks a key as known that the field list does not hold (e.g. `kind`).
  void known(std::string_view key) { seen_.insert(std::string(key)); }

  void finish() const {
    for (auto&& [k, node] : table_) {
      if (seen_.count(std::string(k.str())) == 0) {
        throw InputError(
            fmt::format("{}: unknown key '{}{}'", where(node), prefix_, abbreviate(k.str())));
      }
    }
  }

 private:
  [[nodiscard]] std::string where(const toml::node& node) const {
    const auto line = node.source().begin.line;
    return lines_ && line > 0 ? fmt::format("{}:{}", source_, line) : source_;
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
  // The range is checked on the exact 64-bit value, before any narrowing.
  std::int64_t integer(std::string_view key, const toml::node& node, Limits limits) const {
    const auto* i = node.as_integer();
    if (i == nullptr) fail(key, node, "expected an integer, got " + type_name(node));
    const std::int64_t v = i->get();
    if (static_cast<double>(v) < limits.min) {
      fail(key, node, fmt::format("must be >= {}, got {}", bound_text(limits.min), v));
    }
    if (static_cast<double>(v) > limits.max) {
      fail(key, node, fmt::format("must be <= {}, got {}", bound_text(limits.max), v));
    }
    return v;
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
  template <NamedEnum E>
  void read(std::string_view key, const toml::node& node, E& out, Limits /*limits*/) const {
    const auto* s = node.as_string();
    if (s == nullptr) {
      fail(key, node,
           fmt::format("expected a string ({}), got {}", enum_choices<E>(), type_name(node)));
    }
    try {
      out = enum_from_name<E>(s->get());
    } catch (const InputError& e) {
      fail(key, node, e.what());
    }
  }
  template <class T>
  void read(std::string_view key, const toml::node& node, std::vector<T>& out,
            Limits limits) const {
    const auto* a = node.as_array();
    // A list of numbers may be given as one number (alpha = 1e-3).
    if constexpr (std::is_same_v<T, double>) {
      if (a == nullptr && (node.is_integer() || node.is_floating_point())) {
        out = {number(key, node, limits)};
        return;
      }
    }
    if (a == nullptr) fail(key, node, "expected an array, got " + type_name(node));
    // Every list has a tighter cap where it is used; this one only keeps a
    // huge array from being converted before that check.
    if (a->size() > kMaxListLength) {
      fail(key, node, fmt::format("at most {} values, got {}", kMaxListLength, a->size()));
    }
    std::vector<T> values;
    values.reserve(a->size());
    for (std::size_t k = 0; k < a->size(); ++k) {
      T v{};
      read(fmt::format("{}[{}]", key, k), *a->get(k), v, limits);
      values.push_back(v);
    }
    out = std::move(values);
  }
  // Parameter overrides merge into the map; which names the plant has is
  // checked by PlantConfig::validate.
  void read(std::string_view key, const toml::node& node, ParameterMap& out, Limits limits) const {
    const auto* t = node.as_table();
    if (t == nullptr) fail(key, node, "expected a table of numbers, got " + type_name(node));
    for (auto&& [k, v] : *t) {
      out[std::string(k.str())] = number(fmt::format("{}.{}", key, k.str()), v, limits);
    }
  }

  static constexpr std::size_t kMaxListLength = 100'000;
  const toml::table& table_;
  std::string source_;
  std::string prefix_;
  bool lines_;
  std::set<std::string> seen_;
};

// Writes the fields as JSON.
class JsonWriter {
 public:
  explicit JsonWriter(nlohmann::json& j) : j_(j) {}
  template <class T>
  void operator()(std::string_view key, const T& value, Limits /*limits*/,
                  std::string_view /*doc*/) {
    if constexpr (NamedEnum<T>) {
      j_[std::string(key)] = std::string(enum_name(value));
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
    if constexpr (NamedEnum<T>) {
      t_.insert_or_assign(key, std::string(enum_name(value)));
    } else if constexpr (std::is_same_v<T, ParameterMap>) {
      toml::table m;
      for (const auto& [k, v] : value) m.insert_or_assign(k, v);
      t_.insert_or_assign(key, std::move(m));
    } else if constexpr (std::is_same_v<T, std::uint64_t> || std::is_same_v<T, int>) {
      t_.insert_or_assign(key, static_cast<std::int64_t>(value));
    } else if constexpr (std::is_same_v<T, std::vector<int>>) {
      toml::array a;
      for (int v : value) a.push_back(static_cast<std::int64_t>(v));
      t_.insert_or_assign(key, std::move(a));
    } else if constexpr (std::is_same_v<T, std::vector<double>> ||
                         std::is_same_v<T, std::vector<std::string>>) {
      toml::array a;
      for (const auto& v : value) a.push_back(v);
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

void read_into(ExperimentConfig& config, const toml::table& table, std::string_view source,
               bool lines) {
  std::visit(
      [&](auto& c) {
        TomlReader reader(table, std::string(source), "", lines);
        reader.known("kind");
        c.visit_fields(reader);
        reader.finish();
      },
      config);
}

ExperimentConfig config_of_kind(ExperimentKind kind) {
  switch (kind) {
    case ExperimentKind::attractor: return AttractorConfig{};
    case ExperimentKind::prediction_sweep: return PredictionSweepConfig{};
    case ExperimentKind::control_task: return ControlTaskConfig{};
    case ExperimentKind::forecast: return ForecastConfig{};
    case ExperimentKind::noise_sweep: break;
  }
  return NoiseSweepConfig{};
}

// "SOURCE:LINE: key 'K'", with the line of the key in `table` (or of its
// nearest parent that is there).
SettingLocator file_locator(const toml::table& table, std::string source) {
  return [&table, source = std::move(source)](std::string_view key) {
    std::string path(key);
    while (!path.empty()) {
      if (const toml::node* node = toml::at_path(table, path).node()) {
        const auto line = node->source().begin.line;
        if (line > 0) return fmt::format("{}:{}: key '{}'", source, line, key);
        break;
      }
      const auto cut = path.find_last_of(".[");
      path.resize(cut == std::string::npos ? 0 : cut);
    }
    return fmt::format("{}: key '{}'", source, key);
  };
}

void validate_with(const ExperimentConfig& config, const SettingLocator& at) {
  std::visit([&](const auto& c) { c.validate(at); }, config);
}

// Where the first byte of invalid UTF-8 is, if any.
std::optional<std::size_t> invalid_utf8(std::string_view s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::size_t n = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    }
    if ((c & 0xE0) == 0xC0) {
      n = 1;
      cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      n = 2;
      cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      n = 3;
      cp = c & 0x07;
    } else {
      return i;
    }
    for (std::size_t k = 1; k <= n; ++k) {
      if (i + k >= s.size()) return i;
      const auto cc = static_cast<unsigned char>(s[i + k]);
      if ((cc & 0xC0) != 0x80) return i;
      cp = (cp << 6U) | (cc & 0x3FU);
    }
    // Overlong forms, surrogates and values beyond U+10FFFF.
    constexpr std::uint32_t kMin[] = {0, 0x80, 0x800, 0x10000};
    if (cp < kMin[n] || (cp >= 0xD800 && cp <= 0xDFFF) || cp > 0x10FFFF) return i;
    i += n + 1;
  }
  return std::nullopt;
}

// `text` for a message: control characters and non-ASCII bytes as \xNN, cut
// to 80 characters.
std::string printable(std::string_view text) {
  std::string out;
  for (char ch : text.substr(0, 80)) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c >= 0x7F) {
      out += fmt::format("\\x{:02x}", c);
    } else {
      out += ch;
    }
  }
  if (text.size() > 80) out += "...";
  return out;
}

// A TOML basic string holding `text` (which has no newline).
std::string toml_quoted(std::string_view text) {
  std::string out = "\"";
  for (char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20 || c == 0x7F) {
      out += fmt::format("\\u{:04x}", c);
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

// The one key path an override sets ("plant.parameters.a"): the parsed
// document must hold exactly one key at every level of dotted keys (an
// inline table is a value and may hold several).
std::string single_key_path(const toml::table& root, const std::string& where) {
  std::string path;
  const toml::table* t = &root;
  while (true) {
    if (t->size() != 1) {
      throw InputError(fmt::format("{}: sets {} keys{}; an override sets one key", where, t->size(),
                                   path.empty() ? "" : " under '" + path + "'"));
    }
    const auto entry = t->begin();
    if (!path.empty()) path += '.';
    path += entry->first.str();
    const toml::table* sub = entry->second.as_table();
    if (sub == nullptr || sub->is_inline()) return path;
    t = sub;
  }
}

}  // namespace

ExperimentConfig parse_experiment_config(std::string_view toml_text, std::string_view source) {
  const toml::table table = parse_toml(toml_text, source);
  const toml::node* kind = table.get("kind");
  if (kind == nullptr) {
    if (const toml::node* figure = table.get("figure")) {
      throw InputError(fmt::format(
          "{}:{}: key 'figure' is no longer read: an experiment file names its kind ({}), its "
          "name and its seed_stream",
          source, figure->source().begin.line, enum_choices<ExperimentKind>()));
    }
    throw InputError(
        fmt::format("{}: missing key 'kind' ({})", source, enum_choices<ExperimentKind>()));
  }
  const auto at_kind = fmt::format("{}:{}: key 'kind'", source, kind->source().begin.line);
  const auto* name = kind->as_string();
  if (name == nullptr) {
    throw InputError(fmt::format("{}: expected a string ({}), got {}", at_kind,
                                 enum_choices<ExperimentKind>(), type_name(*kind)));
  }
  ExperimentConfig config;
  try {
    config = config_of_kind(enum_from_name<ExperimentKind>(name->get()));
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", at_kind, e.what()));
  }
  read_into(config, table, source, true);
  validate_with(config, file_locator(table, std::string(source)));
  return config;
}

ExperimentConfig load_experiment_config(const std::filesystem::path& path) {
  return parse_experiment_config(read_file(path), path.string());
}

void apply_override(ExperimentConfig& config, std::string_view assignment,
                    std::string_view source) {
  const std::string where = fmt::format("{} '{}'", source, printable(assignment));
  if (const auto bad = invalid_utf8(assignment)) {
    throw InputError(fmt::format("{}: not valid UTF-8 (byte 0x{:02x} at offset {})", where,
                                 static_cast<unsigned char>(assignment[*bad]), *bad));
  }
  if (assignment.find_first_of("\r\n") != std::string_view::npos) {
    throw InputError(fmt::format("{}: an override is one line, key=value", where));
  }
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos || trim(assignment.substr(0, eq)).empty()) {
    throw InputError(fmt::format("{}: expected key=value", where));
  }
  toml::table table;
  try {
    table = toml::parse(assignment, where);
  } catch (const toml::parse_error&) {
    // Not TOML: the value is taken as a string (noise=measurement, start=-1,0).
    const std::string text = std::string(trim(assignment.substr(0, eq))) + " = " +
                             toml_quoted(trim(assignment.substr(eq + 1)));
    table = parse_toml(text, where);
  }
  // The key is checked as parsed, so that quoting ("\"kind\"") cannot hide it.
  const std::string key = single_key_path(table, where);
  const std::string top = key.substr(0, key.find('.'));
  if (top == "kind" || top == "name") {
    throw InputError(fmt::format("{}: key '{}' cannot be changed by an override", where, top));
  }
  ExperimentConfig updated = config;
  read_into(updated, table, where, false);
  validate_with(updated,
                [&where](std::string_view k) { return fmt::format("{}: key '{}'", where, k); });
  config = std::move(updated);
}

nlohmann::json config_to_json(const ExperimentConfig& config) {
  nlohmann::json j = nlohmann::json::object();
  j["kind"] = std::string(enum_name(kind_of(config)));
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
  t.insert_or_assign("kind", std::string(enum_name(kind_of(config))));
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
  validate_with(config,
                [source](std::string_view k) { return fmt::format("{}: key '{}'", source, k); });
}

}  // namespace ngrc
