#include "ngrc/core/trajectory.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <ostream>
#include <stdexcept>

#include "ngrc/core/csv.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc {

namespace {

// Labels are doubles in the CSV; an integer label must be exactly
// representable, |v| <= 2^53.
constexpr double kMaxLabel = 9007199254740992.0;

std::string_view source_name(const Trajectory& t) {
  return t.source.empty() ? std::string_view("trajectory") : std::string_view(t.source);
}

}  // namespace

Eigen::Index Trajectory::segment_end(int s) const {
  const auto next = static_cast<std::size_t>(s) + 1;
  return next < segment_starts.size() ? segment_starts[next] : values.rows();
}

int Trajectory::column(std::string_view name) const {
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (columns[c] == name) return static_cast<int>(c);
  }
  return -1;
}

std::vector<std::string> Trajectory::source_columns() const {
  std::vector<std::string> names = columns;
  if (segment_column >= 0) {
    const auto at = std::min<std::size_t>(static_cast<std::size_t>(segment_column), names.size());
    names.insert(names.begin() + static_cast<std::ptrdiff_t>(at), std::string(kSegmentColumn));
  }
  return names;
}

void Trajectory::check() const {
  const auto fail = [&](const std::string& what) {
    throw std::invalid_argument(fmt::format("trajectory {}: {}", source_name(*this), what));
  };
  if (values.cols() != static_cast<Eigen::Index>(columns.size())) {
    fail(fmt::format("{} columns named, {} in the values", columns.size(), values.cols()));
  }
  if (columns.empty()) fail("no columns");
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (columns[c].empty() || columns[c] == kSegmentColumn) {
      fail(fmt::format("column {} may not be named '{}'", c + 1, columns[c]));
    }
    for (std::size_t d = 0; d < c; ++d) {
      if (columns[c] == columns[d]) fail(fmt::format("column '{}' appears twice", columns[c]));
    }
  }
  if (!values.allFinite()) fail("a value is not finite");
  if ((values.rows() == 0) != segment_starts.empty() ||
      (!segment_starts.empty() && segment_starts.front() != 0)) {
    fail("the first segment must start at row 0");
  }
  for (std::size_t s = 1; s < segment_starts.size(); ++s) {
    if (!(segment_starts[s - 1] < segment_starts[s]) || segment_starts[s] >= values.rows()) {
      fail("segment starts must be ascending rows, each segment non-empty");
    }
  }
  if (segment_labels.size() != segment_starts.size()) {
    fail(fmt::format("{} segment labels for {} segments", segment_labels.size(),
                     segment_starts.size()));
  }
  if (!lines.empty() && static_cast<Eigen::Index>(lines.size()) != values.rows()) {
    fail("one source line per row");
  }
}

Trajectory parse_trajectory(std::string_view text, std::string_view source) {
  const CsvTable table = parse_csv(text, source);
  if (table.header.empty()) {
    throw InputError(fmt::format(
        "{}:{}: a header line of column names is required (e.g. segment,u,x,y), found data", source,
        table.lines.front()));
  }
  const auto& header = table.header;
  for (std::size_t c = 0; c < header.size(); ++c) {
    // The writer's text cells exclude '"' (csv.hpp): a name must survive the
    // round trip.
    if (header[c].find('"') != std::string::npos) {
      throw InputError(fmt::format("{}: column {} name '{}' contains '\"', which is not allowed",
                                   source, c + 1, abbreviate(header[c])));
    }
    for (std::size_t d = 0; d < c; ++d) {
      if (header[c] == header[d]) {
        throw InputError(fmt::format("{}: column '{}' appears twice (columns {} and {})", source,
                                     abbreviate(header[c]), d + 1, c + 1));
      }
    }
  }
  if (header.size() == 1 && header.front() == kSegmentColumn) {
    throw InputError(fmt::format("{}: no columns besides '{}'", source, kSegmentColumn));
  }
  Trajectory t;
  t.source = std::string(source);
  t.lines = table.lines;
  const auto seg = std::find(header.begin(), header.end(), kSegmentColumn);
  t.segment_column = seg == header.end() ? -1 : static_cast<int>(seg - header.begin());
  const Eigen::Index rows = table.values.rows();
  t.values.resize(rows, static_cast<Eigen::Index>(header.size()) - (t.segment_column >= 0));
  Eigen::Index out = 0;
  for (std::size_t c = 0; c < header.size(); ++c) {
    if (static_cast<int>(c) == t.segment_column) continue;
    t.columns.push_back(header[c]);
    t.values.col(out++) = table.values.col(static_cast<Eigen::Index>(c));
  }
  if (t.segment_column < 0) {
    t.segment_starts = {0};
    t.segment_labels = {0};
    return t;
  }
  // A change of label starts a new segment.
  for (Eigen::Index r = 0; r < rows; ++r) {
    const double v = table.values(r, t.segment_column);
    if (v != std::floor(v) || std::abs(v) > kMaxLabel) {
      throw InputError(fmt::format("{}:{}:{}: segment label '{}' is not an integer", source,
                                   table.lines[static_cast<std::size_t>(r)], t.segment_column + 1,
                                   format_double(v)));
    }
    const auto label = static_cast<long long>(v);
    if (r == 0 || label != t.segment_labels.back()) {
      t.segment_starts.push_back(r);
      t.segment_labels.push_back(label);
    }
  }
  return t;
}

