// Random numbers (random.hpp): the engines are written down so a seed gives
// the same stream on every platform. Reference values below come from
// independent transcriptions of the published algorithms (Vigna's
// splitmix64.c and xoshiro256starstar.c; for the normals
// tests/core/random_reference.py), not from this library.
#include "ngrc/core/random.hpp"

#include <gtest/gtest.h>
#include <cmath>
#include <cstdint>
#include <set>
#include <vector>

namespace {

TEST(Splitmix64, MatchesTheReferenceStreamFromStateZero) {
  // splitmix64.c from state 0: the standard test vector.
  std::uint64_t state = 0;
  EXPECT_EQ(ngrc::splitmix64(state), 0xe220a8397b1dcdafULL);
  EXPECT_EQ(ngrc::splitmix64(state), 0x6e789e6aa1b965f4ULL);
  EXPECT_EQ(ngrc::splitmix64(state), 0x06c45d188009454fULL);
}

TEST(Rng, MatchesReferenceXoshiro256StarStarSeededBySplitmix) {
  // xoshiro256** with its four state words from splitmix64(42).
  ngrc::Rng rng(42);
  EXPECT_EQ(rng.next(), 0x15780b2e0c2ec716ULL);
  EXPECT_EQ(rng.next(), 0x6104d9866d113a7eULL);
  EXPECT_EQ(rng.next(), 0xae17533239e499a1ULL);
  EXPECT_EQ(rng.next(), 0xecb8ad4703b360a1ULL);
}

TEST(Rng, UniformIsTheTop53BitsScaledToUnitInterval) {
  ngrc::Rng rng(42);
  // (draw >> 11) * 2^-53 of the reference draws above.
  EXPECT_EQ(rng.uniform(), static_cast<double>(0x15780b2e0c2ec716ULL >> 11U) * 0x1.0p-53);
  EXPECT_EQ(rng.uniform(), static_cast<double>(0x6104d9866d113a7eULL >> 11U) * 0x1.0p-53);
}

TEST(Rng, SameSeedSameStreamDifferentSeedDifferentStream) {
  ngrc::Rng a(7);
  ngrc::Rng b(7);
  ngrc::Rng c(8);
  int differ = 0;
  for (int i = 0; i < 1000; ++i) {
    const double va = a.normal();
    EXPECT_EQ(va, b.normal());
    differ += va != c.normal() ? 1 : 0;
  }
  EXPECT_EQ(differ, 1000);
}

TEST(Rng, UniformLiesInHalfOpenUnitIntervalWithUniformMoments) {
  ngrc::Rng rng(123);
  constexpr int kDraws = 200000;
  double sum = 0.0;
  double sum2 = 0.0;
  double lo = 1.0;
  double hi = 0.0;
  std::vector<int> bins(10, 0);
  for (int i = 0; i < kDraws; ++i) {
    const double v = rng.uniform();
    ASSERT_GE(v, 0.0);
    ASSERT_LT(v, 1.0);
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    sum += v;
    sum2 += v * v;
    ++bins[static_cast<std::size_t>(v * 10.0)];
  }
  const double mean = sum / kDraws;
  const double var = sum2 / kDraws - mean * mean;
  // Mean 1/2 with standard error sqrt(1/12 / N) = 6.5e-4: a 5-sigma band.
  EXPECT_NEAR(mean, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / kDraws));
  // Variance 1/12; the standard error of the sample variance is
  // sqrt((mu4 - sigma^4) / N) with mu4 = 1/80: 5-sigma band.
  EXPECT_NEAR(var, 1.0 / 12.0, 5.0 * std::sqrt((1.0 / 80.0 - 1.0 / 144.0) / kDraws));
  EXPECT_LT(lo, 1e-3);
  EXPECT_GT(hi, 1.0 - 1e-3);
  // Each decile holds N/10 draws, binomial standard deviation sqrt(N 0.1 0.9).
  for (int count : bins) EXPECT_NEAR(count, kDraws / 10.0, 5.0 * std::sqrt(kDraws * 0.09));
}

TEST(Rng, UniformOnAnIntervalIsAffine) {
  ngrc::Rng a(5);
  ngrc::Rng b(5);
  for (int i = 0; i < 100; ++i) {
    const double v = a.uniform(-2.0, 3.0);
    EXPECT_EQ(v, -2.0 + 5.0 * b.uniform());
    EXPECT_GE(v, -2.0);
    EXPECT_LT(v, 3.0);
  }
}

