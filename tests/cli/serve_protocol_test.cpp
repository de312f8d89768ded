// The line protocol of ngrc serve in-process (serve.hpp): the measurement
// parser, the line splitter, the session's answers and fallbacks against an
// OnlineController fed the same measurements, and the loopback-address check.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <bit>
#include <charconv>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "ngrc/core/io.hpp"
#include "ngrc/core/online_controller.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/experiments/target_syntax.hpp"
#include "serve.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::cli::BadInputPolicy;
using ngrc::cli::LineSplitter;
using ngrc::cli::MeasurementParser;
using ngrc::cli::Reply;
using ngrc::cli::ServeSession;

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// ---- MeasurementParser ------------------------------------------------------

MeasurementParser xy() {
  return MeasurementParser({"x", "y"});
}

void expect_values(MeasurementParser& p, const std::string& line, double x, double y,
                   std::optional<std::uint64_t> frame = {}) {
  SCOPED_TRACE(line);
  ASSERT_TRUE(p.parse(line));
  ASSERT_EQ(p.values().size(), 2u);
  EXPECT_TRUE(same_bits(p.values()[0], x));
  EXPECT_TRUE(same_bits(p.values()[1], y));
  EXPECT_EQ(p.frame(), frame);
}

TEST(MeasurementParser, ReadsValuesSeparatedBySpacesTabsAndOneComma) {
  MeasurementParser p = xy();
  expect_values(p, "0.5 0.25", 0.5, 0.25);
  expect_values(p, "0.5,0.25", 0.5, 0.25);
  expect_values(p, "0.5, 0.25", 0.5, 0.25);
  expect_values(p, "  0.5 ,\t0.25  ", 0.5, 0.25);
  expect_values(p, "0.5 0.25\r", 0.5, 0.25);  // CRLF
  expect_values(p, "-1e-3 +2", -1e-3, 2.0);
  expect_values(p, "-0 .5", -0.0, 0.5);
  expect_values(p, "1.7976931348623157e308 4.9e-324", std::numeric_limits<double>::max(),
                std::numeric_limits<double>::denorm_min());
}

TEST(MeasurementParser, AStateDimPlusOneLineCarriesAFrameCounter) {
  MeasurementParser p = xy();
  expect_values(p, "7 0.5 0.25", 0.5, 0.25, 7);
  expect_values(p, "0,0.5,0.25", 0.5, 0.25, 0);
  expect_values(p, "18446744073709551615 1 2", 1.0, 2.0, 18446744073709551615ULL);
  // The frame is forgotten at the next line.
  expect_values(p, "1 2", 1.0, 2.0);
}

TEST(MeasurementParser, BlankAndCommentLinesAreNotMeasurements) {
  MeasurementParser p = xy();
  for (const char* line : {"", " ", "\t \r", "#", "# 1 2", "   #x", "\r"}) {
    EXPECT_FALSE(p.parse(line)) << line;
  }
}

TEST(MeasurementParser, RefusesMalformedLinesWithOneClearMessage) {
  MeasurementParser p = xy();
  const auto refused = [&](const std::string& line, const std::string& fragment,
                           std::optional<std::uint64_t> frame = {}) {
    SCOPED_TRACE(line);
    expect_input_error([&] { (void)p.parse(line); }, fragment);
    EXPECT_EQ(p.frame(), frame);
  };
  refused("0.5", "1 value, expected 2 (x y), or 3 with a leading frame counter");
  refused("1 2 3 4", "4 values, expected 2 (x y)");
  refused("1 2 3 4 5 6 7 8 9 10", "10 values");
  refused("garbage", "1 value");
  refused("a b", "value 1 (x): 'a' is not a number");
  refused("1 b", "value 2 (y): 'b' is not a number");
  refused("nan 1", "value 1 (x): 'nan' is not a finite number");
  refused("1 inf", "value 2 (y): 'inf' is not a finite number");
  refused("1 -inf", "'-inf' is not a finite number");
  refused("1e999 1", "value 1 (x): '1e999' is not a finite number");
  refused("0x10 1", "'0x10' is not a number");
  refused("++1 1", "'++1' is not a number");
  refused("1;2", "1 value");
  refused(",1 2", "a comma before the first value");
  refused("1,,2", "an empty value between two commas after value 1");
  refused("1 , , 2", "an empty value between two commas");
  refused("1 2,", "a comma with no value after it");
  refused("-1 1 2", "frame counter (the first of 3 values): must be in 0..");
  refused("1.5 1 2", "frame counter (the first of 3 values): '1.5' is not an integer");
  refused("18446744073709551616 1 2", "frame counter");
  // A valid frame counter is kept for the answer to a bad value.
  refused("9 nan 2", "value 1 (x): 'nan' is not a finite number", 9);
  refused("9 1 x", "value 2 (y)", 9);
}

