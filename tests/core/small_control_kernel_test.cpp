// The fixed-size control kernel (small_control_kernel.hpp): which specs it
// takes, and that the online controller running on it gives, on the paper's
// closed loop, the u of the general path (features, F_hat, Eq. 8 through
// FeatureBuilder and Controller) bit for bit. The property test
// tests/property/small_control_kernel_property_test.cpp covers random specs.
#include "ngrc/core/small_control_kernel.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include "ngrc/core/desired_trajectory.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/online_controller.hpp"
#include "paper_henon.hpp"

namespace {

using ngrc::Controller;
using ngrc::FeatureSpec;
using ngrc::Model;
using ngrc::SmallControlKernel;
using ngrc::test::henon;
using ngrc::test::paper_model;

// A model of `spec` with weights 0.5 and W_u = 1 (the values do not matter
// for which specs the kernel takes).
Controller controller_for(const FeatureSpec& spec) {
  Eigen::MatrixXd w = Eigen::MatrixXd::Constant(spec.output_dim(), spec.total_dim(), 0.5);
  w.leftCols(spec.control_dim).setIdentity();
  const Model model(spec, w, spec.feature_names(), {});
  return {model, Eigen::MatrixXd::Identity(spec.output_dim(), spec.output_dim())};
}

FeatureSpec small_spec() {
  FeatureSpec spec;  // the paper's: c, x, y, x^2, x*y, y^2, one output, one control
  spec.state_names = {"x", "y"};
  return spec;
}

TEST(SmallControlKernel, TakesOneTapQuadraticSingleInputSingleOutput) {
  EXPECT_TRUE(SmallControlKernel::make(controller_for(small_spec())).has_value());
  FeatureSpec no_constant = small_spec();
  no_constant.constant = false;
  EXPECT_TRUE(SmallControlKernel::make(controller_for(no_constant)).has_value());
  FeatureSpec increment = small_spec();
  increment.increment = true;
  EXPECT_TRUE(SmallControlKernel::make(controller_for(increment)).has_value());
  FeatureSpec four = small_spec();
  four.state_dim = 4;
  four.state_names = {"a", "b", "c", "d"};
  four.observed = {3, 0, 2, 1};
  EXPECT_TRUE(SmallControlKernel::make(controller_for(four)).has_value());
}

TEST(SmallControlKernel, RefusesEveryOtherShape) {
  std::vector<FeatureSpec> refused;
  refused.push_back(small_spec());
  refused.back().taps = 2;  // a delay line
  refused.push_back(small_spec());
  refused.back().orders = {2, 3};  // cubic monomials
  refused.push_back(small_spec());
  refused.back().orders = {};  // linear only
  refused.push_back(small_spec());
  refused.back().terms = {"sin(x)"};  // user terms
  refused.push_back(small_spec());
  refused.back().outputs = {0, 1};  // two outputs
  refused.push_back(small_spec());
  refused.back().control_dim = 2;  // two controls
  refused.push_back(small_spec());
  refused.back().state_dim = 5;  // five observed components
  refused.back().state_names = {"a", "b", "c", "d", "e"};
  refused.back().observed = {0, 1, 2, 3, 4};
  for (const FeatureSpec& spec : refused) {
    EXPECT_FALSE(SmallControlKernel::make(controller_for(spec)).has_value())
        << "taps " << spec.taps << ", " << spec.orders.size() << " orders, " << spec.terms.size()
        << " terms, " << spec.output_dim() << " outputs, " << spec.control_dim << " controls, "
        << spec.observed.size() << " observed";
  }
}

// P_U1 -> P_U2 with K = 0.9 (Sec. VI B), the map driven by the online
// controller's u; at every step the general path is evaluated on the same
// measurement and must give the same bits.
TEST(SmallControlKernel, OnlineControllerGivesTheGeneralPathsControlOnThePaperLoop) {
  const Model& model = paper_model();
  Controller controller(model, Eigen::MatrixXd::Constant(1, 1, 0.9));
  const auto target = ngrc::DesiredTrajectory::fixed_point(henon(), model.spec(), 2);
  ngrc::OnlineController online(controller, target);
  const ngrc::FeatureBuilder builder(model.spec());
  Eigen::Vector2d x = ngrc::test::henon_fixed_point(1);
  std::vector<double> o(static_cast<std::size_t>(model.spec().state_feature_dim()));
  std::vector<double> next(2);
  int changed = 0;
  for (int i = 0; i < 200; ++i) {
    const std::vector<double> state{x(0), x(1)};
    const double y_des = target.at(i)[0];
    const double y_des_next = target.at(i + 1)[0];
    builder.state_features(state, o);  // observed = {0, 1}: lin is the state
    double general = 0.0;
    controller.compute(o, std::span(state.data(), 1), std::span(&y_des, 1),
                       std::span(&y_des_next, 1), std::span(&general, 1));
    const double u = online.step(state)[0];
    ASSERT_EQ(std::bit_cast<std::uint64_t>(u), std::bit_cast<std::uint64_t>(general))
        << "step " << i;
    changed += u != 0.0 ? 1 : 0;
    const std::vector<double> u_vec{u};
    henon().step(state, u_vec, next);
    x << next[0], next[1];
  }
  EXPECT_GT(changed, 150);  // the loop really acted
  // and converged as Eq. 10 says: e_200 = K^200 e_0, up to the bias of the
  // weights' rounding (1e-13, Sec. VI A).
  const double e0 = ngrc::test::henon_fixed_point(1)(0) - ngrc::test::henon_fixed_point(2)(0);
  EXPECT_NEAR(x(0) - ngrc::test::henon_fixed_point(2)(0), std::pow(0.9, 200) * e0, 1e-12);
}

}  // namespace
