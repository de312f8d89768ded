// Expressions: muparser compiles, this file evaluates.
//
// Compilation (the constructor) runs muparser twice under one mutex (muparser
// keeps static state, and a Parser object is not shareable):
//   1. every variable AND every constant is declared as a variable, so that
//      the names the text uses are known before constants are folded away
//      (uses(), constants_used()), and unknown names give a clear error;
//   2. variables are declared at the addresses of a scratch array, constants as
//      muparser constants; muparser builds its optimised reverse-Polish
//      program (constants folded, x^2 -> VARPOW2, 2*x+1 -> VARMUL, ...).
// That program is translated token by token into Instructions: variable
// addresses become slot indices, jump offsets become absolute targets, and
// a binary operator whose right operand is a variable or a constant pushed
// just before it is fused with that push (stack[top] op= operand performs the
// very same IEEE operation as push; op, so the value does not change).
// The program is then checked by abstract interpretation (every path has
// the operands it pops, the jumps are consistent, the final depth is one),
// which bounds the stack depth at compile time.
//
// Evaluation mirrors muparser's ParserBase::ParseCmdCodeBulk operation for
// operation (same operators on the same doubles, the same function pointers
// for the builtins), so it is bit-identical to Parser::Eval.
#include "ngrc/core/expression.hpp"

#include <muParser.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <mutex>
#include <regex>
#include <set>

#include "ngrc/core/c_export.hpp"
#include "ngrc/core/error.hpp"

namespace ngrc {
namespace {

enum Op : std::int32_t {
  kVal,      // push value
  kVar,      // push slots[arg]
  kVarPow2,  // push x*x
  kVarPow3,  // push x*x*x
  kVarPow4,  // push x*x*x*x
  kVarMul,   // push slots[arg] * value + value2
  kLe,
  kGe,
  kNeq,
  kEq,
  kLt,
  kGt,
  kAdd,
  kSub,
  kMul,
  kDiv,
  kPow,
  kLand,
  kLor,
  kAddVar,  // stack[top] += slots[arg], and so on
  kSubVar,
  kMulVar,
  kDivVar,
  kAddVal,  // stack[top] += value, and so on
  kSubVal,
  kMulVal,
  kDivVal,
  kNeg,    // stack[top] = -stack[top] (muparser's unary minus)
  kFunc0,  // push f()
  kFunc1,  // stack[top] = f(stack[top])
  kFunc2,
  kFunc3,
  kFuncN,  // a variadic function (sum, avg, min, max) of arg values
  kIf,     // pop c; if c == 0, jump to arg
  kJump,   // muparser's ELSE: jump to arg
};

using Fun0 = double (*)();
using Fun1 = double (*)(double);
using Fun2 = double (*)(double, double);
using Fun3 = double (*)(double, double, double);
using FunN = double (*)(const double*, int);

std::mutex& muparser_mutex() {
  static std::mutex m;
  return m;
}

bool is_identifier(std::string_view s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  });
}

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// muparser's messages give 0-based positions ("at position 4"); ours are
// 1-based and relative to the caller's text.
std::string shift_positions(const std::string& message, int offset) {
  static const std::regex kPosition("position ([0-9]+)");
  std::string out;
  auto begin = std::sregex_iterator(message.begin(), message.end(), kPosition);
  std::size_t last = 0;
  for (auto it = begin; it != std::sregex_iterator(); ++it) {
    out += message.substr(last, it->position() - last);
    out += "position " + std::to_string(std::stoi((*it)[1]) + offset + 1);
    last = it->position() + it->length();
  }
  return out + message.substr(last);
}

// The address muparser uses for its unary minus, read from the program of
// "-x" (the Parser does not expose its infix operators).
Fun1 unary_minus_address() {
  static const Fun1 address = [] {
    mu::Parser p;
    double x = 0;
    p.DefineVar("x", &x);
    p.SetExpr("-x");
    (void)p.Eval();
    const mu::SToken* tok = p.GetByteCode().GetBase();
    return tok[1].Cmd == mu::cmFUNC && tok[1].Fun.argc == 1
               ? reinterpret_cast<Fun1>(tok[1].Fun.cb._pRawFun)
               : Fun1{nullptr};
  }();
  return address;
}

