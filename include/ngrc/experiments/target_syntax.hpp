// The text syntax of desired trajectories, start states and gains, shared by
// the experiment files and the CLI. The core holds these as data
// (desired_trajectory.hpp, controller.hpp); this header only reads text.
//
//   target:  fixed:N      the N-th fixed point (1-based, in the order of orbits.hpp)
//            orbit:P[@J]  the first period-P orbit, from its J-th point (1-based)
//            seq:v1,v2,…  the values in order (several outputs: points separated
//                         by ';', components by ',')
//            file:PATH    a CSV file, one row per point (csv.hpp)
//   state:   fixed:N, or comma-separated values, one per state component
//   gain:    one number k (K = k I), or a row-major square matrix with rows
//            separated by ';' ("0.5,0.1;0,0.3")
//
// `what` names the source: a flag ("--target") or a file, line and key
// ("fig4.toml:7: key 'target'"). Every error is an InputError whose message
// starts with `what`, then the text in quotes, then the reason:
//   "--target 'orbit:65': period must be in 1..64, got 65".
#pragma once

#include <Eigen/Core>
#include <string_view>

#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"

namespace ngrc {

/// A desired trajectory for `plant`, on the outputs of `spec`.
[[nodiscard]] DesiredTrajectory parse_target(std::string_view text, const Plant& plant,
                                             const FeatureSpec& spec, std::string_view what);

/// The same on the orbits of a catalog (orbits.hpp): a target and a start
/// state parsed on one catalog search each period of its plant once.
[[nodiscard]] DesiredTrajectory parse_target(std::string_view text, OrbitCatalog& orbits,
                                             const FeatureSpec& spec, std::string_view what);

/// A target that needs no plant: seq:... or file:PATH (fixed:N and orbit:P
/// are refused, since they are found on the plant).
[[nodiscard]] DesiredTrajectory parse_target(std::string_view text, const FeatureSpec& spec,
                                             std::string_view what);

/// A start state of `plant`.
[[nodiscard]] Eigen::VectorXd parse_state(std::string_view text, const Plant& plant,
                                          std::string_view what);
/// A start state of the catalog's plant, its fixed points from the catalog.
[[nodiscard]] Eigen::VectorXd parse_state(std::string_view text, OrbitCatalog& orbits,
                                          std::string_view what);

/// The gain K, output_dim x output_dim.
[[nodiscard]] Eigen::MatrixXd parse_gain(std::string_view text, int output_dim,
                                         std::string_view what);

}  // namespace ngrc
