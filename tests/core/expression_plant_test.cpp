// Plants from equations (expression_plant.hpp): errors that name the
// equation and the position; maps and flows that step as their hand-written
// equivalents; spec(), clone(), sharing between threads and no allocation per
// step; and a blow-up that is a status, not a crash (the closed loop reports
// `diverged`, training data end a segment).
#include "ngrc/core/expression_plant.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/core/training_data.hpp"
#include "test_helpers.hpp"

#include "heap_counter.hpp"

namespace ngrc {
namespace {

PlantSpec map_spec(std::vector<std::string> equations, ParameterMap parameters = {}) {
  PlantSpec s;
  s.equations = std::move(equations);
  s.parameters = std::move(parameters);
  return s;
}

PlantSpec flow_spec(std::vector<std::string> equations, ParameterMap parameters) {
  PlantSpec s = map_spec(std::move(equations), std::move(parameters));
  s.continuous_time = true;
  return s;
}

// Henon written in the built-in's operation order: 1 - (a x) x + y + g u
// with g = 1 (the built-in multiplies u by g = 1, which is exact).
PlantSpec henon_spec() {
  return map_spec({"x = 1 - a*x*x + y + u", "y = b*x"}, {{"a", 1.4}, {"b", 0.3}});
}

// Lorenz63 in the built-in's operation order (src/core/plants/lorenz63.cpp).
PlantSpec lorenz_spec(double dt, int substeps) {
  return flow_spec({"x = sigma*(y - x) + u", "y = x*(rho - z) - y", "z = x*y - beta*z"},
                   {{"sigma", 10.0},
                    {"rho", 28.0},
                    {"beta", 8.0 / 3.0},
                    {"dt", dt},
                    {"substeps", static_cast<double>(substeps)}});
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// next = F(x, u) of both plants at `n` random points of `box`; every bit equal.
void expect_same_steps(const Plant& a, const Plant& b, double box, int n, std::uint64_t seed) {
  ASSERT_EQ(a.state_dim(), b.state_dim());
  ASSERT_EQ(a.control_dim(), b.control_dim());
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(-box, box);
  std::vector<double> x(static_cast<std::size_t>(a.state_dim()));
  std::vector<double> u(static_cast<std::size_t>(a.control_dim()));
  std::vector<double> na(x.size()), nb(x.size());
  for (int k = 0; k < n; ++k) {
    for (auto& v : x) v = uniform(rng);
    for (auto& v : u) v = 0.1 * uniform(rng);
    a.step(x, u, na);
    b.step(x, u, nb);
    for (std::size_t j = 0; j < x.size(); ++j) {
      ASSERT_TRUE(same_bits(na[j], nb[j]))
          << "point " << k << ", component " << j << ": " << na[j] << " vs " << nb[j];
    }
  }
}

// ---- Errors: the equation and the position --------------------------------

TEST(ExpressionPlant, ErrorsNameTheEquationAndThePosition) {
  expect_input_error([] { (void)make_expression_plant(map_spec({"x = 1 - * x + u"})); },
                     "map equation 1 'x = 1 - * x + u': syntax error");
  expect_input_error([] { (void)make_expression_plant(map_spec({"x = 1 - * x + u"})); },
                     "position 9");
  expect_input_error(
      [] {
        (void)make_expression_plant(map_spec({"x = y + u", "y = b*q"}, {{"b", 0.3}}));
      },
      "map equation 2 'y = b*q': unknown name 'q' at position 7");
  expect_input_error(
      [] {
        (void)make_expression_plant(map_spec({"x = x + u", "x = 2*x"}));
      },
      "map equation 2 'x = 2*x': the state 'x' is already named by equation 1");
  expect_input_error(
      [] {
        (void)make_expression_plant(map_spec({"x = x + u2", "y = x"}));
      },
      "control u1 appears in no equation");
  expect_input_error(
      [] {
        (void)make_expression_plant(flow_spec({"x = -x + u"}, {{"dt", 0.0}}));
      },
      "dt must be > 0");
  expect_input_error(
      [] {
        (void)make_expression_plant(flow_spec({"x = -x + u"}, {{"dt", -0.01}}));
      },
      "dt must be > 0");
  expect_input_error([] { (void)make_expression_plant(flow_spec({"x = -x + u"}, {})); },
                     "no sampling interval dt");
  expect_input_error([] { (void)make_expression_plant(map_spec({"x + u"})); }, "no '='");
  expect_input_error([] { (void)make_expression_plant(map_spec({})); }, "no equations");
  expect_input_error(
      [] {
        (void)make_expression_plant(map_spec({"x = x + u"}, {{"c", 1.0}}));
      },
      "parameter 'c' is used in no equation");
}

// ---- Steps as the hand-written plants -------------------------------------

// Written in the built-in's operation order (a*x*x, not a*x^2, which muparser
// compiles to a*(x*x)), the map is the built-in Henon bit for bit.
TEST(ExpressionPlant, MapStepsAsTheBuiltInHenonBitForBit) {
  const auto equations = make_expression_plant(henon_spec());
  const auto builtin = make_plant("henon");
  expect_same_steps(*equations, *builtin, 1.5, 2000, 1);
  EXPECT_EQ(equations->name(), "map");
  EXPECT_EQ(equations->state_names(), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(equations->info().controls, (std::vector<std::string>{"u"}));
  EXPECT_FALSE(equations->info().continuous_time);
  // The default (central-difference) Jacobian is the analytic one to ~1e-9.
  const std::vector<double> x{0.3, -0.2};
  const std::vector<double> u{0.05};
  std::vector<double> ds(4), du(2), ds_ref(4), du_ref(2);
  equations->jacobian(x, u, ds, du);
  builtin->jacobian(x, u, ds_ref, du_ref);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(ds[k], ds_ref[k], 1e-9) << k;
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(du[k], du_ref[k], 1e-9) << k;
}

// x^2 is x*x to muparser: a*x^2 = a*(x*x), which differs from (a*x)*x by at
// most an ulp or so.
TEST(ExpressionPlant, MapWithAPowerAgreesWithTheBuiltInToRounding) {
  const auto equations = make_expression_plant(
      map_spec({"x = 1 - a*x^2 + y + u", "y = b*x"}, {{"a", 1.4}, {"b", 0.3}}));
  const auto builtin = make_plant("henon");
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> uniform(-1.5, 1.5);
  for (int k = 0; k < 1000; ++k) {
    const std::vector<double> x{uniform(rng), uniform(rng)};
    const std::vector<double> u{0.1 * uniform(rng)};
    std::vector<double> a(2), b(2);
    equations->step(x, u, a);
    builtin->step(x, u, b);
    EXPECT_NEAR(a[0], b[0], 1e-15 * (1.0 + std::abs(b[0]))) << k;
    EXPECT_EQ(a[1], b[1]) << k;
  }
}

// Lorenz63 as --flow equations in the built-in's operation order, with the
// same dt and substeps: the same RK4 (FlowPlant) over the same derivative
// arithmetic, so every bit agrees.
TEST(ExpressionPlant, FlowStepsAsTheBuiltInLorenz63BitForBit) {
  for (const auto& [dt, substeps] : {std::pair{0.01, 1}, std::pair{0.025, 4}}) {
    const auto equations = make_expression_plant(lorenz_spec(dt, substeps));
    const auto builtin =
        make_plant("lorenz63", {{"dt", dt}, {"substeps", static_cast<double>(substeps)}});
    expect_same_steps(*equations, *builtin, 20.0, 2000, 3);
    EXPECT_EQ(equations->name(), "flow");
    EXPECT_TRUE(equations->info().continuous_time);
    EXPECT_EQ(parameter_value(*equations, "dt"), dt);
    EXPECT_EQ(parameter_value(*equations, "substeps"), substeps);
    // A long trajectory stays bit-identical (chaos would amplify any ulp).
    std::vector<double> a{1.0, 1.0, 20.0}, b = a, na(3), nb(3);
    const std::vector<double> u{0.0};
    for (int i = 0; i < 2000; ++i) {
      equations->step(a, u, na);
      builtin->step(b, u, nb);
      a = na;
      b = nb;
    }
    for (int j = 0; j < 3; ++j) EXPECT_TRUE(same_bits(a[j], b[j])) << j;
  }
}

// ---- spec(), clone(), region ---------------------------------------------

TEST(ExpressionPlant, SpecRoundTripsThroughMakePlant) {
  for (const PlantSpec& given : {henon_spec(), lorenz_spec(0.01, 2)}) {
    const auto plant = make_plant(given);
    const PlantSpec spec = plant->spec();
    EXPECT_EQ(spec, given);
    const auto rebuilt = make_plant(spec);
    EXPECT_EQ(rebuilt->spec(), given);
    expect_same_steps(*plant, *rebuilt, 1.0, 200, 4);
  }
  // A flow without substeps records the default, 1.
  PlantSpec no_substeps = lorenz_spec(0.01, 1);
  no_substeps.parameters.erase("substeps");
  const PlantSpec completed = make_plant(no_substeps)->spec();
  EXPECT_EQ(completed.parameters.at("substeps"), 1.0);
  EXPECT_EQ(make_plant(completed)->spec(), completed);
}

TEST(ExpressionPlant, DefaultRegionIsTheUnitBox) {
  const auto plant = make_plant(lorenz_spec(0.01, 1));
  Rng rng(5);
  std::vector<double> x(3);
  const Region region = plant->sampling_region();
  for (int k = 0; k < 1000; ++k) {
    region.sample(rng, x);
    for (double v : x) {
      EXPECT_GE(v, -kExpressionPlantDefaultBox);
      EXPECT_LE(v, kExpressionPlantDefaultBox);
    }
  }
  EXPECT_TRUE(region.contains(std::vector<double>{0.99, -0.99, 0.5}));
  EXPECT_FALSE(region.contains(std::vector<double>{1.01, 0.0, 0.0}));
}

TEST(ExpressionPlant, CloneStepsAsTheOriginalAndOutlivesIt) {
  for (const PlantSpec& given : {henon_spec(), lorenz_spec(0.01, 3)}) {
    auto original = make_plant(given);
    const auto copy = original->clone();
    expect_same_steps(*copy, *original, 1.0, 200, 6);
    EXPECT_EQ(copy->spec(), original->spec());
    const auto reference = make_plant(given);
    original.reset();  // the clone shares the compiled equations
    expect_same_steps(*copy, *reference, 1.0, 200, 7);
  }
}

// ---- Threads and allocation ------------------------------------------------

// A trajectory of `steps` steps from x0 with inputs u_i = 0.01 sin(i).
std::vector<double> trajectory(const Plant& plant, std::vector<double> x, int steps) {
  std::vector<double> out;
  std::vector<double> next(x.size());
  std::vector<double> u(static_cast<std::size_t>(plant.control_dim()));
  for (int i = 0; i < steps; ++i) {
    for (auto& v : u) v = 0.01 * std::sin(i);
    plant.step(x, u, next);
    x = next;
    out.insert(out.end(), x.begin(), x.end());
  }
  return out;
}

TEST(ExpressionPlant, OnePlantSharedByFourThreadsGivesTheSerialResults) {
  for (const PlantSpec& given : {henon_spec(), lorenz_spec(0.01, 2)}) {
    const auto plant = make_plant(given);
    const bool flow = given.continuous_time;
    auto start = [&](int t) {
      return flow ? std::vector<double>{1.0 + t, 1.0, 20.0} : std::vector<double>{0.1 * t, 0.0};
    };
    std::vector<std::vector<double>> serial(4), parallel(4);
    for (int t = 0; t < 4; ++t) serial[t] = trajectory(*plant, start(t), 20000);
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t) {
      threads.emplace_back([&, t] { parallel[t] = trajectory(*plant, start(t), 20000); });
    }
    for (auto& th : threads) th.join();
    for (int t = 0; t < 4; ++t) {
      ASSERT_EQ(serial[t].size(), parallel[t].size());
      for (std::size_t k = 0; k < serial[t].size(); ++k) {
        ASSERT_TRUE(same_bits(serial[t][k], parallel[t][k])) << "thread " << t << ", value " << k;
      }
    }
  }
}

TEST(ExpressionPlant, StepDoesNotAllocate) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  for (const PlantSpec& given : {henon_spec(), lorenz_spec(0.01, 4)}) {
    const auto plant = make_plant(given);
    std::vector<double> x(static_cast<std::size_t>(plant->state_dim()), 0.1);
    std::vector<double> next(x.size());
    const std::vector<double> u{0.01};
    const long before = g_heap.load();
    double sum = 0.0;
    for (int i = 0; i < 10000; ++i) {
      plant->step(x, u, next);
      sum += next[0];
      x[0] = 0.1 + 1e-6 * i;
    }
    EXPECT_EQ(g_heap.load(), before) << (given.continuous_time ? "flow" : "map");
    EXPECT_TRUE(std::isfinite(sum));
  }
}

// ---- Acceptance: a blow-up is a status, not a crash -------------------------

// The blow-ups: a map that squares its way to overflow in a few steps from
// any start in [-1, 1] (but the tiniest), and a flow dx/dt = x^2 + 1 + u
// whose solution tan(t + c) has a pole within 3 time units of every start;
// RK4 near the pole overflows to inf.
std::vector<PlantSpec> blow_ups() {
  return {map_spec({"x = x*x*1e10 + u"}),
          flow_spec({"x = x*x + 1 + u"}, {{"dt", 0.1}, {"substeps", 2}})};
}

// A model of a one-state, one-control plant: trained on the linear
// x' = 0.5 x + u (the default features c, x, x^2 represent it), its record
// of the plant dropped so that it may drive the blow-ups (same dimensions).
Model linear_model() {
  const auto plant = make_plant(map_spec({"x = 0.5*x + u"}));
  TrainOptions o;
  o.features = default_feature_spec(*plant);
  o.data.train_points = 20;
  auto r = train_model(*plant, o);
  EXPECT_TRUE(r.ok()) << r.brief_report();
  TrainingInfo info = r.model->info();
  info.plant = {};
  return Model(r.model->spec(), r.model->weights(), r.model->feature_names(), info);
}

TEST(ExpressionPlant, AnEquationThatBlowsUpGivesStatusDivergedAndRecordsNothingNonFinite) {
  const Model model = linear_model();
  const Controller controller(model, Eigen::MatrixXd::Constant(1, 1, 0.5));
  const DesiredTrajectory target(Eigen::MatrixXd::Constant(1, 1, 0.0));
  for (const PlantSpec& spec : blow_ups()) {
    const auto plant = make_plant(spec);
    ClosedLoopOptions options;
    // No bound short of overflow: the state itself turns non-finite.
    options.divergence_bound = std::numeric_limits<double>::max();
    const std::vector<double> x0{0.5};
    const ClosedLoopResult r = run_closed_loop(*plant, model, controller, target, x0, options);
    const char* what = spec.continuous_time ? "flow" : "map";
    EXPECT_EQ(r.status, RunStatus::diverged) << what;
    ASSERT_TRUE(r.diverged_at.has_value()) << what;
    EXPECT_GT(*r.diverged_at, 1) << what;  // a few finite, growing states first
    EXPECT_LT(*r.diverged_at, options.steps) << what;
    EXPECT_EQ(r.states.rows(), *r.diverged_at) << what;  // 0 .. diverged_at - 1
    EXPECT_TRUE(r.states.allFinite()) << what << "\n" << r.states;
    EXPECT_GT(r.states.cwiseAbs().maxCoeff(), 1e10) << what;  // it did grow
    EXPECT_TRUE(r.controls.allFinite()) << what;
    EXPECT_TRUE(r.outputs.allFinite()) << what;
    EXPECT_TRUE(r.desired.allFinite()) << what;
    for (double e : r.relative_error) EXPECT_TRUE(std::isfinite(e)) << what;
  }
}

TEST(ExpressionPlant, TrainingDataFromAnEquationThatBlowsUpEndsSegments) {
  for (const PlantSpec& spec : blow_ups()) {
    const auto plant = make_plant(spec);
    const char* what = spec.continuous_time ? "flow" : "map";
    TrainingDataOptions options;
    options.train_points = 60;
    options.escape = EscapeTest::diverge;  // only a non-finite (or huge) state escapes
    options.escape_bound = std::numeric_limits<double>::max();
    const FeatureSpec features = default_feature_spec(*plant);
    Rng rng(8);
    const TrainingData data = generate_training_data(*plant, features, options, rng);
    EXPECT_TRUE(data.complete) << what;
    EXPECT_GT(data.segments.size(), 2U) << what;
    EXPECT_GT(data.restarts, 0) << what;
    for (const auto& s : data.segments) {
      EXPECT_TRUE(s.states.allFinite()) << what << "\n" << s.states;
      EXPECT_TRUE(s.controls.allFinite()) << what;
    }
    EXPECT_EQ(data.train.size(), 60) << what;
    EXPECT_TRUE(data.train.features.allFinite()) << what;
    EXPECT_TRUE(data.train.targets.allFinite()) << what;
  }
}

}  // namespace
}  // namespace ngrc
