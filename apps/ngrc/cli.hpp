// The ngrc command-line tool: one CLI11 subcommand per job, each a thin shell
// over library calls. run() is the whole program, callable from tests.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <iosfwd>

namespace ngrc::cli {

/// Where a subcommand writes: machine-readable output to `out`, messages to
/// `err`. `action` is set by the chosen subcommand and returns the exit code.
struct Context {
  std::ostream& out;
  std::ostream& err;
  std::function<int()> action;
};

/// Runs the tool; returns the process exit code: 0 ok (a control run that
/// diverged is a result, reported by its status, and also exits 0), 1 bad
/// input or a failure such as rank-deficient training ("ngrc: error: ..." on
/// `err`), 2 a bad command line (unknown flag, missing required flag).
int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

// One registration function per subcommand (one file each: cmd_<name>.cpp).
// Each adds its CLI11 subcommand to `app`; the subcommand's callback sets
// ctx.action, which run() calls after parsing, catching ngrc::InputError.
void add_orbits_command(CLI::App& app, Context& ctx);
void add_train_command(CLI::App& app, Context& ctx);
void add_control_command(CLI::App& app, Context& ctx);
void add_reproduce_command(CLI::App& app, Context& ctx);
void add_run_command(CLI::App& app, Context& ctx);

}  // namespace ngrc::cli
