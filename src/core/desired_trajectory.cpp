#include "ngrc/core/desired_trajectory.hpp"

#include <fmt/format.h>

#include "ngrc/core/csv.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/orbits.hpp"

namespace ngrc {

namespace {

// The output components of each state row.
Eigen::MatrixXd project(const Eigen::MatrixXd& states, const FeatureSpec& spec) {
  const int d_out = spec.output_dim();
  Eigen::MatrixXd y(states.rows(), d_out);
  for (int q = 0; q < d_out; ++q) {
    const int comp = spec.outputs[static_cast<std::size_t>(q)];
    if (comp < 0 || comp >= states.cols()) {
      throw InputError(fmt::format("output component {} is outside the state dimension {}", comp,
                                   states.cols()));
    }
    y.col(q) = states.col(comp);
  }
  return y;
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

DesiredTrajectory DesiredTrajectory::fixed_point(const Plant& plant, const FeatureSpec& spec,
                                                 int number) {
  OrbitCatalog orbits(plant);
  return fixed_point(orbits, spec, number);
}

DesiredTrajectory DesiredTrajectory::fixed_point(OrbitCatalog& orbits, const FeatureSpec& spec,
                                                 int number) {
  const PeriodicOrbit& orbit = orbits.orbit(1, number);
  return DesiredTrajectory(project(orbit.points, spec), fmt::format("fixed point {}", number));
}

DesiredTrajectory DesiredTrajectory::periodic_orbit(const Plant& plant, const FeatureSpec& spec,
                                                    int period, int phase) {
  OrbitCatalog orbits(plant);
  return periodic_orbit(orbits, spec, period, phase);
}

DesiredTrajectory DesiredTrajectory::periodic_orbit(OrbitCatalog& orbits, const FeatureSpec& spec,
                                                    int period, int phase) {
  if (period < 1 || period > kMaxOrbitPeriod) {
    throw InputError(fmt::format("period must be in 1..{}, got {}", kMaxOrbitPeriod, period));
  }
  if (phase < 0 || phase >= period) {
    throw InputError(fmt::format("the orbit has {} point(s), asked to start at point {}", period,
                                 static_cast<long>(phase) + 1));
  }
  const PeriodicOrbit& orbit = orbits.orbit(period, 1);
  Eigen::MatrixXd rotated(period, orbits.plant().state_dim());
  for (int r = 0; r < period; ++r) rotated.row(r) = orbit.points.row((r + phase) % period);
  return DesiredTrajectory(project(rotated, spec),
                           fmt::format("period-{} orbit from point {}", period, phase + 1));
}

DesiredTrajectory DesiredTrajectory::from_csv(const std::filesystem::path& path, int output_dim) {
  const CsvTable table = read_csv(path);
  if (table.values.cols() != output_dim) {
    throw InputError(fmt::format("{}:{}: expected {} value(s) per line (one per output), got {}",
                                 path.string(), table.lines.front(), output_dim,
                                 table.values.cols()));
  }
  return DesiredTrajectory(table.values, "file:" + path.string());
}

}  // namespace ngrc
