// The conformance suite: every registered plant (ngrc::plant_names()) with
// every feature spec that represents it exactly passes the same identities:
//  - the Jacobian agrees with central finite differences;
//  - its fixed points satisfy F(x*) = x*;
//  - the same seed gives bit-identical training data and weights;
//  - exactly representable dynamics are learned exactly (alpha = 0);
//  - a saved model reloads to bit-identical predictions;
//  - the closed loop of the learned model obeys e_{i+1} = K e_i (Eq. 10).
//
// A new plant must list here the specs that represent it exactly
// (exact_specs below); the suite fails for a plant it does not know.
#include <gtest/gtest.h>
#include <unistd.h>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

struct NamedSpec {
  std::string name;
  ngrc::FeatureSpec spec;
};

// Feature specs in which the plant's one-step map is exactly a linear
// combination of the features.
std::vector<NamedSpec> exact_specs(const ngrc::Plant& plant) {
  const ngrc::FeatureSpec full = ngrc::default_feature_spec(plant);
  ngrc::FeatureSpec cubic = full;
  cubic.orders = {2, 3};
  std::vector<NamedSpec> specs{{"full_k1_order2", full}, {"full_k1_orders23", cubic}};
  if (plant.name() == "henon") {
    // y_i = b x_{i-1}: two taps of x alone represent the map.
    ngrc::FeatureSpec partial = full;
    partial.observed = {0};
    partial.taps = 2;
    specs.push_back({"partial_x_k2", partial});
    ngrc::FeatureSpec both = full;
    both.outputs = {0, 1};  // y' = b x is linear in the features as well
    // With one control and two outputs the law is a least-squares one; the
    // model is still exact.
    specs.push_back({"full_outputs_xy", both});
  } else if (plant.name() == "henon-mimo") {
    ngrc::FeatureSpec x_only = full;
    x_only.outputs = {0};  // one output, two controls (u_2 has zero weight)
    specs.push_back({"full_output_x", x_only});
  } else {
    return {};  // unknown plant: ConformanceCoverage fails and names it
  }
  return specs;
}

struct Case {
  std::string plant;
  NamedSpec spec;
};

std::vector<Case> all_cases() {
  std::vector<Case> cases;
  for (const auto& name : ngrc::plant_names()) {
    const auto plant = ngrc::make_plant(name);
    for (auto& s : exact_specs(*plant)) cases.push_back({name, s});
  }
  return cases;
}

// Readable parameter names in failure messages.
void PrintTo(const Case& c, std::ostream* os) {
  *os << c.plant << " / " << c.spec.name;
}

std::string case_name(const testing::TestParamInfo<Case>& info) {
  std::string n = info.param.plant + "_" + info.param.spec.name;
  std::replace_if(
      n.begin(), n.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)); }, '_');
  return n;
}

class Conformance : public testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    plant_ = ngrc::make_plant(GetParam().plant);
    options_.features = GetParam().spec.spec;
    // Enough points for any of the specs (more samples than features). With
    // a control on y (henon-mimo) trajectories of sigma_u = 0.1 leave the
    // narrow trapping region within a few dozen steps almost surely, so the
    // suite perturbs with sigma_u = 0.05: exactness does not depend on it.
    options_.data.train_points = options_.features.total_dim() + 3;
    options_.data.test_points = 10;
    options_.data.sigma_u = 0.05;
    options_.seed = 2024;
  }

  // Points drawn from the sampling region, with a random control.
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> sample_points(int n,
                                                                         std::uint64_t seed) {
    ngrc::Rng rng(seed);
    const ngrc::Region region = plant_->sampling_region();
    std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> out;
    for (int j = 0; j < n; ++j) {
      Eigen::VectorXd x(plant_->state_dim());
      region.sample(rng, std::span<double>(x.data(), static_cast<std::size_t>(x.size())));
      Eigen::VectorXd u(plant_->control_dim());
      for (auto& v : u) v = rng.normal(0.1);
      out.emplace_back(x, u);
    }
    return out;
  }

  std::unique_ptr<ngrc::Plant> plant_;
  ngrc::TrainOptions options_;
};

std::span<const double> view(const Eigen::VectorXd& v) {
  return {v.data(), static_cast<std::size_t>(v.size())};
}

