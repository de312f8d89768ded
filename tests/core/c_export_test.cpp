// The C export generator (c_export.hpp, Expression::to_c): the text it writes
// and every input it refuses. That the header computes what the library
// computes, bit for bit, is tests/export/c_export_header_test.cpp.
#include "ngrc/core/c_export.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>

#include "ngrc/core/expression.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"
#include "test_helpers.hpp"

namespace {

using ngrc::ActuatorLimits;
using ngrc::CExportOptions;
using ngrc::export_c_header;
using ngrc::Model;

constexpr double kInf = std::numeric_limits<double>::infinity();

Model henon_model(const std::vector<std::string>& terms = {}) {
  ngrc::TrainOptions options;
  options.features.terms = terms;
  if (!terms.empty()) options.alpha = 1e-6;  // a term may be collinear with a monomial
  options.data.train_points = 40;
  const auto plant = ngrc::make_plant("henon");
  options.features.state_names = plant->state_names();
  ngrc::TrainResult trained = ngrc::train_model(*plant, options);
  EXPECT_TRUE(trained.ok()) << trained.brief_report();
  return *trained.model;
}

Eigen::MatrixXd scalar(double k) {
  return Eigen::MatrixXd::Constant(1, 1, k);
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// ---- Literals ---------------------------------------------------------------

double read_literal(std::string text) {
  if (text.front() == '(') text = text.substr(1, text.size() - 2);
  return std::strtod(text.c_str(), nullptr);
}

TEST(CDoubleLiteral, ReadsBackToTheSameBitsForRandomDoubles) {
  std::mt19937_64 rng(7);
  int checked = 0;
  for (int i = 0; i < 20000; ++i) {
    const double v = std::bit_cast<double>(rng());
    if (!std::isfinite(v)) continue;
    const std::string text = ngrc::c_double_literal(v);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(read_literal(text)), std::bit_cast<std::uint64_t>(v))
        << text;
    // A C double literal: a '.' or an exponent, so it never reads as an int.
    ASSERT_NE(text.find_first_of(".e"), std::string::npos) << text;
    ++checked;
  }
  EXPECT_GT(checked, 19000);
}

TEST(CDoubleLiteral, WritesEdgeValuesExactly) {
  EXPECT_EQ(ngrc::c_double_literal(1.0), "1.0");
  EXPECT_EQ(ngrc::c_double_literal(0.0), "0.0");
  EXPECT_EQ(ngrc::c_double_literal(-0.0), "(-0.0)");
  EXPECT_EQ(ngrc::c_double_literal(-2.5), "(-2.5)");
  EXPECT_EQ(ngrc::c_double_literal(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(ngrc::c_double_literal(1e-5), "1e-05");
  EXPECT_EQ(ngrc::c_double_literal(kInf), "HUGE_VAL");
  EXPECT_EQ(ngrc::c_double_literal(-kInf), "(-HUGE_VAL)");
  for (const double v :
       {std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max(),
        -std::numeric_limits<double>::min(), 1e23, 123456789012345680.0}) {
    const std::string text = ngrc::c_double_literal(v);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(read_literal(text)), std::bit_cast<std::uint64_t>(v))
        << text;
  }
  expect_input_error([] { (void)ngrc::c_double_literal(std::nan("")); }, "NaN");
}

// ---- Expression::to_c ---------------------------------------------------------

std::string c_body(const std::string& text) {
  const ngrc::Expression e(text, {"x", "y"}, {}, "test");
  return e.to_c("v", "term '" + text + "'").body;
}

TEST(ExpressionToC, WritesMuparsersBuiltinsAsMuparserDefinesThem) {
  // abs(v) = v >= 0 ? v : -v keeps abs(-0) = -0, as muparser does.
  EXPECT_NE(c_body("abs(x)").find("t0 = (t0 >= 0.0) ? t0 : -t0;"), std::string::npos);
  EXPECT_NE(c_body("rint(x)").find("floor(t0 + 0.5)"), std::string::npos);
  EXPECT_NE(c_body("sign(y)").find("(t0 < 0.0) ? -1.0 : (t0 > 0.0) ? 1.0 : 0.0"),
            std::string::npos);
  // sum from 0 (0 + -0 is +0), min folded from the left as std::min.
  EXPECT_NE(c_body("sum(x,y)").find("t0 = 0.0 + t0 + t1;"), std::string::npos);
  EXPECT_NE(c_body("min(x,y)").find("if (t1 < t0) t0 = t1;"), std::string::npos);
  EXPECT_NE(c_body("max(x,y)").find("if (t0 < t1) t0 = t1;"), std::string::npos);
  // x^3 is muparser's x*x*x; x^1.5 calls pow through volatile operands.
  EXPECT_NE(c_body("x^3").find("t0 = v[0] * v[0] * v[0];"), std::string::npos);
  const std::string pow_body = c_body("x^1.5");
  EXPECT_NE(pow_body.find("volatile double base = t0;"), std::string::npos) << pow_body;
  EXPECT_NE(pow_body.find("t0 = pow(base, exponent);"), std::string::npos) << pow_body;
  // The body ends with the value.
  const std::string body = c_body("sin(x) + y");
  EXPECT_EQ(body.substr(body.size() - 13), "  return t0;\n");
}

TEST(ExpressionToC, ListsTheMathFunctionsItCalls) {
  const ngrc::Expression e("sin(x) * exp(-y) + atan2(x, y) + log2(1 + x^2)", {"x", "y"}, {},
                           "test");
  const auto code = e.to_c("v", "term");
  EXPECT_EQ(code.math, (std::vector<std::string>{"atan2", "exp", "log", "sin"}));
  const ngrc::Expression plain("abs(x) * y + min(x, 2)", {"x", "y"}, {}, "test");
  EXPECT_TRUE(plain.to_c("v", "term").math.empty());
}

TEST(ExpressionToC, WritesTheTernaryAsIfElse) {
  const std::string body = c_body("x > 0 ? x : (y < 1 ? 2 : y)");
  EXPECT_EQ(count(body, "if (t0 != 0.0) {"), 2U) << body;
  EXPECT_EQ(count(body, "} else {"), 2U) << body;
}

TEST(ExpressionToC, RefusesAConstantThatFoldsToNaN) {
  const ngrc::Expression e("x + sqrt(-1)", {"x", "y"}, {}, "test");
  expect_input_error([&] { (void)e.to_c("v", "term 'x + sqrt(-1)'"); },
                     "term 'x + sqrt(-1)': folds to a NaN constant");
}

TEST(ExpressionToC, WritesAnInfiniteConstantAsHugeVal) {
  const ngrc::Expression e("x + 1/0", {"x", "y"}, {}, "test");
  const auto code = e.to_c("v", "term");
  EXPECT_NE(code.body.find("HUGE_VAL"), std::string::npos) << code.body;
  EXPECT_EQ(code.math, (std::vector<std::string>{"HUGE_VAL"}));
}

// ---- The header ----------------------------------------------------------------

TEST(CExport, HeaderHasTheApiTheTablesAndTheProvenance) {
  const Model model = henon_model();
  CExportOptions options;
  options.prefix = "ctl";
  options.model_source = "models/henon.json";
  options.file_name = "ctl.h";
  const std::string h = export_c_header(model, scalar(0.9), {}, options);
  EXPECT_EQ(h.rfind("/* ctl.h: ", 0), 0U);
  EXPECT_NE(h.find("#ifndef CTL_CONTROLLER_H"), std::string::npos);
  EXPECT_NE(h.find("#define CTL_STATE_DIM 2"), std::string::npos);
  EXPECT_NE(h.find("#define CTL_FEATURE_DIM 6"), std::string::npos);
  EXPECT_NE(h.find("typedef struct ctl_state {"), std::string::npos);
  EXPECT_NE(h.find("static inline void ctl_init(ctl_state* s)"), std::string::npos);
  EXPECT_NE(h.find("static inline int ctl_step(ctl_state* s, const double* measurement, const "
                   "double* y_des,"),
            std::string::npos);
  EXPECT_NE(h.find("static const double ctl_w_x[CTL_OUTPUT_DIM][CTL_FEATURE_DIM]"),
            std::string::npos);
  EXPECT_NE(h.find("static const double ctl_w_u_pinv[CTL_CONTROL_DIM][CTL_OUTPUT_DIM]"),
            std::string::npos);
  EXPECT_NE(h.find("models/henon.json"), std::string::npos);
  EXPECT_NE(h.find(std::string(ngrc::git_hash())), std::string::npos);
  EXPECT_NE(h.find(std::string(ngrc::version())), std::string::npos);
  EXPECT_NE(h.find("u, c, x, y, x^2, x*y, y^2"), std::string::npos);
  EXPECT_NE(h.find("-ffp-contract=off"), std::string::npos);
  // No user term, no infinite limit: no <math.h>, no libm at all.
  EXPECT_EQ(h.find("#include"), std::string::npos);
  EXPECT_EQ(h.find("malloc("), std::string::npos);  // "no malloc" is only said
  // The SISO path of Controller::compute, no limits.
  EXPECT_NE(h.find("ctl_w_u_pinv[0][0] * (y_des_next[0] - f_hat[0] + ke)"), std::string::npos);
  EXPECT_EQ(h.find("ctl_u_min"), std::string::npos);
  EXPECT_EQ(h.back(), '\n');
}

TEST(CExport, WeightsAreWrittenAsRoundTripLiterals) {
  const Model model = henon_model();
  const std::string h = export_c_header(model, scalar(0.9));
  for (Eigen::Index c = 0; c < model.state_weights().cols(); ++c) {
    EXPECT_NE(h.find(ngrc::c_double_literal(model.state_weights()(0, c))), std::string::npos) << c;
  }
}

TEST(CExport, IncludesMathHOnlyForTheFunctionsTheTermsNeed) {
  const Model model = henon_model({"sin(x)", "abs(y)"});
  const std::string h = export_c_header(model, scalar(0.9));
  EXPECT_NE(h.find("#include <math.h>"), std::string::npos);
  EXPECT_NE(h.find("<math.h> functions used: sin."), std::string::npos);
  EXPECT_NE(h.find("static inline double ngrc_term_1(const double* v)"), std::string::npos);
}

TEST(CExport, InfiniteLimitsUseHugeValFromMathH) {
  const Model model = henon_model();
  const std::string h = export_c_header(model, scalar(0.9), ActuatorLimits{{}, {}, {0.5}});
  EXPECT_NE(h.find("#include <math.h>"), std::string::npos);
  EXPECT_NE(h.find("(-HUGE_VAL)"), std::string::npos);
  EXPECT_NE(h.find("#define NGRC_LIMITED 1"), std::string::npos);
  EXPECT_NE(h.find("<math.h>: not needed."), std::string::npos);  // no function from it
}

TEST(CExport, CommentTextCannotEndTheComment) {
  const Model model = henon_model();
  CExportOptions options;
  options.model_source = "evil*/name?\?/.json";
  const std::string h = export_c_header(model, scalar(0.9), {}, options);
  EXPECT_NE(h.find("evil* /name? ?/.json"), std::string::npos) << h.substr(0, 300);
  // The only "*/" are the ends of the comments the generator writes itself.
  EXPECT_EQ(h.find("?\?"), std::string::npos);
  const auto first_end = h.find("*/");
  EXPECT_GT(first_end, h.find("-ffast-math"));
}

// ---- Refusals ------------------------------------------------------------------

TEST(CExport, RefusesABadPrefix) {
  const Model model = henon_model();
  for (const std::string& prefix :
       std::vector<std::string>{"", "1ctl", "_ctl", "my-ctl", "my ctl", std::string(33, 'a')}) {
    CExportOptions options;
    options.prefix = prefix;
    expect_input_error([&] { (void)export_c_header(model, scalar(0.9), {}, options); },
                       "--prefix '");
  }
  CExportOptions longest;
  longest.prefix = std::string(32, 'a');
  EXPECT_NO_THROW((void)export_c_header(model, scalar(0.9), {}, longest));
}

TEST(CExport, RefusesAModelWithoutControls) {
  ngrc::FeatureSpec spec;
  spec.control_dim = 0;
  spec.state_names = {"x", "y"};
  const Model autonomous(spec, Eigen::MatrixXd::Ones(1, spec.total_dim()), spec.feature_names(),
                         {});
  expect_input_error([&] { (void)export_c_header(autonomous, scalar(0.9)); }, "no control inputs");
}

TEST(CExport, RefusesABadGain) {
  const Model model = henon_model();
  expect_input_error([&] { (void)export_c_header(model, Eigen::MatrixXd::Identity(2, 2)); },
                     "gain K must be 1 x 1");
  expect_input_error([&] { (void)export_c_header(model, scalar(kInf)); }, "gain K must be finite");
}

TEST(CExport, RefusesLimitsThatDoNotFit) {
  const Model model = henon_model();
  expect_input_error(
      [&] {
        (void)export_c_header(model, scalar(0.9), ActuatorLimits{{-1.0, -2.0}, {}, {}});
      },
      "u_min");
  expect_input_error(
      [&] {
        (void)export_c_header(model, scalar(0.9), ActuatorLimits{{1.0}, {-1.0}, {}});
      },
      "below");
  expect_input_error(
      [&] {
        (void)export_c_header(model, scalar(0.9), ActuatorLimits{{}, {}, {0.0}});
      },
      "u_rate");
}

TEST(CExport, RefusesATermItCannotWriteNamingTheTermAndTheConstruct) {
  // Its values are NaN, so no training would keep it: the weights are made up.
  ngrc::FeatureSpec spec;
  spec.state_names = {"x", "y"};
  spec.terms = {"sin(x)", "y * (1 + sqrt(-1))"};
  const Model model(spec, Eigen::MatrixXd::Ones(1, spec.total_dim()), spec.feature_names(), {});
  expect_input_error([&] { (void)export_c_header(model, scalar(0.9)); },
                     "term 'y * (1 + sqrt(-1))': folds to a NaN constant");
}

}  // namespace
