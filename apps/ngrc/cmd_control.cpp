#include "cli.hpp"

namespace ngrc::cli {

void add_control_command(CLI::App& app, Context& /*ctx*/) {
  app.add_subcommand("control", "(being written)");
}

}  // namespace ngrc::cli