TEST(MeasurementParser, ReadsFormatDoubleBackExactly) {
  // The plant writes format_double (shortest round-trip text): the values
  // arrive bit for bit, in every magnitude.
  MeasurementParser p = xy();
  std::mt19937_64 rng(8);
  for (int trial = 0; trial < 2000; ++trial) {
    double v[2];
    for (double& x : v) {
      do {
        x = std::bit_cast<double>(rng());
      } while (!std::isfinite(x));
    }
    const std::string line = ngrc::format_double(v[0]) + ", " + ngrc::format_double(v[1]);
    ASSERT_TRUE(p.parse(line));
    ASSERT_TRUE(same_bits(p.values()[0], v[0])) << line;
    ASSERT_TRUE(same_bits(p.values()[1], v[1])) << line;
  }
}

TEST(MeasurementParser, OneComponentStates) {
  MeasurementParser p({"x"});
  ASSERT_TRUE(p.parse("0.3"));
  EXPECT_EQ(p.values()[0], 0.3);
  EXPECT_FALSE(p.frame());
  ASSERT_TRUE(p.parse("4 0.3"));  // two values: a frame counter and x
  EXPECT_EQ(p.frame(), 4u);
  expect_input_error([&] { (void)p.parse("0.4 0.3"); }, "frame counter");
  expect_input_error([&] { (void)MeasurementParser({}); }, "at least one state component");
}

// ---- LineSplitter -----------------------------------------------------------

std::vector<std::string> split_all(const std::vector<std::string>& chunks, bool finish = true) {
  LineSplitter s;
  std::vector<std::string> lines;
  const auto take = [&](const LineSplitter::Line& l) {
    lines.push_back(l.overlong ? "<overlong " + std::to_string(l.bytes) + ">"
                               : std::string(l.text));
  };
  for (const auto& c : chunks) {
    s.append(c);
    while (const auto l = s.next()) take(*l);
  }
  if (finish) {
    if (const auto l = s.finish()) take(*l);
  }
  return lines;
}

TEST(LineSplitter, SplitsAtNewlinesAcrossChunks) {
  using V = std::vector<std::string>;
  EXPECT_EQ(split_all({"a\nb\n"}), (V{"a", "b"}));
  EXPECT_EQ(split_all({"a", "b\nc", "\n", "\n"}), (V{"ab", "c", ""}));
  EXPECT_EQ(split_all({"a\nlast"}), (V{"a", "last"}));
  EXPECT_EQ(split_all({"a\nlast"}, false), (V{"a"}));
  EXPECT_EQ(split_all({}), V{});
  EXPECT_EQ(split_all({"x\r\n"}), V{"x\r"});  // the parser drops the '\r'
}

TEST(LineSplitter, ReportsAnOverlongLineOnceAndGoesOn) {
  using V = std::vector<std::string>;
  const std::size_t max = ngrc::cli::kMaxLineBytes;
  const std::string at_limit(max, 'a');
  EXPECT_EQ(split_all({at_limit + "\nz\n"}), (V{at_limit, "z"}));
  // One byte more, in one chunk or many, whole or cut off by the end.
  const std::string over(max + 1, 'b');
  const std::string overlong = "<overlong " + std::to_string(max + 1) + ">";
  EXPECT_EQ(split_all({over + "\nz\n"}), (V{overlong, "z"}));
  EXPECT_EQ(split_all({over.substr(0, 1000), over.substr(1000), "\nz\n"}), (V{overlong, "z"}));
  EXPECT_EQ(split_all({"q\n", over}), (V{"q", overlong}));
  // Much longer: held in bounded memory, counted in full.
  std::vector<std::string> chunks(10, std::string(max, 'c'));
  chunks.emplace_back("\nok");
  EXPECT_EQ(split_all(chunks), (V{"<overlong " + std::to_string(10 * max) + ">", "ok"}));
}

