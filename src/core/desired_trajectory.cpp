#include "ngrc/core/desired_trajectory.hpp"

#include <fmt/format.h>
#include <charconv>
#include <sstream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/orbits.hpp"

namespace ngrc {

namespace {

int parse_positive_int(std::string_view text, std::string_view what) {
  int value = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size() || value < 1) {
    throw InputError(fmt::format("{}: '{}' is not a positive integer", what, text));
  }
  return value;
}

PeriodicOrbit nth_orbit(const Plant& plant, int period, int index, std::string_view what) {
  OrbitOptions options;
  options.period = period;
  const auto orbits = find_periodic_orbits(plant, options);
  if (index > static_cast<int>(orbits.size())) {
    throw InputError(fmt::format("{}: plant '{}' has {} {} of period {}, asked for number {}", what,
                                 plant.name(), orbits.size(),
                                 period == 1 ? "fixed point(s)" : "orbit(s)", period, index));
  }
  return orbits[static_cast<std::size_t>(index - 1)];
}

}  // namespace

DesiredTrajectory::DesiredTrajectory(Eigen::MatrixXd points, std::string description)
    : points_(std::move(points)), description_(std::move(description)) {
  if (points_.rows() == 0 || points_.cols() == 0) throw InputError("target: the sequence is empty");
  if (!points_.allFinite()) throw InputError("target: the sequence contains NaN or inf");
  row_major_.resize(static_cast<std::size_t>(points_.size()));
  for (Eigen::Index r = 0; r < points_.rows(); ++r) {
    for (Eigen::Index c = 0; c < points_.cols(); ++c) {
      row_major_[static_cast<std::size_t>(r * points_.cols() + c)] = points_(r, c);
    }
  }
}

DesiredTrajectory DesiredTrajectory::from_csv(const std::filesystem::path& path, int output_dim) {
  const std::string text = read_file(path);
  std::istringstream in(text);
  std::string line;
  std::vector<double> values;
  int line_no = 0;
  bool first_content = true;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view content = trim(line);
    if (content.empty() || content.front() == '#') continue;
    const auto cells = split(content, ',');
    std::vector<double> row;
    try {
      for (auto cell : cells) {
        row.push_back(parse_finite_double(trim(cell), "value"));
      }
    } catch (const InputError& e) {
      if (first_content) {  // a header line
        first_content = false;
        continue;
      }
      throw InputError(fmt::format("{}:{}: {}", path.string(), line_no, e.what()));
    }
    first_content = false;
    if (static_cast<int>(row.size()) != output_dim) {
      throw InputError(fmt::format("{}:{}: expected {} value(s) per line (one per output), got {}",
                                   path.string(), line_no, output_dim, row.size()));
    }
    values.insert(values.end(), row.begin(), row.end());
  }
  if (values.empty())
    throw InputError(fmt::format("{}: no target values in the file", path.string()));
  const auto n = static_cast<Eigen::Index>(values.size()) / output_dim;
  Eigen::MatrixXd points(n, output_dim);
  for (Eigen::Index r = 0; r < n; ++r) {
    for (Eigen::Index c = 0; c < output_dim; ++c)
      points(r, c) = values[static_cast<std::size_t>(r * output_dim + c)];
  }
  return DesiredTrajectory(std::move(points), "file:" + path.string());
}

DesiredTrajectory parse_target(std::string_view text, const Plant& plant, const FeatureSpec& spec) {
  const std::string what = fmt::format("--target '{}'", text);
  const std::size_t colon = text.find(':');
  if (colon == std::string_view::npos) {
    throw InputError(what + ": expected fixed:N, orbit:P[@J], seq:v1,v2,... or file:PATH");
  }
  const std::string_view kind = text.substr(0, colon);
  const std::string_view arg = text.substr(colon + 1);
  const int d_out = spec.output_dim();
  auto project = [&](const Eigen::MatrixXd& states) {
    Eigen::MatrixXd y(states.rows(), d_out);
    for (int q = 0; q < d_out; ++q)
      y.col(q) = states.col(spec.outputs[static_cast<std::size_t>(q)]);
    return y;
  };
  if (kind == "fixed") {
    const int n = parse_positive_int(arg, what);
    const PeriodicOrbit orbit = nth_orbit(plant, 1, n, what);
    return DesiredTrajectory(project(orbit.points), std::string(text));
  }
  if (kind == "orbit") {
    const std::size_t at = arg.find('@');
    const int period = parse_positive_int(arg.substr(0, at), what);
    const int start =
        at == std::string_view::npos ? 1 : parse_positive_int(arg.substr(at + 1), what);
    const PeriodicOrbit orbit = nth_orbit(plant, period, 1, what);
    if (start > period) {
      throw InputError(fmt::format("{}: the orbit has {} points, asked to start at point {}", what,
                                   period, start));
    }
    Eigen::MatrixXd rotated(period, plant.state_dim());
    for (int r = 0; r < period; ++r) rotated.row(r) = orbit.points.row((r + start - 1) % period);
    return DesiredTrajectory(project(rotated), std::string(text));
  }
  if (kind == "seq") {
    const auto points = d_out == 1 ? split(arg, ',') : split(arg, ';');
    Eigen::MatrixXd y(static_cast<Eigen::Index>(points.size()), d_out);
    for (std::size_t r = 0; r < points.size(); ++r) {
      const auto comps =
          d_out == 1 ? std::vector<std::string_view>{points[r]} : split(points[r], ',');
      if (static_cast<int>(comps.size()) != d_out) {
        throw InputError(fmt::format("{}: point {} has {} value(s), need {} (one per output)", what,
                                     r + 1, comps.size(), d_out));
      }
      for (int c = 0; c < d_out; ++c) {
        y(static_cast<Eigen::Index>(r), c) =
            parse_finite_double(trim(comps[static_cast<std::size_t>(c)]), what);
      }
    }
    return DesiredTrajectory(std::move(y), std::string(text));
  }
  if (kind == "file") {
    if (arg.empty()) throw InputError(what + ": missing file name");
    return DesiredTrajectory::from_csv(std::filesystem::path(std::string(arg)), d_out);
  }
  throw InputError(
      fmt::format("{}: unknown target kind '{}' (expected fixed, orbit, seq or file)", what, kind));
}

Eigen::VectorXd parse_state(std::string_view text, const Plant& plant, std::string_view what) {
  if (text.starts_with("fixed:")) {
    const int n = parse_positive_int(text.substr(6), what);
    return nth_orbit(plant, 1, n, what).points.row(0).transpose();
  }
  const auto parts = split(text, ',');
  if (static_cast<int>(parts.size()) != plant.state_dim()) {
    throw InputError(fmt::format("{}: '{}' has {} value(s), plant '{}' has state dimension {}",
                                 what, text, parts.size(), plant.name(), plant.state_dim()));
  }
  Eigen::VectorXd x(plant.state_dim());
  for (int k = 0; k < plant.state_dim(); ++k)
    x(k) = parse_finite_double(trim(parts[static_cast<std::size_t>(k)]), what);
  return x;
}

}  // namespace ngrc
