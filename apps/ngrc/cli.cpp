#include "cli.hpp"

#include <atomic>
#include <csignal>
#include <exception>
#include <functional>
#include <ostream>
#include <string>
#include <string_view>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc::cli {

namespace {

// ---- Stop signals ------------------------------------------------------------
// SIGINT and SIGTERM set one flag that the Monte-Carlo engine polls between
// trials; the run then removes its temporary folder and returns. Only
// lock-free atomics are touched in the handler (async-signal-safe).
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free);
std::atomic<bool> g_cancel{false};
std::atomic<int> g_signal{0};

extern "C" void on_stop_signal(int signal) {
  g_signal.store(signal);
  g_cancel.store(true);
  // A second Ctrl-C or TERM is not ignored: it ends the process at once.
  std::signal(signal, SIG_DFL);
}

// Installs the handlers for its lifetime and restores the previous ones.
class StopSignals {
 public:
  StopSignals() {
    g_cancel.store(false);
    g_signal.store(0);
    previous_int_ = std::signal(SIGINT, on_stop_signal);
    previous_term_ = std::signal(SIGTERM, on_stop_signal);
  }
  ~StopSignals() {
    std::signal(SIGINT, previous_int_);
    std::signal(SIGTERM, previous_term_);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  void (*previous_int_)(int) = SIG_DFL;
  void (*previous_term_)(int) = SIG_DFL;
};

// One argument as a POSIX shell word: unchanged if it holds only characters
// that no shell treats specially, else in single quotes (' written as '\'').
std::string shell_quote(std::string_view arg) {
  const bool plain = !arg.empty() && arg.find_first_not_of(
                                         "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                         "0123456789_-+./:,=@%") == std::string_view::npos;
  if (plain) return std::string(arg);
  std::string quoted = "'";
  for (char c : arg) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

}  // namespace

int Context::interrupted_exit_code() const {
  const int signal = g_signal.load();
  return 128 + (signal != 0 ? signal : SIGINT);
}

std::string shell_command_line(int argc, const char* const* argv) {
  std::string line = "ngrc";
  for (int i = 1; i < argc; ++i) line += " " + shell_quote(argv[i]);
  return line;
}

int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"ngrc: learn and control nonlinear maps with next-generation reservoir computing"};
  app.name("ngrc");
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(ngrc::version()) + " (" +
                                        std::string(ngrc::git_hash()) + ", instruction set " +
                                        std::string(ngrc::instruction_set()) + ")");
  app.footer(
      "Run 'ngrc SUBCOMMAND --help' for a subcommand's flags.\n"
      "Exit codes: 0 ok, 1 bad input (including a refused flag value) or failure, 2 bad command "
      "line,\n128 + signal when reproduce or run is stopped by SIGINT or SIGTERM.");
  Context ctx{out, err, {}, shell_command_line(argc, argv)};
  // One line per subcommand (each defined in its cmd_<name>.cpp).
  add_plants_command(app, ctx);
  add_orbits_command(app, ctx);
  add_train_command(app, ctx);
  add_control_command(app, ctx);
  add_reproduce_command(app, ctx);
  add_run_command(app, ctx);
  add_forecast_command(app, ctx);
  add_simulate_command(app, ctx);
  add_serve_command(app, ctx);
  add_export_command(app, ctx);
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
  } catch (const CLI::ValidationError& e) {
    // A value refused by its validator (flag_values.hpp): bad input, one line
    // naming the flag and the text.
    err << "ngrc: error: " << e.what() << "\n";
    return 1;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return 0;
    err << "ngrc: error: " << e.what() << "\n"
        << "Run 'ngrc --help' or 'ngrc SUBCOMMAND --help' for usage.\n";
    return 2;
  } catch (const ngrc::InputError& e) {
    err << "ngrc: error: " << e.what() << "\n";
    return 1;
  }
  try {
    if (!ctx.action) return 0;
    if (!ctx.cancellable) return ctx.action();
    const StopSignals signals;
    ctx.cancel = &g_cancel;
    return ctx.action();
  } catch (const ngrc::InputError& e) {
    err << "ngrc: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    err << "ngrc: error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace ngrc::cli
