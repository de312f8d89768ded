// What a reproduction computed, its claims (report.json) and its report
// (report.md). Every number and every conclusion in the report is computed
// from the results and the configurations of the run; the prose around them
// only says how they were computed.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "ngrc/experiments/experiments.hpp"
#include "paper/reproduce.hpp"

namespace ngrc {

/// The results of one reproduction, by experiment name.
struct ComputedRun {
  std::vector<std::string> order;                   ///< names in the order they ran
  std::map<std::string, ExperimentConfig> configs;  ///< every experiment's resolved config
  std::map<std::string, std::string> base_of;       ///< reading -> its base experiment
  std::map<std::string, std::string> descriptions;  ///< reading -> what it changes
  std::map<std::string, AttractorResult> attractors;
  std::map<std::string, PredictionSweepResult> predictions;
  std::map<std::string, ControlTaskResult> tasks;
  std::map<std::string, NoiseSweepResult> sweeps;
  std::map<std::string, ForecastExperimentResult> forecasts;
  /// True for an experiment that is not an alternative reading of another.
  [[nodiscard]] bool is_base(const std::string& name) const { return base_of.count(name) == 0; }
  /// `base` and its readings, the readings sorted by name.
  [[nodiscard]] std::vector<std::string> with_readings(const std::string& base) const;
};

/// The claims of the base experiments, in run order: per prediction sweep
/// <name>.rmse.<sigma> and <name>.alpha.<sigma> at report_m_train; per control
/// task <name>.k<K>.relerr1 (the gain of smallest |K|) and
/// <name>.k<K>.first_below_<p>pct (the gain of largest |K|, p = the settling
/// threshold in percent); per noise sweep <name>.min_rmse.<sigma> and
/// <name>.failure_rate.<sigma>; per forecast <name>.nrmse (mean over the
/// trials that did not diverge) and <name>.diverged (their count) of the
/// headline (the alphas chosen on validation, else the first alpha), and with
/// several alphas <name>.alpha_<alpha>.nrmse and .diverged for each; the
/// published value of every .nrmse is the experiment's own reference.nrmse
/// (NaN when 0). Otherwise the paper's value is paper_value(id).
[[nodiscard]] std::vector<Claim> make_claims(const ComputedRun& run);

/// {"claims": [{"id", "paper", "measured", "stderr"}]}, null for non-finite.
[[nodiscard]] nlohmann::json claims_json(const std::vector<Claim>& claims);

/// report.md.
[[nodiscard]] std::string report_markdown(const ComputedRun& run, const std::vector<Claim>& claims,
                                          const ReproduceOptions& options);

/// The first iteration i >= 1 at which e_{i+1} = K e_i (Eq. 10, perfect
/// learning) predicts |K^i e_0| / |Y_des,i| < threshold for the first output
/// of `run`; nullopt if not within the run.
[[nodiscard]] std::optional<int> predicted_settling(const ClosedLoopResult& run, double k,
                                                    double threshold);

}  // namespace ngrc
