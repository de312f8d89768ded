#include "ngrc/core/small_svd.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "fixed_order.hpp"

namespace ngrc {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// The cyclic sweeps on G (n x n, column-major, `g`) and V (`v`) until no pair
// rotates or kMaxSweeps; returns the sweeps run and whether they converged.
// (An instantiation with n fixed at compile time measured no faster.)
std::pair<int, bool> jacobi_sweeps(double* g, double* v, Eigen::Index n, double negligible) {
  int sweeps = 0;
  bool converged = false;
  while (sweeps < SmallSvd::kMaxSweeps && !converged) {
    bool rotated = false;
    for (Eigen::Index p = 0; p + 1 < n; ++p) {
      for (Eigen::Index q = p + 1; q < n; ++q) {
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
  const auto [sweeps, converged] = jacobi_sweeps(g.data(), v_.data(), n, negligible);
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