struct Compiled {
  std::vector<Expression::Instruction> program;
  int depth = 0;
};

[[noreturn]] void fail(std::string_view what, const std::string& message) {
  throw InputError(std::string(what) + ": " + message);
}

// Translates muparser's optimised program. `base` is the scratch array whose
// addresses the variables were declared at.
Compiled translate(const mu::ParserByteCode& code, const double* base, int n_vars,
                   std::string_view what) {
  const mu::SToken* tokens = code.GetBase();
  std::size_t n = 0;
  while (tokens[n].Cmd != mu::cmEND) ++n;

  auto slot_of = [&](const double* ptr) -> std::int32_t {
    const auto s = ptr - base;
    if (s < 0 || s >= n_vars) fail(what, "internal error: a variable outside the slot table");
    return static_cast<std::int32_t>(s);
  };
  // Jump targets (token indices), so that no fusion swallows one.
  std::vector<char> is_target(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (tokens[i].Cmd == mu::cmIF || tokens[i].Cmd == mu::cmELSE) {
      const auto t = static_cast<std::ptrdiff_t>(i) + tokens[i].Oprt.offset + 1;
      if (t <= static_cast<std::ptrdiff_t>(i) || t > static_cast<std::ptrdiff_t>(n)) {
        fail(what, "internal error: a jump outside the program");
      }
      is_target[static_cast<std::size_t>(t)] = 1;
    }
  }
  const Fun1 neg = unary_minus_address();

  Compiled out;
  std::vector<std::int32_t> index_of(n + 1, 0);            // token -> instruction index
  std::vector<std::pair<std::size_t, std::size_t>> jumps;  // (instruction, target token)
  for (std::size_t i = 0; i < n; ++i) {
    index_of[i] = static_cast<std::int32_t>(out.program.size());
    const mu::SToken& t = tokens[i];
    Expression::Instruction ins;
    switch (t.Cmd) {
      case mu::cmVAL:
      case mu::cmVAR: {
        const bool is_var = t.Cmd == mu::cmVAR;
        ins.op = is_var ? kVar : kVal;
        if (is_var) {
          ins.arg = slot_of(t.Val.ptr);
        } else {
          ins.value = t.Val.data2;
        }
        // Fuse with a following + - * / (the right operand is this push).
        if (i + 1 < n && !is_target[i + 1]) {
          const auto next = tokens[i + 1].Cmd;
          const std::int32_t base_op = is_var ? kAddVar : kAddVal;
          int k = -1;
          if (next == mu::cmADD) k = 0;
          if (next == mu::cmSUB) k = 1;
          if (next == mu::cmMUL) k = 2;
          if (next == mu::cmDIV) k = 3;
          if (k >= 0) {
            ins.op = base_op + k;
            out.program.push_back(ins);
            ++i;
            index_of[i] = index_of[i - 1];
            continue;
          }
        }
        break;
      }
      case mu::cmVARPOW2:
      case mu::cmVARPOW3:
      case mu::cmVARPOW4:
        ins.op = t.Cmd == mu::cmVARPOW2 ? kVarPow2 : t.Cmd == mu::cmVARPOW3 ? kVarPow3 : kVarPow4;
        ins.arg = slot_of(t.Val.ptr);
        break;
      case mu::cmVARMUL:
        ins.op = kVarMul;
        ins.arg = slot_of(t.Val.ptr);
        ins.value = t.Val.data;
        ins.value2 = t.Val.data2;
        break;
      case mu::cmLE: ins.op = kLe; break;
      case mu::cmGE: ins.op = kGe; break;
      case mu::cmNEQ: ins.op = kNeq; break;
      case mu::cmEQ: ins.op = kEq; break;
      case mu::cmLT: ins.op = kLt; break;
      case mu::cmGT: ins.op = kGt; break;
      case mu::cmADD: ins.op = kAdd; break;
      case mu::cmSUB: ins.op = kSub; break;
      case mu::cmMUL: ins.op = kMul; break;
      case mu::cmDIV: ins.op = kDiv; break;
      case mu::cmPOW: ins.op = kPow; break;
      case mu::cmLAND: ins.op = kLand; break;
      case mu::cmLOR: ins.op = kLor; break;
      case mu::cmIF:
      case mu::cmELSE:
        ins.op = t.Cmd == mu::cmIF ? kIf : kJump;
        jumps.emplace_back(out.program.size(), i + static_cast<std::size_t>(t.Oprt.offset) + 1);
        break;
      case mu::cmENDIF: continue;  // a no-op: index_of[i] is the next instruction
      case mu::cmFUNC: {
        if (t.Fun.cb._pUserData != nullptr) {
          fail(what, "internal error: a function with user data");
        }
        const int argc = t.Fun.argc;
        const auto raw = t.Fun.cb._pRawFun;
        if (argc == 1 && neg != nullptr && reinterpret_cast<Fun1>(raw) == neg) {
          ins.op = kNeg;
        } else if (argc >= 0 && argc <= 3) {
          ins.op = kFunc0 + argc;
          ins.function = raw;
        } else if (argc < 0) {
          ins.op = kFuncN;
          ins.arg = -argc;
          ins.function = raw;
        } else {
          fail(what, "functions of more than 3 arguments are not supported");
        }
        break;
      }
      case mu::cmASSIGN:
        fail(what, "'=' assigns inside an expression; write '==' for a comparison");
      case mu::cmFUNC_STR:
      case mu::cmSTRING: fail(what, "strings are not supported");
      default:
        fail(what, "internal error: unsupported muparser instruction " + std::to_string(t.Cmd));
    }
    out.program.push_back(ins);
  }
  index_of[n] = static_cast<std::int32_t>(out.program.size());
  for (const auto& [ins, target] : jumps) out.program[ins].arg = index_of[target];

  // Abstract interpretation: the stack depth before every instruction.
  const auto size = out.program.size();
  std::vector<int> depth(size + 1, -1);
  depth[0] = 0;
  auto flow = [&](std::size_t to, int d) {
    if (depth[to] >= 0 && depth[to] != d) fail(what, "internal error: inconsistent branches");
    depth[to] = d;
  };
  int max_depth = 0;
  for (std::size_t i = 0; i < size; ++i) {
    const int d = depth[i];
    if (d < 0) fail(what, "internal error: unreachable instruction");
    const auto& ins = out.program[i];
    int pops = 0;
    int pushes = 0;
    switch (ins.op) {
      case kVal:
      case kVar:
      case kVarPow2:
      case kVarPow3:
      case kVarPow4:
      case kVarMul:
      case kFunc0: pushes = 1; break;
      case kAddVar:
      case kSubVar:
      case kMulVar:
      case kDivVar:
      case kAddVal:
      case kSubVal:
      case kMulVal:
      case kDivVal:
      case kNeg:
      case kFunc1: pops = pushes = 1; break;
      case kFunc2:
        pops = 2;
        pushes = 1;
        break;
      case kFunc3:
        pops = 3;
        pushes = 1;
        break;
      case kFuncN:
        if (ins.arg < 1) fail(what, "internal error: a variadic function without arguments");
        pops = ins.arg;
        pushes = 1;
        break;
      case kIf: pops = 1; break;
      case kJump: break;
      default:  // the binary operators
        pops = 2;
        pushes = 1;
    }
    if (d < pops) fail(what, "internal error: stack underflow");
    const int after = d - pops + pushes;
    max_depth = std::max(max_depth, after);
    if (ins.op == kIf || ins.op == kJump) {
      const auto target = static_cast<std::size_t>(ins.arg);
      if (target <= i || target > size) fail(what, "internal error: a jump outside the program");
      flow(target, after);
      if (ins.op == kIf) flow(i + 1, after);
    } else {
      flow(i + 1, after);
    }
  }
  if (depth[size] != 1) fail(what, "internal error: the program does not leave one value");
  if (max_depth > Expression::kMaxStackDepth) {
    fail(what, "needs an evaluation stack of " + std::to_string(max_depth) + " values; at most " +
                   std::to_string(Expression::kMaxStackDepth) +
                   " are supported (simplify or split the expression)");
  }
  out.depth = max_depth;
  return out;
}

}  // namespace

