// ngrc plants: the registered plants with their states, controls, parameters
// (default, allowed range, description), default region and reference.
#include <fmt/format.h>

#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>

#include "cli.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/plant.hpp"

namespace ngrc::cli {

namespace {

struct PlantsFlags {
  std::optional<std::string> name;
  bool json = false;
};

// A range bound in JSON: a number, or null where the side is unbounded.
nlohmann::json bound(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

std::string range_text(const ParameterInfo& p) {
  const std::string lo = std::isfinite(p.min) ? format_double(p.min) : "-inf";
  const std::string hi = std::isfinite(p.max) ? format_double(p.max) : "inf";
  return fmt::format("[{}, {}]{}", lo, hi, p.integer ? " integer" : "");
}

std::string region_text(const Region& r) {
  std::vector<std::string> parts;
  if (r.is_polygon()) {
    for (const auto& v : r.vertices())
      parts.push_back(fmt::format("({}, {})", format_double(v.x), format_double(v.y)));
    std::string rest;
    for (std::size_t k = 2; k < r.lower().size(); ++k) {
      rest += fmt::format(" x [{}, {}]", format_double(r.lower()[k]), format_double(r.upper()[k]));
    }
    return fmt::format("polygon {}{}", fmt::join(parts, " "), rest);
  }
  for (std::size_t k = 0; k < r.lower().size(); ++k)
    parts.push_back(
        fmt::format("[{}, {}]", format_double(r.lower()[k]), format_double(r.upper()[k])));
  return fmt::format("box {}", fmt::join(parts, " x "));
}

nlohmann::json to_json(const PlantInfo& info) {
  nlohmann::json parameters = nlohmann::json::array();
  for (const auto& p : info.parameters) {
    parameters.push_back({{"name", p.name},
                          {"default", p.default_value},
                          {"min", bound(p.min)},
                          {"max", bound(p.max)},
                          {"integer", p.integer},
                          {"description", p.description}});
  }
  nlohmann::json region{{"kind", info.region.is_polygon() ? "polygon" : "box"},
                        {"lower", info.region.lower()},
                        {"upper", info.region.upper()}};
  if (info.region.is_polygon()) {
    nlohmann::json vertices = nlohmann::json::array();
    for (const auto& v : info.region.vertices()) vertices.push_back({v.x, v.y});
    region["vertices"] = vertices;
  }
  return {{"name", info.name},
          {"summary", info.summary},
          {"time", info.continuous_time ? "continuous" : "discrete"},
          {"states", info.states},
          {"controls", info.controls},
          {"control_note", info.control_note},
          {"parameters", parameters},
          {"region", region},
          {"reference", info.reference}};
}

void write_text(const PlantInfo& info, std::ostream& out) {
  out << fmt::format("{}: {}\n", info.name, info.summary);
  out << fmt::format("  time:       {}\n",
                     info.continuous_time ? "continuous (a sampled flow)" : "discrete (a map)");
  out << fmt::format("  states:     {}\n", fmt::join(info.states, ", "));
  out << fmt::format("  controls:   {} ({})\n", fmt::join(info.controls, ", "), info.control_note);
  out << "  parameters:";
  if (info.parameters.empty()) out << " none";
  out << "\n";
  for (const auto& p : info.parameters) {
    out << fmt::format("    {:<10} {:<12} {:<20} {}\n", p.name, format_double(p.default_value),
                       range_text(p), p.description);
  }
  out << fmt::format("  region:     {}\n", region_text(info.region));
  out << fmt::format("  reference:  {}\n", info.reference);
}

int run_plants(const PlantsFlags& flags, Context& ctx) {
  std::vector<std::string> names;
  if (flags.name) {
    (void)plant_info(*flags.name);  // InputError naming the known plants
    names.push_back(*flags.name);
  } else {
    names = plant_names();
  }
  if (flags.json) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& n : names) list.push_back(to_json(plant_info(n)));
    ctx.out << (flags.name ? list.front() : list).dump(2) << "\n";
    return 0;
  }
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (k > 0) ctx.out << "\n";
    write_text(plant_info(names[k]), ctx.out);
  }
  return 0;
}

}  // namespace

void add_plants_command(CLI::App& app, Context& ctx) {
  auto flags = std::make_shared<PlantsFlags>();
  CLI::App* cmd = app.add_subcommand(
      "plants", "List the plants: states, controls, parameters, default region and reference.");
  cmd->footer(
      "Parameters are listed as: name, default, allowed range, description; set them with\n"
      "--param NAME=VALUE in the other subcommands. The region is where training trajectories\n"
      "start and the orbit search looks by default.\n"
      "Output: text on stdout, or JSON with --json (one object for NAME, else an array).");
  cmd->add_option("NAME", flags->name, "show this plant only");
  cmd->add_flag("--json", flags->json, "print the plants as JSON on stdout");
  cmd->callback([flags, &ctx] { ctx.action = [flags, &ctx] { return run_plants(*flags, ctx); }; });
}

}  // namespace ngrc::cli
