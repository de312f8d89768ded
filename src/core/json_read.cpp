#include "json_read.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <set>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc::json_read {

namespace {

// The length of the UTF-8 sequence starting at s[i] (1..4), or 0 if it is not
// well formed (overlong forms, surrogates and values above U+10FFFF are not).
std::size_t utf8_length(std::string_view s, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = byte(i);
  if (c < 0x80) return 1;
  std::size_t n = 0;
  unsigned min = 0;
  unsigned cp = 0;
  if ((c & 0xE0) == 0xC0) {
    n = 2, min = 0x80, cp = c & 0x1F;
  } else if ((c & 0xF0) == 0xE0) {
    n = 3, min = 0x800, cp = c & 0x0F;
  } else if ((c & 0xF8) == 0xF0) {
    n = 4, min = 0x10000, cp = c & 0x07;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (byte(i + k) & 0x3F);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n';
}

// The checks of parse_json_document, before nlohmann parses the text.
void prescan(std::string_view text, const std::string& where) {
  struct Frame {
    bool object;
    std::set<std::string, std::less<>> keys;
  };
  std::vector<Frame> stack;
  long line = 1;
  auto fail = [&](const std::string& msg) {
    throw InputError(fmt::format("{}:{}: {}", where, line, msg));
  };
  const std::size_t n = text.size();
  std::size_t i = 0;
  while (i < n) {
    const char c = text[i];
    if (c == '"') {
      std::size_t j = i + 1;
      bool escaped = false;
      while (j < n && text[j] != '"') {
        if (text[j] == '\\') {
          escaped = true;
          j += 2;
          continue;
        }
        if (text[j] == '\n') ++line;
        const std::size_t len = utf8_length(text, j);
        if (len == 0) fail("invalid UTF-8 in a string");
        j += len;
      }
      const std::string_view raw = text.substr(i + 1, std::min(j, n) - i - 1);
      i = j + 1;
      std::size_t k = i;
      while (k < n && is_space(text[k])) ++k;
      if (!stack.empty() && stack.back().object && k < n && text[k] == ':') {
        std::string key(raw);
        if (escaped) {
          try {
            key = nlohmann::json::parse(fmt::format("\"{}\"", key)).get<std::string>();
          } catch (const nlohmann::json::exception&) {
            // A malformed escape: nlohmann reports it below, with its line.
          }
        }
        if (!stack.back().keys.insert(key).second) {
          fail(fmt::format("duplicate key '{}'", abbreviate(key)));
        }
      }
      continue;
    }
    if (c == '\n') {
      ++line;
    } else if (c == '{' || c == '[') {
      stack.push_back({c == '{', {}});
      if (static_cast<int>(stack.size()) > kMaxJsonDepth) {
        fail(fmt::format("values are nested deeper than {} levels", kMaxJsonDepth));
      }
    } else if (c == '}' || c == ']') {
      if (!stack.empty()) stack.pop_back();
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      std::size_t k = i;
      while (k < n && (std::string_view("0123456789+-.eE").find(text[k]) != std::string_view::npos))
        ++k;
      const std::string token(text.substr(i, k - i));
      // strtod distinguishes overflow (HUGE_VAL) from underflow to 0, which
      // is a representable reading of the literal.
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      if (end == token.c_str() + token.size() && !std::isfinite(v)) {
        fail(fmt::format("number {} is beyond the range of a double", abbreviate(token)));
      }
      i = k;
      continue;
    } else if (static_cast<unsigned char>(c) >= 0x80) {
      const std::size_t len = utf8_length(text, i);
      if (len == 0) fail("invalid UTF-8");
      i += len;
      continue;
    }
    ++i;
  }
}

std::string range_text(long long min, long long max) {
  return fmt::format("{}..{}", min, max);
}

}  // namespace

nlohmann::json parse_json_document(std::string_view text, const std::string& where) {
  prescan(text, where);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Translate the byte offset into a line number.
    const std::size_t upto = std::min<std::size_t>(e.byte, text.size());
    const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(upto), '\n');
    throw InputError(fmt::format("{}:{}: malformed JSON ({})", where, line,
                                 upto >= text.size() ? "truncated file" : "syntax error"));
  } catch (const nlohmann::json::exception&) {
    throw InputError(fmt::format("{}: malformed JSON", where));
  }
}

