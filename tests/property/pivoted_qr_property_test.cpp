// The small-design pivoted QR (pivoted_qr.hpp) against naive references, on
// random designs of 1..30 rows and 1..16 columns, some with exact rank gaps.
//
// - Reconstruction: Q is formed naively as the product of the dense
//   reflectors I - tau_k v_k v_k^T read from packed() and tau(), and
//   Q [R; 0] must equal A P, and Q^T Q the identity, to rounding:
//   Householder QR is backward stable with |A P - Q R|_F <= c rows n eps
//   |A|_F (Higham, Accuracy and Stability, Thm. 19.4); c = 4 leaves a margin
//   while a wrong reflector, sign or swap gives errors of order |A|.
// - Pivoting: the diagonal of R does not increase in magnitude (up to the
//   norm downdate's accuracy, relative 1e-6).
// - Rank: equal to Eigen's ColPivHouseholderQR with the same threshold on
//   designs whose rank gap is exact (repeated, combined or zero columns in
//   small integers), and to the designed rank.
// - kappa_1 and the triangular solve: equal to Eigen's dense inverse and
//   triangular solve to rounding on well-conditioned designs.
// - The fixed-size instantiations (4, 7, 10 columns) equal the run-time-size
//   one bit for bit.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "generators.hpp"
#include "ngrc/core/pivoted_qr.hpp"

namespace {

using ngrc_property::uniform;
constexpr double kEps = std::numeric_limits<double>::epsilon();

struct Design {
  Eigen::MatrixXd a;
  Eigen::Index rank = 0;  // the exact rank when `exact`
  bool exact = false;
};

// Either a real-valued design (rank min(rows, n) with probability one), or
// one in small integers with `gap` columns repeating, combining or zeroing
// others, so its rank is known exactly and its rank gap survives rounding.
Design random_design() {
  const int rows = *rc::gen::inRange(1, 31);
  const int n = *rc::gen::element(1, 2, 4, 4, 7, 7, 7, 10, 10, 13, 16);
  Design d;
  d.a.resize(rows, n);
  d.exact = *rc::gen::arbitrary<bool>();
  if (!d.exact) {
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = 0; i < rows; ++i) d.a(i, j) = uniform(-1.0, 1.0);
    d.a *= std::pow(10.0, *rc::gen::inRange(-6, 7));
    d.rank = std::min(rows, n);
    return d;
  }
  // Independent integer columns: columns of a unit lower triangular matrix
  // (ones on the diagonal, small integers below), so they are independent
  // exactly; the others are integer combinations of them.
  const int independent = std::min(rows, *rc::gen::inRange(0, n + 1));
  for (Eigen::Index j = 0; j < independent; ++j) {
    for (Eigen::Index i = 0; i < rows; ++i) {
      d.a(i, j) = i < j ? 0.0 : (i == j ? 1.0 : *rc::gen::inRange(-3, 4));
    }
  }
  for (Eigen::Index j = independent; j < n; ++j) {
    d.a.col(j).setZero();
    for (Eigen::Index k = 0; k < independent; ++k)
      d.a.col(j) += *rc::gen::inRange(-2, 3) * d.a.col(k);
  }
  d.rank = independent;
  // Shuffle the columns so the dependent ones are not last.
  const auto keys =
      *rc::gen::container<std::vector<int>>(static_cast<std::size_t>(n), rc::gen::inRange(0, 1000));
  Eigen::PermutationMatrix<Eigen::Dynamic> shuffle(n);
  std::vector<int> order(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) order[static_cast<std::size_t>(j)] = j;
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) {
    return keys[static_cast<std::size_t>(x)] < keys[static_cast<std::size_t>(y)];
  });
  for (int j = 0; j < n; ++j) shuffle.indices()(j) = order[static_cast<std::size_t>(j)];
  d.a = d.a * shuffle;
  return d;
}