TEST(Rng, NormalMatchesTheIndependentTranscription) {
  // tests/core/random_reference.py transcribes splitmix64, xoshiro256**, the
  // portable exp/log/sqrt, the tables and the ziggurat (random.hpp) in plain
  // Python (IEEE doubles); these are the values it prints.
  ngrc::Rng rng(1);
  const double expected[] = {-0x1.07b7ec4aa8625p+0, -0x1.f07bc7c306524p-2, 0x1.4fb8e0a964d8dp+0,
                             -0x1.7cfbe30a9c62bp-1, 0x1.0d3a071007519p-1,  0x1.2443ef9965330p-2,
                             -0x1.22abb2b4e81aap-4, -0x1.966cf1bbd6cb0p-1, 0x1.bd57ff1afdca6p+0,
                             -0x1.743742bb2ab2ep-1, -0x1.3759535858249p+0, -0x1.d610989d42cdcp+0};
  for (double e : expected) EXPECT_EQ(rng.normal(), e);
  // 10^5 draws of seed 5 enter a wedge 2728 times and the tail 57 times (as
  // counted by the script): their sum, in order, pins those paths too.
  ngrc::Rng more(5);
  double sum = 0.0;
  for (int k = 0; k < 100000; ++k) sum += more.normal();
  EXPECT_EQ(sum, -0x1.1a2730ef9b944p+2);
}

TEST(Rng, NormalFastPathIsOneDrawOfTheLayer) {
  // Steps 1-2 of random.hpp written out: layer, sign and uniform from one
  // next(), accepted when u x_i < x_{i+1}.
  const auto& t = ngrc::ziggurat::kTables;
  int fast = 0;
  for (std::uint64_t seed = 1; seed < 400; ++seed) {
    ngrc::Rng a(seed);
    ngrc::Rng b(seed);
    const std::uint64_t bits = b.next();
    const auto i = static_cast<int>(bits & 127U);
    const double x = static_cast<double>(bits >> 11U) * 0x1.0p-53 * t.x[i];
    if (!(x < t.x[i + 1])) continue;
    ++fast;
    EXPECT_EQ(a.normal(), ((bits >> 7U) & 1U) != 0 ? -x : x);
    EXPECT_EQ(a.next(), b.next());  // one draw used, no more
  }
  EXPECT_GT(fast, 370);  // 97.2 % of draws take the fast path
}

