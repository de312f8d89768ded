// The exported C header against the library, bit for bit.
//
// tests/CMakeLists.txt trains the models and exports the headers with the
// built `ngrc` at build time; export_wrappers.c compiles them as C99 (-Werror
// -pedantic) and this file includes them as C++ (-Werror). For every header,
// 10^4 steps on random measurements and targets go through
//   - ngrc::OnlineController::step(measurement, y_des, y_des_next, u),
//   - PREFIX_step compiled as C99, and
//   - PREFIX_step compiled as C++,
// and u, the saturation flag and O_X (PREFIX_features against
// FeatureBuilder::state_features on the library's ObservationHistory) must be
// bit-identical: the stated bound is 0 ulps (docs/export.md).
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "c_side.h"
#include "ngrc/core/actuator_limits.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/online_controller.hpp"

namespace {

constexpr int kSteps = 10'000;
constexpr double kInf = std::numeric_limits<double>::infinity();

ngrc::Model load(const std::string& name) {
  return ngrc::Model::load(std::string(NGRC_EXPORT_DIR) + "/" + name + ".json");
}

// The distance in units in the last place between two doubles (0: the same
// bits; NaNs compare by bits only).
std::uint64_t ulps(double a, double b) {
  const auto ia = std::bit_cast<std::int64_t>(a);
  const auto ib = std::bit_cast<std::int64_t>(b);
  if (ia == ib) return 0;
  if (std::isnan(a) || std::isnan(b)) return std::numeric_limits<std::uint64_t>::max();
  // Map the sign-magnitude bit patterns onto a monotone integer line.
  auto ordered = [](std::int64_t i) {
    return i < 0 ? std::numeric_limits<std::int64_t>::min() - i : i;
  };
  const std::int64_t oa = ordered(ia);
  const std::int64_t ob = ordered(ib);
  return oa > ob ? static_cast<std::uint64_t>(oa) - static_cast<std::uint64_t>(ob)
                 : static_cast<std::uint64_t>(ob) - static_cast<std::uint64_t>(oa);
}

template <class State>
struct Api {
  void (*init)(State*);
  void (*observe)(State*, const double*);
  void (*features)(const State*, double*);
  int (*step)(State*, const double*, const double*, const double*, double*);
};

#define NGRC_CXX_API(P)                               \
  Api<P##_state> {                                    \
    &P##_init, &P##_observe, &P##_features, &P##_step \
  }
#define NGRC_C_API(P)                                                 \
  Api<P##_state> {                                                    \
    &c_##P##_init, &c_##P##_observe, &c_##P##_features, &c_##P##_step \
  }

struct Outcome {
  std::uint64_t max_ulps_u = 0;         // over every u component and step, C and C++
  std::uint64_t max_ulps_features = 0;  // over O_X
  double max_abs_u = 0.0;               // max |u - u_library|, for a failure message
  long flag_mismatches = 0;             // steps whose saturation flag differs
  long saturated = 0;                   // steps the library's limits changed u
};

// Runs kSteps random steps through the library and both compilations of the
// header. Measurements and targets are uniform in [-1.5, 1.5] (the Henon
// attractor's scale); halfway, both are reset. Every 7th step is an observe()
// without u, so the warm-up path is checked too.
template <class State>
Outcome compare(const ngrc::Model& model, const Eigen::MatrixXd& gain,
                const ngrc::ActuatorLimits& limits, Api<State> cxx, Api<State> c,
                std::uint64_t seed) {
  const ngrc::FeatureSpec& spec = model.spec();
  const auto d_s = static_cast<std::size_t>(spec.state_dim);
  const auto d_out = static_cast<std::size_t>(spec.output_dim());
  const auto d_u = static_cast<std::size_t>(spec.control_dim);
  const auto n_x = static_cast<std::size_t>(spec.state_feature_dim());
  const ngrc::DesiredTrajectory unused(Eigen::MatrixXd::Zero(1, spec.output_dim()));
  ngrc::OnlineController library(model, gain, unused, limits);
  // The library's features, on its own delay line, for the O_X comparison.
  const ngrc::FeatureBuilder builder(spec);
  ngrc::ObservationHistory history(spec);
  bool primed = false;

  State s_cxx;
  State s_c;
  cxx.init(&s_cxx);
  c.init(&s_c);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.5, 1.5);
  std::vector<double> x(d_s), y_des(d_out), y_next(d_out), u_lib(d_u), u_cxx(d_u), u_c(d_u);
  std::vector<double> lin(static_cast<std::size_t>(spec.linear_dim())), o_lib(n_x), o_cxx(n_x),
      o_c(n_x);
  Outcome out;
  for (int i = 0; i < kSteps; ++i) {
    if (i == kSteps / 2) {
      library.reset();
      cxx.init(&s_cxx);
      c.init(&s_c);
      primed = false;
    }
    for (auto& v : x) v = uniform(rng);
    for (auto& v : y_des) v = uniform(rng);
    for (auto& v : y_next) v = uniform(rng);
    const bool observe_only = i % 7 == 3;
    if (observe_only) {
      library.observe(x);
      cxx.observe(&s_cxx, x.data());
      c.observe(&s_c, x.data());
    } else {
      library.step(x, y_des, y_next, u_lib);
      const int flag_cxx = cxx.step(&s_cxx, x.data(), y_des.data(), y_next.data(), u_cxx.data());
      const int flag_c = c.step(&s_c, x.data(), y_des.data(), y_next.data(), u_c.data());
      const int flag_lib = library.last_saturated() ? 1 : 0;
      out.saturated += flag_lib;
      out.flag_mismatches += (flag_cxx != flag_lib) + (flag_c != flag_lib);
      for (std::size_t k = 0; k < d_u; ++k) {
        out.max_ulps_u =
            std::max({out.max_ulps_u, ulps(u_cxx[k], u_lib[k]), ulps(u_c[k], u_lib[k])});
        out.max_abs_u =
            std::max({out.max_abs_u, std::abs(u_cxx[k] - u_lib[k]), std::abs(u_c[k] - u_lib[k])});
      }
    }
    if (primed) {
      history.push(x);
    } else {
      history.fill(x);
      primed = true;
    }
    history.linear(lin);
    builder.state_features(lin, o_lib);
    cxx.features(&s_cxx, o_cxx.data());
    c.features(&s_c, o_c.data());
    for (std::size_t j = 0; j < n_x; ++j) {
      out.max_ulps_features =
          std::max({out.max_ulps_features, ulps(o_cxx[j], o_lib[j]), ulps(o_c[j], o_lib[j])});
    }
  }
  EXPECT_EQ(s_c.steps, library.steps());
  EXPECT_EQ(s_cxx.saturated_steps, library.saturated_steps());
  EXPECT_EQ(s_c.saturated_steps, library.saturated_steps());
  return out;
}