Trajectory read_trajectory(const std::filesystem::path& path) {
  return parse_trajectory(read_file(path), path.string());
}

void write_trajectory(std::ostream& out, const Trajectory& trajectory) {
  trajectory.check();
  std::vector<std::string> header{std::string(kSegmentColumn)};
  header.insert(header.end(), trajectory.columns.begin(), trajectory.columns.end());
  CsvWriter w(out, header);
  for (int s = 0; s < trajectory.segment_count(); ++s) {
    const long long label = trajectory.segment_labels[static_cast<std::size_t>(s)];
    for (Eigen::Index r = trajectory.segment_begin(s); r < trajectory.segment_end(s); ++r) {
      w.cell(label);
      for (Eigen::Index c = 0; c < trajectory.values.cols(); ++c) w.cell(trajectory.values(r, c));
      w.end_row();
    }
  }
}

void save_trajectory(const std::filesystem::path& path, const Trajectory& trajectory) {
  trajectory.check();
  write_file_atomically(path, [&](std::ostream& out) { write_trajectory(out, trajectory); });
}

// ---- ColumnMapping ----------------------------------------------------------

std::vector<std::string> ColumnMapping::state_columns() const {
  std::vector<std::string> state = observe;
  for (const auto& name : outputs) {
    if (std::find(state.begin(), state.end(), name) == state.end()) state.push_back(name);
  }
  return state;
}

void ColumnMapping::validate() const {
  const auto check_list = [](const std::vector<std::string>& names, std::string_view what) {
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (names[k].empty()) throw InputError(fmt::format("{}: an empty column name", what));
      if (names[k] == kSegmentColumn) {
        throw InputError(fmt::format(
            "{}: '{}' marks the segments and cannot be a control or a state", what, names[k]));
      }
      for (std::size_t j = 0; j < k; ++j) {
        if (names[j] == names[k]) {
          throw InputError(
              fmt::format("{}: column '{}' is named twice", what, abbreviate(names[k])));
        }
      }
    }
  };
  check_list(controls, "controls");
  check_list(observe, "observe");
  check_list(outputs, "outputs");
  if (observe.empty()) throw InputError("observe: no observed column");
  if (outputs.empty()) throw InputError("outputs: no output column");
  for (const auto& name : state_columns()) {
    if (std::find(controls.begin(), controls.end(), name) != controls.end()) {
      throw InputError(fmt::format("column '{}' cannot be both a control and a state component",
                                   abbreviate(name)));
    }
  }
}

FeatureSpec ColumnMapping::apply(FeatureSpec base) const {
  validate();
  const auto state = state_columns();
  base.state_dim = static_cast<int>(state.size());
  base.control_dim = static_cast<int>(controls.size());
  base.state_names = state;
  base.observed.clear();
  for (std::size_t k = 0; k < observe.size(); ++k) base.observed.push_back(static_cast<int>(k));
  base.outputs.clear();
  for (const auto& name : outputs) {
    base.outputs.push_back(
        static_cast<int>(std::find(state.begin(), state.end(), name) - state.begin()));
  }
  return base;
}

std::vector<TrainingSegment> training_segments(const std::vector<Trajectory>& trajectories,
                                               const ColumnMapping& mapping) {
  mapping.validate();
  const auto state = mapping.state_columns();
  std::vector<TrainingSegment> segments;
  for (const auto& t : trajectories) {
    const auto find = [&](const std::string& name) {
      const int c = t.column(name);
      if (c < 0) {
        throw InputError(fmt::format("{}: no column '{}' (columns: {})", source_name(t),
                                     abbreviate(name), fmt::join(t.source_columns(), ", ")));
      }
      return static_cast<Eigen::Index>(c);
    };
    std::vector<Eigen::Index> u_cols;
    std::vector<Eigen::Index> x_cols;
    for (const auto& name : mapping.controls) u_cols.push_back(find(name));
    for (const auto& name : state) x_cols.push_back(find(name));
    for (int s = 0; s < t.segment_count(); ++s) {
      const Eigen::Index begin = t.segment_begin(s);
      const Eigen::Index rows = t.segment_end(s) - begin;
      TrainingSegment seg;
      seg.states.resize(rows, static_cast<Eigen::Index>(x_cols.size()));
      seg.controls.resize(rows - 1, static_cast<Eigen::Index>(u_cols.size()));
      for (std::size_t k = 0; k < x_cols.size(); ++k) {
        seg.states.col(static_cast<Eigen::Index>(k)) = t.values.col(x_cols[k]).segment(begin, rows);
      }
      for (std::size_t k = 0; k < u_cols.size(); ++k) {
        seg.controls.col(static_cast<Eigen::Index>(k)) =
            t.values.col(u_cols[k]).segment(begin, rows - 1);
      }
      segments.push_back(std::move(seg));
    }
  }
  return segments;
}

}  // namespace ngrc
