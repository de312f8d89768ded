// The ziggurat tables and the portable elementary functions they are built
// from (ziggurat.hpp). The generator that uses them, Rng::normal, is tested
// in random_test.cpp (reference streams and distribution).
#include "ngrc/core/ziggurat.hpp"

#include <gtest/gtest.h>
#include <cmath>
#include <cstdint>

namespace {

namespace zig = ngrc::ziggurat;

// The tables are built by the compiler.
static_assert(zig::kTables.x[1] == zig::kR);
static_assert(zig::kTables.x[zig::kLayers] == 0.0);

// |a - b| in units of the last place of b.
double ulps(double a, double b) {
  return std::abs(a - b) / (std::nextafter(std::abs(b), INFINITY) - std::abs(b));
}

TEST(Ziggurat, PortableExpAgreesWithTheLibmToTwoUlps) {
  // Analysis: Cody-Waite reduction error ~2^-84 |k|, Horner rounding ~1 ulp,
  // truncation < 6e-18; the libm is itself within 1 ulp: 2 ulps together.
  EXPECT_EQ(zig::portable_exp(0.0), 1.0);
  double worst = 0.0;
  for (int k = 0; k <= 200000; ++k) {
    const double x = -40.0 + 50.0 * k / 200000.0;  // the tables and wedges need [-7, 0]
    worst = std::max(worst, ulps(zig::portable_exp(x), std::exp(x)));
  }
  EXPECT_LE(worst, 2.0);
}

TEST(Ziggurat, PortableLogAgreesWithTheLibmToTwoUlps) {
  EXPECT_EQ(zig::portable_log(1.0), 0.0);
  // e ln 2 = e kLn2Hi + e kLn2Lo: log 2 is ln 2 rounded.
  EXPECT_EQ(zig::portable_log(2.0), 0x1.62e42fefa39efp-1);
  double worst = 0.0;
  for (int k = 1; k <= 200000; ++k) {
    // Mantissas across [1, 2) and exponents -60..39: the tail draws 1 - U in
    // (2^-53, 1].
    const double x = std::ldexp(1.0 + k / 200000.0, k % 100 - 60);
    const double ref = std::log(x);
    if (ref != 0.0) worst = std::max(worst, ulps(zig::portable_log(x), ref));
  }
  EXPECT_LE(worst, 2.0);
  // Just below 1 (the tail's 1 - U for small U), where log is small and
  // only a relative error bound is useful.
  for (double d = 1e-15; d < 1e-1; d *= 3.7) {
    const double x = 1.0 - d;
    EXPECT_LE(ulps(zig::portable_log(x), std::log(x)), 2.0) << d;
  }
}

TEST(Ziggurat, PortableSqrtIsWithinOneUlpOfTheCorrectlyRoundedRoot) {
  for (int k = 1; k <= 100000; ++k) {
    const double x = std::ldexp(1.0 + k / 100000.0, k % 40 - 20);
    EXPECT_LE(ulps(zig::portable_sqrt(x), std::sqrt(x)), 1.0) << x;
  }
}

TEST(Ziggurat, LayersHaveEqualAreaAndCloseAtZero) {
  const auto& t = zig::kTables;
  const double v = zig::kV;
  for (int i = 1; i < zig::kLayers; ++i) {
    EXPECT_GT(t.x[i], t.x[i + 1]);
    // Box i: [0, x_i] x [f(x_i), f(x_{i+1})], area v.
    if (i < zig::kLayers - 1) EXPECT_NEAR(t.x[i] * (t.f[i + 1] - t.f[i]), v, 1e-15);
  }
  // The recursion's last layer must reach f = 1 at x = 0: r and v are a
  // matched pair to their 13 digits, and 126 steps of the recursion leave the
  // top layer's area off by 1.2e-9 of v (measured); 5e-9 v is the bound.
  const int top = zig::kLayers - 1;
  EXPECT_NEAR(t.x[top] * (1.0 - t.f[top]), v, 5e-9 * v);
  // The base strip: x_0 f(r) = v (rectangle plus tail).
  EXPECT_NEAR(t.x[0] * t.f[1], v, 1e-17);
  // ... and the tail beyond r has the normal's mass there:
  // v - r f(r) = integral_r^inf f = sqrt(pi/2) erfc(r / sqrt 2).
  EXPECT_NEAR(v - t.x[1] * t.f[1], std::sqrt(M_PI / 2) * std::erfc(t.x[1] / std::sqrt(2.0)), 1e-13);
  // f(x_i) is the density, to the accuracy of the libm's exp.
  for (int i = 0; i <= zig::kLayers; ++i) {
    EXPECT_LE(ulps(t.f[i], std::exp(-0.5 * t.x[i] * t.x[i])), 2.0) << i;
  }
}

TEST(Ziggurat, FastPathEntriesAreTheScaledWidthAndTheNextWidth) {
  const auto& t = zig::kTables;
  for (int i = 0; i < zig::kLayers; ++i) {
    EXPECT_EQ(t.layer[i].scale, std::ldexp(t.x[i], -53));
    EXPECT_EQ(t.layer[i].bound, t.x[i + 1]);
  }
}

TEST(Ziggurat, WithSignTakesBit7OfTheDraw) {
  EXPECT_EQ(zig::with_sign(1.5, 0x7fU), 1.5);
  EXPECT_EQ(zig::with_sign(1.5, 0x80U), -1.5);
  EXPECT_EQ(zig::with_sign(1.5, ~std::uint64_t{0x80U}), 1.5);
  EXPECT_TRUE(std::signbit(zig::with_sign(0.0, 0x80U)));
}

// under_curve is the comparison y < density(z) in every wedge: on points
// spread over each layer's wedge box, and on points within a few ulps to
// about 100 margins of the curve, above and below it, where the bounding
// lines must not decide wrongly (a grid in z and in the offset, no
// randomness).
TEST(Ziggurat, UnderCurveIsTheExactWedgeTestInEveryLayer) {
  int checked = 0;
  int accepted = 0;
  for (int i = 1; i < zig::kLayers; ++i) {
    const double lo = zig::kTables.x[i + 1];
    const double hi = zig::kTables.x[i];
    const double f_lo = zig::kTables.f[i];
    const double f_hi = zig::kTables.f[i + 1];
    SCOPED_TRACE("layer " + std::to_string(i));
    for (int a = 0; a <= 60; ++a) {
      const double z = lo + (hi - lo) * a / 60.0;
      const double curve = zig::density(z);
      // The box.
      for (int b = 0; b <= 60; ++b) {
        const double y = f_lo + (f_hi - f_lo) * b / 60.0;
        const bool exact = y < curve;
        ASSERT_EQ(zig::under_curve(i, z, y), exact) << z << " " << y;
        accepted += exact ? 1 : 0;
        ++checked;
      }
      // Near the curve: +-k ulps, then +-2^-60 .. 2^-33 (the margin is 2^-40).
      double y = curve;
      for (int k = 0; k < 4; ++k) {
        for (const double v : {y, std::nextafter(curve, 0.0) - (y - curve)}) {
          ASSERT_EQ(zig::under_curve(i, z, v), v < curve) << z << " " << v;
          ++checked;
        }
        y = std::nextafter(y, 2.0);
      }
      for (int e = -60; e <= -33; ++e) {
        for (const double v : {curve + std::ldexp(1.0, e), curve - std::ldexp(1.0, e)}) {
          ASSERT_EQ(zig::under_curve(i, z, v), v < curve) << z << " " << v;
          ++checked;
        }
      }
    }
  }
  EXPECT_GT(checked, 500000);
  // Both answers were exercised.
  EXPECT_GT(accepted, checked / 10);
  EXPECT_LT(accepted, checked - checked / 10);
}

}  // namespace
