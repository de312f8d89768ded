// Per-measurement latency of `ngrc serve` through a pipe: write one state
// line, read the answer line (the round trip a plant process pays per
// control step), beside a reference kernel measured in the same run: the
// same round trip through `cat`, which answers each line with itself. The
// ratio serve / cat is the cost of the controller over the pipe's own cost.
//
//   build/release/bench/serve_bench
//
// The plant is the Henon map driven from P_U1 toward P_U2 with K = 0.9
// (Sec. VI B), restarted at P_U1 every 1000 steps, so the measurements are
// those of a real control run.
#include <benchmark/benchmark.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

const std::string kNgrc = std::string(NGRC_BINARY_DIR) + "/bin/ngrc";

// A child with its stdin and stdout on pipes (stderr inherited).
class Child {
 public:
  explicit Child(std::vector<std::string> argv_text) {
    int in[2];
    int out[2];
    if (::pipe(in) != 0 || ::pipe(out) != 0) throw std::runtime_error("pipe");
    std::vector<char*> argv;
    for (auto& a : argv_text) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(in[0], STDIN_FILENO);
      ::dup2(out[1], STDOUT_FILENO);
      for (int fd : {in[0], in[1], out[0], out[1]}) ::close(fd);
      ::execvp(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(in[0]);
    ::close(out[1]);
    in_ = in[1];
    out_ = out[0];
  }
  ~Child() {
    ::close(in_);
    ::close(out_);
    int status = 0;
    ::waitpid(pid_, &status, 0);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  // Writes `line` (with its '\n') and reads one line back into `answer`.
  void round_trip(const std::string& line, std::string& answer) {
    for (std::size_t done = 0; done < line.size();) {
      const ssize_t n = ::write(in_, line.data() + done, line.size() - done);
      if (n <= 0) throw std::runtime_error("write failed");
      done += static_cast<std::size_t>(n);
    }
    answer.clear();
    while (true) {
      char c[256];
      const ssize_t n = ::read(out_, c, sizeof(c));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) throw std::runtime_error("the child closed its stdout");
      answer.append(c, static_cast<std::size_t>(n));
      if (answer.back() == '\n') return;  // one line per round trip
    }
  }

 private:
  pid_t pid_ = -1;
  int in_ = -1;
  int out_ = -1;
};

// The paper's model, trained once by the CLI into a private folder.
const std::string& model_file() {
  static const std::string path = [] {
    const auto dir =
        std::filesystem::temp_directory_path() / ("ngrc_serve_bench_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string file = (dir / "m.json").string();
    const std::string command = "'" + kNgrc + "' train --out '" + file + "' 2>/dev/null";
    if (std::system(command.c_str()) != 0) throw std::runtime_error("ngrc train failed");
    return file;
  }();
  return path;
}

std::string state_line(double x, double y) {
  char buf[64];
  char* p = std::to_chars(buf, buf + 30, x).ptr;
  *p++ = ' ';
  p = std::to_chars(p, buf + sizeof(buf) - 1, y).ptr;
  *p++ = '\n';
  return {buf, p};
}

constexpr double kP1x = 0.6313544770895048;  // P_U1 of the Henon map
constexpr double kP1y = 0.18940634312685144;

void run_loop(benchmark::State& state, Child& child, bool feed_back) {
  double x = kP1x;
  double y = kP1y;
  std::string line;
  std::string answer;
  long steps = 0;
  for (auto _ : state) {
    if (++steps % 1000 == 0) {
      x = kP1x;
      y = kP1y;
    }
    line = state_line(x, y);
    child.round_trip(line, answer);
    double u = 0.0;
    if (feed_back) std::from_chars(answer.data(), answer.data() + answer.size() - 1, u);
    const double next_x = 1.0 - 1.4 * x * x + y + u;
    y = 0.3 * x;
    x = next_x;
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_ServeRoundTrip(benchmark::State& state) {
  Child server({kNgrc, "serve", "--model", model_file(), "--target", "fixed:2", "--gain", "0.9"});
  run_loop(state, server, true);
}

// The reference kernel: the pipe round trip alone (cat echoes the line). The
// states are those of the uncontrolled map from P_U1 (the same text lengths).
void BM_CatRoundTrip(benchmark::State& state) {
  Child cat({"cat"});
  run_loop(state, cat, false);
}

}  // namespace

BENCHMARK(BM_CatRoundTrip)->UseRealTime();
BENCHMARK(BM_ServeRoundTrip)->UseRealTime();

int main(int argc, char** argv) {
  // ngrc serve's start line and summary go to stderr, beside the table.
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ignored;
  std::filesystem::remove_all(std::filesystem::path(model_file()).parent_path(), ignored);
  return 0;
}
