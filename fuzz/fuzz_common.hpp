// Shared pieces of the libFuzzer harnesses.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "ngrc/core/error.hpp"

namespace ngrc_fuzz {

/// The fuzzer's input as text.
inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// A broken invariant: printed, then abort() so libFuzzer records the input.
[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "ngrc fuzz finding: %s\n", what.c_str());
  std::abort();
}

/// Runs `f`; an ngrc::InputError is the expected answer to bad input, any
/// other exception escapes to libFuzzer, which reports it as a crash.
/// Returns true if `f` returned normally.
template <class F>
bool accepts(F&& f) {
  try {
    f();
    return true;
  } catch (const ngrc::InputError&) {
    return false;
  }
}

/// A file path private to this process (for APIs that read files), in
/// $TMPDIR or /tmp. Removed at exit.
class TempFile {
 public:
  explicit TempFile(std::string_view name) {
    const char* dir = std::getenv("TMPDIR");
    path_ = std::filesystem::path(dir != nullptr && *dir != '\0' ? dir : "/tmp") /
            ("ngrc-fuzz-" + std::to_string(::getpid()) + "-" + std::string(name));
  }
  ~TempFile() {
    std::error_code ignored;
    std::filesystem::remove(path_, ignored);
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;

  /// Replaces the file's content with `text` and returns its path.
  const std::filesystem::path& write(std::string_view text) {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) finding("cannot write the temporary file " + path_.string());
    return path_;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace ngrc_fuzz
