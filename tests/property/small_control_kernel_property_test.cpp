// The fixed-size control kernel (small_control_kernel.hpp) against the
// general path it replaces: FeatureBuilder::state_features on the observed
// components, then Controller::compute (Model::predict_free and Eq. 8). For
// random supported specs, weights, gains and measurements the two must give
// the same u bit for bit (the kernel only fixes the loop bounds at compile
// time; it must not reorder a single floating-point operation).
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <bit>
#include <cstdint>
#include <vector>

#include "generators.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/small_control_kernel.hpp"

namespace {

using ngrc::Controller;
using ngrc::FeatureBuilder;
using ngrc::FeatureSpec;
using ngrc::Model;
using ngrc::SmallControlKernel;
using ngrc_property::random_components;
using ngrc_property::uniform;

// A supported spec: one tap, quadratic monomials, one output, one control,
// 1..4 observed components of a state of up to 6.
FeatureSpec random_small_spec() {
  FeatureSpec spec;
  spec.state_dim = *rc::gen::inRange(1, 7);
  spec.control_dim = 1;
  spec.observed = random_components(spec.state_dim);
  if (spec.observed.size() > 4) spec.observed.resize(4);
  spec.outputs = {*rc::gen::inRange(0, spec.state_dim)};
  spec.taps = 1;
  spec.skip = *rc::gen::inRange(1, 4);  // irrelevant with one tap
  spec.orders = {2};
  spec.constant = *rc::gen::arbitrary<bool>();
  spec.constant_value = uniform(-2.0, 2.0);
  spec.increment = *rc::gen::arbitrary<bool>();
  return spec;
}

std::uint64_t bits(double v) {
  return std::bit_cast<std::uint64_t>(v);
}

}  // namespace

RC_GTEST_PROP(SmallControlKernel, EqualsTheGeneralPathBitForBit, ()) {
  const FeatureSpec spec = random_small_spec();
  Eigen::MatrixXd w(1, spec.total_dim());
  for (Eigen::Index j = 0; j < w.cols(); ++j) w(0, j) = uniform(-2.0, 2.0);
  // W_u away from 0, so that the controller accepts it.
  w(0, 0) = (*rc::gen::arbitrary<bool>() ? 1.0 : -1.0) * uniform(0.1, 2.0);
  const Model model(spec, w, spec.feature_names(), {});
  Controller controller(model, Eigen::MatrixXd::Constant(1, 1, uniform(-2.0, 2.0)));
  const auto kernel = SmallControlKernel::make(controller);
  RC_ASSERT(kernel.has_value());

  const FeatureBuilder builder(spec);
  std::vector<double> x(static_cast<std::size_t>(spec.state_dim));
  std::vector<double> lin(spec.observed.size());
  std::vector<double> o(static_cast<std::size_t>(spec.state_feature_dim()));
  for (int trial = 0; trial < 8; ++trial) {
    for (double& v : x) v = uniform(-3.0, 3.0);
    const double y_des = uniform(-2.0, 2.0);
    const double y_des_next = uniform(-2.0, 2.0);
    for (std::size_t q = 0; q < lin.size(); ++q) {
      lin[q] = x[static_cast<std::size_t>(spec.observed[q])];
    }
    builder.state_features(lin, o);
    const double y = x[static_cast<std::size_t>(spec.outputs[0])];
    double u = 0.0;
    controller.compute(o, std::span(&y, 1), std::span(&y_des, 1), std::span(&y_des_next, 1),
                       std::span(&u, 1));
    RC_ASSERT(bits(kernel->control(x.data(), y_des, y_des_next)) == bits(u));
  }
}
