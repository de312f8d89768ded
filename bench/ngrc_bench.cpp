// Benchmarks of the hot paths, in the paper's configuration (Henon map,
// features u, c, x, y, x^2, x*y, y^2, M_train = 10).
//
//   build/release/bench/ngrc_bench
//
// The control-step benchmark also counts heap allocations inside the timed
// loop (malloc, calloc and realloc are counted by tests/heap_counter.hpp); the
// "allocs/step" counter must read 0.
#include <benchmark/benchmark.h>

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "heap_counter.hpp"

#include "ngrc/ngrc.hpp"

namespace {

ngrc::Model paper_model(const ngrc::Plant& plant) {
  ngrc::TrainOptions options;
  auto result = ngrc::train_model(plant, options);
  if (!result.ok()) std::abort();
  return *result.model;
}

// One closed-loop iteration: delay line -> features -> F_hat -> Eq. 8 -> plant
// step -> divergence check. Tracks P_U2 with K = 0.9 from P_U1, restarting
// the loop with ControlLoop::reset (timed, allocation-free) every 1000 steps
// to stay in a realistic state, as BM_RefStepScalar restarts its state.
void BM_ControlStep(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  const ngrc::Model model = paper_model(*plant);
  ngrc::Controller controller(model, Eigen::MatrixXd::Constant(1, 1, 0.9));
  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant, model.spec(), 2);
  const Eigen::VectorXd x0 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();
  const ngrc::ClosedLoopOptions options;
  ngrc::ControlLoop loop(*plant, model, controller, target, std::span(x0.data(), 2), options);
  long steps = 0;
  const long before = g_heap.load();
  for (auto _ : state) {
    if (++steps % 1000 == 0) loop.reset(std::span(x0.data(), 2));
    benchmark::DoNotOptimize(loop.step());
    benchmark::DoNotOptimize(loop.state().data());
  }
  state.counters["allocs/step"] =
      benchmark::Counter(static_cast<double>(g_heap.load() - before) / static_cast<double>(steps));
}
BENCHMARK(BM_ControlStep);

// The online controller alone (online_controller.hpp): one measurement in,
// u out (delay line -> features -> F_hat -> Eq. 8 -> limits), on the states
// of the P_U1 -> P_U2 run, replayed; reset() (allocation-free) every 1000
// steps. Arg 1 adds binding limits (u >= -1, |du| <= 0.25).
void BM_OnlineControllerStep(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  const ngrc::Model model = paper_model(*plant);
  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant, model.spec(), 2);
  const ngrc::ActuatorLimits limits =
      state.range(0) == 0 ? ngrc::ActuatorLimits{} : ngrc::ActuatorLimits{{-1.0}, {}, {0.25}};
  const Eigen::VectorXd x0 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();
  ngrc::ClosedLoopOptions options;
  options.steps = 1000;
  options.limits = limits;
  const ngrc::Controller law(model, Eigen::MatrixXd::Constant(1, 1, 0.9));
  const auto run =
      ngrc::run_closed_loop(*plant, model, law, target, std::span(x0.data(), 2), options);
  const Eigen::MatrixXd states = run.states.transpose();  // one column per measurement
  ngrc::OnlineController controller(law, target, limits);
  const long n = states.cols() - 1;
  long i = 0;
  long steps = 0;
  const long before = g_heap.load();
  for (auto _ : state) {
    if (i == n) {
      controller.reset();
      i = 0;
    }
    const auto u = controller.step(std::span(states.col(i).data(), 2));
    benchmark::DoNotOptimize(u.data());
    ++i;
    ++steps;
  }
  state.counters["allocs/step"] =
      benchmark::Counter(static_cast<double>(g_heap.load() - before) / static_cast<double>(steps));
  state.counters["saturated/step"] =
      benchmark::Counter(static_cast<double>(run.saturated_steps) / static_cast<double>(n));
}
BENCHMARK(BM_OnlineControllerStep)->Arg(0)->Arg(1);