Expression::Expression(std::string_view text, const std::vector<std::string>& variables,
                       const ParameterMap& constants, std::string_view what, int position_offset)
    : text_(text), uses_(variables.size(), false) {
  const std::string owned(text);
  if (std::all_of(owned.begin(), owned.end(),
                  [](char c) { return std::isspace(static_cast<unsigned char>(c)); })) {
    fail(what, "empty expression");
  }
  std::set<std::string, std::less<>> names;
  for (const auto& v : variables) {
    if (!is_identifier(v)) fail(what, "'" + v + "' is not a valid variable name");
    if (!names.insert(v).second) fail(what, "variable '" + v + "' is named twice");
  }
  for (const auto& [c, value] : constants) {
    if (!is_identifier(c)) fail(what, "'" + c + "' is not a valid parameter name");
    if (names.count(c) != 0) fail(what, "'" + c + "' is both a variable and a parameter");
    (void)value;
  }
  std::vector<std::string> constant_names;
  for (const auto& [c, value] : constants) constant_names.push_back(c);

  const std::lock_guard lock(muparser_mutex());
  {
    const mu::Parser probe;
    for (const auto& name : names) {
      if (probe.GetFunDef().count(name) != 0 || probe.GetConst().count(name) != 0) {
        fail(what, "'" + name + "' is the name of a builtin function or constant");
      }
    }
    for (const auto& name : constant_names) {
      if (probe.GetFunDef().count(name) != 0 || probe.GetConst().count(name) != 0) {
        fail(what, "'" + name + "' is the name of a builtin function or constant");
      }
    }
  }

  auto describe_names = [&] {
    std::string s = "variables: " + (variables.empty() ? std::string("none") : join(variables));
    if (!constant_names.empty()) s += "; parameters: " + join(constant_names);
    return s;
  };
  auto rethrow = [&](const mu::ParserError& e) {
    const int pos = e.GetPos() + position_offset + 1;
    const std::string& token = e.GetToken();
    if (e.GetCode() == mu::ecUNASSIGNABLE_TOKEN && is_identifier(token)) {
      fail(what, "unknown name '" + token + "' at position " + std::to_string(pos) + " (" +
                     describe_names() + ")");
    }
    std::string msg = shift_positions(e.GetMsg(), position_offset);
    if (msg.find("position") == std::string::npos && e.GetPos() >= 0) {
      msg += " (at position " + std::to_string(pos) + ")";
    }
    fail(what, "syntax error: " + msg);
  };

  // Pass 1: which names the text uses, and whether it parses.
  try {
    mu::Parser p;
    std::vector<double> scratch(variables.size() + constant_names.size(), 0.0);
    for (std::size_t j = 0; j < variables.size(); ++j) p.DefineVar(variables[j], &scratch[j]);
    for (std::size_t j = 0; j < constant_names.size(); ++j) {
      p.DefineVar(constant_names[j], &scratch[variables.size() + j]);
    }
    p.SetExpr(owned);
    (void)p.Eval();
    if (p.GetNumResults() != 1) {
      fail(what, "',' separates several expressions here; give exactly one");
    }
    for (const auto& [name, ptr] : p.GetUsedVar()) {
      const auto it = std::find(variables.begin(), variables.end(), name);
      if (it != variables.end()) {
        uses_[static_cast<std::size_t>(it - variables.begin())] = true;
      } else {
        constants_used_.push_back(name);
      }
    }
    std::sort(constants_used_.begin(), constants_used_.end());
  } catch (const mu::ParserError& e) {
    rethrow(e);
  }

  // Pass 2: the optimised program with the constants folded.
  try {
    mu::Parser p;
    std::vector<double> scratch(std::max<std::size_t>(variables.size(), 1), 0.0);
    for (std::size_t j = 0; j < variables.size(); ++j) p.DefineVar(variables[j], &scratch[j]);
    for (const auto& [name, value] : constants) p.DefineConst(name, value);
    p.SetExpr(owned);
    (void)p.Eval();
    Compiled compiled =
        translate(p.GetByteCode(), scratch.data(), static_cast<int>(variables.size()), what);
    program_ = std::move(compiled.program);
    stack_depth_ = compiled.depth;
  } catch (const mu::ParserError& e) {
    rethrow(e);
  }
}

