// ngrc serve: the online controller (Eq. 8, online_controller.hpp) as a
// process for hardware in the loop. The protocol is in serve.hpp (and
// docs/serve.md); this file moves its lines over stdin/stdout or over a UDP
// socket bound to a loopback address, one datagram per measurement.
//
// A session ends at the end of stdin, at an empty datagram (UDP), or at
// SIGINT / SIGTERM: the summary goes to stderr and the exit code is 0. A bad
// line under --on-bad-input stop ends it with exit code 1.
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <memory>
#include <optional>
#include <ostream>
#include <string>

#include "cli.hpp"
#include "common_options.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/online_controller.hpp"
#include "ngrc/experiments/target_syntax.hpp"
#include "serve.hpp"

namespace ngrc::cli {

namespace {

struct ServeFlags {
  PlantFlags plant;
  ActuatorFlags actuator;
  std::string model;
  std::string target;
  std::string gain;
  std::string udp;
  BadInputPolicy on_bad_input = BadInputPolicy::hold;
};

// ---- Signals ------------------------------------------------------------------
// SIGINT and SIGTERM end a session like the end of its input. The handler
// writes one byte to a pipe that the transport polls beside its input (the
// self-pipe trick: no signal is lost between a check and a blocking read).
// SIGPIPE is ignored, so that a reader that has gone shows up as a failed
// write rather than killing the process before the summary.
volatile std::sig_atomic_t g_serve_signal = 0;
int g_signal_pipe = -1;  // write end

extern "C" void on_serve_signal(int signal) {
  const int saved = errno;
  g_serve_signal = signal;
  const char byte = 1;
  if (g_signal_pipe >= 0) (void)!::write(g_signal_pipe, &byte, 1);
  errno = saved;
}

class ServeSignals {
 public:
  ServeSignals() {
    int fds[2] = {-1, -1};
    if (::pipe(fds) != 0)
      throw InputError(fmt::format("cannot create a pipe: {}", strerror(errno)));
    for (int fd : fds) {
      ::fcntl(fd, F_SETFD, FD_CLOEXEC);
      ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
    }
    read_end_ = fds[0];
    write_end_ = fds[1];
    g_serve_signal = 0;
    g_signal_pipe = write_end_;
    struct sigaction action {};
    action.sa_handler = on_serve_signal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = 0;  // no SA_RESTART: a blocked call returns EINTR
    sigaction(SIGINT, &action, &previous_int_);
    sigaction(SIGTERM, &action, &previous_term_);
    struct sigaction ignore {};
    ignore.sa_handler = SIG_IGN;
    sigemptyset(&ignore.sa_mask);
    sigaction(SIGPIPE, &ignore, &previous_pipe_);
  }
  ~ServeSignals() {
    sigaction(SIGINT, &previous_int_, nullptr);
    sigaction(SIGTERM, &previous_term_, nullptr);
    sigaction(SIGPIPE, &previous_pipe_, nullptr);
    g_signal_pipe = -1;
    ::close(read_end_);
    ::close(write_end_);
  }
  ServeSignals(const ServeSignals&) = delete;
  ServeSignals& operator=(const ServeSignals&) = delete;

  /// The descriptor that becomes readable when a signal has arrived.
  [[nodiscard]] int fd() const { return read_end_; }
  /// The signal caught (0: none).
  [[nodiscard]] static int caught() { return g_serve_signal; }

