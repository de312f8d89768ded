// Strict reading of JSON documents (private to ngrc::core; model files).
//
// parse_json_document() checks the text before nlohmann sees it, in one pass
// that tracks lines: the bytes are valid UTF-8, nesting is at most
// kMaxJsonDepth levels (so nothing downstream can recurse deeply), every
// number literal is a finite double, and no object repeats a key. Then it
// parses; a syntax error names the line. Every message starts with `where`.
//
// The getters refuse what nlohmann would convert silently: 2.5 or true for an
// integer, -1 for an unsigned seed, 2147483648 for an int (the range is
// checked on the exact value, before narrowing). Messages quote at most
// ~60 characters of a value (brief()).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace ngrc::json_read {

inline constexpr int kMaxJsonDepth = 64;

/// Parses `text`; `where` names the file. Throws InputError.
[[nodiscard]] nlohmann::json parse_json_document(std::string_view text, const std::string& where);

/// A short description of `v` for messages: a scalar's text cut to ~60
/// characters, or "an object" / "an array of N value(s)".
[[nodiscard]] std::string brief(const nlohmann::json& v);

/// Throws "WHERE: unknown key 'PATH.KEY'" for any key of `object` not in
/// `known` (`path` is the dotted path of the object, "" at the top).
void check_keys(const nlohmann::json& object, std::initializer_list<std::string_view> known,
                const std::string& where, const std::string& path);

/// The dotted name of `key` inside `path`.
[[nodiscard]] std::string key_name(const std::string& path, std::string_view key);

/// Typed values; `name` is the dotted key for messages.
[[nodiscard]] long long get_integer(const nlohmann::json& v, long long min, long long max,
                                    const std::string& where, const std::string& name);
[[nodiscard]] std::uint64_t get_unsigned(const nlohmann::json& v, const std::string& where,
                                         const std::string& name);
[[nodiscard]] double get_double(const nlohmann::json& v, const std::string& where,
                                const std::string& name);
[[nodiscard]] bool get_bool(const nlohmann::json& v, const std::string& where,
                            const std::string& name);
[[nodiscard]] std::string get_string(const nlohmann::json& v, const std::string& where,
                                     const std::string& name);
[[nodiscard]] std::vector<int> get_int_list(const nlohmann::json& v, long long min, long long max,
                                            const std::string& where, const std::string& name);
[[nodiscard]] std::vector<double> get_double_list(const nlohmann::json& v, const std::string& where,
                                                  const std::string& name);
[[nodiscard]] std::vector<std::string> get_string_list(const nlohmann::json& v,
                                                       const std::string& where,
                                                       const std::string& name);

}  // namespace ngrc::json_read
