// ngrc simulate: record a plant driven by random or given inputs as a
// trajectory CSV (simulate.hpp, trajectory.hpp): the data `train --data`
// reads, and what a logger on a real system would write.
#include <fmt/format.h>
#include <memory>
#include <ostream>
#include <string>

#include "cli.hpp"
#include "common_options.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/simulate.hpp"
#include "ngrc/core/trajectory.hpp"

namespace ngrc::cli {

namespace {

struct SimulateFlags {
  PlantFlags plant;
  SimulateOptions options;
  std::vector<double> noise;  ///< one sigma, or one per state component
  std::string u_file;
  std::string out;
  CLI::Option* steps_option = nullptr;
  CLI::Option* sigma_u_option = nullptr;
  CLI::Option* tau_option = nullptr;
  CLI::Option* u_file_option = nullptr;
};

// The control columns of `plant` from the rows of the --u-file, in order
// (its segments, if any, are read as one sequence).
Eigen::MatrixXd read_inputs(const std::string& path, const Plant& plant) {
  const Trajectory t = read_trajectory(path);
  const auto& controls = plant.info().controls;
  Eigen::MatrixXd inputs(t.rows(), static_cast<Eigen::Index>(controls.size()));
  for (std::size_t k = 0; k < controls.size(); ++k) {
    const int c = t.column(controls[k]);
    if (c < 0) {
      throw InputError(
          fmt::format("--u-file {}: no column '{}' (columns: {}); plant '{}' has the "
                      "control(s) {}",
                      path, controls[k], fmt::join(t.source_columns(), ", "), plant.name(),
                      fmt::join(controls, ", ")));
    }
    inputs.col(static_cast<Eigen::Index>(k)) = t.values.col(c);
  }
  return inputs;
}

int run_simulate(const SimulateFlags& flags, Context& ctx) {
  const auto plant = flags.plant.make();
  SimulateOptions options = flags.options;
  const bool from_file = options.input == InputKind::file;
  if (from_file != (flags.u_file_option->count() > 0)) {
    throw InputError(from_file ? "--input file needs --u-file FILE (the u sequence)"
                               : "--u-file needs --input file");
  }
  if (flags.tau_option->count() > 0 && options.input != InputKind::lowpass) {
    throw InputError("--tau is the time constant of --input lowpass");
  }
  if (flags.sigma_u_option->count() > 0 && from_file) {
    throw InputError("--sigma-u sets random inputs; --input file uses the --u-file values");
  }
  if (plant->control_dim() == 0 && (from_file || options.input == InputKind::lowpass)) {
    throw InputError(fmt::format("plant '{}' has no control input; --input {} has nothing to drive",
                                 plant->name(), enum_name(options.input)));
  }
  if (from_file) {
    options.inputs = read_inputs(flags.u_file, *plant);
    // Without --steps, the whole sequence: S segments of rows / S - 1 steps.
    if (flags.steps_option->count() == 0) {
      const Eigen::Index rows_each = options.inputs.rows() / options.segments;
      if (rows_each < 2) {
        throw InputError(fmt::format(
            "--u-file {}: {} row(s) for {} segment(s); each segment needs at least 2 rows",
            flags.u_file, options.inputs.rows(), options.segments));
      }
      options.steps = static_cast<int>(std::min<Eigen::Index>(rows_each - 1, kMaxSimulateRows));
    }
  }
  options.noise_sigma =
      flags.noise.empty() ? std::vector<double>{} : expand_sigmas(flags.noise, *plant, "--noise");
  const auto& names = plant->state_names();
  for (const auto& [flag, values] :
       {std::pair{"--x0", &options.x0}, std::pair{"--box-lower", &options.box_lower},
        std::pair{"--box-upper", &options.box_upper}}) {
    if (!values->empty() && values->size() != names.size()) {
      throw InputError(fmt::format("{}: needs {} values (one per state component: {}), got {}",
                                   flag, names.size(), fmt::join(names, ", "), values->size()));
    }
  }
  if (options.box_lower.empty() != options.box_upper.empty()) {
    throw InputError(
        fmt::format("--box-lower and --box-upper go together, got {}",
                    options.box_lower.empty() ? "only --box-upper" : "only --box-lower"));
  }
  for (std::size_t k = 0; k < options.box_lower.size(); ++k) {
    if (!(options.box_lower[k] < options.box_upper[k])) {
      throw InputError(fmt::format(
          "--box-lower must be below --box-upper in every component, got {} >= {} for {}",
          format_double(options.box_lower[k]), format_double(options.box_upper[k]), names[k]));
    }
  }
  const SimulateResult result = simulate(*plant, options);
  save_trajectory(flags.out, result.trajectory);
  ctx.err << fmt::format(
      "ngrc: wrote {} ({}: {} segment(s), {} rows, {} steps; {} escape(s) ended a segment, {} "
      "start(s) escaped at once)\n",
      flags.out, describe_plant(*plant), result.trajectory.segment_count(),
      result.trajectory.rows(), static_cast<long long>(options.segments) * options.steps,
      result.escapes, result.restarts);
  return 0;
}

}  // namespace

void add_simulate_command(CLI::App& app, Context& ctx) {
  auto flags = std::make_shared<SimulateFlags>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Record a plant driven by random or given inputs as a trajectory CSV (the data of train "
      "--data).");
  cmd->footer(
      "Output (docs/data.md): a header, then one row per time step i: segment, the controls u_i "
      "as the\nplant names them (u, or u1, u2, ...), then the state X_i (e.g. x, y). u_i is "
      "applied after X_i\nis measured: X_{i+1} = F(X_i, u_i) + d_i. Each of the --segments S "
      "segments starts from its own\ninitial condition (uniform in the plant's region or the "
      "--box-lower/--box-upper box, or --x0)\nand has --steps N steps, N + 1 rows; the u of its "
      "last row is recorded but unused (see Escape). The segment\ncolumn is always written (labels "
      "0, 1, 2, ... in order).\n"
      "Inputs: normal: u_i ~ N(0, sigma_u^2), independent. lowpass: low-pass-filtered kicks, "
      "u_i = a u_{i-1}\n+ sqrt(1 - a^2) sigma_u w_i with w_i ~ N(0, 1), a = exp(-1/tau) (--tau in "
      "steps), u_0 ~ N(0, sigma_u^2):\nstationary, standard deviation sigma_u, lag-1 "
      "autocorrelation a. file: the control columns of\n--u-file (a CSV with a header), one row "
      "per recorded "
      "row, in order; without --steps, N = rows / S - 1.\n"
      "Escape: a state that is non-finite, beyond 1e3 in a component, or (--escape region, the "
      "default)\noutside the region is not recorded. It ends the segment (its rows are kept), "
      "and a new segment\nfrom a new initial condition runs the steps still missing: the file "
      "always holds S N steps, in\nS segments plus one per escape (as train's --on-escape "
      "segment). The file is written atomically.\n"
      "Exit codes: 0 ok, 1 bad input, 2 bad command line.");
  flags->plant.add(*cmd);
  flags->steps_option =
      add_int(*cmd, "--steps", flags->options.steps, Number::integer(1, kMaxSimulateRows - 1),
              "N: steps per segment (N + 1 rows); with --input file the default is the u file's "
              "rows / S - 1")
          ->type_name("N");
  add_int(*cmd, "--segments", flags->options.segments, Number::integer(1, kMaxSimulateSegments),
          "S: segments, each from its own initial condition")
      ->type_name("S");
  add_enum(*cmd, "--input", flags->options.input,
           "the inputs u: normal (independent N(0, sigma_u^2)), lowpass (low-pass-filtered "
           "kicks, stationary std sigma_u, time constant --tau) or file (--u-file)");
  flags->sigma_u_option =
      add_real(*cmd, "--sigma-u", flags->options.sigma_u, Number::real(kNonNegative),
               "sigma_u: the standard deviation of u (normal and lowpass)")
          ->type_name("SIGMA");
  flags->tau_option = add_real(*cmd, "--tau", flags->options.tau, Number::real(kPositive),
                               "lowpass: the time constant in steps, a = exp(-1/tau)")
                          ->type_name("T");
  flags->u_file_option = cmd->add_option("--u-file", flags->u_file,
                                         "--input file: a CSV with the plant's control columns "
                                         "(u, or u1, u2, ...); other columns are ignored")
                             ->type_name("FILE")
                             ->check(non_empty());
  add_reals(*cmd, "--noise", flags->noise, Number::real(kNonNegative),
            "process noise sigma_d: one value for every state component or one per component "
            "(default: none)")
      ->type_name("SIGMA");
  add_reals(*cmd, "--x0", flags->options.x0, Number::real(kAny),
            "the initial state of every segment, one value per state component (default: a "
            "uniform draw from the region)")
      ->type_name("LIST");
  add_reals(*cmd, "--box-lower", flags->options.box_lower, Number::real(kAny),
            "lower corner of the box initial conditions are drawn from and escapes are tested "
            "against, one value per state component (default: the plant's sampling region)")
      ->type_name("LIST");
  add_reals(*cmd, "--box-upper", flags->options.box_upper, Number::real(kAny),
            "upper corner of that box")
      ->type_name("LIST");
  add_enum(*cmd, "--escape", flags->options.escape,
           "when a segment ends early: region (leaving the region or the box, or diverging) or "
           "diverge (non-finite or beyond 1e3)");
  add_seed(*cmd, "--seed", flags->options.seed, "seed of the initial conditions, inputs and noise")
      ->type_name("S");
  cmd->add_option("--out", flags->out, "the CSV file to write (atomically)")
      ->type_name("FILE")
      ->required()
      ->check(non_empty());
  cmd->callback(
      [flags, &ctx] { ctx.action = [flags, &ctx] { return run_simulate(*flags, ctx); }; });
}

}  // namespace ngrc::cli
