// Shared by `ngrc reproduce` and `ngrc run`.
#pragma once

#include <optional>
#include <string>

#include "cli.hpp"
#include "common_options.hpp"
#include "paper/reproduce.hpp"

namespace ngrc::cli {

/// --threads N, 0..kMaxThreads (0: all hardware threads).
CLI::Option* add_threads_option(CLI::App& cmd, int& threads);
/// --trials N, 1..kMaxTrials (experiments.hpp); unset unless given.
CLI::Option* add_trials_option(CLI::App& cmd, std::optional<int>& trials, const std::string& help);

/// Runs `options` with ctx.cancel (SIGINT, SIGTERM) and, on a terminal, a
/// progress bar; records ctx.command_line in run.json; prints the claims on
/// ctx.out. Returns the exit code (128 + signal if interrupted). The
/// subcommand must set ctx.cancellable.
int run_reproduction(ReproduceOptions options, Context& ctx);

}  // namespace ngrc::cli
