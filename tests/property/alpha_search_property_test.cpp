// The alpha search (ridge.hpp, select_alpha) against the naive search it
// replaces: the same candidates (alpha = 0, the log grid, golden-section
// refinement), each scored by a fresh fit_ridge and prediction_rmse.
//
// select_alpha scores a candidate from one factorisation (the QR of the design
// and the SVD of its R factor, the test set projected once), so its RMSE
// curve equals the naive one to rounding, relative error a few eps * kappa^2
// with kappa <= 30 here. Comparisons between candidates can then tip the other
// way only where the curve is flat to rounding, so the checks compare RMSEs
// (which are flat there), not alphas:
// (all up to an absolute rounding term, 1e-12 of the RMS test target):
//  - the fast test RMSE is that of a refit at the fast alpha (1e-10),
//  - no naive grid value is better than the fast result (1e-10),
//  - the fast and naive searches end at the same RMSE (1e-8: the golden
//    section's final bracket, 5e-9 decades, costs O(1e-17) in a smooth bowl;
//    a different local minimum would cost far more),
//  - the returned fit has the weights, rank and status of fit_ridge at that
//    alpha (64 eps kappa^2), and a condition number within the documented
//    factor n of kappa_1.
// Any mistake in the projection (a dropped output, a wrong filter, the tail
// of Q_b^T y left out) moves the RMSEs at order one.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "generators.hpp"
#include "ngrc/core/ridge.hpp"

namespace {

using ngrc_property::uniform;

constexpr double kKappaMax = 30.0;

Eigen::MatrixXd random_uniform(Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index c = 0; c < cols; ++c)
    for (Eigen::Index r = 0; r < rows; ++r) m(r, c) = uniform(-1.0, 1.0);
  return m;
}

Eigen::MatrixXd random_orthogonal(Eigen::Index n) {
  Eigen::MatrixXd a = random_uniform(n, n);
  a.diagonal().array() += 3.0;
  return Eigen::HouseholderQR<Eigen::MatrixXd>(a).householderQ();
}

struct Problem {
  Eigen::MatrixXd train_features, train_targets, test_features, test_targets;
};

// O_train = Q_1 diag(sigma) Q_2^T with kappa <= 30; targets W O + noise, the
// noise large enough that some alpha > 0 can win.
Problem random_problem() {
  const int n = *rc::gen::inRange(1, 9);
  const int m = n + *rc::gen::inRange(0, 2 * n + 4);
  const int m_test = *rc::gen::inRange(1, 60);
  const int d_out = *rc::gen::inRange(1, 4);
  const double scale = std::pow(10.0, uniform(-2.0, 2.0));
  Eigen::VectorXd sigma(n);
  for (int i = 0; i < n; ++i) sigma(i) = scale * uniform(1.0, kKappaMax);
  sigma(0) = scale;
  Problem p;
  p.train_features =
      random_orthogonal(n) * sigma.asDiagonal() * random_orthogonal(m).leftCols(n).transpose();
  p.test_features = scale * kKappaMax * random_uniform(n, m_test);
  const Eigen::MatrixXd w = random_uniform(d_out, n) * 3.0;
  const double noise = scale * std::pow(10.0, uniform(-6.0, 0.0));
  p.train_targets = w * p.train_features + noise * random_uniform(d_out, m);
  p.test_targets = w * p.test_features + noise * random_uniform(d_out, m_test);
  return p;
}

ngrc::AlphaSearchOptions random_options(double scale) {
  ngrc::AlphaSearchOptions o;
  o.alpha_max = scale * scale * std::pow(10.0, uniform(-2.0, 2.0));
  o.log10_alpha_min = std::floor(std::log10(o.alpha_max)) - *rc::gen::inRange(2, 20);
  o.points_per_decade = *rc::gen::inRange(1, 6);
  o.refine_iterations = *rc::gen::inRange(0, 41);
  o.include_zero = *rc::gen::arbitrary<bool>();
  return o;
}