// ---- ServeSession -------------------------------------------------------------

struct Henon {
  std::unique_ptr<ngrc::Plant> plant = ngrc::make_plant("henon");
  ngrc::Model model = [this] {
    ngrc::TrainOptions options;
    options.features = ngrc::default_feature_spec(*plant);  // with the state names x, y
    auto r = ngrc::train_model(*plant, options);
    if (!r.ok()) throw std::runtime_error(r.brief_report());
    return *r.model;
  }();
  Eigen::Vector2d p1 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();
};

const Henon& henon() {
  static const Henon h;
  return h;
}

ngrc::OnlineController controller(ngrc::ActuatorLimits limits = {}) {
  const Henon& h = henon();
  return {h.model, 0.9 * Eigen::MatrixXd::Identity(1, 1),
          ngrc::parse_target("fixed:2", *h.plant, h.model.spec(), "--target"), std::move(limits)};
}

std::string line_of(double x, double y) {
  return ngrc::format_double(x) + " " + ngrc::format_double(y);
}

TEST(ServeSession, AnswersEqualTheOnlineControllerBitForBit) {
  std::ostringstream err;
  ServeSession session(controller(), BadInputPolicy::hold, err);
  ngrc::OnlineController reference = controller();
  Eigen::Vector2d s = henon().p1;
  std::string answer;
  for (int i = 0; i < 60; ++i) {
    ASSERT_EQ(session.handle_line(line_of(s(0), s(1)), answer), Reply::answer);
    const std::array<double, 2> x{s(0), s(1)};
    const double u = reference.step(x)[0];
    ASSERT_EQ(answer, ngrc::format_double(u) + "\n");
    s = {1.0 - 1.4 * s(0) * s(0) + s(1) + u, 0.3 * s(0)};
  }
  EXPECT_EQ(err.str(), "");
  EXPECT_EQ(session.counts().answers, 60);
  EXPECT_EQ(session.summary(),
            "60 lines, 60 measurements, 60 answers, 0 bad lines, 0 non-finite u, 0 saturated "
            "steps");
}

TEST(ServeSession, ABadLineDoesNotAdvanceTheController) {
  std::ostringstream err;
  ServeSession session(controller(), BadInputPolicy::hold, err);
  std::string answer;
  ASSERT_EQ(session.handle_line("0.1 0.2", answer), Reply::answer);
  const std::string first = answer;
  const int target_index = session.controller().target_index();
  const long steps = session.controller().steps();
  ASSERT_EQ(session.handle_line("0.1 nan", answer), Reply::answer);
  EXPECT_EQ(answer, first);  // hold: the last u sent
  EXPECT_EQ(session.controller().steps(), steps);
  EXPECT_EQ(session.controller().target_index(), target_index);
  EXPECT_EQ(session.handle_line("# note", answer), Reply::none);
  EXPECT_EQ(session.handle_line("", answer), Reply::none);
  // The next good line is answered as if the bad and silent ones had not been there.
  ngrc::OnlineController reference = controller();
  const std::array<double, 2> a{0.1, 0.2};
  const std::array<double, 2> b{0.3, -0.1};
  (void)reference.step(a);
  ASSERT_EQ(session.handle_line("0.3 -0.1", answer), Reply::answer);
  EXPECT_EQ(answer, ngrc::format_double(reference.step(b)[0]) + "\n");
  EXPECT_EQ(err.str(),
            "ngrc serve: line 2: value 2 (y): 'nan' is not a finite number; answered with the "
            "last u sent (--on-bad-input hold)\n");
  EXPECT_EQ(session.summary(),
            "5 lines, 3 measurements, 3 answers, 1 bad line, 0 non-finite u, 0 saturated steps");
}

