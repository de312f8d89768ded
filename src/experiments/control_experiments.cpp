// The control kinds: a control task (one model, several gains, no noise) and
// the noise sweep (a new model per trial, process noise sigma_d and an
// optional modelling error dW, over a K grid).
#include <fmt/format.h>
#include <cmath>
#include <limits>

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/info.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>
#include <algorithm>
#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <vector>

#include "control_setup.hpp"
#include "ngrc/core/batch_closed_loop.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/experiments/experiments.hpp"

namespace ngrc {

ControlTaskResult run_control_task(const ControlTaskConfig& config) {
  const ControlSetup setup = validated_setup(config);
  const auto& plant = setup.plant;
  const FeatureSpec& spec = setup.spec;
  const DesiredTrajectory& target = setup.target;
  const Eigen::VectorXd& x0 = setup.start;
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

// Runs the filled slots of `batch` (slot = index of the trial in `trials`),
// `block` at a time, the blocks in parallel (lanes are independent, so the
// result depends on neither). Progress continues from `cells` (the
// trainings) to 2 x cells; a trial without a run counts as run.
RunOutcome run_batch(const BatchClosedLoop& batch, std::size_t block, const MonteCarloOptions& mc,
                     std::size_t cells, std::vector<SweepTrial>& trials) {
  std::vector<std::size_t> lanes;
  lanes.reserve(cells);
  for (std::size_t s = 0; s < cells; ++s) {
    if (batch.filled(s)) lanes.push_back(s);
  }
  std::vector<BatchRunSummary> summaries(lanes.size());
  const std::size_t blocks = (lanes.size() + block - 1) / block;
  std::size_t done = cells + (cells - lanes.size());  // under progress_mutex
  std::atomic<std::size_t> skipped{0};
  std::mutex progress_mutex;
  const std::size_t total = 2 * cells;
  auto run_one = [&](std::size_t b) {
    if (mc.cancel != nullptr && mc.cancel->load(std::memory_order_relaxed)) {
      skipped.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    const std::size_t first = b * block;
    const std::size_t nb = std::min(block, lanes.size() - first);
    batch.run_lanes(std::span<const std::size_t>(lanes).subspan(first, nb),
                    std::span(summaries).subspan(first, nb));
    // Counted under the lock, so that the reports rise.
    const std::lock_guard lock(progress_mutex);
    done += nb;
    if (mc.progress) mc.progress(done, total);
  };
  const int threads = mc.threads > 0 ? mc.threads : std::max(1, tbb::info::default_concurrency());
  if (threads == 1 || blocks <= 1) {
    for (std::size_t b = 0; b < blocks; ++b) run_one(b);
  } else {
    tbb::task_arena arena(threads);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1),
                        [&](const tbb::blocked_range<std::size_t>& range) {
                          for (std::size_t b = range.begin(); b != range.end(); ++b) run_one(b);
                        });
    });
  }
  if (skipped.load() > 0) return RunOutcome::cancelled;
  if (lanes.size() == 0 && mc.progress) mc.progress(total, total);
  // A run that diverged inside the window has no RMSE: a failure.
  for (std::size_t l = 0; l < lanes.size(); ++l) {
    if (summaries[l].rmse) trials[lanes[l]].rmse = *summaries[l].rmse;
  }
  return RunOutcome::completed;
}

}  // namespace

