// The delay line (ObservationHistory, features.hpp) against a naive one, for
// random k taps and skip s.
//
// The naive reference keeps the WHOLE trajectory in a std::vector and reads
// O_lin,i = X_i (+) X_{i-s} (+) ... (+) X_{i-(k-1)s} straight from it, with the
// "hold" past X_j = X_0 for j < 0 that fill() stands for. The ring buffer must
// give the same values, bit for bit (it only copies), after any number of
// pushes, including many wraps of the ring.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <vector>

#include "generators.hpp"
#include "ngrc/core/features.hpp"

namespace {

using ngrc::FeatureSpec;
using ngrc::ObservationHistory;
using ngrc_property::random_spec;
using ngrc_property::uniform;

using State = std::vector<double>;

// O_lin for the newest entry of `trajectory` (index 0 is the state given to
// fill(), which also stands for every state before it).
std::vector<double> naive_linear(const FeatureSpec& spec, const std::vector<State>& trajectory) {
  const long newest = static_cast<long>(trajectory.size()) - 1;
  std::vector<double> lin;
  for (int j = 0; j < spec.taps; ++j) {
    long at = newest - static_cast<long>(j) * spec.skip;
    if (at < 0) at = 0;  // the held past
    for (int c : spec.observed) {
      lin.push_back(trajectory[static_cast<std::size_t>(at)][static_cast<std::size_t>(c)]);
    }
  }
  return lin;
}

State random_state(int dim) {
  State x(static_cast<std::size_t>(dim));
  for (double& v : x) v = uniform(-10.0, 10.0);
  return x;
}

RC_GTEST_PROP(HistoryProperty, RingBufferEqualsTheFullTrajectory, ()) {
  const FeatureSpec spec = random_spec();
  ObservationHistory history(spec);
  // Up to several times the ring length, so the ring wraps many times.
  const int pushes = *rc::gen::inRange(0, 4 * spec.history_length() + 8);

  std::vector<State> trajectory{random_state(spec.state_dim)};
  history.fill(trajectory.front());
  std::vector<double> lin(static_cast<std::size_t>(spec.linear_dim()));
  for (int step = 0; step <= pushes; ++step) {
    if (step > 0) {
      trajectory.push_back(random_state(spec.state_dim));
      history.push(trajectory.back());
    }
    history.linear(lin);
    RC_ASSERT(lin == naive_linear(spec, trajectory));
  }
}

RC_GTEST_PROP(HistoryProperty, RefillForgetsThePast, ()) {
  // fill() after pushes is the same as a fresh line filled with that state.
  const FeatureSpec spec = random_spec();
  ObservationHistory used(spec);
  used.fill(random_state(spec.state_dim));
  const int pushes = *rc::gen::inRange(0, 2 * spec.history_length() + 3);
  for (int i = 0; i < pushes; ++i) used.push(random_state(spec.state_dim));

  const State x0 = random_state(spec.state_dim);
  used.fill(x0);
  ObservationHistory fresh(spec);
  fresh.fill(x0);
  const State x1 = random_state(spec.state_dim);
  used.push(x1);
  fresh.push(x1);
  std::vector<double> a(static_cast<std::size_t>(spec.linear_dim()));
  std::vector<double> b(a.size());
  used.linear(a);
  fresh.linear(b);
  RC_ASSERT(a == b);
  RC_ASSERT(a == naive_linear(spec, {x0, x1}));
}

}  // namespace
