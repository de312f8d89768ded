// ClosedLoopResult serialisers, one schema for every writer (`ngrc control`,
// the experiments and the paper's figures).
//
// Trajectory CSV, one row per recorded iteration i = 0..last:
//     [gain,]iteration,<state names>,<u | u1,u2,...>,<output names>_des,relative_error
// (for the Henon map with a gain column: gain,iteration,x,y,u,x_des,relative_error).
// u_i is empty on the last row (no control is applied after it); numbers are
// round-trip exact and non-finite ones empty (csv.hpp).
//
// Run summary JSON: status, diverged_at (or null), steps (iterations run),
// settled_at and rmse (ControlMetrics; null if not reached or the run is too
// short), final_state (the last recorded state, all components) and
// final_output (Y at that iteration), saturated_steps (how many recorded u_i
// the actuator limits changed) and actuator_limits: {u_min, u_max, u_rate}
// as given (an empty list: not given; an infinite value is written null), or
// null for a run without limits.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "ngrc/core/actuator_limits.hpp"
#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/csv.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/plant.hpp"

namespace ngrc {

/// The trajectory header for `plant` with the outputs of `spec`.
[[nodiscard]] std::vector<std::string> trajectory_columns(const Plant& plant,
                                                          const FeatureSpec& spec, bool with_gain);

/// One row per recorded iteration of `r`; `gain` fills the first column when
/// the header has one (with_gain). Throws std::logic_error if the result's
/// shape does not match the writer's header.
void write_trajectory_rows(CsvWriter& w, const ClosedLoopResult& r, std::optional<double> gain);

/// The run's outcome under `m` (see above); `limits` are the run's
/// (ClosedLoopOptions::limits).
[[nodiscard]] nlohmann::json run_summary_json(const ClosedLoopResult& r, const ControlMetrics& m,
                                              const ActuatorLimits& limits = {});

}  // namespace ngrc