double Expression::operator()(const double* slots) const noexcept {
  double stack[kMaxStackDepth];
  int top = -1;
  const Instruction* const begin = program_.data();
  const Instruction* const end = begin + program_.size();
  double buf;
  for (const Instruction* pc = begin; pc != end; ++pc) {
    switch (pc->op) {
      case kVal: stack[++top] = pc->value; continue;
      case kVar: stack[++top] = slots[pc->arg]; continue;
      case kVarPow2:
        buf = slots[pc->arg];
        stack[++top] = buf * buf;
        continue;
      case kVarPow3:
        buf = slots[pc->arg];
        stack[++top] = buf * buf * buf;
        continue;
      case kVarPow4:
        buf = slots[pc->arg];
        stack[++top] = buf * buf * buf * buf;
        continue;
      case kVarMul: stack[++top] = slots[pc->arg] * pc->value + pc->value2; continue;
      case kLe:
        --top;
        stack[top] = stack[top] <= stack[top + 1];
        continue;
      case kGe:
        --top;
        stack[top] = stack[top] >= stack[top + 1];
        continue;
      case kNeq:
        --top;
        stack[top] = stack[top] != stack[top + 1];
        continue;
      case kEq:
        --top;
        stack[top] = stack[top] == stack[top + 1];
        continue;
      case kLt:
        --top;
        stack[top] = stack[top] < stack[top + 1];
        continue;
      case kGt:
        --top;
        stack[top] = stack[top] > stack[top + 1];
        continue;
      case kAdd:
        --top;
        stack[top] += stack[top + 1];
        continue;
      case kSub:
        --top;
        stack[top] -= stack[top + 1];
        continue;
      case kMul:
        --top;
        stack[top] *= stack[top + 1];
        continue;
      case kDiv:
        --top;
        stack[top] /= stack[top + 1];
        continue;
      case kPow:
        --top;
        stack[top] = std::pow(stack[top], stack[top + 1]);
        continue;
      case kLand:
        --top;
        stack[top] = stack[top] && stack[top + 1];
        continue;
      case kLor:
        --top;
        stack[top] = stack[top] || stack[top + 1];
        continue;
      case kAddVar: stack[top] += slots[pc->arg]; continue;
      case kSubVar: stack[top] -= slots[pc->arg]; continue;
      case kMulVar: stack[top] *= slots[pc->arg]; continue;
      case kDivVar: stack[top] /= slots[pc->arg]; continue;
      case kAddVal: stack[top] += pc->value; continue;
      case kSubVal: stack[top] -= pc->value; continue;
      case kMulVal: stack[top] *= pc->value; continue;
      case kDivVal: stack[top] /= pc->value; continue;
      case kNeg: stack[top] = -stack[top]; continue;
      case kFunc0: stack[++top] = reinterpret_cast<Fun0>(pc->function)(); continue;
      case kFunc1: stack[top] = reinterpret_cast<Fun1>(pc->function)(stack[top]); continue;
      case kFunc2:
        --top;
        stack[top] = reinterpret_cast<Fun2>(pc->function)(stack[top], stack[top + 1]);
        continue;
      case kFunc3:
        top -= 2;
        stack[top] =
            reinterpret_cast<Fun3>(pc->function)(stack[top], stack[top + 1], stack[top + 2]);
        continue;
      case kFuncN:
        top -= pc->arg - 1;
        stack[top] = reinterpret_cast<FunN>(pc->function)(&stack[top], pc->arg);
        continue;
      case kIf:
        if (stack[top--] == 0) pc = begin + pc->arg - 1;
        continue;
      case kJump: pc = begin + pc->arg - 1; continue;
      default: continue;  // unreachable: the constructor emits only the codes above
    }
  }
  return stack[0];
}

