// Shared by `ngrc reproduce` and `ngrc run`.
#pragma once

#include <string>

#include "cli.hpp"
#include "paper/reproduce.hpp"

namespace ngrc::cli {

/// Runs `options` with a Ctrl-C handler and, on a terminal, a progress bar;
/// prints the claims on ctx.out. Returns the exit code (130 if interrupted).
int run_reproduction(ReproduceOptions options, Context& ctx);

}  // namespace ngrc::cli
