// Recording a plant: the data `ngrc simulate` writes (trajectory.hpp), as a
// logger on a real system would record them.
//
// S segments of N steps are planned. Each starts from its own initial
// condition (uniform in the sampling region: the plant's default or the box
// of the options, or the fixed x0) and runs
//
//     X_{i+1} = F(X_i, u_i) + d_i,    d_i ~ N(0, diag(sigma_d^2))  (noise),
//
// recording the rows (u_i, X_i), i = 0 .. N: N + 1 rows, the u of the last
// row drawn and recorded but unused. The input u_i is, per control:
//
//   normal:  u_i ~ N(0, sigma_u^2), independent (the training data of
//            Sec. VI A);
//   lowpass: low-pass-filtered kicks, an AR(1) process
//                u_i = a u_{i-1} + sqrt(1 - a^2) sigma_u w_i,   w_i ~ N(0, 1),
//            a = exp(-1/tau) with tau in steps, started at u_0 ~ N(0,
//            sigma_u^2) in every segment, so u is stationary with standard
//            deviation sigma_u and lag-1 autocorrelation a (Kent, Barbosa &
//            Gauthier 2024 drive their circuit with such kicks);
//   file:    a given sequence (`inputs`), one row per recorded row, in order.
//
// Escape (as training_data.hpp with EscapeAction::segment): a state that is
// non-finite or beyond escape_bound in some component, or (EscapeTest::region,
// the default) outside the sampling region, is not recorded. It ends the
// current segment, which keeps its rows (the last one holds the u that led to
// the escape), and a new segment from a new initial condition runs the steps
// the planned one still lacks. So the recording always holds S N steps
// (transitions), in S segments plus one per escape. A segment that escapes in
// its first step holds no step and is dropped; after max_restarts of those
// the recording is refused (InputError).
//
// Random draws, in order, from Rng(seed): per segment the start (unless x0),
// then per row the inputs (unless file) and the noise of the step.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string_view>
#include <utility>
#include <vector>

#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/training_data.hpp"
#include "ngrc/core/trajectory.hpp"

namespace ngrc {

enum class InputKind {
  normal,   ///< u_i ~ N(0, sigma_u^2), independent
  lowpass,  ///< AR(1) kicks with time constant tau, stationary std sigma_u
  file,     ///< the rows of SimulateOptions::inputs
};
template <>
struct EnumNames<InputKind> {
  static constexpr std::array<std::pair<InputKind, std::string_view>, 3> list{
      {{InputKind::normal, "normal"}, {InputKind::lowpass, "lowpass"}, {InputKind::file, "file"}}};
};

/// Caps: one recording plans at most kMaxSimulateRows rows in all.
inline constexpr long long kMaxSimulateRows = 100'000'000;
inline constexpr int kMaxSimulateSegments = 1'000'000;

struct SimulateOptions {
  int steps = 1000;  ///< N: steps per segment (N + 1 rows)
  int segments = 1;  ///< S
  InputKind input = InputKind::normal;
  double sigma_u = 0.1;  ///< std of u (normal, lowpass)
  double tau = 10.0;     ///< lowpass time constant in steps: a = exp(-1/tau)
  /// file: the inputs, rows x d_u, used in order (segments (steps + 1) rows
  /// suffice when nothing escapes; running out is an InputError).
  Eigen::MatrixXd inputs;
  std::vector<double> noise_sigma;  ///< process noise per state component (empty: none)
  /// The start of every segment (empty: a uniform draw from the region).
  std::vector<double> x0;
  std::vector<double> box_lower;  ///< the sampling box (both empty: the plant's region)
  std::vector<double> box_upper;
  EscapeTest escape = EscapeTest::region;
  double escape_bound = 1e3;
  /// Segments that escape in their first step before the recording is refused.
  int max_restarts = 100000;
  std::uint64_t seed = 1;

  /// Throws InputError naming the field and the value (sizes checked
  /// against `plant`).
  void validate(const Plant& plant) const;
};

struct SimulateResult {
  /// Columns: the plant's control names (info().controls: u, or u1, u2, ...),
  /// then its state names; segment labels 0, 1, ... in order.
  Trajectory trajectory;
  int escapes = 0;   ///< segments ended by an escape (their rows are kept)
  int restarts = 0;  ///< segments dropped because they escaped in their first step
};

/// The low-pass coefficient a = exp(-1/tau).
[[nodiscard]] double lowpass_coefficient(double tau);

/// Records the plant (see the top of this file). A pure function of the
/// plant and the options.
[[nodiscard]] SimulateResult simulate(const Plant& plant, const SimulateOptions& options);

}  // namespace ngrc
