#include "ngrc/core/ridge.hpp"

#include <fmt/format.h>
#include <Eigen/Householder>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <atomic>
#include <cassert>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <thread>
#include <vector>

#include "all_finite.hpp"
#include "fixed_order.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/pivoted_qr.hpp"
#include "ngrc/core/small_svd.hpp"

namespace ngrc {

std::string RidgeFit::brief_report() const {
  return fmt::format("{}: rank {}/{}, cond {:.3g}, alpha {:g}, {} samples, train rmse {:.3g}",
                     to_string(status), rank, weights.cols() > 0 ? weights.cols() : rank,
                     condition_number, alpha, samples, train_rmse);
}

std::string FeatureRelation::describe(const std::vector<std::string>& names) const {
  const auto name = [&](int j) {
    return j >= 0 && static_cast<std::size_t>(j) < names.size() ? names[static_cast<std::size_t>(j)]
                                                                : fmt::format("feature {}", j);
  };
  if (terms.empty()) return fmt::format("{} = 0", name(feature));
  std::string rhs;
  for (std::size_t t = 0; t < terms.size(); ++t) {
    const auto [j, c] = terms[t];
    const double mag = std::abs(c);
    if (t == 0) {
      rhs += c < 0.0 ? "-" : "";
    } else {
      rhs += c < 0.0 ? " - " : " + ";
    }
    rhs += fmt::format("{:.6g} * {}", mag, name(j));
  }
  return fmt::format("{} = {}", name(feature), rhs);
}

namespace {

// The relations behind a rank gap of `gap` in a design whose right singular
// vectors and singular values are those of O^T diag(1 / scale): the scaled
// design itself (collinear_features), or the R factor of its QR (the
// blocked fit), since Q^T is orthogonal.
std::vector<FeatureRelation> relations_of_scaled_design(const Eigen::MatrixXd& design,
                                                        const Eigen::VectorXd& scale, int gap) {
  const Eigen::Index n = design.cols();
  std::vector<FeatureRelation> relations;
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(design, Eigen::ComputeThinV);
  // Singular values are sorted decreasingly: the null space is at the end.
  Eigen::MatrixXd basis = svd.matrixV().rightCols(gap).transpose();  // gap x n
  // Reduced row echelon form, pivots in feature order (partial pivoting
  // within the column).
  constexpr double kTiny = 1e-8;
  std::vector<Eigen::Index> pivots;
  Eigen::Index row = 0;
  for (Eigen::Index j = 0; j < n && row < gap; ++j) {
    Eigen::Index best = row;
    basis.col(j).segment(row, gap - row).cwiseAbs().maxCoeff(&best);
    best += row;
    if (std::abs(basis(best, j)) <= kTiny) continue;
    basis.row(row).swap(basis.row(best));
    basis.row(row) /= basis(row, j);
    for (Eigen::Index r = 0; r < gap; ++r) {
      if (r != row) basis.row(r) -= basis(r, j) * basis.row(row);
    }
    pivots.push_back(j);
    ++row;
  }
  for (Eigen::Index r = 0; r < row; ++r) {
    // sum_j basis(r, j) * column_j / scale_j = 0 with basis(r, p) = 1, so
    // column_p = -sum_{j != p} basis(r, j) * scale_p / scale_j * column_j.
    const Eigen::Index p = pivots[static_cast<std::size_t>(r)];
    FeatureRelation rel;
    rel.feature = static_cast<int>(p);
    for (Eigen::Index j = 0; j < n; ++j) {
      if (j == p || std::abs(basis(r, j)) <= kTiny) continue;
      rel.terms.emplace_back(static_cast<int>(j), -basis(r, j) * scale(p) / scale(j));
    }
    relations.push_back(std::move(rel));
  }
  return relations;
}

// The column scaling of collinear_features: the norm of each feature over
// the samples (1 for a zero feature). A relation among features of very
// different sizes (c = 1 beside x^2 ~ 1e-6) is found as well as one among
// features of one size.
Eigen::VectorXd feature_scale(const Eigen::MatrixXd& features) {
  Eigen::VectorXd scale = features.rowwise().norm();
  for (Eigen::Index j = 0; j < scale.size(); ++j) {
    if (!(scale(j) > 0.0)) scale(j) = 1.0;
  }
  return scale;
}

}  // namespace

std::vector<FeatureRelation> collinear_features(const Eigen::MatrixXd& features, int gap) {
  const Eigen::Index n = features.rows();
  if (gap <= 0 || n == 0 || features.cols() == 0) return {};
  gap = static_cast<int>(std::min<Eigen::Index>(gap, n));
  const Eigen::VectorXd scale = feature_scale(features);
  const Eigen::MatrixXd design = features.transpose() * scale.cwiseInverse().asDiagonal();
  return relations_of_scaled_design(design, scale, gap);
}

namespace {

// Up to PivotedQr::kMaxCols features the residual and its sums run in one
// fixed order (fixed_order.hpp), the same bits on every instruction set;
// larger designs use Eigen's vectorised product and reductions.
bool fixed_order_design(Eigen::Index features) {
  return features <= PivotedQr::kMaxCols;
}

// residual = W O - Y (d_out x M, reused when it has the shape). In fixed
// order each prediction sums over the features in turn; otherwise W O is
// evaluated on its own, as in the expression W O - Y.
// The fixed-order residual on the raw column-major arrays: w (d x n), o
// (n x m), y and r (d x m). They never overlap, so the weights stay in
// registers from one sample to the next; N = n at compile time for the
// common sizes (Eigen::Dynamic: read from `features`).
template <int N>
void fixed_order_residual(const double* __restrict w, const double* __restrict o,
                          const double* __restrict y, double* __restrict r, Eigen::Index features,
                          Eigen::Index d, Eigen::Index m) {
  const Eigen::Index n = N == Eigen::Dynamic ? features : N;
  for (Eigen::Index t = 0; t < m; ++t, o += n, y += d, r += d) {
    for (Eigen::Index q = 0; q < d; ++q) {
      double acc = 0.0;
      for (Eigen::Index i = 0; i < n; ++i) acc += w[q + i * d] * o[i];
      r[q] = acc - y[q];
    }
  }
}

void residual_into(Eigen::MatrixXd& residual, const Eigen::MatrixXd& weights,
                   const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets) {
  residual.resize(targets.rows(), targets.cols());
  const Eigen::Index n = features.rows();
  if (!fixed_order_design(n)) {
    residual.noalias() = weights * features;
    residual -= targets;
    return;
  }
  // Each prediction sums w_q0 o_0 + w_q1 o_1 + ... from 0.0, in that order.
  const auto kernel = n == 7    ? &fixed_order_residual<7>
                      : n == 4  ? &fixed_order_residual<4>
                      : n == 10 ? &fixed_order_residual<10>
                                : &fixed_order_residual<Eigen::Dynamic>;
  kernel(weights.data(), features.data(), targets.data(), residual.data(), n, targets.rows(),
         targets.cols());
}

// The sum of the squares of every entry of `m`, for a design of `features`
// features.
double residual_squared_sum(const Eigen::MatrixXd& m, Eigen::Index features) {
  return fixed_order_design(features) ? fixed_order::squared_norm(m.data(), m.size())
                                      : m.squaredNorm();
}

}  // namespace

void prediction_nrmse(const Eigen::MatrixXd& weights, const Eigen::MatrixXd& features,
                      const Eigen::MatrixXd& targets, NrmseStorage& storage, PredictionNrmse& out) {
  out.per_output.clear();
  out.pooled = 0.0;
  out.rmse = 0.0;
  if (targets.size() == 0) return;
  const Eigen::Index n = features.rows();
  Eigen::MatrixXd& residual = storage.residual;
  residual_into(residual, weights, features, targets);
  const Eigen::Index d = targets.rows();
  const Eigen::Index m = targets.cols();
  const bool fixed = fixed_order_design(n);
  if (fixed) {
    // mean_q = (sum_t y_qt) / M, t in turn.
    storage.mean.resize(d);
    for (Eigen::Index q = 0; q < d; ++q) {
      double sum = 0.0;
      for (Eigen::Index t = 0; t < m; ++t) sum += targets(q, t);
      storage.mean(q) = sum / static_cast<double>(m);
    }
  } else {
    storage.mean = targets.rowwise().mean();
  }
  storage.spread = targets.colwise() - storage.mean;
  const Eigen::MatrixXd& spread = storage.spread;
  const auto ratio = [](double err2, double var2) {
    if (var2 > 0.0) return std::sqrt(err2 / var2);
    return err2 == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
  };
  // Sum over the samples of row q of `a`, squared: t in turn when fixed.
  const auto row_squares = [&](const Eigen::MatrixXd& a, Eigen::Index q) {
    if (!fixed) return a.row(q).squaredNorm();
    double sum = 0.0;
    for (Eigen::Index t = 0; t < m; ++t) sum += a(q, t) * a(q, t);
    return sum;
  };
  for (Eigen::Index q = 0; q < d; ++q) {
    out.per_output.push_back(ratio(row_squares(residual, q), row_squares(spread, q)));
  }
  const double err2 = residual_squared_sum(residual, n);
  out.pooled = ratio(err2, residual_squared_sum(spread, n));
  out.rmse = std::sqrt(err2 / static_cast<double>(targets.size()));
}

PredictionNrmse prediction_nrmse(const Eigen::MatrixXd& weights, const Eigen::MatrixXd& features,
                                 const Eigen::MatrixXd& targets) {
  NrmseStorage storage;
  PredictionNrmse out;
  prediction_nrmse(weights, features, targets, storage, out);
  return out;
}

namespace {

// The checks and statuses shared by both fits: throws for a bad alpha or
// mismatched sizes, sets alpha and samples, and returns false with the
// status set when there is nothing to factor.
bool prepare_fit(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets, double alpha,
                 RidgeFit& fit) {
  if (!std::isfinite(alpha) || alpha < 0.0) {
    throw InputError(fmt::format("ridge: alpha must be finite and >= 0, got {}", alpha));
  }
  if (features.cols() != targets.cols()) {
    throw InputError(fmt::format("ridge: {} feature columns but {} target columns", features.cols(),
                                 targets.cols()));
  }
  fit.alpha = alpha;
  fit.samples = static_cast<int>(features.cols());
  if (features.cols() == 0 || features.rows() == 0) {
    fit.status = FitStatus::no_data;
    return false;
  }
  if (!detail::all_finite(features) || !detail::all_finite(targets)) {
    fit.status = FitStatus::non_finite;
    return false;
  }
  return true;
}

// The rank threshold of numpy's matrix_rank, |r_kk| > max(rows, n) eps |r_11|.
double rank_threshold(Eigen::Index rows, Eigen::Index n) {
  return static_cast<double>(std::max(rows, n)) * std::numeric_limits<double>::epsilon();
}

// kappa_1(R) = |R|_1 |R^-1|_1 of the n x n upper triangle of `r`, computed
// exactly (n is small). kappa_2(A) = kappa_2(R), and kappa_1(R) is within a
// factor n of it; a full SVD would cost several times the fit. r_full and
// r_inv are storage (reused when already n x n).
template <class R>
double condition_1(const R& factor, Eigen::Index n, Eigen::MatrixXd& r_full,
                   Eigen::MatrixXd& r_inv) {
  const auto r = factor.topLeftCorner(n, n).template triangularView<Eigen::Upper>();
  // R^-1 = R \ I, as r.solve(I) evaluates it.
  r_inv.setIdentity(n, n);
  r.solveInPlace(r_inv);
  r_full = r;
  return r_full.cwiseAbs().colwise().sum().maxCoeff() * r_inv.cwiseAbs().colwise().sum().maxCoeff();
}

// sqrt( sum (W O - Y)^2 / (d_out M) ), the residual W O - Y in `residual`
// (reused when already d_out x M); prediction_rmse is this.
double rmse_into(Eigen::MatrixXd& residual, const Eigen::MatrixXd& weights,
                 const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets) {
  if (targets.size() == 0) return 0.0;
  residual_into(residual, weights, features, targets);
  return std::sqrt(residual_squared_sum(residual, features.rows()) /
                   static_cast<double>(targets.size()));
}

using ColPivQR = Eigen::ColPivHouseholderQR<Eigen::MatrixXd>;

// The rank-revealing QR of a design A (rows x n), A P = Q R, with the rank
// threshold of rank_threshold. `design` may be an expression (O^T): it is
// evaluated straight into the QR's storage.
template <class Design>
void factor_design(ColPivQR& qr, const Design& design) {
  qr.setThreshold(rank_threshold(design.rows(), design.cols()));
  qr.compute(design);
}

// The storage of one small fit (RidgeWorkspace): every matrix is resized to
// the fit's shape, which reuses it when the shape repeats.
struct FitStorage {
  Eigen::MatrixXd design;  // [O^T; sqrt(alpha) I], alpha > 0 only
  PivotedQr small_qr;      // up to PivotedQr::kMaxCols features
  ColPivQR qr;             // more features
  Eigen::MatrixXd qty;     // Q^T [Y^T; 0], then the solution in pivoted order
  Eigen::RowVectorXd reflector_work;
  Eigen::MatrixXd r_full;
  Eigen::MatrixXd r_inv;
  Eigen::MatrixXd residual;
};

// The status of a fit whose design has rank `rank` < n: no weights, and
// with as many samples as features the gap is structural, so it is named.
void set_rank_deficient(const Eigen::MatrixXd& features, Eigen::Index rank, RidgeFit& fit) {
  const Eigen::Index n = features.rows();
  fit.rank = static_cast<int>(rank);
  fit.condition_number = std::numeric_limits<double>::infinity();
  fit.status = FitStatus::rank_deficient;
  fit.weights.resize(0, 0);
  if (features.cols() >= n)
    fit.relations = collinear_features(features, static_cast<int>(n - rank));
}

// [Y^T; 0] (rows x d_out) in `c`: the targets of the design's rows, the
// ridge rows' targets 0.
void stacked_targets(const Eigen::MatrixXd& targets, Eigen::Index rows, Eigen::MatrixXd& c) {
  const Eigen::Index m = targets.cols();
  c.resize(rows, targets.rows());
  c.topRows(m) = targets.transpose();
  c.bottomRows(rows - m).setZero();
}

// kappa_1(R) and the solution z of R z = Q^T [Y^T; 0] in pivoted order in
// the leading nonzero pivots rows of `c` (which holds [Y^T; 0]), for Eigen's
// QR: by the steps of ColPivHouseholderQR::solve (Q^T applied to the
// targets, back substitution on the leading nonzeroPivots() rows), bit for
// bit, on reused storage. Returns the number of nonzero pivots.
Eigen::Index condition_and_solve(FitStorage& ws, const ColPivQR& qr, Eigen::MatrixXd& c,
                                 double& condition_number) {
  condition_number = condition_1(qr.matrixR(), qr.cols(), ws.r_full, ws.r_inv);
  const Eigen::Index pivots = qr.nonzeroPivots();
  if (pivots > 0) {
    qr.householderQ().setLength(pivots).adjoint().applyThisOnTheLeft(c, ws.reflector_work);
    qr.matrixQR()
        .topLeftCorner(pivots, pivots)
        .triangularView<Eigen::Upper>()
        .solveInPlace(c.topRows(pivots));
  }
  return pivots;
}

// The same for the small-design QR (pivoted_qr.hpp), by its own steps in the
// same order.
Eigen::Index condition_and_solve(FitStorage& /*ws*/, const PivotedQr& qr, Eigen::MatrixXd& c,
                                 double& condition_number) {
  condition_number = qr.condition_1();
  const Eigen::Index pivots = qr.nonzero_pivots();
  qr.apply_qt(c, pivots);
  qr.solve_upper(c, pivots);
  return pivots;
}

Eigen::Index pivot_column(const ColPivQR& qr, Eigen::Index i) {
  return qr.colsPermutation().indices()(i);
}
Eigen::Index pivot_column(const PivotedQr& qr, Eigen::Index i) {
  return qr.permutation(i);
}

// Rank, kappa_1(R), weights and training RMSE of `fit` from the QR of its
// design A = [O^T; sqrt(alpha) I] (or O^T; A's rows past M are the ridge
// rows, whose targets are 0), in the storage of `ws`. The weights are
// qr.solve([Y^T; 0])^T: z from condition_and_solve, then the inverse column
// permutation (zero for the pivots past the nonzero ones).
template <class Qr>
void finish_fit_from_qr(FitStorage& ws, const Qr& qr, const Eigen::MatrixXd& features,
                        const Eigen::MatrixXd& targets, RidgeFit& fit) {
  const Eigen::Index n = features.rows();
  if (qr.rank() < n) {
    set_rank_deficient(features, qr.rank(), fit);
    return;
  }
  fit.rank = static_cast<int>(n);
  Eigen::MatrixXd& c = ws.qty;
  stacked_targets(targets, qr.rows(), c);
  const Eigen::Index pivots = condition_and_solve(ws, qr, c, fit.condition_number);
  fit.weights.resize(targets.rows(), n);
  for (Eigen::Index i = 0; i < pivots; ++i)
    fit.weights.col(pivot_column(qr, i)) = c.row(i).transpose();
  for (Eigen::Index i = pivots; i < n; ++i) fit.weights.col(pivot_column(qr, i)).setZero();
  fit.status = FitStatus::ok;
  fit.train_rmse = rmse_into(ws.residual, fit.weights, features, targets);
}

// fit_ridge below kBlockedFitValues, in the storage of `ws`; every field of
// `fit` is set. Designs of up to PivotedQr::kMaxCols features are factored
// by PivotedQr, larger ones by Eigen's ColPivHouseholderQR.
void fit_small(FitStorage& ws, const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets,
               double alpha, RidgeFit& fit) {
  fit.rank = 0;
  fit.condition_number = 0.0;
  fit.train_rmse = 0.0;
  fit.relations.clear();
  if (!prepare_fit(features, targets, alpha, fit)) {
    fit.weights.resize(0, 0);
    return;
  }
  const Eigen::Index n = features.rows();
  const Eigen::Index m = features.cols();
  const bool small = n <= PivotedQr::kMaxCols;
  if (alpha > 0.0) {
    // Stacked design A = [O^T; sqrt(alpha) I].
    ws.design.resize(m + n, n);
    ws.design.topRows(m) = features.transpose();
    ws.design.bottomRows(n) = std::sqrt(alpha) * Eigen::MatrixXd::Identity(n, n);
    if (small) {
      ws.small_qr.compute(ws.design, rank_threshold(m + n, n));
    } else {
      factor_design(ws.qr, ws.design);
    }
  } else if (small) {
    ws.small_qr.compute(features.transpose(), rank_threshold(m, n));
  } else {
    factor_design(ws.qr, features.transpose());
  }
  if (small) {
    finish_fit_from_qr(ws, ws.small_qr, features, targets, fit);
  } else {
    finish_fit_from_qr(ws, ws.qr, features, targets, fit);
  }
}

}  // namespace

double prediction_rmse(const Eigen::MatrixXd& weights, const Eigen::MatrixXd& features,
                       const Eigen::MatrixXd& targets) {
  Eigen::MatrixXd residual;
  return rmse_into(residual, weights, features, targets);
}

RidgeFit fit_ridge(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets, double alpha) {
  if (features.size() >= kBlockedFitValues) return fit_ridge_blocked(features, targets, alpha);
  FitStorage ws;
  RidgeFit fit;
  fit_small(ws, features, targets, alpha, fit);
  return fit;
}

struct RidgeWorkspace::Impl {
  FitStorage storage;
};

RidgeWorkspace::RidgeWorkspace() : impl_(std::make_unique<Impl>()) {}
RidgeWorkspace::RidgeWorkspace(RidgeWorkspace&&) noexcept = default;
RidgeWorkspace& RidgeWorkspace::operator=(RidgeWorkspace&&) noexcept = default;
RidgeWorkspace::~RidgeWorkspace() = default;

void RidgeWorkspace::fit(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets,
                         double alpha, RidgeFit& fit) {
  if (features.size() >= kBlockedFitValues) {
    fit = fit_ridge_blocked(features, targets, alpha);
    return;
  }
  fit_small(impl_->storage, features, targets, alpha, fit);
}

namespace {

// Runs task(k) for k = 0 .. count - 1 on up to `threads` threads: thread w
// takes k = w, w + workers, ... The tasks write disjoint results, so the
// outcome does not depend on the thread count. The first exception of a task
// is rethrown here, after every thread has ended.
void run_tasks(Eigen::Index count, int threads, const std::function<void(Eigen::Index)>& task) {
  const Eigen::Index workers = std::min<Eigen::Index>(std::max(threads, 1), count);
  if (workers <= 1) {
    for (Eigen::Index k = 0; k < count; ++k) task(k);
    return;
  }
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(workers));
  const auto work = [&](Eigen::Index w) {
    try {
      for (Eigen::Index k = w; k < count; k += workers) task(k);
    } catch (...) {
      errors[static_cast<std::size_t>(w)] = std::current_exception();
    }
  };
  {
    std::vector<std::jthread> pool;
    pool.reserve(static_cast<std::size_t>(workers - 1));
    for (Eigen::Index w = 1; w < workers; ++w) pool.emplace_back(work, w);
    work(0);
  }  // joined
  for (const auto& error : errors) {
    if (error) std::rethrow_exception(error);
  }
}

// [R | Q^T B] (n x (n + d)) of rows [first, end) of the stacked
// [A | B] = [O^T Y^T; sqrt(alpha) I 0], streamed in blocks of `block` rows
// through `work`, (n + block) x (n + d): its first n rows hold [R | Q^T B] of
// the rows so far, the rest the next block. The blocked Householder QR of
// `work`, in place, gives the [R | Q^T B] of all rows so far in its first n
// rows: the reflectors of the columns of B touch rows >= n only. The first
// block is factored alone (there is no R above it yet).
void stream_rows(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets, double root_alpha,
                 Eigen::Index first, Eigen::Index end, Eigen::Index block, Eigen::MatrixXd& work,
                 Eigen::Ref<Eigen::MatrixXd> out) {
  const Eigen::Index n = features.rows();
  const Eigen::Index m = features.cols();
  const Eigen::Index d = targets.rows();
  if (first >= end) {
    out.setZero();
    return;
  }
  work.resize(n + std::min(block, end - first), n + d);
  for (Eigen::Index start = first; start < end; start += block) {
    const Eigen::Index count = std::min(block, end - start);
    const Eigen::Index top = start == first ? 0 : n;  // rows of R above the block
    auto next = work.middleRows(top, count);
    const Eigen::Index samples = std::clamp<Eigen::Index>(m - start, 0, count);
    if (samples > 0) {  // (a block of ridge rows only may start past column m)
      next.topLeftCorner(samples, n) = features.middleCols(start, samples).transpose();
      next.topRightCorner(samples, d) = targets.middleCols(start, samples).transpose();
    }
    if (samples < count) {  // rows of sqrt(alpha) I
      next.bottomRows(count - samples).setZero();
      for (Eigen::Index i = samples; i < count; ++i) next(i, start + i - m) = root_alpha;
    }
    Eigen::Ref<Eigen::MatrixXd> stacked = work.topRows(top + count);
    const Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(stacked);
    if (top == 0 && count < n) work.middleRows(count, n - count).setZero();  // R is count x n
    work.topLeftCorner(n, n).triangularView<Eigen::StrictlyLower>().setZero();
  }
  out = work.topRows(n);
}

// The rows of the stacked design through a blocked Householder QR
// (fit_ridge_blocked): R (n x n) and C = Q^T B (n x d_out) of
// [A | B] = [O^T Y^T; sqrt(alpha) I 0] = Q [R C; 0 *], with no copy of the
// design. The rows are cut into blocked_fit_chunks(rows, n) chunks of equal
// size (the last may be shorter), each streamed on its own (stream_rows),
// possibly on its own thread; then the chunks' [R_c | C_c] are merged in a
// fixed binary tree, (0, 1), (2, 3), then (01, 23), each merge the QR of the
// two stacked, [R_a C_a; R_b C_b] = Q_ab [R C; 0 *]. The chunks and the
// tree depend on the design's size only, so R and C are the same bits for
// every thread count.
void stream_blocked_r(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets, double alpha,
                      Eigen::Index block_rows, Eigen::MatrixXd& r_out, Eigen::MatrixXd& c_out) {
  const Eigen::Index n = features.rows();
  const Eigen::Index m = features.cols();
  const Eigen::Index d = targets.rows();
  const Eigen::Index rows = alpha > 0.0 ? m + n : m;
  const Eigen::Index block = block_rows > 0 ? block_rows : std::max<Eigen::Index>(4 * n, 1024);
  const Eigen::Index chunks = blocked_fit_chunks(rows, n);
  const Eigen::Index chunk_rows = (rows + chunks - 1) / chunks;
  const double root_alpha = std::sqrt(alpha);
  // parts[c] = [R_c | C_c] of chunk c, stacked two by two for the merges.
  std::vector<Eigen::MatrixXd> parts(static_cast<std::size_t>(chunks),
                                     Eigen::MatrixXd::Zero(2 * n, n + d));
  const int threads = fit_threads();
  run_tasks(chunks, threads, [&](Eigen::Index c) {
    const Eigen::Index first = c * chunk_rows;
    const Eigen::Index end = std::min(rows, first + chunk_rows);
    Eigen::MatrixXd work;
    stream_rows(features, targets, root_alpha, first, end, std::min(block, end - first), work,
                parts[static_cast<std::size_t>(c)].topRows(n));
  });
  for (Eigen::Index step = 1; step < chunks; step *= 2) {
    const Eigen::Index pairs = (chunks - step + 2 * step - 1) / (2 * step);
    run_tasks(pairs, threads, [&](Eigen::Index p) {
      const auto a = static_cast<std::size_t>(2 * step * p);
      const auto b = static_cast<std::size_t>(2 * step * p + step);
      // b < chunks: `pairs` counts only the pairs whose second part exists.
      assert(b < parts.size());
      Eigen::MatrixXd& merged = parts[a];
      merged.bottomRows(n) = parts[b].topRows(n);
      const Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(merged);
      merged.topLeftCorner(n, n).triangularView<Eigen::StrictlyLower>().setZero();
      parts[b].resize(0, 0);
    });
  }
  r_out = parts[0].topLeftCorner(n, n);
  c_out = parts[0].block(0, n, n, d);
}

// The fit from the streamed R and C: the rank-revealing QR of R into `qr`,
// then rank, kappa_1, relations, weights and training RMSE.
void finish_blocked_fit(ColPivQR& qr, const Eigen::MatrixXd& r, const Eigen::MatrixXd& c,
                        const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets,
                        double alpha, RidgeFit& fit) {
  const Eigen::Index n = features.rows();
  const Eigen::Index m = features.cols();
  const Eigen::Index rows = alpha > 0.0 ? m + n : m;
  // The rank-revealing QR of R (n x n): R P = Q2 R2, so A P = (Q Q2) R2 is
  // the pivoted QR of A, and rank and kappa_1 are read from R2 as for A.
  qr.setThreshold(rank_threshold(rows, n));
  qr.compute(r);
  fit.rank = static_cast<int>(qr.rank());
  if (fit.rank < n) {
    fit.condition_number = std::numeric_limits<double>::infinity();
    fit.status = FitStatus::rank_deficient;
    if (m >= n) {
      const int gap = static_cast<int>(n) - fit.rank;
      // R diag(1 / scale) has the singular values and right singular vectors
      // of O^T diag(1 / scale) when alpha = 0.
      if (alpha == 0.0) {
        const Eigen::VectorXd scale = feature_scale(features);
        fit.relations =
            relations_of_scaled_design(r * scale.cwiseInverse().asDiagonal(), scale, gap);
      } else {
        fit.relations = collinear_features(features, gap);
      }
    }
    return;
  }
  Eigen::MatrixXd r_full;
  Eigen::MatrixXd r_inv;
  fit.condition_number = condition_1(qr.matrixR(), n, r_full, r_inv);
  fit.weights = qr.solve(c).transpose();
  fit.status = FitStatus::ok;
  fit.train_rmse = prediction_rmse(fit.weights, features, targets);
}

}  // namespace

