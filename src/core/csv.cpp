#include "ngrc/core/csv.hpp"

#include <fmt/format.h>
#include <charconv>
#include <cmath>
#include <ostream>
#include <stdexcept>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc {

namespace {

// A header cell is a name: it starts with a letter or '_' and is not a number
// that from_chars reads ("inf", "nan", "infinity").
bool is_name(std::string_view cell) {
  if (cell.empty()) return false;
  const char c = cell.front();
  const bool starts_like_name = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
  if (!starts_like_name) return false;
  // Printable ASCII only: a name must survive CsvWriter and a terminal.
  for (const char ch : cell) {
    if (ch < 0x20 || ch > 0x7e) return false;
  }
  double ignored = 0.0;
  const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), ignored);
  return !(r.ec == std::errc() && r.ptr == cell.data() + cell.size());
}

}  // namespace

CsvTable parse_csv(std::string_view text, std::string_view source) {
  CsvTable table;
  std::vector<double> values;  // row-major
  std::size_t columns = 0;
  long first_line = 0;
  bool first_content = true;
  long line_no = 0;
  for (const std::string_view line : split(text, '\n')) {
    ++line_no;
    const std::string_view content = trim(line);
    if (content.empty() || content.front() == '#') continue;
    const auto cells = split(content, ',');
    if (first_content) {
      first_content = false;
      bool all_names = true;
      for (auto cell : cells) all_names = all_names && is_name(trim(cell));
      if (all_names) {
        for (auto cell : cells) table.header.emplace_back(trim(cell));
        columns = cells.size();
        first_line = line_no;
        continue;
      }
    }
    if (columns == 0) {
      columns = cells.size();
      first_line = line_no;
    } else if (cells.size() != columns) {
      throw InputError(fmt::format("{}:{}: expected {} cell(s) (as in line {}), found {}", source,
                                   line_no, columns, first_line, cells.size()));
    }
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const std::string_view cell = trim(cells[c]);
      try {
        values.push_back(parse_finite_double(cell, "value"));
      } catch (const InputError&) {
        // Named by its column where the table has a header.
        std::string where;
        if (cell.empty()) {
          where = table.header.empty()
                      ? " (empty cell)"
                      : fmt::format(" (empty cell in column '{}')", abbreviate(table.header[c]));
        } else if (!table.header.empty()) {
          where = fmt::format(" (column '{}')", abbreviate(table.header[c]));
        }
        throw InputError(fmt::format("{}:{}:{}: '{}' is not a finite number{}", source, line_no,
                                     c + 1, abbreviate(cell), where));
      }
    }
    table.lines.push_back(line_no);
  }
  if (table.lines.empty()) throw InputError(fmt::format("{}: no data rows", source));
  const auto rows = static_cast<Eigen::Index>(table.lines.size());
  const auto cols = static_cast<Eigen::Index>(columns);
  table.values.resize(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r) {
    for (Eigen::Index c = 0; c < cols; ++c)
      table.values(r, c) = values[static_cast<std::size_t>(r * cols + c)];
  }
  return table;
}

CsvTable read_csv(const std::filesystem::path& path) {
  return parse_csv(read_file(path), path.string());
}

CsvWriter::CsvWriter(std::ostream& os, const std::vector<std::string>& header)
    : os_(os), columns_(header.size()) {
  for (const auto& name : header) cell(std::string_view(name));
  if (!header.empty()) end_row();
}

void CsvWriter::separator() {
  if (in_row_++ > 0) os_ << ',';
}

CsvWriter& CsvWriter::cell(double v) {
  separator();
  if (std::isfinite(v)) os_ << format_double(v);
  return *this;
}

CsvWriter& CsvWriter::cell(long long v) {
  separator();
  os_ << v;
  return *this;
}

CsvWriter& CsvWriter::cell(std::string_view text) {
  if (text.find_first_of(",\"\r\n") != std::string_view::npos) {
    throw std::invalid_argument(
        fmt::format("CSV cell '{}' contains a separator, quote or line "
                    "break",
                    abbreviate(text)));
  }
  separator();
  os_ << text;
  return *this;
}

CsvWriter& CsvWriter::empty() {
  separator();
  return *this;
}

void CsvWriter::end_row() {
  if (columns_ != 0 && in_row_ != columns_) {
    throw std::logic_error(fmt::format("CSV row has {} cell(s), the header {}", in_row_, columns_));
  }
  os_ << '\n';
  in_row_ = 0;
}

}  // namespace ngrc
