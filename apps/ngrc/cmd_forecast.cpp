// ngrc forecast: train an autonomous NG-RC model on an uncontrolled plant's
// trajectory, run it on its own predictions from the end of training and
// report the NRMSE over a horizon (forecast.hpp), with a plot of forecast
// against truth. The flags fill a one-trial forecast experiment
// (experiments.hpp), so the command and `ngrc run` compute the same thing.
#include <fmt/format.h>

#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>

#include "cli.hpp"
#include "common_options.hpp"
#include "ngrc/core/csv.hpp"
#include "ngrc/core/forecast.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/output_folder.hpp"
#include "ngrc/experiments/experiment_config.hpp"
#include "ngrc/experiments/experiments.hpp"
#include "paper/figure_data.hpp"
#include "paper/plot.hpp"

namespace ngrc::cli {
namespace {

struct ForecastFlags {
  PlantFlags plant;
  FeatureFlags features;
  ForecastConfig config;  ///< the numbers the flags set directly
  std::string start;
  std::string out;
  bool no_render = false;
  bool json = false;
};

// The flag behind each key of the experiment, for error messages.
std::string flag_of(std::string_view key) {
  static const std::map<std::string, std::string, std::less<>> flags{
      {"warmup_time", "--warmup-time"},
      {"trial_spacing_time", "--warmup-time"},
      {"horizon_time", "--horizon-time"},
      {"training.points", "--points"},
      {"training.alpha", "--alpha"},
      {"training.validation_time", "--validation-time"},
      {"start", "--start"},
      {"divergence_bound", "--divergence-bound"},
      {"trials", "--warmup-time"}};
  if (const auto it = flags.find(key); it != flags.end()) return it->second;
  if (key.starts_with("training.alpha[")) return "--alpha";
  if (key.starts_with("plant")) return "--plant/--param";
  if (key.starts_with("features")) return "the feature flags";
  return std::string(key);
}

nlohmann::json trial_json(const ForecastResult& r, const std::vector<std::string>& names) {
  std::vector<std::string> outputs;
  for (int q : r.outputs) outputs.push_back(names[static_cast<std::size_t>(q)]);
  return {{"status", std::string(enum_name(r.status))},
          {"message", r.message},
          {"nrmse", r.nrmse ? nlohmann::json(*r.nrmse) : nlohmann::json(nullptr)},
          {"train_nrmse", r.train_nrmse ? nlohmann::json(*r.train_nrmse) : nlohmann::json(nullptr)},
          {"diverged_at", r.diverged_at ? nlohmann::json(*r.diverged_at) : nlohmann::json(nullptr)},
          {"variance", r.variance},
          {"outputs", outputs},
          {"start_index", r.start_index},
          {"fit", r.fit.brief_report()}};
}

int run_forecast_command(const ForecastFlags& flags, Context& ctx) {
  const auto plant = flags.plant.make();
  ForecastConfig config = flags.config;
  const PlantSpec spec = flags.plant.spec();
  config.plant.name = spec.name;
  (spec.continuous_time ? config.plant.flow : config.plant.map) = spec.equations;
  config.plant.parameters = spec.parameters;
  config.features = flags.features.resolve(*plant);
  // Every observed component is predicted unless --outputs says otherwise.
  if (flags.features.outputs.empty()) config.features.outputs = config.features.observed;
  config.start = flags.start;
  config.validate([](std::string_view key) { return flag_of(key); });

  std::optional<OutputFolder> folder;
  if (!flags.out.empty()) folder.emplace(flags.out, "--out");

  const ForecastExperimentResult result = run_forecast_experiment(config);
  if (!result.ok()) throw InputError(result.message);
  const ForecastResult& r = result.trials.front();
  const auto names = plant->state_names();
  nlohmann::json summary = trial_json(r, names);
  summary.update(nlohmann::json{
      {"format", "ngrc-forecast-summary"},
      {"version", 1},
      {"ngrc_version", std::string(version())},
      {"git_hash", std::string(git_hash())},
      {"plant", describe_plant(*plant)},
      {"dt", result.dt},
      {"warmup_steps", result.warmup_steps.front()},
      {"train_points", config.training.points},
      {"horizon_steps", result.horizon_steps},
      {"alpha",
       result.selection
           ? config.training.alpha[static_cast<std::size_t>(result.selection->chosen.front())]
           : config.training.alpha.front()},
      {"features", r.model ? r.model->feature_names() : std::vector<std::string>{}},
  });
  if (result.alphas.size() > 1 || result.selection) {
    // Every alpha's forecast of the one trial, and its validation score.
    nlohmann::json alphas = nlohmann::json::array();
    for (std::size_t a = 0; a < result.alphas.size(); ++a) {
      nlohmann::json j = trial_json(result.alphas[a].trials.front(), names);
      j["alpha"] = result.alphas[a].alpha;
      if (result.selection) {
        const auto& v = result.selection->validation_nrmse.front()[a];
        j["validation_nrmse"] = v ? nlohmann::json(*v) : nlohmann::json(nullptr);
      }
      alphas.push_back(std::move(j));
    }
    summary["alphas"] = std::move(alphas);
    if (result.selection) {
      summary["validation_steps"] = result.selection->validation_steps;
      summary["validation_start_index"] = result.selection->validation_start.front();
    }
  }
  if (folder) {
    write_file_atomically(folder->file("forecast.csv"),
                          [&](std::ostream& o) { write_forecast_csv(o, config, result); });
    write_file_atomically(folder->file("summary.json"),
                          [&](std::ostream& o) { o << summary.dump(2) << "\n"; });
    const nlohmann::json run{{"format", "ngrc-run"},
                             {"version", std::string(version())},
                             {"git_hash", std::string(git_hash())},
                             {"instruction_set", std::string(instruction_set())},
                             {"command_line", ctx.command_line},
                             {"config", config_to_json(config)}};
    write_file_atomically(folder->file("run.json"),
                          [&](std::ostream& o) { o << run.dump(2) << "\n"; });
    PlotOptions plot;
    plot.render = !flags.no_render;
    const PlotOutcome outcome =
        write_figure(folder->path(), "forecast", figure_script("forecast", config, result), plot);
    if (!outcome.warning.empty()) ctx.err << "ngrc: warning: " << outcome.warning << "\n";
    folder->commit();
  }
  if (flags.json) {
    ctx.out << summary.dump(2) << "\n";
  } else {
    ctx.err << fmt::format(
        "ngrc: forecast {} ({} training points after {} warm-up steps, dt = {}, alpha = {}{}): "
        "{}; NRMSE over {} points: {}; training NRMSE {}\n",
        describe_plant(*plant), config.training.points, result.warmup_steps.front(),
        format_double(result.dt), format_double(summary["alpha"].get<double>()),
        result.selection
            ? fmt::format(" chosen on a {}-point validation forecast among {}",
                          result.selection->validation_steps, config.training.alpha.size())
            : "",
        enum_name(r.status), result.horizon_steps,
        r.nrmse ? fmt::format("{:.4g}", *r.nrmse)
                : fmt::format("none (diverged at step {})", r.diverged_at.value_or(0)),
        r.train_nrmse ? fmt::format("{:.3g}", *r.train_nrmse) : "n/a");
  }
  if (folder) {
    ctx.err << fmt::format("ngrc: wrote {}/forecast.csv, summary.json, run.json, forecast.gp\n",
                           flags.out);
  }
  return 0;
}

}  // namespace

void add_forecast_command(CLI::App& app, Context& ctx) {
  auto flags = std::make_shared<ForecastFlags>();
  CLI::App* cmd = app.add_subcommand(
      "forecast",
      "Train an autonomous NG-RC model on an uncontrolled plant's trajectory and forecast from "
      "the end of training; report the NRMSE over a horizon.");
  cmd->footer(
      "One trajectory with u = 0 from --start (or a random start in the sampling region, "
      "--seed):\na warm-up, --points training samples, then the model runs on its own "
      "predictions.\nTimes are in the plant's unit (its parameter dt; iterations for a map) and "
      "become steps as\nround(time / dt). NRMSE = sqrt(mean squared error over the horizon's "
      "points, its start\nincluded, and the predicted components / the pooled variance of "
      "those components over the\nwhole trajectory), as in Gauthier et al. 2021's scripts. The "
      "2021 Lorenz63 task:\n  ngrc forecast --plant lorenz63 --param dt=0.025 --start "
      "17.67715816276679,12.931379185960404,43.91404334248268 \\\n    --points 400 "
      "--warmup-time 5 --horizon-time 1.104 --taps 2 --increment --alpha 2.5e-6 --out DIR\n"
      "Output: --out DIR writes forecast.csv (trial,step,time,<x>,<x>_forecast,...), "
      "summary.json,\nrun.json and forecast.gp (+ .png/.svg unless --no-render) as one unit. A "
      "diverged forecast is\nthe status \"diverged\" (exit 0); bad input exits 1.");
  flags->plant.add(*cmd, false);  // no --box-lower/--box-upper here
  flags->features.add(*cmd);
  ForecastConfig& c = flags->config;
  c.trials = 1;
  add_int(*cmd, "--points", c.training.points, Number::integer(1, kMaxTrainPoints),
          "M_train: training samples")
      ->type_name("M");
  add_reals(*cmd, "--alpha", c.training.alpha, Number::real(kNonNegative),
            "ridge parameter alpha, or a comma-separated list (the first is reported unless "
            "--validation-time chooses)")
      ->type_name("ALPHA[,...]");
  add_real(*cmd, "--validation-time", c.training.validation_time, Number::real(kNonNegative),
           "> 0: choose alpha by a forecast over this time inside the training window")
      ->type_name("T");
  add_real(*cmd, "--warmup-time", c.warmup_time, Number::real(kNonNegative),
           "time before the first training target")
      ->type_name("T");
  add_real(*cmd, "--horizon-time", c.horizon_time, Number::real(kPositive),
           "the NRMSE horizon from the end of training (its start included)")
      ->type_name("T");
  add_real(*cmd, "--divergence-bound", c.divergence_bound, Number::real(kPositive),
           "a forecast component beyond this (or non-finite) ends it as diverged")
      ->type_name("B");
  cmd->add_option("--start", flags->start,
                  "X_0: comma-separated values or fixed:N (default: random in the sampling "
                  "region, from --seed)")
      ->type_name("V1,V2,...");
  add_seed(*cmd, "--seed", c.seed, "seed of the random start")->type_name("S");
  cmd->add_option("--out", flags->out, "write the results folder DIR (as one unit)")
      ->type_name("DIR")
      ->check(non_empty());
  cmd->add_flag("--no-render", flags->no_render, "write the gnuplot script but do not run gnuplot");
  cmd->add_flag("--json", flags->json, "print the summary as JSON on stdout");
  cmd->callback(
      [flags, &ctx] { ctx.action = [flags, &ctx] { return run_forecast_command(*flags, ctx); }; });
}

}  // namespace ngrc::cli
