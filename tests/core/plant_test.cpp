// Plants (plant.hpp): the parameter table of PlantBase, the run-time registry,
// the default central-difference Jacobian, the Henon map of Eq. 16-17 and its
// MIMO variant, and advance() with process noise.
#include "ngrc/core/plant.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::InputError;

// A test-local plant, registered at run time: x' = c x^3 + y + u, y' = n x,
// with an integer parameter n in [1, 10].
class CubicMap final : public ngrc::PlantBase<CubicMap> {
 public:
  static ngrc::PlantInfo describe() {
    ngrc::PlantInfo i{.name = "test-cubic",
                      .summary = "x' = c x^3 + y + u,  y' = n x",
                      .reference = "plant_test.cpp",
                      .states = {"x", "y"},
                      .controls = {"u"},
                      .control_note = "u on x",
                      .parameters = {{"c", -1.0, "cubic coefficient"},
                                     {"n", 2.0, "an integer gain", 1.0, 10.0, true}},
                      .region = ngrc::Region::box({-1.0, -1.0}, {1.0, 1.0})};
    return i;
  }
  explicit CubicMap(const ngrc::ParameterMap& overrides) : PlantBase(describe(), overrides) {}
  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept override {
    next[0] = parameter(0) * x[0] * x[0] * x[0] + x[1] + u[0];
    next[1] = parameter(1) * x[0];
  }
};

void register_cubic_once() {
  static std::once_flag once;
  std::call_once(once, [] { ngrc::register_plant<CubicMap>(); });
}

// ---- parameter table ----------------------------------------------------------

TEST(PlantParameters, OverridesAreValidatedAndNamePlantParameterAndValue) {
  register_cubic_once();
  const auto p = ngrc::make_plant("test-cubic", {{"n", 3.0}});
  EXPECT_EQ(ngrc::parameter_value(*p, "c"), -1.0);
  EXPECT_EQ(ngrc::parameter_value(*p, "n"), 3.0);
  expect_input_error(
      [] {
        (void)ngrc::make_plant("test-cubic", {{"q", 1.0}});
      },
      "plant test-cubic: no parameter 'q' (c, n)");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("test-cubic", {{"n", 11.0}});
      },
      "plant test-cubic: parameter 'n' must be in [1, 10], got 11");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("test-cubic", {{"n", 0.5}});
      },
      "parameter 'n' must be in [1, 10], got 0.5");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("test-cubic", {{"n", 2.5}});
      },
      "plant test-cubic: parameter 'n' must be an integer, got 2.5");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("test-cubic", {{"c", std::nan("")}});
      },
      "plant test-cubic: parameter 'c' must be finite, got nan");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("test-cubic", {{"c", -std::numeric_limits<double>::infinity()}});
      },
      "parameter 'c' must be finite, got -inf");
  // A built-in's range: the logistic map keeps [0, 1] invariant for r in [0, 4].
  expect_input_error(
      [] {
        (void)ngrc::make_plant("logistic", {{"r", 4.5}});
      },
      "plant logistic: parameter 'r' must be in [0, 4], got 4.5");
}

TEST(PlantParameters, HenonKeepsItsNamesAndRefusesNonFiniteValues) {
  expect_input_error(
      [] {
        (void)ngrc::make_plant("henon", {{"c", 1.0}});
      },
      "plant henon: no parameter 'c' (a, b, g)");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("henon", {{"h", 1.0}});
      },
      "no parameter 'h' (a, b, g)");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("henon-mimo", {{"z", 1.0}});
      },
      "plant henon-mimo: no parameter 'z' (a, b, g, h)");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("henon", {{"a", std::nan("")}});
      },
      "plant henon: parameter 'a' must be finite");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("henon-mimo", {{"h", INFINITY}});
      },
      "parameter 'h' must be finite, got inf");
  EXPECT_THROW((ngrc::HenonMap({std::nan(""), 0.3, 1.0, 1.0}, false)), InputError);
}

