// `ngrc reproduce` and the pieces it shares with `ngrc run`: the progress bar
// (on stderr, only when stderr is a terminal), the cancel flag (set by SIGINT
// or SIGTERM, see cli.cpp) and the summary printed at the end.
#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <ostream>

#include "cli.hpp"
#include "cmd_reproduce.hpp"
#include "common_options.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/experiments/experiments.hpp"
#include "paper/reproduce.hpp"

namespace ngrc::cli {

CLI::Option* add_threads_option(CLI::App& cmd, int& threads) {
  return add_int(cmd, "--threads", threads, Number::integer(0, kMaxThreads),
                 "worker threads (0: all hardware threads)")
      ->type_name("N");
}

CLI::Option* add_trials_option(CLI::App& cmd, std::optional<int>& trials, const std::string& help) {
  const Number number = Number::integer(1, kMaxTrials);
  return cmd
      .add_option_function<std::string>(
          "--trials",
          [&trials, number](const std::string& text) {
            trials = static_cast<int>(number.to_integer(text, "--trials"));
          },
          help + " (" + number.describe() + ")")
      ->check(number.validator())
      ->type_name("N");
}

int run_reproduction(ReproduceOptions options, Context& ctx) {
  // SIGINT/SIGTERM set ctx.cancel; the engine stops, nothing is left behind.
  options.cancel = ctx.cancel;
  options.command_line = ctx.command_line;
  const bool tty = isatty(fileno(stderr)) != 0;
  if (tty) {
    options.progress = [](std::string_view label, std::size_t done, std::size_t total) {
      constexpr int kWidth = 30;
      const int filled = total > 0 ? static_cast<int>(kWidth * done / total) : kWidth;
      std::fprintf(stderr, "\r%-14.*s [%s%s] %3d%%", static_cast<int>(label.size()), label.data(),
                   std::string(static_cast<std::size_t>(filled), '#').c_str(),
                   std::string(static_cast<std::size_t>(kWidth - filled), ' ').c_str(),
                   total > 0 ? static_cast<int>(100 * done / total) : 100);
      if (done == total) std::fprintf(stderr, "\n");
      std::fflush(stderr);
    };
  }
  const ReproduceResult result = reproduce(options);
  if (result.outcome == RunOutcome::cancelled) {
    ctx.err << "ngrc: interrupted; no results were written (" << options.out.string()
            << " is unchanged)\n";
    return ctx.interrupted_exit_code();
  }
  for (const auto& w : result.warnings) ctx.err << "ngrc: warning: " << w << "\n";
  ctx.err << fmt::format("ngrc: wrote {} ({:.2f} s compute, {:.2f} s plotting)\n",
                         result.out.string(), result.compute_seconds, result.plot_seconds);
  ctx.out << fmt::format("{:<34} {:>12} {:>22} {:>8}\n", "claim", "paper", "measured", "ratio");
  for (const auto& c : result.claims) {
    const std::string measured = c.std_error
                                     ? fmt::format("{:.3g} ± {:.2g}", c.measured, *c.std_error)
                                     : fmt::format("{:.4g}", c.measured);
    ctx.out << fmt::format("{:<34} {:>12.4g} {:>22} {:>8.3g}\n", c.id, c.paper, measured,
                           c.paper != 0.0 ? c.measured / c.paper : std::nan(""));
  }
  return 0;
}

void add_reproduce_command(CLI::App& app, Context& ctx) {
  auto* cmd = app.add_subcommand(
      "reproduce",
      "Run every experiment of the paper (Figs. 2-8) at its settings and write CSVs, gnuplot "
      "scripts, PNG/SVG figures, report.md, report.json and run.json into DIR (replaced "
      "atomically when the run completes)");
  struct Args {
    std::string out = "results";
    std::optional<int> trials;
    std::uint64_t seed = 1;
    int threads = 0;
    std::vector<std::string> only;
    bool no_alternatives = false;
    bool no_render = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--out", args->out, "results folder")
      ->type_name("DIR")
      ->capture_default_str()
      ->check(non_empty());
  add_trials_option(*cmd, args->trials, "trials per point for fig3, fig7, fig8 (paper: 100)");
  CLI::Option* seed =
      add_seed(*cmd, "--seed", args->seed, "master seed (default: each experiment's own, 1)");
  seed->type_name("S");
  seed->default_str("");
  add_threads_option(*cmd, args->threads);
  cmd->add_option_function<std::string>(
         "--only",
         [args](const std::string& text) {
           args->only.clear();
           for (auto name : split(text, ',')) args->only.emplace_back(trim(name));
         },
         "comma-separated figures, e.g. fig3,fig7 (default: all)")
      ->type_name("LIST")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            for (auto name : split(text, ',')) {
              if (trim(name).empty()) {
                return fmt::format("'{}' has an empty figure name (give e.g. fig3,fig7)",
                                   abbreviate(text));
              }
            }
            return {};
          },
          "", "figure list"));
  cmd->add_flag("--no-alternatives", args->no_alternatives,
                "skip the alternative readings (faster; the report then lacks them)");
  cmd->add_flag("--no-render", args->no_render, "write gnuplot scripts but do not run gnuplot");
  cmd->callback([&ctx, cmd, args] {
    ctx.cancellable = true;
    ctx.action = [&ctx, cmd, args] {
      ReproduceOptions options;
      options.out = args->out;
      options.trials = args->trials;
      if (cmd->count("--seed") > 0) options.seed = args->seed;
      options.threads = args->threads;
      options.only = args->only;
      options.alternatives = !args->no_alternatives;
      options.render = !args->no_render;
      return run_reproduction(std::move(options), ctx);
    };
  });
}

}  // namespace ngrc::cli
