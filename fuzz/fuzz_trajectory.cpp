// Fuzzes the trajectory reader (core trajectory.hpp) and the column mapping
// built on it (training_segments).
//
// Input: byte 0 chooses how many leading columns are mapped (as controls,
// observed and outputs); the rest is the CSV text. Checked on every
// trajectory that parses:
//  - its documented shape: Trajectory::check() holds (finite values, unique
//    names without "segment", segments ascending and non-empty, one label
//    per segment, one source line per row), and consecutive segments have
//    different labels;
//  - the writer round trip: write_trajectory's text parses back to the same
//    columns, segments, labels and bit-identical values;
//  - the mapping: training_segments gives one segment per segment, with R
//    states and R - 1 controls for a segment of R rows.
#include <Eigen/Core>
#include <bit>
#include <sstream>
#include <stdexcept>

#include "fuzz_common.hpp"
#include "ngrc/core/trajectory.hpp"

namespace {

void check_trajectory(const ngrc::Trajectory& t, int mapped) {
  using ngrc_fuzz::finding;
  try {
    t.check();
  } catch (const std::invalid_argument& e) {
    finding(std::string("a parsed trajectory breaks its invariants: ") + e.what());
  }
  for (std::size_t s = 1; s < t.segment_labels.size(); ++s) {
    if (t.segment_labels[s] == t.segment_labels[s - 1]) finding("two segments share a label");
  }

  std::ostringstream text;
  ngrc::write_trajectory(text, t);
  const ngrc::Trajectory back = ngrc::parse_trajectory(text.str(), "round trip");
  if (back.columns != t.columns) finding("the round trip changed the columns");
  if (back.segment_starts != t.segment_starts || back.segment_labels != t.segment_labels) {
    finding("the round trip changed the segments");
  }
  if (back.values.rows() != t.values.rows() || back.values.cols() != t.values.cols()) {
    finding("the round trip changed the shape");
  }
  for (Eigen::Index r = 0; r < t.values.rows(); ++r) {
    for (Eigen::Index c = 0; c < t.values.cols(); ++c) {
      if (std::bit_cast<std::uint64_t>(back.values(r, c)) !=
          std::bit_cast<std::uint64_t>(t.values(r, c))) {
        finding("the round trip changed a value");
      }
    }
  }

  // Map the first columns: column 0 a control (if there are two or more),
  // the next ones observed, the last of them the output.
  const int n = std::min<int>(mapped, static_cast<int>(t.columns.size()));
  if (n < 1) return;
  ngrc::ColumnMapping mapping;
  const int first_state = n >= 2 ? 1 : 0;
  if (first_state == 1) mapping.controls = {t.columns[0]};
  for (int c = first_state; c < n; ++c) {
    mapping.observe.push_back(t.columns[static_cast<std::size_t>(c)]);
  }
  mapping.outputs = {mapping.observe.back()};
  const auto segments = ngrc::training_segments({t}, mapping);
  if (static_cast<int>(segments.size()) != t.segment_count()) {
    finding("training_segments gave another number of segments");
  }
  for (int s = 0; s < t.segment_count(); ++s) {
    const auto rows = t.segment_end(s) - t.segment_begin(s);
    const auto& seg = segments[static_cast<std::size_t>(s)];
    if (seg.states.rows() != rows || seg.controls.rows() != rows - 1 ||
        seg.states.cols() != static_cast<Eigen::Index>(mapping.observe.size()) ||
        seg.controls.cols() != static_cast<Eigen::Index>(mapping.controls.size())) {
      finding("a training segment has the wrong shape");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int mapped = data[0] % 5;
  const std::string_view text = ngrc_fuzz::as_text(data + 1, size - 1);
  ngrc_fuzz::accepts([&] { check_trajectory(ngrc::parse_trajectory(text, "fuzz.csv"), mapped); });
  return 0;
}
