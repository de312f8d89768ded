#include "paper/figure_data.hpp"

#include "ngrc/core/closed_loop_io.hpp"
#include "ngrc/core/csv.hpp"

namespace ngrc {

void write_attractor_csv(std::ostream& os, const AttractorConfig& config,
                         const AttractorResult& r) {
  const auto plant = config.plant.make();
  const auto names = plant->state_names();
  // The figure is a phase portrait of the first two components.
  const Eigen::Index d = std::min<Eigen::Index>(2, r.attractor.cols());
  std::vector<std::string> header{"set", "index"};
  header.insert(header.end(), names.begin(), names.begin() + d);
  CsvWriter w(os, header);
  auto point = [&](const char* set, long long index, const auto& row) {
    w.cell(set).cell(index);
    for (Eigen::Index k = 0; k < d; ++k) w.cell(row(k));
    w.end_row();
  };
  for (Eigen::Index i = 0; i < r.attractor.rows(); ++i) {
    point(AttractorSets::attractor, i, r.attractor.row(i));
  }
  for (std::size_t k = 0; k < r.fixed_points.size(); ++k) {
    point(AttractorSets::fixed_point, static_cast<long long>(k) + 1,
          r.fixed_points[k].points.row(0));
  }
  if (!r.period_orbits.empty()) {
    const auto& p = r.period_orbits.front().points;
    const std::string set = AttractorSets::orbit(config.period);
    for (Eigen::Index k = 0; k < p.rows(); ++k) point(set.c_str(), k + 1, p.row(k));
  }
  // The region as a closed polygon: the first vertex again at the end.
  for (std::size_t k = 0; k <= r.region.size() && !r.region.empty(); ++k) {
    const auto& v = r.region[k % r.region.size()];
    w.cell(AttractorSets::region).cell(static_cast<long long>(k)).cell(v.x).cell(v.y);
    w.end_row();
  }
}

void write_prediction_sweep_csv(std::ostream& os, const PredictionSweepResult& r) {
  CsvWriter w(os,
              {"sigma_d", "m_train", "trials", "rmse_mean", "rmse_se", "alpha_mean", "alpha_se"});
  for (const auto& p : r.points) {
    w.cell(p.sigma).cell(p.m_train).cell(p.rmse.trials).cell(p.rmse.mean).cell(p.rmse.std_error);
    w.cell(p.alpha.mean).cell(p.alpha.std_error);
    w.end_row();
  }
}

void write_control_task_csv(std::ostream& os, const ControlTaskConfig& config,
                            const ControlTaskResult& r) {
  const auto plant = config.plant.make();
  const FeatureSpec spec = resolve_features(config.features, *plant);
  CsvWriter w(os, trajectory_columns(*plant, spec, /*with_gain=*/true));
  for (std::size_t j = 0; j < r.runs.size(); ++j) write_trajectory_rows(w, r.runs[j], r.gains[j]);
}

void write_noise_sweep_csv(std::ostream& os, const NoiseSweepResult& r) {
  CsvWriter w(os, {"sigma_d", "gain", "trials", "failures", "rmse_mean", "rmse_se"});
  for (const auto& level : r.levels) {
    for (std::size_t j = 0; j < r.gains.size(); ++j) {
      const Summary& s = level.rmse[j];
      w.cell(level.sigma).cell(r.gains[j]).cell(s.trials).cell(s.failures).cell(s.mean);
      w.cell(s.std_error);
      w.end_row();
    }
  }
}

void write_forecast_csv(std::ostream& os, const ForecastConfig& config,
                        const ForecastExperimentResult& r) {
  const auto names = config.plant.make()->state_names();
  if (r.trials.empty()) return;
  CsvWriter w(os, forecast_columns(names, r.trials.front(), /*with_trial=*/true));
  for (std::size_t t = 0; t < r.trials.size(); ++t) {
    write_forecast_rows(w, r.trials[t], r.dt, static_cast<long long>(t));
  }
}

}  // namespace ngrc
