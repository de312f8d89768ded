// The ziggurat normal generator (ziggurat.hpp): its tables, a reference
// stream, and its distribution. Bounds are stated with the test: for N draws
// of N(0, 1) the sample mean has standard error 1/sqrt(N), the sample
// variance sqrt(2/N), the third moment sqrt(15/N), the fourth sqrt(96/N); a
// tail count is binomial. Every bound is 5 standard errors (a false failure
// about once in 1.7 million runs per check; the seeds are fixed anyway).
#include "ngrc/core/ziggurat.hpp"

#include <gtest/gtest.h>
#include <cmath>
#include <cstdint>

namespace {

using ngrc::ZigguratNormal;

TEST(Ziggurat, LayersHaveEqualAreaAndCloseAtZero) {
  const auto& z = ZigguratNormal::instance();
  const double v = ZigguratNormal::kV;
  EXPECT_EQ(z.x(1), ZigguratNormal::kR);
  EXPECT_EQ(z.x(ZigguratNormal::kLayers), 0.0);
  for (int i = 1; i < ZigguratNormal::kLayers; ++i) {
    EXPECT_GT(z.x(i), z.x(i + 1));
    // Box i: [0, x_i] x [f(x_i), f(x_{i+1})], area v.
    if (i < ZigguratNormal::kLayers - 1) {
      EXPECT_NEAR(z.x(i) * (z.f(i + 1) - z.f(i)), v, 1e-15);
    }
  }
  // The recursion's last layer must reach f = 1 at x = 0: r and v are a
  // matched pair to their 13 digits, and 126 steps of the recursion leave the
  // top layer's area off by 1.2e-9 of v (measured); 5e-9 v is the bound.
  const int top = ZigguratNormal::kLayers - 1;
  EXPECT_NEAR(z.x(top) * (1.0 - z.f(top)), v, 5e-9 * v);
  // The base strip: x_0 f(r) = v (rectangle plus tail).
  EXPECT_NEAR(z.x(0) * z.f(1), v, 1e-17);
  // ... and the tail beyond r has the normal's mass there:
  // v - r f(r) = integral_r^inf f = sqrt(pi/2) erfc(r / sqrt 2).
  EXPECT_NEAR(v - z.x(1) * z.f(1), std::sqrt(M_PI / 2) * std::erfc(z.x(1) / std::sqrt(2.0)), 1e-13);
}

TEST(Ziggurat, ReferenceStream) {
  // The first draws for seed 1, fixed when the generator was written: a
  // change of the algorithm, the tables or the bit layout changes them.
  ngrc::Rng rng(1);
  const double expected[] = {-0x1.07b7ec4aa862ap+0, -0x1.f07bc7c306549p-2, 0x1.4fb8e0a964d8dp+0,
                             -0x1.7cfbe30a9c62bp-1, 0x1.0d3a07100753ap-1,  0x1.2443ef996533p-2,
                             -0x1.22abb2b4e81bcp-4, -0x1.966cf1bbd6cbp-1,  0x1.bd57ff1afdca6p+0,
                             -0x1.743742bb2ab38p-1, -0x1.3759535858251p+0, -0x1.d610989d42cdbp+0};
  for (double e : expected) EXPECT_EQ(ngrc::normal_ziggurat(rng), e);
  // 10^5 draws from seed 5 pass through the wedges and the tail (about 1.2 %
  // of draws): their sum, in order, pins those paths too.
  ngrc::Rng more(5);
  double sum = 0.0;
  for (int k = 0; k < 100000; ++k) sum += ngrc::normal_ziggurat(more);
  EXPECT_EQ(sum, -0x1.1a2730ef9baaep+2);
}

TEST(Ziggurat, FastPathIsTheFirstDrawOfTheLayer) {
  // Written out for one draw: layer, sign and uniform from one next().
  const auto& z = ZigguratNormal::instance();
  for (std::uint64_t seed = 1; seed < 200; ++seed) {
    ngrc::Rng a(seed);
    ngrc::Rng b(seed);
    const std::uint64_t bits = b.next();
    const auto i = static_cast<int>(bits & 127U);
    const double u = static_cast<double>(bits >> 11U) * 0x1.0p-53;
    const double x = u * z.x(i);
    if (!(x < z.x(i + 1))) continue;
    const double expected = ((bits >> 7U) & 1U) != 0 ? -x : x;
    EXPECT_EQ(ngrc::normal_ziggurat(a), expected);
  }
}

TEST(Ziggurat, MomentsAndTailsAreNormal) {
  ngrc::Rng rng(2024);
  constexpr long kN = 4'000'000;
  double m1 = 0.0, m2 = 0.0, m3 = 0.0, m4 = 0.0;
  long beyond2 = 0, beyond3 = 0, beyond4 = 0, positive = 0, past_r = 0;
  for (long k = 0; k < kN; ++k) {
    const double x = ngrc::normal_ziggurat(rng);
    m1 += x;
    m2 += x * x;
    m3 += x * x * x;
    m4 += x * x * x * x;
    const double a = std::abs(x);
    beyond2 += a > 2.0 ? 1 : 0;
    beyond3 += a > 3.0 ? 1 : 0;
    beyond4 += a > 4.0 ? 1 : 0;
    past_r += a > ZigguratNormal::kR ? 1 : 0;  // only the tail path gives these
    positive += x > 0.0 ? 1 : 0;
  }
  const double n = static_cast<double>(kN);
  const double se = 1.0 / std::sqrt(n);
  EXPECT_NEAR(m1 / n, 0.0, 5.0 * se);
  EXPECT_NEAR(m2 / n, 1.0, 5.0 * std::sqrt(2.0) * se);
  EXPECT_NEAR(m3 / n, 0.0, 5.0 * std::sqrt(15.0) * se);
  EXPECT_NEAR(m4 / n, 3.0, 5.0 * std::sqrt(96.0) * se);
  auto expect_count = [&](long count, double p) {
    const double mean = n * p;
    EXPECT_NEAR(static_cast<double>(count), mean, 5.0 * std::sqrt(mean * (1.0 - p))) << "p = " << p;
  };
  const auto tail = [](double t) { return std::erfc(t / std::sqrt(2.0)); };  // P(|Z| > t)
  expect_count(beyond2, tail(2.0));
  expect_count(beyond3, tail(3.0));
  expect_count(beyond4, tail(4.0));
  expect_count(past_r, tail(ZigguratNormal::kR));
  expect_count(positive, 0.5);
}

}  // namespace
