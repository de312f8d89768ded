// ngrc serve, end to end: the real binary (${NGRC_BINARY_DIR}/bin/ngrc) is
// spawned with pipes, and this process plays the plant. The paper's task
// P_U1 -> P_U2 with K = 0.9 (Sec. VI B) must settle at iteration 48 as it does
// in-process, every u must equal an in-process OnlineController's bit for bit,
// malformed lines must get the documented fallback, and the UDP transport
// must answer on loopback only.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/online_controller.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/experiments/target_syntax.hpp"
#include "test_helpers.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kNgrc = std::string(NGRC_BINARY_DIR) + "/bin/ngrc";

// ---- A child process with pipes -----------------------------------------------

class Child {
 public:
  /// Spawns ngrc with `args`; stdin and stdout are pipes; stderr is a pipe
  /// too (read it with read_err_line / the rest with finish()).
  explicit Child(const std::vector<std::string>& args) {
    int in[2];
    int out[2];
    int err[2];
    if (::pipe(in) != 0 || ::pipe(out) != 0 || ::pipe(err) != 0) throw std::runtime_error("pipe");
    std::vector<std::string> argv_text{kNgrc};
    argv_text.insert(argv_text.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_text) argv.push_back(a.data());
    argv.push_back(nullptr);
    // A child that refuses its arguments exits before it reads stdin; writing
    // to it must then fail with EPIPE (see write), not kill the test with
    // SIGPIPE. The child gets the default disposition back before exec.
    static const bool sigpipe_ignored = std::signal(SIGPIPE, SIG_IGN) != SIG_ERR;
    if (!sigpipe_ignored) throw std::runtime_error("signal(SIGPIPE)");
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork");
    if (pid_ == 0) {
      // Only async-signal-safe calls between fork and exec.
      std::signal(SIGPIPE, SIG_DFL);
      ::dup2(in[0], STDIN_FILENO);
      ::dup2(out[1], STDOUT_FILENO);
      ::dup2(err[1], STDERR_FILENO);
      for (int fd : {in[0], in[1], out[0], out[1], err[0], err[1]}) ::close(fd);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(in[0]);
    ::close(out[1]);
    ::close(err[1]);
    in_ = in[1];
    out_ = out[0];
    err_ = err[0];
  }
  ~Child() {
    close_stdin();
    if (out_ >= 0) ::close(out_);
    if (err_ >= 0) ::close(err_);
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  [[nodiscard]] pid_t pid() const { return pid_; }

  void write(std::string_view text) const {
    while (!text.empty()) {
      const ssize_t n = ::write(in_, text.data(), text.size());
      if (n < 0 && errno == EINTR) continue;
      // The child has exited without reading everything (it refused its
      // arguments, or stopped): finish() reports its exit code and stderr.
      if (n < 0 && errno == EPIPE) return;
      if (n <= 0) throw std::runtime_error("write to the child failed");
      text.remove_prefix(static_cast<std::size_t>(n));
    }
  }
  void close_stdin() {
    if (in_ >= 0) ::close(in_);
    in_ = -1;
  }
  /// One line of stdout (without '\n'); nothing at EOF.
  std::optional<std::string> read_line() { return line_from(out_, out_buffer_); }
  /// One line of stderr.
  std::optional<std::string> read_err_line() { return line_from(err_, err_buffer_); }

  struct Result {
    int code = -1;
    std::string out;  ///< stdout not read by read_line
    std::string err;  ///< stderr not read by read_err_line
  };
  /// Closes stdin, reads stdout and stderr to EOF and waits for the exit.
  Result finish() {
    close_stdin();
    Result r;
    r.out = std::move(out_buffer_);
    r.err = std::move(err_buffer_);
    drain(r);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    exited_ = true;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return r;
  }

 private:
  static std::optional<std::string> line_from(int fd, std::string& buffer) {
    while (true) {
      const std::size_t newline = buffer.find('\n');
      if (newline != std::string::npos) {
        std::string line = buffer.substr(0, newline);
        buffer.erase(0, newline + 1);
        return line;
      }
      char chunk[4096];
      const ssize_t n = ::read(fd, chunk, sizeof(chunk));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return std::nullopt;
      buffer.append(chunk, static_cast<std::size_t>(n));
    }
  }
  // Both pipes at once, so that neither side blocks on a full pipe.
  void drain(Result& r) {
    bool out_open = true;
    bool err_open = true;
    while (out_open || err_open) {
      pollfd fds[2] = {{out_open ? out_ : -1, POLLIN, 0}, {err_open ? err_ : -1, POLLIN, 0}};
      if (::poll(fds, 2, -1) < 0) {
        if (errno == EINTR) continue;
        throw std::runtime_error("poll");
      }
      for (int k = 0; k < 2; ++k) {
        if (fds[k].revents == 0) continue;
        char chunk[4096];
        const ssize_t n = ::read(fds[k].fd, chunk, sizeof(chunk));
        if (n > 0) {
          (k == 0 ? r.out : r.err).append(chunk, static_cast<std::size_t>(n));
        } else if (n == 0 || errno != EINTR) {
          (k == 0 ? out_open : err_open) = false;
        }
      }
    }
  }

  pid_t pid_ = -1;
  int in_ = -1;
  int out_ = -1;
  int err_ = -1;
  bool exited_ = false;
  std::string out_buffer_;
  std::string err_buffer_;
};

/// Runs ngrc with `args` and `input` on stdin to the end.
Child::Result run_ngrc(const std::vector<std::string>& args, const std::string& input = "") {
  Child child(args);
  child.write(input);
  return child.finish();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// The stderr lines that report a bad input line.
std::vector<std::string> bad_line_messages(const std::string& err) {
  std::vector<std::string> found;
  for (const auto& line : lines_of(err)) {
    if (line.starts_with("ngrc serve: line ") || line.starts_with("ngrc serve: datagram ")) {
      found.push_back(line);
    }
  }
  return found;
}

// An answer field read exactly (the answers are shortest round-trip text).
double exact(std::string_view text) {
  double v = 0.0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size()) {
    ADD_FAILURE() << "not a number in an answer: '" << text << "'";
  }
  return v;
}

// The values of a line (spaces and commas both separate).
std::vector<std::string> fields(std::string line) {
  std::replace(line.begin(), line.end(), ',', ' ');
  std::vector<std::string> out;
  std::istringstream in(line);
  for (std::string f; in >> f;) out.push_back(f);
  return out;
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// ---- The model, trained by the CLI ---------------------------------------------

// `ngrc train --out m.json`: the paper's Henon model (Sec. VI A), written once
// per test process into its own folder (removed at exit).
struct ModelFolder {
  fs::path dir =
      fs::path(::testing::TempDir()) / ("ngrc_serve_model_" + std::to_string(::getpid()));
  fs::path file = dir / "m.json";
  ModelFolder() {
    fs::create_directories(dir);
    const Child::Result r = run_ngrc({"train", "--out", file.string()});
    if (r.code != 0) throw std::runtime_error("ngrc train failed: " + r.err);
  }
  ~ModelFolder() {
    std::error_code ignored;
    fs::remove_all(dir, ignored);
  }
  ModelFolder(const ModelFolder&) = delete;
  ModelFolder& operator=(const ModelFolder&) = delete;
};

const fs::path& model_file() {
  static const ModelFolder folder;
  return folder.file;
}

struct Reference {
  ngrc::Model model;
  std::unique_ptr<ngrc::Plant> plant;
  Eigen::Vector2d p1;  // P_U1
  Eigen::Vector2d p2;  // P_U2
};

const Reference& reference() {
  static const Reference r = [] {
    Reference ref{ngrc::Model::load(model_file()), ngrc::make_plant("henon"), {}, {}};
    ref.p1 = ngrc::find_orbit(*ref.plant, 1, 1).points.row(0).transpose();
    ref.p2 = ngrc::find_orbit(*ref.plant, 1, 2).points.row(0).transpose();
    return ref;
  }();
  return r;
}

// The in-process controller that `ngrc serve --target fixed:2 --gain 0.9` runs.
ngrc::OnlineController reference_controller(const std::string& target = "fixed:2",
                                            double gain = 0.9) {
  const Reference& ref = reference();
  const auto& spec = ref.model.spec();
  return ngrc::OnlineController(
      ref.model, gain * Eigen::MatrixXd::Identity(spec.output_dim(), spec.output_dim()),
      ngrc::parse_target(target, *ref.plant, spec, "--target"));
}

// The Henon map with u on x (a = 1.4, b = 0.3), in the arithmetic order of
// the library's plant.
Eigen::Vector2d henon_step(const Eigen::Vector2d& s, double u) {
  return {1.0 - 1.4 * s(0) * s(0) + s(1) + 1.0 * u, 0.3 * s(0)};
}

std::string state_line(const Eigen::Vector2d& s) {
  return ngrc::format_double(s(0)) + " " + ngrc::format_double(s(1)) + "\n";
}

std::vector<std::string> serve_args(std::vector<std::string> extra = {}) {
  std::vector<std::string> args{"serve",  "--model", model_file().string(), "--target", "fixed:2",
                                "--gain", "0.9"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

// ---- The paper's task through a pipe ---------------------------------------------

TEST(Serve, DrivesHenonFromPU1ToPU2AndSettlesAtIteration48) {
  const Reference& ref = reference();
  ngrc::OnlineController in_process = reference_controller();
  Child server(serve_args());

  // Iterations 0..100: the state X_i goes out, u_i comes back, X_{i+1} =
  // henon(X_i, u_i). The relative error of Sec. VI B: |x_i - x*_2| / |x*_2|.
  constexpr int kSteps = 100;
  Eigen::Vector2d s = ref.p1;
  std::optional<int> first_below;
  std::vector<double> relative_error;
  for (int i = 0; i <= kSteps; ++i) {
    relative_error.push_back(std::abs(s(0) - ref.p2(0)) / std::abs(ref.p2(0)));
    if (!first_below && relative_error.back() < 0.01) first_below = i;
    server.write(state_line(s));
    const std::optional<std::string> answer = server.read_line();
    ASSERT_TRUE(answer.has_value()) << "no answer at iteration " << i;
    const auto f = fields(*answer);
    ASSERT_EQ(f.size(), 1u) << *answer;
    const double u = exact(f[0]);
    const std::array<double, 2> x{s(0), s(1)};
    const double expected = in_process.step(x)[0];
    ASSERT_TRUE(same_bits(u, expected)) << "iteration " << i << ": served " << *answer
                                        << ", in-process " << ngrc::format_double(expected);
    s = henon_step(s, u);
  }
  ASSERT_TRUE(first_below.has_value());
  EXPECT_EQ(*first_below, 48);
  // Settled: it stays below 1% from there on (Eq. 10 with K = 0.9).
  for (int i = 48; i <= kSteps; ++i) EXPECT_LT(relative_error[static_cast<std::size_t>(i)], 0.01);

  const Child::Result r = server.finish();
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("ngrc serve: end of input: 101 lines, 101 measurements, 101 answers, 0 bad "
                       "lines, 0 non-finite u, 0 saturated steps"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(bad_line_messages(r.err).empty()) << r.err;
}

// ---- Malformed lines ----------------------------------------------------------------

// One input line of the script and whether it should get an answer.
struct ScriptLine {
  std::string text;
  enum Kind { measurement, bad, silent } kind;
  std::optional<std::uint64_t> frame;  // echoed in the answer
};

// A run of the paper's task with malformed lines interleaved; returns the
// expected answers (in-process, with the fallback of `policy`), the numbers
// of the bad lines, and the input.
struct Expected {
  std::string input;
  std::vector<std::string> answers;
  std::vector<long> bad_lines;
};

Expected expected_answers(const std::vector<ScriptLine>& script, const std::string& policy) {
  ngrc::OnlineController controller = reference_controller();
  Expected e;
  double last_sent = 0.0;
  long number = 0;
  for (const auto& line : script) {
    ++number;
    e.input += line.text + "\n";
    if (line.kind == ScriptLine::silent) continue;
    std::optional<double> u;
    if (line.kind == ScriptLine::measurement) {
      const auto f = fields(line.text);
      std::vector<double> x;
      for (std::size_t k = line.frame ? 1 : 0; k < f.size(); ++k) x.push_back(exact(f[k]));
      const double computed = controller.step(x)[0];
      if (std::isfinite(computed)) u = computed;
    }
    if (!u) {
      e.bad_lines.push_back(number);
      if (policy == "stop") break;
      u = policy == "hold" ? last_sent : 0.0;
    } else {
      last_sent = *u;
    }
    e.answers.push_back((line.frame ? std::to_string(*line.frame) + " " : "") +
                        ngrc::format_double(*u));
  }
  return e;
}

// The paper's states from P_U1 under the in-process loop, as measurement
// lines (so that the malformed lines sit inside a real control run).
std::vector<ScriptLine> malformed_script() {
  const Reference& ref = reference();
  ngrc::OnlineController c = reference_controller();
  Eigen::Vector2d s = ref.p1;
  std::vector<Eigen::Vector2d> states;
  for (int i = 0; i < 8; ++i) {
    states.push_back(s);
    const std::array<double, 2> x{s(0), s(1)};
    s = henon_step(s, c.step(x)[0]);
  }
  const auto m = [&](int i) {
    return ScriptLine{ngrc::format_double(states[i](0)) + " " + ngrc::format_double(states[i](1)),
                      ScriptLine::measurement,
                      {}};
  };
  const auto bad = [](std::string text, std::optional<std::uint64_t> frame = {}) {
    return ScriptLine{std::move(text), ScriptLine::bad, frame};
  };
  const auto silent = [](std::string text) {
    return ScriptLine{std::move(text), ScriptLine::silent, {}};
  };
  const std::string x2 = ngrc::format_double(states[2](0));
  const std::string y2 = ngrc::format_double(states[2](1));
  return {
      bad("garbage"),  // before the first answer: hold gives 0
      m(0),
      bad("0.5"),      // one value
      bad("1 2 3 4"),  // four values
      silent("# a comment"),
      m(1),
      bad("nan 0.1"),
      bad("0.1 inf"),
      silent(""),
      silent("   \t"),
      {"17 " + x2 + ", " + y2, ScriptLine::measurement, 17},  // a frame counter, a comma
      bad("18 nan " + y2, 18),                                // bad value, frame echoed
      bad("-1 " + x2 + " " + y2),                             // bad frame counter
      bad("1.5 " + x2 + " " + y2),                            // not an integer
      bad("1,,2"),
      m(3),
      m(4),
      {"1e200 0", ScriptLine::measurement, {}},  // finite, but x^2 overflows: u is not finite
      m(5),
  };
}

void check_malformed_run(const std::string& policy) {
  SCOPED_TRACE("--on-bad-input " + policy);
  const std::vector<ScriptLine> script = malformed_script();
  const Expected e = expected_answers(script, policy);
  const Child::Result r = run_ngrc(serve_args({"--on-bad-input", policy}), e.input);
  EXPECT_EQ(r.code, policy == "stop" ? 1 : 0) << r.err;
  EXPECT_EQ(lines_of(r.out), e.answers) << r.err;
  // One message per bad line, naming its number, in order.
  const std::vector<std::string> messages = bad_line_messages(r.err);
  ASSERT_EQ(messages.size(), e.bad_lines.size()) << r.err;
  for (std::size_t k = 0; k < messages.size(); ++k) {
    EXPECT_TRUE(
        messages[k].starts_with("ngrc serve: line " + std::to_string(e.bad_lines[k]) + ": "))
        << messages[k];
  }
}

TEST(Serve, MalformedLinesGetTheHeldUAndTheStreamRecovers) {
  check_malformed_run("hold");
  // The messages say what is wrong.
  const Child::Result r =
      run_ngrc(serve_args(), "0.5\nnan 0.1\n1,,2\n-1 0.1 0.2\n0.1 0.2 0.3 0.4\n1e200 0\n");
  const std::vector<std::string> m = bad_line_messages(r.err);
  ASSERT_EQ(m.size(), 6u) << r.err;
  EXPECT_EQ(m[0],
            "ngrc serve: line 1: 1 value, expected 2 (x y), or 3 with a leading frame counter; "
            "answered with the last u sent (--on-bad-input hold)");
  EXPECT_NE(m[1].find("line 2: value 1 (x): 'nan' is not a finite number"), std::string::npos);
  EXPECT_NE(m[2].find("line 3: an empty value between two commas"), std::string::npos);
  EXPECT_NE(m[3].find("line 4: frame counter"), std::string::npos);
  EXPECT_NE(m[4].find("line 5: 4 values, expected 2"), std::string::npos);
  EXPECT_NE(m[5].find("line 6: u_1 = "), std::string::npos);
  EXPECT_NE(m[5].find("is not finite"), std::string::npos);
  EXPECT_NE(r.err.find("6 lines, 6 measurements, 6 answers, 5 bad lines, 1 non-finite u"),
            std::string::npos)
      << r.err;
}

TEST(Serve, MalformedLinesGetZeroUnderOnBadInputZero) {
  check_malformed_run("zero");
}

TEST(Serve, OnBadInputStopExitsOneAtTheFirstBadLine) {
  check_malformed_run("stop");
  // A good line first, then the bad one: one answer, one message, exit 1.
  const Child::Result r =
      run_ngrc(serve_args({"--on-bad-input", "stop"}),
               state_line(reference().p1) + "x y\n" + state_line(reference().p1));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lines_of(r.out).size(), 1u);
  const std::vector<std::string> m = bad_line_messages(r.err);
  ASSERT_EQ(m.size(), 1u) << r.err;
  EXPECT_EQ(m[0],
            "ngrc serve: line 2: value 1 (x): 'x' is not a number; stopping (--on-bad-input stop)");
}

TEST(Serve, FrameCountersAreEchoed) {
  const Reference& ref = reference();
  ngrc::OnlineController c = reference_controller();
  const std::array<double, 2> x{ref.p1(0), ref.p1(1)};
  const std::string u0 = ngrc::format_double(c.step(x)[0]);
  const std::string u1 = ngrc::format_double(c.step(x)[0]);
  const std::string p = ngrc::format_double(ref.p1(0)) + "," + ngrc::format_double(ref.p1(1));
  const Child::Result r = run_ngrc(serve_args(), "0 " + p + "\n18446744073709551615 " + p + "\r\n");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "0 " + u0 + "\n18446744073709551615 " + u1 + "\n");
}

TEST(Serve, ALastLineWithoutNewlineIsAnswered) {
  const Child::Result r = run_ngrc(serve_args(), state_line(reference().p1) + "0.1 0.2");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(lines_of(r.out).size(), 2u);
}

TEST(Serve, EmptyInputExitsZeroWithASummary) {
  const Child::Result r = run_ngrc(serve_args(), "");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("end of input: 0 lines, 0 measurements, 0 answers"), std::string::npos)
      << r.err;
}

TEST(Serve, SigintEndsAStdinSessionWithExitZeroAndTheSummary) {
  Child server(serve_args());
  server.write(state_line(reference().p1));
  ASSERT_TRUE(server.read_line().has_value());  // the session is running
  ::kill(server.pid(), SIGINT);
  const Child::Result r = server.finish();
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("ngrc serve: stopped by SIGINT: 1 line, 1 measurement, 1 answer"),
            std::string::npos)
      << r.err;
}

TEST(Serve, ActuatorLimitsSaturateAndAreCounted) {
  // |u| <= 0.01 binds on the way from P_U1 to P_U2 (the first u is ~0.1).
  const Reference& ref = reference();
  Child server(serve_args({"--u-min", "-0.01", "--u-max", "0.01"}));
  Eigen::Vector2d s = ref.p1;
  for (int i = 0; i < 20; ++i) {
    server.write(state_line(s));
    const auto answer = server.read_line();
    ASSERT_TRUE(answer.has_value());
    const double u = exact(*answer);
    EXPECT_LE(std::abs(u), 0.01);
    s = henon_step(s, u);
    ASSERT_TRUE(s.allFinite());
  }
  const Child::Result r = server.finish();
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.err.find(" 0 saturated steps"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("saturated step"), std::string::npos) << r.err;
}

// ---- Errors before the start ---------------------------------------------------------

void expect_refused(const std::vector<std::string>& args, const std::string& fragment) {
  SCOPED_TRACE(fragment);
  const Child::Result r = run_ngrc(args, state_line(reference().p1));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.out, "");
  // Exactly one line: the error.
  const std::vector<std::string> lines = lines_of(r.err);
  ASSERT_EQ(lines.size(), 1u) << r.err;
  EXPECT_TRUE(lines[0].starts_with("ngrc: error: ")) << lines[0];
  EXPECT_NE(lines[0].find(fragment), std::string::npos) << lines[0];
}

TEST(Serve, RefusesAMissingModelFile) {
  ScratchDir dir("serve");
  const std::string missing = (dir.path() / "missing.json").string();
  expect_refused({"serve", "--model", missing, "--target", "fixed:2", "--gain", "0.9"}, missing);
}

TEST(Serve, RefusesABadGain) {
  expect_refused(
      {"serve", "--model", model_file().string(), "--target", "fixed:2", "--gain", "abc"},
      "--gain 'abc'");
  expect_refused(
      {"serve", "--model", model_file().string(), "--target", "fixed:2", "--gain", "0.9,0;0,0.9"},
      "--gain '0.9,0;0,0.9'");
}

TEST(Serve, RefusesABadTarget) {
  expect_refused(
      {"serve", "--model", model_file().string(), "--target", "fixed:99", "--gain", "0.9"},
      "--target 'fixed:99'");
  expect_refused({"serve", "--model", model_file().string(), "--target", "bogus", "--gain", "0.9"},
                 "--target 'bogus'");
}

TEST(Serve, RefusesZeroFallbackOutsideTheBounds) {
  expect_refused(serve_args({"--on-bad-input", "zero", "--u-min", "0.1"}),
                 "--on-bad-input zero: u = 0 is outside the actuator bounds");
}

// A refusal comes before serve reads a line: with more input than a pipe
// holds (1 MB), the writer meets a closed pipe every time. The refusal is
// still one clear message and exit code 1 (the harness takes EPIPE as the
// end of the child's reading; SIGPIPE used to kill the test instead).
TEST(Serve, ARefusalBeforeReadingIsReportedWhateverTheInput) {
  std::string input;
  while (input.size() < (1U << 20U)) input += state_line(reference().p1);
  const Child::Result r = run_ngrc(serve_args({"--on-bad-input", "zero", "--u-min", "0.1"}), input);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.out, "");
  const std::vector<std::string> lines = lines_of(r.err);
  ASSERT_EQ(lines.size(), 1U) << r.err;
  EXPECT_NE(lines[0].find("u = 0 is outside the actuator bounds"), std::string::npos) << lines[0];
}

