#include "serve.hpp"

#include <arpa/inet.h>
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <ostream>
#include <system_error>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc::cli {

namespace {

bool is_blank(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}

// A value of the protocol: the rule of parse_finite_double (io.hpp). The
// common case is read here without building a message; anything the fast
// path does not take (a leading '+', a bad or non-finite value) goes to
// parse_finite_double, which returns the value or throws the one message.
double read_value(std::string_view token, std::size_t index, const std::string& name) {
  if (!token.empty() && token.front() != '+') {
    double value = 0.0;
    const auto r = std::from_chars(token.data(), token.data() + token.size(), value,
                                   std::chars_format::general);
    if (r.ec == std::errc() && r.ptr == token.data() + token.size() && std::isfinite(value)) {
      return value;
    }
  }
  return parse_finite_double(token, fmt::format("value {} ({})", index + 1, name));
}

// The frame counter: a non-negative decimal integer (parse_unsigned's rule).
std::uint64_t read_frame(std::string_view token, std::size_t count) {
  std::uint64_t value = 0;
  const bool digits = !token.empty() && std::all_of(token.begin(), token.end(),
                                                    [](char c) { return c >= '0' && c <= '9'; });
  if (digits) {
    const auto r = std::from_chars(token.data(), token.data() + token.size(), value);
    if (r.ec == std::errc() && r.ptr == token.data() + token.size()) return value;
  }
  return parse_unsigned(token, fmt::format("frame counter (the first of {} values)", count));
}

// The names used in messages: the model's state names, or X0, X1, ...
std::vector<std::string> state_names_of(const FeatureSpec& spec) {
  if (!spec.state_names.empty()) return spec.state_names;
  std::vector<std::string> names;
  for (int k = 0; k < spec.state_dim; ++k) names.push_back(fmt::format("X{}", k));
  return names;
}

bool all_finite(std::span<const double> v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

}  // namespace

// ---- MeasurementParser ------------------------------------------------------

MeasurementParser::MeasurementParser(std::vector<std::string> state_names)
    : names_(std::move(state_names)) {
  if (names_.empty()) throw InputError("a measurement needs at least one state component");
  tokens_.reserve(names_.size() + 1);
  values_.assign(names_.size(), 0.0);
}

bool MeasurementParser::parse(std::string_view line) {
  frame_.reset();
  const std::size_t n = line.size();
  std::size_t pos = 0;
  while (pos < n && is_blank(line[pos])) ++pos;
  if (pos == n || line[pos] == '#') return false;  // blank or comment: no answer

  // Tokens are maximal runs of anything but blanks and commas; between two of
  // them, blanks and at most one comma. Only the first d_s + 1 are kept (a
  // longer line is refused by its count).
  const std::size_t d = names_.size();
  tokens_.clear();
  std::size_t count = 0;
  bool after_comma = false;
  while (true) {
    while (pos < n && is_blank(line[pos])) ++pos;
    if (pos == n) {
      if (after_comma) throw InputError("a comma with no value after it at the end of the line");
      break;
    }
    if (line[pos] == ',') {
      if (count == 0) throw InputError("a comma before the first value");
      if (after_comma) {
        throw InputError(fmt::format("an empty value between two commas after value {}", count));
      }
      after_comma = true;
      ++pos;
      continue;
    }
    std::size_t end = pos;
    while (end < n && !is_blank(line[end]) && line[end] != ',') ++end;
    if (count <= d) tokens_.push_back(line.substr(pos, end - pos));
    ++count;
    after_comma = false;
    pos = end;
  }

  if (count != d && count != d + 1) {
    throw InputError(fmt::format("{} value{}, expected {} ({}), or {} with a leading frame counter",
                                 count, count == 1 ? "" : "s", d, fmt::join(names_, " "), d + 1));
  }
  std::size_t first = 0;
  if (count == d + 1) {
    frame_ = read_frame(tokens_[0], count);
    first = 1;
  }
  for (std::size_t k = 0; k < d; ++k) values_[k] = read_value(tokens_[first + k], k, names_[k]);
  return true;
}

// ---- LineSplitter -----------------------------------------------------------

void LineSplitter::append(std::string_view bytes) {
  // Drop what was handed out already, so that the buffer holds one partial
  // line at most (plus the new bytes).
  if (begin_ > 0) {
    buffer_.erase(0, begin_);
    begin_ = 0;
  }
  buffer_.append(bytes);
}

std::optional<LineSplitter::Line> LineSplitter::next() {
  while (true) {
    const std::size_t newline = buffer_.find('\n', begin_);
    if (discarding_) {
      // Inside an overlong line: drop up to its '\n', then report it.
      if (newline == std::string::npos) {
        dropped_ += buffer_.size() - begin_;
        buffer_.clear();
        begin_ = 0;
        return std::nullopt;
      }
      dropped_ += newline - begin_;
      begin_ = newline + 1;
      discarding_ = false;
      return Line{{}, true, dropped_};
    }
    if (newline == std::string::npos) {
      if (buffer_.size() - begin_ > kMaxLineBytes) {
        discarding_ = true;
        dropped_ = 0;
        continue;
      }
      return std::nullopt;
    }
    const std::size_t length = newline - begin_;
    const std::string_view text(buffer_.data() + begin_, length);
    begin_ = newline + 1;
    if (length > kMaxLineBytes) return Line{{}, true, length};
    return Line{text, false, length};
  }
}

std::optional<LineSplitter::Line> LineSplitter::finish() {
  if (discarding_) {
    discarding_ = false;
    const std::size_t bytes = dropped_ + (buffer_.size() - begin_);
    buffer_.clear();
    begin_ = 0;
    return Line{{}, true, bytes};
  }
  if (begin_ == buffer_.size()) return std::nullopt;
  const std::size_t length = buffer_.size() - begin_;
  const std::string_view text(buffer_.data() + begin_, length);
  begin_ = buffer_.size();
  if (length > kMaxLineBytes) return Line{{}, true, length};
  return Line{text, false, length};
}

// ---- ServeSession -----------------------------------------------------------

ServeSession::ServeSession(OnlineController controller, BadInputPolicy policy, std::ostream& err,
                           std::string unit)
    : controller_(std::move(controller)),
      parser_(state_names_of(controller_.model().spec())),
      policy_(policy),
      err_(err),
      unit_(std::move(unit)),
      last_sent_(static_cast<std::size_t>(controller_.control_dim()), 0.0),
      zeros_(last_sent_.size(), 0.0) {
  if (policy_ == BadInputPolicy::zero) {
    // The zero fallback is sent as it is: it must lie within the bounds.
    const ActuatorLimits bounds = controller_.limits().expanded(controller_.control_dim());
    for (std::size_t k = 0; k < zeros_.size(); ++k) {
      if (!(bounds.lower[k] <= 0.0 && 0.0 <= bounds.upper[k])) {
        throw InputError(fmt::format(
            "--on-bad-input zero: u = 0 is outside the actuator bounds [{}, {}] of control {} "
            "(use hold or stop, or bounds that hold 0)",
            format_double(bounds.lower[k]), format_double(bounds.upper[k]), k + 1));
      }
    }
  }
}

void ServeSession::write_answer(std::optional<std::uint64_t> frame, std::span<const double> u,
                                std::string& answer) {
  answer.clear();
  if (frame) {
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof(buf), *frame);
    answer.append(buf, r.ptr);
    answer += ' ';
  }
  for (std::size_t k = 0; k < u.size(); ++k) {
    if (k > 0) answer += ' ';
    answer += format_double(u[k]);
  }
  answer += '\n';
  ++counts_.answers;
}