// The tables of a header hold the library's numbers exactly (round-trip
// literals).
template <std::size_t Rows, std::size_t Cols>
void expect_table(const double (&table)[Rows][Cols], const Eigen::MatrixXd& m) {
  ASSERT_EQ(static_cast<Eigen::Index>(Rows), m.rows());
  ASSERT_EQ(static_cast<Eigen::Index>(Cols), m.cols());
  for (std::size_t r = 0; r < Rows; ++r) {
    for (std::size_t c = 0; c < Cols; ++c) {
      EXPECT_EQ(std::bit_cast<std::uint64_t>(table[r][c]),
                std::bit_cast<std::uint64_t>(
                    m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c))))
          << "entry " << r << "," << c;
    }
  }
}

Eigen::MatrixXd mimo_k() {
  Eigen::MatrixXd k(2, 2);
  k << 0.5, 0.1, -0.2, 0.3;
  return k;
}

TEST(CExportHeader, PaperHenonModelIsBitIdentical) {
  const ngrc::Model model = load("henon");
  const Eigen::MatrixXd gain = Eigen::MatrixXd::Constant(1, 1, 0.9);
  EXPECT_EQ(HENON_STATE_DIM, 2);
  EXPECT_EQ(HENON_FEATURE_DIM, 6);
  EXPECT_EQ(HENON_LIMITED, 0);
  expect_table(henon_w_x, model.state_weights());
  expect_table(henon_w_u_pinv, ngrc::Controller(model, gain).control_pseudo_inverse());
  expect_table(henon_gain, gain);
  const Outcome o = compare(model, gain, {}, NGRC_CXX_API(henon), NGRC_C_API(henon), 1);
  EXPECT_EQ(o.max_ulps_u, 0U) << "max |u_C - u_library| = " << o.max_abs_u;
  EXPECT_EQ(o.max_ulps_features, 0U);
  EXPECT_EQ(o.flag_mismatches, 0);
  EXPECT_EQ(o.saturated, 0);
}

TEST(CExportHeader, HenonWithBindingBoundsAndRateIsBitIdentical) {
  const ngrc::Model model = load("henon");
  const Eigen::MatrixXd gain = Eigen::MatrixXd::Constant(1, 1, 0.9);
  const ngrc::ActuatorLimits limits{{-1.0}, {1.5}, {1.0}};
  EXPECT_EQ(HENON_LIMITED_LIMITED, 1);
  EXPECT_EQ(henon_limited_u_min[0], -1.0);
  EXPECT_EQ(henon_limited_u_max[0], 1.5);
  EXPECT_EQ(henon_limited_u_rate[0], 1.0);
  const Outcome o =
      compare(model, gain, limits, NGRC_CXX_API(henon_limited), NGRC_C_API(henon_limited), 2);
  EXPECT_EQ(o.max_ulps_u, 0U) << "max |u_C - u_library| = " << o.max_abs_u;
  EXPECT_EQ(o.max_ulps_features, 0U);
  EXPECT_EQ(o.flag_mismatches, 0);
  // The limits bind sometimes, not always (u spreads over about [-4, 4]).
  EXPECT_GT(o.saturated, kSteps / 20);
  EXPECT_LT(o.saturated, kSteps * 6 / 7 - kSteps / 20);
}

