// Figs. 4-8: the control tasks of Sec. VI B without noise, and the P_U1 ->
// P_U2 task with process noise (Fig. 7) and with modelling error dW (Fig. 8).
#include <fmt/format.h>
#include <cmath>
#include <limits>

#include "ngrc/core/controller.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/experiments/experiments.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/train.hpp"

namespace ngrc {
namespace {

TrainOptions train_options(const TrainingConfig& t, const FeatureSpec& spec, const Plant& plant,
                           std::uint64_t seed) {
  TrainOptions o;
  o.features = spec;
  o.data.train_points = t.points;
  o.data.test_points = 0;
  o.data.sigma_u = t.sigma_u;
  if (t.noise > 0.0)
    o.data.noise_sigma.assign(static_cast<std::size_t>(plant.state_dim()), t.noise);
  o.alpha = t.alpha;
  o.seed = seed;
  return o;
}

Eigen::VectorXd start_state(const std::string& start, const Plant& plant) {
  return parse_state(start, plant, "start");
}

}  // namespace

ControlTaskResult run_control_task(const ControlTaskConfig& config) {
  const auto plant = config.plant.make();
  const FeatureSpec spec = config.features.resolve(*plant);
  const DesiredTrajectory target = parse_target(config.target, *plant, spec);
  const Eigen::VectorXd x0 = start_state(config.start, *plant);
  const std::uint64_t seed =
      trial_seed(config.seed, static_cast<std::uint64_t>(figure_number(config.figure)), 0, 0);
  const TrainResult trained =
      train_model(*plant, train_options(config.training, spec, *plant, derive_seed(seed, {0})));
  ControlTaskResult result;
  result.training = trained.status;
  result.fit = trained.fit;
  if (!trained.ok()) return result;
  const Model& model = *trained.model;
  ClosedLoopOptions options;
  options.steps = config.steps;
  options.seed = derive_seed(seed, {1});
  options.rmse_end = std::max(options.rmse_begin, config.steps);
  for (double k : config.gains) {
    const Eigen::MatrixXd gain =
        k * Eigen::MatrixXd::Identity(spec.output_dim(), spec.output_dim());
    Controller controller(model, gain);
    result.gains.push_back(k);
    result.runs.push_back(run_closed_loop(*plant, model, controller, target,
                                          std::span<const double>(x0.data(), x0.size()), options));
  }
  return result;
}

NoiseSweepResult run_noise_sweep(const NoiseSweepConfig& config, const MonteCarloOptions& mc_in) {
  config.validate();
  const auto plant = config.plant.make();
  const FeatureSpec spec = config.features.resolve(*plant);
  const DesiredTrajectory target = parse_target(config.target, *plant, spec);
  const Eigen::VectorXd x0 = start_state(config.start, *plant);
  const std::vector<double> gains = config.gains();
  const std::size_t n_k = gains.size();
  const std::size_t grid = config.sigmas.size() * n_k;
  const int ds = plant->state_dim();
  const int d_out = spec.output_dim();

  MonteCarloOptions mc = mc_in;
  mc.seed = config.seed;
  mc.experiment = static_cast<std::uint64_t>(figure_number(config.figure));
  auto table = monte_carlo(
      grid, static_cast<std::size_t>(config.trials), mc,
      [&](std::size_t g, std::size_t, std::uint64_t seed) -> double {
        constexpr double kFailed = std::numeric_limits<double>::infinity();
        const double sigma = config.sigmas[g / n_k];
        const double k = gains[g % n_k];
        const TrainResult trained = train_model(
            *plant, train_options(config.training, spec, *plant, derive_seed(seed, {0})));
        if (!trained.ok()) return kFailed;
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
        options.rmse_begin = config.rmse_begin;
        options.rmse_end = config.rmse_end;
        options.seed = derive_seed(seed, {1});
        try {
          Controller controller(*model, k * Eigen::MatrixXd::Identity(d_out, d_out));
          ControlLoop loop(*plant, *model, controller, target,
                           std::span<const double>(x0.data(), x0.size()), options);
          double sum = 0.0;
          auto accumulate = [&](long i) {
            if (i < config.rmse_begin || i > config.rmse_end) return;
            const auto x = loop.state();
            const auto des = target.at(i);
            for (int q = 0; q < d_out; ++q) {
              const double e =
                  x[static_cast<std::size_t>(spec.outputs[static_cast<std::size_t>(q)])] -
                  des[static_cast<std::size_t>(q)];
              sum += e * e;
            }
          };
          accumulate(0);
          for (int i = 0; i < config.rmse_end; ++i) {
            if (!loop.step()) return kFailed;
            accumulate(i + 1);
          }
          const double count = static_cast<double>(config.rmse_end - config.rmse_begin + 1) * d_out;
          return std::sqrt(sum / count);
        } catch (const InputError&) {
          return kFailed;  // a perturbed W_u too small to act through
        }
      });

  NoiseSweepResult result;
  result.outcome = table.outcome;
  result.gains = gains;
  if (table.outcome == RunOutcome::cancelled) return result;
  for (std::size_t s = 0; s < config.sigmas.size(); ++s) {
    SweepLevel level;
    level.sigma = config.sigmas[s];
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < n_k; ++j) {
      const Summary sum = summarize(table.row(s * n_k + j), config.failure_threshold);
      level.rmse.push_back(sum);
      level.failures_total += sum.failures;
      if (std::abs(gains[j]) <= config.failure_k_max + 1e-9) {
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
  return result;
}

}  // namespace ngrc
