// A recorded trajectory: named columns, rows in time order, split into
// segments. The data format of `ngrc simulate` and `ngrc train --data`
// (docs/data.md).
//
// Row i holds the measurement X_i and the input u_i applied after it, so that
//
//     X_{i+1} = F(X_i, u_i):
//
// a segment of R rows holds R states and R - 1 transitions; the u of its last
// row is recorded but drives nothing. Segments are independent pieces of
// trajectory (separate experiments, or a restart after an escape): nothing
// is computed across a segment boundary, in particular no delay tap
// (training_data.hpp, dataset_from_segments).
//
// CSV (the one dialect of csv.hpp): a header line of column names is
// required, then one row per line. Every cell must be a finite number; an
// empty, non-numeric or non-finite cell is refused with FILE:LINE:COLUMN and
// the column's name, and so is a repeated column name or one holding '"'. An optional column
// named `segment` holds integer labels: a change of label from one row to the
// next starts a new segment (the same label may come back later: it is
// another segment). Without it the file is one segment. Several files are
// several segments, never joined. Columns nobody asks for (e.g. a time
// column) are carried along and ignored by the mapping.
//
// Writing: a `segment` column first (always, with the segment labels), then
// the columns in order; numbers as format_double (they read back
// bit-identical); the file is written atomically.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

#include "ngrc/core/features.hpp"
#include "ngrc/core/training_data.hpp"

namespace ngrc {

/// The name of the column that marks segments.
inline constexpr std::string_view kSegmentColumn = "segment";

struct Trajectory {
  /// Where the rows came from (a file name), for messages; empty: built in memory.
  std::string source;
  /// The column names, in order, without the segment column.
  std::vector<std::string> columns;
  /// rows x columns, all finite, in time order.
  Eigen::MatrixXd values;
  /// First row of each segment: ascending, the first is 0 (empty iff no rows).
  /// Segment s holds rows segment_starts[s] .. segment_end(s) - 1.
  std::vector<Eigen::Index> segment_starts;
  /// The label of each segment (the segment column's value; 0 without one).
  std::vector<long long> segment_labels;
  /// 1-based source line of each row (empty when built in memory).
  std::vector<long> lines;
  /// Position of the segment column in the source header (-1: none), to list
  /// the columns as the file has them.
  int segment_column = -1;

  [[nodiscard]] Eigen::Index rows() const { return values.rows(); }
  [[nodiscard]] int segment_count() const { return static_cast<int>(segment_starts.size()); }
  [[nodiscard]] Eigen::Index segment_begin(int s) const {
    return segment_starts[static_cast<std::size_t>(s)];
  }
  [[nodiscard]] Eigen::Index segment_end(int s) const;
  /// Index of the column `name` in `columns`, or -1.
  [[nodiscard]] int column(std::string_view name) const;
  /// The column names as in the source ("segment" included where it was).
  [[nodiscard]] std::vector<std::string> source_columns() const;
  /// Throws std::invalid_argument if the invariants above do not hold
  /// (shapes, finite values, ascending segment starts, a unique, non-empty
  /// name per column that is not "segment", one label per segment).
  void check() const;
};

/// Parses a trajectory CSV (see the top of this file). Errors are InputError:
///  "SOURCE:LINE:COLUMN: '' is not a finite number (empty cell in column 'u')",
///  "SOURCE:LINE:COLUMN: 'abc' is not a finite number (column 'x')",
///  "SOURCE:LINE:COLUMN: segment label '1.5' is not an integer",
///  "SOURCE:LINE: a header line of column names is required, found data",
///  "SOURCE: column 'x' appears twice (columns 2 and 4)".
[[nodiscard]] Trajectory parse_trajectory(std::string_view text, std::string_view source);
/// parse_trajectory of a file, named by its path.
[[nodiscard]] Trajectory read_trajectory(const std::filesystem::path& path);
/// Writes the CSV text (segment column first, then `columns`).
void write_trajectory(std::ostream& out, const Trajectory& trajectory);
/// write_trajectory into `path`, atomically (io.hpp).
void save_trajectory(const std::filesystem::path& path, const Trajectory& trajectory);

/// Which columns are the controls u and which the state X of a model.
/// The model's state is `observe`, then the `outputs` not observed, in that
/// order (state_columns()): --controls u --observe x,y --outputs x gives the
/// state (x, y), observed {0, 1}, outputs {0}, exactly the spec
/// default_feature_spec gives for the Henon map.
struct ColumnMapping {
  std::vector<std::string> controls;  ///< u columns (may be empty: an autonomous model)
  std::vector<std::string> observe;   ///< observed columns X (the features' inputs)
  std::vector<std::string> outputs;   ///< predicted and controlled columns Y
  /// observe, then the outputs not observed.
  [[nodiscard]] std::vector<std::string> state_columns() const;
  /// Throws InputError: no observed or no output column, an empty or
  /// repeated name within a list, "segment", or a column that is both a
  /// control and a state.
  void validate() const;
  /// `base` (taps, skip, orders, terms, ...) with state_dim, control_dim,
  /// state_names, observed and outputs set from the mapping.
  [[nodiscard]] FeatureSpec apply(FeatureSpec base) const;
};

/// The training segments of `trajectories` under `mapping`, in order: one per
/// segment of each trajectory, states = the state columns of its rows,
/// controls = the control columns of all rows but its last. A column of the
/// mapping that a trajectory lacks is an InputError:
///   "FILE: no column 'z' (columns: segment, u, x, y)".
[[nodiscard]] std::vector<TrainingSegment> training_segments(
    const std::vector<Trajectory>& trajectories, const ColumnMapping& mapping);

}  // namespace ngrc
