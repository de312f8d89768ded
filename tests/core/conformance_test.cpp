// The conformance suite, driven by declaration: every registered plant
// (ngrc::plant_names()) states in PlantInfo::conformance which feature sets
// represent its map exactly, or the accuracy it reaches otherwise, and runs
// through the same checks. An expression plant (the Henon map given as
// equations) runs through them too.
//
// Every case:
//  - the Jacobian agrees with central finite differences;
//  - its fixed points satisfy F(x*) = x*;
//  - the same seed gives bit-identical training data and weights;
//  - a saved model reloads to bit-identical predictions.
// Exact cases (the span of the features contains F):
//  - the weights are learned to rounding at alpha = 0: the held-out one-step
//    error and the error at fresh points are below 1e-12;
//  - the closed loop of the learned model obeys e_{i+1} = K e_i (Eq. 10).
// Approximate cases (flows, maps without an exact set): the held-out one-step
// NRMSE is at most the declared one.
//
// A plant that declares neither fails ConformanceCoverage.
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

struct Case {
  std::string label;      // "<plant>_<exact|approximate><n>"
  ngrc::PlantSpec plant;  // what the plant is made from
  ngrc::FeatureSpec spec;
  bool exact = true;
  double nrmse_bound = 0.0;  // approximate cases: the declared held-out NRMSE
  int points = 0;            // declared training points (0: as many as the features need)
};

// The Henon map of the paper as equations (Eq. 15 with g = 1).
ngrc::PlantSpec henon_equations() {
  ngrc::PlantSpec spec;
  spec.equations = {"x = 1 - a*x^2 + y + u", "y = b*x"};
  spec.parameters = {{"a", 1.4}, {"b", 0.3}};
  return spec;
}

// A declared spec with the plant's dimensions and names filled in, so that a
// declaration may name only what it chooses (observed, outputs, terms, ...).
ngrc::FeatureSpec for_plant(ngrc::FeatureSpec spec, const ngrc::Plant& plant) {
  spec.state_dim = plant.state_dim();
  spec.control_dim = plant.control_dim();
  spec.state_names = plant.state_names();
  return spec;
}

bool declares_conformance(const ngrc::PlantConformance& c) {
  return !c.exact.empty() || c.approximate_nrmse.has_value();
}

void add_cases(const ngrc::PlantSpec& plant_spec, const std::string& label,
               const ngrc::PlantConformance& declared, std::vector<Case>& cases) {
  const auto plant = ngrc::make_plant(plant_spec);
  int n = 0;
  for (const auto& spec : declared.exact) {
    cases.push_back({label + "_exact" + std::to_string(n++), plant_spec, for_plant(spec, *plant),
                     true, 0.0, 0});
  }
  if (declared.approximate_nrmse) {
    cases.push_back({label + "_approximate", plant_spec,
                     for_plant(declared.approximate_features, *plant), false,
                     *declared.approximate_nrmse, declared.approximate_points});
  }
}

std::vector<Case> all_cases() {
  std::vector<Case> cases;
  for (const auto& name : ngrc::plant_names()) {
    ngrc::PlantSpec spec;
    spec.name = name;
    add_cases(spec, name, ngrc::plant_info(name).conformance, cases);
  }
  // The expression plant: the paper's features represent it exactly.
  const auto henon = ngrc::make_plant(henon_equations());
  ngrc::PlantConformance declared;
  declared.exact.push_back(ngrc::default_feature_spec(*henon));
  add_cases(henon_equations(), "henon_equations", declared, cases);
  return cases;
}

void PrintTo(const Case& c, std::ostream* os) {
  *os << c.label;
}

std::string case_name(const testing::TestParamInfo<Case>& info) {
  std::string n = info.param.label;
  std::replace_if(
      n.begin(), n.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)); }, '_');
  return n;
}

std::span<const double> view(const Eigen::VectorXd& v) {
  return {v.data(), static_cast<std::size_t>(v.size())};
}

class Conformance : public testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    plant_ = ngrc::make_plant(GetParam().plant);
    options_.features = GetParam().spec;
    // Exact cases need only more samples than features; sigma_u = 0.05 keeps
    // maps with a control on a narrow direction (henon-mimo) inside their
    // region, and exactness does not depend on it.
    options_.data.train_points =
        GetParam().points > 0 ? GetParam().points : options_.features.total_dim() + 3;
    options_.data.test_points = GetParam().exact ? 10 : 200;
    options_.data.sigma_u = 0.05;
    options_.seed = 2024;
  }

  // Points drawn from the plant's region, with a random control.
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

