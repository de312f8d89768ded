#include "cli.hpp"

namespace ngrc::cli {

void add_train_command(CLI::App& app, Context& /*ctx*/) {
  app.add_subcommand("train", "(being written)");
}

}  // namespace ngrc::cli
