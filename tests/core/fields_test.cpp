// The field-visitor protocol (fields.hpp) on the core's settings structs:
// exactly the documented keys, in order, with limits that agree with
// validate().
#include "ngrc/core/fields.hpp"

#include <gtest/gtest.h>
#include <string>
#include <vector>

#include "ngrc/core/closed_loop.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/plants/henon.hpp"
#include "ngrc/core/ridge.hpp"
#include "ngrc/core/training_data.hpp"

namespace {

// Records the keys and limits; sections by name.
struct KeyRecorder {
  std::vector<std::string> keys;
  std::vector<ngrc::Limits> limits;
  template <class T>
  void operator()(std::string_view key, T&, ngrc::Limits l, std::string_view doc) {
    keys.emplace_back(key);
    limits.push_back(l);
    EXPECT_FALSE(doc.empty()) << key;
  }
  template <class T>
  void section(std::string_view key, T&) {
    keys.push_back(std::string(key) + "/");
  }
};

template <class S>
KeyRecorder record(S s) {
  KeyRecorder r;
  s.visit_fields(r);
  return r;
}

TEST(VisitFields, FeatureSpecKeys) {
  EXPECT_EQ(record(ngrc::FeatureSpec{}).keys,
            (std::vector<std::string>{"observed", "outputs", "taps", "skip", "orders", "constant",
                                      "constant_value", "terms", "increment"}));
}

TEST(VisitFields, AlphaSearchOptionsKeys) {
  EXPECT_EQ(record(ngrc::AlphaSearchOptions{}).keys,
            (std::vector<std::string>{"alpha_max", "log10_alpha_min", "points_per_decade",
                                      "refine_iterations", "include_zero"}));
}

TEST(VisitFields, TrainingDataOptionsKeysAndCaps) {
  const auto r = record(ngrc::TrainingDataOptions{});
  EXPECT_EQ(r.keys, (std::vector<std::string>{"points", "test_points", "sigma_u", "noise",
                                              "max_restarts", "escape", "escape_bound", "on_escape",
                                              "box_lower", "box_upper"}));
  EXPECT_EQ(r.limits[0].max, ngrc::kMaxTrainPoints);
  EXPECT_EQ(r.limits[1].max, ngrc::kMaxTestPoints);
  EXPECT_EQ(r.limits[4].max, ngrc::kMaxRestarts);
}

TEST(VisitFields, ControlMetricsKeysAndDefaults) {
  const ngrc::ControlMetrics m;
  EXPECT_EQ(record(m).keys, (std::vector<std::string>{"rmse_begin", "rmse_end", "settle_threshold",
                                                      "failure_threshold", "failure_band"}));
  // The paper's values (Sec. VI): RMSE over 50..150, 1 %, failure above 1e3, |K| <= 0.9.
  EXPECT_EQ(m.rmse_begin, 50);
  EXPECT_EQ(m.rmse_end, 150);
  EXPECT_EQ(m.settle_threshold, 0.01);
  EXPECT_EQ(m.failure_threshold, 1e3);
  EXPECT_EQ(m.failure_band, 0.9);
}

// A visitor that writes each numeric setting to its upper limit + 1 and
// expects validate() to refuse it: the limits and validate() agree.
struct PushPastMax {
  std::string key;
  template <class T>
  void operator()(std::string_view k, T& member, ngrc::Limits l, std::string_view) {
    if constexpr (std::is_same_v<T, int>) {
      if (k == key && std::isfinite(l.max)) member = static_cast<int>(l.max) + 1;
    }
  }
  template <class T>
  void section(std::string_view, T&) {}
};

TEST(VisitFields, EveryCappedCountIsRefusedByValidate) {
  const ngrc::HenonMap plant({}, false);
  for (const char* key : {"points", "test_points", "max_restarts"}) {
    ngrc::TrainingDataOptions o;
    PushPastMax v{key};
    o.visit_fields(v);
    EXPECT_THROW(o.validate(plant), ngrc::InputError) << key;
  }
  for (const char* key : {"points_per_decade", "refine_iterations"}) {
    ngrc::AlphaSearchOptions o;
    PushPastMax v{key};
    o.visit_fields(v);
    EXPECT_THROW(o.validate(), ngrc::InputError) << key;
  }
  for (const char* key : {"rmse_begin", "rmse_end"}) {
    ngrc::ControlMetrics m;
    PushPastMax v{key};
    m.visit_fields(v);
    EXPECT_THROW(m.validate(), ngrc::InputError) << key;
  }
  for (const char* key : {"taps", "skip"}) {
    ngrc::FeatureSpec s;
    PushPastMax v{key};
    s.visit_fields(v);
    if (std::string(key) == "skip") s.taps = 2;  // skip only matters with delays
    EXPECT_THROW(s.validate(), ngrc::InputError) << key;
  }
}

}  // namespace
