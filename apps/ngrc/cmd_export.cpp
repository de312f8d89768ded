// ngrc export: a trained model and a gain as one C99 header (c_export.hpp),
// the controller for a microcontroller or any C program.
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <ostream>
#include <string>

#include "cli.hpp"
#include "common_options.hpp"
#include "ngrc/core/c_export.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/experiments/target_syntax.hpp"

namespace ngrc::cli {

namespace {

struct ExportFlags {
  std::string model;
  std::string gain;
  std::string out;
  std::string prefix = "ngrc";
  ActuatorFlags actuator;
};

int run_export(const ExportFlags& flags, Context& ctx) {
  // Everything is checked before the file is written; an error writes nothing.
  check_c_prefix(flags.prefix);
  const std::string where = fmt::format("--model '{}'", flags.model);
  const Model model = Model::load(flags.model);
  const FeatureSpec& spec = model.spec();
  if (spec.control_dim == 0) {
    throw InputError(
        where +
        ": the model has no control inputs (control_dim 0): it forecasts, it cannot "
        "control, so there is no controller to export; train it with the plant's controls");
  }
  const Eigen::MatrixXd gain = parse_gain(flags.gain, spec.output_dim(), "--gain");
  const ActuatorLimits limits = flags.actuator.resolve(spec.control_dim);
  const Controller controller = with_context(where, [&] { return Controller(model, gain); });
  CExportOptions options;
  options.prefix = flags.prefix;
  options.model_source = flags.model;
  options.file_name = std::filesystem::path(flags.out).filename().string();
  const std::string header = with_context(fmt::format("cannot export {}", where), [&] {
    return export_c_header(controller, limits, options);
  });
  write_file_atomically(flags.out, [&](std::ostream& o) { o << header; });
  ctx.err << fmt::format(
      "ngrc: wrote {} ({}_step: {} state(s) in, {} control(s) out, {} features, {}{})\n", flags.out,
      flags.prefix, spec.state_dim, spec.control_dim, spec.state_feature_dim(),
      spec.terms.empty() ? "no user terms" : fmt::format("{} user term(s)", spec.terms.size()),
      limits.active() ? ", limited" : "");
  return 0;
}

}  // namespace

void add_export_command(CLI::App& app, Context& ctx) {
  auto flags = std::make_shared<ExportFlags>();
  CLI::App* cmd = app.add_subcommand(
      "export", "Write a trained controller (model, gain, actuator limits) as a C99 header.");
  cmd->footer(
      "The header (docs/export.md) holds the weights as static const double (W_X, W_u^+, K, the\n"
      "limits), a state struct for the delay line and PREFIX_init, PREFIX_observe and\n"
      "  int PREFIX_step(PREFIX_state*, const double* measurement, const double* y_des,\n"
      "                  const double* y_des_next, double* u)   /* 1 if the limits changed u */\n"
      "with the semantics of ngrc::OnlineController::step: the first measurement fills the "
      "delay line.\nNo malloc, no global mutable state, static inline functions; it compiles "
      "with\ncc -std=c99 -Wall -Wextra -Werror -pedantic and as C++. It performs the library's "
      "operations in\nthe library's order, so u is bit-identical (0 ulps) when compiled without "
      "FMA contraction\n(-ffp-contract=off on a target with FMA). User terms are written as C; a "
      "construct that cannot\nbe written exactly is refused, naming the term. The file is "
      "written atomically; on any error\nnothing is written.\n"
      "Exit codes: 0 ok, 1 bad input, 2 bad command line.");
  cmd->add_option("--model", flags->model, "the model file (from ngrc train)")
      ->type_name("FILE")
      ->required()
      ->check(non_empty());
  cmd->add_option("--gain", flags->gain,
                  "K: a scalar (K = k I) or a row-major matrix with ';' between rows, e.g. "
                  "0.5,0.1;0,0.3")
      ->type_name("K")
      ->required();
  cmd->add_option("--out", flags->out,
                  "the header to write, e.g. ngrc_controller.h: a new path or an existing "
                  "regular file")
      ->type_name("FILE")
      ->required()
      ->check(non_empty());
  cmd->add_option("--prefix", flags->prefix,
                  "the C name prefix: PREFIX_step, PREFIX_state, PREFIX_STATE_DIM, ... (a letter, "
                  "then letters, digits, '_'; at most 32)")
      ->type_name("NAME")
      ->capture_default_str();
  flags->actuator.add(*cmd);
  cmd->callback([flags, &ctx] { ctx.action = [flags, &ctx] { return run_export(*flags, ctx); }; });
}

}  // namespace ngrc::cli