// The control law alone (Eq. 8) on a fixed feature vector.
void BM_ControlLaw(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  const ngrc::Model model = paper_model(*plant);
  ngrc::Controller controller(model, Eigen::MatrixXd::Constant(1, 1, 0.9));
  const double o_x[6] = {1.0, 0.3, 0.1, 0.09, 0.03, 0.01};
  const double y[1] = {0.3};
  const double y_des[1] = {-1.13135};
  double u[1] = {0.0};
  for (auto _ : state) {
    controller.compute(o_x, y, y_des, y_des, u);
    benchmark::DoNotOptimize(u[0]);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ControlLaw);

// Ridge training on 10 samples x 7 features (alpha = 0): the QR solve plus
// the rank and condition report.
void BM_FitRidge10(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  ngrc::Rng rng(1);
  ngrc::TrainingDataOptions data_options;
  const auto data = ngrc::generate_training_data(*plant, ngrc::FeatureSpec{}, data_options, rng);
  for (auto _ : state) {
    auto fit = ngrc::fit_ridge(data.train.features, data.train.targets, 0.0);
    benchmark::DoNotOptimize(fit.weights.data());
  }
}
BENCHMARK(BM_FitRidge10);

// The same fit in a reused RidgeWorkspace and RidgeFit, as a Trainer fits
// cell after cell: no allocation after the first fit.
void BM_FitRidgeWorkspace10(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  ngrc::Rng rng(1);
  ngrc::TrainingDataOptions data_options;
  const auto data = ngrc::generate_training_data(*plant, ngrc::FeatureSpec{}, data_options, rng);
  ngrc::RidgeWorkspace workspace;
  ngrc::RidgeFit fit;
  workspace.fit(data.train.features, data.train.targets, 0.0, fit);
  const long before = g_heap.load();
  for (auto _ : state) {
    workspace.fit(data.train.features, data.train.targets, 0.0, fit);
    benchmark::DoNotOptimize(fit.weights.data());
  }
  state.counters["allocs/fit"] = benchmark::Counter(static_cast<double>(g_heap.load() - before),
                                                    benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_FitRidgeWorkspace10);

// Reference kernel for BM_FitRidge10 (issue 9): the same 10 x 7 least-squares
// fit with every size known at compile time, Householder QR without pivoting
// (Eigen::Matrix<double, 10, 7>), plus what fit_ridge reports: the rank by
// |r_kk| > max(m, n) eps max |r_jj| and kappa_1(R) from the triangular
// inverse. "weight_diff" is its largest weight difference from fit_ridge.
void BM_RefFit10x7(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  ngrc::Rng rng(1);
  ngrc::TrainingDataOptions data_options;
  const auto data = ngrc::generate_training_data(*plant, ngrc::FeatureSpec{}, data_options, rng);
  if (data.train.features.rows() != 7 || data.train.features.cols() != 10) std::abort();
  const Eigen::Matrix<double, 10, 7> design = data.train.features.transpose();
  const Eigen::Matrix<double, 10, 1> rhs = data.train.targets.transpose();
  Eigen::Matrix<double, 1, 7> weights;
  for (auto _ : state) {
    const Eigen::HouseholderQR<Eigen::Matrix<double, 10, 7>> qr(design);
    const Eigen::Matrix<double, 7, 7> r = qr.matrixQR().topRows<7>().triangularView<Eigen::Upper>();
    const Eigen::Array<double, 7, 1> diag = r.diagonal().cwiseAbs();
    const double threshold = 10.0 * std::numeric_limits<double>::epsilon() * diag.maxCoeff();
    const int rank = static_cast<int>((diag > threshold).count());
    const Eigen::Matrix<double, 7, 7> r_inv =
        r.triangularView<Eigen::Upper>().solve(Eigen::Matrix<double, 7, 7>::Identity());
    const double kappa =
        r.cwiseAbs().colwise().sum().maxCoeff() * r_inv.cwiseAbs().colwise().sum().maxCoeff();
    weights = qr.solve(rhs).transpose();
    benchmark::DoNotOptimize(weights.data());
    benchmark::DoNotOptimize(rank);
    benchmark::DoNotOptimize(kappa);
  }
  const auto fit = ngrc::fit_ridge(data.train.features, data.train.targets, 0.0);
  state.counters["weight_diff"] = (fit.weights - weights).cwiseAbs().maxCoeff();
}
BENCHMARK(BM_RefFit10x7);

// The whole training on 10 points: data generation from the Henon map,
// features, ridge fit and model construction.
void BM_TrainModel10(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  ngrc::TrainOptions options;
  std::uint64_t seed = 1;
  for (auto _ : state) {
    options.seed = seed++;
    auto result = ngrc::train_model(*plant, options);
    benchmark::DoNotOptimize(result.fit.weights.data());
  }
}
BENCHMARK(BM_TrainModel10);

// The same on one Trainer (train.hpp): what each cell of a sweep costs once
// the checks, the feature builder, the names and the buffers are made. The
// counter allocs/train is what remains (datasets whose segments change
// shape under the default escape rule; 0 under the paper's discard rule).
void BM_Trainer10(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  ngrc::Trainer trainer(*plant, ngrc::TrainOptions{});
  std::uint64_t seed = 1;
  (void)trainer.train(seed++);
  const long before = g_heap.load();
  for (auto _ : state) {
    auto& result = trainer.train(seed++);
    benchmark::DoNotOptimize(result.fit.weights.data());
  }
  state.counters["allocs/train"] = benchmark::Counter(static_cast<double>(g_heap.load() - before),
                                                      benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_Trainer10);

// A dataset of Fig. 3: M_train = 10, M_test = 50, sigma_d = 1e-3.
ngrc::TrainingData fig3_dataset() {
  const auto plant = ngrc::make_plant("henon");
  ngrc::Rng rng(3);
  ngrc::TrainingDataOptions data_options;
  data_options.test_points = 50;
  data_options.noise_sigma = {1e-3, 1e-3};
  return ngrc::generate_training_data(*plant, ngrc::FeatureSpec{}, data_options, rng);
}

// The alpha search of Fig. 3 at M_train = 10, M_test = 50.
void BM_SelectAlpha(benchmark::State& state) {
  const auto data = fig3_dataset();
  for (auto _ : state) {
    auto r = ngrc::select_alpha(data.train.features, data.train.targets, data.test.features,
                                data.test.targets);
    benchmark::DoNotOptimize(r.alpha);
  }
}
BENCHMARK(BM_SelectAlpha);

// The same search on a factor made once (AlphaSearchFactor): what each
// further reading of one dataset costs (Fig. 3's clean-test and coarse-grid
// readings share the factor of its main reading).
void BM_AlphaSearchOnSharedFactor(benchmark::State& state) {
  const auto data = fig3_dataset();
  const ngrc::AlphaSearchFactor factor(data.train.features, data.train.targets);
  for (auto _ : state) {
    auto r = factor.search(data.test.features, data.test.targets);
    benchmark::DoNotOptimize(r.alpha);
  }
}
BENCHMARK(BM_AlphaSearchOnSharedFactor);

// The same search on a factor and a projection of the test features made
// once (AlphaSearchFactor::Projection): what each further reading with other
// test targets or another grid costs (Fig. 3's clean-test and coarse-grid
// readings share both with its main reading).
void BM_AlphaSearchOnSharedProjection(benchmark::State& state) {
  const auto data = fig3_dataset();
  const ngrc::AlphaSearchFactor factor(data.train.features, data.train.targets);
  const ngrc::AlphaSearchFactor::Projection projection = factor.project(data.test.features);
  for (auto _ : state) {
    auto r = factor.search(projection, data.test.targets);
    benchmark::DoNotOptimize(r.alpha);
  }
}
BENCHMARK(BM_AlphaSearchOnSharedProjection);

}  // namespace

// ---- Reference kernels (issue 9): the limit the library is measured against --
// Hand-written fixed-size closed-loop steps of the paper's spec (Henon map,
// O_X = c, x, y, x^2, x*y, y^2, SISO, Eq. 8), with the library's arithmetic
// in the library's order. They are not used by ngrc; they say, in the same
// run, how far the library's step is from what g++ -O3 reaches here.
//  - BM_RefStepScalar: one trajectory, its state fed back.
//  - BM_RefStepBatched/B: B independent trajectories in structure-of-arrays
//    layout, each with its own weights and gain, so that the compiler
//    vectorises across them; the time is per trajectory-step.
// The /noise variants add two normal draws per step (sigma_d = 1e-3 on x and
// y, Rng::normal (the ziggurat), one stream per trajectory). The normal
// generator's own benchmarks are in rng_bench.cpp.

namespace {

struct RefWeights {
  double w[6];  // W_X on c, x, y, x^2, x*y, y^2
  double pinv;  // W_u^+
  double k;     // gain
};

RefWeights ref_weights(const ngrc::Model& model, double k) {
  RefWeights r{};
  for (int j = 0; j < 6; ++j) r.w[j] = model.weights()(0, 1 + j);
  r.pinv = 1.0 / model.weights()(0, 0);
  r.k = k;
  return r;
}

constexpr double kA = 1.4, kB = 0.3;

template <bool Noise>
void BM_RefStepScalar(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  const RefWeights r = ref_weights(paper_model(*plant), 0.9);
  const Eigen::VectorXd p1 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();
  const double y_des =
      ngrc::DesiredTrajectory::fixed_point(*plant, ngrc::FeatureSpec{}, 2).row(0)[0];
  double x = p1(0), y = p1(1);
  ngrc::Rng rng(7);
  long steps = 0;
  for (auto _ : state) {
    if (++steps % 1000 == 0) {
      x = p1(0);
      y = p1(1);
    }
    const double even = r.w[0] * 1.0 + r.w[2] * y + r.w[4] * (x * y);
    const double odd = r.w[1] * x + r.w[3] * (x * x) + r.w[5] * (y * y);
    const double f = even + odd;
    const double u = r.pinv * (y_des - f + r.k * (x - y_des));
    double nx = 1.0 - kA * x * x + y + u;
    double ny = kB * x;
    if constexpr (Noise) {
      nx += rng.normal(1e-3);
      ny += rng.normal(1e-3);
    }
    const bool ok = std::abs(nx) <= 1e3 && std::abs(ny) <= 1e3;
    benchmark::DoNotOptimize(ok);
    x = nx;
    y = ny;
  }
  benchmark::DoNotOptimize(x);
}
BENCHMARK(BM_RefStepScalar<false>)->Name("BM_RefStepScalar");
BENCHMARK(BM_RefStepScalar<true>)->Name("BM_RefStepScalar/noise");

enum class RefNoise { none, normal };

template <RefNoise Noise>
void BM_RefStepBatched(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  const ngrc::Model model = paper_model(*plant);
  const auto n = static_cast<std::size_t>(state.range(0));
  const Eigen::VectorXd p1 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();
  const double y_des =
      ngrc::DesiredTrajectory::fixed_point(*plant, ngrc::FeatureSpec{}, 2).row(0)[0];
  // SoA: one array per quantity, one entry per trajectory; gains -0.9..0.9.
  std::vector<double> w[6], pinv(n), k(n), x(n), y(n), sx(n, 1e-3), sy(n, 1e-3);
  std::vector<unsigned char> alive(n, 1);
  std::vector<ngrc::Rng> rng;
  for (std::size_t l = 0; l < n; ++l) {
    const RefWeights r = ref_weights(model, -0.9 + 1.8 * static_cast<double>(l % 19) / 18.0);
    for (int j = 0; j < 6; ++j) w[j].push_back(r.w[j]);
    pinv[l] = r.pinv;
    k[l] = r.k;
    x[l] = p1(0);
    y[l] = p1(1);
    rng.emplace_back(ngrc::derive_seed(7, {l}));
  }
  long steps = 0;
  for (auto _ : state) {
    if (++steps % 150 == 0) {
      std::fill(x.begin(), x.end(), p1(0));
      std::fill(y.begin(), y.end(), p1(1));
    }
    const double* w0 = w[0].data();
    const double* w1 = w[1].data();
    const double* w2 = w[2].data();
    const double* w3 = w[3].data();
    const double* w4 = w[4].data();
    const double* w5 = w[5].data();
    double* xs = x.data();
    double* ys = y.data();
    for (std::size_t l = 0; l < n; ++l) {
      const double xi = xs[l], yi = ys[l];
      const double even = w0[l] * 1.0 + w2[l] * yi + w4[l] * (xi * yi);
      const double odd = w1[l] * xi + w3[l] * (xi * xi) + w5[l] * (yi * yi);
      const double u = pinv[l] * (y_des - (even + odd) + k[l] * (xi - y_des));
      const double nx = 1.0 - kA * xi * xi + yi + u;
      const double ny = kB * xi;
      xs[l] = nx;
      ys[l] = ny;
    }
    if constexpr (Noise == RefNoise::normal) {
      for (std::size_t l = 0; l < n; ++l) {
        xs[l] += rng[l].normal(sx[l]);
        ys[l] += rng[l].normal(sy[l]);
      }
    }
    for (std::size_t l = 0; l < n; ++l) {
      alive[l] &= static_cast<unsigned char>(std::abs(xs[l]) <= 1e3 && std::abs(ys[l]) <= 1e3);
    }
    benchmark::DoNotOptimize(xs);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(n));
  state.counters["ns/traj-step"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(n),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_RefStepBatched<RefNoise::none>)->Name("BM_RefStepBatched")->Arg(256)->Arg(10500);
BENCHMARK(BM_RefStepBatched<RefNoise::normal>)
    ->Name("BM_RefStepBatched/noise")
    ->Arg(256)
    ->Arg(10500);

// The library's batched closed loop (batch_closed_loop.hpp) on the paper's
// spec: B trajectories P_U1 -> P_U2 of 150 steps with gains -0.9..0.9, run in
// blocks of 256; the time is per trajectory-step. Arg 1: sigma_d = 1e-3.
void BM_BatchClosedLoop(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  const ngrc::Model model = paper_model(*plant);
  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant, model.spec(), 2);
  const Eigen::VectorXd x0 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();
  ngrc::ClosedLoopOptions options;
  const ngrc::ControlMetrics metrics;
  ngrc::BatchClosedLoop batch(*plant, model.spec(), options, metrics);
  const int t = batch.add_target(target);
  const std::size_t n = 10500;
  const std::vector<double> sigma(2, state.range(0) == 0 ? 0.0 : 1e-3);
  for (std::size_t l = 0; l < n; ++l) {
    const double k = -0.9 + 1.8 * static_cast<double>(l % 19) / 18.0;
    const ngrc::Controller c(model, Eigen::MatrixXd::Constant(1, 1, k));
    batch.add(c, t, std::span(x0.data(), 2), sigma, ngrc::derive_seed(7, {l}));
  }
  for (auto _ : state) {
    auto r = batch.run(256);
    benchmark::DoNotOptimize(r.data());
  }
  state.counters["ns/traj-step"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * static_cast<double>(n) * options.steps,
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_BatchClosedLoop)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// ControlLoop with two normal draws per step, for comparison with the
// /noise reference kernels (BM_ControlStep has no noise).
void BM_ControlStepNoise(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  const ngrc::Model model = paper_model(*plant);
  ngrc::Controller controller(model, Eigen::MatrixXd::Constant(1, 1, 0.9));
  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant, model.spec(), 2);
  const Eigen::VectorXd x0 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();
  ngrc::ClosedLoopOptions options;
  options.process_noise = {1e-3, 1e-3};
  ngrc::ControlLoop loop(*plant, model, controller, target, std::span(x0.data(), 2), options);
  long steps = 0;
  for (auto _ : state) {
    if (++steps % 1000 == 0) loop.reset(std::span(x0.data(), 2));
    benchmark::DoNotOptimize(loop.step());
    benchmark::DoNotOptimize(loop.state().data());
  }
}
BENCHMARK(BM_ControlStepNoise);

}  // namespace

BENCHMARK_MAIN();

// ---- Plant steps: the compiled Henon map against Henon given as equations --
// (issue 7: a step of an expression plant costs at most 3x the compiled one).
// The state is fed back, so each step waits for the last, as in a simulation.

namespace {
void plant_steps(benchmark::State& state, const ngrc::Plant& plant) {
  double x[2] = {0.1, 0.2};
  double next[2];
  const double u[1] = {0.0};
  for (auto _ : state) {
    plant.step(x, u, next);
    x[0] = next[0];
    x[1] = next[1];
    benchmark::DoNotOptimize(x);
  }
}
}  // namespace

static void BM_HenonPlantStep(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  plant_steps(state, *plant);
}
BENCHMARK(BM_HenonPlantStep);

static void BM_ExpressionPlantStep(benchmark::State& state) {
  ngrc::PlantSpec spec;
  spec.equations = {"x = 1 - a*x^2 + y + u", "y = b*x"};
  spec.parameters = {{"a", 1.4}, {"b", 0.3}};
  const auto plant = ngrc::make_plant(spec);
  plant_steps(state, *plant);
}
BENCHMARK(BM_ExpressionPlantStep);
