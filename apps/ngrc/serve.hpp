// The line protocol of `ngrc serve`: the online controller (Eq. 8,
// online_controller.hpp) as a process that answers one measurement with one u.
// Everything here is transport-independent (no sockets, no file descriptors),
// so the tests and the fuzzer drive it in-process; cmd_serve.cpp moves the
// lines over stdin/stdout or a loopback UDP socket.
//
// Protocol (docs/serve.md):
//   - One measurement per line: the model's state X_i, d_s values in the order
//     of its state names (spec().state_names), separated by spaces, tabs and/or
//     one comma ("0.1 0.2", "0.1,0.2", "0.1, 0.2"). Numbers are decimal or
//     scientific, finite ("nan", "inf", "1e999" are refused).
//   - An optional leading frame counter: a line of d_s + 1 values whose first
//     is a non-negative integer (0..2^64-1). It is echoed as the first field
//     of the answer.
//   - A blank line, or one whose first non-blank character is '#', gets no
//     answer. A trailing '\r' (CRLF) is ignored.
//   - Every other line gets exactly one answer line: "[frame ]u_1[ u_2 ...]",
//     the numbers in the shortest text that reads back to the same double
//     (format_double), so the answer is exact.
//   - A malformed line (wrong number of values, an empty value between commas,
//     a non-number, a non-finite value, a bad frame counter, a line longer
//     than kMaxLineBytes) gets one message naming its line number, and the
//     fallback of BadInputPolicy. It does not advance the controller: the
//     delay line, the target index and the actuator's rate limit are as they
//     were. A measurement whose u comes out non-finite (the features
//     overflowed) is a measurement (the controller advanced), but its u is
//     reported and replaced by the fallback.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/online_controller.hpp"

namespace ngrc::cli {

/// The longest line (or datagram) the protocol accepts, without its newline.
inline constexpr std::size_t kMaxLineBytes = 65536;

/// What answers a malformed line (or a non-finite u).
enum class BadInputPolicy {
  hold,  ///< the last u sent (zeros before the first answer)
  zero,  ///< u = 0
  stop,  ///< no answer; the session ends with exit code 1
};

}  // namespace ngrc::cli

namespace ngrc {
template <>
struct EnumNames<cli::BadInputPolicy> {
  static constexpr std::array<std::pair<cli::BadInputPolicy, std::string_view>, 3> list{
      {{cli::BadInputPolicy::hold, "hold"},
       {cli::BadInputPolicy::zero, "zero"},
       {cli::BadInputPolicy::stop, "stop"}}};
};
}  // namespace ngrc

namespace ngrc::cli {

/// Reads measurement lines for a state of `state_names.size()` components.
/// No allocation per line after construction (except for an error message).
class MeasurementParser {
 public:
  /// `state_names`: the model's state names, in order (used in messages);
  /// at least one.
  explicit MeasurementParser(std::vector<std::string> state_names);

  /// Parses `line` (without its '\n'). Returns false for a blank or comment
  /// line, true for a measurement (values() and frame() then hold it).
  /// Throws InputError describing what is wrong, e.g.
  ///   "3 values, expected 2 (x y), or 3 with a leading frame counter"
  ///   "value 2 (y): 'nan' is not a finite number"
  /// After a throw, frame() holds the line's frame counter if it had one
  /// that was valid (the answer to the bad line echoes it), else nothing.
  bool parse(std::string_view line);

  [[nodiscard]] int state_dim() const { return static_cast<int>(names_.size()); }
  [[nodiscard]] std::span<const double> values() const { return values_; }
  [[nodiscard]] std::optional<std::uint64_t> frame() const { return frame_; }

 private:
  std::vector<std::string> names_;
  std::vector<std::string_view> tokens_;  // capacity state_dim + 1
  std::vector<double> values_;
  std::optional<std::uint64_t> frame_;
};

/// Splits a byte stream into lines without holding more than kMaxLineBytes
/// of one line: a longer line is reported as overlong (with its length) and
/// the rest of it, up to the next '\n', is dropped.
class LineSplitter {
 public:
  struct Line {
    std::string_view text;  ///< the line without '\n' (empty when overlong)
    bool overlong = false;  ///< the line had more than kMaxLineBytes bytes
    std::size_t bytes = 0;  ///< its length (for an overlong line: at least)
  };

