// File output that never leaves a half-written file behind: data are written
// to a temporary file beside the target, flushed, then renamed over it.
#pragma once

#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

namespace ngrc {

/// Calls `write` with a stream on a temporary file beside `path`, then renames
/// it to `path`. If `write` throws or the stream fails, the temporary file is
/// removed and `path` is left as it was. Throws InputError naming the path.
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write);

/// The whole content of a file; throws InputError naming it if unreadable.
[[nodiscard]] std::string read_file(const std::filesystem::path& path);

/// Shortest decimal text that reads back to the same double ("round-trip
/// exact"); "nan", "inf", "-inf" for non-finite values.
[[nodiscard]] std::string format_double(double value);

/// Parses a finite double from the whole of `text`; throws InputError with
/// `what` (e.g. "--gain") and the text if it is malformed, NaN or inf.
[[nodiscard]] double parse_finite_double(std::string_view text, std::string_view what);

/// The pieces of `text` between occurrences of `sep` (an empty text gives one
/// empty piece).
[[nodiscard]] std::vector<std::string_view> split(std::string_view text, char sep);

/// `text` without leading and trailing spaces, tabs and carriage returns.
[[nodiscard]] std::string_view trim(std::string_view text);

/// The version string and git hash compiled into the library.
[[nodiscard]] std::string_view version();
[[nodiscard]] std::string_view git_hash();

}  // namespace ngrc
