// The prediction sweep: one-step prediction RMSE on M_test points against
// M_train for several noise levels sigma_d, alpha selected per trial on the
// test RMSE (ridge.hpp, select_alpha). Sweeps that draw the same data
// (run_prediction_sweeps) generate each dataset once, factor its training
// design and project its test features once (AlphaSearchFactor) and
// evaluate every reading on them.
#include <fmt/format.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <cmath>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <utility>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/ridge.hpp"
#include "ngrc/core/training_data.hpp"
#include "ngrc/experiments/experiment_config.hpp"
#include "ngrc/experiments/experiments.hpp"

namespace ngrc {
namespace {

struct PredictionTrial {
  double rmse = std::numeric_limits<double>::quiet_NaN();
  double alpha = std::numeric_limits<double>::quiet_NaN();
  int restarts = 0;
};

// The part of a config that fixes the data draw: the config with what acts
// only after the draw (name, reading of the test targets, alpha search,
// report_m_train) reset. process and process_clean_test both put the noise in
// the map; measurement draws a clean map.
nlohmann::json data_key(const PredictionSweepConfig& config) {
  PredictionSweepConfig key = config;
  key.name.clear();
  key.noise =
      config.noise == NoiseReading::measurement ? NoiseReading::measurement : NoiseReading::process;
  key.alpha_search = AlphaSearchOptions{};
  key.report_m_train = 0;
  return config_to_json(ExperimentConfig(std::move(key)));
}

// What the sweeps of one group share: the plant, the resolved features and
// the grid (equal for all of them by data_key).
struct SweepSetup {
  std::unique_ptr<Plant> plant;
  FeatureSpec spec;
  int n_m = 0;
  std::size_t grid = 0;
  int ds = 0;
  explicit SweepSetup(const PredictionSweepConfig& config)
      : plant(config.plant.make()),
        spec(resolve_features(config.features, *plant)),
        n_m(config.m_train_max - config.m_train_min + 1),
        grid(config.sigmas.size() * static_cast<std::size_t>(n_m)),
        ds(plant->state_dim()) {}
};

// One reading of one dataset d (drawn by `generator` at noise level sigma
// with M_train = m_train from the trial seed `seed`): its test targets or
// measured states, then the alpha search. `factor` is the factorisation of
// d.train, made by the first reading that fits d.train itself (all but
// measured noise) and shared by the others, and `projection` the projection
// of d.test.features on it, shared the same way (only the test targets
// differ between those readings); `measured` holds the measured copy of d,
// its storage reused trial after trial.
PredictionTrial evaluate(const PredictionSweepConfig& config, const SweepSetup& setup,
                         TrainingDataGenerator& generator, const TrainingData& d,
                         TrainingData& measured, std::optional<AlphaSearchFactor>& factor,
                         std::optional<AlphaSearchFactor::Projection>& projection, double sigma,
                         int m_train, std::uint64_t seed) {
  const Plant& plant = *setup.plant;
  const FeatureSpec& spec = setup.spec;
  const int ds = setup.ds;
  const AlphaSearchOptions& search = config.alpha_search;
  PredictionTrial trial;
  trial.restarts = d.restarts;
  if (!d.complete) return trial;
  AlphaSearchResult best;
  auto train_factor = [&]() -> const AlphaSearchFactor& {
    if (!factor) factor.emplace(d.train.features, d.train.targets);
    return *factor;
  };
  auto test_projection = [&]() -> const AlphaSearchFactor::Projection& {
    if (!projection) projection.emplace(train_factor().project(d.test.features));
    return *projection;
  };
  if (config.noise == NoiseReading::process_clean_test) {
    // Test targets without the noise of the step they predict:
    // F(X_i, u_i) from the (noisy) measured X_i.
    Eigen::MatrixXd targets = d.test.targets;
    std::vector<double> x(static_cast<std::size_t>(ds));
    std::vector<double> next(x.size());
    std::vector<double> u(static_cast<std::size_t>(plant.control_dim()));
    for (int j = 0; j < d.test.size(); ++j) {
      const auto [seg, i] = d.sample_origin(m_train + j);
      const TrainingSegment& piece = d.segments[static_cast<std::size_t>(seg)];
      for (int k = 0; k < ds; ++k) x[static_cast<std::size_t>(k)] = piece.states(i, k);
      for (std::size_t k = 0; k < u.size(); ++k) {
        u[k] = piece.controls(i, static_cast<Eigen::Index>(k));
      }
      plant.step(x, u, next);
      for (int q = 0; q < spec.output_dim(); ++q) {
        const auto out = static_cast<std::size_t>(spec.outputs[static_cast<std::size_t>(q)]);
        // An increment model's target is the step F(X_i, u_i) - Y_i.
        targets(q, j) = spec.increment ? next[out] - x[out] : next[out];
      }
    }
    best = train_factor().search(test_projection(), targets, search);
  } else if (config.noise == NoiseReading::measurement && sigma > 0.0) {
    // The map runs clean; every measured state carries N(0, sigma^2). The
    // samples are rebuilt from the measured states, the first m_train of
    // them the training set and the rest the test set.
    Rng meas(derive_seed(seed, {1}));
    measured.segments = d.segments;
    for (TrainingSegment& piece : measured.segments) {
      for (Eigen::Index r = 0; r < piece.states.rows(); ++r) {
        for (Eigen::Index k = 0; k < piece.states.cols(); ++k) {
          piece.states(r, k) += meas.normal(sigma);
        }
      }
    }
    generator.rewrite_datasets(measured);
    best = select_alpha(measured.train.features, measured.train.targets, measured.test.features,
                        measured.test.targets, search);
  } else {
    best = train_factor().search(test_projection(), d.test.targets, search);
  }
  if (best.fit.ok()) {
    trial.rmse = best.test_rmse;
    trial.alpha = best.alpha;
  }
  return trial;
}

// The result of one sweep from its trials (trials[g * config.trials + t]).
PredictionSweepResult summarize_sweep(const PredictionSweepConfig& config,
                                      const std::vector<PredictionTrial>& trials) {
  const int n_m = config.m_train_max - config.m_train_min + 1;
  const std::size_t grid = config.sigmas.size() * static_cast<std::size_t>(n_m);
  const auto n = static_cast<std::size_t>(config.trials);
  PredictionSweepResult result;
  std::vector<double> rmse(n);
  std::vector<double> alpha(n);
  long long valid = 0;
  for (std::size_t g = 0; g < grid; ++g) {
    PredictionPoint p;
    p.sigma = config.sigmas[g / static_cast<std::size_t>(n_m)];
    p.m_train = config.m_train_min + static_cast<int>(g % static_cast<std::size_t>(n_m));
    double restarts = 0.0;
    int restarted = 0;
    for (std::size_t t = 0; t < n; ++t) {
      const PredictionTrial& trial = trials[g * n + t];
      rmse[t] = trial.rmse;
      alpha[t] = trial.alpha;
      restarts += trial.restarts;
      restarted += trial.restarts > 0 ? 1 : 0;
    }
    p.rmse = summarize(rmse);
    p.alpha = summarize(alpha);
    p.restarts = restarts / static_cast<double>(n);
    p.restarted = static_cast<double>(restarted) / static_cast<double>(n);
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

}  // namespace

bool same_prediction_data(const PredictionSweepConfig& a, const PredictionSweepConfig& b) {
  return data_key(a) == data_key(b);
}

std::vector<std::vector<std::size_t>> prediction_sweep_groups(
    std::span<const PredictionSweepConfig> configs) {
  std::vector<std::vector<std::size_t>> groups;
  std::vector<nlohmann::json> keys;
  for (std::size_t i = 0; i < configs.size(); ++i) {
    nlohmann::json key = data_key(configs[i]);
    std::size_t g = 0;
    while (g < keys.size() && keys[g] != key) ++g;
    if (g == keys.size()) {
      keys.push_back(std::move(key));
      groups.emplace_back();
    }
    groups[g].push_back(i);
  }
  return groups;
}

std::vector<PredictionSweepResult> run_prediction_sweeps(
    std::span<const PredictionSweepConfig> configs, const MonteCarloOptions& mc_in) {
  for (const auto& config : configs) config.validate();
  std::vector<PredictionSweepResult> results(configs.size());
  for (const auto& members : prediction_sweep_groups(configs)) {
    const PredictionSweepConfig& lead = configs[members.front()];
    const SweepSetup setup(lead);
    const auto n = static_cast<std::size_t>(lead.trials);
    // trials[member][g * n + t]
    std::vector<std::vector<PredictionTrial>> trials(members.size(),
                                                     std::vector<PredictionTrial>(setup.grid * n));
    MonteCarloOptions mc = mc_in;
    mc.seed = lead.seed;
    mc.experiment = lead.seed_stream;
    // Per thread, one generator per grid point (M_train and the noise vary
    // over the grid; the checks, region, feature builder and buffers are made
    // once) and the storage of one dataset, reused trial after trial.
    struct ThreadData {
      std::vector<std::unique_ptr<TrainingDataGenerator>> generators;
      TrainingData data;
      TrainingData measured;
    };
    tbb::enumerable_thread_specific<ThreadData> local;
    const RunOutcome outcome =
        run_trials(setup.grid, n, mc, [&](std::size_t g, std::size_t t, std::uint64_t seed) {
          const double sigma = lead.sigmas[g / static_cast<std::size_t>(setup.n_m)];
          const int m_train =
              lead.m_train_min + static_cast<int>(g % static_cast<std::size_t>(setup.n_m));
          ThreadData& mine = local.local();
          if (mine.generators.empty()) mine.generators.resize(setup.grid);
          std::unique_ptr<TrainingDataGenerator>& generator = mine.generators[g];
          if (!generator) {
            TrainingDataOptions options = lead.training;
            options.train_points = m_train;
            if (lead.noise != NoiseReading::measurement && sigma > 0.0) {
              options.noise_sigma.assign(static_cast<std::size_t>(setup.ds), sigma);
            } else {
              options.noise_sigma.clear();
            }
            generator = std::make_unique<TrainingDataGenerator>(*setup.plant, setup.spec, options);
          }
          Rng rng(derive_seed(seed, {0}));
          generator->generate(rng, mine.data);
          const TrainingData& d = mine.data;
          std::optional<AlphaSearchFactor> factor;
          std::optional<AlphaSearchFactor::Projection> projection;
          for (std::size_t i = 0; i < members.size(); ++i) {
            trials[i][g * n + t] =
                evaluate(configs[members[i]], setup, *generator, d, mine.measured, factor,
                         projection, sigma, m_train, seed);
          }
        });
    for (std::size_t i = 0; i < members.size(); ++i) {
      if (outcome == RunOutcome::cancelled) {
        results[members[i]].status = ExperimentStatus::cancelled;
      } else {
        results[members[i]] = summarize_sweep(configs[members[i]], trials[i]);
      }
    }
  }
  return results;
}

PredictionSweepResult run_prediction_sweep(const PredictionSweepConfig& config,
                                           const MonteCarloOptions& mc) {
  return std::move(run_prediction_sweeps(std::span(&config, 1), mc).front());
}

}  // namespace ngrc