std::string brief(const nlohmann::json& v) {
  if (v.is_object()) return "an object";
  if (v.is_array()) return fmt::format("an array of {} value(s)", v.size());
  return abbreviate(v.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

std::string key_name(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : fmt::format("{}.{}", path, key);
}

void check_keys(const nlohmann::json& object, std::initializer_list<std::string_view> known,
                const std::string& where, const std::string& path) {
  for (const auto& [key, value] : object.items()) {
    bool found = false;
    for (auto k : known) found = found || k == key;
    if (!found) {
      throw InputError(fmt::format("{}: unknown key '{}'", where, abbreviate(key_name(path, key))));
    }
  }
}

long long get_integer(const nlohmann::json& v, long long min, long long max,
                      const std::string& where, const std::string& name) {
  if (!v.is_number_integer()) {
    throw InputError(fmt::format("{}: key '{}' must be an integer, got {}", where, name, brief(v)));
  }
  bool in_range = false;
  long long value = 0;
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    in_range = max >= 0 && u <= static_cast<std::uint64_t>(max) &&
               (min <= 0 || u >= static_cast<std::uint64_t>(min));
    value = in_range ? static_cast<long long>(u) : 0;
  } else {
    value = v.get<std::int64_t>();
    in_range = value >= min && value <= max;
  }
  if (!in_range) {
    throw InputError(fmt::format("{}: key '{}' must be in {}, got {}", where, name,
                                 range_text(min, max), brief(v)));
  }
  return value;
}

std::uint64_t get_unsigned(const nlohmann::json& v, const std::string& where,
                           const std::string& name) {
  if (!v.is_number_integer()) {
    throw InputError(fmt::format("{}: key '{}' must be an integer, got {}", where, name, brief(v)));
  }
  if (!v.is_number_unsigned() && v.get<std::int64_t>() < 0) {
    throw InputError(fmt::format("{}: key '{}' must be in 0..{}, got {}", where, name,
                                 std::numeric_limits<std::uint64_t>::max(), brief(v)));
  }
  return v.get<std::uint64_t>();
}

double get_double(const nlohmann::json& v, const std::string& where, const std::string& name) {
  if (!v.is_number()) {
    throw InputError(fmt::format("{}: key '{}' must be a number, got {}", where, name, brief(v)));
  }
  const double d = v.get<double>();
  if (!std::isfinite(d)) {
    throw InputError(fmt::format("{}: key '{}' must be finite, got {}", where, name, brief(v)));
  }
  return d;
}

bool get_bool(const nlohmann::json& v, const std::string& where, const std::string& name) {
  if (!v.is_boolean()) {
    throw InputError(
        fmt::format("{}: key '{}' must be true or false, got {}", where, name, brief(v)));
  }
  return v.get<bool>();
}

std::string get_string(const nlohmann::json& v, const std::string& where, const std::string& name) {
  if (!v.is_string()) {
    throw InputError(fmt::format("{}: key '{}' must be a string, got {}", where, name, brief(v)));
  }
  return v.get<std::string>();
}

std::vector<int> get_int_list(const nlohmann::json& v, long long min, long long max,
                              const std::string& where, const std::string& name) {
  if (!v.is_array()) {
    throw InputError(
        fmt::format("{}: key '{}' must be an array of integers, got {}", where, name, brief(v)));
  }
  std::vector<int> out;
  for (std::size_t k = 0; k < v.size(); ++k) {
    out.push_back(
        static_cast<int>(get_integer(v[k], min, max, where, fmt::format("{}[{}]", name, k))));
  }
  return out;
}

std::vector<double> get_double_list(const nlohmann::json& v, const std::string& where,
                                    const std::string& name) {
  if (!v.is_array()) {
    throw InputError(
        fmt::format("{}: key '{}' must be an array of numbers, got {}", where, name, brief(v)));
  }
  std::vector<double> out;
  for (std::size_t k = 0; k < v.size(); ++k) {
    out.push_back(get_double(v[k], where, fmt::format("{}[{}]", name, k)));
  }
  return out;
}

std::vector<std::string> get_string_list(const nlohmann::json& v, const std::string& where,
                                         const std::string& name) {
  if (!v.is_array()) {
    throw InputError(
        fmt::format("{}: key '{}' must be an array of strings, got {}", where, name, brief(v)));
  }
  std::vector<std::string> out;
  for (std::size_t k = 0; k < v.size(); ++k) {
    out.push_back(get_string(v[k], where, fmt::format("{}[{}]", name, k)));
  }
  return out;
}

}  // namespace ngrc::json_read