Reply ServeSession::bad_line(std::string_view what, std::optional<std::uint64_t> frame,
                             std::string& answer) {
  const char* action = "";
  switch (policy_) {
    case BadInputPolicy::hold:
      action = "answered with the last u sent (--on-bad-input hold)";
      break;
    case BadInputPolicy::zero: action = "answered with u = 0 (--on-bad-input zero)"; break;
    case BadInputPolicy::stop: action = "stopping (--on-bad-input stop)"; break;
  }
  err_ << fmt::format("ngrc serve: {} {}: {}; {}\n", unit_, counts_.lines, what, action);
  err_.flush();
  if (policy_ == BadInputPolicy::stop) return Reply::stop;
  write_answer(frame, policy_ == BadInputPolicy::hold ? last_sent_ : zeros_, answer);
  return Reply::answer;
}

Reply ServeSession::handle_line(std::string_view line, std::string& answer) {
  ++counts_.lines;
  bool measurement = false;
  try {
    if (line.find('\n') != std::string_view::npos) {
      throw InputError("a newline inside the line (one datagram holds one measurement)");
    }
    if (line.size() > kMaxLineBytes) {
      throw InputError(fmt::format("the line is longer than {} bytes", kMaxLineBytes));
    }
    measurement = parser_.parse(line);
  } catch (const InputError& e) {
    ++counts_.measurements;
    ++counts_.bad_lines;
    return bad_line(e.what(), parser_.frame(), answer);
  }
  if (!measurement) return Reply::none;
  ++counts_.measurements;

  // Eq. 8 on X_i, saturated (online_controller.hpp).
  const std::span<const double> u = controller_.step(parser_.values());
  if (!all_finite(u)) {
    // A finite measurement can still overflow the features (e.g. x^2 for
    // |x| > 1e154): the controller has advanced, but u is not sent.
    ++counts_.non_finite_u;
    std::size_t k = 0;
    while (std::isfinite(u[k])) ++k;
    return bad_line(fmt::format("u_{} = {} is not finite (the features overflowed at this "
                                "measurement)",
                                k + 1, format_double(u[k])),
                    parser_.frame(), answer);
  }
  write_answer(parser_.frame(), u, answer);
  std::copy(u.begin(), u.end(), last_sent_.begin());
  return Reply::answer;
}