TEST(PlantParameters, AnInconsistentTableIsAProgrammingError) {
  ngrc::PlantInfo info = CubicMap::describe();
  info.parameters[1].default_value = 20.0;  // outside its own range
  struct Bad final : ngrc::PlantBase<Bad> {
    explicit Bad(ngrc::PlantInfo i) : PlantBase(std::move(i), {}) {}
    void step(std::span<const double>, std::span<const double>,
              std::span<double>) const noexcept override {}
  };
  EXPECT_THROW(Bad{info}, std::logic_error);
  info = CubicMap::describe();
  info.region = ngrc::Region::box({0.0}, {1.0});  // one component for a 2-d state
  EXPECT_THROW(Bad{info}, std::logic_error);
  info = CubicMap::describe();
  info.parameters.push_back(info.parameters[0]);  // 'c' twice
  EXPECT_THROW(Bad{info}, std::logic_error);
}

TEST(PlantParameters, InfoListsTheTableAndSpecRebuildsThePlant) {
  const auto p = ngrc::make_plant("lozi", {{"a", 1.5}});
  const ngrc::PlantInfo& info = p->info();
  EXPECT_EQ(info.name, "lozi");
  ASSERT_EQ(info.parameters.size(), 2U);
  EXPECT_EQ(info.parameters[0].name, "a");
  EXPECT_EQ(info.parameters[0].default_value, 1.7) << "the info holds the defaults";
  EXPECT_EQ(p->parameters()[0].value, 1.5) << "parameters() holds the values";
  const ngrc::PlantSpec spec = p->spec();
  EXPECT_EQ(spec.name, "lozi");
  EXPECT_EQ(spec.parameters, (ngrc::ParameterMap{{"a", 1.5}, {"b", 0.5}}));
  const auto q = ngrc::make_plant(spec);
  EXPECT_EQ(q->name(), "lozi");
  EXPECT_EQ(ngrc::parameter_value(*q, "a"), 1.5);
  const auto c = p->clone();
  EXPECT_EQ(ngrc::parameter_value(*c, "a"), 1.5);
  EXPECT_EQ(&c->info(), &p->info()) << "clones share the description";
}

// ---- registry -----------------------------------------------------------------

TEST(PlantRegistry, ListsTheBuiltInsSorted) {
  const auto names = ngrc::plant_names();
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  for (const char* n : {"henon", "henon-mimo", "logistic", "lozi", "ikeda", "tinkerbell"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  for (const auto& n : names) {
    const auto p = ngrc::make_plant(n);
    EXPECT_EQ(p->name(), n);
    EXPECT_EQ(ngrc::plant_info(n).name, n);
    EXPECT_EQ(p->state_names(), p->info().states);
    EXPECT_EQ(p->control_dim(), static_cast<int>(p->info().controls.size()));
  }
}

TEST(PlantRegistry, APlantRegisteredAtRunTimeIsMadeByNameAndListed) {
  register_cubic_once();
  const auto names = ngrc::plant_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "test-cubic"), names.end());
  const auto p = ngrc::make_plant("test-cubic", {{"c", 0.5}});
  const std::array<double, 2> x{2.0, 0.25};
  const std::array<double, 1> u{0.125};
  std::array<double, 2> next{};
  p->step(x, u, next);
  EXPECT_EQ(next[0], 0.5 * 8.0 + 0.25 + 0.125);
  EXPECT_EQ(next[1], 4.0);
  EXPECT_EQ(ngrc::plant_info("test-cubic").summary, "x' = c x^3 + y + u,  y' = n x");
}