TEST(Serve, SequenceTargetsNeedNoPlant) {
  // The model without its recorded plant (as from data): seq: serves, fixed:
  // asks for --plant.
  ScratchDir dir("serve");
  std::ifstream in(model_file());
  nlohmann::json j = nlohmann::json::parse(in);
  j["training"].erase("plant");
  const fs::path bare = dir.write("bare.json", j.dump());
  const std::vector<std::string> base{"serve", "--model", bare.string(), "--gain", "0.9"};

  std::vector<std::string> seq = base;
  seq.insert(seq.end(), {"--target", "seq:0.5"});
  const Child::Result r = run_ngrc(seq, state_line(reference().p1));
  EXPECT_EQ(r.code, 0) << r.err;
  // u_0 = W_u^-1 [Y_des,1 - F_hat(X_0) + K e_0], the same as in-process.
  const Reference& ref = reference();
  ngrc::OnlineController c(ref.model, 0.9 * Eigen::MatrixXd::Identity(1, 1),
                           ngrc::parse_target("seq:0.5", ref.model.spec(), "--target"));
  const std::array<double, 2> x{ref.p1(0), ref.p1(1)};
  EXPECT_EQ(r.out, ngrc::format_double(c.step(x)[0]) + "\n");

  std::vector<std::string> fixed = base;
  fixed.insert(fixed.end(), {"--target", "fixed:2"});
  expect_refused(fixed, "records no plant");
  fixed.insert(fixed.end(), {"--plant", "henon"});
  const Child::Result with_plant = run_ngrc(fixed, state_line(reference().p1));
  EXPECT_EQ(with_plant.code, 0) << with_plant.err;
  EXPECT_EQ(lines_of(with_plant.out).size(), 1u);
}

