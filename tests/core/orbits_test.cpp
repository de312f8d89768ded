// Periodic orbits of the uncontrolled Henon map (orbits.hpp). Reference
// values: the paper's Fig. 2 caption (5 digits) and closed forms:
//  - fixed points solve a x^2 + (1 - b) x - 1 = 0, y = b x; the Jacobian
//    [[-2 a x, 1], [b, 0]] has eigenvalues -a x +- sqrt(a^2 x^2 + b);
//  - the period-2 orbit has x0 + x1 = (1 - b)/a and
//    x0^2 + x1^2 = (2 - (1 - b)^2/a)/a, with y_j = b x_{1-j};
//  - det DF = -b, so the multipliers of a period-n orbit multiply to (-b)^n.
#include "ngrc/core/orbits.hpp"

#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <complex>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "test_helpers.hpp"

namespace {

constexpr double kA = 1.4;
constexpr double kB = 0.3;

Eigen::Vector2d henon(const Eigen::Vector2d& p) {
  return {1.0 - kA * p(0) * p(0) + p(1), kB * p(0)};
}

Eigen::Vector2d henon_n(Eigen::Vector2d p, int n) {
  for (int j = 0; j < n; ++j) p = henon(p);
  return p;
}

Eigen::Matrix2d jacobian(const Eigen::Vector2d& p) {
  Eigen::Matrix2d j;
  j << -2.0 * kA * p(0), 1.0, kB, 0.0;
  return j;
}

// Eigenvalues of a real 2x2 matrix from its trace and determinant.
std::array<std::complex<double>, 2> eig2(const Eigen::Matrix2d& m) {
  const double tr = m.trace();
  const double det = m.determinant();
  const std::complex<double> d = std::sqrt(std::complex<double>(tr * tr / 4.0 - det));
  return {tr / 2.0 + d, tr / 2.0 - d};
}

// Compares multiplier sets (as sets: either order) to a tolerance.
void expect_same_multipliers(const std::vector<std::complex<double>>& got,
                             std::array<std::complex<double>, 2> want, double tol) {
  ASSERT_EQ(got.size(), 2U);
  if (std::abs(got[0] - want[0]) > std::abs(got[0] - want[1])) std::swap(want[0], want[1]);
  EXPECT_LE(std::abs(got[0] - want[0]), tol) << got[0] << " vs " << want[0];
  EXPECT_LE(std::abs(got[1] - want[1]), tol) << got[1] << " vs " << want[1];
  EXPECT_GE(std::abs(got[0]), std::abs(got[1])) << "largest modulus first";
}

std::vector<ngrc::PeriodicOrbit> orbits_of_period(int n) {
  static const ngrc::HenonMap plant({}, false);
  ngrc::OrbitOptions options;
  options.period = n;
  return ngrc::find_periodic_orbits(plant, options);
}

// ---- error paths ----------------------------------------------------------------

TEST(OrbitOptions, ValidateNamesTheField) {
  const ngrc::HenonMap plant({}, false);
  auto expect_bad = [&](auto mutate, const std::string& fragment) {
    ngrc::OrbitOptions o;
    mutate(o);
    try {
      (void)ngrc::find_periodic_orbits(plant, o);
      ADD_FAILURE() << "expected InputError mentioning " << fragment;
    } catch (const ngrc::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_bad([](auto& o) { o.period = 0; }, "period must be in 1..64, got 0");
  expect_bad([](auto& o) { o.period = 65; }, "period must be in 1..64, got 65");
  expect_bad([](auto& o) { o.starts = 0; }, "starts must be in 1..1000000, got 0");
  // Regression: starts had no upper bound (2147483647 ran for minutes).
  expect_bad([](auto& o) { o.starts = 2147483647; },
             "starts must be in 1..1000000, got 2147483647");
  expect_bad([](auto& o) { o.starts = ngrc::kMaxOrbitStarts + 1; }, "starts must be in 1..");
  expect_bad([](auto& o) { o.max_iterations = 0; }, "max_iterations must be in 1..10000, got 0");
  expect_bad([](auto& o) { o.max_iterations = 10001; }, "max_iterations must be in 1..10000");
  expect_bad([](auto& o) { o.tolerance = 0.0; }, "tolerance must be finite and > 0");
  expect_bad([](auto& o) { o.tolerance = std::nan(""); }, "tolerance must be finite and > 0");
  expect_bad([](auto& o) { o.distinct = -1.0; }, "distinct must be finite and > 0");
  expect_bad([](auto& o) { o.box_margin = -0.1; }, "box_margin must be finite and >= 0");
  expect_bad([](auto& o) { o.box_margin = std::nan(""); }, "box_margin must be finite and >= 0");
  expect_bad([](auto& o) { o.box_margin = INFINITY; }, "box_margin must be finite and >= 0");
  // The box override: both or neither, one value per state component, lower < upper.
  expect_bad(
      [](auto& o) {
        o.box_lower = {0.0, 0.0};
      },
      "box_lower and box_upper need 2 value(s) each (the state of plant 'henon'), got 2 "
      "and 0");
  expect_bad(
      [](auto& o) {
        o.box_lower = {0.0};
        o.box_upper = {1.0};
      },
      "got 1 and 1");
  expect_bad(
      [](auto& o) {
        o.box_lower = {0.0, 1.0};
        o.box_upper = {1.0, 1.0};
      },
      "box component 2 must be finite with lower < upper, got lower 1 and upper 1");
  expect_bad(
      [](auto& o) {
        o.box_lower = {std::nan(""), 0.0};
        o.box_upper = {1.0, 1.0};
      },
      "box component 1 must be finite with lower < upper, got lower nan");
}

// The box override moves the Newton starts: a small box around P_U2 with no
// margin finds P_U2 only (with few starts), the default box finds both, and
// the box (margin included) is what search_box() reports.
TEST(OrbitOptions, BoxOverrideChangesWhereNewtonStarts) {
  const ngrc::HenonMap plant({}, false);
  ngrc::OrbitOptions o;
  o.starts = 16;
  EXPECT_EQ(ngrc::find_periodic_orbits(plant, o).size(), 2U);
  const auto [dlo, dhi] = o.search_box(plant);
  const ngrc::Region region = plant.sampling_region();
  EXPECT_DOUBLE_EQ(dlo[0], region.lower()[0] - 0.5 * (region.upper()[0] - region.lower()[0]));
  o.box_lower = {-1.2, -0.4};
  o.box_upper = {-1.0, -0.3};
  o.box_margin = 0.0;
  const auto [lo, hi] = o.search_box(plant);
  EXPECT_EQ(lo, o.box_lower);
  EXPECT_EQ(hi, o.box_upper);
  const auto near_u2 = ngrc::find_periodic_orbits(plant, o);
  ASSERT_EQ(near_u2.size(), 1U);
  EXPECT_NEAR(near_u2[0].points(0, 0), -1.13135447708950, 1e-12);
  o.box_margin = 1.0;  // [-1.4, -0.8] x [-0.5, -0.2]
  const auto [wlo, whi] = o.search_box(plant);
  EXPECT_DOUBLE_EQ(wlo[0], -1.4);
  EXPECT_DOUBLE_EQ(whi[1], -0.2);
}

// ---- fixed points -----------------------------------------------------------------

TEST(HenonOrbits, FixedPointsMatchThePaperAndTheClosedForm) {
  const auto orbits = orbits_of_period(1);
  ASSERT_EQ(orbits.size(), 2U);
  const double disc = std::sqrt((1 - kB) * (1 - kB) + 4 * kA);
  const std::array<double, 2> x_star{(-(1 - kB) + disc) / (2 * kA), (-(1 - kB) - disc) / (2 * kA)};
  // Paper, Fig. 2: P_U1 = (+0.63135, +0.18941), P_U2 = (-1.13135, -0.33941).
  const std::array<Eigen::Vector2d, 2> paper{Eigen::Vector2d(0.63135, 0.18941),
                                             Eigen::Vector2d(-1.13135, -0.33941)};
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& o = orbits[k];
    EXPECT_EQ(o.period, 1);
    ASSERT_EQ(o.points.rows(), 1);
    const Eigen::Vector2d p = o.points.row(0).transpose();
    EXPECT_EIGEN_NEAR(p, paper[k], 5e-6);
    EXPECT_EIGEN_NEAR(p, Eigen::Vector2d(x_star[k], kB * x_star[k]), 1e-14);
    EXPECT_LE((henon(p) - p).norm(), 1e-12);
    EXPECT_LE(o.residual, 1e-12);
    // Multipliers: eigenvalues of the Jacobian, -a x +- sqrt(a^2 x^2 + b).
    const double r = std::sqrt(kA * kA * x_star[k] * x_star[k] + kB);
    expect_same_multipliers(o.multipliers, {-kA * x_star[k] + r, -kA * x_star[k] - r}, 1e-12);
    EXPECT_NEAR((o.multipliers[0] * o.multipliers[1]).real(), -kB, 1e-14);
    EXPECT_FALSE(o.stable()) << "both Henon fixed points are saddles";
  }
}

// ---- period 2 ------------------------------------------------------------------------

TEST(HenonOrbits, PeriodTwoMatchesTheClosedFormAndExcludesFixedPoints) {
  const auto orbits = orbits_of_period(2);
  ASSERT_EQ(orbits.size(), 1U) << "the Henon map at (1.4, 0.3) has one period-2 orbit";
  const double s = (1 - kB) / kA;
  const double q = (2 - (1 - kB) * s) / kA;
  const double prod = (s * s - q) / 2.0;
  const double x_hi = (s + std::sqrt(s * s - 4 * prod)) / 2.0;
  const double x_lo = (s - std::sqrt(s * s - 4 * prod)) / 2.0;
  // Ordering: the first point has the smallest y = b * (the other x).
  const Eigen::Matrix2d expected{{x_hi, kB * x_lo}, {x_lo, kB * x_hi}};
  EXPECT_EIGEN_NEAR(orbits[0].points, expected, 1e-13);
  for (int j = 0; j < 2; ++j) {
    const Eigen::Vector2d p = orbits[0].points.row(j).transpose();
    EXPECT_LE((henon_n(p, 2) - p).norm(), 1e-12);
  }
}

// ---- period 4 (Fig. 2: P1 -> P2 -> P3 -> P4) -----------------------------------------

TEST(HenonOrbits, PeriodFourIsThePapersOrbitInOrder) {
  const auto orbits = orbits_of_period(4);
  ASSERT_EQ(orbits.size(), 1U) << "the Henon map at (1.4, 0.3) has one period-4 orbit";
  const auto& o = orbits[0];
  ASSERT_EQ(o.period, 4);
  ASSERT_EQ(o.points.rows(), 4);
  const Eigen::Matrix<double, 4, 2> paper{
      {0.638194, -0.21203}, {0.217762, 0.191458}, {1.12507, 0.0653285}, {-0.706767, 0.337521}};
  EXPECT_EIGEN_NEAR(o.points, paper, 5e-6);
  for (int j = 0; j < 4; ++j) {
    const Eigen::Vector2d p = o.points.row(j).transpose();
    EXPECT_LE((henon_n(p, 4) - p).norm(), 1e-12) << "point " << j + 1;
    // The points follow the map: F(P_j) = P_{j+1}.
    const Eigen::Vector2d next = o.points.row((j + 1) % 4).transpose();
    EXPECT_LE((henon(p) - next).norm(), 1e-12) << "F(P" << j + 1 << ") = P" << (j + 1) % 4 + 1;
    // No point repeats earlier: the minimal period is 4.
    for (int m = 1; m < 4; ++m) EXPECT_GT((henon_n(p, m) - p).norm(), 1e-3);
  }
  EXPECT_LE(o.residual, 1e-12);
}

TEST(HenonOrbits, PeriodFourMultipliersAreEigenvaluesOfTheJacobianProduct) {
  const auto o = orbits_of_period(4).at(0);
  // D(F^4) at P1 = J(P4) J(P3) J(P2) J(P1).
  Eigen::Matrix2d product = Eigen::Matrix2d::Identity();
  for (int j = 0; j < 4; ++j) product = jacobian(o.points.row(j).transpose()) * product;
  expect_same_multipliers(o.multipliers, eig2(product), 1e-10);
  // det D(F^4) = (-b)^4.
  const std::complex<double> det = o.multipliers[0] * o.multipliers[1];
  EXPECT_NEAR(det.real(), std::pow(kB, 4), 1e-13);
  EXPECT_NEAR(det.imag(), 0.0, 1e-13);
  // The multipliers do not depend on which point of the orbit one starts at:
  // J(P1) J(P4) J(P3) J(P2) is similar to the product above.
  Eigen::Matrix2d rotated = Eigen::Matrix2d::Identity();
  for (int j = 1; j <= 4; ++j) rotated = jacobian(o.points.row(j % 4).transpose()) * rotated;
  expect_same_multipliers(o.multipliers, eig2(rotated), 1e-10);
  EXPECT_FALSE(o.stable());
}

TEST(HenonOrbits, OrderIsDeterministicAndIndependentOfTheNumberOfStarts) {
  const ngrc::HenonMap plant({}, false);
  for (int period : {1, 2, 4}) {
    ngrc::OrbitOptions a;
    a.period = period;
    const auto first = ngrc::find_periodic_orbits(plant, a);
    const auto again = ngrc::find_periodic_orbits(plant, a);
    ngrc::OrbitOptions b = a;
    b.starts = 4096;
    const auto more = ngrc::find_periodic_orbits(plant, b);
    ASSERT_EQ(first.size(), again.size());
    ASSERT_EQ(first.size(), more.size());
    for (std::size_t k = 0; k < first.size(); ++k) {
      EXPECT_EQ(first[k].points, again[k].points) << "bit-identical on a rerun";
      EXPECT_EQ(first[k].multipliers, again[k].multipliers);
      EXPECT_EIGEN_NEAR(first[k].points, more[k].points, 1e-12);
    }
  }
}

TEST(HenonOrbits, OtherParametersMoveTheFixedPoints) {
  // a = 1.2, b = 0.2: the closed form again.
  const auto plant = ngrc::make_plant("henon", {{"a", 1.2}, {"b", 0.2}});
  ngrc::OrbitOptions o;
  const auto orbits = ngrc::find_periodic_orbits(*plant, o);
  ASSERT_EQ(orbits.size(), 2U);
  const double disc = std::sqrt(0.8 * 0.8 + 4 * 1.2);
  EXPECT_NEAR(orbits[0].points(0, 0), (-0.8 + disc) / 2.4, 1e-13);
  EXPECT_NEAR(orbits[1].points(0, 0), (-0.8 - disc) / 2.4, 1e-13);
  EXPECT_NEAR(orbits[1].points(0, 1), 0.2 * (-0.8 - disc) / 2.4, 1e-13);
}

}  // namespace

namespace {

// A linear contraction F(x) = x / 2 in R^d that records where Newton starts
// (the first Jacobian evaluation of every start is at the start itself).
class RecordingContraction final : public ngrc::Plant {
 public:
  explicit RecordingContraction(int d) : d_(d) {}
  mutable std::vector<std::vector<double>> jacobian_points;
  [[nodiscard]] std::unique_ptr<Plant> clone() const override {
    return std::make_unique<RecordingContraction>(d_);
  }
  [[nodiscard]] std::string_view name() const override { return "contraction"; }
  [[nodiscard]] int state_dim() const override { return d_; }
  [[nodiscard]] int control_dim() const override { return 1; }
  [[nodiscard]] std::vector<std::string> state_names() const override {
    std::vector<std::string> n;
    for (int k = 0; k < d_; ++k) n.push_back("x" + std::to_string(k));
    return n;
  }
  [[nodiscard]] std::vector<ngrc::PlantParameter> parameters() const override { return {}; }
  [[nodiscard]] const ngrc::PlantInfo& info() const override { return info_; }
  void step(std::span<const double> x, std::span<const double>,
            std::span<double> next) const noexcept override {
    for (int k = 0; k < d_; ++k)
      next[static_cast<std::size_t>(k)] = 0.5 * x[static_cast<std::size_t>(k)];
  }
  void jacobian(std::span<const double> x, std::span<const double>, std::span<double> d_state,
                std::span<double> d_control) const override {
    jacobian_points.emplace_back(x.begin(), x.end());
    std::fill(d_state.begin(), d_state.end(), 0.0);
    for (int k = 0; k < d_; ++k) d_state[static_cast<std::size_t>(k * d_ + k)] = 0.5;
    std::fill(d_control.begin(), d_control.end(), 0.0);
  }
  [[nodiscard]] ngrc::Region sampling_region() const override {
    return ngrc::Region::box(std::vector<double>(static_cast<std::size_t>(d_), -1.0),
                             std::vector<double>(static_cast<std::size_t>(d_), 1.0));
  }