  /// Appends bytes read from the stream.
  void append(std::string_view bytes);
  /// The next complete line, or nothing until more bytes arrive. A line's
  /// text is valid until the next call to append() or next().
  [[nodiscard]] std::optional<Line> next();
  /// At the end of the stream: the last line if it had no '\n', else nothing.
  [[nodiscard]] std::optional<Line> finish();

 private:
  std::string buffer_;
  std::size_t begin_ = 0;    // start of the unread part of buffer_
  bool discarding_ = false;  // inside an overlong line, dropping until '\n'
  std::size_t dropped_ = 0;  // bytes of the overlong line so far
};

/// What the session did with one input line.
enum class Reply {
  none,    ///< a blank or comment line: nothing to send
  answer,  ///< send the answer line
  stop,    ///< a bad line under --on-bad-input stop: end the session (exit 1)
};

/// The counters of a session (the summary at the end).
struct ServeCounts {
  long lines = 0;         ///< input lines (or datagrams) seen
  long measurements = 0;  ///< lines that were neither blank nor comments
  long answers = 0;       ///< answer lines produced
  long bad_lines = 0;     ///< malformed lines
  long non_finite_u = 0;  ///< measurements whose u came out non-finite
  long saturated = 0;     ///< steps changed by the actuator limits
};

/// One serve session: the controller, the parser and the fallback.
class ServeSession {
 public:
  /// Throws InputError for BadInputPolicy::zero with actuator bounds that
  /// exclude 0 (the fallback would break the limits).
  /// `unit` names an input line in messages and the summary: "line", or
  /// "datagram" for UDP.
  ServeSession(OnlineController controller, BadInputPolicy policy, std::ostream& err,
               std::string unit = "line");

  /// Handles one line (without its '\n'). On Reply::answer, `answer` holds
  /// the answer line with its '\n' (the string's capacity is reused). A bad
  /// line writes one message "ngrc serve: line N: ...\n" to `err` (N counts
  /// every line from 1, blank and comment lines included).
  Reply handle_line(std::string_view line, std::string& answer);
  /// A line longer than kMaxLineBytes (`bytes` long, at least): a bad line.
  Reply handle_overlong(std::size_t bytes, std::string& answer);

  [[nodiscard]] ServeCounts counts() const;
  /// "120 lines, 118 measurements, 118 answers, 2 bad lines, 0 non-finite u,
  /// 0 saturated steps" (no newline). `extra` is appended after a comma when
  /// not empty (the transport's own counts).
  [[nodiscard]] std::string summary(std::string_view extra = {}) const;

  [[nodiscard]] const OnlineController& controller() const { return controller_; }
  [[nodiscard]] BadInputPolicy policy() const { return policy_; }

 private:
  Reply bad_line(std::string_view what, std::optional<std::uint64_t> frame, std::string& answer);
  void write_answer(std::optional<std::uint64_t> frame, std::span<const double> u,
                    std::string& answer);

  OnlineController controller_;
  MeasurementParser parser_;
  BadInputPolicy policy_;
  std::ostream& err_;
  std::string unit_;
  ServeCounts counts_;
  std::vector<double> last_sent_;  // the last u answered (zeros before the first)
  std::vector<double> zeros_;
};

/// A UDP address that ngrc serve may bind: loopback only.
struct LoopbackAddress {
  bool ipv6 = false;
  std::array<unsigned char, 16> bytes{};  ///< network order (4 used for IPv4)
  int port = 0;                           ///< 0..65535 (0: an ephemeral port)
};

/// Parses ADDR:PORT with ADDR 127.x.y.z (dotted decimal), localhost
/// (127.0.0.1) or [::1]; PORT in 0..65535. Anything else (0.0.0.0, another
/// address, a host name, which is never resolved) throws InputError naming
/// `what` and the text.
[[nodiscard]] LoopbackAddress parse_loopback_address(std::string_view text, std::string_view what);

/// "127.0.0.1:5000" or "[::1]:5000".
[[nodiscard]] std::string format_address(const LoopbackAddress& address);

}  // namespace ngrc::cli