namespace {
std::atomic<int> fit_thread_count{1};
}  // namespace

void set_fit_threads(int threads) {
  if (threads < 0) throw InputError(fmt::format("fit threads must be >= 0, got {}", threads));
  fit_thread_count =
      threads > 0 ? threads : static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
}

int fit_threads() noexcept {
  return fit_thread_count;
}

Eigen::Index blocked_fit_chunks(Eigen::Index rows, Eigen::Index features) noexcept {
  // A merge costs about as much as streaming 5n/3 rows: chunks of at least
  // 8n rows keep it below a fifth of a chunk's work, 4 chunks of 8n rows a
  // few per cent of the whole.
  const Eigen::Index n = std::max<Eigen::Index>(features, 1);
  if (rows >= 32 * n) return 4;
  if (rows >= 16 * n) return 2;
  return 1;
}

Eigen::MatrixXd design_r_factor(const Eigen::MatrixXd& features) {
  Eigen::MatrixXd r;
  Eigen::MatrixXd c;
  stream_blocked_r(features, Eigen::MatrixXd(0, features.cols()), 0.0, 0, r, c);
  return r;
}

RidgeFit fit_ridge_blocked(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets,
                           double alpha, Eigen::Index block_rows) {
  RidgeFit fit;
  if (!prepare_fit(features, targets, alpha, fit)) return fit;
  if (block_rows < 0) throw InputError("ridge: block_rows must be >= 0");
  const Eigen::Index n = features.rows();
  Eigen::MatrixXd r;
  Eigen::MatrixXd c;
  stream_blocked_r(features, targets, alpha, block_rows, r, c);
  ColPivQR qr(n, n);
  finish_blocked_fit(qr, r, c, features, targets, alpha, fit);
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

namespace {

// The log grid 10^(lo + step g), g = 0 .. n - 1, by std::pow (bit for bit the
// grid of a per-candidate pow), computed once per thread and grid: a sweep
// searches the same grid in every cell.
const std::vector<double>& alpha_grid(double lo, double step, int n) {
  struct Grid {
    double lo = std::numeric_limits<double>::quiet_NaN();
    double step = std::numeric_limits<double>::quiet_NaN();
    int n = -1;
    std::vector<double> values;
  };
  thread_local Grid grid;
  if (!(grid.lo == lo && grid.step == step && grid.n == n)) {
    grid.values.resize(static_cast<std::size_t>(n));
    for (int g = 0; g < n; ++g)
      grid.values[static_cast<std::size_t>(g)] = std::pow(10.0, lo + step * g);
    grid.lo = lo;
    grid.step = step;
    grid.n = n;
  }
  return grid.values;
}

}  // namespace

// Lanes of the alpha search's fixed-order test projection (one per singular
// vector; the paper's spec has 7).
constexpr std::size_t kProjectionLanes = 8;

// The training side of select_alpha (ridge.hpp): the rank-revealing QR of
// fit_ridge at alpha = 0, O_train^T P = Q R (its rank, kappa_1 and weights,
// bit for bit), then the SVD of the small factor, R P^T = U_r S V^T (square
// factors of up to 16 columns by SmallSvd's one-sided Jacobi, others, or one
// that does not converge, by Eigen's BDCSVD), so O_train^T = (Q U_r) S V^T;
// kept are Q R, S, V and c = U_r^T Q^T Y^T.
struct AlphaSearchFactor::Impl {
  const Eigen::MatrixXd& train_features;
  const Eigen::MatrixXd& train_targets;
  // Empty or non-finite training data: nothing is factored, every search
  // returns fit_ridge's verdict on them.
  bool degenerate = false;
  Eigen::Index n = 0;  // features
  Eigen::Index m = 0;  // training samples
  // Large designs (fit_ridge's blocked path, from kBlockedFitValues values):
  // the rows are streamed into R_s and C_s = Q_s^T Y^T as in
  // fit_ridge_blocked, and `qr` is the pivoted QR of R_s, R_s P = Q2 R, so
  // O_train^T P = (Q_s Q2) R and Q^T Y^T = Q2^T C_s: no copy of the design,
  // and the alpha = 0 fit is fit_ridge_blocked's.
  bool blocked = false;
  Eigen::MatrixXd r_stream;
  Eigen::MatrixXd c_stream;
  ColPivQR qr;
  // Unblocked designs of up to PivotedQr::kMaxCols features: fit_ridge's
  // factorisation of them, in place of `qr`.
  bool small = false;
  PivotedQr small_qr;
  Eigen::VectorXd s;
  Eigen::MatrixXd v;
  Eigen::MatrixXd c;  // U^T Y^T, r x d
  // V^T with zero rows below it (kProjectionLanes x n), for the fixed-order
  // test projection of search(); set when r <= kProjectionLanes.
  Eigen::MatrixXd v_rows;
  double tiny = 0.0;  // singular values at or below it count as zero at alpha = 0
  bool full_rank = false;

  Impl(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets)
      : train_features(features), train_targets(targets) {
    if (features.cols() != targets.cols()) {
      throw InputError(fmt::format(
          "alpha search: the training features ({} x {}) and targets ({} x {}) have inconsistent "
          "sizes",
          features.rows(), features.cols(), targets.rows(), targets.cols()));
    }
    degenerate = features.cols() == 0 || features.rows() == 0 || !detail::all_finite(features) ||
                 !detail::all_finite(targets);
    if (degenerate) return;
    n = features.rows();
    m = features.cols();
    blocked = features.size() >= kBlockedFitValues;
    small = !blocked && n <= PivotedQr::kMaxCols;
    Eigen::MatrixXd qty;  // Q^T Y^T, at least k rows
    // k = min(M, n) rows of R. With M < n streamed, the rows of R_s below M
    // are rounding residue (the design has rank <= M) and are dropped, as the
    // M x n QR has none.
    const Eigen::Index k = std::min(m, n);
    Eigen::MatrixXd rpt(k, n);  // R P^T
    if (small) {
      small_qr.compute(features.transpose(), rank_threshold(m, n));
      qty = targets.transpose();
      small_qr.apply_qt(qty, k);
      const Eigen::MatrixXd& packed = small_qr.packed();
      for (Eigen::Index j = 0; j < n; ++j) {
        auto column = rpt.col(small_qr.permutation(j));
        for (Eigen::Index i = 0; i < k; ++i) column(i) = i <= j ? packed(i, j) : 0.0;
      }
    } else {
      if (blocked) {
        stream_blocked_r(features, targets, 0.0, 0, r_stream, c_stream);
        qr = ColPivQR(n, n);
        qr.setThreshold(rank_threshold(m, n));
        qr.compute(r_stream);
        qty = c_stream;
      } else {
        qr = ColPivQR(m, n);
        factor_design(qr, features.transpose());
        qty = targets.transpose();
      }
      qty.applyOnTheLeft(qr.householderQ().adjoint());
      Eigen::MatrixXd r_factor = qr.matrixQR().topRows(k);
      for (Eigen::Index j = 0; j < k; ++j) r_factor.col(j).tail(k - j - 1).setZero();
      rpt = r_factor * qr.colsPermutation().transpose();
    }
    bool factored = false;
    if (n <= SmallSvd::kMaxCols) {
      // R P^T (k x n, k = min(M, n)) with n - k rows of zeros below it is
      // square, with the same V and the singular values and U of R P^T,
      // then n - k (near) zeros: those are dropped, as the thin SVD of the
      // k x n matrix has none. The zero rows of G stay exactly zero under
      // the rotations, so U^T Y^T reads only the k rows of Q^T Y^T.
      SmallSvd svd;
      if (k == n) {
        svd.compute(rpt);
      } else {
        Eigen::MatrixXd square = Eigen::MatrixXd::Zero(n, n);
        square.topRows(k) = rpt;
        svd.compute(square);
      }
      if (svd.converged()) {
        s = svd.singular_values().head(k);
        v = svd.v().leftCols(k);
        Eigen::MatrixXd qty_square = Eigen::MatrixXd::Zero(n, qty.cols());
        qty_square.topRows(k) = qty.topRows(k);
        svd.apply_ut(qty_square, c);
        c.conservativeResize(k, Eigen::NoChange);
        factored = true;
      }
    }
    if (!factored) {
      const Eigen::BDCSVD<Eigen::MatrixXd> svd(rpt, Eigen::ComputeThinU | Eigen::ComputeThinV);
      s = svd.singularValues();
      v = svd.matrixV();
      c = svd.matrixU().transpose() * qty.topRows(k);
    }
    const Eigen::Index r = s.size();
    tiny = r > 0
               ? s(0) * static_cast<double>(std::max(n, m)) * std::numeric_limits<double>::epsilon()
               : 0.0;
    full_rank = r == n && (r == 0 || s(r - 1) > tiny);
    if (fixed_order_design(n) && r <= static_cast<Eigen::Index>(kProjectionLanes)) {
      v_rows = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(kProjectionLanes), n);
      v_rows.topRows(r) = v.transpose();
    }
  }
};