TEST_P(Conformance, JacobianAgreesWithCentralDifferences) {
  const int ds = plant_->state_dim();
  const int du = plant_->control_dim();
  for (const auto& [x, u] : sample_points(20, 1)) {
    Eigen::MatrixXd jx(ds, ds);
    Eigen::MatrixXd ju(ds, du);
    plant_->jacobian(view(x), view(u), std::span<double>(jx.data(), jx.size()),
                     std::span<double>(ju.data(), ju.size()));
    // Central differences with h = 1e-6 |z|: truncation h^2/6 |F'''| and
    // rounding eps |F| / h, both below 1e-8 (1 + |F| + |J|) for these plants
    // (F''' is zero for the quadratic maps and O(1) per unit time for the flows).
    Eigen::VectorXd fx(ds);
    plant_->step(view(x), view(u), std::span<double>(fx.data(), ds));
    Eigen::VectorXd fp(ds), fm(ds);
    for (int c = 0; c < ds + du; ++c) {
      Eigen::VectorXd xp = x, xm = x, up = u, um = u;
      const double z = c < ds ? x(c) : u(c - ds);
      const double h = 1e-6 * std::max(1.0, std::abs(z));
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
      const double scale = 1.0 + fx.cwiseAbs().maxCoeff() + analytic.cwiseAbs().maxCoeff();
      EXPECT_EIGEN_NEAR(analytic, fd, 1e-8 * scale);
    }
  }
}

TEST_P(Conformance, FixedPointsAreFixed) {
  const auto orbits = ngrc::find_periodic_orbits(*plant_, {});
  ASSERT_FALSE(orbits.empty()) << "no fixed point in the plant's region";
  const Eigen::VectorXd u0 = Eigen::VectorXd::Zero(plant_->control_dim());
  for (const auto& o : orbits) {
    const Eigen::VectorXd x = o.points.row(0).transpose();
    Eigen::VectorXd fx(plant_->state_dim());
    plant_->step(view(x), view(u0), std::span<double>(fx.data(), fx.size()));
    EXPECT_LE((fx - x).norm(), 1e-12 * (1.0 + x.norm()));
  }
}

TEST_P(Conformance, SameSeedGivesBitIdenticalTraining) {
  const auto a = ngrc::train_model(*plant_, options_);
  const auto b = ngrc::train_model(*plant_, options_);
  ASSERT_TRUE(a.ok()) << a.brief_report();
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(a.data.train.features, b.data.train.features);
  EXPECT_EQ(a.data.train.targets, b.data.train.targets);
  EXPECT_EQ(a.data.test.features, b.data.test.features);
  EXPECT_EQ(a.model->weights(), b.model->weights());
  auto other = options_;
  other.seed = 2025;
  EXPECT_NE(ngrc::train_model(*plant_, other).data.train.features, a.data.train.features);
}

TEST_P(Conformance, LearnsToTheDeclaredAccuracy) {
  const auto r = ngrc::train_model(*plant_, options_);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  ASSERT_TRUE(r.test_nrmse.has_value());
  if (!GetParam().exact) {
    EXPECT_LE(r.test_nrmse->pooled, GetParam().nrmse_bound) << r.brief_report();
    return;
  }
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
  std::vector<double> y(static_cast<std::size_t>(spec.output_dim()));
  std::vector<double> y_hat(y.size());
  for (const auto& [x, u] : sample_points(50, 2)) {
    for (std::size_t q = 0; q < spec.observed.size(); ++q) lin[q] = x(spec.observed[q]);
    for (std::size_t q = 0; q < spec.outputs.size(); ++q) y[q] = x(spec.outputs[q]);
    builder.state_features(lin, o_x);
    r.model->predict_next(o_x, view(u), y, y_hat);
    Eigen::VectorXd fx(plant_->state_dim());
    plant_->step(view(x), view(u), std::span<double>(fx.data(), fx.size()));
    for (std::size_t q = 0; q < spec.outputs.size(); ++q) {
      EXPECT_NEAR(y_hat[q], fx(spec.outputs[q]), 1e-12);
    }
  }
}