 private:
  int read_end_ = -1;
  int write_end_ = -1;
  struct sigaction previous_int_ {};
  struct sigaction previous_term_ {};
  struct sigaction previous_pipe_ {};
};

// Waits until `fd` is readable (true) or a signal arrived (false).
bool wait_readable(int fd, const ServeSignals& signals) {
  while (true) {
    if (ServeSignals::caught() != 0) return false;
    pollfd fds[2] = {{fd, POLLIN, 0}, {signals.fd(), POLLIN, 0}};
    const int r = ::poll(fds, 2, -1);
    if (r < 0) {
      if (errno == EINTR) continue;
      throw InputError(fmt::format("poll failed: {}", strerror(errno)));
    }
    if (fds[1].revents != 0 || ServeSignals::caught() != 0) return false;
    if (fds[0].revents != 0) return true;
  }
}

std::string signal_name(int signal) {
  return signal == SIGINT ? "SIGINT" : "SIGTERM";
}

// ---- Transports ----------------------------------------------------------------

// stdin -> stdout, one line per measurement. Returns the exit code.
int serve_stdio(ServeSession& session, Context& ctx) {
  const ServeSignals signals;
  LineSplitter splitter;
  std::string answer;
  std::string buffer(kMaxLineBytes, '\0');
  const auto handle = [&](const LineSplitter::Line& line) {
    const Reply reply = line.overlong ? session.handle_overlong(line.bytes, answer)
                                      : session.handle_line(line.text, answer);
    if (reply == Reply::answer) {
      ctx.out << answer;
      ctx.out.flush();
      if (!ctx.out) throw InputError("cannot write the answer to stdout (has the reader gone?)");
    }
    return reply;
  };
  std::string ending = "end of input";
  while (true) {
    if (!wait_readable(STDIN_FILENO, signals)) {
      ending = "stopped by " + signal_name(ServeSignals::caught());
      break;
    }
    const ssize_t n = ::read(STDIN_FILENO, buffer.data(), buffer.size());
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      throw InputError(fmt::format("cannot read stdin: {}", strerror(errno)));
    }
    if (n == 0) {
      if (const auto last = splitter.finish()) {
        if (handle(*last) == Reply::stop) {
          ctx.err << "ngrc serve: stopped at a bad line: " << session.summary() << "\n";
          return 1;
        }
      }
      break;
    }
    splitter.append({buffer.data(), static_cast<std::size_t>(n)});
    while (const auto line = splitter.next()) {
      if (handle(*line) == Reply::stop) {
        ctx.err << "ngrc serve: stopped at a bad line: " << session.summary() << "\n";
        return 1;
      }
    }
  }
  ctx.err << "ngrc serve: " << ending << ": " << session.summary() << "\n";
  return 0;
}

// One socket, closed on every path.
class Socket {
 public:
  explicit Socket(int fd) : fd_(fd) {}
  ~Socket() {
    if (fd_ >= 0) ::close(fd_);
  }
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;
  [[nodiscard]] int fd() const { return fd_; }

 private:
  int fd_;
};

// A loopback UDP socket: one datagram in, one datagram back to its sender.
int serve_udp(ServeSession& session, const LoopbackAddress& address, std::string_view flag,
              Context& ctx) {
  const std::string where = fmt::format("{} '{}'", flag, format_address(address));
  const Socket socket(::socket(address.ipv6 ? AF_INET6 : AF_INET, SOCK_DGRAM, 0));
  if (socket.fd() < 0) {
    throw InputError(fmt::format("{}: cannot create a UDP socket: {}", where, strerror(errno)));
  }
  ::fcntl(socket.fd(), F_SETFD, FD_CLOEXEC);
  sockaddr_storage storage{};
  socklen_t length = 0;
  if (address.ipv6) {
    sockaddr_in6 a{};
    a.sin6_family = AF_INET6;
    a.sin6_port = htons(static_cast<std::uint16_t>(address.port));
    std::memcpy(&a.sin6_addr, address.bytes.data(), 16);
    std::memcpy(&storage, &a, sizeof(a));
    length = sizeof(a);
  } else {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(address.port));
    std::memcpy(&a.sin_addr, address.bytes.data(), 4);
    std::memcpy(&storage, &a, sizeof(a));
    length = sizeof(a);
  }
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the sockets API
  auto* generic = reinterpret_cast<sockaddr*>(&storage);
  if (::bind(socket.fd(), generic, length) != 0) {
    throw InputError(fmt::format("{}: cannot bind: {}", where, strerror(errno)));
  }
  // The port actually bound (an ephemeral one for port 0).
  socklen_t bound_length = sizeof(storage);
  ::getsockname(socket.fd(), generic, &bound_length);
  LoopbackAddress bound = address;
  if (address.ipv6) {
    sockaddr_in6 a{};
    std::memcpy(&a, &storage, sizeof(a));
    bound.port = ntohs(a.sin6_port);
  } else {
    sockaddr_in a{};
    std::memcpy(&a, &storage, sizeof(a));
    bound.port = ntohs(a.sin_port);
  }

