#include "ngrc/core/io.hpp"

#include <fmt/format.h>
#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "ngrc/core/error.hpp"

namespace ngrc {

void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw InputError("cannot write '" + path.string() + "': directory '" + dir.string() +
                     "' does not exist");
  }
  // rename() would replace a symlink, a device node or a fifo with a regular
  // file (and fail on a directory): only a new path or a regular file is ours.
  const fs::file_status existing = fs::symlink_status(path, ec);
  if (fs::exists(existing) && !fs::is_regular_file(existing)) {
    throw InputError(fmt::format("'{}' exists and is not a regular file", path.string()));
  }
  // Unique per process and call, so that threads writing beside each other
  // never share a temporary.
  static std::atomic<unsigned long> counter{0};
  const fs::path tmp =
      dir / fmt::format(".{}.tmp.{}.{}", path.filename().string(), getpid(), counter.fetch_add(1));
  try {
    {
      // A leftover of that name (a process with the same pid, killed) is
      // removed first, so the stream never writes through a symlink.
      fs::remove(tmp, ec);
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out)
        throw InputError("cannot write '" + path.string() + "': cannot create a file there");
      write(out);
      out.flush();
      if (!out) throw InputError("cannot write '" + path.string() + "': write failed");
    }
    fs::rename(tmp, path, ec);
    if (ec) throw InputError("cannot write '" + path.string() + "': " + ec.message());
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
}

std::string read_file(const std::filesystem::path& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (std::filesystem::is_directory(status)) {
    throw InputError("cannot read '" + path.string() + "': it is a directory");
  }
  if (std::filesystem::exists(status) && !std::filesystem::is_regular_file(status)) {
    // A device or a fifo (/dev/zero, /dev/stdin) could be read without end.
    throw InputError("cannot read '" + path.string() + "': not a regular file");
  }
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxInputFileBytes) {
    throw InputError(
        fmt::format("cannot read '{}': {} bytes, more than the {} an input file may have",
                    path.string(), size, kMaxInputFileBytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path.string() + "': no such file or not readable");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string format_double(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buf[32];
  const auto result = std::to_chars(buf, buf + sizeof(buf), value);
  return {buf, result.ptr};
}

std::string abbreviate(std::string_view text, std::size_t max_chars) {
  if (text.size() <= max_chars) return std::string(text);
  return std::string(text.substr(0, max_chars)) + "...";
}

double parse_finite_double(std::string_view text, std::string_view what) {
  auto fail = [&](std::string_view why) -> double {
    throw InputError(fmt::format("{}: '{}' {}", what, abbreviate(text), why));
  };
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  // from_chars takes a '-' but no '+': one '+' is allowed here, not "+-1".
  if (!text.empty() && *begin == '+') ++begin;
  if (begin == end || *begin == '+' || (begin != text.data() && *begin == '-')) {
    return fail("is not a number");
  }
  double value = 0.0;
  const auto result = std::from_chars(begin, end, value, std::chars_format::general);
  if (result.ec == std::errc::result_out_of_range && result.ptr == end) {
    return fail("is not a finite number");  // beyond the double range, e.g. 1e999
  }
  if (result.ec != std::errc() || result.ptr != end) return fail("is not a number");
  if (!std::isfinite(value)) return fail("is not a finite number");
  return value;
}

namespace {
// The digits-only check shared by both integer parsers: an optional '-' (if
// allowed), then at least one decimal digit and nothing else.
bool plain_integer_text(std::string_view text, bool allow_minus) {
  if (!text.empty() && text.front() == '-' && allow_minus) text.remove_prefix(1);
  return !text.empty() &&
         std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
}
}  // namespace

long long parse_integer(std::string_view text, std::string_view what, long long min,
                        long long max) {
  if (!plain_integer_text(text, true)) {
    throw InputError(fmt::format("{}: '{}' is not an integer", what, abbreviate(text)));
  }
  long long value = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  if (r.ec != std::errc() || value < min || value > max) {
    throw InputError(
        fmt::format("{}: must be in {}..{}, got {}", what, min, max, abbreviate(text)));
  }
  return value;
}

std::uint64_t parse_unsigned(std::string_view text, std::string_view what, std::uint64_t max) {
  if (!plain_integer_text(text, false)) {
    if (plain_integer_text(text, true)) {
      throw InputError(fmt::format("{}: must be in 0..{}, got {}", what, max, abbreviate(text)));
    }
    throw InputError(fmt::format("{}: '{}' is not an integer", what, abbreviate(text)));
  }
  std::uint64_t value = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  if (r.ec != std::errc() || value > max) {
    throw InputError(fmt::format("{}: must be in 0..{}, got {}", what, max, abbreviate(text)));
  }
  return value;
}

std::vector<std::string_view> split(std::string_view text, char sep) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = text.find(sep, start);
    parts.push_back(text.substr(start, end == std::string_view::npos ? text.npos : end - start));
    if (end == std::string_view::npos) return parts;
    start = end + 1;
  }
}

std::string_view trim(std::string_view text) {
  auto blank = [](char ch) { return ch == ' ' || ch == '\t' || ch == '\r'; };
  while (!text.empty() && blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && blank(text.back())) text.remove_suffix(1);
  return text;
}

std::string_view version() {
  return NGRC_VERSION;
}
std::string_view git_hash() {
  return NGRC_GIT_HASH;
}
std::string_view instruction_set() {
  constexpr std::string_view arch = NGRC_ARCH;
  return arch.empty() ? std::string_view("default") : arch;
}

}  // namespace ngrc
