// Autonomous NG-RC forecasts of an uncontrolled plant (forecast.hpp).
#include "ngrc/core/forecast.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <limits>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/random.hpp"

namespace ngrc {
namespace {

[[noreturn]] void fail(std::string_view field, const std::string& why) {
  throw InputError(fmt::format("forecast: {} {}", field, why));
}

bool finite_and_bounded(std::span<const double> v, double bound) {
  return std::all_of(v.begin(), v.end(),
                     [bound](double x) { return std::isfinite(x) && std::abs(x) <= bound; });
}

}  // namespace

void ForecastOptions::validate(const Plant& plant) const {
  if (features.control_dim != 0) {
    fail("features.control_dim",
         fmt::format("must be 0 (an autonomous model: no u in O_total), got {}",
                     features.control_dim));
  }
  if (features.state_dim != plant.state_dim()) {
    fail("features.state_dim", fmt::format("must be the plant's state dimension {}, got {}",
                                           plant.state_dim(), features.state_dim));
  }
  features.validate();
  std::vector<int> observed = features.observed, outputs = features.outputs;
  std::sort(observed.begin(), observed.end());
  std::sort(outputs.begin(), outputs.end());
  if (observed != outputs) {
    fail("features.outputs",
         fmt::format("must be the observed components [{}] so that the model can run on its own "
                     "predictions, got [{}]",
                     fmt::join(features.observed, ","), fmt::join(features.outputs, ",")));
  }
  if (warmup_steps < features.history_length()) {
    fail("warmup",
         fmt::format("must hold the delay line of the first sample, (k-1)s + 1 = {} states, got {}",
                     features.history_length(), warmup_steps));
  }
  if (train_points < 1) fail("train_points", fmt::format("must be >= 1, got {}", train_points));
  const int n_features = features.total_dim();
  if (alpha == 0.0 && train_points < n_features) {
    fail("train_points",
         fmt::format("({}) is fewer than the {} features: with alpha = 0 the fit needs at least "
                     "as many points as features",
                     train_points, n_features));
  }
  if (horizon_steps < 2) {
    fail("horizon",
         fmt::format("must span at least 2 points (the start and one forecast step), got {}",
                     horizon_steps));
  }
  const long long total = static_cast<long long>(warmup_steps) + train_points + horizon_steps + 1;
  if (total > kMaxForecastSteps) {
    fail("warmup + train_points + horizon",
         fmt::format("= {} states, more than the cap of {}", total, kMaxForecastSteps));
  }
  if (!std::isfinite(alpha) || alpha < 0.0) {
    fail("alpha", fmt::format("must be finite and >= 0, got {}", format_double(alpha)));
  }
  if (!std::isfinite(divergence_bound) || !(divergence_bound > 0.0)) {
    fail("divergence_bound",
         fmt::format("must be finite and > 0, got {}", format_double(divergence_bound)));
  }
  if (!initial_state.empty()) {
    if (static_cast<int>(initial_state.size()) != plant.state_dim()) {
      fail("initial_state", fmt::format("has {} values, plant '{}' has {} state components",
                                        initial_state.size(), plant.name(), plant.state_dim()));
    }
    for (double v : initial_state) {
      if (!std::isfinite(v)) fail("initial_state", "must be finite");
    }
  }
}

double pooled_variance(const Eigen::MatrixXd& values) {
  if (values.size() == 0) return 0.0;
  const double mean = values.mean();
  return (values.array() - mean).square().mean();
}

double forecast_nrmse(const Eigen::MatrixXd& predicted, const Eigen::MatrixXd& truth,
                      double variance) {
  if (predicted.rows() != truth.rows() || predicted.cols() != truth.cols()) {
    throw InputError(fmt::format("nrmse: predicted is {} x {}, truth {} x {}", predicted.rows(),
                                 predicted.cols(), truth.rows(), truth.cols()));
  }
  if (predicted.size() == 0) throw InputError("nrmse: no values");
  if (!std::isfinite(variance) || !(variance > 0.0)) {
    throw InputError(
        fmt::format("nrmse: the variance must be finite and > 0, got {}", format_double(variance)));
  }
  return std::sqrt((predicted - truth).array().square().mean() / variance);
}

double sample_interval(const Plant& plant) {
  for (const auto& p : plant.parameters()) {
    if (p.name == "dt") return p.value;
  }
  return 1.0;
}

int time_to_steps(double time, double dt, std::string_view what) {
  if (!std::isfinite(time) || time < 0.0) {
    throw InputError(fmt::format("{}: must be finite and >= 0, got {}", what, format_double(time)));
  }
  const double steps = std::round(time / dt);
  if (!(steps <= static_cast<double>(kMaxForecastSteps))) {
    throw InputError(fmt::format("{}: {} / dt = {} steps, more than the cap of {}", what,
                                 format_double(time), format_double(steps), kMaxForecastSteps));
  }
  return static_cast<int>(steps);
}

ForecastResult run_forecast(const Plant& plant, const ForecastOptions& options) {
  options.validate(plant);
  const FeatureSpec& spec = options.features;
  const int ds = plant.state_dim();
  const int d = spec.output_dim();
  const int W = options.warmup_steps, M = options.train_points, N = options.horizon_steps;
  const int last = W + M + N;  // the trajectory is X_0 ... X_last (the authors' maxtime_pts)

  ForecastResult result;
  result.outputs = spec.outputs;
  result.start_index = W + M - 1;

  // --- The trajectory, u = 0 throughout.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> states(last + 1, ds);
  if (options.initial_state.empty()) {
    Rng rng(options.seed);
    std::vector<double> x0(static_cast<std::size_t>(ds));
    plant.sampling_region().sample(rng, x0);
    for (int c = 0; c < ds; ++c) states(0, c) = x0[static_cast<std::size_t>(c)];
  } else {
    for (int c = 0; c < ds; ++c) states(0, c) = options.initial_state[static_cast<std::size_t>(c)];
  }
  const std::vector<double> u(static_cast<std::size_t>(plant.control_dim()), 0.0);
  for (int i = 0; i < last; ++i) {
    const std::span<const double> x(states.row(i).data(), static_cast<std::size_t>(ds));
    const std::span<double> next(states.row(i + 1).data(), static_cast<std::size_t>(ds));
    plant.step(x, u, next);
    if (!std::all_of(next.begin(), next.end(), [](double v) { return std::isfinite(v); })) {
      result.status = ForecastStatus::data_diverged;
      result.message =
          fmt::format("the trajectory of {} left the finite numbers at step {} (from X_0 = ({}))",
                      plant.name(), i + 1, fmt::join(states.row(0), ", "));
      return result;
    }
  }
  Eigen::MatrixXd outputs(last + 1, d);
  for (int q = 0; q < d; ++q)
    outputs.col(q) = states.col(spec.outputs[static_cast<std::size_t>(q)]);
  result.variance = pooled_variance(outputs);

  // --- Training: samples i = W-1 ... W+M-2, targets Y_{i+1} (or dY).
  const FeatureBuilder builder(spec);
  ObservationHistory history(spec);
  const int n = spec.state_feature_dim();
  const int L = spec.history_length();
  Eigen::MatrixXd features(n, M), targets(d, M);
  std::vector<double> lin(static_cast<std::size_t>(spec.linear_dim()));
  auto row = [&](int i) {
    return std::span<const double>(states.row(i).data(), static_cast<std::size_t>(ds));
  };
  history.fill(row(W - L));
  for (int i = W - L; i <= W + M - 2; ++i) {
    if (i > W - L) history.push(row(i));
    if (i < W - 1) continue;
    const int col = i - (W - 1);
    history.linear(lin);
    builder.state_features(
        lin, std::span<double>(features.col(col).data(), static_cast<std::size_t>(n)));
    for (int q = 0; q < d; ++q) {
      targets(q, col) = outputs(i + 1, q) - (spec.increment ? outputs(i, q) : 0.0);
    }
  }
  result.fit = fit_ridge(features, targets, options.alpha);
  if (!result.fit.ok()) {
    result.status = ForecastStatus::rank_deficient;
    result.message = fmt::format("training: {}", result.fit.brief_report());
    return result;
  }
  TrainingInfo info;
  info.seed = options.seed;
  info.train_points = M;
  info.sigma_u = 0.0;
  info.alpha = options.alpha;
  info.rank = result.fit.rank;
  info.condition_number = result.fit.condition_number;
  info.train_rmse = result.fit.train_rmse;
  result.model.emplace(spec, result.fit.weights, spec.feature_names(), info);
  const Model& model = *result.model;
  {
    // One-step predictions of the training targets, as the authors'
    // train_nrmse (increment form: Y_i + dY_hat).
    Eigen::MatrixXd predicted = result.fit.weights * features, truth(d, M);
    for (int col = 0; col < M; ++col) {
      for (int q = 0; q < d; ++q) {
        const double base = spec.increment ? outputs(W - 1 + col, q) : 0.0;
        predicted(q, col) += base;
        truth(q, col) = outputs(W + col, q);
      }
    }
    if (result.variance > 0.0)
      result.train_nrmse = forecast_nrmse(predicted, truth, result.variance);
  }

  // --- The forecast from t0 = W+M-1, the delay line holding the true states.
  const int t0 = result.start_index;
  result.truth = outputs.middleRows(t0, N);
  Eigen::MatrixXd forecast(N, d);
  forecast.row(0) = result.truth.row(0);
  history.fill(row(t0 - L + 1));
  for (int i = t0 - L + 2; i <= t0; ++i) history.push(row(i));
  std::vector<double> current(row(t0).begin(), row(t0).end());  // unobserved entries unused
  std::vector<double> o_x(static_cast<std::size_t>(n)), y(static_cast<std::size_t>(d)),
      next(static_cast<std::size_t>(d));
  int computed = N;
  for (int j = 1; j < N; ++j) {
    for (int q = 0; q < d; ++q) y[static_cast<std::size_t>(q)] = forecast(j - 1, q);
    history.linear(lin);
    builder.state_features(lin, o_x);
    model.predict_next(o_x, {}, y, next);
    if (!finite_and_bounded(next, options.divergence_bound)) {
      computed = j;
      result.diverged_at = j;
      break;
    }
    for (int q = 0; q < d; ++q) {
      forecast(j, q) = next[static_cast<std::size_t>(q)];
      current[static_cast<std::size_t>(spec.outputs[static_cast<std::size_t>(q)])] =
          next[static_cast<std::size_t>(q)];
    }
    history.push(current);
  }
  result.forecast = forecast.topRows(computed);
  if (result.diverged_at) {
    result.status = ForecastStatus::diverged;
    result.message =
        fmt::format("the forecast diverged at step {} of {} (a component non-finite or beyond {})",
                    *result.diverged_at, N - 1, format_double(options.divergence_bound));
    return result;
  }
  if (!(result.variance > 0.0)) {
    // A constant trajectory has nothing to normalise by: no NRMSE, not NaN.
    result.message = "the trajectory is constant (variance 0): no NRMSE";
    return result;
  }
  result.nrmse = forecast_nrmse(result.forecast, result.truth, result.variance);
  return result;
}

std::vector<std::string> forecast_columns(const std::vector<std::string>& names,
                                          const ForecastResult& result, bool with_trial) {
  std::vector<std::string> columns;
  if (with_trial) columns.emplace_back("trial");
  columns.emplace_back("step");
  columns.emplace_back("time");
  for (int q : result.outputs) {
    const std::string name = q < static_cast<int>(names.size()) ? names[static_cast<std::size_t>(q)]
                                                                : "X" + std::to_string(q);
    columns.push_back(name);
    columns.push_back(name + "_forecast");
  }
  return columns;
}

void write_forecast_rows(CsvWriter& csv, const ForecastResult& result, double dt,
                         std::optional<long long> trial) {
  const Eigen::Index d = result.truth.cols();
  for (Eigen::Index j = 0; j < result.truth.rows(); ++j) {
    if (trial) csv.cell(*trial);
    csv.cell(static_cast<long long>(j)).cell(static_cast<double>(j) * dt);
    for (Eigen::Index q = 0; q < d; ++q) {
      csv.cell(result.truth(j, q));
      if (j < result.forecast.rows()) {
        csv.cell(result.forecast(j, q));
      } else {
        csv.cell(std::numeric_limits<double>::quiet_NaN());  // written as an empty cell
      }
    }
    csv.end_row();
  }
}

}  // namespace ngrc
