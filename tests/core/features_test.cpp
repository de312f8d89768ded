// NG-RC features (Sec. III, Eq. 11-13): O_total = u (+) c (+) O_lin (+) O_nonlin.
#include "ngrc/core/features.hpp"

#include <gtest/gtest.h>
#include <array>
#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ngrc/core/error.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::FeatureSpec;
using ngrc::InputError;
using Names = std::vector<std::string>;

const Names kXY{"x", "y"};

// The number of non-decreasing index tuples of length p over n symbols,
// counted by brute force (independently of the library's binomial).
long count_monomials(int n, int p) {
  if (p == 0) return 1;
  std::vector<int> idx(static_cast<std::size_t>(p), 0);
  long count = 0;
  const std::function<void(int, int)> rec = [&](int pos, int from) {
    if (pos == p) {
      ++count;
      return;
    }
    for (int v = from; v < n; ++v) rec(pos + 1, v);
  };
  rec(0, 0);
  return count;
}

void expect_invalid(const FeatureSpec& spec, const std::string& fragment) {
  try {
    spec.validate();
    ADD_FAILURE() << "expected InputError mentioning '" << fragment << "'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

// ---- validate(): every field ------------------------------------------------

TEST(FeatureSpecValidate, DefaultIsThePapersSpecAndValid) {
  const FeatureSpec spec;
  EXPECT_NO_THROW(spec.validate());
  EXPECT_EQ(spec.state_dim, 2);
  EXPECT_EQ(spec.control_dim, 1);
  EXPECT_EQ(spec.observed, (std::vector<int>{0, 1}));
  EXPECT_EQ(spec.outputs, (std::vector<int>{0}));
  EXPECT_EQ(spec.taps, 1);
  EXPECT_EQ(spec.orders, (std::vector<int>{2}));
  EXPECT_TRUE(spec.constant);
  EXPECT_EQ(spec.constant_value, 1.0);
}

TEST(FeatureSpecValidate, NamesEachOffendingField) {
  FeatureSpec s;
  s.state_dim = 0;
  expect_invalid(s, "state_dim must be >= 1, got 0");
  s = {};
  s.control_dim = -1;
  expect_invalid(s, "control_dim must be >= 0, got -1");
  s = {};
  s.observed = {};
  expect_invalid(s, "observed must not be empty");
  s = {};
  s.observed = {0, 2};
  expect_invalid(s, "observed [0,2] has component 2 outside the state dimension 2");
  s = {};
  s.observed = {-1};
  expect_invalid(s, "observed [-1] has component -1");
  s = {};
  s.observed = {1, 1};
  expect_invalid(s, "observed [1,1] repeats component 1");
  s = {};
  s.outputs = {};
  expect_invalid(s, "outputs must not be empty");
  s = {};
  s.outputs = {5};
  expect_invalid(s, "outputs [5] has component 5");
  s = {};
  s.outputs = {0, 0};
  expect_invalid(s, "outputs [0,0] repeats component 0");
  s = {};
  s.taps = 0;
  expect_invalid(s, "taps (k) must be >= 1, got 0");
  s = {};
  s.skip = 0;
  expect_invalid(s, "skip (s) must be >= 1, got 0");
  s = {};
  s.orders = {1};
  expect_invalid(s, "orders [1] must each be in 2..8");
  s = {};
  s.orders = {9};
  expect_invalid(s, "orders [9] must each be in 2..8");
  s = {};
  s.orders = {2, 2};
  expect_invalid(s, "orders [2,2] repeats 2");
  s = {};
  s.constant_value = std::nan("");
  expect_invalid(s, "constant_value must be finite");
  s = {};
  s.constant_value = INFINITY;
  expect_invalid(s, "constant_value must be finite");
}

TEST(FeatureSpecValidate, RejectsHugeFeatureVectorsWithoutOverflow) {
  FeatureSpec s;
  s.state_dim = 40;
  s.observed.clear();
  for (int k = 0; k < 40; ++k) s.observed.push_back(k);
  s.orders = {2, 3, 4};  // C(43, 4) = 123410 quartic monomials alone
  expect_invalid(s, "more than 100000");
  // Sizes whose monomial count overflows 64-bit integers are refused too
  // (and must not overflow on the way: this also runs under UBSan).
  s = {};
  s.taps = 1000000;
  s.orders = {8};
  expect_invalid(s, "more than 100000");
  // A delay line longer than the library supports.
  s = {};
  s.taps = 1000;
  s.skip = 100000000;
  s.orders = {};
  expect_invalid(s, "skip");
}

TEST(FeatureSpecValidate, EmptyOrdersAndNoConstantAreAllowed) {
  FeatureSpec s;
  s.orders = {};
  s.constant = false;
  EXPECT_NO_THROW(s.validate());
  EXPECT_EQ(s.state_feature_dim(), 2);
  EXPECT_EQ(s.total_dim(), 3);
}

// ---- dimensions ---------------------------------------------------------------

TEST(FeatureSpecDims, PaperSpecHasSevenFeatures) {
  // Sec. III: d_nonlin = d_lin (d_lin + 1)/2 = 3, d_tot = 1 + d + d_lin + d_nonlin = 7.
  const FeatureSpec s;
  EXPECT_EQ(s.linear_dim(), 2);
  EXPECT_EQ(s.nonlinear_dim(), 3);
  EXPECT_EQ(s.state_feature_dim(), 6);
  EXPECT_EQ(s.total_dim(), 7);
  EXPECT_EQ(s.output_dim(), 1);
  EXPECT_EQ(s.history_length(), 1);
}

TEST(FeatureSpecDims, NonlinearDimIsTheMultisetCoefficient) {
  for (int state_dim = 1; state_dim <= 4; ++state_dim) {
    for (int taps = 1; taps <= 3; ++taps) {
      for (const std::vector<int>& orders :
           std::vector<std::vector<int>>{{2}, {3}, {2, 3}, {2, 3, 4}, {5}}) {
        FeatureSpec s;
        s.state_dim = state_dim;
        s.observed.clear();
        for (int k = 0; k < state_dim; ++k) s.observed.push_back(k);
        s.outputs = {0};
        s.taps = taps;
        s.skip = 2;
        s.orders = orders;
        ASSERT_NO_THROW(s.validate());
        const int n = state_dim * taps;
        EXPECT_EQ(s.linear_dim(), n);
        long expected = 0;
        for (int p : orders) {
          // C(n + p - 1, p), and the brute-force count agrees with it.
          double binom = 1.0;
          for (int i = 1; i <= p; ++i) binom = binom * (n - 1 + i) / i;
          EXPECT_EQ(count_monomials(n, p), std::lround(binom));
          expected += count_monomials(n, p);
        }
        EXPECT_EQ(s.nonlinear_dim(), expected);
        EXPECT_EQ(s.total_dim(), 1 + 1 + n + expected);
        EXPECT_EQ(s.history_length(), (taps - 1) * 2 + 1);
        EXPECT_EQ(static_cast<int>(s.feature_names({"a", "b", "c", "d"}).size()), s.total_dim());
      }
    }
  }
}

// ---- names ----------------------------------------------------------------------

TEST(FeatureNames, PaperSpec) {
  EXPECT_EQ(FeatureSpec{}.feature_names(kXY), (Names{"u", "c", "x", "y", "x^2", "x*y", "y^2"}));
}

TEST(FeatureNames, SecondAndThirdOrder) {
  FeatureSpec s;
  s.orders = {2, 3};
  EXPECT_EQ(s.feature_names(kXY),
            (Names{"u", "c", "x", "y", "x^2", "x*y", "y^2", "x^3", "x^2*y", "x*y^2", "y^3"}));
}

TEST(FeatureNames, PartialObservationWithDelayTaps) {
  FeatureSpec s;
  s.observed = {0};
  s.taps = 2;
  EXPECT_EQ(s.feature_names(kXY), (Names{"u", "c", "x", "x[-1]", "x^2", "x*x[-1]", "x[-1]^2"}));
}

TEST(FeatureNames, DelaysAreMultiplesOfTheSkip) {
  FeatureSpec s;
  s.taps = 3;
  s.skip = 2;
  s.orders = {};
  EXPECT_EQ(s.feature_names(kXY), (Names{"u", "c", "x", "y", "x[-2]", "y[-2]", "x[-4]", "y[-4]"}));
}

TEST(FeatureNames, SeveralControlsNoConstantAndObservedOrder) {
  FeatureSpec s;
  s.control_dim = 2;
  s.constant = false;
  s.observed = {1, 0};  // the observed order is the linear-feature order
  EXPECT_EQ(s.feature_names(kXY), (Names{"u1", "u2", "y", "x", "y^2", "y*x", "x^2"}));
}

TEST(FeatureNames, UnnamedComponentsFallBackToXIndex) {
  FeatureSpec s;
  s.state_dim = 3;
  s.observed = {0, 2};
  s.orders = {};
  EXPECT_EQ(s.feature_names(kXY), (Names{"u", "c", "x", "X2"}));
}

// ---- FeatureBuilder ------------------------------------------------------------

TEST(FeatureBuilder, EvaluatesConstantLinearAndMonomials) {
  FeatureSpec s;
  s.orders = {2, 3};
  s.constant_value = 0.5;
  const ngrc::FeatureBuilder b(s);
  const std::array<double, 2> lin{2.0, -3.0};
  std::vector<double> out(static_cast<std::size_t>(s.state_feature_dim()));
  b.state_features(lin, out);
  // c, x, y, x^2, xy, y^2, x^3, x^2 y, x y^2, y^3
  EXPECT_EQ(out, (std::vector<double>{0.5, 2, -3, 4, -6, 9, 8, -12, 18, -27}));
}

TEST(FeatureBuilder, NoConstantAndEmptyOrders) {
  FeatureSpec s;
  s.constant = false;
  s.orders = {};
  const ngrc::FeatureBuilder b(s);
  const std::array<double, 2> lin{1.5, 2.5};
  std::vector<double> out(2);
  b.state_features(lin, out);
  EXPECT_EQ(out, (std::vector<double>{1.5, 2.5}));
}

TEST(FeatureBuilder, RejectsAnInvalidSpec) {
  FeatureSpec s;
  s.taps = 0;
  EXPECT_THROW(ngrc::FeatureBuilder{s}, InputError);
}

// ---- ObservationHistory --------------------------------------------------------

TEST(ObservationHistory, HoldFillsEveryTapWithTheState) {
  FeatureSpec s;
  s.taps = 3;
  s.skip = 2;
  ngrc::ObservationHistory h(s);
  const std::array<double, 2> x{0.25, -0.5};
  h.fill(x);
  std::vector<double> lin(6);
  h.linear(lin);
  EXPECT_EQ(lin, (std::vector<double>{0.25, -0.5, 0.25, -0.5, 0.25, -0.5}));
}

TEST(ObservationHistory, TapsAreTheObservationsSAndTwoSStepsBack) {
  FeatureSpec s;
  s.state_dim = 3;
  s.observed = {2, 0};
  s.taps = 3;
  s.skip = 2;
  ngrc::ObservationHistory h(s);
  // State j is (j, 100 + j, 1000 + j): observed (component 2, component 0).
  auto state = [](int j) { return std::array<double, 3>{double(j), 100.0 + j, 1000.0 + j}; };
  h.fill(state(0));
  std::vector<double> lin(6);
  for (int j = 1; j <= 12; ++j) {
    h.push(state(j));
    h.linear(lin);
    auto obs = [&](int i) { return i >= 0 ? i : 0; };  // before 0: the held state 0
    const std::vector<double> expected{1000.0 + obs(j),    double(obs(j)),      1000.0 + obs(j - 2),
                                       double(obs(j - 2)), 1000.0 + obs(j - 4), double(obs(j - 4))};
    EXPECT_EQ(lin, expected) << "after pushing state " << j;
  }
}

// ---- JSON -----------------------------------------------------------------------

TEST(FeatureSpecJson, RoundTrips) {
  FeatureSpec s;
  s.state_dim = 3;
  s.control_dim = 2;
  s.observed = {2, 0};
  s.outputs = {1, 0};
  s.taps = 2;
  s.skip = 3;
  s.orders = {2, 4};
  s.constant = false;
  s.constant_value = 0.1;
  nlohmann::json j;
  ngrc::to_json(j, s);
  EXPECT_EQ(ngrc::feature_spec_from_json(j, "model.json"), s);
}

void expect_json_error(const nlohmann::json& j, const std::string& fragment) {
  try {
    (void)ngrc::feature_spec_from_json(j, "m.json");
    ADD_FAILURE() << "expected InputError for " << j.dump();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("m.json: ", 0), 0U) << what;
    EXPECT_NE(what.find(fragment), std::string::npos) << what;
  }
}

TEST(FeatureSpecJson, ErrorsNameTheFileAndKey) {
  nlohmann::json good;
  ngrc::to_json(good, FeatureSpec{});
  expect_json_error(nlohmann::json::array(), "'features' must be an object");
  auto j = good;
  j["extra"] = 1;
  expect_json_error(j, "unknown key 'features.extra'");
  j = good;
  j.erase("taps");
  expect_json_error(j, "missing key 'features.taps'");
  j = good;
  j["observed"] = "x";
  expect_json_error(j, "key 'features.observed' must be an array of integers, got \"x\"");
  j = good;
  j["constant"] = 1;
  expect_json_error(j, "key 'features.constant' must be true or false, got 1");
  j = good;
  j["outputs"] = {3};
  expect_json_error(j, "outputs [3] has component 3");
}

TEST(FeatureSpecJson, IntegerFieldsRejectFractionsAndBooleans) {
  // A model file with "taps": 2.5 is malformed; it must not be read as 2.
  nlohmann::json good;
  ngrc::to_json(good, FeatureSpec{});
  auto j = good;
  j["taps"] = 2.5;
  expect_json_error(j, "key 'features.taps' must be an integer, got 2.5");
  j = good;
  j["state_dim"] = true;
  expect_json_error(j, "key 'features.state_dim' must be an integer, got true");
  j = good;
  j["observed"] = {0, 1.5};
  expect_json_error(j, "key 'features.observed[1]' must be an integer, got 1.5");
  j = good;
  j["orders"] = {2.0};
  expect_json_error(j, "key 'features.orders[0]' must be an integer, got 2.0");
}

// ---- user terms (issue 7) ---------------------------------------------------------

// The Lozi-style spec: x, y observed, no monomials, user terms.
FeatureSpec with_terms(std::vector<std::string> terms, int taps = 1, int skip = 1) {
  FeatureSpec s;
  s.state_names = kXY;
  s.orders = {};
  s.taps = taps;
  s.skip = skip;
  s.terms = std::move(terms);
  return s;
}

TEST(FeatureTerms, NamesAreTermMajorThenTapsAfterTheMonomials) {
  FeatureSpec s = with_terms({"abs(x)", "sin(y)"}, 2, 3);
  s.orders = {2};
  s.observed = {0};
  EXPECT_EQ(s.term_dim(), 4);
  EXPECT_EQ(s.total_dim(), 1 + 1 + 2 + 3 + 4);
  EXPECT_EQ(s.feature_names(), (Names{"u", "c", "x", "x[-3]", "x^2", "x*x[-3]", "x[-3]^2", "abs(x)",
                                      "abs(x)[-3]", "sin(y)", "sin(y)[-3]"}));
}

TEST(FeatureTerms, NoConstantNoMonomialsOnlyTerms) {
  FeatureSpec s = with_terms({"abs(x)"});
  s.constant = false;
  EXPECT_EQ(s.feature_names(), (Names{"u", "x", "y", "abs(x)"}));
  EXPECT_EQ(s.state_feature_dim(), 3);
}

TEST(FeatureTerms, EvaluatedAtEveryTapAgainstHandComputedValues) {
  FeatureSpec s = with_terms({"abs(y)", "x*y - 1", "x^2"}, 2, 1);
  s.orders = {2};
  const ngrc::FeatureBuilder b(s);
  // Tap 0 is (x, y) = (2, -3), tap 1 is (0.5, 4).
  const std::array<double, 4> lin{2.0, -3.0, 0.5, 4.0};
  std::vector<double> out(static_cast<std::size_t>(s.state_feature_dim()));
  ASSERT_EQ(out.size(), 1U + 4U + 10U + 6U);
  b.state_features(lin, out);
  const std::vector<double> terms(out.end() - 6, out.end());
  EXPECT_EQ(terms, (std::vector<double>{3.0, 4.0, -7.0, 1.0, 4.0, 0.25}));
  // The monomials before them are untouched by the terms.
  EXPECT_EQ(out[5], 4.0);    // x^2
  EXPECT_EQ(out[14], 16.0);  // y[-1]^2, the last monomial
}

TEST(FeatureTerms, FollowTheDelayLineAlongATrajectory) {
  // observed (y, x): the variables of the terms are named, not positional.
  FeatureSpec s = with_terms({"sin(x) + y"}, 3, 2);
  s.observed = {1, 0};
  const ngrc::FeatureBuilder b(s);
  ngrc::ObservationHistory h(s);
  auto state = [](int j) { return std::array<double, 2>{0.1 * j, 1.0 - 0.2 * j}; };
  h.fill(state(0));
  std::vector<double> lin(6);
  std::vector<double> out(static_cast<std::size_t>(s.state_feature_dim()));
  for (int j = 1; j <= 7; ++j) {
    h.push(state(j));
    h.linear(lin);
    b.state_features(lin, out);
    for (int tap = 0; tap < 3; ++tap) {
      const auto x = state(std::max(0, j - 2 * tap));
      EXPECT_DOUBLE_EQ(out[7 + static_cast<std::size_t>(tap)], std::sin(x[0]) + x[1])
          << "step " << j << " tap " << tap;
    }
  }
  // A copy of the builder evaluates the same terms.
  const ngrc::FeatureBuilder copy = b;
  std::vector<double> again(out.size());
  copy.state_features(lin, again);
  EXPECT_EQ(again, out);
}

TEST(FeatureTerms, ABadTermNamesTheTermAndThePosition) {
  expect_invalid(with_terms({"abs(z)"}),
                 "features: term 'abs(z)': unknown name 'z' at position 5 (observed: x, y)");
  FeatureSpec only_x = with_terms({"abs(y)"});
  only_x.observed = {0};
  expect_invalid(only_x, "features: term 'abs(y)': unknown name 'y' at position 5 (observed: x)");
  expect_invalid(with_terms({"abs(x"}), "features: term 'abs(x': syntax error");
  expect_invalid(with_terms({"  "}), "features: term '  ': is empty");
  expect_invalid(with_terms({"abs(x)", "abs(x)"}), "term 'abs(x)': is given twice");
  expect_invalid(with_terms({"2*_pi"}), "term '2*_pi': names no observed component");
  FeatureSpec unnamed = with_terms({"abs(x)"});
  unnamed.state_names.clear();
  expect_invalid(unnamed, "user terms need the names of the state components");
  // The CLI reports the flag instead.
  try {
    (void)ngrc::compile_terms(with_terms({"abs(z)"}), "--feature");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "--feature 'abs(z)': unknown name 'z' at position 5 (observed: x, y)");
  }
  EXPECT_THROW(ngrc::FeatureBuilder{with_terms({"abs(z)"})}, InputError);
}