TEST(CExportHeader, MimoIncrementModelWithTapsCubicsAndTermsIsBitIdentical) {
  const ngrc::Model model = load("mimo");
  const ngrc::FeatureSpec& spec = model.spec();
  ASSERT_EQ(spec.taps, 2);
  ASSERT_EQ(spec.skip, 2);
  ASSERT_EQ(spec.orders, (std::vector<int>{2, 3}));
  ASSERT_TRUE(spec.increment);
  ASSERT_EQ(spec.control_dim, 2);
  ASSERT_EQ(spec.terms.size(), 6U);
  EXPECT_EQ(MIMO_HISTORY_LENGTH, 3);
  EXPECT_EQ(MIMO_FEATURE_DIM, spec.state_feature_dim());
  expect_table(mimo_w_x, model.state_weights());
  expect_table(mimo_w_u_pinv, ngrc::Controller(model, mimo_k()).control_pseudo_inverse());
  expect_table(mimo_gain, mimo_k());
  const Outcome o = compare(model, mimo_k(), {}, NGRC_CXX_API(mimo), NGRC_C_API(mimo), 3);
  EXPECT_EQ(o.max_ulps_u, 0U) << "max |u_C - u_library| = " << o.max_abs_u;
  EXPECT_EQ(o.max_ulps_features, 0U);
  EXPECT_EQ(o.flag_mismatches, 0);
}

TEST(CExportHeader, MimoWithPerControlRateAndOneBoundIsBitIdentical) {
  const ngrc::Model model = load("mimo");
  const ngrc::ActuatorLimits limits{{}, {2.0}, {0.5, 1.0}};
  // No lower bound: -HUGE_VAL in the table.
  EXPECT_EQ(mimo_limited_u_min[0], -kInf);
  EXPECT_EQ(mimo_limited_u_max[1], 2.0);
  EXPECT_EQ(mimo_limited_u_rate[1], 1.0);
  const Outcome o =
      compare(model, mimo_k(), limits, NGRC_CXX_API(mimo_limited), NGRC_C_API(mimo_limited), 4);
  EXPECT_EQ(o.max_ulps_u, 0U) << "max |u_C - u_library| = " << o.max_abs_u;
  EXPECT_EQ(o.max_ulps_features, 0U);
  EXPECT_EQ(o.flag_mismatches, 0);
  EXPECT_GT(o.saturated, kSteps / 20);
  EXPECT_LT(o.saturated, kSteps * 6 / 7 - kSteps / 20);
}

TEST(CExportHeader, EveryMuparserBuiltinAndTheTernaryAreBitIdentical) {
  const ngrc::Model model = load("terms");
  ASSERT_EQ(model.spec().terms.size(), 33U);
  const Eigen::MatrixXd gain = Eigen::MatrixXd::Constant(1, 1, 0.8);
  const Outcome o = compare(model, gain, {}, NGRC_CXX_API(terms), NGRC_C_API(terms), 5);
  EXPECT_EQ(o.max_ulps_u, 0U) << "max |u_C - u_library| = " << o.max_abs_u;
  EXPECT_EQ(o.max_ulps_features, 0U);
  EXPECT_EQ(o.flag_mismatches, 0);
}

// Special values through the terms: signed zeros (abs(-0) is -0 in muparser,
// sign(-0) is 0), values on the ternary's edge, and an infinity.
TEST(CExportHeader, TermsAgreeOnSignedZerosAndEdges) {
  const ngrc::Model model = load("terms");
  const ngrc::FeatureBuilder builder(model.spec());
  ngrc::ObservationHistory history(model.spec());
  const auto n_x = static_cast<std::size_t>(model.spec().state_feature_dim());
  std::vector<double> lin(2), o_lib(n_x), o_cxx(n_x), o_c(n_x);
  const double specials[] = {0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 1e-300, -1e-300, 0.25, 1.4999};
  long compared = 0;
  for (const double a : specials) {
    for (const double b : specials) {
      const double x[2] = {a, b};
      terms_state s_cxx;
      terms_state s_c;
      terms_init(&s_cxx);
      c_terms_init(&s_c);
      terms_observe(&s_cxx, x);
      c_terms_observe(&s_c, x);
      history.fill(x);
      history.linear(lin);
      builder.state_features(lin, o_lib);
      terms_features(&s_cxx, o_cxx.data());
      c_terms_features(&s_c, o_c.data());
      for (std::size_t j = 0; j < n_x; ++j) {
        EXPECT_EQ(ulps(o_cxx[j], o_lib[j]), 0U) << "feature " << j << " at " << a << "," << b;
        EXPECT_EQ(ulps(o_c[j], o_lib[j]), 0U) << "feature " << j << " at " << a << "," << b;
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, 100 * static_cast<long>(n_x));
}

TEST(CExportHeader, SeveralTranslationUnitsIncludeTheHeaders) {
  EXPECT_EQ(c_second_unit_steps(), 3);
}

}  // namespace
