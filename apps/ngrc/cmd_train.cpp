// ngrc train: generate training data (or read recorded data, --data), fit
// the NG-RC and save the model (train.hpp, trajectory.hpp, model.hpp).
#include <fmt/format.h>
#include <algorithm>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string_view>
#include <tuple>

#include "cli.hpp"
#include "common_options.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/trajectory.hpp"

namespace ngrc::cli {

namespace {

struct TrainCommandFlags {
  PlantFlags plant;
  FeatureFlags features;
  TrainFlags train;
  std::vector<std::string> data;  ///< --data files
  std::string controls;           ///< --controls columns
  CLI::Option* controls_option = nullptr;
  std::string out;
  bool json = false;
};

// The flags of a training simulation, which recorded data replace.
constexpr std::string_view kSimulationFlags[] = {"--noise", "--sigma-u", "--on-escape",
                                                 "--box-lower", "--box-upper"};

// A comma-separated list of column names ("u,v"), each trimmed and non-empty.
std::vector<std::string> column_list(std::string_view text, std::string_view flag) {
  std::vector<std::string> names;
  for (auto piece : split(text, ',')) {
    const std::string_view name = trim(piece);
    if (name.empty()) {
      throw InputError(fmt::format("{}: an empty column name in '{}'", flag, abbreviate(text)));
    }
    names.emplace_back(name);
  }
  return names;
}

const CLI::Option* train_option(const TrainFlags& train, std::string_view name) {
  for (const CLI::Option* o : train.options) {
    if (o->get_name() == name) return o;
  }
  return nullptr;
}

// Refuses the flags that describe a simulation, naming those given.
void refuse_simulation_flags(const TrainCommandFlags& flags) {
  std::vector<std::string> given;
  const PlantFlags& p = flags.plant;
  for (const CLI::Option* o : {p.name_option, p.param_option, p.map_option, p.flow_option,
                               p.dt_option, p.substeps_option, flags.train.seed_option}) {
    if (o != nullptr && o->count() > 0) given.push_back(o->get_name());
  }
  for (const auto name : kSimulationFlags) {
    const CLI::Option* o = train_option(flags.train, name);
    if (o != nullptr && o->count() > 0) given.emplace_back(name);
  }
  if (!given.empty()) {
    throw InputError(fmt::format(
        "{} describe{} the simulated training data and cannot be combined with --data, which "
        "trains on recorded data (with --data give --controls, --observe, --outputs, the feature "
        "flags, --points, --test-points, --alpha and --nrmse-warn)",
        fmt::join(given, ", "), given.size() == 1 ? "s" : ""));
  }
}

// train --data: recorded trajectories, mapped to the model's columns.
TrainResult train_from_files(const TrainCommandFlags& flags, std::ostream& log) {
  refuse_simulation_flags(flags);
  for (const auto& [flag, value, example] :
       {std::tuple{"--controls", &flags.controls, "u (or none)"},
        std::tuple{"--observe", &flags.features.observe, "x,y"},
        std::tuple{"--outputs", &flags.features.outputs, "x"}}) {
    if (value->empty()) {
      throw InputError(fmt::format("--data needs {}: the data columns it names, e.g. {} {}", flag,
                                   flag, example));
    }
  }
  ColumnMapping mapping;
  if (trim(flags.controls) != "none") mapping.controls = column_list(flags.controls, "--controls");
  mapping.observe = column_list(flags.features.observe, "--observe");
  mapping.outputs = column_list(flags.features.outputs, "--outputs");
  mapping.validate();
  std::vector<Trajectory> trajectories;
  for (const auto& file : flags.data) trajectories.push_back(read_trajectory(file));
  std::vector<TrainingSegment> segments = training_segments(trajectories, mapping);

  DataTrainOptions options;
  options.features = flags.features.apply(mapping.apply(FeatureSpec{}));
  const TrainOptions& given = flags.train.given;
  const CLI::Option* points = train_option(flags.train, "--points");
  options.train_points = points != nullptr && points->count() > 0 ? given.data.train_points : 0;
  options.test_points = given.data.test_points;
  options.alpha = given.alpha;
  options.auto_alpha = given.auto_alpha;
  options.alpha_search = given.alpha_search;
  options.nrmse_warning = given.nrmse_warning;
  if (options.auto_alpha && flags.train.test_points_option->count() == 0) options.test_points = 50;
  if (options.auto_alpha && options.test_points < 1) {
    throw InputError("--alpha auto selects alpha on the test points and needs --test-points >= 1");
  }
  options.source.files = flags.data;
  options.source.controls = mapping.controls;
  options.source.observe = mapping.observe;
  options.source.outputs = mapping.outputs;
  const auto segment_count = segments.size();
  TrainResult result = train_from_segments(std::move(segments), options);
  const std::string files = fmt::format("{}", fmt::join(flags.data, ", "));
  if (!result.ok()) {
    throw InputError(fmt::format("{} ({} training points from {})", result.brief_report(),
                                 result.data.train.size(), files));
  }
  log << fmt::format("ngrc: {} ({} points from {} segment(s) of {})\n", result.brief_report(),
                     result.data.train.size(), segment_count, files);
  if (result.warning) log << fmt::format("ngrc: warning: {}\n", *result.warning);
  return result;
}

int run_train(const TrainCommandFlags& flags, Context& ctx) {
  // Fail before training if the model cannot be written where asked: the
  // folder must exist, and an existing --out must be a regular file (a
  // symlink, directory, device or fifo is never replaced; write_file_atomically
  // refuses it too, but only after the training).
  const std::filesystem::path out(flags.out);
  std::error_code ec;
  if (!out.parent_path().empty() && !std::filesystem::is_directory(out.parent_path(), ec)) {
    throw InputError(fmt::format("--out {}: directory '{}' does not exist", flags.out,
                                 out.parent_path().string()));
  }
  const auto status = std::filesystem::symlink_status(out, ec);
  if (!ec && std::filesystem::exists(status) && !std::filesystem::is_regular_file(status)) {
    throw InputError(fmt::format(
        "--out '{}': exists and is not a regular file (a model is written only to a new path or "
        "over a regular file)",
        flags.out));
  }
  const bool from_data = !flags.data.empty();
  if (!from_data && flags.controls_option->count() > 0) {
    throw InputError("--controls names data columns and needs --data (recorded data to train on)");
  }
  flags.train.apply_threads();
  std::unique_ptr<Plant> plant;
  TrainResult result;
  if (from_data) {
    result = train_from_files(flags, ctx.err);
  } else {
    plant = flags.plant.make();
    const FeatureSpec spec = flags.features.resolve(*plant);
    const TrainOptions options = flags.train.resolve(*plant, spec);
    result = train_or_throw(*plant, options, ctx.err);
  }
  result.model->save(flags.out);
  ctx.err << fmt::format("ngrc: wrote {}\n", flags.out);
  if (flags.json) {
    nlohmann::json doc{{"status", to_string(result.status)},
                       {"model", flags.out},
                       {"plant", plant ? nlohmann::json(plant->name()) : nlohmann::json(nullptr)},
                       {"feature_names", result.model->feature_names()},
                       {"training", result.model->to_json()["training"]}};
    // Per-output one-step NRMSE (the model file keeps the pooled values).
    auto per_output = [](const std::optional<PredictionNrmse>& e) {
      return e ? nlohmann::json(e->per_output) : nlohmann::json(nullptr);
    };
    doc["nrmse"] = {{"train", per_output(result.train_nrmse)},
                    {"test", per_output(result.test_nrmse)}};
    doc["warning"] = result.warning ? nlohmann::json(*result.warning) : nlohmann::json(nullptr);
    ctx.out << doc.dump(2) << "\n";
  }
  return 0;
}

}  // namespace

void add_train_command(CLI::App& app, Context& ctx) {
  auto flags = std::make_shared<TrainCommandFlags>();
  CLI::App* cmd = app.add_subcommand(
      "train",
      "Learn an NG-RC model of a plant from random-input data, simulated or recorded (--data), "
      "and save it as JSON.");
  cmd->footer(
      "Recorded data (--data, docs/data.md): CSV files with a header of column names, one row "
      "per time\nstep (X_i and the input u_i applied after it), an optional integer `segment` "
      "column; several\nfiles or segments are never joined, and delay taps never span two. "
      "--controls names the u\ncolumns (or none), --observe the observed columns, --outputs the "
      "predicted ones; the model's\nstate is the observed columns, then the outputs not "
      "observed. By default every sample not\nheld out (--test-points) trains. The plant and "
      "simulation flags (--plant, --param, --map,\n--flow, --dt, --substeps, --sigma-u, --noise, "
      "--on-escape, --box-*, --seed) are refused with\n--data; the model records the files and "
      "columns and no plant (`ngrc control --model M\n--plant henon` drives a simulated plant "
      "with it).\n"
      "Simulated data (Sec. VI A): the initial condition is uniform in the plant's sampling region "
      "(henon: "
      "the\ntrapping region; --box-lower/--box-upper give a box instead), u ~ N(0, sigma_u^2). "
      "An escape\nends a segment and keeps its data, and a new initial condition starts the next "
      "(--on-escape\ndiscard: the paper's rule, the whole trajectory is restarted); delay taps "
      "never span two\nsegments. The first M_train samples train, the next M_test test. The fit "
      "is ridge regression\nsolved by pivoted QR (a design of 2^20 values or more streams its rows "
      "through a blocked\nQR first, so it is held once in memory); its rank, condition number, "
      "RMSEs and one-step "
      "NRMSEs (RMSE / std of\nthe target) are reported on stderr, with a warning when the "
      "held-out NRMSE is above --nrmse-warn\n(or what the training noise explains): the features "
      "do not represent the system. A rank-deficient\nfit is an error and writes no file: it "
      "names the collinear features (e.g. y = 0.3 * x[-1] with\n--taps 2 on henon) or asks for "
      "more points (e.g. --points 3 with 7 features and alpha 0).\nThe model file is written "
      "atomically (temporary file, then rename); an "
      "--out that exists\nand is not a regular file (symlink, directory, device) is refused.\n"
      "Exit codes: 0 ok, 1 bad input or failed training, 2 bad command line.");
  flags->plant.add(*cmd);
  cmd->add_option("--data", flags->data,
                  "train on recorded data instead of a simulation: a trajectory CSV (see "
                  "below; repeat the flag for several files, each its own segment(s))")
      ->type_name("FILE")
      ->expected(1)
      ->take_all()
      ->check(non_empty());
  flags->controls_option =
      cmd->add_option("--controls", flags->controls,
                      "with --data: the control columns u, e.g. u or u1,u2, or 'none' (an "
                      "autonomous model)")
          ->type_name("LIST|none")
          ->check(non_empty());
  flags->features.add(*cmd);
  flags->train.add(*cmd, "--noise", "seed of the training data");
  cmd->add_option("--out", flags->out,
                  "the model file to write (JSON): a new path or an existing regular file")
      ->type_name("FILE")
      ->required()
      ->check(non_empty());
  cmd->add_flag("--json", flags->json, "print the training report as JSON on stdout");
  cmd->callback([flags, &ctx] { ctx.action = [flags, &ctx] { return run_train(*flags, ctx); }; });
}

}  // namespace ngrc::cli