bool Expression::uses(int slot) const {
  return slot >= 0 && static_cast<std::size_t>(slot) < uses_.size() && uses_[slot];
}

}  // namespace ngrc

// ---- C export (Expression::to_c) -------------------------------------------
//
// Each instruction becomes one C statement on the temporaries t0, t1, ...
// (t<d> is stack level d), so the C code performs the evaluator's operations
// in the evaluator's order. muparser's builtins are identified by their
// function pointers (read from probe programs, as for the unary minus) and
// written out as muparser's MathImpl defines them (muParserTemplateMagic.h),
// so that e.g. abs(-0) stays -0 and min/max treat NaN as std::min/std::max do.
namespace ngrc {
namespace {

using RawFunction = void (*)();

// Builtin function pointer -> muparser name ("sin", "min", ...).
const std::map<RawFunction, std::string>& builtin_functions() {
  static const std::map<RawFunction, std::string> table = [] {
    std::map<RawFunction, std::string> out;
    const std::lock_guard lock(muparser_mutex());
    const mu::Parser probe;
    for (const auto& [name, callback] : probe.GetFunDef()) {
      const int argc = callback.GetArgc();
      if (argc != 1 && argc != 2 && argc != -1) continue;
      mu::Parser p;
      double x = 0.5;
      double y = 0.25;
      p.DefineVar("x", &x);
      p.DefineVar("y", &y);
      p.SetExpr(name + (argc == 1 ? "(x)" : "(x,y)"));
      (void)p.Eval();
      const mu::SToken* tok = p.GetByteCode().GetBase();
      std::size_t n = 0;
      while (tok[n].Cmd != mu::cmEND) ++n;
      if (n > 0 && tok[n - 1].Cmd == mu::cmFUNC) {
        out.emplace(reinterpret_cast<RawFunction>(tok[n - 1].Fun.cb._pRawFun), name);
      }
    }
    return out;
  }();
  return table;
}

class CWriter {
 public:
  CWriter(const std::vector<Expression::Instruction>& program, std::string_view input,
          std::string_view what)
      : program_(program), input_(input), what_(what) {}