double threshold_for(const Eigen::MatrixXd& a) {
  return static_cast<double>(std::max(a.rows(), a.cols())) * kEps;
}

// Q = H_0 H_1 ... H_{s-1}, formed densely.
Eigen::MatrixXd dense_q(const ngrc::PivotedQr& qr) {
  const Eigen::Index rows = qr.rows();
  const Eigen::Index size = std::min(rows, qr.cols());
  Eigen::MatrixXd q = Eigen::MatrixXd::Identity(rows, rows);
  for (Eigen::Index k = 0; k < size; ++k) {
    Eigen::VectorXd v = Eigen::VectorXd::Zero(rows);
    v(k) = 1.0;
    v.tail(rows - k - 1) = qr.packed().col(k).tail(rows - k - 1);
    const Eigen::MatrixXd h = Eigen::MatrixXd::Identity(rows, rows) - qr.tau(k) * v * v.transpose();
    q = q * h;
  }
  return q;
}

Eigen::MatrixXd permuted(const Eigen::MatrixXd& a, const ngrc::PivotedQr& qr) {
  Eigen::MatrixXd ap(a.rows(), a.cols());
  for (Eigen::Index i = 0; i < a.cols(); ++i) ap.col(i) = a.col(qr.permutation(i));
  return ap;
}

Eigen::MatrixXd upper_r(const ngrc::PivotedQr& qr) {
  Eigen::MatrixXd r = qr.packed().triangularView<Eigen::Upper>();
  return r;
}

}  // namespace

RC_GTEST_PROP(PivotedQrProperty, ReconstructsTheDesignWithAnOrthogonalQ, ()) {
  const Design d = random_design();
  ngrc::PivotedQr qr;
  qr.compute(d.a, threshold_for(d.a));
  const Eigen::Index rows = d.a.rows();
  const Eigen::Index n = d.a.cols();
  // The permutation is one.
  std::vector<int> seen(static_cast<std::size_t>(n), 0);
  for (Eigen::Index i = 0; i < n; ++i) ++seen[static_cast<std::size_t>(qr.permutation(i))];
  RC_ASSERT(std::all_of(seen.begin(), seen.end(), [](int c) { return c == 1; }));
  const Eigen::MatrixXd q = dense_q(qr);
  const double scale = std::max(d.a.norm(), std::numeric_limits<double>::min());
  const double bound = 4.0 * static_cast<double>(rows * n) * kEps;
  RC_ASSERT((q * upper_r(qr) - permuted(d.a, qr)).norm() <= bound * scale);
  RC_ASSERT((q.transpose() * q - Eigen::MatrixXd::Identity(rows, rows)).norm() <=
            4.0 * static_cast<double>(rows * rows) * kEps);
}

RC_GTEST_PROP(PivotedQrProperty, TheDiagonalOfRDoesNotIncrease, ()) {
  const Design d = random_design();
  ngrc::PivotedQr qr;
  qr.compute(d.a, threshold_for(d.a));
  const Eigen::Index size = std::min(d.a.rows(), d.a.cols());
  const double floor = 64.0 * kEps * d.a.norm();  // rounding residue of a zero pivot
  for (Eigen::Index k = 0; k + 1 < size; ++k) {
    const double here = std::abs(qr.packed()(k, k));
    const double next = std::abs(qr.packed()(k + 1, k + 1));
    RC_ASSERT(next <= here * (1.0 + 1e-6) + floor);
  }
}

RC_GTEST_PROP(PivotedQrProperty, RankIsEigensAndTheDesignedRank, ()) {
  const Design d = random_design();
  RC_PRE(d.exact);
  ngrc::PivotedQr qr;
  qr.compute(d.a, threshold_for(d.a));
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> eigen;
  eigen.setThreshold(threshold_for(d.a));
  eigen.compute(d.a);
  RC_ASSERT(qr.rank() == d.rank);
  RC_ASSERT(eigen.rank() == d.rank);
  RC_ASSERT(qr.nonzero_pivots() >= qr.rank());
}

