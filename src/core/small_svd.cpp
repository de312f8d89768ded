#include "ngrc/core/small_svd.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <utility>

#include "fixed_order.hpp"

namespace ngrc {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// The pairs (p, q), p < q, of a cyclic-by-rows sweep ((0,1), (0,2), ...,
// (0,n-1), (1,2), ...) in wavefront order: pair (p, q) gets the step one
// after the later of the last pairs before it (in row order) that touch
// column p or column q, and the pairs go by step, in row order within a step.
// A pair reads columns p and q of G and V as every pair before it in row
// order touching them left them, and those all come earlier here too; the
// pairs of one step touch disjoint columns. So each rotation sees the same
// operands and the sweep gives the same bits as in row order, while the
// independent pairs of a step stand next to each other, where the processor
// overlaps their chains of dependent divisions and square roots (a sweep of
// n = 7 is 11 steps instead of 21 pairs in a row).
int wavefront_pairs(Eigen::Index n,
                    std::array<std::array<std::uint8_t, 2>, SmallSvd::kMaxPairs>& out) {
  std::array<int, SmallSvd::kMaxCols> last{};
  std::array<int, SmallSvd::kMaxPairs> step{};
  std::array<std::array<std::uint8_t, 2>, SmallSvd::kMaxPairs> row_order{};
  int count = 0;
  int steps = 0;
  for (Eigen::Index p = 0; p + 1 < n; ++p) {
    for (Eigen::Index q = p + 1; q < n; ++q) {
      auto& lp = last[static_cast<std::size_t>(p)];
      auto& lq = last[static_cast<std::size_t>(q)];
      const int s = std::max(lp, lq) + 1;
      lp = s;
      lq = s;
      steps = std::max(steps, s);
      step[static_cast<std::size_t>(count)] = s;
      row_order[static_cast<std::size_t>(count)] = {static_cast<std::uint8_t>(p),
                                                    static_cast<std::uint8_t>(q)};
      ++count;
    }
  }
  int k = 0;
  for (int s = 1; s <= steps; ++s) {
    for (int i = 0; i < count; ++i) {
      if (step[static_cast<std::size_t>(i)] == s) {
        out[static_cast<std::size_t>(k++)] = row_order[static_cast<std::size_t>(i)];
      }
    }
  }
  return count;
}

// The cyclic sweeps on G (n x n, column-major, `g`) and V (`v`) until no pair
// rotates or kMaxSweeps, the pairs of each sweep in the order `pairs`;
// returns the sweeps run and whether they converged. (An instantiation with n
// fixed at compile time measured no faster.)
std::pair<int, bool> jacobi_sweeps(double* g, double* v, Eigen::Index n, double negligible,
                                   const std::array<std::uint8_t, 2>* pairs, int count) {
  int sweeps = 0;
  bool converged = false;
  while (sweeps < SmallSvd::kMaxSweeps && !converged) {
    bool rotated = false;
    for (int k = 0; k < count; ++k) {
      const Eigen::Index p = pairs[k][0];
      const Eigen::Index q = pairs[k][1];
      double* gp = g + p * n;
      double* gq = g + q * n;
      double alpha = 0.0;
      double beta = 0.0;
      double gamma = 0.0;
      for (Eigen::Index i = 0; i < n; ++i) {
        alpha += gp[i] * gp[i];
        beta += gq[i] * gq[i];
        gamma += gp[i] * gq[i];
      }
      // Orthogonal to working precision, or a negligible column: no
      // rotation.
      if (!(alpha > negligible && beta > negligible)) continue;
      if (!(std::abs(gamma) > kEps * std::sqrt(alpha) * std::sqrt(beta))) continue;
      rotated = true;
      const double zeta = (beta - alpha) / (2.0 * gamma);
      const double t = std::copysign(1.0, zeta) / (std::abs(zeta) + std::sqrt(1.0 + zeta * zeta));
      const double c = 1.0 / std::sqrt(1.0 + t * t);
      const double s = c * t;
      for (Eigen::Index i = 0; i < n; ++i) {
        const double x = gp[i];
        const double y = gq[i];
        gp[i] = c * x - s * y;
        gq[i] = s * x + c * y;
      }
      double* vp = v + p * n;
      double* vq = v + q * n;
      for (Eigen::Index i = 0; i < n; ++i) {
        const double x = vp[i];
        const double y = vq[i];
        vp[i] = c * x - s * y;
        vq[i] = s * x + c * y;
      }
    }
    ++sweeps;
    converged = !rotated;
  }
  return {sweeps, converged};
}

}  // namespace

