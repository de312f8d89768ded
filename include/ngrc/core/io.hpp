// File output that never leaves a half-written file behind: data are written
// to a temporary file beside the target, flushed, then renamed over it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace ngrc {

/// Calls `write` with a stream on a temporary file beside `path`, then renames
/// it to `path`. If `write` throws or the stream fails, the temporary file is
/// removed and `path` is left as it was. Throws InputError naming the path,
/// also when `path` exists and is not a regular file (a symlink, directory,
/// device or fifo is never replaced: "'PATH' exists and is not a regular file").
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write);

/// The largest input file read_file accepts (1 GiB).
inline constexpr std::uintmax_t kMaxInputFileBytes = std::uintmax_t{1} << 30;

/// The whole content of a regular file of at most kMaxInputFileBytes; throws
/// InputError naming it if it is missing, unreadable, a directory, a device or
/// a fifo, or too large.
[[nodiscard]] std::string read_file(const std::filesystem::path& path);

/// Shortest decimal text that reads back to the same double ("round-trip
/// exact"); "nan", "inf", "-inf" for non-finite values.
[[nodiscard]] std::string format_double(double value);

/// Parses a finite double from the whole of `text` (decimal or scientific,
/// one optional leading sign; no spaces, hex, "+-1", inf or nan); throws
/// InputError "WHAT: 'TEXT' is not a number" or "... is not a finite number",
/// with `what` (e.g. "--gain") naming the source.
[[nodiscard]] double parse_finite_double(std::string_view text, std::string_view what);

/// Parses a decimal integer in [min, max] from the whole of `text`: an
/// optional '-' then digits only (no '+', spaces, hex, exponent or fraction).
/// The range is checked on the exact value, before any narrowing. Throws
/// InputError "WHAT: 'TEXT' is not an integer" or
/// "WHAT: must be in MIN..MAX, got TEXT".
[[nodiscard]] long long parse_integer(std::string_view text, std::string_view what, long long min,
                                      long long max);

/// As parse_integer, for unsigned 64-bit values such as seeds (0..max); a
/// leading '-' is refused.
[[nodiscard]] std::uint64_t parse_unsigned(
    std::string_view text, std::string_view what,
    std::uint64_t max = std::numeric_limits<std::uint64_t>::max());

/// `text` cut to at most `max_chars` characters, with "..." appended if it was
/// cut: for echoing user input in messages without flooding them.
[[nodiscard]] std::string abbreviate(std::string_view text, std::size_t max_chars = 60);

/// The pieces of `text` between occurrences of `sep` (an empty text gives one
/// empty piece). The one splitter of ngrc; pieces are not trimmed.
[[nodiscard]] std::vector<std::string_view> split(std::string_view text, char sep);

/// `text` without leading and trailing spaces, tabs and carriage returns.
[[nodiscard]] std::string_view trim(std::string_view text);

/// The version string and git hash compiled into the library.
[[nodiscard]] std::string_view version();
[[nodiscard]] std::string_view git_hash();
/// The instruction set the library was built for: the NGRC_ARCH it was
/// configured with (passed as -march=), or "default" (the compiler's).
[[nodiscard]] std::string_view instruction_set();

}  // namespace ngrc
