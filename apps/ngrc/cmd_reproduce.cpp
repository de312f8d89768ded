// `ngrc reproduce` and the pieces it shares with `ngrc run`: the progress bar
// (on stderr, only when stderr is a terminal), the Ctrl-C handler and the
// summary printed at the end.
#include <fmt/format.h>
#include <unistd.h>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <ostream>
#include <sstream>

#include "cli.hpp"
#include "cmd_reproduce.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "paper/reproduce.hpp"

namespace ngrc::cli {
namespace {

std::atomic<bool> g_interrupted{false};

extern "C" void on_sigint(int /*signal*/) {
  g_interrupted.store(true);
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

}  // namespace

std::string join_command_line(int argc, const char* const* argv) {
  std::string line;
  for (int i = 0; i < argc; ++i) {
    if (i > 0) line += ' ';
    line += argv[i];
  }
  return line;
}

int run_reproduction(ReproduceOptions options, Context& ctx) {
  // Ctrl-C sets the flag; the engine stops, nothing is left behind.
  g_interrupted.store(false);
  options.cancel = &g_interrupted;
  const auto previous = std::signal(SIGINT, on_sigint);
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
  ReproduceResult result;
  try {
    result = reproduce(options);
  } catch (...) {
    std::signal(SIGINT, previous);
    throw;
  }
  std::signal(SIGINT, previous);
  if (result.outcome == RunOutcome::cancelled) {
    ctx.err << "ngrc: interrupted; no results were written (" << options.out.string()
            << " is unchanged)\n";
    return 130;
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
    int trials = 0;
    std::uint64_t seed = 0;
    bool have_seed = false;
    int threads = 0;
    std::string only;
    bool no_alternatives = false;
    bool no_render = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--out", args->out, "results folder")->capture_default_str();
  cmd->add_option("--trials", args->trials, "trials per point for fig3, fig7, fig8 (paper: 100)");
  cmd->add_option("--seed", args->seed, "master seed (default: 1, each experiment's own)");
  cmd->add_option("--threads", args->threads, "worker threads (0: all cores)")
      ->capture_default_str();
  cmd->add_option("--only", args->only, "comma-separated figures, e.g. fig3,fig7");
  cmd->add_flag("--no-alternatives", args->no_alternatives,
                "skip the alternative readings (faster; the report then lacks them)");
  cmd->add_flag("--no-render", args->no_render, "write gnuplot scripts but do not run gnuplot");
  cmd->callback([&ctx, cmd, args, &app] {
    ctx.action = [&ctx, cmd, args, &app] {
      ReproduceOptions options;
      options.out = args->out;
      if (cmd->count("--trials") > 0) options.trials = args->trials;
      if (cmd->count("--seed") > 0) options.seed = args->seed;
      options.threads = args->threads;
      options.only = split_list(args->only);
      options.alternatives = !args->no_alternatives;
      options.render = !args->no_render;
      options.command_line = "ngrc reproduce";
      for (const auto& o : cmd->get_options()) {
        if (o->get_name() == "--help" || o->count() == 0) continue;
        options.command_line += " " + o->get_name();
        if (o->get_expected_min() > 0) options.command_line += " " + o->as<std::string>();
      }
      (void)app;
      return run_reproduction(std::move(options), ctx);
    };
  });
}

}  // namespace ngrc::cli
