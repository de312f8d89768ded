#include "ngrc/core/pivoted_qr.hpp"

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

using fixed_order::dot;

inline double norm(const double* x, Eigen::Index len) {
  return std::sqrt(dot(x, x, len));
}

// H = I - tau v v^T with v = [1; essential] (len - 1 essential values)
// applied to the column b (len values): w = v^T b, b -= (tau w) v. The
// reflector and the column never overlap (another column of the factor, or
// another matrix), which __restrict tells the compiler: the update of b
// vectorises without a run-time overlap test. Its entries are independent,
// so the bits do not depend on how it is vectorised.
inline void apply_reflector(double tau, const double* __restrict essential, double* __restrict b,
                            Eigen::Index len) {
  const double w = b[0] + dot(essential, b + 1, len - 1);
  const double tw = tau * w;
  b[0] -= tw;
  for (Eigen::Index i = 1; i < len; ++i) b[i] -= tw * essential[i - 1];
}

}  // namespace

void PivotedQr::factor(double threshold, int forced_cols) {
  const Eigen::Index n = qr_.cols();
  if (n < 1 || n > kMaxCols || qr_.rows() < 1) {
    throw std::invalid_argument(
        fmt::format("PivotedQr: needs 1..{} columns and at least one row, got {} x {}", kMaxCols,
                    qr_.rows(), n));
  }
  if (forced_cols > 0 && forced_cols != n) {
    throw std::invalid_argument(
        fmt::format("PivotedQr: the instantiation for {} columns got {}", forced_cols, n));
  }
  if (forced_cols < 0) {
    factor_as<Eigen::Dynamic>(threshold);
    return;
  }
  switch (n) {
    case 4: factor_as<4>(threshold); break;
    case 7: factor_as<7>(threshold); break;
    case 10: factor_as<10>(threshold); break;
    default: factor_as<Eigen::Dynamic>(threshold); break;
  }
}

template <int Cols>
void PivotedQr::factor_as(double threshold) {
  const Eigen::Index n = Cols == Eigen::Dynamic ? qr_.cols() : Cols;
  const Eigen::Index rows = qr_.rows();
  const Eigen::Index size = std::min(rows, n);
  double* a = qr_.data();
  const auto col = [&](Eigen::Index j) { return a + j * rows; };
  const auto at = [](Eigen::Index j) { return static_cast<std::size_t>(j); };
  constexpr double kEps = std::numeric_limits<double>::epsilon();

  double largest_norm = 0.0;
  for (Eigen::Index j = 0; j < n; ++j) {
    norm_direct_[at(j)] = norm(col(j), rows);
    norm_updated_[at(j)] = norm_direct_[at(j)];
    perm_[at(j)] = j;
    largest_norm = std::max(largest_norm, norm_direct_[at(j)]);
  }
  // The squared remaining norm below which a pivot counts as zero, per
  // remaining row (Eigen's threshold_helper).
  const double zero_helper =
      (largest_norm * kEps) * (largest_norm * kEps) / static_cast<double>(rows);
  const double downdate_threshold = std::sqrt(kEps);
  nonzero_pivots_ = size;
  double max_pivot = 0.0;
  for (Eigen::Index k = 0; k < size; ++k) {
    // The first column of largest remaining norm.
    Eigen::Index p = k;
    for (Eigen::Index j = k + 1; j < n; ++j) {
      if (norm_updated_[at(j)] > norm_updated_[at(p)]) p = j;
    }
    const double biggest = norm_updated_[at(p)];
    if (nonzero_pivots_ == size && biggest * biggest < zero_helper * static_cast<double>(rows - k))
      nonzero_pivots_ = k;
    if (p != k) {
      std::swap_ranges(col(k), col(k) + rows, col(p));
      std::swap(norm_updated_[at(k)], norm_updated_[at(p)]);
      std::swap(norm_direct_[at(k)], norm_direct_[at(p)]);
      std::swap(perm_[at(k)], perm_[at(p)]);
    }
    // The reflector of column k below row k (Eigen's makeHouseholder).
    double* x = col(k) + k;
    const Eigen::Index len = rows - k;
    const double tail_sq = len > 1 ? dot(x + 1, x + 1, len - 1) : 0.0;
    const double c0 = x[0];
    double beta = c0;
    double tau = 0.0;
    if (tail_sq > std::numeric_limits<double>::min()) {
      beta = std::sqrt(c0 * c0 + tail_sq);
      if (c0 >= 0.0) beta = -beta;
      // Scaled by the reciprocal, as LAPACK's xLARFG does.
      const double inverse = 1.0 / (c0 - beta);
      for (Eigen::Index i = 1; i < len; ++i) x[i] *= inverse;
      tau = (beta - c0) / beta;
    } else {
      for (Eigen::Index i = 1; i < len; ++i) x[i] = 0.0;
    }
    x[0] = beta;
    tau_[at(k)] = tau;
    max_pivot = std::max(max_pivot, std::abs(beta));
    if (tau != 0.0) {
      for (Eigen::Index j = k + 1; j < n; ++j) apply_reflector(tau, x + 1, col(j) + k, len);
    }
    // Downdate the remaining norm of each column j by |r_kj|: a loop of its
    // own after the reflections (each column's operations are the same, in
    // the same order), so that the divisions and square roots of different
    // columns overlap instead of waiting behind the next reflection.
    for (Eigen::Index j = k + 1; j < n; ++j) {
      const double updated = norm_updated_[at(j)];
      if (updated == 0.0) continue;
      double t = std::abs(col(j)[k]) / updated;
      t = (1.0 + t) * (1.0 - t);
      t = std::max(t, 0.0);
      const double ratio = updated / norm_direct_[at(j)];
      if (t * (ratio * ratio) <= downdate_threshold) {
        norm_direct_[at(j)] = norm(col(j) + k + 1, rows - k - 1);
        norm_updated_[at(j)] = norm_direct_[at(j)];
      } else {
        norm_updated_[at(j)] = updated * std::sqrt(t);
      }
    }
  }
  const double cut = max_pivot * threshold;
  rank_ = 0;
  for (Eigen::Index i = 0; i < nonzero_pivots_; ++i) rank_ += std::abs(col(i)[i]) > cut ? 1 : 0;
}