  // Emits instructions [lo, hi) starting at stack depth d; returns the depth
  // after them.
  int range(std::size_t lo, std::size_t hi, int d, int indent) {
    std::size_t i = lo;
    while (i < hi) {
      const Expression::Instruction& ins = program_[i];
      if (ins.op == kIf) {
        // muparser's c ? a : b:  [c] IF->A [a] JUMP->B  A: [b]  B:
        const auto a = static_cast<std::size_t>(ins.arg);
        if (a <= i + 1 || a > hi || program_[a - 1].op != kJump) refuse_ternary();
        const auto b = static_cast<std::size_t>(program_[a - 1].arg);
        if (b < a || b > hi) refuse_ternary();
        --d;
        line(indent, "if (" + t(d) + " != 0.0) {");
        const int then_depth = range(i + 1, a - 1, d, indent + 1);
        line(indent, "} else {");
        const int else_depth = range(a, b, d, indent + 1);
        line(indent, "}");
        if (then_depth != d + 1 || else_depth != d + 1) refuse_ternary();
        d = then_depth;
        i = b;
        continue;
      }
      d = one(ins, d, indent);
      ++i;
    }
    return d;
  }

  std::string body;
  std::set<std::string> math;

 private:
  [[noreturn]] void refuse_ternary() const {
    fail(what_,
         "the C export cannot write this ternary 'c ? a : b' (its branches are not laid "
         "out as if/else); rewrite the term without '?'");
  }

  static std::string t(int d) { return "t" + std::to_string(d); }
  std::string slot(int s) const { return std::string(input_) + "[" + std::to_string(s) + "]"; }
  void line(int indent, const std::string& text) {
    body.append(static_cast<std::size_t>(2 * indent), ' ');
    body += text;
    body += '\n';
  }
  std::string literal(double value) {
    if (std::isnan(value)) {
      fail(what_, "folds to a NaN constant, which C cannot write exactly; the C export refuses it");
    }
    if (std::isinf(value)) math.insert("HUGE_VAL");
    return c_double_literal(value);
  }

