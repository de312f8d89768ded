// The ngrc command-line tool: one CLI11 subcommand per job, each a thin shell
// over library calls. run() is the whole program, callable from tests.
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <functional>
#include <iosfwd>
#include <string>

namespace ngrc::cli {

/// Where a subcommand writes: machine-readable output to `out`, messages to
/// `err`. `action` is set by the chosen subcommand and returns the exit code.
struct Context {
  std::ostream& out;
  std::ostream& err;
  std::function<int()> action;
  /// The command as typed, shell-quoted (see shell_command_line): what a
  /// results folder records as the command that reproduces it.
  std::string command_line;
  /// Set by a subcommand whose action polls `cancel` (reproduce, run). While
  /// such an action runs, run() handles SIGINT and SIGTERM by setting the
  /// flag (a second signal ends the process at once); other actions keep the
  /// default handlers, so Ctrl-C stops `train` or `control` immediately.
  bool cancellable = false;
  const std::atomic<bool>* cancel = nullptr;
  /// 128 + the signal caught (130 for SIGINT, 143 for SIGTERM): the exit code
  /// of an action that stopped because `cancel` was set.
  [[nodiscard]] int interrupted_exit_code() const;
};

/// "ngrc" followed by argv[1..] quoted for a POSIX shell where needed, e.g.
///   ngrc run fig2.toml --set 'plant.parameters.a=1.3' --out 'my results'
[[nodiscard]] std::string shell_command_line(int argc, const char* const* argv);

/// Runs the tool; returns the process exit code: 0 ok (a control run that
/// diverged is a result, reported by its status, and also exits 0), 1 bad
/// input, including a flag value refused by its validator, or a failure such
/// as rank-deficient training ("ngrc: error: ..." on `err`), 2 a bad command
/// line (unknown flag, missing required flag), 128 + signal for a reproduce or
/// run stopped by SIGINT or SIGTERM (its output folder left as it was).
int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

// One registration function per subcommand (one file each: cmd_<name>.cpp).
// Each adds its CLI11 subcommand to `app`; the subcommand's callback sets
// ctx.action, which run() calls after parsing, catching ngrc::InputError.
void add_plants_command(CLI::App& app, Context& ctx);
void add_orbits_command(CLI::App& app, Context& ctx);
void add_train_command(CLI::App& app, Context& ctx);
void add_control_command(CLI::App& app, Context& ctx);
void add_reproduce_command(CLI::App& app, Context& ctx);
void add_run_command(CLI::App& app, Context& ctx);
void add_forecast_command(CLI::App& app, Context& ctx);
void add_simulate_command(CLI::App& app, Context& ctx);
void add_serve_command(CLI::App& app, Context& ctx);
void add_export_command(CLI::App& app, Context& ctx);

}  // namespace ngrc::cli
