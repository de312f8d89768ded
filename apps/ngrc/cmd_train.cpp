// ngrc train: generate training data, fit the NG-RC and save the model
// (train.hpp, model.hpp).
#include <fmt/format.h>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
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
    const nlohmann::json doc{{"status", to_string(result.status)},
                             {"model", flags.out},
                             {"plant", plant->name()},
                             {"feature_names", result.model->feature_names()},
                             {"training", result.model->to_json()["training"]}};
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
      "the\ntrapping region), u ~ N(0, sigma_u^2); a trajectory that escapes is discarded and "
      "restarted.\nThe first M_train samples train, the next M_test test. The fit is ridge "
      "regression solved by\npivoted QR; its rank, condition number and RMSEs are reported on "
      "stderr. A rank-deficient\nfit (e.g. --points 3 with 7 features and alpha 0) is an error "
      "and writes no file.\nThe model file is written atomically (temporary file, then rename); an "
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
