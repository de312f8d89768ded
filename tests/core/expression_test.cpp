// Expression: errors first, then the evaluator against muparser's own
// Parser::Eval, bit for bit, on many random expressions and values; then the
// promises that make it usable inside a plant (no allocation, shareable
// between threads).
#include "ngrc/core/expression.hpp"

#include <gtest/gtest.h>
#include <muParser.h>

#include <atomic>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "test_helpers.hpp"

#include "heap_counter.hpp"

namespace ngrc {
namespace {

const std::vector<std::string> kXY{"x", "y"};

Expression compile(const std::string& text, const ParameterMap& constants = {}) {
  return Expression(text, kXY, constants, "--feature '" + text + "'");
}

// ---- Errors --------------------------------------------------------------

TEST(Expression, UnknownNameGivesNamePositionAndTheKnownNames) {
  expect_input_error([] { (void)compile("abs(q)"); },
                     "--feature 'abs(q)': unknown name 'q' at position 5 (variables: x, y)");
  expect_input_error(
      [] {
        (void)compile("a*x + c", {{"a", 1.0}});
      },
      "unknown name 'c' at position 7 (variables: x, y; parameters: a)");
}

TEST(Expression, SyntaxErrorGivesMuparsersMessageAndAOneBasedPosition) {
  expect_input_error([] { (void)compile("x + * y"); }, "--feature 'x + * y': syntax error");
  expect_input_error([] { (void)compile("x + * y"); }, "position 5");
  expect_input_error([] { (void)compile("(x + y"); }, "syntax error");
  expect_input_error([] { (void)compile("sin(x"); }, "syntax error");
  expect_input_error([] { (void)compile("x ? y"); }, "syntax error");
}

TEST(Expression, PositionOffsetShiftsPositions) {
  expect_input_error([] { (void)Expression("1 + q", kXY, {}, "map equation 1", 4); },
                     "unknown name 'q' at position 9");
}

TEST(Expression, RefusesWhatWouldMisEvaluate) {
  expect_input_error([] { (void)compile(""); }, "empty expression");
  expect_input_error([] { (void)compile("   "); }, "empty expression");
  // '=' would assign to a slot inside a const evaluation.
  expect_input_error([] { (void)compile("x = 2"); }, "'=' assigns");
  // Several comma-separated results.
  expect_input_error([] { (void)compile("x, y"); }, "give exactly one");
  expect_input_error([] { (void)compile("\"text\""); }, "");
}

TEST(Expression, RefusesBadNames) {
  expect_input_error([] { (void)Expression("x", {"x", "x"}, {}, "t"); }, "named twice");
  expect_input_error(
      [] {
        (void)Expression("x", {"x"}, {{"x", 1.0}}, "t");
      },
      "both a variable and a parameter");
  expect_input_error([] { (void)Expression("1", {"2x"}, {}, "t"); }, "not a valid variable name");
  expect_input_error([] { (void)Expression("1", {"sin"}, {}, "t"); }, "builtin function");
  expect_input_error([] { (void)Expression("1", {"x"}, {{"_pi", 3.0}}, "t"); }, "builtin");
}

TEST(Expression, RefusesAStackDeeperThanTheCap) {
  // sin(x)*(x+(sin(x)*(x+...))) keeps two values per nesting level on the
  // stack (muparser folds x+(x+(...)) into one scaled variable, so that does not).
  auto nested = [](int levels) {
    std::string s = "x";
    for (int k = 0; k < levels; ++k) s = "sin(x)*(x+" + s + ")";
    return s;
  };
  expect_input_error([&] { (void)compile(nested(Expression::kMaxStackDepth / 2 + 1)); },
                     "evaluation stack of");
  const double slots[] = {0.5, 0.0};
  double expected = 0.5;
  for (int k = 0; k < 20; ++k) expected = std::sin(0.5) * (0.5 + expected);
  EXPECT_NEAR(compile(nested(20))(slots), expected, 1e-15);
}

// ---- Values -----------------------------------------------------------------

TEST(Expression, EvaluatesAndReportsUses) {
  const Expression e("1 - a*x^2 + y", kXY, {{"a", 1.4}, {"b", 0.3}}, "t");
  const double slots[] = {0.5, 0.25};
  EXPECT_EQ(e(slots), 1.0 - 1.4 * (0.5 * 0.5) + 0.25);
  EXPECT_TRUE(e.uses(0));
  EXPECT_TRUE(e.uses(1));
  EXPECT_FALSE(e.uses(2));
  EXPECT_EQ(e.constants_used(), std::vector<std::string>{"a"});
  EXPECT_EQ(e.text(), "1 - a*x^2 + y");
  const Expression only_x("abs(x)", kXY, {}, "t");
  EXPECT_TRUE(only_x.uses(0));
  EXPECT_FALSE(only_x.uses(1));
}

TEST(Expression, TernaryAndLogic) {
  const Expression e("x > 0 ? (y > 1 ? 10 : 20) : -x", kXY, {}, "t");
  const double a[] = {1.0, 2.0}, b[] = {1.0, 0.0}, c[] = {-3.0, 0.0};
  EXPECT_EQ(e(a), 10.0);
  EXPECT_EQ(e(b), 20.0);
  EXPECT_EQ(e(c), 3.0);
  const Expression logic("(x > 0 && y > 0) || x == -1", kXY, {}, "t");
  const double d[] = {-1.0, -5.0};
  EXPECT_EQ(logic(a), 1.0);
  EXPECT_EQ(logic(c), 0.0);
  EXPECT_EQ(logic(d), 1.0);
}

TEST(Expression, NonFiniteResultsPassThrough) {
  const double slots[] = {0.0, -1.0};
  EXPECT_TRUE(std::isinf(compile("1/x")(slots)));
  EXPECT_TRUE(std::isnan(compile("sqrt(y)")(slots)));
}

// A random expression over x, y, z and the constants a, b, drawn from every
// operator and builtin muparser accepts.
class RandomExpression {
 public:
  explicit RandomExpression(std::uint64_t seed) : rng_(seed) {}

