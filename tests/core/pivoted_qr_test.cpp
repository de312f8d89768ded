// The small-design pivoted QR (pivoted_qr.hpp): values worked by hand, the
// rank rules, reuse of its storage, and its errors. The random-design checks
// against naive references are in tests/property/pivoted_qr_property_test.cpp.
#include "ngrc/core/pivoted_qr.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "heap_counter.hpp"

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

bool same_bits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

}  // namespace

// A = [0 3; 0 4]: the second column (norm 5) is pivoted first. Its reflector,
// by makeHouseholder's rule, is beta = -5 (a_00 = 3 >= 0), v = [1; 4 (1 / 8)]
// and tau = (-5 - 3) / -5 = 8 / 5. The zero column leaves a zero pivot, which
// falls below the nonzero-pivot threshold: one nonzero pivot, rank 1.
TEST(PivotedQr, FactorsATwoByTwoByHand) {
  Eigen::MatrixXd a(2, 2);
  a << 0.0, 3.0, 0.0, 4.0;
  ngrc::PivotedQr qr;
  qr.compute(a, 2.0 * kEps);
  EXPECT_EQ(qr.permutation(0), 1);
  EXPECT_EQ(qr.permutation(1), 0);
  EXPECT_EQ(qr.packed()(0, 0), -5.0);
  EXPECT_EQ(qr.packed()(1, 0), 0.5);
  EXPECT_EQ(qr.packed()(0, 1), 0.0);
  EXPECT_EQ(qr.packed()(1, 1), 0.0);
  EXPECT_EQ(qr.tau(0), 8.0 / 5.0);
  EXPECT_EQ(qr.tau(1), 0.0);
  EXPECT_EQ(qr.nonzero_pivots(), 1);
  EXPECT_EQ(qr.rank(), 1);
  // Q^T [3; 4] = [-5; 0]: w = 3 + 0.5 * 4 = 5, tau w = 8 (1.6 * 5 rounds to 8).
  Eigen::MatrixXd b(2, 1);
  b << 3.0, 4.0;
  qr.apply_qt(b, 1);
  EXPECT_EQ(b(0, 0), -5.0);
  EXPECT_EQ(b(1, 0), 0.0);
}

// An upper triangular design is its own R up to signs: every column's tail
// below the pivot is zero, so no reflector acts (tau = 0) and beta = a_kk.
// With the columns already in decreasing norm, the permutation is the
// identity; kappa_1 and the back substitution are then exact on these
// small integers.
TEST(PivotedQr, LeavesATriangularDesignInDecreasingOrderAsItIs) {
  Eigen::MatrixXd a(3, 3);
  a << 4.0, 1.0, 1.0,  //
      0.0, 2.0, 0.0,   //
      0.0, 0.0, 1.0;
  ngrc::PivotedQr qr;
  qr.compute(a, 3.0 * kEps);
  for (Eigen::Index k = 0; k < 3; ++k) {
    EXPECT_EQ(qr.permutation(k), k);
    EXPECT_EQ(qr.tau(k), 0.0);
  }
  EXPECT_TRUE(same_bits(qr.packed(), a));
  EXPECT_EQ(qr.rank(), 3);
  // |R|_1 = max(4, 3, 2) = 4; R^-1 = [1/4 -1/8 -1/4; 0 1/2 0; 0 0 1], |R^-1|_1
  // = max(1/4, 5/8, 5/4) = 5/4: kappa_1 = 5.
  EXPECT_EQ(qr.condition_1(), 5.0);
  Eigen::MatrixXd x(3, 1);
  x << 7.0, 4.0, 1.0;  // R [1; 2; 1]
  qr.solve_upper(x, 3);
  EXPECT_EQ(x(0, 0), 1.0);
  EXPECT_EQ(x(1, 0), 2.0);
  EXPECT_EQ(x(2, 0), 1.0);
}