void SmallSvd::compute(const Eigen::MatrixXd& a) {
  const Eigen::Index n = a.cols();
  if (n < 1 || n > kMaxCols || a.rows() != n) {
    throw std::invalid_argument(fmt::format(
        "SmallSvd: needs a square matrix of 1..{} columns, got {} x {}", kMaxCols, a.rows(), n));
  }
  const auto at = [](Eigen::Index j) { return static_cast<std::size_t>(j); };
  Eigen::MatrixXd& g = g_;
  g = a;
  v_.setIdentity(n, n);
  // A column of norm at most n eps |A|_F is rounding residue: it is not
  // rotated (a rotation against it cannot make the pair orthogonal to
  // working precision, and the sweeps would not end). Its singular value is
  // then within n eps |A|_F of zero, the absolute accuracy of the rest.
  const double negligible = [&] {
    const double level =
        static_cast<double>(n) * kEps * std::sqrt(fixed_order::squared_norm(g.data(), n * n));
    return level * level;
  }();
  if (pairs_for_ != n) {
    pair_count_ = wavefront_pairs(n, pairs_);
    pairs_for_ = n;
  }
  const auto [sweeps, converged] =
      jacobi_sweeps(g.data(), v_.data(), n, negligible, pairs_.data(), pair_count_);
  sweeps_ = sweeps;
  converged_ = converged;
  // s_j = |g_j|, sorted decreasingly (ties in column order), G and V with it.
  std::array<double, kMaxCols> norm{};
  for (Eigen::Index j = 0; j < n; ++j) {
    norm[at(j)] = std::sqrt(fixed_order::squared_norm(g.data() + j * n, n));
  }
  std::array<Eigen::Index, kMaxCols> order{};
  // Insertion sort: stable, and no temporary buffer (std::stable_sort
  // allocates one).
  for (Eigen::Index j = 0; j < n; ++j) {
    Eigen::Index k = j;
    for (; k > 0 && norm[at(order[at(k - 1)])] < norm[at(j)]; --k) order[at(k)] = order[at(k - 1)];
    order[at(k)] = j;
  }
  // Column j of the result is column order[j] before sorting.
  s_.resize(n);
  scratch_ = g;
  for (Eigen::Index j = 0; j < n; ++j) {
    s_(j) = norm[at(order[at(j)])];
    g.col(j) = scratch_.col(order[at(j)]);
  }
  scratch_ = v_;
  for (Eigen::Index j = 0; j < n; ++j) v_.col(j) = scratch_.col(order[at(j)]);
}

void SmallSvd::apply_ut(const Eigen::MatrixXd& b, Eigen::MatrixXd& out) const {
  const Eigen::Index n = g_.cols();
  if (b.rows() != n) {
    throw std::invalid_argument(
        fmt::format("SmallSvd::apply_ut: b has {} rows, the factor {}", b.rows(), n));
  }
  out.resize(n, b.cols());
  for (Eigen::Index q = 0; q < b.cols(); ++q) {
    for (Eigen::Index j = 0; j < n; ++j) {
      out(j, q) =
          s_(j) > 0.0 ? fixed_order::dot(g_.data() + j * n, b.col(q).data(), n) / s_(j) : 0.0;
    }
  }
}

}  // namespace ngrc