Reply ServeSession::handle_overlong(std::size_t bytes, std::string& answer) {
  ++counts_.lines;
  ++counts_.measurements;
  ++counts_.bad_lines;
  return bad_line(fmt::format("the line is longer than {} bytes ({} bytes)", kMaxLineBytes, bytes),
                  std::nullopt, answer);
}

ServeCounts ServeSession::counts() const {
  ServeCounts c = counts_;
  c.saturated = controller_.saturated_steps();
  return c;
}

std::string ServeSession::summary(std::string_view extra) const {
  const ServeCounts c = counts();
  std::string text = fmt::format(
      "{} {}{}, {} measurement{}, {} answer{}, {} bad line{}, {} non-finite u, {} saturated "
      "step{}",
      c.lines, unit_, c.lines == 1 ? "" : "s", c.measurements, c.measurements == 1 ? "" : "s",
      c.answers, c.answers == 1 ? "" : "s", c.bad_lines, c.bad_lines == 1 ? "" : "s",
      c.non_finite_u, c.saturated, c.saturated == 1 ? "" : "s");
  if (!extra.empty()) {
    text += ", ";
    text += extra;
  }
  return text;
}

// ---- Loopback addresses -----------------------------------------------------

LoopbackAddress parse_loopback_address(std::string_view text, std::string_view what) {
  const auto fail = [&](std::string_view why) {
    throw InputError(fmt::format("{} '{}': {}", what, abbreviate(text), why));
  };
  constexpr std::string_view kAccepted =
      "ngrc serve binds only a loopback address: 127.x.y.z, localhost or [::1]";
  std::string_view host;
  std::string_view port_text;
  bool bracketed = false;
  if (!text.empty() && text.front() == '[') {
    const std::size_t close = text.find(']');
    if (close == std::string_view::npos) fail("a '[' without its ']' (expected [::1]:PORT)");
    if (close + 1 >= text.size() || text[close + 1] != ':') fail("expected [::1]:PORT");
    host = text.substr(1, close - 1);
    port_text = text.substr(close + 2);
    bracketed = true;
  } else {
    const std::size_t colon = text.rfind(':');
    if (colon == std::string_view::npos) fail("expected ADDRESS:PORT, e.g. 127.0.0.1:5000");
    host = text.substr(0, colon);
    port_text = text.substr(colon + 1);
    if (host.find(':') != std::string_view::npos) {
      fail("an IPv6 address goes in brackets, e.g. [::1]:5000");
    }
  }
  LoopbackAddress address;
  try {
    address.port = static_cast<int>(parse_integer(port_text, "port", 0, 65535));
  } catch (const InputError& e) {
    fail(e.what());
  }
  if (host.empty()) fail(fmt::format("no address before the port; {}", kAccepted));
  const std::string host_text(host);
  if (bracketed) {
    if (inet_pton(AF_INET6, host_text.c_str(), address.bytes.data()) != 1) {
      fail(fmt::format("'{}' is not an IPv6 address; {}", abbreviate(host), kAccepted));
    }
    constexpr std::array<unsigned char, 16> kLoopback6{0, 0, 0, 0, 0, 0, 0, 0,
                                                       0, 0, 0, 0, 0, 0, 0, 1};
    if (address.bytes != kLoopback6) {
      fail(fmt::format("{} is not the IPv6 loopback address; {}", abbreviate(host), kAccepted));
    }
    address.ipv6 = true;
    return address;
  }
  if (host == "localhost") {
    address.bytes[0] = 127;
    address.bytes[3] = 1;
    return address;
  }
  if (inet_pton(AF_INET, host_text.c_str(), address.bytes.data()) != 1) {
    fail(
        fmt::format("'{}' is not an IPv4 address (host names other than localhost are not "
                    "resolved); {}",
                    abbreviate(host), kAccepted));
  }
  if (address.bytes[0] != 127) {
    fail(fmt::format("{} is not a loopback address{}; {}", host,
                     host == "0.0.0.0" ? " (it would listen on every interface)" : "", kAccepted));
  }
  return address;
}

std::string format_address(const LoopbackAddress& address) {
  char buf[INET6_ADDRSTRLEN] = {};
  inet_ntop(address.ipv6 ? AF_INET6 : AF_INET, address.bytes.data(), buf, sizeof(buf));
  return address.ipv6 ? fmt::format("[{}]:{}", buf, address.port)
                      : fmt::format("{}:{}", buf, address.port);
}

}  // namespace ngrc::cli
