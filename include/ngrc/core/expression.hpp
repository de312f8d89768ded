// A real-valued expression of named variables, compiled once and evaluated
// many times, from several threads at once, without allocating.
//
// The text is parsed, checked and optimised by muparser (the operators
// + - * / ^, comparisons, && ||, the ternary c ? a : b, unary minus and the
// builtin functions sin cos tan asin acos atan sinh cosh tanh asinh acosh
// atanh log2 log10 log ln exp sqrt sign rint abs, and the variadic sum avg min
// max; the constants _pi and _e). muparser's own evaluation keeps a mutable
// stack inside the parser, so it cannot be shared between threads. Instead
// the optimised reverse-Polish program muparser builds is copied into this
// object (variable pointers become slot indices, named constants are folded
// into values) and run on a small stack that lives on the caller's C++ stack.
// The result is bit-identical to muparser's Parser::Eval: the same operations
// are applied to the same values in the same order.
//
// muparser is linked privately to ngrc::core; this header does not name it.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace ngrc {

/// Parameter overrides by name (the same alias as in plant.hpp, repeated here
/// so that this header does not depend on the plant interface).
using ParameterMap = std::map<std::string, double, std::less<>>;

class Expression {
 public:
  /// The deepest evaluation stack an expression may need. The stack lives on
  /// the C++ stack of the caller of operator(); deeper expressions are refused
  /// at construction.
  static constexpr int kMaxStackDepth = 64;

  /// Compiles `text` over `variables` (slot j is named variables[j]) with
  /// named `constants`, which are folded into the program. A name may not be
  /// both a variable and a constant. `what` prefixes every error, e.g.
  ///   --feature 'abs(q)': unknown name 'q' at position 5 (variables: x, y)
  /// Syntax errors give muparser's message and the position (1-based).
  /// Throws InputError.
  /// `position_offset` is added to the positions in error messages, for a
  /// text that is part of a longer one (the right-hand side of an equation).
  Expression(std::string_view text, const std::vector<std::string>& variables,
             const ParameterMap& constants, std::string_view what, int position_offset = 0);

  /// The value at variables[j] = slots[j]. Const, thread-safe, noexcept and
  /// allocation-free. A non-finite result is returned as such.
  [[nodiscard]] double operator()(const double* slots) const noexcept;

  /// The text as given.
  [[nodiscard]] const std::string& text() const { return text_; }

  /// Whether the expression refers to variable `slot` (before folding, so
  /// `x - x` uses x).
  [[nodiscard]] bool uses(int slot) const;

  /// Which constants the text names (before folding), sorted.
  [[nodiscard]] const std::vector<std::string>& constants_used() const { return constants_used_; }

  /// The compiled program as C99, for the C export (c_export.hpp).
  struct CCode {
    /// The statements of the body of a function `double f(const double* IN)`
    /// (IN[j] is slot j), two-space indented, ending with a return. They apply
    /// the same IEEE operations to the same values in the same order as
    /// operator() (muparser's optimised program, constants folded, one local
    /// temporary t<d> per stack level), with muparser's builtins written out
    /// as muparser defines them (abs(v) = v >= 0 ? v : -v, rint(v) =
    /// floor(v + 0.5), log2(v) = log(v) / log(2), min and max as std::min
    /// and std::max folded from the left, sum from 0, ...).
    std::string body;
    /// The <math.h> functions the body calls (sorted, unique), e.g. {"sin"};
    /// "HUGE_VAL" when a folded constant is infinite.
    std::vector<std::string> math;
  };

  /// The program as C99 statements reading the slots from the array named
  /// `input`. Throws InputError prefixed with `what` (e.g. "term 'x ? 1 :
  /// 2'") naming a construct that cannot be written exactly in C: a constant
  /// that folds to NaN, a function that is not a muparser builtin, a ternary
  /// whose branches muparser did not lay out as if/else.
  [[nodiscard]] CCode to_c(std::string_view input, std::string_view what) const;

  /// One instruction of the compiled program (an implementation detail,
  /// public only so that the evaluator can be a free function).
  struct Instruction {
    std::int32_t op = 0;           // an ngrc-internal opcode (expression.cpp)
    std::int32_t arg = 0;          // slot, argument count or jump target
    double value = 0.0;            // constant, or multiplier of a scaled variable
    double value2 = 0.0;           // additive term of a scaled variable
    void (*function)() = nullptr;  // a builtin function (type-erased), else nullptr
  };

 private:
  std::string text_;
  std::vector<Instruction> program_;
  std::vector<bool> uses_;
  std::vector<std::string> constants_used_;
  int stack_depth_ = 0;
};

}  // namespace ngrc