void PivotedQr::apply_qt(Eigen::MatrixXd& b, Eigen::Index count) const {
  const Eigen::Index rows = qr_.rows();
  for (Eigen::Index k = 0; k < count; ++k) {
    const double tau = tau_[static_cast<std::size_t>(k)];
    if (tau == 0.0) continue;
    const double* essential = qr_.data() + k * rows + k + 1;
    for (Eigen::Index q = 0; q < b.cols(); ++q) {
      apply_reflector(tau, essential, b.col(q).data() + k, rows - k);
    }
  }
}

void PivotedQr::solve_upper(Eigen::MatrixXd& b, Eigen::Index p) const {
  const double* r = qr_.data();
  const Eigen::Index ld = qr_.rows();
  // Row i of every column before row i - 1 of any: the columns' chains of
  // dependent divisions interleave, each column's operations unchanged.
  const Eigen::Index cols = b.cols();
  const Eigen::Index ldb = b.rows();
  double* xs = b.data();
  for (Eigen::Index i = p - 1; i >= 0; --i) {
    for (Eigen::Index q = 0; q < cols; ++q) {
      double* x = xs + q * ldb;
      double s = x[i];
      for (Eigen::Index j = i + 1; j < p; ++j) s -= r[i + j * ld] * x[j];
      x[i] = s / r[i + i * ld];
    }
  }
}

double PivotedQr::condition_1() const {
  switch (qr_.cols()) {
    case 4: return condition_1_as<4>();
    case 7: return condition_1_as<7>();
    case 10: return condition_1_as<10>();
    default: return condition_1_as<Eigen::Dynamic>();
  }
}

template <int Cols>
double PivotedQr::condition_1_as() const {
  // The rows of R^-1 from the last up: row i is (e_i - sum_{j > i} r_ij
  // row_j) / r_ii, zero left of column i. The inner loop runs across the
  // columns, whose sums are independent (no chain of dependent operations),
  // and divides by reciprocals computed once: an estimate of the condition
  // number does not need the correctly rounded quotient. With n known at
  // compile time (4, 7, 10) the loops unroll; the operations and their order
  // are those of the run-time-size instantiation.
  if (Cols != Eigen::Dynamic && Cols != qr_.cols()) {
    throw std::invalid_argument(fmt::format(
        "PivotedQr::condition_1: the instantiation for {} columns got {}", Cols, qr_.cols()));
  }
  const Eigen::Index n = Cols == Eigen::Dynamic ? qr_.cols() : Cols;
  const double* r = qr_.data();
  const Eigen::Index ld = qr_.rows();
  // Row-major, n x n; only the entries on and right of the diagonal are
  // written and read.
  std::array<double, kMaxCols * kMaxCols> inv;
  const auto row = [&](Eigen::Index i) { return inv.data() + i * n; };
  for (Eigen::Index i = n - 1; i >= 0; --i) {
    double* ri = row(i);
    ri[i] = 1.0;
    for (Eigen::Index k = i + 1; k < n; ++k) ri[k] = 0.0;
    for (Eigen::Index j = i + 1; j < n; ++j) {
      const double rij = r[i + j * ld];
      const double* rj = row(j);
      for (Eigen::Index k = j; k < n; ++k) ri[k] -= rij * rj[k];
    }
    const double reciprocal = 1.0 / r[i + i * ld];
    for (Eigen::Index k = i; k < n; ++k) ri[k] *= reciprocal;
  }
  double norm_r = 0.0;
  double norm_inv = 0.0;
  for (Eigen::Index q = 0; q < n; ++q) {
    double sum_r = 0.0;
    double sum_inv = 0.0;
    for (Eigen::Index i = 0; i <= q; ++i) {
      sum_r += std::abs(r[i + q * ld]);
      sum_inv += std::abs(row(i)[q]);
    }
    norm_r = std::max(norm_r, sum_r);
    norm_inv = std::max(norm_inv, sum_inv);
  }
  return norm_r * norm_inv;
}

template double PivotedQr::condition_1_as<4>() const;
template double PivotedQr::condition_1_as<7>() const;
template double PivotedQr::condition_1_as<10>() const;
template double PivotedQr::condition_1_as<Eigen::Dynamic>() const;

}  // namespace ngrc