// N(0, 1) on N draws: the sample mean has standard error 1/sqrt(N), the
// sample variance sqrt(2/N), the third moment sqrt(15/N), the fourth
// sqrt(96/N); a count with probability p is binomial, sd sqrt(N p (1 - p)).
// Every bound is 5 standard errors (a false failure about once in 1.7
// million runs per check; the seeds are fixed anyway).
TEST(Rng, NormalHasStandardNormalMomentsAndTails) {
  ngrc::Rng rng(2024);
  constexpr long kN = 3'000'000;
  double m1 = 0.0, m2 = 0.0, m3 = 0.0, m4 = 0.0;
  long beyond1 = 0, beyond2 = 0, beyond3 = 0, beyond4 = 0, beyond45 = 0, positive = 0, past_r = 0;
  for (long k = 0; k < kN; ++k) {
    const double x = rng.normal();
    ASSERT_TRUE(std::isfinite(x));
    m1 += x;
    m2 += x * x;
    m3 += x * x * x;
    m4 += x * x * x * x;
    const double a = std::abs(x);
    beyond1 += a > 1.0 ? 1 : 0;
    beyond2 += a > 2.0 ? 1 : 0;
    beyond3 += a > 3.0 ? 1 : 0;
    beyond4 += a > 4.0 ? 1 : 0;
    beyond45 += a > 4.5 ? 1 : 0;
    past_r += a > ngrc::ziggurat::kR ? 1 : 0;  // only the tail path gives these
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
  expect_count(beyond1, tail(1.0));
  expect_count(beyond2, tail(2.0));
  expect_count(beyond3, tail(3.0));
  expect_count(beyond4, tail(4.0));
  expect_count(beyond45, tail(4.5));
  expect_count(past_r, tail(ngrc::ziggurat::kR));
  expect_count(positive, 0.5);
}

TEST(Rng, NormalFillsEveryLayerWithItsNormalMass) {
  // |Z| counted in the 128 intervals [x_{i+1}, x_i) of the ziggurat (i =
  // 1..127, the wedges lie there) and the tail [r, inf): each must hold
  // N P(x_{i+1} <= |Z| < x_i) = N (erfc(x_{i+1}/sqrt 2) - erfc(x_i/sqrt 2)).
  // Each count within 5 sd, and chi^2 over the 128 bins (mean 127, sd
  // sqrt(254)) within 5 sd: a wedge test that accepts wrongly moves its bin.
  const auto& t = ngrc::ziggurat::kTables;
  constexpr long kN = 2'000'000;
  std::vector<long> bins(ngrc::ziggurat::kLayers, 0);  // bin 0: the tail
  ngrc::Rng rng(99);
  for (long k = 0; k < kN; ++k) {
    const double a = std::abs(rng.normal());
    // x_i decreases in i: the bin is the largest i with a < x_i (x_1 = r).
    int lo = 1, hi = ngrc::ziggurat::kLayers;  // a < x_lo unless a >= r
    if (a >= t.x[1]) {
      ++bins[0];
      continue;
    }
    while (hi - lo > 1) {  // invariant: a < x_lo, a >= x_hi
      const int mid = (lo + hi) / 2;
      (a < t.x[mid] ? lo : hi) = mid;
    }
    ++bins[static_cast<std::size_t>(lo)];
  }
  const double n = static_cast<double>(kN);
  const auto tail = [](double x) { return std::erfc(x / std::sqrt(2.0)); };
  double chi2 = 0.0;
  for (int i = 0; i < ngrc::ziggurat::kLayers; ++i) {
    const double p = i == 0 ? tail(t.x[1]) : tail(t.x[i + 1]) - tail(t.x[i]);
    const double mean = n * p;
    const double d = static_cast<double>(bins[static_cast<std::size_t>(i)]) - mean;
    EXPECT_LT(std::abs(d), 5.0 * std::sqrt(mean * (1.0 - p))) << "interval " << i;
    chi2 += d * d / mean;
  }
  const double dof = ngrc::ziggurat::kLayers - 1;
  EXPECT_LT(std::abs(chi2 - dof), 5.0 * std::sqrt(2.0 * dof)) << "chi^2 " << chi2;
}

TEST(Rng, NormalWithSigmaScalesTheStandardVariate) {
  ngrc::Rng a(9);
  ngrc::Rng b(9);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.normal(0.1), 0.1 * b.normal());
}

TEST(DeriveSeed, IsDeterministicAndDistinctPathsDiffer) {
  EXPECT_EQ(ngrc::derive_seed(1, {2, 3}), ngrc::derive_seed(1, {2, 3}));
  std::set<std::uint64_t> seen;
  int paths = 0;
  for (std::uint64_t seed : {0ULL, 1ULL, 2ULL}) {
    seen.insert(ngrc::derive_seed(seed, {}));
    ++paths;
    for (std::uint64_t i = 0; i < 20; ++i) {
      seen.insert(ngrc::derive_seed(seed, {i}));
      ++paths;
      for (std::uint64_t j = 0; j < 20; ++j) {
        seen.insert(ngrc::derive_seed(seed, {i, j}));
        ++paths;
      }
    }
  }
  EXPECT_EQ(static_cast<int>(seen.size()), paths);
  // Order matters, and so does length: (1, 2) != (2, 1), (0) != (0, 0).
  EXPECT_NE(ngrc::derive_seed(5, {1, 2}), ngrc::derive_seed(5, {2, 1}));
  EXPECT_NE(ngrc::derive_seed(5, {0}), ngrc::derive_seed(5, {0, 0}));
  EXPECT_NE(ngrc::derive_seed(5, {}), ngrc::derive_seed(5, {0}));
}

TEST(DeriveSeed, DerivedStreamsAreUncorrelated) {
  // Two streams from neighbouring paths: their sample correlation over N
  // normal draws has standard deviation 1/sqrt(N).
  ngrc::Rng a(ngrc::derive_seed(77, {0}));
  ngrc::Rng b(ngrc::derive_seed(77, {1}));
  constexpr int kDraws = 50000;
  double sab = 0.0;
  for (int i = 0; i < kDraws; ++i) sab += a.normal() * b.normal();
  EXPECT_NEAR(sab / kDraws, 0.0, 5.0 / std::sqrt(kDraws));
}

}  // namespace
