// Sums in one fixed order, whatever the instruction set (internal to
// ngrc::core).
//
// Eigen's vectorised reductions and products add in an order that depends on
// the packet size (2 doubles with SSE2, 4 with AVX, 8 with AVX-512) and use
// fused multiply-adds where the target has them, so their last bits change
// with -march. The kernels of the small fits and of the alpha search sum
// through these functions instead; with the project's -ffp-contract=off they
// give the same bits on every x86-64 level and on other architectures.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>

namespace ngrc::fixed_order {

/// sum_i x_i y_i for i < len: four interleaved partial sums, the remainder
/// added to the first, combined as (s0 + s1) + (s2 + s3).
inline double dot(const double* x, const double* y, Eigen::Index len) {
  double s0 = 0.0;
  double s1 = 0.0;
  double s2 = 0.0;
  double s3 = 0.0;
  Eigen::Index i = 0;
  for (; i + 4 <= len; i += 4) {
    s0 += x[i] * y[i];
    s1 += x[i + 1] * y[i + 1];
    s2 += x[i + 2] * y[i + 2];
    s3 += x[i + 3] * y[i + 3];
  }
  for (; i < len; ++i) s0 += x[i] * y[i];
  return (s0 + s1) + (s2 + s3);
}

/// out[l] = dot(x, V(:, l), len) for every lane l < L, bit for bit, with the
/// len x L matrix V given by rows (rows[i L + l] = V(i, l)): lane l keeps
/// dot's four partial sums and adds x_i V(i, l) in dot's order, so the lane
/// loops vectorise across l. N is len at compile time (Eigen::Dynamic: read
/// len), which unrolls a short len with the sums in registers.
template <int N, std::size_t L>
inline void dot_lanes(const double* x, const double* rows, Eigen::Index len,
                      std::array<double, L>& out) {
  const Eigen::Index count = N == Eigen::Dynamic ? len : N;
  constexpr auto kStride = static_cast<Eigen::Index>(L);
  std::array<std::array<double, L>, 4> part{};
  Eigen::Index i = 0;
  for (; i + 4 <= count; i += 4) {
    for (std::size_t p = 0; p < 4; ++p) {
      const Eigen::Index ip = i + static_cast<Eigen::Index>(p);
      const double xi = x[ip];
      const double* row = rows + ip * kStride;
      for (std::size_t l = 0; l < L; ++l) part[p][l] += xi * row[l];
    }
  }
  for (; i < count; ++i) {
    const double xi = x[i];
    const double* row = rows + i * kStride;
    for (std::size_t l = 0; l < L; ++l) part[0][l] += xi * row[l];
  }
  for (std::size_t l = 0; l < L; ++l) {
    out[l] = (part[0][l] + part[1][l]) + (part[2][l] + part[3][l]);
  }
}

/// sum_i x_i^2 for i < len, in dot's order.
inline double squared_norm(const double* x, Eigen::Index len) {
  return dot(x, x, len);
}

}  // namespace ngrc::fixed_order