 private:
  int d_;
  ngrc::PlantInfo info_{.name = "contraction"};
};

// A catalog searches each period once, on its first request, and answers
// as find_orbit does: the contraction's Jacobian calls count its searches.
// Its one fixed point is 0, and it has no orbit of period 2; the errors come
// from the period's one search, not from a new one.
TEST(OrbitCatalog, SearchesEachPeriodOnceAndAnswersAsFindOrbit) {
  const RecordingContraction plant(2);
  ngrc::OrbitCatalog orbits(plant);
  EXPECT_EQ(&orbits.plant(), &plant);
  EXPECT_EQ(plant.jacobian_points.size(), 0U);  // nothing searched before a request
  const ngrc::PeriodicOrbit& zero = orbits.orbit(1, 1);
  EXPECT_EQ(zero.points, Eigen::MatrixXd::Zero(1, 2));
  const std::size_t one_search = plant.jacobian_points.size();
  EXPECT_GT(one_search, 0U);
  EXPECT_EQ(&orbits.orbit(1, 1), &zero);
  const auto expect_error = [&](int period, int number, const std::string& message) {
    try {
      (void)orbits.orbit(period, number);
      ADD_FAILURE() << "orbit(" << period << ", " << number << ") was found";
    } catch (const ngrc::InputError& e) {
      EXPECT_EQ(e.what(), message);
    }
  };
  expect_error(1, 2, "plant 'contraction' has 1 fixed point(s) of period 1, asked for number 2");
  EXPECT_EQ(plant.jacobian_points.size(), one_search);
  expect_error(2, 1, "plant 'contraction' has 0 orbit(s) of period 2, asked for number 1");
  const std::size_t two_searches = plant.jacobian_points.size();
  EXPECT_GT(two_searches, one_search);
  expect_error(2, 1, "plant 'contraction' has 0 orbit(s) of period 2, asked for number 1");
  EXPECT_EQ(plant.jacobian_points.size(), two_searches);
  expect_error(0, 1, "period must be in 1..64, got 0");

  // The Henon map's orbits, bit for bit those of find_orbit.
  const ngrc::HenonMap henon({}, false);
  ngrc::OrbitCatalog henon_orbits(henon);
  for (const auto [period, number] : {std::pair{1, 2}, {1, 1}, {4, 1}, {2, 1}}) {
    const ngrc::PeriodicOrbit expected = ngrc::find_orbit(henon, period, number);
    const ngrc::PeriodicOrbit& got = henon_orbits.orbit(period, number);
    EXPECT_EQ(got.period, expected.period);
    EXPECT_EQ(got.points, expected.points);
    EXPECT_EQ(got.multipliers, expected.multipliers);
    EXPECT_EQ(got.residual, expected.residual);
  }
}

// Every Newton start lies in the override box (margin 0), none in the
// plant's own region [-1, 1]^2.
TEST(OrbitSearch, StartsLieInTheOverrideBox) {
  const RecordingContraction plant(2);
  ngrc::OrbitOptions o;
  o.starts = 50;
  o.box_lower = {2.0, 3.0};
  o.box_upper = {4.0, 5.0};
  o.box_margin = 0.0;
  const auto orbits = ngrc::find_periodic_orbits(plant, o);
  ASSERT_EQ(orbits.size(), 1U);
  int starts = 0;
  for (const auto& p : plant.jacobian_points) {
    if (std::abs(p[0]) < 1e-9 && std::abs(p[1]) < 1e-9) continue;  // after a Newton step
    ++starts;
    EXPECT_GE(p[0], 2.0);
    EXPECT_LE(p[0], 4.0);
    EXPECT_GE(p[1], 3.0);
    EXPECT_LE(p[1], 5.0);
  }
  EXPECT_EQ(starts, 50);
}

// Regression: the Halton bases were kPrimes[k % 16], so in 17 dimensions
// components 0 and 16 shared base 2 and every starting point had x0 == x16.
TEST(OrbitSearch, EveryComponentHasItsOwnHaltonBase) {
  const RecordingContraction plant(20);
  ngrc::OrbitOptions o;
  o.starts = 64;
  const auto orbits = ngrc::find_periodic_orbits(plant, o);
  ASSERT_EQ(orbits.size(), 1U);  // the fixed point 0
  EXPECT_LE(orbits[0].points.cwiseAbs().maxCoeff(), 1e-12);
  // The first Jacobian call of each start is at the start: collect them.
  std::vector<std::vector<double>> starts;
  for (const auto& p : plant.jacobian_points) {
    if (starts.empty() || std::abs(p[0]) > 1e-9) starts.push_back(p);
  }
  ASSERT_GE(starts.size(), 32U);
  for (int a = 0; a < 20; ++a) {
    for (int b = a + 1; b < 20; ++b) {
      int same = 0;
      for (const auto& s : starts)
        same += s[static_cast<std::size_t>(a)] == s[static_cast<std::size_t>(b)];
      EXPECT_LT(same, static_cast<int>(starts.size()) / 2) << "components " << a << " and " << b;
    }
  }
}

}  // namespace
