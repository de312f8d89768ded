#include "cli.hpp"

#include <ostream>

#include "ngrc/error.hpp"
#include "ngrc/io.hpp"

namespace ngrc::cli {

int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"ngrc: learn and control nonlinear maps with next-generation reservoir computing"};
  app.require_subcommand(1);
  app.set_version_flag("--version",
                       std::string(ngrc::version()) + " (" + std::string(ngrc::git_hash()) + ")");
  Context ctx{out, err, {}};
  add_orbits_command(app, ctx);
  add_train_command(app, ctx);
  add_control_command(app, ctx);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    out << app.help();
    return 0;
  } catch (const CLI::CallForVersion& e) {
    out << e.what() << "\n";
    return 0;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return 0;
    err << "ngrc: " << e.what() << "\n";
    return 2;
  }
  try {
    return ctx.action ? ctx.action() : 0;
  } catch (const ngrc::InputError& e) {
    err << "ngrc: error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace ngrc::cli