  const ServeSignals signals;
  ctx.err << "ngrc serve: listening on udp " << format_address(bound) << "\n";
  ctx.err.flush();

  // One byte more than the longest line and its '\n', so that a longer
  // datagram is seen as longer (MSG_TRUNC gives its real length).
  std::string buffer(kMaxLineBytes + 2, '\0');
  std::string answer;
  long unsent = 0;
  std::string ending;
  while (true) {
    if (!wait_readable(socket.fd(), signals)) {
      ending = "stopped by " + signal_name(ServeSignals::caught());
      break;
    }
    sockaddr_storage peer{};
    socklen_t peer_length = sizeof(peer);
    // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the sockets API
    auto* peer_address = reinterpret_cast<sockaddr*>(&peer);
    const ssize_t n = ::recvfrom(socket.fd(), buffer.data(), buffer.size(), MSG_TRUNC, peer_address,
                                 &peer_length);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      // E.g. ECONNREFUSED reported for an earlier answer: not fatal.
      ctx.err << fmt::format("ngrc serve: receiving a datagram failed: {}\n", strerror(errno));
      continue;
    }
    if (n == 0) {
      ending = "an empty datagram ended the session";
      break;
    }
    auto size = static_cast<std::size_t>(n);
    Reply reply = Reply::none;
    if (size > buffer.size()) {
      reply = session.handle_overlong(size, answer);
    } else {
      std::string_view text(buffer.data(), size);
      if (text.back() == '\n') text.remove_suffix(1);  // one trailing newline is allowed
      reply = text.size() > kMaxLineBytes ? session.handle_overlong(text.size(), answer)
                                          : session.handle_line(text, answer);
    }
    if (reply == Reply::stop) {
      ctx.err << "ngrc serve: stopped at a bad datagram: " << session.summary() << "\n";
      return 1;
    }
    if (reply == Reply::answer &&
        ::sendto(socket.fd(), answer.data(), answer.size(), 0, peer_address, peer_length) < 0) {
      ++unsent;
      ctx.err << fmt::format("ngrc serve: datagram {}: cannot send the answer: {}\n",
                             session.counts().lines, strerror(errno));
    }
  }
  ctx.err << "ngrc serve: " << ending << ": "
          << session.summary(fmt::format("{} answer{} not sent", unsent, unsent == 1 ? "" : "s"))
          << "\n";
  return 0;
}

// ---- The command --------------------------------------------------------------

int run_serve(const ServeFlags& flags, Context& ctx) {
  // Everything is checked before the session starts: the address first (no
  // model is read for an address that would be refused).
  std::optional<LoopbackAddress> address;
  if (!flags.udp.empty()) address = parse_loopback_address(flags.udp, "--udp");

  const std::string where = fmt::format("--model '{}'", flags.model);
  const Model model = Model::load(flags.model);
  const FeatureSpec& spec = model.spec();
  if (spec.control_dim == 0) {
    throw InputError(
        fmt::format("{}: the model is autonomous (no controls): nothing to serve", where));
  }

  // fixed:N and orbit:P are found on the plant: the one the model records, or
  // --plant/--map/--flow. seq: and file: need none, so a model that records no
  // plant serves them as it is; a plant that is known is still checked
  // against the model.
  const std::string_view kind = std::string_view(flags.target).substr(0, flags.target.find(':'));
  const bool needs_plant = kind == "fixed" || kind == "orbit";
  const TrainingInfo& info = model.info();
  const bool plant_known = !info.plant.name.empty() || !info.plant.equations.empty() ||
                           flags.plant.name_option->count() > 0 || flags.plant.equations() ||
                           !flags.plant.params.empty();
  std::optional<DesiredTrajectory> target;
  if (needs_plant || plant_known) {
    const std::unique_ptr<Plant> plant = flags.plant.make_for(model, where);
    with_context(where, [&] { model.check_compatible(*plant); });
    target.emplace(parse_target(flags.target, *plant, spec, "--target"));
  } else {
    target.emplace(parse_target(flags.target, spec, "--target"));
  }
  const Eigen::MatrixXd gain = parse_gain(flags.gain, spec.output_dim(), "--gain");
  const ActuatorLimits limits = flags.actuator.resolve(spec.control_dim);
  OnlineController controller =
      with_context(where, [&] { return OnlineController(model, gain, *target, limits); });
  ServeSession session(std::move(controller), flags.on_bad_input, ctx.err,
                       address ? "datagram" : "line");

  if (address) return serve_udp(session, *address, "--udp", ctx);
  ctx.err << fmt::format("ngrc serve: reading measurements ({}) from stdin, one per line\n",
                         fmt::join(spec.state_names, " "));
  ctx.err.flush();
  return serve_stdio(session, ctx);
}

}  // namespace

