// The NG-RC feature vector (features.hpp) against a naive product of
// monomials, for random specs.
//
// The naive reference enumerates ALL n^p index tuples (i_1, ..., i_p) over the
// n = k |X| linear features in lexicographic order, keeps the non-decreasing
// ones, and multiplies lin[i_1] * ... * lin[i_p] left to right. That is the
// definition of O_nonlin in Eq. 13 (one term per unique monomial, in
// lexicographic order of the tuples), with no index table and no fast path,
// so it shares no code with FeatureBuilder.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "generators.hpp"
#include "ngrc/core/features.hpp"

namespace {

using ngrc::FeatureBuilder;
using ngrc::FeatureSpec;
using ngrc_property::random_spec;
using ngrc_property::uniform;

// The non-decreasing tuples of length p over [0, n), lexicographic, by
// filtering the full odometer enumeration of [0, n)^p.
std::vector<std::vector<int>> naive_monomials(int n, int p) {
  std::vector<std::vector<int>> out;
  std::vector<int> t(static_cast<std::size_t>(p), 0);
  while (true) {
    if (std::is_sorted(t.begin(), t.end())) out.push_back(t);
    int pos = p - 1;
    while (pos >= 0 && ++t[static_cast<std::size_t>(pos)] == n)
      t[static_cast<std::size_t>(pos--)] = 0;
    if (pos < 0) return out;
  }
}

// O_X = c (+) lin (+) the monomials of each order in `orders`, naively.
std::vector<double> naive_state_features(const FeatureSpec& spec, const std::vector<double>& lin) {
  std::vector<double> out;
  if (spec.constant) out.push_back(spec.constant_value);
  out.insert(out.end(), lin.begin(), lin.end());
  for (int p : spec.orders) {
    for (const auto& t : naive_monomials(static_cast<int>(lin.size()), p)) {
      double prod = 1.0;
      for (int i : t) prod *= lin[static_cast<std::size_t>(i)];
      out.push_back(prod);
    }
  }
  return out;
}

std::vector<double> random_linear(const FeatureSpec& spec) {
  std::vector<double> lin(static_cast<std::size_t>(spec.linear_dim()));
  for (double& v : lin) v = uniform(-3.0, 3.0);
  return lin;
}

RC_GTEST_PROP(FeaturesProperty, StateFeaturesEqualTheNaiveMonomialProducts, ()) {
  const FeatureSpec spec = random_spec();
  const FeatureBuilder builder(spec);
  const std::vector<double> lin = random_linear(spec);
  const std::vector<double> expected = naive_state_features(spec, lin);
  RC_ASSERT(static_cast<int>(expected.size()) == spec.state_feature_dim());

  // One guard entry past the end catches a write beyond state_feature_dim().
  constexpr double kGuard = -12345.678;
  std::vector<double> out(expected.size() + 1, kGuard);
  builder.state_features(lin, std::span<double>(out.data(), expected.size()));
  RC_ASSERT(out.back() == kGuard);
  for (std::size_t m = 0; m < expected.size(); ++m) {
    // The naive product starts from 1.0 and the fast one from the first
    // factor: the same p roundings up to one extra exact multiplication by
    // 1, so the two agree to a few ulps of the product.
    const double tol = 8.0 * std::numeric_limits<double>::epsilon() * std::abs(expected[m]);
    RC_ASSERT(std::abs(out[m] - expected[m]) <= tol);
  }
}

RC_GTEST_PROP(FeaturesProperty, DimensionsAndNamesMatchTheNaiveCount, ()) {
  const FeatureSpec spec = random_spec();
  const int n = spec.taps * static_cast<int>(spec.observed.size());
  int monomials = 0;
  for (int p : spec.orders) monomials += static_cast<int>(naive_monomials(n, p).size());
  RC_ASSERT(spec.linear_dim() == n);
  RC_ASSERT(spec.nonlinear_dim() == monomials);
  RC_ASSERT(spec.state_feature_dim() == (spec.constant ? 1 : 0) + n + monomials);
  RC_ASSERT(spec.total_dim() == spec.control_dim + spec.state_feature_dim());
  RC_ASSERT(spec.history_length() == (spec.taps - 1) * spec.skip + 1);

  // One name per entry of O_total, all different (each names one monomial).
  std::vector<std::string> state_names;
  for (int c = 0; c < spec.state_dim; ++c) state_names.push_back("s" + std::to_string(c));
  const auto names = spec.feature_names(state_names);
  RC_ASSERT(static_cast<int>(names.size()) == spec.total_dim());
  RC_ASSERT(std::set<std::string>(names.begin(), names.end()).size() == names.size());
}

}  // namespace
