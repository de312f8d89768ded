// ngrc train: generate training data, fit the NG-RC and save the model
// (train.hpp, model.hpp).
#include <fmt/format.h>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>

#include "cli.hpp"
#include "common_options.hpp"

namespace ngrc::cli {

namespace {

struct TrainCommandFlags {
  PlantFlags plant;
  FeatureFlags features;
  TrainFlags train;
  std::string out;
  bool json = false;
};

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
  const auto plant = flags.plant.make();
  const FeatureSpec spec = flags.features.resolve(*plant);
  const TrainOptions options = flags.train.resolve(*plant, spec);
  const TrainResult result = train_or_throw(*plant, options, ctx.err);
  result.model->save(flags.out);
  ctx.err << fmt::format("ngrc: wrote {}\n", flags.out);
  if (flags.json) {
    nlohmann::json doc{{"status", to_string(result.status)},
                       {"model", flags.out},
                       {"plant", plant->name()},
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
      "train", "Learn an NG-RC model of a plant from random-input data and save it as JSON.");
  cmd->footer(
      "Data (Sec. VI A): the initial condition is uniform in the plant's sampling region (henon: "
      "the\ntrapping region; --box-lower/--box-upper give a box instead), u ~ N(0, sigma_u^2). "
      "An escape\nends a segment and keeps its data, and a new initial condition starts the next "
      "(--on-escape\ndiscard: the paper's rule, the whole trajectory is restarted); delay taps "
      "never span two\nsegments. The first M_train samples train, the next M_test test. The fit "
      "is ridge regression\nsolved by pivoted QR; its rank, condition number, RMSEs and one-step "
      "NRMSEs (RMSE / std of\nthe target) are reported on stderr, with a warning when the "
      "held-out NRMSE is above --nrmse-warn\n(or what the training noise explains): the features "
      "do not represent the system. A rank-deficient\nfit is an error and writes no file: it "
      "names the collinear features (e.g. y = 0.3 * x[-1] with\n--taps 2 on henon) or asks for "
      "more points (e.g. --points 3 with 7 features and alpha 0).\nThe model file is written "
      "atomically (temporary file, then rename); an "
      "--out that exists\nand is not a regular file (symlink, directory, device) is refused.\n"
      "Exit codes: 0 ok, 1 bad input or failed training, 2 bad command line.");
  flags->plant.add(*cmd);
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
