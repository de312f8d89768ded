#include "cli.hpp"

#include <exception>
#include <functional>
#include <ostream>
#include <string>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc::cli {

int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"ngrc: learn and control nonlinear maps with next-generation reservoir computing"};
  app.name("ngrc");
  app.require_subcommand(1);
  app.set_version_flag("--version",
                       std::string(ngrc::version()) + " (" + std::string(ngrc::git_hash()) + ")");
  app.footer(
      "Run 'ngrc SUBCOMMAND --help' for a subcommand's flags.\n"
      "Exit codes: 0 ok, 1 bad input or failure, 2 bad command line.");
  Context ctx{out, err, {}};
  // One line per subcommand (each defined in its cmd_<name>.cpp).
  add_orbits_command(app, ctx);
  add_train_command(app, ctx);
  add_control_command(app, ctx);
  add_reproduce_command(app, ctx);
  add_run_command(app, ctx);
  // CLI11 would call an unknown first word "A subcommand is required".
  if (argc > 1 && argv[1][0] != '-') {
    std::string known;
    bool found = false;
    for (const CLI::App* sub : app.get_subcommands(std::function<bool(CLI::App*)>{})) {
      found = found || sub->get_name() == argv[1];
      known += (known.empty() ? "" : ", ") + sub->get_name();
    }
    if (!found) {
      err << "ngrc: error: unknown subcommand '" << argv[1] << "' (known: " << known << ")\n";
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    out << app.help();  // the chosen subcommand's help, if one was given
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    out << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::CallForVersion& e) {
    out << e.what() << "\n";
    return 0;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return 0;
    err << "ngrc: error: " << e.what() << "\n"
        << "Run 'ngrc --help' or 'ngrc SUBCOMMAND --help' for usage.\n";
    return 2;
  }
  try {
    return ctx.action ? ctx.action() : 0;
  } catch (const ngrc::InputError& e) {
    err << "ngrc: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    err << "ngrc: error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace ngrc::cli