  std::string operator()(int depth) {
    const int pick = uniform(depth <= 0 ? 4 : 16);
    switch (pick) {
      case 0: return pick_of({"x", "y", "z", "a", "b"});
      case 1: return pick_of({"0", "1", "2", "0.5", "3", "1e-3", "2.5e1", "_pi", "_e"});
      case 2: return pick_of({"x", "y", "z"}) + "^" + pick_of({"2", "3", "4", "0.5", "-1"});
      case 3:
        return pick_of({"2", "a", "0.5"}) + "*" + pick_of({"x", "y"}) + pick_of({"+1", "-b", ""});
      case 4:
      case 5:
      case 6: {
        const std::string op = pick_of({"+", "-", "*", "/", "^", "+", "-", "*"});
        return paren((*this)(depth - 1) + op + (*this)(depth - 1));
      }
      case 7: {
        const std::string op = pick_of({"<", ">", "<=", ">=", "==", "!=", "&&", "||"});
        return paren((*this)(depth - 1) + op + (*this)(depth - 1));
      }
      case 8:
      case 9:
        return pick_of({"sin",  "cos",  "tan",   "asin",  "acos",  "atan", "sinh",
                        "cosh", "tanh", "asinh", "acosh", "atanh", "log2", "log10",
                        "log",  "ln",   "exp",   "sqrt",  "sign",  "rint", "abs"}) +
               "(" + (*this)(depth - 1) + ")";
      case 10: return "atan2(" + (*this)(depth - 1) + "," + (*this)(depth - 1) + ")";
      case 11: {
        std::string args = (*this)(depth - 1);
        const int n = uniform(4);
        for (int k = 0; k < n; ++k) args += "," + (*this)(depth - 1);
        return pick_of({"sum", "avg", "min", "max"}) + "(" + args + ")";
      }
      case 12: return "-" + (*this)(depth - 1);
      case 13: return "(" + (*this)(depth - 1) + ")";
      default:
        return "(" + (*this)(depth - 1) + pick_of({">", "<", "!="}) + (*this)(depth - 1) + " ? " +
               (*this)(depth - 1) + " : " + (*this)(depth - 1) + ")";
    }
  }

  double value() {
    switch (uniform(6)) {
      case 0: return 0.0;
      case 1: return pick_of(std::vector<double>{1.0, -1.0, 2.0, 0.5, -0.0});
      default: return std::uniform_real_distribution<double>(-3.0, 3.0)(rng_);
    }
  }

