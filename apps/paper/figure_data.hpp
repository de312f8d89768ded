// The data of each figure as one tidy CSV (ngrc's CSV dialect, csv.hpp), one
// schema per experiment kind:
//   attractor:         set,index,<state 1>,<state 2>   (sets: kAttractorSets)
//   prediction_sweep:  sigma_d,m_train,trials,rmse_mean,rmse_se,alpha_mean,alpha_se
//   control_task:      gain,iteration,<states>,<controls>,<outputs>_des,relative_error
//                      (closed_loop_io.hpp, the schema of `ngrc control`)
//   noise_sweep:       sigma_d,gain,trials,failures,rmse_mean,rmse_se
//   forecast:          trial,step,time,<output>,<output>_forecast,... (forecast.hpp)
// Numbers round-trip exactly; a non-finite number is an empty cell.
#pragma once

#include <ostream>
#include <string>

#include "ngrc/experiments/experiments.hpp"

namespace ngrc {

/// The `set` column of an attractor CSV.
struct AttractorSets {
  static constexpr const char* attractor = "attractor";
  static constexpr const char* fixed_point = "fixed_point";
  static constexpr const char* region = "trapping_region";
  /// "period<P>" for the orbits of period P.
  [[nodiscard]] static std::string orbit(int period) { return "period" + std::to_string(period); }
};

void write_attractor_csv(std::ostream& os, const AttractorConfig& config,
                         const AttractorResult& result);
void write_prediction_sweep_csv(std::ostream& os, const PredictionSweepResult& result);
/// Throws InputError for a config whose plant or features do not resolve.
void write_control_task_csv(std::ostream& os, const ControlTaskConfig& config,
                            const ControlTaskResult& result);
void write_noise_sweep_csv(std::ostream& os, const NoiseSweepResult& result);
/// Every trial's horizon, trial-major (forecast_columns, write_forecast_rows).
void write_forecast_csv(std::ostream& os, const ForecastConfig& config,
                        const ForecastExperimentResult& result);

}  // namespace ngrc
