// Random numbers (random.hpp): the engines are written down so a seed gives
// the same stream on every platform. Reference values below come from an
// independent transcription of the published algorithms (Vigna's splitmix64.c
// and xoshiro256starstar.c), not from this library.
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

TEST(Rng, NormalHasStandardNormalMomentsAndTails) {
  ngrc::Rng rng(2024);
  constexpr int kDraws = 200000;
  double sum = 0.0;
  double sum2 = 0.0;
  double sum4 = 0.0;
  int within1 = 0;
  int within2 = 0;
  for (int i = 0; i < kDraws; ++i) {
    const double v = rng.normal();
    ASSERT_TRUE(std::isfinite(v));
    sum += v;
    sum2 += v * v;
    sum4 += v * v * v * v;
    within1 += std::abs(v) < 1.0 ? 1 : 0;
    within2 += std::abs(v) < 2.0 ? 1 : 0;
  }
  const double mean = sum / kDraws;
  const double var = sum2 / kDraws - mean * mean;
  // Standard errors: mean 1/sqrt(N); variance sqrt(2/N); fourth moment
  // sqrt((105 - 9)/N). All 5-sigma bands.
  EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(kDraws));
  EXPECT_NEAR(var, 1.0, 5.0 * std::sqrt(2.0 / kDraws));
  EXPECT_NEAR(sum4 / kDraws, 3.0, 5.0 * std::sqrt(96.0 / kDraws));
  // P(|Z| < 1) = erf(1/sqrt 2), P(|Z| < 2) = erf(sqrt 2); binomial bands.
  const double p1 = std::erf(1.0 / std::sqrt(2.0));
  const double p2 = std::erf(std::sqrt(2.0));
  EXPECT_NEAR(within1 / static_cast<double>(kDraws), p1, 5.0 * std::sqrt(p1 * (1 - p1) / kDraws));
  EXPECT_NEAR(within2 / static_cast<double>(kDraws), p2, 5.0 * std::sqrt(p2 * (1 - p2) / kDraws));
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
