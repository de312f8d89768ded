// Fuzzes the line protocol of ngrc serve (apps/ngrc/serve.hpp): the
// measurement parser, the line splitter and the session on arbitrary bytes,
// and the loopback-address check of --udp.
//
// Input: byte 0 chooses the fallback (hold, zero, stop) and how the stream is
// cut into chunks; the rest is the byte stream a plant would write. Checked:
//  - only ngrc::InputError is thrown (by the parser and the address check);
//  - a parsed measurement has d_s finite values, and its values and frame
//    written back (format_double) parse to the same bits;
//  - no line the splitter hands out is longer than kMaxLineBytes, and the
//    chunking does not change the lines;
//  - every line that is neither blank nor a comment gets exactly one answer
//    (hold, zero) with 1 or 2 fields, numbers that read back, the echoed
//    frame first; stop ends at the first bad line; one message per bad line;
//  - an accepted --udp address is loopback (127/8 or ::1).
#include <Eigen/Core>
#include <bit>
#include <charconv>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/online_controller.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"
#include "serve.hpp"

namespace {

using ngrc_fuzz::finding;

// The paper's Henon model (Sec. VI A), trained once.
const ngrc::Model& model() {
  static const ngrc::Model m = [] {
    const auto plant = ngrc::make_plant("henon");
    ngrc::TrainOptions options;
    options.features = ngrc::default_feature_spec(*plant);
    auto r = ngrc::train_model(*plant, options);
    if (!r.ok()) finding("the Henon model does not train");
    return *r.model;
  }();
  return m;
}

ngrc::OnlineController controller() {
  static const auto plant = ngrc::make_plant("henon");
  static const ngrc::DesiredTrajectory target =
      ngrc::DesiredTrajectory::fixed_point(*plant, model().spec(), 2);
  ngrc::ActuatorLimits limits;
  limits.lower = {-5.0};
  limits.upper = {5.0};
  limits.rate = {1.0};
  return {model(), 0.9 * Eigen::MatrixXd::Identity(1, 1), target, limits};
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// Whether `line` (without '\n') is blank or a comment: no answer expected.
bool silent(std::string_view line) {
  const std::size_t first = line.find_first_not_of(" \t\r");
  return first == std::string_view::npos || line[first] == '#';
}

void check_parser_round_trip(ngrc::cli::MeasurementParser& parser, std::string_view line) {
  bool measurement = false;
  ngrc_fuzz::accepts([&] { measurement = parser.parse(line); });
  if (!measurement) return;
  if (static_cast<int>(parser.values().size()) != parser.state_dim()) {
    finding("a measurement of the wrong size");
  }
  std::string text;
  if (parser.frame()) text = std::to_string(*parser.frame()) + " ";
  const std::vector<double> values(parser.values().begin(), parser.values().end());
  const auto frame = parser.frame();
  for (double v : values) {
    if (!std::isfinite(v)) finding("a parsed measurement holds a non-finite value");
    text += ngrc::format_double(v) + ",";
  }
  text.pop_back();
  if (!parser.parse(text)) finding("a written measurement is not read back");
  if (parser.frame() != frame) finding("the frame counter does not round-trip");
  for (std::size_t k = 0; k < values.size(); ++k) {
    if (!same_bits(values[k], parser.values()[k])) finding("a value does not round-trip");
  }
}

// Every answer: [frame ]u, numbers that read back.
void check_answer(const std::string& answer, bool with_frame) {
  if (answer.empty() || answer.back() != '\n') finding("an answer without its newline");
  std::vector<std::string_view> parts =
      ngrc::split(std::string_view(answer).substr(0, answer.size() - 1), ' ');
  if (parts.size() != (with_frame ? 2u : 1u)) finding("an answer with the wrong number of fields");
  const std::string_view u = parts.back();
  double v = 0.0;
  const auto r = std::from_chars(u.data(), u.data() + u.size(), v);
  if (r.ec != std::errc() || r.ptr != u.data() + u.size() || !std::isfinite(v) ||
      std::abs(v) > 5.0) {
    finding("an answer's u is not a finite number within the limits");
  }
}

long count_lines(const std::string& text) {
  long n = 0;
  for (char c : text) n += c == '\n' ? 1 : 0;
  return n;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  using ngrc::cli::BadInputPolicy;
  const auto policy = static_cast<BadInputPolicy>(data[0] % 3);
  const std::size_t chunk = 1 + (data[0] >> 2);  // 1..64 bytes per read
  const std::string_view stream = ngrc_fuzz::as_text(data + 1, size - 1);

  // The splitter: the same lines in one piece and in chunks.
  std::vector<std::string> whole;
  std::vector<std::string> chunked;
  for (const auto& [step, lines] : {std::pair{stream.size() + 1, &whole}, {chunk, &chunked}}) {
    ngrc::cli::LineSplitter splitter;
    const auto take = [&, lines = lines](const ngrc::cli::LineSplitter::Line& l) {
      if (l.text.size() > ngrc::cli::kMaxLineBytes) finding("a line over the limit");
      lines->push_back(l.overlong ? "\n(overlong)" : std::string(l.text));
    };
    for (std::size_t at = 0; at < stream.size(); at += step) {
      splitter.append(stream.substr(at, step));
      while (const auto l = splitter.next()) take(*l);
    }
    if (const auto l = splitter.finish()) take(*l);
  }
  if (whole != chunked) finding("the chunking changed the lines");

  // The parser alone, and the session on every line.
  ngrc::cli::MeasurementParser parser({"x", "y"});
  std::ostringstream err;
  ngrc::cli::ServeSession session(controller(), policy, err);
  std::string answer;
  long expected_answers = 0;
  bool stopped = false;
  for (const auto& line : whole) {
    const bool overlong = line == "\n(overlong)";
    if (!overlong) check_parser_round_trip(parser, line);
    const ngrc::cli::Reply reply =
        overlong ? session.handle_overlong(ngrc::cli::kMaxLineBytes + 1, answer)
                 : session.handle_line(line, answer);
    if (!overlong && silent(line)) {
      if (reply != ngrc::cli::Reply::none) finding("a blank or comment line was answered");
      continue;
    }
    if (reply == ngrc::cli::Reply::none) finding("a measurement line got no answer");
    if (reply == ngrc::cli::Reply::stop) {
      if (policy != BadInputPolicy::stop) finding("a stop without --on-bad-input stop");
      stopped = true;
      break;
    }
    ++expected_answers;
    bool with_frame = false;
    if (!overlong) {
      // The answer echoes the frame iff the line had a valid one.
      ngrc_fuzz::accepts([&] { (void)parser.parse(line); });
      with_frame = parser.frame().has_value();
    }
    check_answer(answer, with_frame);
  }
  const ngrc::cli::ServeCounts c = session.counts();
  if (c.answers != expected_answers) finding("the answers were miscounted");
  if (count_lines(err.str()) != c.bad_lines + c.non_finite_u) {
    finding("not one message per bad line");
  }
  if (stopped && c.bad_lines + c.non_finite_u < 1) finding("stopped without a bad line");

  // The --udp address check: only InputError; what it accepts is loopback.
  const std::string_view address = stream.substr(0, std::min<std::size_t>(stream.size(), 80));
  ngrc_fuzz::accepts([&] {
    const auto a = ngrc::cli::parse_loopback_address(address, "--udp");
    const bool loopback = a.ipv6 ? std::all_of(a.bytes.begin(), a.bytes.end() - 1,
                                               [](unsigned char b) { return b == 0; }) &&
                                       a.bytes[15] == 1
                                 : a.bytes[0] == 127;
    if (!loopback || a.port < 0 || a.port > 65535) finding("a non-loopback address was accepted");
  });
  return 0;
}
