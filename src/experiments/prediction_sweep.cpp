// The prediction sweep: one-step prediction RMSE on M_test points against
// M_train for several noise levels sigma_d, alpha selected per trial on the
// test RMSE (ridge.hpp, select_alpha).
#include <fmt/format.h>
#include <cmath>
#include <limits>

#include "ngrc/core/error.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/training_data.hpp"
#include "ngrc/experiments/experiments.hpp"

namespace ngrc {
namespace {

struct PredictionTrial {
  double rmse = std::numeric_limits<double>::quiet_NaN();
  double alpha = std::numeric_limits<double>::quiet_NaN();
  int restarts = 0;
};

// One dataset (training_data.hpp) with the sweep's data options at one grid
// point.
TrainingData generate(const Plant& plant, const FeatureSpec& spec,
                      const PredictionSweepConfig& config, int m_train,
                      const std::vector<double>& noise, Rng& rng) {
  TrainingDataOptions options = config.training;
  options.train_points = m_train;
  options.noise_sigma = noise;
  return generate_training_data(plant, spec, options, rng);
}

}  // namespace

PredictionSweepResult run_prediction_sweep(const PredictionSweepConfig& config,
                                           const MonteCarloOptions& mc_in) {
  config.validate();
  const auto plant = config.plant.make();
  const FeatureSpec spec = resolve_features(config.features, *plant);
  const AlphaSearchOptions& search = config.alpha_search;
  const int m_test = config.training.test_points;
  const int n_m = config.m_train_max - config.m_train_min + 1;
  const std::size_t grid = config.sigmas.size() * static_cast<std::size_t>(n_m);
  const int ds = plant->state_dim();

  MonteCarloOptions mc = mc_in;
  mc.seed = config.seed;
  mc.experiment = config.seed_stream;
  auto table = monte_carlo(
      grid, static_cast<std::size_t>(config.trials), mc,
      [&](std::size_t g, std::size_t, std::uint64_t seed) {
        const double sigma = config.sigmas[g / static_cast<std::size_t>(n_m)];
        const int m_train =
            config.m_train_min + static_cast<int>(g % static_cast<std::size_t>(n_m));
        const std::vector<double> noise =
            config.noise != NoiseReading::measurement && sigma > 0.0
                ? std::vector<double>(static_cast<std::size_t>(ds), sigma)
                : std::vector<double>{};
        Rng rng(derive_seed(seed, {0}));
        TrainingData d = generate(*plant, spec, config, m_train, noise, rng);
        PredictionTrial trial;
        trial.restarts = d.restarts;
        if (!d.complete) return trial;
        Dataset train = std::move(d.train);
        Dataset test = std::move(d.test);
        if (config.noise == NoiseReading::process_clean_test) {
          // Test targets without the noise of the step they predict:
          // F(X_i, u_i) from the (noisy) measured X_i.
          std::vector<double> x(static_cast<std::size_t>(ds));
          std::vector<double> next(x.size());
          std::vector<double> u(static_cast<std::size_t>(plant->control_dim()));
          for (int j = 0; j < test.size(); ++j) {
            const auto [seg, i] = d.sample_origin(m_train + j);
            const TrainingSegment& piece = d.segments[static_cast<std::size_t>(seg)];
            for (int k = 0; k < ds; ++k) x[static_cast<std::size_t>(k)] = piece.states(i, k);
            for (std::size_t k = 0; k < u.size(); ++k) {
              u[k] = piece.controls(i, static_cast<Eigen::Index>(k));
            }
            plant->step(x, u, next);
            for (int q = 0; q < spec.output_dim(); ++q) {
              const auto out = static_cast<std::size_t>(spec.outputs[static_cast<std::size_t>(q)]);
              // An increment model's target is the step F(X_i, u_i) - Y_i.
              test.targets(q, j) = spec.increment ? next[out] - x[out] : next[out];
            }
          }
        } else if (config.noise == NoiseReading::measurement && sigma > 0.0) {
          // The map runs clean; every measured state carries N(0, sigma^2).
          Rng meas(derive_seed(seed, {1}));
          std::vector<TrainingSegment> measured = d.segments;
          for (TrainingSegment& piece : measured) {
            for (Eigen::Index r = 0; r < piece.states.rows(); ++r) {
              for (Eigen::Index k = 0; k < piece.states.cols(); ++k) {
                piece.states(r, k) += meas.normal(sigma);
              }
            }
          }
          const Dataset all = dataset_from_segments(spec, measured);
          train.features = all.features.leftCols(m_train);
          train.targets = all.targets.leftCols(m_train);
          test.features = all.features.rightCols(m_test);
          test.targets = all.targets.rightCols(m_test);
        }
        const AlphaSearchResult best =
            select_alpha(train.features, train.targets, test.features, test.targets, search);
        if (best.fit.ok()) {
          trial.rmse = best.test_rmse;
          trial.alpha = best.alpha;
        }
        return trial;
      });

  PredictionSweepResult result;
  if (table.outcome == RunOutcome::cancelled) {
    result.status = ExperimentStatus::cancelled;
    return result;
  }
  std::vector<double> rmse(static_cast<std::size_t>(config.trials));
  std::vector<double> alpha(rmse.size());
  long long valid = 0;
  for (std::size_t g = 0; g < grid; ++g) {
    PredictionPoint p;
    p.sigma = config.sigmas[g / static_cast<std::size_t>(n_m)];
    p.m_train = config.m_train_min + static_cast<int>(g % static_cast<std::size_t>(n_m));
    const auto row = table.row(g);
    double restarts = 0.0;
    int restarted = 0;
    for (std::size_t t = 0; t < row.size(); ++t) {
      rmse[t] = row[t].rmse;
      alpha[t] = row[t].alpha;
      restarts += row[t].restarts;
      restarted += row[t].restarts > 0 ? 1 : 0;
    }
    p.rmse = summarize(rmse);
    p.alpha = summarize(alpha);
    p.restarts = restarts / static_cast<double>(row.size());
    p.restarted = static_cast<double>(restarted) / static_cast<double>(row.size());
    valid += p.rmse.valid();
    result.points.push_back(p);
  }
  if (valid == 0) {
    result.status = ExperimentStatus::failed;
    result.message = fmt::format(
        "prediction sweep '{}': no trial at any (sigma_d, M_train) gave a test RMSE (every "
        "dataset escaped more than training.max_restarts = {} times, or every fit failed)",
        config.name, config.training.max_restarts);
  }
  return result;
}

}  // namespace ngrc
