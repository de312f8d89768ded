// The controller's one-input, one-output shortcut (controller.cpp: the
// singular value |w| and W_u^+ = 1/w, no SVD) against what it replaces: the
// JacobiSVD of the 1 x 1 W_u and V S^-1 U^T. For w of every sign and of
// magnitudes from 2^-60 to 2^60 (across the acceptance threshold 1e-8) the
// two must accept and refuse the same W_u and give the same W_u^+ and
// condition number bit for bit.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <Eigen/SVD>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "generators.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/features.hpp"

namespace {

using ngrc::Controller;
using ngrc::ControllerOptions;
using ngrc::FeatureSpec;
using ngrc::Model;
using ngrc_property::uniform;

std::uint64_t bits(double v) {
  return std::bit_cast<std::uint64_t>(v);
}

}  // namespace

RC_GTEST_PROP(ControllerProperty, ScalarPseudoInverseIsTheSvdsBitForBit, ()) {
  const FeatureSpec spec;  // the paper's: one control, one output
  Eigen::MatrixXd w(1, spec.total_dim());
  for (Eigen::Index j = 1; j < w.cols(); ++j) w(0, j) = uniform(-2.0, 2.0);
  const double sign = *rc::gen::arbitrary<bool>() ? 1.0 : -1.0;
  const int exponent = *rc::gen::inRange(-60, 61);
  // One case in 20 an exact zero (refused: no singular value to act through).
  const double wu =
      *rc::gen::inRange(0, 20) == 0 ? 0.0 : sign * std::ldexp(uniform(1.0, 2.0), exponent);
  w(0, 0) = wu;
  const Model model(spec, w, spec.feature_names(), {});

  // The general path, as it stands for d_u > 1.
  const Eigen::MatrixXd w_u = Eigen::MatrixXd::Constant(1, 1, wu);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(w_u, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd& s = svd.singularValues();
  const double condition = s(0) > 0.0 ? s(0) / s(0) : std::numeric_limits<double>::infinity();
  const ControllerOptions options;
  const bool accepted = s(0) >= options.min_singular_value && condition <= options.max_condition;
  if (!accepted) {
    RC_ASSERT_THROWS_AS(Controller(model, Eigen::MatrixXd::Constant(1, 1, 0.5)), ngrc::InputError);
    return;
  }
  const Eigen::MatrixXd expected =
      svd.matrixV() * s.cwiseInverse().asDiagonal() * svd.matrixU().transpose();
  const Controller controller(model, Eigen::MatrixXd::Constant(1, 1, 0.5));
  RC_ASSERT(bits(controller.control_pseudo_inverse()(0, 0)) == bits(expected(0, 0)));
  RC_ASSERT(bits(controller.control_condition_number()) == bits(condition));
}
