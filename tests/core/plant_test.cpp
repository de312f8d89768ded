// Plants (plant.hpp): the registry, the Henon map of Eq. 16-17 and its MIMO
// variant, and advance() with process noise.
#include "ngrc/core/plant.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include "test_helpers.hpp"

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"

namespace {

using ngrc::InputError;

TEST(PlantRegistry, ListsThePlantsSorted) {
  const auto names = ngrc::plant_names();
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  EXPECT_NE(std::find(names.begin(), names.end(), "henon"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "henon-mimo"), names.end());
  for (const auto& n : names) EXPECT_EQ(ngrc::make_plant(n)->name(), n);
}

TEST(PlantRegistry, UnknownNamesAndParametersAreInputErrors) {
  expect_input_error([] { (void)ngrc::make_plant("lorenz"); },
                     "unknown plant 'lorenz' (known: henon, henon-mimo");
  expect_input_error([] { (void)ngrc::make_plant(""); }, "unknown plant ''");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("henon", {{"c", 1.0}});
      },
      "plant henon: unknown parameter 'c' (known: a, b, g)");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("henon", {{"h", 1.0}});
      },
      "unknown parameter 'h'");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("henon-mimo", {{"z", 1.0}});
      },
      "(known: a, b, g, h)");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("henon", {{"a", std::nan("")}});
      },
      "parameter 'a' must be finite");
  expect_input_error(
      [] {
        (void)ngrc::make_plant("henon-mimo", {{"h", INFINITY}});
      },
      "parameter 'h' must be finite");
}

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
