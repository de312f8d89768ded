// Large ridge fits (issue 9, item 6): Lorenz-96 with N = 40 states and F = 8
// (Lorenz, Proc. ECMWF Seminar on Predictability, 1996), dx_i/dt = (x_{i+1} -
// x_{i-2}) x_{i-1} - x_i + F, integrated with RK4 at h = 0.01 and sampled
// every dt = 0.05 (5 substeps: Lorenz's "6 hours"), after 2000 steps onto the
// attractor. Features c, the 40 states and their 820 quadratic monomials
// (861), targets the 40 next states: the design O^T is M x 861.
//
// BM_Lorenz96Fit is fit_ridge (blocked for designs this size), and
// BM_Lorenz96FitThreads the same on a taller design on 1 and 2 threads. The
// reference kernels in the same run: the pivoted QR of the whole design as
// the small fit does it (ColPivHouseholderQR of a transposed copy, what
// fit_ridge did for every size before issue 9), and Eigen's blocked
// HouseholderQR of a transposed copy (no rank or condition, the speed limit
// of a one-shot Eigen QR). Read the fit as a ratio to those.
#include <benchmark/benchmark.h>

#include <Eigen/QR>
#include <array>
#include <map>

#include "ngrc/ngrc.hpp"

namespace {

constexpr int kStates = 40;

// Lorenz-96 trajectory: rows X_0 .. X_M (M + 1 x 40), and no inputs.
Eigen::MatrixXd lorenz96_states(Eigen::Index samples) {
  using V = std::array<double, kStates>;
  const auto f = [](const V& x, V& d) {
    for (int i = 0; i < kStates; ++i) {
      d[i] =
          (x[(i + 1) % kStates] - x[(i + kStates - 2) % kStates]) * x[(i + kStates - 1) % kStates] -
          x[i] + 8.0;
    }
  };
  V x;
  x.fill(8.0);
  x[0] += 0.01;
  const auto rk4 = [&] {
    constexpr double h = 0.01;
    V k1, k2, k3, k4, t;
    f(x, k1);
    for (int i = 0; i < kStates; ++i) t[i] = x[i] + 0.5 * h * k1[i];
    f(t, k2);
    for (int i = 0; i < kStates; ++i) t[i] = x[i] + 0.5 * h * k2[i];
    f(t, k3);
    for (int i = 0; i < kStates; ++i) t[i] = x[i] + h * k3[i];
    f(t, k4);
    for (int i = 0; i < kStates; ++i) x[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  };
  for (int s = 0; s < 2000; ++s) rk4();
  Eigen::MatrixXd states(samples + 1, kStates);
  for (Eigen::Index r = 0; r <= samples; ++r) {
    for (int i = 0; i < kStates; ++i) states(r, i) = x[i];
    for (int s = 0; s < 5; ++s) rk4();
  }
  return states;
}

// The design of M samples, built once per size with the project's features.
const ngrc::Dataset& lorenz96_design(Eigen::Index samples) {
  static std::map<Eigen::Index, ngrc::Dataset> cache;
  auto it = cache.find(samples);
  if (it != cache.end()) return it->second;
  ngrc::FeatureSpec spec;
  spec.state_dim = kStates;
  spec.control_dim = 0;
  spec.observed.clear();
  for (int i = 0; i < kStates; ++i) spec.observed.push_back(i);
  spec.outputs = spec.observed;
  const Eigen::MatrixXd states = lorenz96_states(samples);
  const Eigen::MatrixXd controls(samples, 0);
  return cache.emplace(samples, ngrc::dataset_from_trajectory(spec, states, controls))
      .first->second;
}

void set_counters(benchmark::State& state, const ngrc::Dataset& data) {
  const double n = static_cast<double>(data.features.rows());
  const double m = static_cast<double>(data.features.cols());
  // Householder QR of an m x n matrix: 2 n^2 (m - n / 3) flops.
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * n * n * (m - n / 3.0) * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
  state.counters["design_MB"] = benchmark::Counter(n * m * 8.0 / 1e6);
}

void BM_Lorenz96Fit(benchmark::State& state) {
  const auto& data = lorenz96_design(state.range(0));
  for (auto _ : state) {
    const auto fit = ngrc::fit_ridge(data.features, data.targets, 0.0);
    if (!fit.ok()) state.SkipWithError("fit failed");
    benchmark::DoNotOptimize(fit.weights.data());
  }
  set_counters(state, data);
}
BENCHMARK(BM_Lorenz96Fit)->Arg(10'000)->Unit(benchmark::kMillisecond);

// The same fit of designs tall enough for 4 chunks (blocked_fit_chunks:
// M >= 32 n), among them the 10^5 samples, on 1 and on 2 threads
// (set_fit_threads): the same bits, and the wall time of the chunks divided
// between the threads. Real time, since the chunks run on threads of their
// own.
void BM_Lorenz96FitThreads(benchmark::State& state) {
  const auto& data = lorenz96_design(state.range(0));
  ngrc::set_fit_threads(static_cast<int>(state.range(1)));
  for (auto _ : state) {
    const auto fit = ngrc::fit_ridge(data.features, data.targets, 0.0);
    if (!fit.ok()) state.SkipWithError("fit failed");
    benchmark::DoNotOptimize(fit.weights.data());
  }
  ngrc::set_fit_threads(1);
  set_counters(state, data);
}
BENCHMARK(BM_Lorenz96FitThreads)
    ->Args({40'000, 1})
    ->Args({40'000, 2})
    ->Args({100'000, 1})
    ->Args({100'000, 2})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// Reference: the small fit's pivoted QR on the whole design (the pre-issue-9
// fit_ridge at every size): transposed copy, ColPivHouseholderQR, solve.
void BM_Lorenz96FitColPivReference(benchmark::State& state) {
  const auto& data = lorenz96_design(state.range(0));
  const Eigen::Index n = data.features.rows();
  for (auto _ : state) {
    const Eigen::MatrixXd design = data.features.transpose();
    const Eigen::MatrixXd rhs = data.targets.transpose();
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(design.rows(), n);
    qr.setThreshold(static_cast<double>(design.rows()) * std::numeric_limits<double>::epsilon());
    qr.compute(design);
    const Eigen::MatrixXd w = qr.solve(rhs).transpose();
    benchmark::DoNotOptimize(w.data());
  }
  set_counters(state, data);
}
BENCHMARK(BM_Lorenz96FitColPivReference)->Arg(10'000)->Unit(benchmark::kMillisecond);

// Reference: Eigen's blocked HouseholderQR of a transposed copy, and solve.
void BM_Lorenz96FitHouseholderReference(benchmark::State& state) {
  const auto& data = lorenz96_design(state.range(0));
  for (auto _ : state) {
    const Eigen::MatrixXd design = data.features.transpose();
    const Eigen::MatrixXd rhs = data.targets.transpose();
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(design);
    const Eigen::MatrixXd w = qr.solve(rhs).transpose();
    benchmark::DoNotOptimize(w.data());
  }
  set_counters(state, data);
}
BENCHMARK(BM_Lorenz96FitHouseholderReference)->Arg(10'000)->Unit(benchmark::kMillisecond);

}  // namespace