TEST_P(Conformance, JacobianAgreesWithCentralDifferences) {
  const int ds = plant_->state_dim();
  const int du = plant_->control_dim();
  for (const auto& [x, u] : sample_points(20, 1)) {
    Eigen::MatrixXd jx(ds, ds);
    Eigen::MatrixXd ju(ds, du);
    plant_->jacobian(view(x), view(u), std::span<double>(jx.data(), jx.size()),
                     std::span<double>(ju.data(), ju.size()));
    // Central differences, h = 1e-6: truncation error O(h^2 |F'''|) and
    // rounding O(eps / h), both below 1e-8 for these maps.
    const double h = 1e-6;
    Eigen::VectorXd fp(ds), fm(ds);
    for (int c = 0; c < ds + du; ++c) {
      Eigen::VectorXd xp = x, xm = x, up = u, um = u;
      if (c < ds) {
        xp(c) += h;
        xm(c) -= h;
      } else {
        up(c - ds) += h;
        um(c - ds) -= h;
      }
      plant_->step(view(xp), view(up), std::span<double>(fp.data(), ds));
      plant_->step(view(xm), view(um), std::span<double>(fm.data(), ds));
      const Eigen::VectorXd fd = (fp - fm) / (2 * h);
      const Eigen::VectorXd analytic =
          c < ds ? Eigen::VectorXd(jx.col(c)) : Eigen::VectorXd(ju.col(c - ds));
      EXPECT_EIGEN_NEAR(analytic, fd, 1e-8);
    }
  }
}

TEST_P(Conformance, FixedPointsAreFixed) {
  const auto orbits = ngrc::find_periodic_orbits(*plant_, {});
  ASSERT_FALSE(orbits.empty());
  const Eigen::VectorXd u0 = Eigen::VectorXd::Zero(plant_->control_dim());
  for (const auto& o : orbits) {
    const Eigen::VectorXd x = o.points.row(0).transpose();
    Eigen::VectorXd fx(plant_->state_dim());
    plant_->step(view(x), view(u0), std::span<double>(fx.data(), fx.size()));
    EXPECT_LE((fx - x).norm(), 1e-12);
  }
}

TEST_P(Conformance, SameSeedGivesBitIdenticalTraining) {
  const auto a = ngrc::train_model(*plant_, options_);
  const auto b = ngrc::train_model(*plant_, options_);
  ASSERT_TRUE(a.ok()) << a.brief_report();
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(a.data.states, b.data.states);
  EXPECT_EQ(a.data.controls, b.data.controls);
  EXPECT_EQ(a.data.train.features, b.data.train.features);
  EXPECT_EQ(a.data.train.targets, b.data.train.targets);
  EXPECT_EQ(a.model->weights(), b.model->weights());
  auto other = options_;
  other.seed = 2025;
  EXPECT_NE(ngrc::train_model(*plant_, other).data.states, a.data.states);
}

TEST_P(Conformance, ExactlyRepresentableDynamicsAreLearnedExactly) {
  const auto r = ngrc::train_model(*plant_, options_);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  EXPECT_EQ(r.fit.rank, options_.features.total_dim());
  ASSERT_TRUE(r.test_rmse.has_value());
  EXPECT_LT(*r.test_rmse, 1e-12) << r.brief_report();
  // Fresh points (from the region, history held at the point; for delay taps
  // the held past must be consistent, so only k = 1 specs are checked here).
  const auto& spec = r.model->spec();
  if (spec.taps != 1) return;
  const ngrc::FeatureBuilder builder(spec);
  std::vector<double> lin(static_cast<std::size_t>(spec.linear_dim()));
  std::vector<double> o_x(static_cast<std::size_t>(spec.state_feature_dim()));
  std::vector<double> y_hat(static_cast<std::size_t>(spec.output_dim()));
  for (const auto& [x, u] : sample_points(50, 2)) {
    for (std::size_t q = 0; q < spec.observed.size(); ++q) lin[q] = x(spec.observed[q]);
    builder.state_features(lin, o_x);
    r.model->predict(o_x, view(u), y_hat);
    Eigen::VectorXd fx(plant_->state_dim());
    plant_->step(view(x), view(u), std::span<double>(fx.data(), fx.size()));
    for (int q = 0; q < spec.output_dim(); ++q) {
      EXPECT_NEAR(y_hat[static_cast<std::size_t>(q)], fx(spec.outputs[static_cast<std::size_t>(q)]),
                  1e-12);
    }
  }
}