TEST(PlantRegistry, DuplicateNamesAreRefused) {
  register_cubic_once();
  EXPECT_THROW(ngrc::register_plant<CubicMap>(), std::logic_error);
  ngrc::PlantInfo henon = ngrc::HenonMap::describe();
  try {
    ngrc::register_plant(
        henon, [](const ngrc::ParameterMap& m) { return std::make_unique<ngrc::HenonMap>(m); });
    ADD_FAILURE() << "a second 'henon' was registered";
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("'henon' is already registered"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(ngrc::register_plant(ngrc::PlantInfo{}, nullptr), std::logic_error);
}

TEST(PlantRegistry, UnknownNamesListTheKnownOnes) {
  std::string known;  // every registered plant, sorted
  for (const auto& n : ngrc::plant_names()) known += (known.empty() ? "" : ", ") + n;
  EXPECT_NE(known.find("henon, henon-mimo, ikeda, logistic"), std::string::npos) << known;
  expect_input_error([] { (void)ngrc::make_plant("nope"); },
                     "unknown plant 'nope' (known: " + known + ")");
  expect_input_error([] { (void)ngrc::make_plant(""); }, "unknown plant ''");
  expect_input_error([] { (void)ngrc::plant_info("nope"); }, "(known: " + known + ")");
  ngrc::PlantSpec both;
  both.name = "henon";
  both.equations = {"x = x + u"};
  expect_input_error([&] { (void)ngrc::make_plant(both); }, "a plant name or equations, not both");
}

TEST(PlantRegistry, IsSafeToUseFromManyThreads) {
  std::vector<std::thread> threads;
  std::array<int, 4> made{};
  for (std::size_t t = 0; t < made.size(); ++t) {
    threads.emplace_back([&made, t] {
      for (int j = 0; j < 200; ++j) {
        for (const auto& n : ngrc::plant_names()) made[t] += ngrc::make_plant(n)->state_dim() > 0;
      }
    });
  }
  for (auto& t : threads) t.join();
  for (int m : made) EXPECT_GE(m, 200 * 6) << "every listed plant was made";
}

// ---- default Jacobian ---------------------------------------------------------

// Henon is quadratic, so the central difference has no truncation error: what
// is left is rounding, about eps |F| / h with h = cbrt(eps) max(1, |x|), i.e.
// below 2.2e-16 * 3 / 6.1e-6 = 1.1e-10 on the trapping region. 1e-9 leaves a
// margin; a one-sided difference (error h |F''| / 2 = 1.2 a h ~ 1e-5) fails.
TEST(DefaultJacobian, MatchesHenonsAnalyticJacobianToRounding) {
  for (const bool mimo : {false, true}) {
    const ngrc::HenonMap plant({1.4, 0.3, 0.7, 1.3}, mimo);
    const int du = plant.control_dim();
    ngrc::Rng rng(5);
    for (int j = 0; j < 50; ++j) {
      std::array<double, 2> x{};
      plant.sampling_region().sample(rng, x);
      const std::array<double, 2> u{rng.normal(0.1), rng.normal(0.1)};
      const std::span<const double> us(u.data(), static_cast<std::size_t>(du));
      std::array<double, 4> ja{}, jn{}, ca{}, cn{};
      plant.jacobian(x, us, ja, std::span<double>(ca.data(), 2 * static_cast<std::size_t>(du)));
      plant.ngrc::Plant::jacobian(x, us, jn,
                                  std::span<double>(cn.data(), 2 * static_cast<std::size_t>(du)));
      for (int k = 0; k < 4; ++k) EXPECT_NEAR(jn[k], ja[k], 1e-9) << "dF/dX entry " << k;
      for (int k = 0; k < 2 * du; ++k) EXPECT_NEAR(cn[k], ca[k], 1e-9) << "dF/du entry " << k;
    }
  }
}

// For x' = c x^3 the truncation error is h^2 / 6 |F'''| = h^2 |c| with
// h = cbrt(eps) max(1, |x|): 3.7e-11 |c| max(1, x^2). At x = 3, c = -1 that
// is 3.3e-10, which the difference shows (it is not exact), and it stays
// within 2 h^2 |c| of 3 c x^2.
TEST(DefaultJacobian, CubicTruncationErrorIsOrderHSquared) {
  register_cubic_once();
  const auto p = ngrc::make_plant("test-cubic");
  const double h = std::cbrt(std::numeric_limits<double>::epsilon()) * 3.0;
  const std::array<double, 2> x{3.0, 0.5};
  const std::array<double, 1> u{0.0};
  std::array<double, 4> j{};
  std::array<double, 2> ju{};
  p->jacobian(x, u, j, ju);
  const double exact = -3.0 * 9.0;
  EXPECT_NEAR(j[0], exact, 2.0 * h * h);
  EXPECT_GT(std::abs(j[0] - exact), 0.25 * h * h) << "the O(h^2) term is there";
  EXPECT_NEAR(j[1], 2.0, 1e-9);  // dy'/dx = n
  EXPECT_NEAR(j[2], 1.0, 1e-9);  // dx'/dy
  EXPECT_NEAR(j[3], 0.0, 1e-9);
  EXPECT_NEAR(ju[0], 1.0, 1e-9);
  EXPECT_NEAR(ju[1], 0.0, 1e-9);
}

// ---- Henon ----------------------------------------------------------------------

TEST(HenonMap, DefaultsAreThePapersParameters) {
  const auto p = ngrc::make_plant("henon");
  EXPECT_EQ(p->state_dim(), 2);
  EXPECT_EQ(p->control_dim(), 1);
  EXPECT_EQ(p->state_names(), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(ngrc::parameter_value(*p, "a"), 1.4);
  EXPECT_EQ(ngrc::parameter_value(*p, "b"), 0.3);
  EXPECT_EQ(ngrc::parameter_value(*p, "g"), 1.0);
  EXPECT_THROW((void)ngrc::parameter_value(*p, "h"), std::out_of_range);
  const auto q = ngrc::make_plant("henon", {{"a", 1.2}, {"g", 0.5}});
  EXPECT_EQ(ngrc::parameter_value(*q, "a"), 1.2);
  EXPECT_EQ(ngrc::parameter_value(*q, "g"), 0.5);
  const auto m = ngrc::make_plant("henon-mimo");
  EXPECT_EQ(m->control_dim(), 2);
  EXPECT_EQ(ngrc::parameter_value(*m, "h"), 1.0);
  const ngrc::HenonMap direct({1.2, 0.2, 0.5, 2.0}, true);
  EXPECT_EQ(direct.name(), "henon-mimo");
  EXPECT_EQ(direct.values().h, 2.0);
}

TEST(HenonMap, StepIsEq16And17) {
  const auto p = ngrc::make_plant("henon", {{"a", 1.2}, {"b", 0.2}, {"g", 0.5}});
  const std::array<double, 2> x{0.3, -0.4};
  const std::array<double, 1> u{0.1};
  std::array<double, 2> next{};
  p->step(x, u, next);
  EXPECT_DOUBLE_EQ(next[0], 1.0 - 1.2 * 0.09 - 0.4 + 0.5 * 0.1);
  EXPECT_DOUBLE_EQ(next[1], 0.2 * 0.3);
  const auto m = ngrc::make_plant("henon-mimo", {{"h", 2.0}});
  const std::array<double, 2> u2{0.1, -0.05};
  m->step(x, u2, next);
  EXPECT_DOUBLE_EQ(next[0], 1.0 - 1.4 * 0.09 - 0.4 + 0.1);
  EXPECT_DOUBLE_EQ(next[1], 0.3 * 0.3 + 2.0 * -0.05);
}

TEST(Advance, AddsGaussianNoisePerComponent) {
  const auto p = ngrc::make_plant("henon");
  const std::array<double, 2> x{0.1, 0.2};
  const std::array<double, 1> u{0.0};
  std::array<double, 2> clean{};
  p->step(x, u, clean);
  ngrc::Rng rng(3);
  std::array<double, 2> next{};
  ngrc::advance(*p, x, u, {}, rng, next);
  EXPECT_EQ(next, clean);
  const std::array<double, 2> sigma{0.0, 0.01};
  constexpr int kDraws = 20000;
  double s2 = 0.0;
  for (int i = 0; i < kDraws; ++i) {
    ngrc::advance(*p, x, u, sigma, rng, next);
    EXPECT_EQ(next[0], clean[0]) << "sigma 0: no noise on x";
    s2 += (next[1] - clean[1]) * (next[1] - clean[1]);
  }
  EXPECT_NEAR(std::sqrt(s2 / kDraws), 0.01, 5.0 * 0.01 / std::sqrt(2.0 * kDraws));
}

}  // namespace