TEST(ServeSession, FallbacksBeforeTheFirstAnswerAndUnderZero) {
  std::ostringstream err;
  ServeSession hold(controller(), BadInputPolicy::hold, err);
  std::string answer;
  EXPECT_EQ(hold.handle_line("5 x 1", answer), Reply::answer);
  EXPECT_EQ(answer, "5 0\n");  // zeros before the first u; the frame echoed
  ServeSession zero(controller(), BadInputPolicy::zero, err, "datagram");
  ASSERT_EQ(zero.handle_line("0.1 0.2", answer), Reply::answer);
  EXPECT_NE(answer, "0\n");
  EXPECT_EQ(zero.handle_line("0.1", answer), Reply::answer);
  EXPECT_EQ(answer, "0\n");
  EXPECT_NE(err.str().find("ngrc serve: datagram 2: 1 value, expected 2 (x y), or 3 with a "
                           "leading frame counter; answered with u = 0 (--on-bad-input zero)\n"),
            std::string::npos)
      << err.str();
  EXPECT_EQ(zero.summary(),
            "2 datagrams, 2 measurements, 2 answers, 1 bad line, 0 non-finite u, 0 saturated "
            "steps");
}

TEST(ServeSession, StopGivesNoAnswer) {
  std::ostringstream err;
  ServeSession session(controller(), BadInputPolicy::stop, err);
  std::string answer = "untouched";
  EXPECT_EQ(session.handle_line("1 2 3 4", answer), Reply::stop);
  EXPECT_EQ(answer, "untouched");
  EXPECT_EQ(session.counts().answers, 0);
  EXPECT_EQ(err.str(),
            "ngrc serve: line 1: 4 values, expected 2 (x y), or 3 with a leading frame counter; "
            "stopping (--on-bad-input stop)\n");
}

TEST(ServeSession, ANonFiniteUIsReportedAndReplaced) {
  std::ostringstream err;
  ServeSession session(controller(), BadInputPolicy::hold, err);
  std::string answer;
  ASSERT_EQ(session.handle_line("0.1 0.2", answer), Reply::answer);
  const std::string held = answer;
  // x = 1e200: x^2 overflows to inf in the features.
  ASSERT_EQ(session.handle_line("3 1e200 0", answer), Reply::answer);
  EXPECT_EQ(answer, "3 " + held);
  EXPECT_NE(err.str().find("ngrc serve: line 2: u_1 = "), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("is not finite (the features overflowed at this measurement); "
                           "answered with the last u sent"),
            std::string::npos)
      << err.str();
  const auto c = session.counts();
  EXPECT_EQ(c.non_finite_u, 1);
  EXPECT_EQ(c.bad_lines, 0);
  EXPECT_EQ(c.answers, 2);
  EXPECT_EQ(session.controller().steps(), 2);  // a measurement: the controller advanced
}

TEST(ServeSession, OverlongLinesAndNewlinesInsideADatagramAreBadLines) {
  std::ostringstream err;
  ServeSession session(controller(), BadInputPolicy::zero, err, "datagram");
  std::string answer;
  EXPECT_EQ(session.handle_overlong(70000, answer), Reply::answer);
  EXPECT_EQ(answer, "0\n");
  EXPECT_EQ(session.handle_line("0.1 0.2\n0.3 0.4", answer), Reply::answer);
  EXPECT_EQ(answer, "0\n");
  EXPECT_EQ(session.handle_line(std::string(ngrc::cli::kMaxLineBytes + 1, ' '), answer),
            Reply::answer);
  const std::string e = err.str();
  EXPECT_NE(e.find("datagram 1: the line is longer than 65536 bytes (70000 bytes)"),
            std::string::npos);
  EXPECT_NE(e.find("datagram 2: a newline inside the line"), std::string::npos);
  EXPECT_NE(e.find("datagram 3: the line is longer than 65536 bytes"), std::string::npos);
  EXPECT_EQ(session.counts().bad_lines, 3);
}

