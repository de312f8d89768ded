// RapidCheck generators shared by the property tests: random feature specs
// and bounded random numbers. Sizes are kept small so that the naive
// reference implementations (which enumerate n^p index tuples) stay fast.
#pragma once

#include <rapidcheck.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include "ngrc/core/features.hpp"

namespace ngrc_property {

/// A double uniform on [lo, hi] on a grid of 2^20 steps (RapidCheck has no
/// floating-point range generator; the grid is fine enough for these checks).
inline double uniform(double lo, double hi) {
  constexpr std::int64_t kSteps = 1 << 20;
  const auto k = *rc::gen::inRange<std::int64_t>(0, kSteps + 1);
  return lo + (hi - lo) * static_cast<double>(k) / static_cast<double>(kSteps);
}

/// A non-empty subset of {0, ..., n-1} in random order (no repeats).
inline std::vector<int> random_components(int n) {
  std::vector<int> perm(static_cast<std::size_t>(n));
  std::iota(perm.begin(), perm.end(), 0);
  // A permutation from random sort keys: shrinks toward the identity.
  const auto keys =
      *rc::gen::container<std::vector<int>>(static_cast<std::size_t>(n), rc::gen::inRange(0, 1000));
  std::stable_sort(perm.begin(), perm.end(), [&](int a, int b) {
    return keys[static_cast<std::size_t>(a)] < keys[static_cast<std::size_t>(b)];
  });
  perm.resize(static_cast<std::size_t>(*rc::gen::inRange(1, n + 1)));
  return perm;
}

/// A valid FeatureSpec: state dimension 1..4, any observed and output
/// components, k = 1..4 taps of skip s = 1..4, orders a subset of {2, 3, 4}
/// in any order (kept only while the number of monomials stays small), with
/// or without the constant.
inline ngrc::FeatureSpec random_spec() {
  ngrc::FeatureSpec spec;
  spec.state_dim = *rc::gen::inRange(1, 5);
  spec.control_dim = *rc::gen::inRange(1, 4);
  spec.observed = random_components(spec.state_dim);
  spec.outputs = random_components(spec.state_dim);
  spec.taps = *rc::gen::inRange(1, 5);
  spec.skip = *rc::gen::inRange(1, 5);
  const double lin = static_cast<double>(spec.taps) * static_cast<double>(spec.observed.size());
  spec.orders.clear();
  for (int p : {2, 3, 4}) {
    if (*rc::gen::arbitrary<bool>() && std::pow(lin, p) <= 5000.0) spec.orders.push_back(p);
  }
  if (spec.orders.size() > 1 && *rc::gen::arbitrary<bool>()) {
    std::reverse(spec.orders.begin(), spec.orders.end());
  }
  spec.constant = *rc::gen::arbitrary<bool>();
  spec.constant_value = uniform(-2.0, 2.0);
  return spec;
}

}  // namespace ngrc_property