AlphaSearchFactor::AlphaSearchFactor(const Eigen::MatrixXd& train_features,
                                     const Eigen::MatrixXd& train_targets)
    : impl_(std::make_unique<Impl>(train_features, train_targets)) {}
AlphaSearchFactor::AlphaSearchFactor(AlphaSearchFactor&&) noexcept = default;
AlphaSearchFactor& AlphaSearchFactor::operator=(AlphaSearchFactor&&) noexcept = default;
AlphaSearchFactor::~AlphaSearchFactor() = default;

// The test side of a search (ridge.hpp, AlphaSearchFactor::Projection).
//
// The test residual b diag(filter) c - Y_test^T with b = O_test^T V
// (M_te x r), stacked over outputs q, is bc filter - y with
// bc = [b diag(c(:,0)); b diag(c(:,1)); ...]. With a QR of bc (once per
// test feature set), bc P = Q_b R_b, and z = Q_b^T y,
//     |bc filter - y|^2 = |R_b P^T filter - z_head|^2 + |z_tail|^2,
// so a candidate costs one triangular r x r product, without allocation.
// P^T filter is the filter of the permuted singular values s_b = P^T s.
// bc does not depend on the test targets: searches for other targets on the
// same test features (Fig. 3's readings) share it and its QR, and each
// forms only its z.
struct AlphaSearchFactor::Projection::Impl {
  const AlphaSearchFactor::Impl* factor = nullptr;
  const Eigen::MatrixXd& test_features;
  // A degenerate factor or non-finite test features: every search returns
  // fit_ridge's verdict on the training data.
  bool unusable = false;
  bool fixed = false;
  Eigen::Index m_te = 0;
  Eigen::Index k_b = 0;
  Eigen::Index rows = 0;  // of bc, m_te * d_out
  PivotedQr qr_fixed;
  Eigen::HouseholderQR<Eigen::MatrixXd> qr_eigen;
  Eigen::VectorXd s_b;

