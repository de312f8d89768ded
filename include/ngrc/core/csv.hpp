// The one CSV dialect of ngrc, for targets, data and results.
//
// Reading: cells are separated by ',' and trimmed; blank lines and lines
// starting with '#' are skipped. The first remaining line is a header only if
// every cell is a name (it starts with a letter or '_' and does not read as a
// number, so "inf" and "nan" are not names); otherwise it is data. Every data
// cell must be a finite number, every row must have as many cells as the
// first, and there must be at least one data row. There is no quoting.
//
// Writing: numbers round-trip exactly (format_double), a non-finite number is
// an empty cell, and text cells may not contain ',', '"' or line breaks.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

namespace ngrc {

struct CsvTable {
  std::vector<std::string> header;  ///< column names; empty if the text has no header line
  Eigen::MatrixXd values;           ///< rows x columns, all finite
  std::vector<long> lines;          ///< 1-based source line of each row
};

/// Parses `text`. Throws InputError, prefixed with `source` (a file name):
///  "SOURCE:LINE:COLUMN: 'text' is not a finite number" for a bad data cell,
///  followed by " (column 'NAME')" when there is a header, and by
///  " (empty cell)" / " (empty cell in column 'NAME')" for an empty one,
///  "SOURCE:LINE: expected N cell(s) (as in line L), found M" for a ragged row,
///  "SOURCE: no data rows" when nothing but a header (or nothing) is there.
[[nodiscard]] CsvTable parse_csv(std::string_view text, std::string_view source);

/// parse_csv of the file's content, with the path as the source.
[[nodiscard]] CsvTable read_csv(const std::filesystem::path& path);

/// Writes one CSV table row by row. The header (if not empty) is written by
/// the constructor; each row must then have as many cells as the header.
class CsvWriter {
 public:
  CsvWriter(std::ostream& os, const std::vector<std::string>& header);

  CsvWriter& cell(double v);  ///< format_double(v), or empty if v is not finite
  CsvWriter& cell(long long v);
  CsvWriter& cell(long v) { return cell(static_cast<long long>(v)); }
  CsvWriter& cell(int v) { return cell(static_cast<long long>(v)); }
  /// A text cell; throws std::invalid_argument for ',', '"', '\r' or '\n'.
  CsvWriter& cell(std::string_view text);
  CsvWriter& cell(const char* text) { return cell(std::string_view(text)); }
  CsvWriter& empty();
  /// Ends the row with '\n'; throws std::logic_error if the row's cell count
  /// differs from the header's.
  void end_row();

 private:
  void separator();

  std::ostream& os_;
  std::size_t columns_;
  std::size_t in_row_ = 0;
};

}  // namespace ngrc