RC_GTEST_PROP(PivotedQrProperty, ConditionAndSolveMatchDenseReferences, ()) {
  Design d = random_design();
  RC_PRE(!d.exact && d.a.rows() >= d.a.cols());
  const Eigen::Index n = d.a.cols();
  // Well conditioned: a dominant diagonal in the top block.
  d.a.topRows(n).diagonal().array() += 4.0 * d.a.cwiseAbs().maxCoeff();
  ngrc::PivotedQr qr;
  qr.compute(d.a, threshold_for(d.a));
  RC_ASSERT(qr.rank() == n);
  const Eigen::MatrixXd r = upper_r(qr).topRows(n);
  const Eigen::MatrixXd r_inv = r.inverse();
  const double want =
      r.cwiseAbs().colwise().sum().maxCoeff() * r_inv.cwiseAbs().colwise().sum().maxCoeff();
  RC_ASSERT(std::abs(qr.condition_1() - want) <= 1e-12 * want);
  Eigen::MatrixXd b(qr.rows(), 2);
  for (Eigen::Index i = 0; i < b.size(); ++i) b(i) = uniform(-1.0, 1.0);
  Eigen::MatrixXd x = b;
  qr.solve_upper(x, n);
  const Eigen::MatrixXd x_want = r.triangularView<Eigen::Upper>().solve(b.topRows(n));
  RC_ASSERT((x.topRows(n) - x_want).norm() <= 1e-12 * (1.0 + x_want.norm()));
  RC_ASSERT(x.bottomRows(qr.rows() - n) == b.bottomRows(qr.rows() - n));
}

RC_GTEST_PROP(PivotedQrProperty, FixedSizeInstantiationsEqualTheRunTimeOneBitForBit, ()) {
  Design d = random_design();
  const Eigen::Index n = d.a.cols();
  RC_PRE(n == 4 || n == 7 || n == 10);
  ngrc::PivotedQr fixed;
  ngrc::PivotedQr dynamic;
  switch (n) {
    case 4: fixed.compute_as<4>(d.a, threshold_for(d.a)); break;
    case 7: fixed.compute_as<7>(d.a, threshold_for(d.a)); break;
    default: fixed.compute_as<10>(d.a, threshold_for(d.a)); break;
  }
  dynamic.compute_as<Eigen::Dynamic>(d.a, threshold_for(d.a));
  ngrc::PivotedQr picked;
  picked.compute(d.a, threshold_for(d.a));
  for (const ngrc::PivotedQr* other : {&dynamic, &picked}) {
    RC_ASSERT(std::memcmp(fixed.packed().data(), other->packed().data(),
                          sizeof(double) * static_cast<std::size_t>(fixed.packed().size())) == 0);
    RC_ASSERT(fixed.rank() == other->rank());
    RC_ASSERT(fixed.nonzero_pivots() == other->nonzero_pivots());
    for (Eigen::Index k = 0; k < n; ++k) {
      RC_ASSERT(fixed.permutation(k) == other->permutation(k));
      if (k < std::min(d.a.rows(), n)) RC_ASSERT(fixed.tau(k) == other->tau(k));
    }
  }
  if (d.a.rows() >= n && fixed.rank() == n) {
    // kappa_1(R) by the fixed-size loops and by the run-time-size ones.
    double fixed_kappa = 0.0;
    switch (n) {
      case 4: fixed_kappa = fixed.condition_1_as<4>(); break;
      case 7: fixed_kappa = fixed.condition_1_as<7>(); break;
      default: fixed_kappa = fixed.condition_1_as<10>(); break;
    }
    const double dynamic_kappa = fixed.condition_1_as<Eigen::Dynamic>();
    RC_ASSERT(std::memcmp(&fixed_kappa, &dynamic_kappa, sizeof(double)) == 0);
    RC_ASSERT(fixed.condition_1() == dynamic_kappa);
  }
}
