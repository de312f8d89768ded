// fixed_order::dot_lanes (src/core/fixed_order.hpp, internal to ngrc::core)
// against the naive kernel it replaces in the alpha search's test
// projection: one fixed_order::dot per lane, on V's column. The lanes must
// give dot's bits exactly (the search's alpha and weights may not move), so
// the values span many binades: a sum taken in any other order rounds
// differently on most draws, and the comparison is of bit patterns (signed
// zeros included).
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <Eigen/Core>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include "fixed_order.hpp"
#include "generators.hpp"

namespace {

using ngrc_property::uniform;

constexpr std::size_t kLanes = 8;

// Signed values of magnitude 10^[-8, 8], a few of them exact zeros.
double wide_value() {
  if (*rc::gen::inRange(0, 20) == 0) return 0.0;
  const double magnitude = std::pow(10.0, uniform(-8.0, 8.0));
  return *rc::gen::arbitrary<bool>() ? magnitude : -magnitude;
}

template <int N>
void check_lanes(Eigen::Index len) {
  std::vector<double> x(static_cast<std::size_t>(len));
  for (double& v : x) v = wide_value();
  // V (len x kLanes) by columns for dot, and by rows for dot_lanes.
  Eigen::MatrixXd v(len, static_cast<Eigen::Index>(kLanes));
  for (Eigen::Index j = 0; j < v.cols(); ++j)
    for (Eigen::Index i = 0; i < len; ++i) v(i, j) = wide_value();
  const Eigen::MatrixXd rows = v.transpose();
  std::array<double, kLanes> out{};
  ngrc::fixed_order::dot_lanes<N>(x.data(), rows.data(), len, out);
  for (std::size_t l = 0; l < kLanes; ++l) {
    const double naive =
        ngrc::fixed_order::dot(x.data(), v.col(static_cast<Eigen::Index>(l)).data(), len);
    RC_ASSERT(std::bit_cast<std::uint64_t>(out[l]) == std::bit_cast<std::uint64_t>(naive));
  }
}

RC_GTEST_PROP(FixedOrderProperty, DotLanesAreDotBitForBitAtRunTimeLength, ()) {
  check_lanes<Eigen::Dynamic>(*rc::gen::inRange<Eigen::Index>(0, 41));
}

RC_GTEST_PROP(FixedOrderProperty, DotLanesAreDotBitForBitAtCompileTimeLengths, ()) {
  check_lanes<4>(4);
  check_lanes<7>(7);
  check_lanes<10>(10);
}

}  // namespace
