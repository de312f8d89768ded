// The control kinds: a control task (one model, several gains, no noise) and
// the noise sweep (a new model per trial, process noise sigma_d and an
// optional modelling error dW, over a K grid).
#include <fmt/format.h>
#include <cmath>
#include <limits>

#include "ngrc/core/controller.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/experiments/experiments.hpp"
#include "ngrc/experiments/target_syntax.hpp"

namespace ngrc {

ControlTaskResult run_control_task(const ControlTaskConfig& config) {
  config.validate();
  const auto plant = config.plant.make();
  const FeatureSpec spec = resolve_features(config.features, *plant);
  const DesiredTrajectory target = parse_target(config.target, *plant, spec, key_only("target"));
  const Eigen::VectorXd x0 = parse_state(config.start, *plant, key_only("start"));
  const std::uint64_t seed = trial_seed(config.seed, config.seed_stream, 0, 0);
  const TrainResult trained =
      train_model(*plant, config.training.options(spec, derive_seed(seed, {0})));
  ControlTaskResult result;
  result.training = trained.status;
  result.fit = trained.fit;
  if (!trained.ok()) {
    result.status = ExperimentStatus::failed;
    std::string why = trained.brief_report();
    constexpr std::string_view kPrefix = "training failed: ";
    if (why.rfind(kPrefix, 0) == 0) why.erase(0, kPrefix.size());
    result.message = fmt::format("control task '{}': the model could not be trained: {} ({})",
                                 config.name, enum_name(trained.status), why);
    return result;
  }
  const Model& model = *trained.model;
  ClosedLoopOptions options;
  options.steps = config.steps;
  options.divergence_bound = config.divergence_bound;
  options.seed = derive_seed(seed, {1});
  for (double k : config.gains) {
    const Eigen::MatrixXd gain =
        k * Eigen::MatrixXd::Identity(spec.output_dim(), spec.output_dim());
    const Controller controller(model, gain);
    result.gains.push_back(k);
    result.runs.push_back(run_closed_loop(*plant, model, controller, target,
                                          std::span<const double>(x0.data(), x0.size()), options));
  }
  return result;
}

namespace {

// One trial of the sweep: its RMSE (ControlMetrics), or why it has none.
struct SweepTrial {
  double rmse = std::numeric_limits<double>::infinity();
  TrainStatus training = TrainStatus::ok;
};

}  // namespace

NoiseSweepResult run_noise_sweep(const NoiseSweepConfig& config, const MonteCarloOptions& mc_in) {
  config.validate();
  const auto plant = config.plant.make();
  const FeatureSpec spec = resolve_features(config.features, *plant);
  const DesiredTrajectory target = parse_target(config.target, *plant, spec, key_only("target"));
  const Eigen::VectorXd x0 = parse_state(config.start, *plant, key_only("start"));
  const std::vector<double> gains = config.gains();
  const std::size_t n_k = gains.size();
  const std::size_t grid = config.sigmas.size() * n_k;
  const int ds = plant->state_dim();
  const int d_out = spec.output_dim();
  const ControlMetrics& metrics = config.metrics;

  MonteCarloOptions mc = mc_in;
  mc.seed = config.seed;
  mc.experiment = config.seed_stream;
  auto table = monte_carlo(
      grid, static_cast<std::size_t>(config.trials), mc,
      [&](std::size_t g, std::size_t, std::uint64_t seed) {
        SweepTrial trial;
        const double sigma = config.sigmas[g / n_k];
        const double k = gains[g % n_k];
        const TrainResult trained =
            train_model(*plant, config.training.options(spec, derive_seed(seed, {0})));
        trial.training = trained.status;
        if (!trained.ok()) return trial;
        std::optional<Model> perturbed;
        const Model* model = &*trained.model;
        if (config.model_error > 0.0 && sigma > 0.0) {
          Rng rng(derive_seed(seed, {2}));
          perturbed.emplace(
              model->perturbed(config.model_error * sigma, rng, config.perturb_control_weights));
          model = &*perturbed;
        }
        ClosedLoopOptions options;
        options.steps = config.steps;
        options.process_noise.assign(static_cast<std::size_t>(ds), sigma);
        options.divergence_bound = config.divergence_bound;
        options.seed = derive_seed(seed, {1});
        try {
          const Controller controller(*model, k * Eigen::MatrixXd::Identity(d_out, d_out));
          const ClosedLoopResult run =
              run_closed_loop(*plant, *model, controller, target,
                              std::span<const double>(x0.data(), x0.size()), options);
          // A run that diverged inside the window has no RMSE: a failure.
          if (const auto rmse = run.rmse(metrics)) trial.rmse = *rmse;
        } catch (const InputError&) {
          // A perturbed W_u too small to act through: the run fails.
        }
        return trial;
      });

  NoiseSweepResult result;
  result.gains = gains;
  if (table.outcome == RunOutcome::cancelled) {
    result.status = ExperimentStatus::cancelled;
    return result;
  }
  std::vector<double> rmse(static_cast<std::size_t>(config.trials));
  std::optional<std::string> first_training_failure;
  for (std::size_t s = 0; s < config.sigmas.size(); ++s) {
    SweepLevel level;
    level.sigma = config.sigmas[s];
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < n_k; ++j) {
      const auto row = table.row(s * n_k + j);
      for (std::size_t t = 0; t < row.size(); ++t) {
        rmse[t] = row[t].rmse;
        if (row[t].training != TrainStatus::ok) {
          ++result.training_failures;
          if (!first_training_failure) {
            first_training_failure = fmt::format(
                "first at sigma_d = {}, K = {}, trial {}: {}", format_double(level.sigma),
                format_double(gains[j]), t, enum_name(row[t].training));
          }
        }
      }
      const Summary sum = summarize(rmse, metrics.failure_threshold);
      level.rmse.push_back(sum);
      level.failures_total += sum.failures;
      // The grid's gains are rounded to 12 decimals; the tolerance keeps a
      // gain such as 0.9000000000001 inside a band of 0.9.
      if (std::abs(gains[j]) <= metrics.failure_band + 1e-9) {
        level.runs_in_band += sum.trials;
        level.failures_in_band += sum.failures;
      }
      if (std::isfinite(sum.mean) && sum.mean < best) {
        best = sum.mean;
        level.best_gain = static_cast<int>(j);
      }
    }
    result.levels.push_back(std::move(level));
  }
  if (result.training_failures > 0) {
    result.status = ExperimentStatus::failed;
    result.message =
        fmt::format("noise sweep '{}': the model could not be trained in {} of {} trials ({})",
                    config.name, result.training_failures,
                    grid * static_cast<std::size_t>(config.trials), *first_training_failure);
  }
  return result;
}

}  // namespace ngrc
