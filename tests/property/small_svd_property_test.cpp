// The one-sided Jacobi SVD (small_svd.hpp) against Eigen's JacobiSVD and the
// definition, on random square matrices of 1..16 columns: dense, upper
// triangular (the alpha search's R factors), with graded columns (scaled by
// up to 1e-12) and with exactly repeated or zero columns.
//
// - Singular values: decreasing, and equal to Eigen's to 16 n eps s_max
//   (both are backward stable: |s_i - s_i'| <= |E|_2 for a perturbation E of
//   order n eps |A|).
// - V is orthogonal to 8 n eps; A V = G with |g_j| = s_j, so A V S^+ has
//   orthonormal columns where s_j > 0: checked as |A v_j| = s_j and, for the
//   columns well above rounding (s_j > 1e-6 s_max), U^T b against
//   Eigen's U^T b to 1e-8 (the u_j of close singular values rotate within
//   their subspace; distinct random singular values keep them apart).
// - Convergence within kMaxSweeps.
// - The sweeps, which take the pairs in wavefront order, give the bits of
//   the plain cyclic-by-rows sweeps (a reference written out below): the
//   same singular values, V and sweep count.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <vector>

#include "fixed_order.hpp"
#include "generators.hpp"
#include "ngrc/core/small_svd.hpp"

namespace {

using ngrc_property::uniform;
constexpr double kEps = std::numeric_limits<double>::epsilon();

Eigen::MatrixXd random_square(int n) {
  Eigen::MatrixXd a(n, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) a(i, j) = uniform(-1.0, 1.0);
  if (*rc::gen::arbitrary<bool>()) a = a.triangularView<Eigen::Upper>().toDenseMatrix();
  const int kind = *rc::gen::inRange(0, 4);
  if (kind == 1) {  // graded columns
    for (Eigen::Index j = 0; j < n; ++j) a.col(j) *= std::pow(10.0, -*rc::gen::inRange(0, 13));
  } else if (kind == 2 && n > 1) {  // a repeated column
    a.col(*rc::gen::inRange(1, n)) = a.col(0);
  } else if (kind == 3) {  // a zero column
    a.col(*rc::gen::inRange(0, n)).setZero();
  }
  return a;
}

// One-sided Jacobi with the pairs in cyclic row order, (0,1), (0,2), ...,
// (1,2), ..., each rotation as small_svd.hpp gives it; then s and V sorted by
// decreasing s, ties in column order.
struct RowOrderSvd {
  Eigen::VectorXd s;
  Eigen::MatrixXd v;
  int sweeps = 0;
};
RowOrderSvd row_order_svd(const Eigen::MatrixXd& a) {
  const Eigen::Index n = a.cols();
  Eigen::MatrixXd g = a;
  Eigen::MatrixXd v = Eigen::MatrixXd::Identity(n, n);
  const double level =
      static_cast<double>(n) * kEps * std::sqrt(ngrc::fixed_order::squared_norm(g.data(), n * n));
  const double negligible = level * level;
  RowOrderSvd out;
  bool rotated = true;
  while (rotated && out.sweeps < ngrc::SmallSvd::kMaxSweeps) {
    rotated = false;
    for (Eigen::Index p = 0; p + 1 < n; ++p) {
      for (Eigen::Index q = p + 1; q < n; ++q) {
        double alpha = 0.0;
        double beta = 0.0;
        double gamma = 0.0;
        for (Eigen::Index i = 0; i < n; ++i) {
          alpha += g(i, p) * g(i, p);
          beta += g(i, q) * g(i, q);
          gamma += g(i, p) * g(i, q);
        }
        if (!(alpha > negligible && beta > negligible)) continue;
        if (!(std::abs(gamma) > kEps * std::sqrt(alpha) * std::sqrt(beta))) continue;
        rotated = true;
        const double zeta = (beta - alpha) / (2.0 * gamma);
        const double t = std::copysign(1.0, zeta) / (std::abs(zeta) + std::sqrt(1.0 + zeta * zeta));
        const double c = 1.0 / std::sqrt(1.0 + t * t);
        const double sn = c * t;
        for (Eigen::MatrixXd* m : {&g, &v}) {
          for (Eigen::Index i = 0; i < n; ++i) {
            const double x = (*m)(i, p);
            const double y = (*m)(i, q);
            (*m)(i, p) = c * x - sn * y;
            (*m)(i, q) = sn * x + c * y;
          }
        }
      }
    }
    ++out.sweeps;
  }
  std::vector<double> norm(static_cast<std::size_t>(n));
  for (Eigen::Index j = 0; j < n; ++j) {
    norm[static_cast<std::size_t>(j)] =
        std::sqrt(ngrc::fixed_order::squared_norm(g.col(j).data(), n));
  }
  std::vector<Eigen::Index> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::stable_sort(order.begin(), order.end(), [&](Eigen::Index x, Eigen::Index y) {
    return norm[static_cast<std::size_t>(x)] > norm[static_cast<std::size_t>(y)];
  });
  out.s.resize(n);
  out.v.resize(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index from = order[static_cast<std::size_t>(j)];
    out.s(j) = norm[static_cast<std::size_t>(from)];
    out.v.col(j) = v.col(from);
  }
  return out;
}

bool same_bits(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
  return x.rows() == y.rows() && x.cols() == y.cols() &&
         std::memcmp(x.data(), y.data(), sizeof(double) * static_cast<std::size_t>(x.size())) == 0;
}

}  // namespace