TEST(Serve, HelpDescribesTheProtocol) {
  const Child::Result r = run_ngrc({"serve", "--help"});
  EXPECT_EQ(r.code, 0);
  for (const char* fragment : {"frame counter", "--on-bad-input", "--udp", "hold", "'#'"}) {
    EXPECT_NE(r.out.find(fragment), std::string::npos) << fragment;
  }
}

// ---- UDP -----------------------------------------------------------------------------

class UdpClient {
 public:
  explicit UdpClient(int port) : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    server_.sin_family = AF_INET;
    server_.sin_port = htons(static_cast<std::uint16_t>(port));
    server_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~UdpClient() { ::close(fd_); }
  UdpClient(const UdpClient&) = delete;
  UdpClient& operator=(const UdpClient&) = delete;

  void send(std::string_view datagram) const {
    // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the sockets API
    const auto* to = reinterpret_cast<const sockaddr*>(&server_);
    ASSERT_EQ(::sendto(fd_, datagram.data(), datagram.size(), 0, to, sizeof(server_)),
              static_cast<ssize_t>(datagram.size()));
  }
  [[nodiscard]] std::string receive() const {
    char buf[65536];
    const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
    return n < 0 ? std::string("<recv failed>") : std::string(buf, static_cast<std::size_t>(n));
  }