 private:
  int uniform(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng_); }
  template <class T>
  T pick_of(const std::vector<T>& v) {
    return v[static_cast<std::size_t>(uniform(static_cast<int>(v.size())))];
  }
  std::string pick_of(std::initializer_list<const char*> v) {
    return *(v.begin() + uniform(static_cast<int>(v.size())));
  }
  std::string paren(const std::string& s) { return uniform(2) == 0 ? "(" + s + ")" : s; }

  std::mt19937_64 rng_;
};

// The same bits, or both NaN (a NaN's payload is not part of the promise).
bool same(double a, double b) {
  if (std::isnan(a) && std::isnan(b)) return true;
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

TEST(Expression, EqualsMuparsersEvalBitForBitOnRandomExpressions) {
  RandomExpression random(20240601);
  const std::vector<std::string> variables{"x", "y", "z"};
  int compared = 0;
  int nan_results = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const std::string text = random(1 + trial % 5);
    const ParameterMap constants{{"a", random.value()}, {"b", random.value()}};
    double vars[3] = {0, 0, 0};
    mu::Parser reference;
    reference.DefineVar("x", &vars[0]);
    reference.DefineVar("y", &vars[1]);
    reference.DefineVar("z", &vars[2]);
    reference.DefineConst("a", constants.at("a"));
    reference.DefineConst("b", constants.at("b"));
    reference.SetExpr(text);
    bool reference_ok = true;
    try {
      (void)reference.Eval();
    } catch (const mu::ParserError&) {
      reference_ok = false;
    }
    if (!reference_ok) {
      // What muparser refuses, Expression refuses too.
      EXPECT_THROW((void)Expression(text, variables, constants, "t"), InputError) << text;
      continue;
    }
    const Expression e(text, variables, constants, "t");
    for (int point = 0; point < 8; ++point) {
      for (double& v : vars) v = random.value();
      const double expected = reference.Eval();
      const double got = e(vars);
      ASSERT_TRUE(same(got, expected)) << text << " at x=" << vars[0] << " y=" << vars[1]
                                       << " z=" << vars[2] << ": " << got << " vs " << expected;
      ++compared;
      nan_results += std::isnan(got) ? 1 : 0;
    }
  }
  EXPECT_GT(compared, 15000);
  EXPECT_LT(nan_results, compared / 2);  // the values exercise more than NaN
}

TEST(Expression, EvaluationDoesNotAllocate) {
  if (!kHeapCounting) GTEST_SKIP() << kHeapCountingOff;
  const Expression e("x > 0 ? sum(x, y, sin(x)) + a*x^2 : max(x, y) - b/y", kXY,
                     {{"a", 1.4}, {"b", 0.3}}, "t");
  const double slots[] = {0.7, -0.2};
  double total = 0.0;
  const long before = g_heap.load();
  for (int k = 0; k < 1000; ++k) total += e(slots);
  EXPECT_EQ(g_heap.load(), before);
  EXPECT_TRUE(std::isfinite(total));
}

TEST(Expression, OneExpressionSharedByFourThreadsGivesTheSerialResults) {
  const Expression e("x > 0 ? sin(a*x) * exp(-y^2) + avg(x, y, 1) : atan2(y, x) + abs(x)^1.5", kXY,
                     {{"a", 3.0}}, "t");
  constexpr int kPoints = 20000;
  std::vector<double> xs(2 * kPoints);
  std::mt19937_64 rng(7);
  for (double& v : xs) v = std::uniform_real_distribution<double>(-2, 2)(rng);
  std::vector<double> serial(kPoints);
  for (int k = 0; k < kPoints; ++k) serial[k] = e(&xs[2 * k]);
  std::vector<std::vector<double>> parallel(4, std::vector<double>(kPoints));
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int k = 0; k < kPoints; ++k) parallel[t][k] = e(&xs[2 * k]);
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < 4; ++t) {
    for (int k = 0; k < kPoints; ++k) ASSERT_TRUE(same(parallel[t][k], serial[k])) << t << " " << k;
  }
}

TEST(Expression, CopiesEvaluateLikeTheOriginal) {
  const Expression e = compile("x*y - 2*x + 1");
  const Expression copy = e;  // NOLINT(performance-unnecessary-copy-initialization)
  const double slots[] = {1.5, -2.0};
  EXPECT_EQ(copy(slots), e(slots));
  EXPECT_EQ(copy.text(), e.text());
}

}  // namespace
}  // namespace ngrc
