// Ridge fit benchmarks beside their references, in one run (issue 9 item 3):
//  - BM_FitRidge10 (ngrc_bench.cpp): fit_ridge on the paper's 10 x 7 design,
//    now the fixed-max-size path;
//  - BM_FitRidgeGeneral10: the same fit on the general heap path
//    (fit_ridge_general), bit-identical results;
//  - BM_RefFit10x7 (ngrc_bench.cpp): the compile-time 10 x 7 Householder QR
//    reference kernel (no pivoting).
// (Allocations: tests/core/ridge_test.cpp, SmallFit; the counter lives in
// ngrc_bench.cpp, the one file of this program that may replace operator new.)
#include <benchmark/benchmark.h>

#include "ngrc/ngrc.hpp"

namespace {

ngrc::TrainingData henon_fit_data() {
  const auto plant = ngrc::make_plant("henon");
  ngrc::Rng rng(1);
  const ngrc::TrainingDataOptions data_options;
  return ngrc::generate_training_data(*plant, ngrc::FeatureSpec{}, data_options, rng);
}

template <ngrc::RidgeFit (*Fit)(const Eigen::MatrixXd&, const Eigen::MatrixXd&, double)>
void fit_benchmark(benchmark::State& state, double alpha) {
  const auto data = henon_fit_data();
  for (auto _ : state) {
    auto fit = Fit(data.train.features, data.train.targets, alpha);
    benchmark::DoNotOptimize(fit.weights.data());
  }
}

void BM_FitRidgeGeneral10(benchmark::State& state) {
  fit_benchmark<ngrc::fit_ridge_general>(state, 0.0);
}
BENCHMARK(BM_FitRidgeGeneral10);

void BM_FitRidgeSmall10(benchmark::State& state) {
  fit_benchmark<ngrc::fit_ridge>(state, 0.0);
}
BENCHMARK(BM_FitRidgeSmall10);

// alpha > 0: the stacked 17 x 7 design.
void BM_FitRidgeGeneral10Alpha(benchmark::State& state) {
  fit_benchmark<ngrc::fit_ridge_general>(state, 1e-6);
}
BENCHMARK(BM_FitRidgeGeneral10Alpha);

void BM_FitRidgeSmall10Alpha(benchmark::State& state) {
  fit_benchmark<ngrc::fit_ridge>(state, 1e-6);
}
BENCHMARK(BM_FitRidgeSmall10Alpha);

}  // namespace
