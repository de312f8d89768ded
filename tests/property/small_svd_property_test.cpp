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
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>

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

}  // namespace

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
