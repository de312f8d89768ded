// The batched closed loop (batch_closed_loop.hpp) against ControlLoop: on
// random cells (model trained from its own seed, optionally perturbed, a gain
// from a range that includes divergent ones, a noise level from the Fig. 7
// grid), every trajectory's RMSE must have the same bits as run_closed_loop's
// scored with ControlMetrics, and the divergence and settling iterations must
// be the same; the summaries must not depend on the block size nor on the
// order in which the trajectories were added.
#include "ngrc/core/batch_closed_loop.hpp"

#include <gtest/gtest.h>
#include <algorithm>
#include <bit>
#include <cstdint>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/train.hpp"

namespace {

using ngrc::BatchClosedLoop;
using ngrc::BatchRunSummary;
using ngrc::ClosedLoopOptions;
using ngrc::Controller;
using ngrc::ControlMetrics;
using ngrc::DesiredTrajectory;
using ngrc::FeatureSpec;
using ngrc::Model;
using ngrc::Plant;

struct Cell {
  Model model;
  Eigen::MatrixXd gain;
  std::vector<double> sigma;
  std::uint64_t seed;
  int target;  // index into the case's targets
};

struct Case {
  std::unique_ptr<Plant> plant;
  FeatureSpec spec;
  std::vector<DesiredTrajectory> targets;
  Eigen::VectorXd x0;
  ClosedLoopOptions options;
  ControlMetrics metrics;
  std::vector<Cell> cells;
};

// `n` random cells of `plant` with `spec`: gains uniform in [-k_max, k_max]
// times the identity, sigma_d from {0, 1e-5, ..., 1e-1} (on some cells not
// on one of the first two components), half the models
// perturbed by N(0, 1e-2) (W_u included).
Case make_case(const std::string& plant_name, FeatureSpec spec,
               std::vector<DesiredTrajectory> targets, int n, double k_max, std::uint64_t seed) {
  Case c;
  c.plant = ngrc::make_plant(plant_name);
  c.spec = spec;
  c.targets = std::move(targets);
  c.x0 = ngrc::find_orbit(*c.plant, 1, 1).points.row(0).transpose();
  c.options.steps = 150;
  ngrc::Rng rng(seed);
  const int d_out = spec.output_dim();
  const double sigmas[] = {0.0, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1};
  for (int t = 0; t < n; ++t) {
    ngrc::TrainOptions o;
    o.features = spec;
    // M_train = 10 as in the paper, or twice the features where that is too
    // few to train at alpha = 0.
    if (spec.total_dim() > 10) o.data.train_points = 2 * spec.total_dim();
    o.seed = ngrc::derive_seed(seed, {static_cast<std::uint64_t>(t), 0});
    auto trained = ngrc::train_model(*c.plant, o);
    if (!trained.ok()) continue;
    Model model = *trained.model;
    if (rng.uniform() < 0.5) model = model.perturbed(1e-2, rng, true);
    const double k = rng.uniform(-k_max, k_max);
    const double s = sigmas[static_cast<int>(rng.uniform() * 6.0)];
    // Noise on every component, or (a third of the cells each) not on the
    // first or not on the second: a component's draw must come from its own
    // sigma, in component order.
    std::vector<double> sigma(static_cast<std::size_t>(spec.state_dim), s);
    const auto quiet = static_cast<std::size_t>(rng.uniform() * 3.0);
    if (quiet > 0 && quiet <= sigma.size()) sigma[quiet - 1] = 0.0;
    c.cells.push_back({model, k * Eigen::MatrixXd::Identity(d_out, d_out), sigma,
                       ngrc::derive_seed(seed, {static_cast<std::uint64_t>(t), 1}),
                       static_cast<int>(rng.uniform() * static_cast<double>(c.targets.size()))});
  }
  // Most models train: a case without cells would check nothing.
  EXPECT_GE(2 * static_cast<int>(c.cells.size()), n) << plant_name;
  return c;
}

struct Expected {
  ngrc::RunStatus status;
  std::optional<int> diverged_at;
  std::optional<double> rmse;
  std::optional<int> settled_at;
};

Expected alone(const Case& c, const Cell& cell) {
  ClosedLoopOptions o = c.options;
  o.process_noise = cell.sigma;
  o.seed = cell.seed;
  const Controller controller(cell.model, cell.gain);
  const auto r = ngrc::run_closed_loop(*c.plant, cell.model, controller,
                                       c.targets[static_cast<std::size_t>(cell.target)],
                                       std::span(c.x0.data(), c.x0.size()), o);
  return {r.status, r.diverged_at, r.rmse(c.metrics), r.settled_at(c.metrics)};
}

std::vector<BatchRunSummary> batched(const Case& c, const std::vector<std::size_t>& order,
                                     std::size_t block) {
  BatchClosedLoop batch(*c.plant, c.spec, c.options, c.metrics);
  for (const auto& t : c.targets) batch.add_target(t);
  for (std::size_t j : order) {
    const Cell& cell = c.cells[j];
    batch.add(Controller(cell.model, cell.gain), cell.target, std::span(c.x0.data(), c.x0.size()),
              cell.sigma, cell.seed);
  }
  return batch.run(block);
}

// Compares every cell, for several block sizes and a reversed order; returns
// how many cells diverged and how many have an RMSE (so that a test can check
// that it exercised both).
std::pair<int, int> check_case(const Case& c) {
  std::vector<std::size_t> order(c.cells.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<std::size_t> reversed(order.rbegin(), order.rend());
  std::vector<Expected> expected;
  for (const Cell& cell : c.cells) expected.push_back(alone(c, cell));
  int diverged = 0;
  int with_rmse = 0;
  for (const auto& e : expected) {
    diverged += e.status == ngrc::RunStatus::diverged ? 1 : 0;
    with_rmse += e.rmse ? 1 : 0;
  }
  for (std::size_t block : {std::size_t{1}, std::size_t{7}, std::size_t{64}, std::size_t{1000}}) {
    for (bool reverse : {false, true}) {
      const auto& ord = reverse ? reversed : order;
      const auto got = batched(c, ord, block);
      EXPECT_EQ(got.size(), c.cells.size());
      for (std::size_t p = 0; p < got.size(); ++p) {
        const Expected& e = expected[ord[p]];
        const BatchRunSummary& g = got[p];
        SCOPED_TRACE(testing::Message() << "cell " << ord[p] << ", block " << block);
        EXPECT_EQ(g.status, e.status);
        EXPECT_EQ(g.diverged_at, e.diverged_at);
        EXPECT_EQ(g.settled_at, e.settled_at);
        EXPECT_EQ(g.rmse.has_value(), e.rmse.has_value());
        if (e.rmse && g.rmse)
          EXPECT_EQ(std::bit_cast<std::uint64_t>(*g.rmse), std::bit_cast<std::uint64_t>(*e.rmse));
      }
    }
  }
  return {diverged, with_rmse};
}

TEST(BatchClosedLoop, PaperSpecMatchesControlLoopBitForBit) {
  const auto plant = ngrc::make_plant("henon");
  const FeatureSpec spec = ngrc::default_feature_spec(*plant);
  const auto p2 = DesiredTrajectory::fixed_point(*plant, spec, 2);
  const auto orbit = DesiredTrajectory::periodic_orbit(*plant, spec, 2, 0);
  const Case c = make_case("henon", spec, {p2, orbit}, 120, 1.6, 11);
  ASSERT_GT(c.cells.size(), 100U);
  const auto [diverged, with_rmse] = check_case(c);
  EXPECT_GT(diverged, 5);
  EXPECT_GT(with_rmse, 50);
}

TEST(BatchClosedLoop, GeneralSpecsMatchControlLoop) {
  {  // taps, a cubic order, a user term and increment
    const auto plant = ngrc::make_plant("henon");
    FeatureSpec spec = ngrc::default_feature_spec(*plant);
    spec.observed = {0};
    spec.taps = 2;
    spec.skip = 1;
    spec.orders = {2, 3};
    spec.terms = {"abs(x)"};
    spec.increment = true;
    const auto p2 = DesiredTrajectory::fixed_point(*plant, spec, 2);
    check_case(make_case("henon", spec, {p2}, 30, 1.2, 5));
  }
  {  // two outputs and two controls (the SVD-based W_u^+ and a 2 x 2 K)
    const auto plant = ngrc::make_plant("henon-mimo");
    const FeatureSpec spec = ngrc::default_feature_spec(*plant);
    ASSERT_EQ(spec.output_dim(), 2);
    const auto p2 = DesiredTrajectory::fixed_point(*plant, spec, 2);
    check_case(make_case("henon-mimo", spec, {p2}, 30, 1.2, 6));
  }
  {  // a plant without an SoA step (Plant::step lane by lane)
    const auto plant = ngrc::make_plant("lozi");
    FeatureSpec spec = ngrc::default_feature_spec(*plant);
    spec.terms = {"abs(x)"};
    const auto p1 = DesiredTrajectory::fixed_point(*plant, spec, 1);
    check_case(make_case("lozi", spec, {p1}, 30, 1.2, 7));
  }
  // One state component (logistic), and a sampled flow of three (Rossler),
  // both through Plant::step lane by lane, with divergent cells.
  const std::pair<const char*, int> sizes[] = {{"logistic", 30}, {"rossler", 20}};
  std::uint64_t seed = 8;
  for (const auto& [name, cells] : sizes) {
    const auto plant = ngrc::make_plant(name);
    const FeatureSpec spec = ngrc::default_feature_spec(*plant);
    const auto p1 = DesiredTrajectory::fixed_point(*plant, spec, 1);
    const auto [diverged, with_rmse] = check_case(make_case(name, spec, {p1}, cells, 1.6, seed++));
    EXPECT_GT(diverged, 0) << name;
    EXPECT_GT(with_rmse, 0) << name;
  }
}

TEST(BatchClosedLoop, RefusesWhatItDoesNotSupport) {
  const auto plant = ngrc::make_plant("henon");
  auto r = ngrc::train_model(*plant, {});
  ASSERT_TRUE(r.ok());
  const FeatureSpec spec = r.model->spec();
  ClosedLoopOptions o;
  o.limits = ngrc::ActuatorLimits{{-1.0}, {1.0}, {}};
  EXPECT_THROW(BatchClosedLoop(*plant, spec, o, {}), ngrc::InputError);
  o = {};
  o.history = ngrc::HistoryInit::warmup;
  EXPECT_THROW(BatchClosedLoop(*plant, spec, o, {}), ngrc::InputError);
  BatchClosedLoop batch(*plant, spec, {}, {});
  EXPECT_THROW(batch.run(0), ngrc::InputError);
  const Controller law(*r.model, Eigen::MatrixXd::Constant(1, 1, 0.5));
  const double x0[2] = {0.0, 0.0};
  EXPECT_THROW(batch.add(law, 0, x0, {}, 1), ngrc::InputError);  // no target yet
  const int t = batch.add_target(DesiredTrajectory::fixed_point(*plant, spec, 2));
  const double bad_sigma[1] = {0.1};
  EXPECT_THROW(batch.add(law, t, x0, bad_sigma, 1), ngrc::InputError);
  EXPECT_THROW(batch.add(law, t, std::span(x0, 1), {}, 1), ngrc::InputError);
  // A model whose feature names are not the plant's (the plant's are read
  // once, when the batch is made): refused, the slot not kept.
  const ngrc::Model misnamed(spec, Eigen::MatrixXd(r.model->weights()),
                             {"u", "c", "p", "q", "p^2", "p*q", "q^2"}, {});
  const Controller misnamed_law(misnamed, Eigen::MatrixXd::Constant(1, 1, 0.5));
  try {
    batch.add(misnamed_law, t, x0, {}, 1);
    ADD_FAILURE() << "a misnamed model was accepted";
  } catch (const ngrc::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("do not match the plant's [u, c, x, y, x^2, x*y, y^2]"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(batch.size(), 0U);
  EXPECT_EQ(batch.add(law, t, x0, {}, 1), 0U);
  EXPECT_EQ(batch.size(), 1U);
}

}  // namespace