// The old select_alpha: the same candidates, each a fresh fit.
struct Naive {
  double alpha = std::numeric_limits<double>::quiet_NaN();
  double rmse = std::numeric_limits<double>::infinity();
  double grid_min = std::numeric_limits<double>::infinity();
};
Naive naive_search(const Problem& p, const ngrc::AlphaSearchOptions& o) {
  Naive best;
  auto consider = [&](double alpha) {
    const ngrc::RidgeFit fit = ngrc::fit_ridge(p.train_features, p.train_targets, alpha);
    const double r = fit.ok() ? ngrc::prediction_rmse(fit.weights, p.test_features, p.test_targets)
                              : std::numeric_limits<double>::infinity();
    if (r < best.rmse || (r == best.rmse && alpha < best.alpha)) {
      best.rmse = r;
      best.alpha = alpha;
    }
    return r;
  };
  if (o.include_zero) consider(0.0);
  const double lo = o.log10_alpha_min;
  const double hi = std::log10(o.alpha_max);
  const int n_grid = static_cast<int>(std::ceil((hi - lo) * o.points_per_decade - 1e-9)) + 1;
  const double step = (hi - lo) / (n_grid - 1);
  int best_index = -1;
  for (int g = 0; g < n_grid; ++g) {
    const double before = best.rmse;
    best.grid_min = std::min(best.grid_min, consider(std::pow(10.0, lo + step * g)));
    if (best.rmse < before) best_index = g;
  }
  if (best_index >= 0 && o.refine_iterations > 0) {
    double a = lo + step * std::max(best_index - 1, 0);
    double d = lo + step * std::min(best_index + 1, n_grid - 1);
    constexpr double kInvPhi = 0.6180339887498949;
    double t1 = d - kInvPhi * (d - a);
    double t2 = a + kInvPhi * (d - a);
    double f1 = consider(std::pow(10.0, t1));
    double f2 = consider(std::pow(10.0, t2));
    for (int it = 0; it < o.refine_iterations; ++it) {
      if (f1 <= f2) {
        d = t2;
        t2 = t1;
        f2 = f1;
        t1 = d - kInvPhi * (d - a);
        f1 = consider(std::pow(10.0, t1));
      } else {
        a = t1;
        t1 = t2;
        f1 = f2;
        t2 = a + kInvPhi * (d - a);
        f2 = consider(std::pow(10.0, t2));
      }
    }
  }
  return best;
}

// The fast search's test RMSE against fit_ridge refit at its alpha and
// against the naive search (its grid minimum, its final RMSE): relative
// `rel` (1e-8 to the naive final RMSE, whose golden-section steps run in
// other arithmetic) plus `rounding` times the RMS test target.
// Returns the refit.
ngrc::RidgeFit check_test_rmse(const Problem& p, const ngrc::AlphaSearchResult& fast,
                               const Naive& naive, double rel, double rounding) {
  ngrc::RidgeFit refit = ngrc::fit_ridge(p.train_features, p.train_targets, fast.alpha);
  RC_ASSERT(refit.ok());
  const double refit_rmse = ngrc::prediction_rmse(refit.weights, p.test_features, p.test_targets);
  const double y_rms =
      p.test_targets.norm() / std::sqrt(static_cast<double>(p.test_targets.size()));
  const double absolute = rounding * y_rms;
  RC_ASSERT(std::abs(fast.test_rmse - refit_rmse) <= rel * refit_rmse + absolute);
  RC_ASSERT(fast.test_rmse <= naive.grid_min * (1.0 + rel) + absolute);
  RC_ASSERT(std::abs(fast.test_rmse - naive.rmse) <= 1e-8 * naive.rmse + absolute);
  return refit;
}

