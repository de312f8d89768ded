// The ridge fit (ridge.hpp) against the normal equations solved naively, for
// random well-conditioned designs.
//
// fit_ridge solves  min_W || [O^T; sqrt(alpha) I] W^T - [Y^T; 0] ||_F  by a
// pivoted QR of the stacked design. The reference solves the normal
// equations of the same problem,
//
//     (O O^T + alpha I) W^T = O Y^T,
//
// by an LDL^T factorisation in long double. The designs are built as
// O = Q_1 diag(sigma) Q_2^T with sigma in [1, kappa_max] (Q_1, Q_2 random
// orthogonal), times a random scale, so kappa(O) <= kappa_max is known.
//
// Tolerance: the QR solution of a least-squares problem with condition kappa
// has a relative forward error of order eps (kappa + kappa^2 |r| / (|O| |W|));
// the long-double reference adds 1e-3 of that. With kappa <= 30 a bound of
// 64 eps kappa^2 (relative to |W| + |Y|/sigma_min, which covers the residual
// term) passes every correct solver by a wide margin, while any mistake in
// the formula (a transposed factor, a wrong alpha scaling, a dropped sample)
// gives errors of order one.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "generators.hpp"
#include "ngrc/core/ridge.hpp"

namespace {

using ngrc_property::uniform;
using LMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

constexpr double kKappaMax = 30.0;

Eigen::MatrixXd random_gaussian_like(Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index c = 0; c < cols; ++c)
    for (Eigen::Index r = 0; r < rows; ++r) m(r, c) = uniform(-1.0, 1.0);
  return m;
}

// A random orthogonal n x n matrix (Q of a random square matrix's QR).
Eigen::MatrixXd random_orthogonal(Eigen::Index n) {
  Eigen::MatrixXd a = random_gaussian_like(n, n);
  a.diagonal().array() += 3.0;  // keeps the draw far from singular
  return Eigen::HouseholderQR<Eigen::MatrixXd>(a).householderQ();
}

struct Problem {
  Eigen::MatrixXd features;  // n x M
  Eigen::MatrixXd targets;   // d_out x M
  double alpha = 0.0;
  double sigma_min = 1.0;  // smallest singular value of O
};

Problem random_problem() {
  const int n = *rc::gen::inRange(1, 9);
  const int m = n + *rc::gen::inRange(0, 3 * n + 4);  // M >= n: full rank at alpha = 0
  const int d_out = *rc::gen::inRange(1, 4);
  const double scale = std::pow(10.0, uniform(-2.0, 2.0));

  Eigen::VectorXd sigma(n);
  for (int i = 0; i < n; ++i) sigma(i) = scale * uniform(1.0, kKappaMax);
  sigma(0) = scale;  // sigma_min
  const Eigen::MatrixXd q1 = random_orthogonal(n);
  const Eigen::MatrixXd q2 = random_orthogonal(m).leftCols(n);
  Problem p;
  p.features = q1 * sigma.asDiagonal() * q2.transpose();
  p.sigma_min = scale;
  // Targets: a linear map of the features plus a residual, so the fit has
  // both a signal to recover and a non-zero least-squares residual.
  const Eigen::MatrixXd w_true = random_gaussian_like(d_out, n) * 3.0;
  p.targets = w_true * p.features + 0.1 * scale * random_gaussian_like(d_out, m);
  // alpha = 0 (plain least squares) or up to sigma_min^2 (ridge that still
  // keeps the stacked design's condition within kappa_max).
  p.alpha = *rc::gen::arbitrary<bool>() ? 0.0 : scale * scale * uniform(0.0, 1.0);
  return p;
}

// W from the normal equations in long double.
Eigen::MatrixXd naive_ridge(const Problem& p) {
  const LMatrix o = p.features.cast<long double>();
  const LMatrix y = p.targets.cast<long double>();
  LMatrix a = o * o.transpose();
  a.diagonal().array() += static_cast<long double>(p.alpha);
  const LMatrix rhs = o * y.transpose();
  const LMatrix wt = a.ldlt().solve(rhs);
  return wt.transpose().cast<double>();
}

RC_GTEST_PROP(RidgeProperty, FitEqualsTheNormalEquations, ()) {
  const Problem p = random_problem();
  const ngrc::RidgeFit fit = ngrc::fit_ridge(p.features, p.targets, p.alpha);
  RC_ASSERT(fit.ok());
  RC_ASSERT(fit.rank == static_cast<int>(p.features.rows()));
  RC_ASSERT(fit.samples == static_cast<int>(p.features.cols()));
  RC_ASSERT(fit.alpha == p.alpha);
  RC_ASSERT(fit.weights.rows() == p.targets.rows());
  RC_ASSERT(fit.weights.cols() == p.features.rows());

  const Eigen::MatrixXd expected = naive_ridge(p);
  const double eps = std::numeric_limits<double>::epsilon();
  const double reference = expected.norm() + p.targets.norm() / p.sigma_min;
  const double tol = 64.0 * eps * kKappaMax * kKappaMax * reference;
  RC_ASSERT((fit.weights - expected).norm() <= tol);

  // The reported training RMSE is that of the returned weights.
  const Eigen::MatrixXd residual = fit.weights * p.features - p.targets;
  const double rmse = std::sqrt(residual.squaredNorm() / static_cast<double>(residual.size()));
  RC_ASSERT(std::abs(fit.train_rmse - rmse) <= 1e-10 * (rmse + p.targets.norm()));
  RC_ASSERT(std::abs(ngrc::prediction_rmse(fit.weights, p.features, p.targets) - rmse) <=
            1e-12 * (rmse + p.targets.norm()));
  // The condition number is reported within its documented bounds:
  // kappa_1(R) lies within a factor n of kappa_2 of the stacked design.
  RC_ASSERT(fit.condition_number >= 1.0 - 1e-12);  // 1 for a single feature, to rounding
  RC_ASSERT(fit.condition_number <= static_cast<double>(p.features.rows()) * kKappaMax * 1.01);
}

RC_GTEST_PROP(RidgeProperty, ExactLinearDataAreRecovered, ()) {
  // Noise-free targets Y = W O with alpha = 0 give W back (to rounding).
  Problem p = random_problem();
  p.alpha = 0.0;
  const Eigen::MatrixXd w_true = random_gaussian_like(p.targets.rows(), p.features.rows());
  p.targets = w_true * p.features;
  const ngrc::RidgeFit fit = ngrc::fit_ridge(p.features, p.targets, 0.0);
  RC_ASSERT(fit.ok());
  const double tol = 64.0 * std::numeric_limits<double>::epsilon() * kKappaMax * w_true.norm();
  RC_ASSERT((fit.weights - w_true).norm() <= tol);
}

}  // namespace
