// Shared helpers for the test suite.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include <Eigen/Core>
#include "ngrc/core/error.hpp"

/// Element-wise |a - b| <= tol, with a readable failure message.
#define EXPECT_EIGEN_NEAR(a, b, tol)                                                    \
  do {                                                                                  \
    const Eigen::MatrixXd ngrc_a_ = (a);                                                \
    const Eigen::MatrixXd ngrc_b_ = (b);                                                \
    ASSERT_EQ(ngrc_a_.rows(), ngrc_b_.rows());                                          \
    ASSERT_EQ(ngrc_a_.cols(), ngrc_b_.cols());                                          \
    EXPECT_LE((ngrc_a_ - ngrc_b_).cwiseAbs().maxCoeff(), (tol)) << "expected\n"         \
                                                                << ngrc_b_ << "\ngot\n" \
                                                                << ngrc_a_;             \
  } while (0)

/// Expects `f` to throw ngrc::InputError whose message contains `fragment`.
inline void expect_input_error(const std::function<void()>& f, const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "expected InputError mentioning " << fragment;
  } catch (const ngrc::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}