TEST(FeatureTerms, CountTowardsTheFeatureCap) {
  // 40002 features without the terms, 120002 with them.
  FeatureSpec s = with_terms({}, 40000);
  s.observed = {0};
  EXPECT_NO_THROW(s.validate());
  s.terms = {"abs(x)", "x^3"};
  expect_invalid(s, "more than 100000");
}

TEST(FeatureSpecValidate, StateNamesMustFitTheState) {
  FeatureSpec s;
  s.state_names = {"x"};
  expect_invalid(s, "state_names [x] has 1 names for state dimension 2");
  s.state_names = {"x", "x"};
  expect_invalid(s, "state_names [x, x] repeats 'x'");
  s.state_names = {"x", ""};
  expect_invalid(s, "has an empty name");
  s.state_names = kXY;
  EXPECT_NO_THROW(s.validate());
  EXPECT_EQ(s.feature_names(), FeatureSpec{}.feature_names(kXY));
}

// With two faults in one list the message names the one met first reading
// the list in order (at the same entry, the range before the repeat), in
// short lists (scanned pairwise) and long ones (more than 32 entries, a set).
TEST(FeatureSpecValidate, NamesTheFirstOffendingEntryOfAList) {
  FeatureSpec s;
  s.observed = {1, 1, 5};
  expect_invalid(s, "observed [1,1,5] repeats component 1");
  s.observed = {5, 1, 1};
  expect_invalid(s, "observed [5,1,1] has component 5 outside the state dimension 2");
  s.observed = {1, 5, 5};
  expect_invalid(s, "has component 5 outside");
  s = {};
  s.orders = {2, 2, 9};
  expect_invalid(s, "orders [2,2,9] repeats 2");
  s.orders = {9, 2, 2};
  expect_invalid(s, "orders [9,2,2] must each be in 2..8");
  s = {};
  s.state_dim = 3;
  s.observed = {0, 1, 2};
  s.outputs = {0};
  s.state_names = {"x", "x", ""};
  expect_invalid(s, "state_names [x, x, ] repeats 'x'");
  s.state_names = {"", "y", "y"};
  expect_invalid(s, "has an empty name");
  s.state_names = {"x", "", ""};
  expect_invalid(s, "has an empty name");

  FeatureSpec wide;
  wide.state_dim = 40;
  wide.outputs = {0};
  wide.orders = {};
  wide.observed.resize(40);
  for (int i = 0; i < 40; ++i) wide.observed[static_cast<std::size_t>(i)] = i;
  EXPECT_NO_THROW(wide.validate());
  wide.observed.push_back(7);
  expect_invalid(wide, "repeats component 7");
  wide.observed.push_back(40);
  expect_invalid(wide, "repeats component 7");
  wide.observed[40] = 40;
  wide.observed[41] = 7;
  expect_invalid(wide, "has component 40 outside the state dimension 40");
}

