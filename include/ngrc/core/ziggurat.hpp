// The tables of the ziggurat method behind Rng::normal() (random.hpp), and
// the elementary functions they are built from.
//
// Ziggurat (Marsaglia & Tsang, J. Stat. Softw. 5(8), 2000), 128 layers, in
// the double-precision form of Doornik (2005, "An improved ziggurat method
// to generate normal random samples"):
//  - f(x) = exp(-x^2 / 2), r = 3.442619855899, v = 9.91256303526217e-3 (the
//    pair of Marsaglia & Tsang for 128 layers); x_0 = v / f(r), x_1 = r,
//    x_{i+1} = sqrt(-2 log(v / x_i + f(x_i))) for i = 1..126, x_128 = 0.
//    Layer i (0..127) is the box [0, x_i] x [f(x_i), f(x_{i+1})], all of
//    area v; layer 0 is the base strip [0, x_0] x [0, f(r)], i.e. the
//    rectangle [0, r] x [0, f(r)] plus the tail beyond r (area v - r f(r)).
//  - The generator itself (Rng::normal) is written down in random.hpp.
//
// Everything here is constexpr and uses only +, -, *, / (IEEE, correctly
// rounded on every platform) and exact scaling by powers of two, so the
// tables, and every number the generator derives from them, are the same
// bits with any compiler and any libm. std::exp / std::log are not used: libms
// differ in the last bit, and in the tail a last-bit difference of log would
// be a different variate.
#pragma once

#include <bit>
#include <cstdint>

