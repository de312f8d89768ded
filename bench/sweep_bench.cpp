// The gain x noise sweep of Fig. 7 (issue 9, items 1 and 5) at reduced
// trials: 5 noise levels x 21 gains x `trials` cells, each a model trained on
// 10 points (its own seed), run 150 steps P_U1 -> P_U2 with process noise on
// x and y. This is run_noise_sweep's work without the Monte-Carlo engine and
// the summaries (ngrc_bench links the core only), on one thread:
//
//  - BM_Fig7Sweep/T/0: per cell train_model + run_closed_loop + the RMSE, as
//    run_noise_sweep did before the batch (the reference of the old path);
//  - BM_Fig7Sweep/T/1: one Trainer for all cells, then all runs through one
//    BatchClosedLoop in blocks of 256, as run_noise_sweep does now.
//
// Counters: ns/traj-step is the whole sweep's time (training included) per
// trajectory-step (cells x 150); compare it with BM_RefStepBatched/noise/10500
// (ngrc_bench.cpp, the fixed-size batched step with two Rng::normal draws), the
// limit of the control half. us/cell is the time per cell, and ms/fig7 the
// time the full sweep (100 trials, 10 500 cells) would take at that rate.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "ngrc/core/batch_closed_loop.hpp"
#include "ngrc/ngrc.hpp"

namespace {

struct SweepSetup {
  std::unique_ptr<ngrc::Plant> plant = ngrc::make_plant("henon");
  ngrc::TrainOptions train;
  ngrc::DesiredTrajectory target = ngrc::DesiredTrajectory::fixed_point(*plant, train.features, 2);
  Eigen::VectorXd x0 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();
  ngrc::ClosedLoopOptions loop;
  ngrc::ControlMetrics metrics;
  std::vector<double> sigmas{1e-5, 1e-4, 1e-3, 1e-2, 1e-1};
  std::vector<double> gains;
  SweepSetup() {
    train.data.on_escape = ngrc::EscapeAction::discard;
    for (int j = 0; j <= 20; ++j) gains.push_back(-1.0 + 0.1 * j);
  }
};

void BM_Fig7Sweep(benchmark::State& state) {
  const SweepSetup s;
  const auto trials = static_cast<std::size_t>(state.range(0));
  const bool batched = state.range(1) != 0;
  const std::size_t cells = s.sigmas.size() * s.gains.size() * trials;
  const std::span<const double> x0(s.x0.data(), 2);
  double checksum = 0.0;
  for (auto _ : state) {
    std::vector<double> rmse(cells, std::numeric_limits<double>::infinity());
    if (batched) {
      ngrc::Trainer trainer(*s.plant, s.train);
      ngrc::BatchClosedLoop batch(*s.plant, s.train.features, s.loop, s.metrics);
      const int t = batch.add_target(s.target);
      batch.resize(cells);
      for (std::size_t c = 0; c < cells; ++c) {
        const std::size_t g = c / trials;
        const std::vector<double> noise(2, s.sigmas[g / s.gains.size()]);
        ngrc::TrainResult& r = trainer.train(ngrc::derive_seed(7, {g, c % trials, 0}));
        if (!r.ok()) continue;
        const ngrc::Controller law(std::move(*r.model),
                                   Eigen::MatrixXd::Constant(1, 1, s.gains[g % s.gains.size()]));
        batch.set(c, law, t, x0, noise, ngrc::derive_seed(7, {g, c % trials, 1}));
      }
      const auto out = batch.run(256);
      for (std::size_t c = 0; c < cells; ++c) {
        if (out[c].rmse) rmse[c] = *out[c].rmse;
      }
    } else {
      for (std::size_t c = 0; c < cells; ++c) {
        const std::size_t g = c / trials;
        ngrc::TrainOptions o = s.train;
        o.seed = ngrc::derive_seed(7, {g, c % trials, 0});
        const ngrc::TrainResult r = ngrc::train_model(*s.plant, o);
        if (!r.ok()) continue;
        ngrc::ClosedLoopOptions options = s.loop;
        options.process_noise.assign(2, s.sigmas[g / s.gains.size()]);
        options.seed = ngrc::derive_seed(7, {g, c % trials, 1});
        const ngrc::Controller law(*r.model,
                                   Eigen::MatrixXd::Constant(1, 1, s.gains[g % s.gains.size()]));
        const auto run = ngrc::run_closed_loop(*s.plant, *r.model, law, s.target, x0, options);
        if (const auto v = run.rmse(s.metrics)) rmse[c] = *v;
      }
    }
    for (double v : rmse) checksum += std::isfinite(v) ? v : 0.0;
  }
  benchmark::DoNotOptimize(checksum);
  const double per_sweep = static_cast<double>(state.iterations());
  state.counters["ns/traj-step"] =
      benchmark::Counter(per_sweep * static_cast<double>(cells) * s.loop.steps,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["us/cell"] =
      benchmark::Counter(per_sweep * static_cast<double>(cells) * 1e-6,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["ms/fig7"] =
      benchmark::Counter(per_sweep * static_cast<double>(cells) / 10500.0 * 1e-3,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Fig7Sweep)->Args({10, 0})->Args({10, 1})->Unit(benchmark::kMillisecond);

}  // namespace