RC_GTEST_PROP(AlphaSearchProperty, EqualsTheNaivePerCandidateRefit, ()) {
  const Problem p = random_problem();
  const double scale = p.train_features.norm();
  const ngrc::AlphaSearchOptions o = random_options(scale / kKappaMax);
  const ngrc::AlphaSearchResult fast =
      ngrc::select_alpha(p.train_features, p.train_targets, p.test_features, p.test_targets, o);
  const Naive naive = naive_search(p, o);
  RC_ASSERT(fast.fit.ok());
  RC_ASSERT(fast.fit.alpha == fast.alpha);
  RC_ASSERT(fast.alpha >= 0.0);
  RC_ASSERT(fast.alpha <= o.alpha_max * (1.0 + 1e-12));

  // RMSEs carry an absolute rounding error of the size of eps kappa^2 times
  // the targets (the residual W O - Y cancels); 1e-12 of the RMS test target
  // covers it and stays 1e4 below the smallest noise level drawn.
  const ngrc::RidgeFit refit = check_test_rmse(p, fast, naive, 1e-10, 1e-12);

  const double eps = std::numeric_limits<double>::epsilon();
  const double tol = 64.0 * eps * kKappaMax * kKappaMax *
                     (refit.weights.norm() + p.train_targets.norm() * kKappaMax / scale);
  RC_ASSERT((fast.fit.weights - refit.weights).norm() <= tol);
  RC_ASSERT(fast.fit.rank == refit.rank);
  RC_ASSERT(fast.fit.samples == refit.samples);
  RC_ASSERT(std::abs(fast.fit.train_rmse - refit.train_rmse) <=
            1e-10 * (refit.train_rmse + p.train_targets.norm()));
  if (fast.alpha == 0.0) {
    // The QR of fit_ridge itself: bit for bit.
    RC_ASSERT(fast.fit.weights == refit.weights);
    RC_ASSERT(fast.fit.condition_number == refit.condition_number);
  } else {
    // kappa_2 of the stacked design, within a factor n of kappa_1(R).
    const double n = static_cast<double>(p.train_features.rows());
    RC_ASSERT(fast.fit.condition_number >= refit.condition_number / n * (1.0 - 1e-9));
    RC_ASSERT(fast.fit.condition_number <= refit.condition_number * n * (1.0 + 1e-9));
  }
}

// Fewer training samples than features (M < n, rank M): the search factors
// R P^T (M x n) padded with zero rows to n x n and keeps the M leading
// singular triplets. alpha = 0 cannot be chosen (the design is rank
// deficient), and alpha stays >= 1e-6 sigma_max^2, so the stacked design of
// every candidate has kappa_2 <= 1e3 + 1 and the fit of fit_ridge is
// accurate to 64 eps 1e6 relative.
RC_GTEST_PROP(AlphaSearchProperty, FewerSamplesThanFeaturesEqualsTheNaiveRefit, ()) {
  const int n = *rc::gen::inRange(2, 13);
  const int m = *rc::gen::inRange(1, n);
  const int m_test = *rc::gen::inRange(1, 40);
  const int d_out = *rc::gen::inRange(1, 4);
  const double scale = std::pow(10.0, uniform(-2.0, 2.0));
  Eigen::VectorXd sigma(m);
  for (int i = 0; i < m; ++i) sigma(i) = scale * uniform(1.0, kKappaMax);
  sigma(0) = scale * kKappaMax;
  Problem p;
  p.train_features =
      random_orthogonal(n).leftCols(m) * sigma.asDiagonal() * random_orthogonal(m).transpose();
  p.test_features = scale * random_uniform(n, m_test);
  const Eigen::MatrixXd w = random_uniform(d_out, n) * 3.0;
  const double noise = scale * std::pow(10.0, uniform(-6.0, 0.0));
  p.train_targets = w * p.train_features + noise * random_uniform(d_out, m);
  p.test_targets = w * p.test_features + noise * random_uniform(d_out, m_test);

  const double s_max = scale * kKappaMax;
  ngrc::AlphaSearchOptions o;
  o.alpha_max = s_max * s_max * std::pow(10.0, uniform(-2.0, 0.0));
  o.log10_alpha_min = std::ceil(std::log10(1e-6 * s_max * s_max));
  o.points_per_decade = *rc::gen::inRange(1, 6);
  o.refine_iterations = *rc::gen::inRange(0, 41);
  o.include_zero = *rc::gen::arbitrary<bool>();
  const ngrc::AlphaSearchResult fast =
      ngrc::select_alpha(p.train_features, p.train_targets, p.test_features, p.test_targets, o);
  const Naive naive = naive_search(p, o);
  RC_ASSERT(fast.fit.ok());
  RC_ASSERT(fast.alpha > 0.0);
  RC_ASSERT(fast.fit.rank == n);

  const ngrc::RidgeFit refit = check_test_rmse(p, fast, naive, 1e-9, 1e-10);
  const double eps = std::numeric_limits<double>::epsilon();
  RC_ASSERT((fast.fit.weights - refit.weights).norm() <=
            64.0 * eps * 1e6 * (refit.weights.norm() + p.train_targets.norm() / scale));
}

}  // namespace
