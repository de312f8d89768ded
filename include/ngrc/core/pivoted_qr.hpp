// The column-pivoted Householder QR of a small design (issue 9, item 3):
// the factorisation behind fit_ridge and the alpha search when the design has
// at most kPivotedQrMaxCols columns, such as the paper's 7 features.
//
// For A (rows x n) it computes A P = Q R (Businger & Golub 1965), Q = H_0 H_1
// ... H_{s-1} with s = min(rows, n) reflectors H_k = I - tau_k v_k v_k^T:
//   - step k moves the column of largest remaining norm to position k;
//   - the remaining norms are downdated as in LAPACK's xGEQP3 and recomputed
//     where the downdate loses accuracy (Drmac & Bujanovic 2008), with the
//     threshold sqrt(eps);
//   - the reflector follows Eigen's makeHouseholder: beta = -sign(a_kk) |a|,
//     v = [1; a_tail (1 / (a_kk - beta))] (the reciprocal as in LAPACK's
//     xLARFG), tau = (beta - a_kk) / beta.
// Rank and pivots follow Eigen's ColPivHouseholderQR: the leading
// nonzero_pivots() diagonal entries are those whose column's remaining squared
// norm stayed at or above eps^2 max_j |a_j|^2 (rows - k) / rows, and rank()
// counts those with |r_kk| > threshold max_k |r_kk|.
//
// The loops are plain scalar loops in one fixed order: every sum over the
// rows runs four interleaved partial sums combined as (s0 + s1) + (s2 + s3).
// The factorisation is templated on n, and a design of 4, 7 or 10 columns
// takes an instantiation with n known at compile time, so the compiler
// unrolls the loops over the columns. Since IEEE arithmetic without
// contraction is not reassociated, the fixed-size and the run-time-size
// instantiations give the same bits; a test holds them together.
#pragma once

#include <Eigen/Core>
#include <array>

namespace ngrc {

class PivotedQr {
 public:
  static constexpr Eigen::Index kMaxCols = 16;

  /// Factors `design` (rows x n, 1 <= n <= kMaxCols, rows >= 1, finite
  /// values) with the rank threshold `threshold` (relative to the largest
  /// pivot). Storage is reused when the shape repeats: no allocation then.
  template <class Design>
  void compute(const Eigen::MatrixBase<Design>& design, double threshold) {
    qr_ = design;
    factor(threshold, 0);
  }
  /// compute() with the loop over the columns instantiated for n = Cols
  /// (Eigen::Dynamic: the run-time-size instantiation, for any n). For
  /// tests: compute() picks the instantiation itself.
  template <int Cols, class Design>
  void compute_as(const Eigen::MatrixBase<Design>& design, double threshold) {
    qr_ = design;
    factor(threshold, Cols == Eigen::Dynamic ? -1 : Cols);
  }

  [[nodiscard]] Eigen::Index rows() const { return qr_.rows(); }
  [[nodiscard]] Eigen::Index cols() const { return qr_.cols(); }
  [[nodiscard]] Eigen::Index rank() const { return rank_; }
  [[nodiscard]] Eigen::Index nonzero_pivots() const { return nonzero_pivots_; }
  /// R on and above the diagonal (its first min(rows, n) rows), the
  /// essential parts of the reflectors below it.
  [[nodiscard]] const Eigen::MatrixXd& packed() const { return qr_; }
  /// Column i of A P is column permutation()[i] of A.
  [[nodiscard]] Eigen::Index permutation(Eigen::Index i) const {
    return perm_[static_cast<std::size_t>(i)];
  }

  /// tau_k of the reflector H_k = I - tau_k v_k v_k^T, v_k = [0 (k values);
  /// 1; packed() below the diagonal of column k].
  [[nodiscard]] double tau(Eigen::Index k) const { return tau_[static_cast<std::size_t>(k)]; }

  /// b := H_{count-1} ... H_1 H_0 b, the first `count` reflectors of Q^T
  /// (b has rows() rows).
  void apply_qt(Eigen::MatrixXd& b, Eigen::Index count) const;
  /// Solves R_pp x = b_p in place for the leading p x p block of R and the
  /// first p rows of b, by back substitution.
  void solve_upper(Eigen::MatrixXd& b, Eigen::Index p) const;
  /// kappa_1(R) = |R|_1 |R^-1|_1 of the leading n x n block of R (rows >= n;
  /// R^-1 row by row, with the reciprocals of the diagonal).
  [[nodiscard]] double condition_1() const;
  /// condition_1() with its loops instantiated for n = Cols (4, 7, 10, or
  /// Eigen::Dynamic for the run-time-size one; Cols must equal cols()). For
  /// tests: condition_1() picks the instantiation itself.
  template <int Cols>
  [[nodiscard]] double condition_1_as() const;

 private:
  // forced_cols: -1 for the run-time-size instantiation, 0 to pick.
  void factor(double threshold, int forced_cols);
  template <int Cols>
  void factor_as(double threshold);

  Eigen::MatrixXd qr_;
  std::array<Eigen::Index, kMaxCols> perm_{};
  std::array<double, kMaxCols> tau_{};
  std::array<double, kMaxCols> norm_updated_{};
  std::array<double, kMaxCols> norm_direct_{};
  Eigen::Index nonzero_pivots_ = 0;
  Eigen::Index rank_ = 0;
};

}  // namespace ngrc
