// Desired trajectories Y_des,i for the control law (Sec. VI B): a fixed point,
// a periodic orbit, an arbitrary repeating sequence, or a sequence read from a
// CSV file. All of them repeat: Y_des,i is point (i mod n) of the sequence, so
// the first listed value is Y_des,0.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

#include "ngrc/core/features.hpp"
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

  /// Reads a CSV of one row per point and one column per output. A first line
  /// that is not numeric is taken as a header; blank lines and lines starting
  /// with '#' are skipped. Errors name the file and the line.
  static DesiredTrajectory from_csv(const std::filesystem::path& path, int output_dim);

 private:
  Eigen::MatrixXd points_;
  std::vector<double> row_major_;
  std::string description_;
};

/// Parses a target specification for `plant` and `spec` (Y = the outputs):
///   fixed:N      the N-th fixed point (1-based, in the order of orbits.hpp)
///   orbit:P[@J]  the first period-P orbit, starting from its J-th point (1-based)
///   seq:v1,v2,…  the values in order (for several outputs: points separated
///                by ';', components by ',')
///   file:PATH    a CSV file (see from_csv)
/// Throws InputError naming the specification.
[[nodiscard]] DesiredTrajectory parse_target(std::string_view text, const Plant& plant,
                                             const FeatureSpec& spec);

/// Parses a start state: "fixed:N" (the N-th fixed point) or comma-separated
/// values, one per state component. `what` names the source (e.g. "--x0").
[[nodiscard]] Eigen::VectorXd parse_state(std::string_view text, const Plant& plant,
                                          std::string_view what);

}  // namespace ngrc
