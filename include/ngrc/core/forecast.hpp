// Forecasting an uncontrolled plant with an autonomous NG-RC model, as in
// Gauthier, Bollt, Griffith & Barbosa, Nat. Commun. 12, 5564 (2021).
//
// One trajectory X_0, X_1, ..., X_{W+M+N} of the plant with u = 0 (a sampled
// flow or a map; X_0 given or drawn uniformly from the sampling region):
//
//  - warm-up: X_0 ... X_{W-1} are not predicted; the last (k-1)s of them
//    fill the delay line of the first sample;
//  - training: the M samples i = W-1, ..., W+M-2 pair O_X,i (the features of
//    X_i, X_{i-s}, ..., the constant and the monomials; control_dim 0, so
//    O_total = O_X) with the target Y_{i+1}, or with dY_{i+1} = Y_{i+1} - Y_i
//    in the increment form (FeatureSpec::increment, the 2021 NG-RC); W is the
//    ridge fit (ridge.hpp) at alpha. The training targets are the M states
//    X_W ... X_{W+M-1}, at the times [W dt, (W+M) dt);
//  - forecast: from the end of training, j = 0 at state index
//    t0 = W+M-1 (the last training target), the delay line holding the true
//    X_{t0}, X_{t0-s}, ...; then for j = 1 ... N-1
//        Yhat_j = W O_X(Yhat_{j-1}, Yhat_{j-1-s}, ...)   (+ Yhat_{j-1} if increment),
//    the model's own predictions fed back through the delay line (outputs ==
//    observed, so every observed component is predicted). Yhat_0 = Y_{t0}.
//
// NRMSE over the horizon, exactly as the authors' script
// LorenzConstLinQuadraticNVARtimedelayNRMSE-RK23.py computes test_nrmse:
//
//     NRMSE = sqrt( (1 / (N d)) sum_{j=0}^{N-1} sum_{q=1}^{d} (Yhat_{j,q} - Y_{t0+j,q})^2
//                   / var_pooled ),
//
// with d the number of outputs, N = horizon_steps points starting at the
// forecast's start (j = 0, whose error is 0; so N points span (N-1) dt, and
// the 2021 paper's one Lyapunov time, 1.104 at dt = 0.025, is N = 44), and
// var_pooled = np.var of every output value of the whole trajectory
// X_0 ... X_{W+M+N} taken together (one mean over all components and times,
// divided by the count, ddof 0): the authors' np.var(lorenz_soln.y[0:d, :]).
// The training NRMSE is the same formula over the M one-step predictions of
// the training targets.
//
// A forecast that leaves the finite numbers or exceeds divergence_bound is
// the status `diverged`, with the step; its NRMSE is absent (never NaN).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ngrc/core/csv.hpp"
#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/ridge.hpp"

namespace ngrc {

/// Cap of the trajectory a forecast generates: W + M + N + 1 states.
inline constexpr long long kMaxForecastSteps = 10'000'000;

struct ForecastOptions {
  /// control_dim must be 0 and outputs the same components as observed (in
  /// any order); state_dim comes from the plant.
  FeatureSpec features;
  int warmup_steps = 200;  ///< W: states before the first training target
  int train_points = 400;  ///< M: training samples
  int horizon_steps = 44;  ///< N: points of the horizon, its start included (>= 2)
  double alpha = 0.0;      ///< ridge parameter
  /// X_0; empty: drawn uniformly from the plant's sampling region with `seed`.
  std::vector<double> initial_state;
  std::uint64_t seed = 1;
  /// |Yhat| beyond this in some component (or non-finite) is `diverged`.
  double divergence_bound = 1e6;
  /// Throws InputError naming the field and the value: W, M, N out of range,
  /// a spec that is not autonomous (control_dim != 0, outputs != observed),
  /// too few points for the features (M < the number of features when
  /// alpha = 0), a warm-up shorter than the delay line ((k-1)s + 1 states),
  /// an initial state of the wrong size or not finite.
  void validate(const Plant& plant) const;
};

enum class ForecastStatus {
  ok,              ///< the forecast stayed finite over the horizon
  diverged,        ///< the forecast left the finite numbers or divergence_bound
  data_diverged,   ///< the plant's own trajectory left the finite numbers
  rank_deficient,  ///< alpha = 0 and the training design is rank deficient
};
template <>
struct EnumNames<ForecastStatus> {
  static constexpr std::array<std::pair<ForecastStatus, std::string_view>, 4> list{
      {{ForecastStatus::ok, "ok"},
       {ForecastStatus::diverged, "diverged"},
       {ForecastStatus::data_diverged, "data_diverged"},
       {ForecastStatus::rank_deficient, "rank_deficient"}}};
};

struct ForecastResult {
  ForecastStatus status = ForecastStatus::ok;
  std::string message;         ///< why it is not ok (empty if ok)
  std::optional<Model> model;  ///< present unless the fit failed
  RidgeFit fit;
  std::vector<int> outputs;  ///< the state components of the columns below
  int start_index = 0;       ///< t0 = W + M - 1: the state index of j = 0
  Eigen::MatrixXd truth;     ///< N x d: Y_{t0+j}
  /// rows x d, rows = N (ok) or the steps computed before the divergence
  /// (diverged; row diverged_at and later are absent). Finite throughout.
  Eigen::MatrixXd forecast;
  std::optional<int> diverged_at;  ///< the first j whose prediction diverged
  double variance = 0.0;           ///< var_pooled
  std::optional<double> nrmse;     ///< over the horizon; absent unless ok
  std::optional<double> train_nrmse;
  [[nodiscard]] bool ok() const { return status == ForecastStatus::ok; }
};

/// np.var of all entries of `values` together (ddof 0).
[[nodiscard]] double pooled_variance(const Eigen::MatrixXd& values);

/// sqrt(mean((predicted - truth)^2) / variance) over all entries (the
/// formula above). Throws InputError for shapes that differ, no entries or a
/// variance that is not > 0.
[[nodiscard]] double forecast_nrmse(const Eigen::MatrixXd& predicted, const Eigen::MatrixXd& truth,
                                    double variance);

/// The time between two samples of `plant`: its parameter `dt` if it has one
/// (a sampled flow), else 1 (a map: time counts iterations).
[[nodiscard]] double sample_interval(const Plant& plant);

/// Steps of `time` at interval dt: round(time / dt), as the authors' scripts
/// (1.104 / 0.025 = 44.16 -> 44). Throws InputError naming `what` for a time
/// that is not finite or negative, or a count beyond kMaxForecastSteps.
[[nodiscard]] int time_to_steps(double time, double dt, std::string_view what);

/// Validates, generates, trains and forecasts (see above).
[[nodiscard]] ForecastResult run_forecast(const Plant& plant, const ForecastOptions& options);

/// The columns of a forecast CSV (`ngrc forecast`'s forecast.csv and the
/// forecast experiment's): [trial,] step, time, then per output component
/// <name> (the truth) and <name>_forecast, e.g. step,time,x,x_forecast,y,...
/// `names` are the plant's state names.
[[nodiscard]] std::vector<std::string> forecast_columns(const std::vector<std::string>& names,
                                                        const ForecastResult& result,
                                                        bool with_trial);

/// One row per point j = 0 ... N-1 of the horizon: step j, time j dt (since
/// the end of training), the truth and the forecast; the forecast cells of
/// the points after a divergence are empty. With `trial`, a first cell.
void write_forecast_rows(CsvWriter& csv, const ForecastResult& result, double dt,
                         std::optional<long long> trial);

}  // namespace ngrc
