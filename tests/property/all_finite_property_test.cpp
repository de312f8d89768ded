// detail::all_finite (src/core/all_finite.hpp, internal to ngrc::core)
// against Eigen's allFinite(), which the fits and the alpha search used
// before: the same answer on arrays of any length whose values are drawn
// from every class of double (zeros of both signs, subnormals, the largest
// finite values, infinities, quiet and signalling NaNs with any payload, and
// random bit patterns), and at every position of a single non-finite value.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <Eigen/Core>
#include <bit>
#include <cstdint>
#include <limits>

#include "all_finite.hpp"

namespace {

// A double of a random class; about one in six is not finite.
double any_double() {
  using limits = std::numeric_limits<double>;
  switch (*rc::gen::inRange(0, 12)) {
    case 0: return 0.0;
    case 1: return -0.0;
    case 2: return limits::denorm_min();
    case 3: return -limits::max();
    case 4: return limits::max();
    case 5: return limits::min();
    case 6: return limits::infinity();
    case 7: return -limits::infinity();
    case 8: {  // a NaN: exponent all ones, a non-zero payload, either sign
      const auto payload = *rc::gen::inRange<std::uint64_t>(1, std::uint64_t{1} << 52U);
      const std::uint64_t sign = *rc::gen::arbitrary<bool>() ? std::uint64_t{1} << 63U : 0;
      return std::bit_cast<double>(sign | 0x7ff0000000000000ULL | payload);
    }
    default:  // any bit pattern (mostly finite)
      return std::bit_cast<double>(*rc::gen::arbitrary<std::uint64_t>());
  }
}

RC_GTEST_PROP(AllFiniteProperty, IsEigensAllFiniteOnValuesOfEveryClass, ()) {
  const auto len = *rc::gen::inRange<Eigen::Index>(0, 40);
  Eigen::VectorXd x(len);
  for (Eigen::Index i = 0; i < len; ++i) x(i) = any_double();
  RC_ASSERT(ngrc::detail::all_finite(x) == x.allFinite());
}

RC_GTEST_PROP(AllFiniteProperty, FindsOneNonFiniteValueAtAnyPosition, ()) {
  const auto len = *rc::gen::inRange<Eigen::Index>(1, 40);
  Eigen::MatrixXd m = Eigen::MatrixXd::Constant(3, len, 1.5);
  RC_ASSERT(ngrc::detail::all_finite(m));
  const auto at = *rc::gen::inRange<Eigen::Index>(0, m.size());
  m.data()[at] = *rc::gen::element(std::numeric_limits<double>::infinity(),
                                   -std::numeric_limits<double>::infinity(),
                                   std::numeric_limits<double>::quiet_NaN());
  RC_ASSERT(!ngrc::detail::all_finite(m));
}

}  // namespace
