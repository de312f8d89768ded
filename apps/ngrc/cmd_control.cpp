// ngrc control: train (or load) a model and run one closed-loop task with the
// control law of Eq. 8 (controller.hpp, closed_loop.hpp), optionally through
// actuator limits (--u-min/--u-max/--u-rate, actuator_limits.hpp).
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>

#include "cli.hpp"
#include "common_options.hpp"
#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/closed_loop_io.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/csv.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/output_folder.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/experiments/target_syntax.hpp"

namespace ngrc::cli {

namespace {

// Streams derived from --seed (the training data use --seed itself, so that
// `train --seed S` and `control --seed S` learn the same model).
constexpr std::uint64_t kProcessNoiseStream = 1;
constexpr std::uint64_t kModelErrorStream = 2;

struct ControlFlags {
  PlantFlags plant;
  FeatureFlags features;
  TrainFlags train;
  ActuatorFlags actuator;
  std::string model;
  std::string target;
  std::string x0;
  std::string start = "fixed:1";
  std::string gain;
  ClosedLoopOptions loop;  ///< steps, divergence_bound, history (noise: below)
  std::vector<double> noise;
  double model_error = 0.0;
  bool model_error_keep_wu = false;
  std::string out;
  bool json = false;
  CLI::Option* x0_option = nullptr;
};

nlohmann::json matrix_json(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

int run_control(const ControlFlags& flags, Context& ctx) {
  // --- The plant and the features: from the model file, or from the flags.
  const std::uint64_t seed = flags.train.seed();
  std::unique_ptr<Plant> plant;
  std::optional<Model> learned;
  std::optional<TrainOptions> train_options;
  std::string model_source = "trained";
  if (!flags.model.empty()) {
    const std::string where = fmt::format("--model '{}'", flags.model);
    learned.emplace(Model::load(flags.model));
    plant = flags.plant.make_for(*learned, where);
    with_context(where, [&] { learned->check_compatible(*plant); });
    model_source = flags.model;
  } else {
    plant = flags.plant.make();
    train_options = flags.train.resolve(*plant, flags.features.resolve(*plant));
  }
  const FeatureSpec& spec = learned ? learned->spec() : train_options->features;

  // --- Everything else the run needs, checked before any work is done.
  ClosedLoopOptions loop = flags.loop;
  if (!flags.noise.empty()) loop.process_noise = expand_sigmas(flags.noise, *plant, "--noise");
  loop.seed = derive_seed(seed, {kProcessNoiseStream});
  loop.limits = flags.actuator.resolve(plant->control_dim());
  loop.validate(*plant);
  const ControlMetrics metrics;
  const std::uint64_t model_error_seed = derive_seed(seed, {kModelErrorStream});

  const bool from_x0 = flags.x0_option->count() > 0;
  const std::string start_text = from_x0 ? flags.x0 : flags.start;
  OrbitCatalog orbits(*plant);  // one orbit search per period for both
  const Eigen::VectorXd x0 = parse_state(start_text, orbits, from_x0 ? "--x0" : "--start");
  const DesiredTrajectory target = parse_target(flags.target, orbits, spec, "--target");
  const Eigen::MatrixXd gain = parse_gain(flags.gain, spec.output_dim(), "--gain");

  // The results folder is checked (and its temporary made) before the work,
  // so that an --out that would be refused costs no training.
  std::optional<OutputFolder> folder;
  if (!flags.out.empty()) folder.emplace(flags.out, "--out");

  // --- Train (Sec. VI A) unless a model was loaded.
  if (train_options) {
    flags.train.apply_threads();
    TrainResult trained = train_or_throw(*plant, *train_options, ctx.err);
    learned.emplace(std::move(*trained.model));
  }

  // Sec. VI C: W -> W + dW, drawn once.
  Model model = *learned;
  if (flags.model_error > 0.0) {
    Rng rng(model_error_seed);
    model = learned->perturbed(flags.model_error, rng, !flags.model_error_keep_wu);
  }
  const std::string model_what = fmt::format(
      "model ({} on {})", model_source == "trained" ? "trained" : "--model " + model_source,
      describe_plant(*plant));
  const Controller controller = with_context(model_what, [&] { return Controller(model, gain); });

  const ClosedLoopResult result = run_closed_loop(*plant, controller.model(), controller, target,
                                                  {x0.data(), std::size_t(x0.size())}, loop);

  // --- The summary: the run's outcome in the schema every writer shares
  // (closed_loop_io.hpp), then what this run was.
  nlohmann::json parameters = nlohmann::json::object();
  for (const auto& p : plant->parameters()) parameters[p.name] = p.value;
  nlohmann::json features;
  to_json(features, model.spec());
  const nlohmann::json model_json = learned->to_json();
  nlohmann::json summary = run_summary_json(result, metrics, loop.limits);
  summary.update(nlohmann::json{
      {"format", "ngrc-control-summary"},
      {"version", 2},
      {"ngrc_version", std::string(version())},
      {"git_hash", std::string(git_hash())},
      {"instruction_set", std::string(instruction_set())},
      {"requested_steps", loop.steps},
      {"metrics",
       {{"rmse_begin", metrics.rmse_begin},
        {"rmse_end", metrics.rmse_end},
        {"settle_threshold", metrics.settle_threshold}}},
      {"final_relative_error", result.relative_error.back()},
      {"relative_error", result.relative_error},
      {"plant", {{"name", plant->name()}, {"parameters", parameters}}},
      {"target", {{"spec", flags.target}, {"points", matrix_json(target.points())}}},
      {"start", start_text},
      {"x0", std::vector<double>(x0.data(), x0.data() + x0.size())},
      {"gain", matrix_json(gain)},
      {"seed", seed},
      {"noise_sigma", loop.process_noise},
      {"noise_seed", loop.seed},
      {"model_error",
       {{"sigma", flags.model_error},
        {"perturb_control_weights", !flags.model_error_keep_wu},
        {"seed", model_error_seed}}},
      {"history", enum_name(loop.history)},
      {"divergence_bound", loop.divergence_bound},
      {"control_condition_number", controller.control_condition_number()},
      {"model",
       {{"source", model_source}, {"features", features}, {"training", model_json["training"]}}},
      {"feature_names", model.feature_names()},
      {"weights", matrix_json(model.weights())},
  });
  if (flags.model_error > 0.0) summary["learned_weights"] = model_json["weights"];
  // A plant from equations (--map/--flow, or recorded in --model): its equations.
  if (const PlantSpec s = plant->spec(); !s.equations.empty()) {
    summary["plant"]["equations"] = s.equations;
    summary["plant"]["continuous_time"] = s.continuous_time;
  }

  // --- Output: the folder as one unit, only now that the run has succeeded.
  if (folder) {
    write_file_atomically(folder->file("trajectory.csv"), [&](std::ostream& o) {
      CsvWriter csv(o, trajectory_columns(*plant, model.spec(), false));
      write_trajectory_rows(csv, result, std::nullopt);
    });
    write_file_atomically(folder->file("summary.json"),
                          [&](std::ostream& o) { o << summary.dump(2) << "\n"; });
    folder->commit();
  }
  if (flags.json) {
    ctx.out << summary.dump(2) << "\n";
  } else {
    const auto settled = result.settled_at(metrics);
    const auto rmse = result.rmse(metrics);
    ctx.err << fmt::format(
        "ngrc: control {} toward {} from ({}), K = {}: {}{}\n", describe_plant(*plant),
        flags.target, fmt::join(summary["x0"].get<std::vector<double>>(), ", "), flags.gain,
        enum_name(result.status),
        result.diverged_at ? fmt::format(" at iteration {}", *result.diverged_at) : "");
    ctx.err << fmt::format(
        "ngrc: settled (relative error below {}) at iteration {}; rmse over {}..{}: {}; final "
        "relative error {:.3g}\n",
        format_double(metrics.settle_threshold), settled ? std::to_string(*settled) : "none",
        metrics.rmse_begin, metrics.rmse_end,
        rmse ? fmt::format("{:.3g}", *rmse) : "n/a (run shorter)", result.relative_error.back());
    if (loop.limits.active()) {
      ctx.err << fmt::format("ngrc: actuator limits changed u at {} of {} steps\n",
                             result.saturated_steps, result.controls.rows());
    }
  }
  if (folder) {
    ctx.err << fmt::format("ngrc: wrote {}/trajectory.csv and {}/summary.json\n", flags.out,
                           flags.out);
  }
  return 0;
}

}  // namespace

void add_control_command(CLI::App& app, Context& ctx) {
  auto flags = std::make_shared<ControlFlags>();
  CLI::App* cmd = app.add_subcommand(
      "control",
      "Train an NG-RC model (or load one with --model) and run one closed-loop control task.");
  cmd->footer(
      "Control law (Eq. 8): u_i = W_u^-1 [Y_des,i+1 - F_hat(X_i) + K e_i], e_i = Y_i - "
      "Y_des,i.\nDefaults are the paper's (Sec. VI): henon, 10 training points, sigma_u 0.1, no "
      "noise, alpha 0, so\n  ngrc control --target fixed:2 --start fixed:1 --gain 0.9\nis the "
      "P_U1 -> P_U2 task with K = 0.9 (settled_at 48: the relative error is below 1% from "
      "iteration 48).\n"
      "Seeds: the training data use --seed itself (so train --seed S and control --seed S learn "
      "the\nsame model); the process noise and the model error use streams derived from it.\n"
      "With --model, the plant is the one the model records (name and parameters) unless "
      "--plant/--param\nsay otherwise; a model that records no plant needs --plant.\n"
      "Output: a human summary on stderr; --json prints the summary on stdout; --out DIR writes\n"
      "DIR/trajectory.csv (iteration, state, u, Y_des, relative_error; u is empty on the last "
      "row) and\nDIR/summary.json as one unit (a temporary DIR.tmp-* renamed to DIR), only once "
      "the run has\nsucceeded. An existing DIR is replaced only if ngrc wrote it (it holds "
      ".ngrc-output) or it is empty.\n"
      "Actuator limits: --u-min/--u-max clamp every u_i into [u_min, u_max]; --u-rate also "
      "clamps\n|u_i - u_i-1| from the second step on. The summary counts the steps whose u was "
      "changed\n(saturated_steps); while a limit binds, Eq. 10 becomes e_i+1 = K e_i + W_u "
      "(u_sat,i - u_i).\n"
      "Exit codes: 0 when the run completes, including a run that diverged (status \"diverged\" "
      "and\ndiverged_at in the summary); 1 bad input or failed training; 2 bad command line.");
  flags->plant.add(*cmd);
  flags->features.add(*cmd);
  flags->train.add(*cmd, "--train-noise",
                   "seed: training data, process noise and model error (see below)");
  flags->actuator.add(*cmd);
  CLI::Option* model_option =
      cmd->add_option("--model", flags->model,
                      "load this model file (from ngrc train) instead of training one; the "
                      "training and feature flags then do not apply")
          ->type_name("FILE")
          ->check(non_empty());
  cmd->add_option("--target", flags->target,
                  "Y_des: fixed:N (N-th fixed point), orbit:P[@J] (period-P orbit from its J-th "
                  "point), seq:v1,v2,... (repeating; several outputs: ';' between points), or "
                  "file:PATH (CSV, one row per point)")
      ->type_name("SPEC")
      ->required();
  flags->x0_option =
      cmd->add_option("--x0", flags->x0, "start state, one value per component, e.g. -1,0")
          ->type_name("V1,V2,...");
  CLI::Option* start_option =
      cmd->add_option("--start", flags->start, "start state as fixed:N (the N-th fixed point)")
          ->type_name("fixed:N")
          ->capture_default_str();
  flags->x0_option->excludes(start_option);
  cmd->add_option("--gain", flags->gain,
                  "K: a scalar (K = k I) or a row-major matrix with ';' between rows, e.g. "
                  "0.5,0.1;0,0.3")
      ->type_name("K")
      ->required();
  add_int(*cmd, "--steps", flags->loop.steps, Number::integer(0, kMaxRecordedSteps),
          "N: control iterations (iterations 0..N are recorded)")
      ->type_name("N");
  add_reals(*cmd, "--noise", flags->noise, Number::real(kNonNegative),
            "process noise sigma_d during control: one value for every state component or one per "
            "component (default: none)")
      ->type_name("SIGMA");
  add_real(*cmd, "--model-error", flags->model_error, Number::real(kNonNegative),
           "sigma_dW: add dW ~ N(0, sigma^2) to every learned weight, drawn once (Sec. VI C)")
      ->type_name("SIGMA");
  cmd->add_flag("--model-error-keep-wu", flags->model_error_keep_wu,
                "with --model-error, leave W_u as learned (default: perturb all of W, as in the "
                "paper)");
  add_enum(*cmd, "--history", flags->loop.history,
           "delay-line start for k > 1 taps: hold (filled with X_0) or warmup ((k-1)s "
           "uncontrolled steps first)");
  add_real(*cmd, "--divergence-bound", flags->loop.divergence_bound, Number::real(kPositive),
           "a state component beyond this (or non-finite) ends the run as diverged")
      ->type_name("B");
  cmd->add_option("--out", flags->out,
                  "write trajectory.csv and summary.json into this directory (as one unit)")
      ->type_name("DIR")
      ->check(non_empty());
  cmd->add_flag("--json", flags->json, "print the summary as JSON on stdout");
  // Training and feature flags describe a model to train: they cannot go with
  // --model. (Checked here rather than with CLI11's excludes(), which would
  // repeat the whole list in every line of --help.)
  cmd->callback([flags, model_option, &ctx] {
    if (model_option->count() > 0) {
      std::vector<CLI::Option*> training = flags->features.options;
      training.insert(training.end(), flags->train.options.begin(), flags->train.options.end());
      for (CLI::Option* o : training) {
        if (o->count() > 0) throw CLI::ExcludesError(o->get_name(), model_option->get_name());
      }
    }
    ctx.action = [flags, &ctx] { return run_control(*flags, ctx); };
  });
}

}  // namespace ngrc::cli
