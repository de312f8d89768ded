// Benchmarks of the hot paths, in the paper's configuration (Henon map,
// features u, c, x, y, x^2, x*y, y^2, M_train = 10).
//
//   build/release/bench/ngrc_bench
//
// The control-step benchmark also counts heap allocations inside the timed
// loop (operator new is instrumented by tests/allocation_counter.hpp); the
// "allocs/step" counter must read 0.
#include <benchmark/benchmark.h>

#include <Eigen/QR>
#include <limits>

#include "allocation_counter.hpp"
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
// the loop (outside the timing) every 1000 steps to stay in a realistic state.
void BM_ControlStep(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  const ngrc::Model model = paper_model(*plant);
  ngrc::Controller controller(model, Eigen::MatrixXd::Constant(1, 1, 0.9));
  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant, model.spec(), 2);
  const Eigen::VectorXd x0 = ngrc::find_orbit(*plant, 1, 1).points.row(0).transpose();
  const ngrc::ClosedLoopOptions options;
  ngrc::ControlLoop loop(*plant, model, controller, target, std::span(x0.data(), 2), options);
  long steps = 0;
  const long before = g_allocations.load();
  for (auto _ : state) {
    if (++steps % 1000 == 0) {
      state.PauseTiming();
      loop = ngrc::ControlLoop(*plant, model, controller, target, std::span(x0.data(), 2), options);
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(loop.step());
    benchmark::DoNotOptimize(loop.state().data());
  }
  const long restarts = steps / 1000;
  // Each restart allocates the loop's workspace; subtract what that costs.
  const long per_restart = [&] {
    const long a = g_allocations.load();
    ngrc::ControlLoop probe(*plant, model, controller, target, std::span(x0.data(), 2), options);
    return g_allocations.load() - a;
  }();
  state.counters["allocs/step"] = benchmark::Counter(
      static_cast<double>(g_allocations.load() - before - restarts * per_restart - per_restart) /
      static_cast<double>(steps));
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
  const long before = g_allocations.load();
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
  state.counters["allocs/step"] = benchmark::Counter(
      static_cast<double>(g_allocations.load() - before) / static_cast<double>(steps));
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

// The alpha search of Fig. 3 at M_train = 10, M_test = 50.
void BM_SelectAlpha(benchmark::State& state) {
  const auto plant = ngrc::make_plant("henon");
  ngrc::Rng rng(3);
  ngrc::TrainingDataOptions data_options;
  data_options.test_points = 50;
  data_options.noise_sigma = {1e-3, 1e-3};
  const auto data = ngrc::generate_training_data(*plant, ngrc::FeatureSpec{}, data_options, rng);
  for (auto _ : state) {
    auto r = ngrc::select_alpha(data.train.features, data.train.targets, data.test.features,
                                data.test.targets);
    benchmark::DoNotOptimize(r.alpha);
  }
}
BENCHMARK(BM_SelectAlpha);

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
