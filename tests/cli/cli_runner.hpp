// Runs the CLI in-process (ngrc::cli::run) and captures its exit code and
// streams, for the tests of tests/cli/.
#pragma once

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"

namespace ngrc::test {

struct CliResult {
  int code = -1;
  std::string out;
  std::string err;
};

/// `ngrc ARGS...` in this process.
inline CliResult run_cli(const std::vector<std::string>& args) {
  std::vector<const char*> argv{"ngrc"};
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out;
  std::ostringstream err;
  CliResult r;
  r.code = ngrc::cli::run(static_cast<int>(argv.size()), argv.data(), out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

/// The whole content of a file ("" if it cannot be read).
inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace ngrc::test
