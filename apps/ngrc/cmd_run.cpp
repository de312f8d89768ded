// `ngrc run FILE.toml`: one experiment from a configuration file.
#include "cli.hpp"
#include "cmd_reproduce.hpp"
#include "ngrc/experiments/experiment_config.hpp"

namespace ngrc::cli {

void add_run_command(CLI::App& app, Context& ctx) {
  auto* cmd = app.add_subcommand(
      "run",
      "Run one experiment from a TOML file (see apps/paper/figures/*.toml) and write its CSV, figure, "
      "report.md, report.json and run.json into DIR (default ./run-<file stem>)");
  struct Args {
    std::string file;
    std::string out;
    int threads = 0;
    std::uint64_t seed = 0;
    int trials = 0;
    std::vector<std::string> sets;
    bool no_render = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("file", args->file, "experiment configuration (TOML)")->required();
  cmd->add_option("--out", args->out, "results folder (default ./run-<file stem>)");
  cmd->add_option("--threads", args->threads, "worker threads (0: all cores)")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "overrides the file's seed");
  cmd->add_option("--trials", args->trials, "overrides the file's trials (fig3, fig7, fig8)");
  cmd->add_option("--set", args->sets,
                  "override a setting, key=value in TOML syntax (e.g. --set k_step=0.05 --set "
                  "plant.parameters.a=1.3); repeatable");
  cmd->add_flag("--no-render", args->no_render, "write gnuplot scripts but do not run gnuplot");
  cmd->callback([&ctx, cmd, args] {
    ctx.action = [&ctx, cmd, args] {
      ExperimentConfig config = load_experiment_config(args->file);
      for (const auto& s : args->sets) apply_override(config, s, "--set");
      ReproduceOptions options;
      options.experiments.push_back(std::move(config));
      options.out =
          args->out.empty()
              ? std::filesystem::path("run-" + std::filesystem::path(args->file).stem().string())
              : std::filesystem::path(args->out);
      if (cmd->count("--seed") > 0) options.seed = args->seed;
      if (cmd->count("--trials") > 0) options.trials = args->trials;
      options.threads = args->threads;
      options.render = !args->no_render;
      options.alternatives = false;
      options.command_line = "ngrc run " + args->file;
      for (const auto& s : args->sets) options.command_line += " --set '" + s + "'";
      if (options.seed) options.command_line += " --seed " + std::to_string(*options.seed);
      if (options.trials) options.command_line += " --trials " + std::to_string(*options.trials);
      return run_reproduction(std::move(options), ctx);
    };
  });
}

}  // namespace ngrc::cli
