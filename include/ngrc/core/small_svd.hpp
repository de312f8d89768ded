// The SVD of a small square matrix (issue 9, item 4): the alpha search's
// factorisation of the R factor of a design of up to kMaxCols features.
//
// A = U S V^T by one-sided Jacobi (Hestenes 1958; Demmel & Veselic 1992):
// the columns g_p, g_q of G = A V are rotated pairwise until every pair is
// orthogonal to working precision,
//     |g_p^T g_q| <= eps |g_p| |g_q|,
// with the rotation of Rutishauser's formulas (zeta = (|g_q|^2 - |g_p|^2) /
// (2 g_p^T g_q), t = sign(zeta) / (|zeta| + sqrt(1 + zeta^2)),
// c = 1 / sqrt(1 + t^2), s = c t), in cyclic row order (run in wavefront
// order, which gives the same bits: small_svd.cpp). Then s_j = |g_j|,
// u_j = g_j / s_j, sorted by decreasing s_j. The squared norms of the pair
// are computed afresh with its product: the cheaper update |g_p|^2 -=
// t g_p^T g_q loses a column that rotates towards zero, and the sweeps then
// never meet the test (found by the property test on a rank-2 3 x 3). A
// column of norm at most n eps |A|_F is rounding residue and is not rotated,
// so a singular value is accurate to n eps |A|_F absolutely (and to high
// relative accuracy above that level).
//
// One-sided Jacobi computes the singular values to high relative accuracy
// for graded matrices such as a pivoted QR's R factor, and does in plain
// loops what Eigen's two-sided JacobiSVD does with rotations on both sides
// (about half its time on the alpha search's 7 x 7 factors). Every sum runs
// in one fixed order (fixed_order.hpp), so the result is the same bits on
// every instruction set.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>

namespace ngrc {

class SmallSvd {
 public:
  static constexpr Eigen::Index kMaxCols = 16;
  /// Pairs of columns rotated in one sweep, n (n - 1) / 2 at most.
  static constexpr std::size_t kMaxPairs = kMaxCols * (kMaxCols - 1) / 2;
  /// Sweeps before compute() gives up (converged() false); cyclic Jacobi
  /// converges quadratically, in 5 to 10 sweeps for these sizes.
  static constexpr int kMaxSweeps = 64;

  /// Factors the square matrix `a` (1 <= n <= kMaxCols, finite). Storage is
  /// reused when n repeats.
  void compute(const Eigen::MatrixXd& a);

  [[nodiscard]] bool converged() const { return converged_; }
  [[nodiscard]] int sweeps() const { return sweeps_; }
  /// s_0 >= s_1 >= ... >= s_{n-1} >= 0.
  [[nodiscard]] const Eigen::VectorXd& singular_values() const { return s_; }
  /// V (n x n, orthogonal), column j for s_j.
  [[nodiscard]] const Eigen::MatrixXd& v() const { return v_; }
  /// U^T b (b with n rows) into `out`: row j is g_j^T b / s_j, zero where
  /// s_j = 0 (where u_j is undetermined).
  void apply_ut(const Eigen::MatrixXd& b, Eigen::MatrixXd& out) const;

 private:
  Eigen::MatrixXd g_;  // A V, sorted as s_
  Eigen::MatrixXd v_;
  Eigen::VectorXd s_;
  Eigen::MatrixXd scratch_;  // G or V before sorting
  // The pairs of a sweep in wavefront order (small_svd.cpp), for pairs_for_
  // columns.
  std::array<std::array<std::uint8_t, 2>, kMaxPairs> pairs_{};
  int pair_count_ = 0;
  Eigen::Index pairs_for_ = -1;
  int sweeps_ = 0;
  bool converged_ = false;
};

}  // namespace ngrc
