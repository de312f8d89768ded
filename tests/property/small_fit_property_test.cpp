// The small-design path of fit_ridge (fixed-max-size storage, ridge.hpp
// kSmallFitFeatures) against the general heap path fit_ridge_general: the
// same pivoted QR in other storage, so every reported number must be equal
// with ==, not to rounding: weights, rank, status, condition number, train
// RMSE, samples and the collinear relations.
//
// Designs cover the whole small range (1..16 features, 1..64 samples, 1..8
// outputs), values of mixed sign and magnitude, alpha = 0 and alpha > 0
// (10^-16 .. 10), and rank deficiency by construction: copies, multiples and
// sums of earlier features and zero features, and fewer samples than
// features. A single reordered sum in either path (Eigen choosing another
// kernel or another packet split for fixed-max storage) changes the last
// bits of the weights or kappa_1 in most cases, and == sees it.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "generators.hpp"
#include "ngrc/core/ridge.hpp"

namespace {

using ngrc_property::uniform;

struct Design {
  Eigen::MatrixXd features, targets;
  double alpha = 0.0;
};

Design random_design() {
  const int n = *rc::gen::inRange(1, static_cast<int>(ngrc::kSmallFitFeatures) + 1);
  const int m = *rc::gen::inRange(1, static_cast<int>(ngrc::kSmallFitSamples) + 1);
  const int d = *rc::gen::inRange(1, static_cast<int>(ngrc::kSmallFitOutputs) + 1);
  Design out;
  out.features.resize(n, m);
  const double scale = std::pow(10.0, uniform(-3.0, 3.0));
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) out.features(i, j) = scale * uniform(-1.0, 1.0);
  // Rank deficiency: some features copied, scaled, summed or zeroed.
  const int defects = *rc::gen::inRange(0, n);
  for (int t = 0; t < defects && n > 1; ++t) {
    const int target = *rc::gen::inRange(1, n);
    const int source = *rc::gen::inRange(0, target);
    switch (*rc::gen::inRange(0, 4)) {
      case 0: out.features.row(target) = out.features.row(source); break;
      case 1: out.features.row(target) = 0.3 * out.features.row(source); break;
      case 2: out.features.row(target) += out.features.row(source); break;
      default: out.features.row(target).setZero(); break;
    }
  }
  out.targets.resize(d, m);
  for (int j = 0; j < m; ++j)
    for (int q = 0; q < d; ++q) out.targets(q, j) = uniform(-2.0, 2.0);
  out.alpha = *rc::gen::inRange(0, 3) == 0 ? 0.0 : std::pow(10.0, uniform(-16.0, 1.0));
  return out;
}

void expect_identical(const ngrc::RidgeFit& small, const ngrc::RidgeFit& general) {
  RC_ASSERT(small.status == general.status);
  RC_ASSERT(small.rank == general.rank);
  RC_ASSERT(small.samples == general.samples);
  RC_ASSERT(small.alpha == general.alpha);
  // == on the bits: inf == inf, and a NaN (never expected) fails.
  RC_ASSERT(small.condition_number == general.condition_number);
  RC_ASSERT(small.train_rmse == general.train_rmse);
  RC_ASSERT(small.weights.rows() == general.weights.rows());
  RC_ASSERT(small.weights.cols() == general.weights.cols());
  RC_ASSERT((small.weights.array() == general.weights.array()).all());
  RC_ASSERT(small.relations.size() == general.relations.size());
  for (std::size_t r = 0; r < small.relations.size(); ++r) {
    RC_ASSERT(small.relations[r].feature == general.relations[r].feature);
    RC_ASSERT(small.relations[r].terms == general.relations[r].terms);
  }
}

RC_GTEST_PROP(SmallFitProperty, IsTheGeneralFitBitForBit, ()) {
  const Design design = random_design();
  expect_identical(ngrc::fit_ridge(design.features, design.targets, design.alpha),
                   ngrc::fit_ridge_general(design.features, design.targets, design.alpha));
}

// The paper's shape, 7 features x 10 samples, one output, at every alpha
// kind: the case the fixed-size path is for.
RC_GTEST_PROP(SmallFitProperty, IsTheGeneralFitBitForBitAtTheHenonShape, ()) {
  Eigen::MatrixXd features(7, 10);
  Eigen::MatrixXd targets(1, 10);
  for (int j = 0; j < 10; ++j) {
    const double x = uniform(-1.3, 1.3);
    const double y = uniform(-0.4, 0.4);
    features.col(j) << 1.0, x, y, uniform(-1.0, 1.0), x * x, x * y, y * y;
    targets(0, j) = 1.0 - 1.4 * x * x + y + 1e-3 * uniform(-1.0, 1.0);
  }
  const double alpha = *rc::gen::inRange(0, 2) == 0 ? 0.0 : std::pow(10.0, uniform(-16.0, 0.0));
  expect_identical(ngrc::fit_ridge(features, targets, alpha),
                   ngrc::fit_ridge_general(features, targets, alpha));
}

}  // namespace