void add_serve_command(CLI::App& app, Context& ctx) {
  auto flags = std::make_shared<ServeFlags>();
  CLI::App* cmd = app.add_subcommand(
      "serve",
      "Run a trained model's controller (Eq. 8) as a process: one measurement in, one u out.");
  cmd->footer(fmt::format(
      "Protocol (docs/serve.md): one measurement per line on stdin, the model's state in the "
      "order of\nits state names, values separated by spaces and/or a comma, e.g. '0.63 0.19' "
      "for henon (x y).\nAn optional leading frame counter (a non-negative integer, as an extra "
      "first value) is echoed.\nBlank lines and lines starting with '#' get no answer. Every "
      "other line gets one answer line on\nstdout, '[frame ]u_1[ u_2 ...]', in exact round-trip "
      "decimal, flushed at once.\n"
      "A malformed line (wrong count, not a number, nan/inf, a bad frame counter, over {} "
      "bytes)\ngets one message on stderr naming its line number, and the fallback of "
      "--on-bad-input:\nhold (the last u sent; 0 before the first), zero, or stop (no answer, "
      "exit code 1). A bad line\ndoes not advance the controller. A u that comes out non-finite "
      "is reported and replaced the same way.\n"
      "--udp ADDR:PORT (127.x.y.z, localhost or [::1] only; PORT 0: an ephemeral port, printed "
      "on stderr):\none datagram per measurement, the answer sent back to its sender as one "
      "datagram.\n"
      "The session ends at the end of stdin, at an empty datagram, or at SIGINT/SIGTERM: a "
      "summary on\nstderr and exit code 0.\n"
      "With --model, fixed:N and orbit:P targets are found on the plant the model records, or "
      "the one\n--plant/--param/--map/--flow give; seq: and file: targets need no plant.\n"
      "Exit codes: 0 at the end of the session; 1 bad input (before the start) or a bad line "
      "with\n--on-bad-input stop; 2 bad command line.",
      kMaxLineBytes));
  flags->plant.add(*cmd, false);
  cmd->add_option("--model", flags->model, "the model file (from ngrc train)")
      ->type_name("FILE")
      ->required()
      ->check(non_empty());
  cmd->add_option("--target", flags->target,
                  "Y_des: fixed:N, orbit:P[@J], seq:v1,v2,... or file:PATH (as in ngrc control)")
      ->type_name("SPEC")
      ->required();
  cmd->add_option("--gain", flags->gain,
                  "K: a scalar (K = k I) or a row-major matrix with ';' between rows")
      ->type_name("K")
      ->required();
  flags->actuator.add(*cmd);
  add_enum(*cmd, "--on-bad-input", flags->on_bad_input,
           "the answer to a malformed line: hold (the last u sent), zero, or stop (exit 1)");
  cmd->add_option("--udp", flags->udp,
                  "serve on a loopback UDP socket instead of stdin/stdout, e.g. 127.0.0.1:5000 "
                  "(port 0: ephemeral)")
      ->type_name("ADDR:PORT")
      ->check(non_empty());
  cmd->callback([flags, &ctx] { ctx.action = [flags, &ctx] { return run_serve(*flags, ctx); }; });
}

}  // namespace ngrc::cli