NoiseSweepResult run_noise_sweep(const NoiseSweepConfig& config, const MonteCarloOptions& mc_in,
                                 const NoiseSweepEngine& engine) {
  const ControlSetup setup = validated_setup(config);
  mc_in.validate();
  if (engine.block == 0) throw InputError("noise sweep: the batch block must be >= 1");
  const auto& plant = setup.plant;
  const FeatureSpec& spec = setup.spec;
  const DesiredTrajectory& target = setup.target;
  const Eigen::VectorXd& x0 = setup.start;
  const std::span<const double> start(x0.data(), static_cast<std::size_t>(x0.size()));
  const std::vector<double> gains = config.gains();
  const std::size_t n_k = gains.size();
  const std::size_t grid = config.sigmas.size() * n_k;
  const auto trials = static_cast<std::size_t>(config.trials);
  const std::size_t cells = grid * trials;
  const int ds = plant->state_dim();
  const int d_out = spec.output_dim();
  const ControlMetrics& metrics = config.metrics;
  // sigma_d on every state component, per noise level.
  std::vector<std::vector<double>> noise;
  for (double sigma : config.sigmas) noise.emplace_back(static_cast<std::size_t>(ds), sigma);
  ClosedLoopOptions loop;
  loop.steps = config.steps;
  loop.divergence_bound = config.divergence_bound;

  // The batch runs every trial's loop after all are trained. It refuses what
  // it cannot do (actuator limits, a warm-up history: the sweep asks for
  // neither) and options run_closed_loop would refuse; then each trial runs
  // run_closed_loop, which fails the same way it always did.
  std::optional<BatchClosedLoop> batch;
  int target_id = 0;
  if (engine.batched) {
    try {
      batch.emplace(*plant, spec, loop, metrics);
      target_id = batch->add_target(target);
      batch->resize(cells);
    } catch (const InputError&) {
      batch.reset();
    }
  }

  MonteCarloOptions mc = mc_in;
  mc.seed = config.seed;
  mc.experiment = config.seed_stream;
  // Progress over 2 x cells: the trainings (with the per-cell loop, the runs
  // too), then the batch's runs.
  if (mc_in.progress) {
    const bool both = !batch.has_value();
    mc.progress = [&mc_in, both](std::size_t done, std::size_t total) {
      mc_in.progress(both ? 2 * done : done, 2 * total);
    };
  }
  // Per thread, made once and reset trial by trial in their own storage: the
  // Trainer (spec checks, feature builder, names, buffers and its model), the
  // perturbed model, K and the controller.
  const TrainOptions train_options = config.training.options(spec, 0);
  struct TrialWorkspace {
    TrialWorkspace(const Plant& p, const TrainOptions& o) : trainer(p, o) {}
    Trainer trainer;
    std::optional<Model> perturbed;
    Eigen::MatrixXd gain;
    std::optional<Controller> controller;
  };
  tbb::enumerable_thread_specific<std::unique_ptr<TrialWorkspace>> workspaces;
  auto table = monte_carlo(grid, trials, mc, [&](std::size_t g, std::size_t t, std::uint64_t seed) {
    SweepTrial trial;
    const std::size_t level = g / n_k;
    const double sigma = config.sigmas[level];
    const double k = gains[g % n_k];
    std::unique_ptr<TrialWorkspace>& ws = workspaces.local();
    if (!ws) ws = std::make_unique<TrialWorkspace>(*plant, train_options);
    const TrainResult& trained = ws->trainer.train(derive_seed(seed, {0}));
    trial.training = trained.status;
    if (!trained.ok()) return trial;
    // The trained model stays the Trainer's (valid until its next train()).
    const Model* model = &*trained.model;
    if (config.model_error > 0.0 && sigma > 0.0) {
      Rng rng(derive_seed(seed, {2}));
      if (ws->perturbed) {
        *ws->perturbed = *model;
      } else {
        ws->perturbed.emplace(*model);
      }
      ws->perturbed->perturb(config.model_error * sigma, rng, config.perturb_control_weights);
      model = &*ws->perturbed;
    }
    ws->gain = k * Eigen::MatrixXd::Identity(d_out, d_out);
    try {
      if (ws->controller) {
        ws->controller->reset(*model, ws->gain);
      } else {
        ws->controller.emplace(*model, ws->gain);
      }
      const Controller& controller = *ws->controller;
      if (batch) {
        batch->set(g * trials + t, controller, target_id, start, noise[level],
                   derive_seed(seed, {1}));
        return trial;
      }
      ClosedLoopOptions options = loop;
      options.process_noise = noise[level];
      options.seed = derive_seed(seed, {1});
      const ClosedLoopResult run =
          run_closed_loop(*plant, controller.model(), controller, target, start, options);
      // A run that diverged inside the window has no RMSE: a failure.
      if (const auto rmse = run.rmse(metrics)) trial.rmse = *rmse;
    } catch (const InputError&) {
      // A perturbed W_u too small to act through: the run fails.
    }
    return trial;
  });
  if (batch && table.outcome == RunOutcome::completed) {
    table.outcome = run_batch(*batch, engine.block, mc_in, cells, table.results);
  }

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