TEST(ServeSession, CountsSaturatedSteps) {
  std::ostringstream err;
  ngrc::ActuatorLimits limits;
  limits.lower = {-1e-3};
  limits.upper = {1e-3};
  ServeSession session(controller(limits), BadInputPolicy::hold, err);
  std::string answer;
  ASSERT_EQ(session.handle_line(line_of(henon().p1(0), henon().p1(1)), answer), Reply::answer);
  EXPECT_TRUE(answer == "0.001\n" || answer == "-0.001\n") << answer;
  EXPECT_EQ(session.counts().saturated, 1);
}

TEST(ServeSession, ZeroFallbackMustLieWithinTheBounds) {
  std::ostringstream err;
  ngrc::ActuatorLimits limits;
  limits.lower = {0.5};
  expect_input_error([&] { ServeSession(controller(limits), BadInputPolicy::zero, err); },
                     "--on-bad-input zero: u = 0 is outside the actuator bounds [0.5, inf] of "
                     "control 1");
  // hold and stop need no such check; bounds that hold 0 are fine.
  EXPECT_NO_THROW(ServeSession(controller(limits), BadInputPolicy::hold, err));
  limits.lower = {-0.5};
  limits.upper = {0.0};
  EXPECT_NO_THROW(ServeSession(controller(limits), BadInputPolicy::zero, err));
}

// ---- Loopback addresses -----------------------------------------------------

TEST(LoopbackAddress, AcceptsLoopbackOnly) {
  using ngrc::cli::format_address;
  using ngrc::cli::parse_loopback_address;
  EXPECT_EQ(format_address(parse_loopback_address("127.0.0.1:5000", "--udp")), "127.0.0.1:5000");
  EXPECT_EQ(format_address(parse_loopback_address("127.1.2.3:0", "--udp")), "127.1.2.3:0");
  EXPECT_EQ(format_address(parse_loopback_address("127.255.255.255:65535", "--udp")),
            "127.255.255.255:65535");
  EXPECT_EQ(format_address(parse_loopback_address("localhost:9", "--udp")), "127.0.0.1:9");
  const auto v6 = parse_loopback_address("[::1]:7", "--udp");
  EXPECT_TRUE(v6.ipv6);
  EXPECT_EQ(format_address(v6), "[::1]:7");
  EXPECT_EQ(format_address(parse_loopback_address("[0:0:0:0:0:0:0:1]:7", "--udp")), "[::1]:7");

  const auto refused = [](const std::string& text, const std::string& fragment) {
    SCOPED_TRACE(text);
    try {
      (void)parse_loopback_address(text, "--udp");
      ADD_FAILURE() << "accepted";
    } catch (const ngrc::InputError& e) {
      const std::string what = e.what();
      EXPECT_TRUE(what.starts_with("--udp '" + text + "': ")) << what;
      EXPECT_NE(what.find(fragment), std::string::npos) << what;
    }
  };
  refused("0.0.0.0:9000", "0.0.0.0 is not a loopback address (it would listen on every interface)");
  refused("192.168.1.1:9000", "192.168.1.1 is not a loopback address");
  refused("128.0.0.1:1", "not a loopback address");
  refused("example.com:1",
          "'example.com' is not an IPv4 address (host names other than "
          "localhost are not resolved)");
  refused("127.1:5", "is not an IPv4 address");
  refused("[::]:1", ":: is not the IPv6 loopback address");
  refused("[::2]:1", "not the IPv6 loopback address");
  refused("[::ffff:127.0.0.1]:1", "not the IPv6 loopback address");
  refused("[::1:1", "a '[' without its ']'");
  refused("[::1]1", "expected [::1]:PORT");
  refused("::1:5", "an IPv6 address goes in brackets");
  refused("127.0.0.1", "expected ADDRESS:PORT");
  refused(":5000", "no address before the port");
  refused("127.0.0.1:", "port: '' is not an integer");
  refused("127.0.0.1:65536", "port: must be in 0..65535, got 65536");
  refused("127.0.0.1:-1", "port: must be in 0..65535");
  refused("127.0.0.1:http", "port: 'http' is not an integer");
}

}  // namespace