TEST_P(Conformance, SavedModelReloadsToBitIdenticalPredictions) {
  const auto r = ngrc::train_model(*plant_, options_);
  ASSERT_TRUE(r.ok());
  const auto path =
      std::filesystem::path(testing::TempDir()) /
      ("ngrc_conformance_" + case_name({GetParam(), 0}) + "_" + std::to_string(getpid()) + ".json");
  r.model->save(path);
  const ngrc::Model loaded = ngrc::Model::load(path);
  std::filesystem::remove(path);
  EXPECT_EQ(loaded.spec(), r.model->spec());
  EXPECT_EQ(loaded.feature_names(), r.model->feature_names());
  EXPECT_EQ(loaded.weights(), r.model->weights()) << "weights are written round-trip exact";
  EXPECT_EQ(loaded.info().seed, r.model->info().seed);
  EXPECT_EQ(loaded.info().plant, r.model->info().plant);
  EXPECT_NO_THROW(loaded.check_compatible(*plant_));
  const auto& spec = loaded.spec();
  std::vector<double> o_x(static_cast<std::size_t>(spec.state_feature_dim()));
  std::vector<double> a(static_cast<std::size_t>(spec.output_dim()));
  std::vector<double> b(a.size());
  ngrc::Rng rng(3);
  for (int j = 0; j < 20; ++j) {
    for (auto& v : o_x) v = rng.normal();
    Eigen::VectorXd u(spec.control_dim);
    for (auto& v : u) v = rng.normal();
    r.model->predict(o_x, view(u), a);
    loaded.predict(o_x, view(u), b);
    EXPECT_EQ(a, b);
  }
}

TEST_P(Conformance, LearnedModelGivesEq10InClosedLoop) {
  const auto r = ngrc::train_model(*plant_, options_);
  ASSERT_TRUE(r.ok());
  const ngrc::Model& model = *r.model;
  const int d = model.spec().output_dim();
  // K = 0.6 I plus a small coupling when there are several outputs.
  Eigen::MatrixXd k = 0.6 * Eigen::MatrixXd::Identity(d, d);
  if (d > 1) k(0, 1) = 0.1;
  ngrc::Controller controller(model, k);
  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant_, model.spec(), 1);
  ngrc::ClosedLoopOptions o;
  o.steps = 60;
  o.history = ngrc::HistoryInit::warmup;  // a consistent delay line from any start
  const auto start = sample_points(1, 4).front().first;
  const auto res = ngrc::run_closed_loop(*plant_, model, controller, target, view(start), o);
  ASSERT_EQ(res.status, ngrc::RunStatus::ok);
  // With P = W_u W_u^+ (the identity when u reaches every output) the law
  // gives e_{i+1} = (I - P)(F(X_i) - Y_des,i+1) + P K e_i, so
  // P e_{i+1} = P K e_i; with P = I this is Eq. 10, e_i = K^i e_0.
  const Eigen::MatrixXd p = model.control_weights() * controller.control_pseudo_inverse();
  const bool full = (p - Eigen::MatrixXd::Identity(d, d)).cwiseAbs().maxCoeff() < 1e-12;
  EXPECT_EQ(full, model.spec().control_dim >= d) << "P =\n" << p;
  const Eigen::VectorXd e0 = (res.outputs.row(0) - res.desired.row(0)).transpose();
  Eigen::MatrixXd kpow = Eigen::MatrixXd::Identity(d, d);
  for (Eigen::Index i = 0; i < res.outputs.rows(); ++i) {
    const Eigen::VectorXd e = (res.outputs.row(i) - res.desired.row(i)).transpose();
    if (full) {
      EXPECT_EIGEN_NEAR(e, kpow * e0, 1e-11);
    } else if (i > 0) {
      const Eigen::VectorXd e_prev = (res.outputs.row(i - 1) - res.desired.row(i - 1)).transpose();
      EXPECT_EIGEN_NEAR(p * e, p * k * e_prev, 1e-11);
    }
    kpow = k * kpow;
  }
}

INSTANTIATE_TEST_SUITE_P(AllPlants, Conformance, testing::ValuesIn(all_cases()), case_name);

TEST(ConformanceCoverage, EveryRegisteredPlantHasCases) {
  const auto cases = all_cases();
  for (const auto& name : ngrc::plant_names()) {
    EXPECT_TRUE(
        std::any_of(cases.begin(), cases.end(), [&](const Case& c) { return c.plant == name; }))
        << "plant '" << name << "' has no exact feature specs in conformance_test.cpp: add them";
  }
  EXPECT_GE(ngrc::plant_names().size(), 2U);
}

}  // namespace