  int one(const Expression::Instruction& ins, int d, int indent) {
    auto set = [&](int level, const std::string& rhs) {
      line(indent, t(level) + " = " + rhs + ";");
    };
    auto binary = [&](const char* op) {
      set(d - 2, t(d - 2) + " " + op + " " + t(d - 1));
      return d - 1;
    };
    auto compare = [&](const char* op) {
      set(d - 2, "(" + t(d - 2) + " " + op + " " + t(d - 1) + ") ? 1.0 : 0.0");
      return d - 1;
    };
    switch (ins.op) {
      case kVal: set(d, literal(ins.value)); return d + 1;
      case kVar: set(d, slot(ins.arg)); return d + 1;
      case kVarPow2: set(d, slot(ins.arg) + " * " + slot(ins.arg)); return d + 1;
      case kVarPow3:
        set(d, slot(ins.arg) + " * " + slot(ins.arg) + " * " + slot(ins.arg));
        return d + 1;
      case kVarPow4:
        set(d,
            slot(ins.arg) + " * " + slot(ins.arg) + " * " + slot(ins.arg) + " * " + slot(ins.arg));
        return d + 1;
      case kVarMul:
        set(d, slot(ins.arg) + " * " + literal(ins.value) + " + " + literal(ins.value2));
        return d + 1;
      case kLe: return compare("<=");
      case kGe: return compare(">=");
      case kNeq: return compare("!=");
      case kEq: return compare("==");
      case kLt: return compare("<");
      case kGt: return compare(">");
      case kAdd: return binary("+");
      case kSub: return binary("-");
      case kMul: return binary("*");
      case kDiv: return binary("/");
      case kPow: {
        // The operands pass through volatile locals, so that no compiler can
        // rewrite pow for a base or exponent it knows (clang turns pow(2, x)
        // into exp2(x), gcc pow(x, 2) into x * x): the library calls pow.
        math.insert("pow");
        line(indent, "{");
        line(indent + 1, "volatile double base = " + t(d - 2) + ";");
        line(indent + 1, "volatile double exponent = " + t(d - 1) + ";");
        line(indent + 1, t(d - 2) + " = pow(base, exponent);");
        line(indent, "}");
        return d - 1;
      }
      case kLand:
        set(d - 2, "(" + t(d - 2) + " != 0.0 && " + t(d - 1) + " != 0.0) ? 1.0 : 0.0");
        return d - 1;
      case kLor:
        set(d - 2, "(" + t(d - 2) + " != 0.0 || " + t(d - 1) + " != 0.0) ? 1.0 : 0.0");
        return d - 1;
      case kAddVar: set(d - 1, t(d - 1) + " + " + slot(ins.arg)); return d;
      case kSubVar: set(d - 1, t(d - 1) + " - " + slot(ins.arg)); return d;
      case kMulVar: set(d - 1, t(d - 1) + " * " + slot(ins.arg)); return d;
      case kDivVar: set(d - 1, t(d - 1) + " / " + slot(ins.arg)); return d;
      case kAddVal: set(d - 1, t(d - 1) + " + " + literal(ins.value)); return d;
      case kSubVal: set(d - 1, t(d - 1) + " - " + literal(ins.value)); return d;
      case kMulVal: set(d - 1, t(d - 1) + " * " + literal(ins.value)); return d;
      case kDivVal: set(d - 1, t(d - 1) + " / " + literal(ins.value)); return d;
      case kNeg: set(d - 1, "-" + t(d - 1)); return d;
      case kFunc1: set(d - 1, function1(name_of(ins), t(d - 1))); return d;
      case kFunc2: {
        const std::string name = name_of(ins);
        if (name != "atan2") unknown_function();
        math.insert("atan2");
        set(d - 2, "atan2(" + t(d - 2) + ", " + t(d - 1) + ")");
        return d - 1;
      }
      case kFuncN: return variadic(name_of(ins), d, ins.arg, indent);
      case kJump:
        fail(what_, "the C export cannot write this ternary 'c ? a : b' (a jump outside if/else)");
      default: unknown_function();
    }
  }

