#include "cli.hpp"

namespace ngrc::cli {

void add_orbits_command(CLI::App& app, Context& /*ctx*/) {
  app.add_subcommand("orbits", "(being written)");
}

}  // namespace ngrc::cli