TEST(FeatureSpecValidate, AnAutonomousSpecHasNoControl) {
  FeatureSpec s;
  s.control_dim = 0;
  EXPECT_NO_THROW(s.validate());
  EXPECT_EQ(s.total_dim(), s.state_feature_dim());
  EXPECT_EQ(s.feature_names(kXY), (Names{"c", "x", "y", "x^2", "x*y", "y^2"}));
  s.control_dim = -1;
  expect_invalid(s, "control_dim must be >= 0, got -1");
}

TEST(FeatureSpecJson, RoundTripsTermsStateNamesAndTheIncrementForm) {
  FeatureSpec s = with_terms({"abs(x)", "sin(y)*x"}, 2, 1);
  s.increment = true;
  s.control_dim = 0;
  nlohmann::json j;
  ngrc::to_json(j, s);
  EXPECT_EQ(j["terms"], (Names{"abs(x)", "sin(y)*x"}));
  EXPECT_EQ(j["state_names"], kXY);
  EXPECT_EQ(j["increment"], true);
  EXPECT_EQ(ngrc::feature_spec_from_json(j, "model.json"), s);
  j["terms"] = {"abs(q)"};
  expect_json_error(j, "features: term 'abs(q)': unknown name 'q'");
  j["terms"] = "abs(x)";
  expect_json_error(j, "key 'features.terms' must be an array of strings");
  j["terms"] = {1};
  expect_json_error(j, "key 'features.terms[0]' must be a string, got 1");
}

TEST(FeatureSpecJson, AVersionOneSpecWithoutTheNewKeysReads) {
  const nlohmann::json j = nlohmann::json::parse(
      R"({"constant": true, "constant_value": 1.0, "control_dim": 1, "observed": [0, 1],
          "orders": [2], "outputs": [0], "skip": 1, "state_dim": 2, "taps": 1})");
  const FeatureSpec s = ngrc::feature_spec_from_json(j, "old.json");
  EXPECT_EQ(s, FeatureSpec{});
  EXPECT_TRUE(s.terms.empty());
  EXPECT_TRUE(s.state_names.empty());
  EXPECT_FALSE(s.increment);
}

}  // namespace