  [[noreturn]] void unknown_function() const {
    fail(what_,
         "calls a function that is not one of muparser's builtins; the C export cannot "
         "write it");
  }

  std::string name_of(const Expression::Instruction& ins) const {
    const auto& table = builtin_functions();
    const auto it = table.find(ins.function);
    if (it == table.end()) unknown_function();
    return it->second;
  }

  // muparser's one-argument builtins (MathImpl in muParserTemplateMagic.h).
  std::string function1(const std::string& name, const std::string& v) {
    static const std::set<std::string> plain = {"sin",  "cos",  "tan",  "asin",  "acos", "atan",
                                                "sinh", "cosh", "tanh", "log10", "exp",  "sqrt"};
    if (plain.count(name) != 0) {
      math.insert(name);
      return name + "(" + v + ")";
    }
    if (name == "log" || name == "ln") {
      math.insert("log");
      return "log(" + v + ")";
    }
    if (name == "log2") {  // log(v) / log((T)2); log(2) written as its value
      math.insert("log");
      return "log(" + v + ") / " + c_double_literal(std::log(2.0));
    }
    if (name == "asinh") {  // log(v + sqrt(v * v + 1))
      math.insert("log");
      math.insert("sqrt");
      return "log(" + v + " + sqrt(" + v + " * " + v + " + 1.0))";
    }
    if (name == "acosh") {  // log(v + sqrt(v * v - 1))
      math.insert("log");
      math.insert("sqrt");
      return "log(" + v + " + sqrt(" + v + " * " + v + " - 1.0))";
    }
    if (name == "atanh") {  // (T)0.5 * log((1 + v) / (1 - v))
      math.insert("log");
      return "0.5 * log((1.0 + " + v + ") / (1.0 - " + v + "))";
    }
    if (name == "abs") return "(" + v + " >= 0.0) ? " + v + " : -" + v;
    if (name == "rint") {  // floor(v + (T)0.5)
      math.insert("floor");
      return "floor(" + v + " + 0.5)";
    }
    if (name == "sign") return "(" + v + " < 0.0) ? -1.0 : (" + v + " > 0.0) ? 1.0 : 0.0";
    unknown_function();
  }

  // sum, avg: fRes = 0; fRes += a[i]. min, max: fRes = a[0], then
  // fRes = std::min(fRes, a[i]) = (a[i] < fRes ? a[i] : fRes) for i >= 1
  // (i = 0 leaves a[0] as it is); std::max(fRes, a[i]) = (fRes < a[i] ? a[i] : fRes).
  int variadic(const std::string& name, int d, int n, int indent) {
    const int b = d - n;
    if (name == "sum" || name == "avg") {
      std::string sum = "0.0";
      for (int q = 0; q < n; ++q) sum += " + " + t(b + q);
      if (name == "avg") sum = "(" + sum + ") / " + c_double_literal(static_cast<double>(n));
      line(indent, t(b) + " = " + sum + ";");
      return b + 1;
    }
    if (name == "min" || name == "max") {
      for (int q = 1; q < n; ++q) {
        const std::string cond = name == "min" ? t(b + q) + " < " + t(b) : t(b) + " < " + t(b + q);
        line(indent, "if (" + cond + ") " + t(b) + " = " + t(b + q) + ";");
      }
      return b + 1;
    }
    unknown_function();
  }

  const std::vector<Expression::Instruction>& program_;
  std::string_view input_;
  std::string_view what_;
};

}  // namespace

Expression::CCode Expression::to_c(std::string_view input, std::string_view what) const {
  CWriter writer(program_, input, what);
  const int depth = writer.range(0, program_.size(), 0, 1);
  if (depth != 1) fail(what, "internal error: the C program does not leave one value");
  CCode out;
  std::string declare = "  double";
  for (int d = 0; d < stack_depth_; ++d) {
    declare += (d == 0 ? " t" : ", t") + std::to_string(d) + " = 0.0";
  }
  out.body = declare + ";\n" + writer.body + "  return t0;\n";
  out.math.assign(writer.math.begin(), writer.math.end());
  return out;
}

}  // namespace ngrc