RC_GTEST_PROP(SmallSvdProperty, TheWavefrontOrderGivesTheBitsOfTheRowOrder, ()) {
  const Eigen::MatrixXd a = random_square(*rc::gen::inRange(1, 17));
  ngrc::SmallSvd svd;
  svd.compute(a);
  const RowOrderSvd reference = row_order_svd(a);
  RC_ASSERT(svd.sweeps() == reference.sweeps);
  RC_ASSERT(same_bits(svd.singular_values(), reference.s));
  RC_ASSERT(same_bits(svd.v(), reference.v));
}

RC_GTEST_PROP(SmallSvdProperty, MatchesEigensJacobiSvdAndTheDefinition, ()) {
  const Eigen::MatrixXd a = random_square(*rc::gen::inRange(1, 17));
  const Eigen::Index n = a.cols();
  ngrc::SmallSvd svd;
  svd.compute(a);
  RC_ASSERT(svd.converged());
  RC_ASSERT(svd.sweeps() <= ngrc::SmallSvd::kMaxSweeps);
  const Eigen::VectorXd& s = svd.singular_values();
  const Eigen::MatrixXd& v = svd.v();
  const Eigen::JacobiSVD<Eigen::MatrixXd> eigen(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const double s_max = eigen.singularValues()(0);
  const double tol = 16.0 * static_cast<double>(n) * kEps * std::max(s_max, 1e-300);
  for (Eigen::Index j = 0; j < n; ++j) {
    if (j > 0) RC_ASSERT(s(j) <= s(j - 1));
    RC_ASSERT(s(j) >= 0.0);
    RC_ASSERT(std::abs(s(j) - eigen.singularValues()(j)) <= tol);
    RC_ASSERT(std::abs((a * v.col(j)).norm() - s(j)) <= tol);
  }
  RC_ASSERT((v.transpose() * v - Eigen::MatrixXd::Identity(n, n)).cwiseAbs().maxCoeff() <=
            8.0 * static_cast<double>(n) * kEps);
  // U^T b for the columns well above rounding, where u_j is determined
  // (up to sign, fixed by v_j: u_j = A v_j / s_j).
  Eigen::MatrixXd b(n, 2);
  for (Eigen::Index i = 0; i < b.size(); ++i) b(i) = uniform(-1.0, 1.0);
  Eigen::MatrixXd ut_b;
  svd.apply_ut(b, ut_b);
  RC_ASSERT(ut_b.rows() == n);
  for (Eigen::Index j = 0; j < n; ++j) {
    if (s(j) > 0.0) {
      const Eigen::VectorXd u_j = a * v.col(j) / s(j);
      if (s(j) > 1e-6 * s_max) {
        RC_ASSERT((ut_b.row(j).transpose() - b.transpose() * u_j).cwiseAbs().maxCoeff() <= 1e-8);
      }
    } else {
      RC_ASSERT(ut_b.row(j).isZero(0.0));
    }
  }
}
