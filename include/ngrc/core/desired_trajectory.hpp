// Desired trajectories Y_des,i for the control law (Sec. VI B): a fixed point,
// a periodic orbit, an arbitrary repeating sequence, or a sequence read from a
// CSV file. All of them repeat: Y_des,i is point (i mod n) of the sequence, so
// the first listed value is Y_des,0.
//
// This header holds the trajectories as data. The text syntax of the CLI and
// the experiment files (fixed:N, orbit:P@J, seq:..., file:PATH) is parsed in
// ngrc/experiments/target_syntax.hpp.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

#include "ngrc/core/features.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"

namespace ngrc {

class DesiredTrajectory {
 public:
  /// Rows are the points Y_des (each of output dimension), repeated in order.
  /// Throws InputError for an empty or non-finite sequence.
  explicit DesiredTrajectory(Eigen::MatrixXd points, std::string description = "");

  [[nodiscard]] int output_dim() const { return static_cast<int>(points_.cols()); }
  [[nodiscard]] int period() const { return static_cast<int>(points_.rows()); }
  [[nodiscard]] const Eigen::MatrixXd& points() const { return points_; }
  [[nodiscard]] const std::string& description() const { return description_; }
  /// Y_des,i as a span of output_dim() values (valid for the trajectory's life).
  [[nodiscard]] std::span<const double> at(long i) const noexcept {
    const long n = period();
    return row(static_cast<int>(((i % n) + n) % n));
  }
  /// Point `r` (0 <= r < period()) of the sequence.
  [[nodiscard]] std::span<const double> row(int r) const noexcept {
    return {row_major_.data() + static_cast<std::ptrdiff_t>(r) * output_dim(),
            static_cast<std::size_t>(output_dim())};
  }

  /// The `number`-th fixed point of `plant` (1-based, in the order of
  /// orbits.hpp), projected on the outputs of `spec`: a sequence of one point.
  /// Throws InputError if the plant has fewer fixed points.
  static DesiredTrajectory fixed_point(const Plant& plant, const FeatureSpec& spec, int number);
  /// The first period-`period` orbit of `plant` (orbits.hpp), projected on the
  /// outputs of `spec`, starting at its point `phase` (0 <= phase < period): Y_des,0
  /// is point phase, Y_des,1 point phase + 1, ... Throws InputError for a period
  /// outside 1..kMaxOrbitPeriod, a phase outside 0..period-1 or no such orbit.
  static DesiredTrajectory periodic_orbit(const Plant& plant, const FeatureSpec& spec, int period,
                                          int phase);
  /// The same two on the orbits of a catalog (orbits.hpp), which searches
  /// each period of its plant once for all of them.
  static DesiredTrajectory fixed_point(OrbitCatalog& orbits, const FeatureSpec& spec, int number);
  static DesiredTrajectory periodic_orbit(OrbitCatalog& orbits, const FeatureSpec& spec, int period,
                                          int phase);

  /// Reads a CSV (csv.hpp) of one row per point and one column per output;
  /// an optional header is a line of names. Errors name the file and line.
  static DesiredTrajectory from_csv(const std::filesystem::path& path, int output_dim);

 private:
  Eigen::MatrixXd points_;
  std::vector<double> row_major_;
  std::string description_;
};

}  // namespace ngrc
