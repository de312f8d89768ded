// `ngrc run FILE.toml`: one experiment from a configuration file.
#include <filesystem>
#include <memory>
#include <optional>

#include "cli.hpp"
#include "cmd_reproduce.hpp"
#include "common_options.hpp"
#include "ngrc/experiments/experiment_config.hpp"

namespace ngrc::cli {

void add_run_command(CLI::App& app, Context& ctx) {
  auto* cmd = app.add_subcommand(
      "run",
      "Run one experiment from a TOML file (kind = attractor, prediction_sweep, control_task, "
      "noise_sweep or forecast; the paper's figures are in apps/paper/figures/*.toml, the 2021 "
      "NG-RC Lorenz63 forecast in examples/experiments/lorenz63-forecast.toml) and write its CSV, "
      "figure, report.md, report.json and run.json into DIR (default ./run-<file stem>)");
  struct Args {
    std::string file;
    std::string out;
    int threads = 0;
    std::uint64_t seed = 1;
    std::optional<int> trials;
    std::vector<std::string> sets;
    bool no_render = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("file", args->file, "experiment configuration (TOML)")
      ->required()
      ->check(non_empty());
  cmd->add_option("--out", args->out, "results folder (default ./run-<file stem>)")
      ->type_name("DIR")
      ->check(non_empty());
  add_threads_option(*cmd, args->threads);
  add_seed(*cmd, "--seed", args->seed, "overrides the file's seed")
      ->default_str("")
      ->type_name("S");
  add_trials_option(*cmd, args->trials,
                    "overrides the file's trials (prediction_sweep and noise_sweep kinds)");
  cmd->add_option("--set", args->sets,
                  "override a setting, key=value in TOML syntax (e.g. --set k_step=0.05 --set "
                  "plant.parameters.a=1.3); repeatable")
      ->type_name("KEY=VALUE");
  cmd->add_flag("--no-render", args->no_render, "write gnuplot scripts but do not run gnuplot");
  cmd->callback([&ctx, cmd, args] {
    ctx.cancellable = true;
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
      options.trials = args->trials;
      options.threads = args->threads;
      options.render = !args->no_render;
      options.alternatives = false;
      return run_reproduction(std::move(options), ctx);
    };
  });
}

}  // namespace ngrc::cli
