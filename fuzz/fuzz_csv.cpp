// Fuzzes the CSV reader (core csv.hpp) and the target files built on it
// (DesiredTrajectory::from_csv).
//
// Input: byte 0 chooses the target's output dimension (1..3); the rest is the
// CSV text. Checked on every table that parses:
//  - its documented shape: all values finite, one source line per row, lines
//    increasing, a header empty or one name per column;
//  - the writer round trip: CsvWriter's text parses back to the same header
//    and bit-identical values.
#include <Eigen/Core>
#include <bit>
#include <cmath>
#include <sstream>

#include "fuzz_common.hpp"
#include "ngrc/core/csv.hpp"
#include "ngrc/core/desired_trajectory.hpp"

namespace {

void check_table(const ngrc::CsvTable& t) {
  using ngrc_fuzz::finding;
  if (t.values.rows() < 1 || t.values.cols() < 1) finding("a parsed table has no values");
  if (!t.values.allFinite()) finding("a parsed table holds a non-finite value");
  if (static_cast<Eigen::Index>(t.lines.size()) != t.values.rows()) {
    finding("lines and rows differ in number");
  }
  for (std::size_t r = 0; r < t.lines.size(); ++r) {
    if (t.lines[r] < 1 || (r > 0 && t.lines[r] <= t.lines[r - 1])) {
      finding("source lines are not increasing from 1");
    }
  }
  if (!t.header.empty() && static_cast<Eigen::Index>(t.header.size()) != t.values.cols()) {
    finding("the header and the rows differ in width");
  }

  // The writer refuses '"' and '\r' in a text cell, which the reader allows
  // inside a name; such a header is left out of the round trip.
  bool writable_header = true;
  for (const auto& name : t.header)
    writable_header &= name.find_first_of("\"\r") == std::string::npos;
  const std::vector<std::string> header = writable_header ? t.header : std::vector<std::string>{};
  std::ostringstream text;
  {
    ngrc::CsvWriter w(text, header);
    for (Eigen::Index r = 0; r < t.values.rows(); ++r) {
      for (Eigen::Index c = 0; c < t.values.cols(); ++c) w.cell(t.values(r, c));
      w.end_row();
    }
  }
  const ngrc::CsvTable back = ngrc::parse_csv(text.str(), "round trip");
  if (back.header != header) finding("the CSV round trip changed the header");
  if (back.values.rows() != t.values.rows() || back.values.cols() != t.values.cols()) {
    finding("the CSV round trip changed the shape");
  }
  for (Eigen::Index r = 0; r < t.values.rows(); ++r) {
    for (Eigen::Index c = 0; c < t.values.cols(); ++c) {
      if (std::bit_cast<std::uint64_t>(back.values(r, c)) !=
          std::bit_cast<std::uint64_t>(t.values(r, c))) {
        finding("the CSV round trip changed a value");
      }
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int output_dim = 1 + data[0] % 3;
  const std::string_view text = ngrc_fuzz::as_text(data + 1, size - 1);

  ngrc_fuzz::accepts([&] { check_table(ngrc::parse_csv(text, "fuzz.csv")); });

  static ngrc_fuzz::TempFile file("target.csv");
  const auto& path = file.write(text);
  ngrc_fuzz::accepts([&] {
    const auto target = ngrc::DesiredTrajectory::from_csv(path, output_dim);
    if (target.output_dim() != output_dim || target.period() < 1 || !target.points().allFinite()) {
      ngrc_fuzz::finding("a target file gave a trajectory of the wrong shape");
    }
  });
  return 0;
}