  Impl(const AlphaSearchFactor::Impl& f, const Eigen::MatrixXd& features)
      : factor(&f), test_features(features) {
    if (f.train_features.rows() != test_features.rows()) {
      throw InputError("alpha search: training and test matrices have inconsistent sizes");
    }
    if (test_features.cols() == 0) {
      throw InputError("alpha search: needs at least one test sample");
    }
    unusable = f.degenerate || !detail::all_finite(test_features);
    if (unusable) return;
    const Eigen::Index n = f.n;
    const Eigen::VectorXd& s = f.s;
    const Eigen::MatrixXd& v = f.v;
    const Eigen::MatrixXd& c = f.c;
    const Eigen::Index r = s.size();
    fixed = fixed_order_design(n);
    m_te = test_features.cols();
    const Eigen::Index d_out = c.cols();
    Eigen::MatrixXd bc(m_te * d_out, r);
    rows = bc.rows();
    k_b = std::min(bc.rows(), r);
    s_b.resize(r);
    if (fixed) {
      // b(t, j) = fixed_order::dot(O_test(:, t), V(:, j), n). Up to
      // kProjectionLanes singular vectors, all j of one t at once
      // (fixed_order::dot_lanes on V^T padded with zero lanes, the same bits),
      // n = 4, 7 and 10 unrolled at compile time.
      if (r <= static_cast<Eigen::Index>(kProjectionLanes)) {
        const double* vr = f.v_rows.data();
        // c with zero rows below it, one lane per singular vector.
        Eigen::Matrix<double, static_cast<int>(kProjectionLanes), Eigen::Dynamic> c_lanes =
            Eigen::Matrix<double, static_cast<int>(kProjectionLanes), Eigen::Dynamic>::Zero(
                static_cast<Eigen::Index>(kProjectionLanes), d_out);
        c_lanes.topRows(r) = c;
        std::array<double, kProjectionLanes> bt{};
        for (Eigen::Index t = 0; t < m_te; ++t) {
          const double* x = test_features.col(t).data();
          switch (n) {
            case 4: fixed_order::dot_lanes<4>(x, vr, n, bt); break;
            case 7: fixed_order::dot_lanes<7>(x, vr, n, bt); break;
            case 10: fixed_order::dot_lanes<10>(x, vr, n, bt); break;
            default: fixed_order::dot_lanes<Eigen::Dynamic>(x, vr, n, bt); break;
          }
          for (Eigen::Index q = 0; q < d_out; ++q) {
            std::array<double, kProjectionLanes> scaled{};
            for (std::size_t l = 0; l < kProjectionLanes; ++l) scaled[l] = bt[l] * c_lanes(l, q);
            double* out = bc.data() + q * m_te + t;
            for (Eigen::Index j = 0; j < r; ++j)
              out[j * bc.rows()] = scaled[static_cast<std::size_t>(j)];
          }
        }
      } else {
        for (Eigen::Index j = 0; j < r; ++j) {
          for (Eigen::Index t = 0; t < m_te; ++t) {
            const double bt = fixed_order::dot(test_features.col(t).data(), v.col(j).data(), n);
            for (Eigen::Index q = 0; q < d_out; ++q) bc(q * m_te + t, j) = bt * c(j, q);
          }
        }
      }
      qr_fixed.compute(bc, 0.0);  // its rank is not used
      for (Eigen::Index j = 0; j < r; ++j) s_b(j) = s(qr_fixed.permutation(j));
    } else {
      const Eigen::MatrixXd b = test_features.transpose() * v;
      for (Eigen::Index q = 0; q < d_out; ++q) {
        bc.middleRows(q * m_te, m_te) = b * c.col(q).asDiagonal();
      }
      qr_eigen.compute(bc);
      s_b = s;
    }
  }