// Column 3 = column 0 + column 1 exactly (small integers): rank 2 of 3 with
// the rank threshold max(rows, n) eps, as Eigen's ColPivHouseholderQR finds.
TEST(PivotedQr, FindsAnExactRankGapAsEigenDoes) {
  Eigen::MatrixXd a(5, 3);
  a << 1.0, 0.0, 1.0,  //
      2.0, 1.0, 3.0,   //
      0.0, 3.0, 3.0,   //
      1.0, -1.0, 0.0,  //
      4.0, 2.0, 6.0;
  ngrc::PivotedQr qr;
  qr.compute(a, 5.0 * kEps);
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> eigen;
  eigen.setThreshold(5.0 * kEps);
  eigen.compute(a);
  EXPECT_EQ(qr.rank(), 2);
  EXPECT_EQ(eigen.rank(), 2);
  // The first pivot is the column of largest norm, the sum (norm sqrt(55)).
  EXPECT_EQ(qr.permutation(0), 2);
  EXPECT_NEAR(std::abs(qr.packed()(0, 0)), std::sqrt(55.0), 4.0 * kEps * std::sqrt(55.0));
  // The diagonal magnitudes agree with Eigen's to rounding.
  for (Eigen::Index k = 0; k < 2; ++k) {
    EXPECT_NEAR(std::abs(qr.packed()(k, k)), std::abs(eigen.matrixQR()(k, k)), 1e-14 * 8.0);
  }
  EXPECT_LT(std::abs(qr.packed()(2, 2)), 5.0 * kEps * std::sqrt(55.0));
}

// Fewer rows than columns: min(rows, n) reflectors, rank at most rows.
TEST(PivotedQr, HandlesFewerRowsThanColumns) {
  Eigen::MatrixXd a(2, 4);
  a << 1.0, 2.0, 0.0, 1.0,  //
      0.0, 1.0, 3.0, 1.0;
  ngrc::PivotedQr qr;
  qr.compute(a, 4.0 * kEps);
  EXPECT_EQ(qr.rank(), 2);
  EXPECT_EQ(qr.nonzero_pivots(), 2);
  EXPECT_EQ(qr.permutation(0), 2);  // norm 3, the largest
}

// The all-zero design: no pivot is nonzero by either rule, rank 0.
TEST(PivotedQr, GivesRankZeroForAZeroDesign) {
  ngrc::PivotedQr qr;
  qr.compute(Eigen::MatrixXd::Zero(6, 7), 7.0 * kEps);
  EXPECT_EQ(qr.rank(), 0);
  EXPECT_TRUE(same_bits(qr.packed(), Eigen::MatrixXd::Zero(6, 7)));
}

// Storage kept between factorisations: a second shape and back gives the
// bits of a fresh object, and a repeated shape allocates nothing.
TEST(PivotedQr, ReusedStorageEqualsAFreshFactorisationAndDoesNotAllocate) {
  const Eigen::MatrixXd a = Eigen::MatrixXd::Random(10, 7);
  const Eigen::MatrixXd b = Eigen::MatrixXd::Random(13, 5);
  ngrc::PivotedQr fresh;
  fresh.compute(a, 10.0 * kEps);
  ngrc::PivotedQr reused;
  reused.compute(a, 10.0 * kEps);
  reused.compute(b, 13.0 * kEps);
  const long before = g_heap.load();
  reused.compute(b, 13.0 * kEps);
  EXPECT_EQ(g_heap.load(), before) << "a repeated shape allocated";
  reused.compute(a, 10.0 * kEps);
  EXPECT_TRUE(same_bits(reused.packed(), fresh.packed()));
  EXPECT_EQ(reused.rank(), fresh.rank());
  for (Eigen::Index k = 0; k < 7; ++k) {
    EXPECT_EQ(reused.permutation(k), fresh.permutation(k));
    EXPECT_EQ(reused.tau(k), fresh.tau(k));
  }
}

TEST(PivotedQr, RefusesShapesOutsideItsRangeByName) {
  ngrc::PivotedQr qr;
  const auto message = [&](auto&& call) {
    try {
      call();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message([&] { qr.compute(Eigen::MatrixXd::Zero(3, 17), 1e-15); }),
            "PivotedQr: needs 1..16 columns and at least one row, got 3 x 17");
  EXPECT_EQ(message([&] { qr.compute(Eigen::MatrixXd::Zero(3, 0), 1e-15); }),
            "PivotedQr: needs 1..16 columns and at least one row, got 3 x 0");
  EXPECT_EQ(message([&] { qr.compute(Eigen::MatrixXd::Zero(0, 4), 1e-15); }),
            "PivotedQr: needs 1..16 columns and at least one row, got 0 x 4");
  EXPECT_EQ(message([&] { qr.compute_as<7>(Eigen::MatrixXd::Zero(9, 6), 1e-15); }),
            "PivotedQr: the instantiation for 7 columns got 6");
  qr.compute(Eigen::MatrixXd::Identity(9, 6), 1e-15);
  EXPECT_EQ(message([&] { (void)qr.condition_1_as<7>(); }),
            "PivotedQr::condition_1: the instantiation for 7 columns got 6");
}
