// The one-sided Jacobi SVD (small_svd.hpp): values worked by hand, reuse and
// errors. Random matrices against Eigen: tests/property/small_svd_property_test.cpp.
#include "ngrc/core/small_svd.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>
#include <string>

#include "heap_counter.hpp"

// Orthogonal columns need no rotation: the singular values are the column
// norms, sorted (3, 2, 0), V the permutation that sorts them, U^T b the
// normalised columns' products, zero for the zero column.
TEST(SmallSvd, SortsOrthogonalColumnsWithoutRotating) {
  Eigen::MatrixXd a(3, 3);
  a << 0.0, 2.0, 0.0,  //
      0.0, 0.0, 3.0,   //
      0.0, 0.0, 0.0;
  ngrc::SmallSvd svd;
  svd.compute(a);
  ASSERT_TRUE(svd.converged());
  EXPECT_EQ(svd.sweeps(), 1);
  EXPECT_EQ(svd.singular_values(), Eigen::Vector3d(3.0, 2.0, 0.0));
  // Columns: s = 3 is column 2 of A (e_2), s = 2 column 1 (e_1), s = 0
  // column 0 (e_0).
  const Eigen::Matrix3d want_v = (Eigen::Matrix3d() << 0, 0, 1, 0, 1, 0, 1, 0, 0).finished();
  EXPECT_EQ(svd.v(), want_v);
  Eigen::MatrixXd b(3, 1);
  b << 5.0, 7.0, 11.0;
  Eigen::MatrixXd ut_b;
  svd.apply_ut(b, ut_b);
  // u_0 = (0, 1, 0), u_1 = (1, 0, 0): U^T b = (7, 5, 0).
  EXPECT_EQ(ut_b, Eigen::Vector3d(7.0, 5.0, 0.0));
}

// [1 1; 0 1]: singular values (sqrt(5) +- 1) / 2, the golden ratio and its
// inverse.
TEST(SmallSvd, FactorsATwoByTwoShear) {
  Eigen::MatrixXd a(2, 2);
  a << 1.0, 1.0, 0.0, 1.0;
  ngrc::SmallSvd svd;
  svd.compute(a);
  ASSERT_TRUE(svd.converged());
  const double phi = (std::sqrt(5.0) + 1.0) / 2.0;
  EXPECT_NEAR(svd.singular_values()(0), phi, 4e-16 * phi);
  EXPECT_NEAR(svd.singular_values()(1), 1.0 / phi, 4e-16 * phi);
  const Eigen::MatrixXd av = a * svd.v();
  EXPECT_NEAR(av.col(0).dot(av.col(1)), 0.0, 1e-15);
}

TEST(SmallSvd, ReusesItsStorageWithoutAllocating) {
  const Eigen::MatrixXd a = Eigen::MatrixXd::Random(7, 7);
  ngrc::SmallSvd fresh;
  fresh.compute(a);
  ngrc::SmallSvd reused;
  reused.compute(Eigen::MatrixXd::Random(4, 4));
  reused.compute(a);
  const long before = g_heap.load();
  reused.compute(a);
  EXPECT_EQ(g_heap.load(), before);
  EXPECT_EQ(reused.singular_values(), fresh.singular_values());
  EXPECT_EQ(reused.v(), fresh.v());
}

TEST(SmallSvd, RefusesShapesOutsideItsRangeByName) {
  ngrc::SmallSvd svd;
  const auto message = [&](const Eigen::MatrixXd& a) {
    try {
      svd.compute(a);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message(Eigen::MatrixXd::Zero(3, 4)),
            "SmallSvd: needs a square matrix of 1..16 columns, got 3 x 4");
  EXPECT_EQ(message(Eigen::MatrixXd::Zero(17, 17)),
            "SmallSvd: needs a square matrix of 1..16 columns, got 17 x 17");
  EXPECT_EQ(message(Eigen::MatrixXd::Zero(0, 0)),
            "SmallSvd: needs a square matrix of 1..16 columns, got 0 x 0");
  svd.compute(Eigen::MatrixXd::Identity(2, 2));
  Eigen::MatrixXd out;
  try {
    svd.apply_ut(Eigen::MatrixXd::Zero(3, 1), out);
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "SmallSvd::apply_ut: b has 3 rows, the factor 2");
  }
}