  // R_b (its first k_b rows, on and above the diagonal) and z = Q_b^T y for
  // the test targets y stacked over outputs.
  const Eigen::MatrixXd& r_b() const { return fixed ? qr_fixed.packed() : qr_eigen.matrixQR(); }
  void project_targets(const Eigen::MatrixXd& test_targets, Eigen::MatrixXd& z) const {
    z.resize(rows, 1);
    for (Eigen::Index q = 0; q < test_targets.rows(); ++q) {
      z.col(0).segment(q * m_te, m_te) = test_targets.row(q).transpose();
    }
    if (fixed) {
      qr_fixed.apply_qt(z, k_b);
    } else {
      z.applyOnTheLeft(qr_eigen.householderQ().adjoint());
    }
  }
};

AlphaSearchFactor::Projection::Projection(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
AlphaSearchFactor::Projection::Projection(Projection&&) noexcept = default;
AlphaSearchFactor::Projection& AlphaSearchFactor::Projection::operator=(Projection&&) noexcept =
    default;
AlphaSearchFactor::Projection::~Projection() = default;

AlphaSearchFactor::Projection AlphaSearchFactor::project(
    const Eigen::MatrixXd& test_features) const {
  return Projection(std::make_unique<Projection::Impl>(*impl_, test_features));
}

AlphaSearchResult AlphaSearchFactor::search(const Eigen::MatrixXd& test_features,
                                            const Eigen::MatrixXd& test_targets,
                                            const AlphaSearchOptions& options) const {
  // The options first, then the sizes, as select_alpha: project() checks
  // the test features, the search on it the targets.
  options.validate();
  if (test_features.cols() != test_targets.cols()) {
    throw InputError("alpha search: training and test matrices have inconsistent sizes");
  }
  return search(project(test_features), test_targets, options);
}

AlphaSearchResult AlphaSearchFactor::search(const Projection& test,
                                            const Eigen::MatrixXd& test_targets,
                                            const AlphaSearchOptions& options) const {
  const Impl& f = *impl_;
  const Projection::Impl& tp = *test.impl_;
  if (tp.factor != &f) {
    throw std::invalid_argument("AlphaSearchFactor::search: the projection is of another factor");
  }
  const Eigen::MatrixXd& train_features = f.train_features;
  const Eigen::MatrixXd& train_targets = f.train_targets;
  const Eigen::MatrixXd& test_features = tp.test_features;
  options.validate();
  if (test_features.cols() != test_targets.cols() || train_targets.rows() != test_targets.rows()) {
    throw InputError("alpha search: training and test matrices have inconsistent sizes");
  }
  AlphaSearchResult best;
  if (tp.unusable || !detail::all_finite(test_targets)) {
    best.fit = fit_ridge(train_features, train_targets, 0.0);
    best.test_rmse = std::numeric_limits<double>::quiet_NaN();
    return best;
  }
  const Eigen::Index n = f.n;
  const Eigen::Index m = f.m;
  const ColPivQR& qr = f.qr;
  const Eigen::VectorXd& s = f.s;
  const Eigen::MatrixXd& v = f.v;
  const Eigen::MatrixXd& c = f.c;
  const double tiny = f.tiny;
  const bool full_rank = f.full_rank;
  const Eigen::Index r = s.size();
  const double count = static_cast<double>(test_targets.size());
  // Up to PivotedQr::kMaxCols features every sum below runs in one fixed
  // order (fixed_order.hpp, PivotedQr), so the search gives the same alpha
  // and weights on every instruction set; larger ones use Eigen's kernels.
  // The projection was made on the same path.
  const bool fixed = tp.fixed;
  auto filter_at = [&](double alpha, const Eigen::VectorXd& sv, Eigen::VectorXd& filter) {
    for (Eigen::Index i = 0; i < r; ++i) {
      const double denom = sv(i) * sv(i) + alpha;
      filter(i) = (denom > 0.0 && sv(i) > (alpha == 0.0 ? tiny : 0.0)) ? sv(i) / denom : 0.0;
    }
  };

  const Eigen::Index d_out = c.cols();
  const Eigen::Index k_b = tp.k_b;
  const Eigen::MatrixXd& r_b = tp.r_b();
  const Eigen::VectorXd& s_b = tp.s_b;
  Eigen::MatrixXd z;
  tp.project_targets(test_targets, z);
  const double floor_sq = fixed_order::squared_norm(z.data() + k_b, tp.rows - k_b);
  // No filter gets below the part of y outside the span of bc; every computed
  // RMSE is >= floor_rmse (fl(e + f) >= f for e >= 0).
  const double floor_rmse = std::sqrt(floor_sq / count);
  Eigen::VectorXd filter(r);
  auto rmse_at = [&](double alpha) {
    filter_at(alpha, s_b, filter);
    double e = 0.0;
    for (Eigen::Index i = 0; i < k_b; ++i) {
      double acc = -z(i, 0);
      for (Eigen::Index j = i; j < r; ++j) acc += r_b(i, j) * filter(j);
      e += acc * acc;
    }
    return std::sqrt((e + floor_sq) / count);
  };

  // kLanes candidates at once (designs of up to PivotedQr::kMaxCols
  // features): lane l does the operations of rmse_at(alphas[l]) in rmse_at's
  // order, so each RMSE is the same bits, with one load of R_b for all lanes
  // and lane loops the compiler may vectorise (about 12% fewer instructions
  // per Fig. 3 search).
  constexpr int kLanes = 4;
  const double* rb = r_b.data();
  const Eigen::Index ld = r_b.rows();
  auto rmse_lanes = [&](const std::array<double, kLanes>& alphas, std::array<double, kLanes>& out) {
    std::array<std::array<double, kLanes>, PivotedQr::kMaxCols> lane_filter;
    for (Eigen::Index i = 0; i < r; ++i) {
      const double si = s_b(i);
      auto& f = lane_filter[static_cast<std::size_t>(i)];
      for (std::size_t l = 0; l < kLanes; ++l) {
        const double denom = si * si + alphas[l];
        const double q = si / denom;  // dropped where filter_at would not divide
        const bool keep = (denom > 0.0) & (si > (alphas[l] == 0.0 ? tiny : 0.0));
        f[l] = keep ? q : 0.0;
      }
    }
    std::array<double, kLanes> e{};
    for (Eigen::Index i = 0; i < k_b; ++i) {
      std::array<double, kLanes> acc;
      acc.fill(-z(i, 0));
      for (Eigen::Index j = i; j < r; ++j) {
        const double rij = rb[i + j * ld];
        const auto& f = lane_filter[static_cast<std::size_t>(j)];
        for (std::size_t l = 0; l < kLanes; ++l) acc[l] += rij * f[l];
      }
      for (std::size_t l = 0; l < kLanes; ++l) e[l] += acc[l] * acc[l];
    }
    for (std::size_t l = 0; l < kLanes; ++l) out[l] = std::sqrt((e[l] + floor_sq) / count);
  };

  double best_alpha = std::numeric_limits<double>::quiet_NaN();
  double best_rmse = std::numeric_limits<double>::infinity();
  // A candidate and its RMSE: the best so far if lower, or equal at a
  // smaller alpha.
  auto take = [&](double alpha, double rm) {
    if (rm < best_rmse || (rm == best_rmse && alpha < best_alpha)) {
      best_rmse = rm;
      best_alpha = alpha;
    }
  };
  auto consider = [&](double alpha) {
    const double rm = rmse_at(alpha);
    take(alpha, rm);
    return rm;
  };
  if (options.include_zero && full_rank) consider(0.0);
  const double lo = options.log10_alpha_min;
  const double hi = std::log10(options.alpha_max);
  const int n_grid = static_cast<int>(std::ceil((hi - lo) * options.points_per_decade - 1e-9)) + 1;
  const double step = (hi - lo) / (n_grid - 1);
  const std::vector<double>& grid = alpha_grid(lo, step, n_grid);
  int best_index = -1;
  // Early exits that cannot change the answer: at the floor no larger alpha
  // is better or wins a tie, so the rest of the grid is skipped (at alpha = 0
  // also the refinement, which needs a grid improvement).
  // In fixed order the grid goes kLanes points at a time, taken one by one
  // in grid order as below (a batch may compute points past an early exit;
  // they are not taken). The last batch repeats the last point in its
  // spare lanes.
  for (int g = 0; fixed && g < n_grid && best_rmse > floor_rmse;) {
    std::array<double, kLanes> alphas;
    std::array<double, kLanes> rm;
    for (std::size_t l = 0; l < kLanes; ++l) {
      alphas[l] = grid[static_cast<std::size_t>(std::min(g + static_cast<int>(l), n_grid - 1))];
    }
    rmse_lanes(alphas, rm);
    for (std::size_t l = 0; l < kLanes && g < n_grid && best_rmse > floor_rmse; ++l, ++g) {
      const double before = best_rmse;
      take(alphas[l], rm[l]);
      if (best_rmse < before) best_index = g;
    }
  }
  for (int g = 0; !fixed && g < n_grid && best_rmse > floor_rmse; ++g) {
    const double before = best_rmse;
    consider(grid[static_cast<std::size_t>(g)]);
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
    // Once the bracket is one double (a == d) every further point is a, an
    // alpha already tried: the answer cannot change.
    for (int it = 0; it < options.refine_iterations && a < d; ++it) {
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
  if (best_alpha == 0.0) {
    // fit_ridge(train, 0) on the same QR.
    best.fit.alpha = 0.0;
    best.fit.samples = static_cast<int>(m);
    if (f.blocked) {
      ColPivQR qr_r(n, n);
      finish_blocked_fit(qr_r, f.r_stream, f.c_stream, train_features, train_targets, 0.0,
                         best.fit);
    } else if (f.small) {
      FitStorage ws;
      finish_fit_from_qr(ws, f.small_qr, train_features, train_targets, best.fit);
    } else {
      FitStorage ws;
      finish_fit_from_qr(ws, qr, train_features, train_targets, best.fit);
    }
  } else if (best_alpha > 0.0) {
    // The ridge weights from the SVD, W^T = V diag(s / (s^2 + alpha)) U^T Y^T.
    // The stacked design [O^T; sqrt(alpha) I] has the singular values
    // sqrt(s_i^2 + alpha) (and sqrt(alpha) for the n - r missing ones): its
    // rank by fit_ridge's threshold, and kappa_2 as the condition number.
    RidgeFit& fit = best.fit;
    fit.alpha = best_alpha;
    fit.samples = static_cast<int>(m);
    const double sigma_max = std::sqrt((r > 0 ? s(0) * s(0) : 0.0) + best_alpha);
    const double sigma_min =
        r == n ? std::sqrt(s(r - 1) * s(r - 1) + best_alpha) : std::sqrt(best_alpha);
    const double threshold =
        static_cast<double>(m + n) * std::numeric_limits<double>::epsilon() * sigma_max;
    fit.rank = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double sigma = i < r ? std::sqrt(s(i) * s(i) + best_alpha) : std::sqrt(best_alpha);
      fit.rank += sigma > threshold ? 1 : 0;
    }
    if (fit.rank < n) {
      fit.condition_number = std::numeric_limits<double>::infinity();
      fit.status = FitStatus::rank_deficient;
      if (m >= n)
        fit.relations = collinear_features(train_features, static_cast<int>(n) - fit.rank);
    } else {
      filter_at(best_alpha, s, filter);
      if (fixed) {
        // W(q, i) = sum_j v(i, j) (filter(j) c(j, q)), j in turn.
        fit.weights.resize(d_out, n);
        for (Eigen::Index q = 0; q < d_out; ++q) {
          for (Eigen::Index i = 0; i < n; ++i) {
            double acc = 0.0;
            for (Eigen::Index j = 0; j < r; ++j) acc += v(i, j) * (filter(j) * c(j, q));
            fit.weights(q, i) = acc;
          }
        }
      } else {
        fit.weights = (v * (filter.asDiagonal() * c)).transpose();
      }
      fit.condition_number = sigma_max / sigma_min;
      fit.status = FitStatus::ok;
      fit.train_rmse = prediction_rmse(fit.weights, train_features, train_targets);
    }
  } else {
    best.fit = fit_ridge(train_features, train_targets, best_alpha);  // throws for NaN
  }
  best.test_rmse = best.fit.ok() ? prediction_rmse(best.fit.weights, test_features, test_targets)
                                 : std::numeric_limits<double>::quiet_NaN();
  return best;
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
  return AlphaSearchFactor(train_features, train_targets)
      .search(test_features, test_targets, options);
}

}  // namespace ngrc
