#include "ngrc/core/closed_loop_io.hpp"

#include <fmt/format.h>
#include <cmath>
#include <nlohmann/json.hpp>

namespace ngrc {

std::vector<std::string> trajectory_columns(const Plant& plant, const FeatureSpec& spec,
                                            bool with_gain) {
  const auto names = plant.state_names();
  std::vector<std::string> header;
  if (with_gain) header.emplace_back("gain");
  header.emplace_back("iteration");
  header.insert(header.end(), names.begin(), names.end());
  // The control columns carry the feature names of u: u, or u1, u2, ...
  const int du = plant.control_dim();
  if (du == 1) {
    header.emplace_back("u");
  } else {
    for (int k = 0; k < du; ++k) header.push_back(fmt::format("u{}", k + 1));
  }
  for (int q : spec.outputs) {
    const auto index = static_cast<std::size_t>(q);
    header.push_back(index < names.size() ? fmt::format("{}_des", names[index])
                                          : fmt::format("X{}_des", q));
  }
  header.emplace_back("relative_error");
  return header;
}

void write_trajectory_rows(CsvWriter& w, const ClosedLoopResult& r, std::optional<double> gain) {
  const Eigen::Index rows = r.states.rows();
  for (Eigen::Index i = 0; i < rows; ++i) {
    if (gain) w.cell(*gain);
    w.cell(static_cast<long long>(i));
    for (Eigen::Index k = 0; k < r.states.cols(); ++k) w.cell(r.states(i, k));
    for (Eigen::Index k = 0; k < r.controls.cols(); ++k) {
      if (i < r.controls.rows()) {
        w.cell(r.controls(i, k));
      } else {
        w.empty();
      }
    }
    for (Eigen::Index q = 0; q < r.desired.cols(); ++q) w.cell(r.desired(i, q));
    w.cell(r.relative_error[static_cast<std::size_t>(i)]);
    w.end_row();
  }
}

namespace {
std::vector<double> last_row(const Eigen::MatrixXd& m) {
  std::vector<double> out;
  if (m.rows() == 0) return out;
  // Element by element: m is column-major, so a row is not contiguous.
  for (Eigen::Index c = 0; c < m.cols(); ++c) out.push_back(m(m.rows() - 1, c));
  return out;
}
}  // namespace

nlohmann::json run_summary_json(const ClosedLoopResult& r, const ControlMetrics& m,
                                const ActuatorLimits& limits) {
  const auto settled = r.settled_at(m);
  const auto rmse = r.rmse(m);
  const nlohmann::json limits_json = limits.active() ? nlohmann::json{{"u_min", limits.lower},
                                                                      {"u_max", limits.upper},
                                                                      {"u_rate", limits.rate}}
                                                     : nlohmann::json(nullptr);
  return {
      {"status", enum_name(r.status)},
      {"diverged_at", r.diverged_at ? nlohmann::json(*r.diverged_at) : nlohmann::json(nullptr)},
      {"steps", r.states.rows() > 0 ? r.states.rows() - 1 : 0},
      {"settled_at", settled ? nlohmann::json(*settled) : nlohmann::json(nullptr)},
      {"rmse", rmse && std::isfinite(*rmse) ? nlohmann::json(*rmse) : nlohmann::json(nullptr)},
      {"final_state", last_row(r.states)},
      {"final_output", last_row(r.outputs)},
      {"saturated_steps", r.saturated_steps},
      {"actuator_limits", limits_json},
  };
}

}  // namespace ngrc