namespace ngrc::ziggurat {

inline constexpr int kLayers = 128;
inline constexpr double kR = 3.442619855899;
inline constexpr double kV = 9.91256303526217e-3;

namespace detail {
// ln 2 split as in fdlibm: kLn2Hi has 32 trailing zero bits, so k * kLn2Hi is
// exact for |k| < 2^20, and kLn2Hi + kLn2Lo = ln 2 to 2^-84.
inline constexpr double kLn2Hi = 0x1.62e42fee00000p-1;
inline constexpr double kLn2Lo = 0x1.a39ef35793c76p-33;
inline constexpr double kInvLn2 = 0x1.71547652b82fep0;
inline constexpr double kSqrt2 = 0x1.6a09e667f3bcdp0;

// 2^k for -1022 <= k <= 1023, exactly.
constexpr double pow2(int k) noexcept {
  return std::bit_cast<double>(static_cast<std::uint64_t>(k + 1023) << 52U);
}
}  // namespace detail

/// exp(x) for |x| <= 700, the same bits everywhere. x = k ln 2 + t with k the
/// nearest integer to x / ln 2, |t| <= ln 2 / 2 (Cody-Waite, t = (x - k
/// kLn2Hi) - k kLn2Lo); exp(t) by its Taylor polynomial to t^13 (the first
/// omitted term is below 6e-18 exp(t)) in Horner form; times 2^k exactly.
/// Accurate to about 1 ulp.
constexpr double portable_exp(double x) noexcept {
  const double kd = x * detail::kInvLn2;
  const int k = static_cast<int>(kd < 0.0 ? kd - 0.5 : kd + 0.5);
  const double t = (x - k * detail::kLn2Hi) - k * detail::kLn2Lo;
  double c[14]{};  // c[n] = 1 / n!
  c[0] = 1.0;
  for (int n = 1; n < 14; ++n) c[n] = c[n - 1] / n;
  double p = c[13];
  for (int n = 12; n >= 0; --n) p = p * t + c[n];
  return p * detail::pow2(k);
}

/// log(x) for a positive normal x, the same bits everywhere. x = 2^e m with
/// m in (sqrt(2)/2, sqrt(2)]; log m = 2 atanh(s) = 2 s sum_n s^(2n) / (2n+1)
/// with s = (m - 1) / (m + 1), |s| <= 0.1716, summed to s^20 (the first
/// omitted term is below 1e-18); plus e ln 2 in two parts. m - 1 is exact
/// (Sterbenz). Accurate to about 1 ulp.
constexpr double portable_log(double x) noexcept {
  const auto bits = std::bit_cast<std::uint64_t>(x);
  int e = static_cast<int>(bits >> 52U) - 1023;
  double m = std::bit_cast<double>((bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL);
  if (m > detail::kSqrt2) {
    m *= 0.5;
    ++e;
  }
  const double f = m - 1.0;
  const double s = f / (2.0 + f);
  const double w = s * s;
  double p = 1.0 / 21.0;
  for (int n = 9; n >= 0; --n) p = p * w + 1.0 / (2 * n + 1);
  return e * detail::kLn2Hi + (e * detail::kLn2Lo + 2.0 * s * p);
}

/// sqrt(x) for a positive normal x by Newton's iteration from the halved
/// exponent (relative error < 0.06, then 6 steps: < 1e-20 before rounding),
/// for the tables only (std::sqrt is correctly rounded but not constexpr).
constexpr double portable_sqrt(double x) noexcept {
  double y = std::bit_cast<double>((std::bit_cast<std::uint64_t>(x) >> 1U) +
                                   (static_cast<std::uint64_t>(1023) << 51U));
  for (int n = 0; n < 6; ++n) y = 0.5 * (y + x / y);
  return y;
}

/// The normal density without its constant, f(x) = exp(-x^2 / 2).
constexpr double density(double x) noexcept {
  return portable_exp(-0.5 * x * x);
}

/// What the fast path of layer i reads, side by side in one 16-byte entry:
/// z = (b >> 11) * scale is accepted when z < bound.
struct Layer {
  double scale;  ///< x_i 2^-53 (exact: a power-of-two scaling)
  double bound;  ///< x_{i+1}
};

struct Tables {
  double x[kLayers + 1];  ///< x_0 .. x_128 (see above)
  double f[kLayers + 1];  ///< f(x_i)
  Layer layer[kLayers];   ///< {x_i 2^-53, x_{i+1}}
  /// (f(x_{i+1}) - f(x_i)) / (x_i - x_{i+1}) for layers 1..127: the slope
  /// of the wedge's chord per unit of x_i - z (under_curve).
  double chord_slope[kLayers];
};

constexpr Tables make_tables() noexcept {
  Tables t{};
  t.x[0] = kV / density(kR);
  t.x[1] = kR;
  for (int i = 1; i < kLayers - 1; ++i)
    t.x[i + 1] = portable_sqrt(-2.0 * portable_log(kV / t.x[i] + density(t.x[i])));
  t.x[kLayers] = 0.0;
  for (int i = 0; i <= kLayers; ++i) t.f[i] = density(t.x[i]);
  for (int i = 0; i < kLayers; ++i) t.layer[i] = {t.x[i] * 0x1.0p-53, t.x[i + 1]};
  for (int i = 1; i < kLayers; ++i)
    t.chord_slope[i] = (t.f[i + 1] - t.f[i]) / (t.x[i] - t.x[i + 1]);
  return t;
}

/// The tables, built by the compiler.
inline constexpr Tables kTables = make_tables();

/// The wedge test of step 4 (random.hpp) in layer i (1..127): whether the
/// point (z, y), z in [x_{i+1}, x_i], y in [f(x_i), f(x_{i+1})], lies under
/// the curve, y < density(z). The answer is that comparison's, always; most
/// points get it without the exponential, from two lines that bound f on the
/// layer's segment. f'' = (x^2 - 1) f, so f is convex where x >= 1 and
/// concave where x <= 1; with dz = x_i - z >= 0,
///  - the chord through (x_i, f(x_i)) and (x_{i+1}, f(x_{i+1})) lies above
///    f on a convex segment and below it on a concave one;
///  - the tangent at x_i, f(x_i) + x_i f(x_i) dz, lies below f on a convex
///    segment and above it on a concave one.
/// A point at least kWedgeMargin beyond a bound is decided by it. The lines,
/// the tables and density() are each within a few ulps (1e-15 here, all
/// values <= 1) of the exact functions, far inside the margin, so a decided
/// point is one that y < density(z) decides the same way. The segment
/// through x = 1 (both shapes) is always tested exactly.
inline constexpr double kWedgeMargin = 0x1.0p-40;  // about 9.1e-13

inline bool under_curve(int i, double z, double y) noexcept {
  const double xi = kTables.x[i];
  const double fi = kTables.f[i];
  const double dz = xi - z;
  const double chord = fi + kTables.chord_slope[i] * dz;
  const double tangent = fi + xi * fi * dz;
  if (kTables.x[i + 1] >= 1.0) {  // convex: tangent <= f <= chord
    if (y >= chord + kWedgeMargin) return false;
    if (y < tangent - kWedgeMargin) return true;
  } else if (xi <= 1.0) {  // concave: chord <= f <= tangent
    if (y < chord - kWedgeMargin) return true;
    if (y >= tangent + kWedgeMargin) return false;
  }
  return y < density(z);
}

/// z >= 0 with the sign bit set when bit 7 of the draw b is.
inline double with_sign(double z, std::uint64_t b) noexcept {
  return std::bit_cast<double>(std::bit_cast<std::uint64_t>(z) | ((b & 0x80U) << 56U));
}

}  // namespace ngrc::ziggurat