 private:
  int fd_;
  sockaddr_in server_{};
};

// Reads stderr up to "ngrc serve: listening on udp 127.0.0.1:PORT"; the port.
int listening_port(Child& server) {
  const std::string prefix = "ngrc serve: listening on udp 127.0.0.1:";
  while (const auto line = server.read_err_line()) {
    if (line->starts_with(prefix)) return std::stoi(line->substr(prefix.size()));
  }
  ADD_FAILURE() << "the server never said where it listens";
  return -1;
}

TEST(Serve, UdpRoundTripOnAnEphemeralLoopbackPort) {
  const Reference& ref = reference();
  ngrc::OnlineController c = reference_controller();
  Child server(serve_args({"--udp", "127.0.0.1:0"}));
  const int port = listening_port(server);
  ASSERT_GT(port, 0);
  const UdpClient client(port);

  // The same loop as over the pipe, one datagram each way, for 60 steps.
  Eigen::Vector2d s = ref.p1;
  for (int i = 0; i < 60; ++i) {
    client.send(state_line(s));
    const std::string answer = client.receive();
    const std::array<double, 2> x{s(0), s(1)};
    const double expected = c.step(x)[0];
    ASSERT_EQ(answer, ngrc::format_double(expected) + "\n") << "iteration " << i;
    s = henon_step(s, exact(answer.substr(0, answer.size() - 1)));
  }
  EXPECT_LT(std::abs(s(0) - ref.p2(0)) / std::abs(ref.p2(0)), 0.01);
  // A frame counter without a newline; a bad datagram gets the held u.
  const std::array<double, 2> x{s(0), s(1)};
  client.send("42 " + ngrc::format_double(s(0)) + " " + ngrc::format_double(s(1)));
  const std::string u = ngrc::format_double(c.step(x)[0]);
  EXPECT_EQ(client.receive(), "42 " + u + "\n");
  client.send("not a number");
  EXPECT_EQ(client.receive(), u + "\n");
  client.send("");  // an empty datagram ends the session

  const Child::Result r = server.finish();
  EXPECT_EQ(r.code, 0) << r.err;
  const std::vector<std::string> m = bad_line_messages(r.err);
  ASSERT_EQ(m.size(), 1u) << r.err;
  EXPECT_TRUE(m[0].starts_with("ngrc serve: datagram 62: ")) << m[0];
  EXPECT_NE(r.err.find("an empty datagram ended the session: 62 datagrams, 62 measurements, 62 "
                       "answers, 1 bad line"),
            std::string::npos)
      << r.err;
}

