// ngrc orbits: the periodic orbits of the uncontrolled map (orbits.hpp).
#include <fmt/format.h>
#include <memory>
#include <nlohmann/json.hpp>
#include <ostream>

#include "cli.hpp"
#include "common_options.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/orbits.hpp"

namespace ngrc::cli {

namespace {

struct OrbitsFlags {
  OrbitOptions options;
  bool json = false;
  PlantFlags plant;
};

std::string format_complex(std::complex<double> z) {
  if (z.imag() == 0.0) return format_double(z.real());
  return fmt::format("{}{}{}i", format_double(z.real()), z.imag() < 0 ? "-" : "+",
                     format_double(std::abs(z.imag())));
}

int run_orbits(const OrbitsFlags& flags, Context& ctx) {
  const auto plant = flags.plant.make();
  const OrbitOptions& options = flags.options;
  options.validate();  // the flags' ranges are the caps validate() checks
  try {                // the box against the plant's state
    options.validate(*plant);
  } catch (const InputError& e) {
    throw InputError(std::string("--box-lower/--box-upper: ") + e.what());
  }
  const auto orbits = find_periodic_orbits(*plant, options);
  const auto names = plant->state_names();

  if (flags.json) {
    nlohmann::json list = nlohmann::json::array();
    for (std::size_t n = 0; n < orbits.size(); ++n) {
      const auto& orbit = orbits[n];
      nlohmann::json points = nlohmann::json::array();
      for (Eigen::Index r = 0; r < orbit.points.rows(); ++r) {
        nlohmann::json point = nlohmann::json::array();
        for (Eigen::Index c = 0; c < orbit.points.cols(); ++c) point.push_back(orbit.points(r, c));
        points.push_back(point);
      }
      nlohmann::json multipliers = nlohmann::json::array();
      for (const auto& m : orbit.multipliers) {
        multipliers.push_back({{"re", m.real()}, {"im", m.imag()}, {"abs", std::abs(m)}});
      }
      list.push_back({{"index", n + 1},
                      {"period", orbit.period},
                      {"points", points},
                      {"multipliers", multipliers},
                      {"stable", orbit.stable()},
                      {"residual", orbit.residual}});
    }
    nlohmann::json parameters = nlohmann::json::object();
    for (const auto& p : plant->parameters()) parameters[p.name] = p.value;
    const nlohmann::json doc{{"plant", plant->name()}, {"parameters", parameters},
                             {"state_names", names},   {"period", options.period},
                             {"count", orbits.size()}, {"orbits", list}};
    ctx.out << doc.dump(2) << "\n";
    return 0;
  }

  ctx.out << fmt::format("# {} orbit(s) of minimal period {} of {}\n", orbits.size(),
                         options.period, describe_plant(*plant));
  ctx.out << fmt::format("# orbit point {} multipliers stable\n", fmt::join(names, " "));
  for (std::size_t n = 0; n < orbits.size(); ++n) {
    const auto& orbit = orbits[n];
    std::vector<std::string> multipliers;
    for (const auto& m : orbit.multipliers) multipliers.push_back(format_complex(m));
    for (Eigen::Index r = 0; r < orbit.points.rows(); ++r) {
      std::vector<std::string> coords;
      for (Eigen::Index c = 0; c < orbit.points.cols(); ++c)
        coords.push_back(fmt::format("{:.12f}", orbit.points(r, c)));
      // Multipliers and stability belong to the whole orbit: on its first row.
      ctx.out << fmt::format("{} {} {} {} {}\n", n + 1, r + 1, fmt::join(coords, " "),
                             r == 0 ? fmt::format("{}", fmt::join(multipliers, ",")) : "-",
                             r == 0 ? (orbit.stable() ? "yes" : "no") : "-");
    }
  }
  return 0;
}

}  // namespace

void add_orbits_command(CLI::App& app, Context& ctx) {
  auto flags = std::make_shared<OrbitsFlags>();
  CLI::App* cmd = app.add_subcommand(
      "orbits", "List the periodic orbits of the uncontrolled map (u = 0) with their multipliers.");
  cmd->footer(
      "Orbits are found by Newton's method on F^n(x) - x from Halton starting points and "
      "deduplicated.\nOrder: each orbit starts at its point with the smallest last component and "
      "follows the map;\norbits are sorted by the first component of that point, largest first. "
      "For henon this gives\nP_U1 before P_U2 (period 1) and P1 -> P2 -> P3 -> P4 (period 4), "
      "which --target fixed:N and\n--target orbit:P use.\nOutput: a table on stdout (one row per "
      "point; multipliers and stability on an orbit's first\nrow), or JSON with --json.");
  add_int(*cmd, "--period", flags->options.period, Number::integer(1, kMaxOrbitPeriod),
          "n: the minimal period of the orbits sought")
      ->type_name("N");
  add_int(*cmd, "--starts", flags->options.starts, Number::integer(1, kMaxOrbitStarts),
          "number of Newton starting points (Halton points)")
      ->type_name("N");
  add_reals(*cmd, "--box-lower", flags->options.box_lower, Number::real(kAny),
            "lower corner of the Newton starting box, one value per state component (default: "
            "the plant's region; the box is widened by half its width on each side)")
      ->type_name("X1,X2,...");
  add_reals(*cmd, "--box-upper", flags->options.box_upper, Number::real(kAny),
            "upper corner of the Newton starting box (give both or neither)")
      ->type_name("X1,X2,...");
  cmd->add_flag("--json", flags->json, "print the orbits as JSON on stdout");
  flags->plant.add(*cmd);
  cmd->callback([flags, &ctx] { ctx.action = [flags, &ctx] { return run_orbits(*flags, ctx); }; });
}

}  // namespace ngrc::cli
