#include "ngrc/core/ridge.hpp"

#include <fmt/format.h>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "ngrc/core/error.hpp"

namespace ngrc {

std::string RidgeFit::brief_report() const {
  return fmt::format("{}: rank {}/{}, cond {:.3g}, alpha {:g}, {} samples, train rmse {:.3g}",
                     to_string(status), rank, weights.cols() > 0 ? weights.cols() : rank,
                     condition_number, alpha, samples, train_rmse);
}

double prediction_rmse(const Eigen::MatrixXd& weights, const Eigen::MatrixXd& features,
                       const Eigen::MatrixXd& targets) {
  if (targets.size() == 0) return 0.0;
  const Eigen::MatrixXd residual = weights * features - targets;
  return std::sqrt(residual.squaredNorm() / static_cast<double>(targets.size()));
}

RidgeFit fit_ridge(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets, double alpha) {
  if (!std::isfinite(alpha) || alpha < 0.0) {
    throw InputError(fmt::format("ridge: alpha must be finite and >= 0, got {}", alpha));
  }
  if (features.cols() != targets.cols()) {
    throw InputError(fmt::format("ridge: {} feature columns but {} target columns", features.cols(),
                                 targets.cols()));
  }
  RidgeFit fit;
  fit.alpha = alpha;
  fit.samples = static_cast<int>(features.cols());
  const Eigen::Index n = features.rows();
  const Eigen::Index m = features.cols();
  if (m == 0 || n == 0) {
    fit.status = FitStatus::no_data;
    return fit;
  }
  if (!features.allFinite() || !targets.allFinite()) {
    fit.status = FitStatus::non_finite;
    return fit;
  }

  // Stacked design A = [O^T; sqrt(alpha) I] (the second block only if alpha > 0).
  const Eigen::Index rows = alpha > 0.0 ? m + n : m;
  Eigen::MatrixXd design(rows, n);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(rows, targets.rows());
  design.topRows(m) = features.transpose();
  rhs.topRows(m) = targets.transpose();
  if (alpha > 0.0) {
    design.bottomRows(n) = std::sqrt(alpha) * Eigen::MatrixXd::Identity(n, n);
  }

  // Rank-revealing QR, A P = Q R, with the rank threshold of numpy's
  // matrix_rank: |r_kk| > max(rows, n) eps |r_11|.
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(rows, n);
  qr.setThreshold(static_cast<double>(std::max(rows, n)) * std::numeric_limits<double>::epsilon());
  qr.compute(design);
  fit.rank = static_cast<int>(qr.rank());
  if (fit.rank < n) {
    fit.condition_number = std::numeric_limits<double>::infinity();
    fit.status = FitStatus::rank_deficient;
    return fit;
  }
  // Condition number kappa_1(R) = |R|_1 |R^-1|_1 of the triangular factor,
  // computed exactly (n is small). kappa_2(A) = kappa_2(R), and kappa_1(R) is
  // within a factor n of it; a full SVD would cost several times the fit.
  const auto r = qr.matrixR().topLeftCorner(n, n).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd r_inv = r.solve(Eigen::MatrixXd::Identity(n, n));
  const Eigen::MatrixXd r_full = r;
  fit.condition_number =
      r_full.cwiseAbs().colwise().sum().maxCoeff() * r_inv.cwiseAbs().colwise().sum().maxCoeff();
  fit.weights = qr.solve(rhs).transpose();
  fit.status = FitStatus::ok;
  fit.train_rmse = prediction_rmse(fit.weights, features, targets);
  return fit;
}

void AlphaSearchOptions::validate() const {
  if (!std::isfinite(alpha_max) || alpha_max <= 0.0) {
    throw InputError(fmt::format("alpha search: alpha_max must be > 0, got {}", alpha_max));
  }
  if (!std::isfinite(log10_alpha_min) || std::pow(10.0, log10_alpha_min) >= alpha_max) {
    throw InputError(fmt::format(
        "alpha search: 10^log10_alpha_min must be below alpha_max, got log10_alpha_min = {}",
        log10_alpha_min));
  }
  if (!std::isfinite(log10_alpha_min) || log10_alpha_min < -300.0) {
    throw InputError(
        fmt::format("alpha search: log10_alpha_min must be in -300..0, got {}", log10_alpha_min));
  }
  if (points_per_decade < 1 || points_per_decade > kMaxPointsPerDecade) {
    throw InputError(fmt::format("alpha search: points_per_decade must be in 1..{}, got {}",
                                 kMaxPointsPerDecade, points_per_decade));
  }
  if (refine_iterations < 0 || refine_iterations > kMaxRefineIterations) {
    throw InputError(fmt::format("alpha search: refine_iterations must be in 0..{}, got {}",
                                 kMaxRefineIterations, refine_iterations));
  }
}

AlphaSearchResult select_alpha(const Eigen::MatrixXd& train_features,
                               const Eigen::MatrixXd& train_targets,
                               const Eigen::MatrixXd& test_features,
                               const Eigen::MatrixXd& test_targets,
                               const AlphaSearchOptions& options) {
  options.validate();
  if (train_features.cols() != train_targets.cols() ||
      test_features.cols() != test_targets.cols() ||
      train_features.rows() != test_features.rows() ||
      train_targets.rows() != test_targets.rows()) {
    throw InputError("alpha search: training and test matrices have inconsistent sizes");
  }
  if (test_features.cols() == 0) throw InputError("alpha search: needs at least one test sample");
  AlphaSearchResult best;
  if (train_features.cols() == 0 || !train_features.allFinite() || !train_targets.allFinite() ||
      !test_features.allFinite() || !test_targets.allFinite()) {
    best.fit = fit_ridge(train_features, train_targets, 0.0);
    best.test_rmse = std::numeric_limits<double>::quiet_NaN();
    return best;
  }

  // O_train^T = U S V^T.
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(train_features.transpose(),
                                           Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd.singularValues();
  const Eigen::MatrixXd c = svd.matrixU().transpose() * train_targets.transpose();  // r x d
  const Eigen::MatrixXd b = test_features.transpose() * svd.matrixV();              // M_te x r
  const Eigen::MatrixXd yt = test_targets.transpose();
  const double count = static_cast<double>(test_targets.size());
  const double tiny =
      s.size() > 0
          ? s(0) * static_cast<double>(std::max(train_features.rows(), train_features.cols())) *
                std::numeric_limits<double>::epsilon()
          : 0.0;
  const bool full_rank =
      s.size() == train_features.rows() && (s.size() == 0 || s(s.size() - 1) > tiny);

  // The residual b diag(filter) c - yt, stacked over outputs q, is
  // bc filter - y with bc = [b diag(c(:,0)); b diag(c(:,1)); ...]: one
  // matrix-vector product per candidate, without allocation.
  const Eigen::Index m_te = b.rows();
  const Eigen::Index d_out = c.cols();
  Eigen::MatrixXd bc(m_te * d_out, s.size());
  Eigen::VectorXd y_stacked(m_te * d_out);
  for (Eigen::Index q = 0; q < d_out; ++q) {
    bc.middleRows(q * m_te, m_te) = b * c.col(q).asDiagonal();
    y_stacked.segment(q * m_te, m_te) = yt.col(q);
  }
  Eigen::VectorXd filter(s.size());
  Eigen::VectorXd residual(m_te * d_out);
  auto rmse_at = [&](double alpha) {
    for (Eigen::Index i = 0; i < s.size(); ++i) {
      const double denom = s(i) * s(i) + alpha;
      filter(i) = (denom > 0.0 && s(i) > (alpha == 0.0 ? tiny : 0.0)) ? s(i) / denom : 0.0;
    }
    residual.noalias() = bc * filter;
    residual -= y_stacked;
    return std::sqrt(residual.squaredNorm() / count);
  };

  double best_alpha = std::numeric_limits<double>::quiet_NaN();
  double best_rmse = std::numeric_limits<double>::infinity();
  auto consider = [&](double alpha) {
    const double r = rmse_at(alpha);
    if (r < best_rmse || (r == best_rmse && alpha < best_alpha)) {
      best_rmse = r;
      best_alpha = alpha;
    }
    return r;
  };
  if (options.include_zero && full_rank) consider(0.0);
  const double lo = options.log10_alpha_min;
  const double hi = std::log10(options.alpha_max);
  const int n_grid = static_cast<int>(std::ceil((hi - lo) * options.points_per_decade - 1e-9)) + 1;
  const double step = (hi - lo) / (n_grid - 1);
  int best_index = -1;
  for (int g = 0; g < n_grid; ++g) {
    const double before = best_rmse;
    consider(std::pow(10.0, lo + step * g));
    if (best_rmse < before) best_index = g;
  }
  if (best_index >= 0 && options.refine_iterations > 0) {
    // Golden-section search in t = log10(alpha) between the grid neighbours.
    double a = lo + step * std::max(best_index - 1, 0);
    double d = lo + step * std::min(best_index + 1, n_grid - 1);
    constexpr double kInvPhi = 0.6180339887498949;
    double t1 = d - kInvPhi * (d - a);
    double t2 = a + kInvPhi * (d - a);
    double f1 = consider(std::pow(10.0, t1));
    double f2 = consider(std::pow(10.0, t2));
    for (int it = 0; it < options.refine_iterations; ++it) {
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
  best.alpha = best_alpha;
  best.fit = fit_ridge(train_features, train_targets, best_alpha);
  best.test_rmse = best.fit.ok() ? prediction_rmse(best.fit.weights, test_features, test_targets)
                                 : std::numeric_limits<double>::quiet_NaN();
  return best;
}

}  // namespace ngrc