TEST(Serve, UdpSessionEndsAtSigtermWithExitZero) {
  Child server(serve_args({"--udp", "localhost:0"}));
  ASSERT_GT(listening_port(server), 0);
  ::kill(server.pid(), SIGTERM);
  const Child::Result r = server.finish();
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("ngrc serve: stopped by SIGTERM: 0 datagrams"), std::string::npos) << r.err;
}

TEST(Serve, UdpRefusesAddressesThatAreNotLoopback) {
  // Refused before anything runs: even before the model is read.
  for (const std::string address :
       {"0.0.0.0:9000", "192.168.1.1:9000", "example.com:1", "[::]:1", "[::ffff:127.0.0.1]:1",
        "10.0.0.1:5", "127.0.0.1:65536", "127.0.0.1", "::1:5"}) {
    SCOPED_TRACE(address);
    const Child::Result r = run_ngrc({"serve", "--model", "no-such-model.json", "--target",
                                      "fixed:2", "--gain", "0.9", "--udp", address});
    EXPECT_EQ(r.code, 1) << r.err;
    const std::vector<std::string> lines = lines_of(r.err);
    ASSERT_EQ(lines.size(), 1u) << r.err;
    EXPECT_TRUE(lines[0].starts_with("ngrc: error: --udp '" + address + "': ")) << lines[0];
  }
  const Child::Result r = run_ngrc(serve_args({"--udp", "0.0.0.0:9000"}));
  EXPECT_NE(r.err.find("0.0.0.0 is not a loopback address (it would listen on every interface)"),
            std::string::npos)
      << r.err;
}

}  // namespace