TEST_P(Conformance, SavedModelReloadsToBitIdenticalPredictions) {
  const auto r = ngrc::train_model(*plant_, options_);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  const auto path =
      std::filesystem::path(testing::TempDir()) /
      ("ngrc_conformance_" + case_name({GetParam(), 0}) + "_" + std::to_string(getpid()) + ".json");
  r.model->save(path);
  const ngrc::Model loaded = ngrc::Model::load(path);
  std::filesystem::remove(path);
  EXPECT_EQ(loaded.spec(), r.model->spec());
  EXPECT_EQ(loaded.feature_names(), r.model->feature_names());
  EXPECT_EQ(loaded.weights(), r.model->weights()) << "weights are written round-trip exact";
  EXPECT_EQ(loaded.info().plant, r.model->info().plant);
  EXPECT_NO_THROW(loaded.check_compatible(*plant_));
  // The recorded plant rebuilds one that steps identically.
  const auto rebuilt = ngrc::make_plant(loaded.info().plant);
  const auto& spec = loaded.spec();
  for (const auto& [x, u] : sample_points(5, 5)) {
    Eigen::VectorXd a(plant_->state_dim()), b(plant_->state_dim());
    plant_->step(view(x), view(u), std::span<double>(a.data(), a.size()));
    rebuilt->step(view(x), view(u), std::span<double>(b.data(), b.size()));
    EXPECT_EQ(a, b);
  }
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
  if (!GetParam().exact) GTEST_SKIP() << "Eq. 10 holds exactly only for an exact model";
  const auto r = ngrc::train_model(*plant_, options_);
  ASSERT_TRUE(r.ok()) << r.brief_report();
  const ngrc::Model& model = *r.model;
  const int d = model.spec().output_dim();
  // K = 0.6 I plus a small coupling when there are several outputs.
  Eigen::MatrixXd k = 0.6 * Eigen::MatrixXd::Identity(d, d);
  if (d > 1) k(0, 1) = 0.1;
  ngrc::Controller controller(model, k);
  // The target is the fixed point nearest the centre of the plant's region:
  // with fewer controls than components the uncontrolled ones follow their
  // own dynamics there, and at a far fixed point (Tinkerbell's (1.03, -1.32))
  // they may diverge while the controlled output still obeys Eq. 10.
  const auto orbits = ngrc::find_periodic_orbits(*plant_, {});
  ASSERT_FALSE(orbits.empty());
  const ngrc::Region region = plant_->sampling_region();
  Eigen::VectorXd centre(plant_->state_dim());
  for (int k = 0; k < plant_->state_dim(); ++k) {
    centre(k) = 0.5 * (region.lower()[static_cast<std::size_t>(k)] +
                       region.upper()[static_cast<std::size_t>(k)]);
  }
  int nearest = 0;
  for (std::size_t j = 1; j < orbits.size(); ++j) {
    if ((orbits[j].points.row(0).transpose() - centre).norm() <
        (orbits[static_cast<std::size_t>(nearest)].points.row(0).transpose() - centre).norm()) {
      nearest = static_cast<int>(j);
    }
  }
  const auto target = ngrc::DesiredTrajectory::fixed_point(*plant_, model.spec(), nearest + 1);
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

TEST(ConformanceCoverage, EveryRegisteredPlantDeclaresItsConformance) {
  for (const auto& name : ngrc::plant_names()) {
    EXPECT_TRUE(declares_conformance(ngrc::plant_info(name).conformance))
        << "plant '" << name
        << "' declares neither exact feature sets nor an approximate NRMSE in its "
           "PlantInfo::conformance";
  }
  const auto cases = all_cases();
  for (const char* kind : {"henon", "logistic", "lozi", "lorenz63", "double_scroll", "rossler"}) {
    EXPECT_TRUE(std::any_of(cases.begin(), cases.end(), [&](const Case& c) {
      return c.plant.name == kind;
    })) << kind;
  }
}

// A plant registered without a declaration is what the coverage test refuses.
class Undeclared final : public ngrc::PlantBase<Undeclared> {
 public:
  static ngrc::PlantInfo describe() {
    ngrc::PlantInfo info;
    info.name = "conformance-test-undeclared";
    info.summary = "x' = x / 2 + u";
    info.states = {"x"};
    info.controls = {"u"};
    info.region = ngrc::Region::box({-1.0}, {1.0});
    return info;
  }
  explicit Undeclared(const ngrc::ParameterMap& p) : PlantBase(describe(), p) {}
  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept override {
    next[0] = 0.5 * x[0] + u[0];
  }
};

TEST(ConformanceCoverage, AnUndeclaredPlantIsDetected) {
  EXPECT_FALSE(declares_conformance(Undeclared::describe().conformance));
  ngrc::PlantConformance declared;
  declared.approximate_nrmse = 0.1;
  EXPECT_TRUE(declares_conformance(declared));
}

}  // namespace
