#include "ngrc/core/features.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <type_traits>

#include "json_read.hpp"
#include "ngrc/core/error.hpp"

namespace ngrc {
namespace {

// All non-decreasing index tuples of length p over [0, n), lexicographic.
void for_each_monomial(int n, int p, const std::function<void(const std::vector<int>&)>& f) {
  std::vector<int> idx(static_cast<std::size_t>(p), 0);
  if (n == 0) return;
  while (true) {
    f(idx);
    int pos = p - 1;
    while (pos >= 0 && idx[static_cast<std::size_t>(pos)] == n - 1) --pos;
    if (pos < 0) return;
    const int v = idx[static_cast<std::size_t>(pos)] + 1;
    for (int q = pos; q < p; ++q) idx[static_cast<std::size_t>(q)] = v;
  }
}

long binomial(long n, long k) {
  // Orders 1 and 2 (the common ones) without the loop's divisions by a
  // variable, which cost tens of cycles each: this runs several times per
  // training (every total_dim()).
  if (k == 1) return n;
  if (k == 2) return n * (n - 1) / 2;
  long r = 1;
  for (long i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return r;
}

std::string join_ints(const std::vector<int>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + std::to_string(v[i]);
  return s + "]";
}

std::string join_names(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s;
}

// The name of state component `comp` ("X<comp>" when it has none).
std::string component_name(const std::vector<std::string>& names, int comp) {
  return comp < static_cast<int>(names.size()) ? names[static_cast<std::size_t>(comp)]
                                               : "X" + std::to_string(comp);
}

// The index of the first entry of `v` equal to an earlier one, or v.size().
// Short lists (the usual: a few states, orders, components) are scanned
// pairwise without allocating, as validate() runs for every model made;
// longer ones go through a set. Both find the same entry.
template <class T>
std::size_t first_repeat(const std::vector<T>& v) {
  constexpr std::size_t kScanned = 32;
  if (v.size() <= kScanned) {
    for (std::size_t i = 1; i < v.size(); ++i) {
      for (std::size_t j = 0; j < i; ++j) {
        if (v[j] == v[i]) return i;
      }
    }
    return v.size();
  }
  std::set<T> seen;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!seen.insert(v[i]).second) return i;
  }
  return v.size();
}

// The index of the first entry of `v` for which bad(entry), or v.size().
template <class T, class Bad>
std::size_t first_bad(const std::vector<T>& v, Bad bad) {
  return static_cast<std::size_t>(std::find_if(v.begin(), v.end(), bad) - v.begin());
}

}  // namespace

void FeatureSpec::validate() const {
  auto fail = [](const std::string& msg) { throw InputError("features: " + msg); };
  if (state_dim < 1) fail("state_dim must be >= 1, got " + std::to_string(state_dim));
  if (control_dim < 0) fail("control_dim must be >= 0, got " + std::to_string(control_dim));
  if (!state_names.empty()) {
    if (static_cast<int>(state_names.size()) != state_dim) {
      fail("state_names [" + join_names(state_names) + "] has " +
           std::to_string(state_names.size()) + " names for state dimension " +
           std::to_string(state_dim));
    }
    // The first offending name is reported; an empty name before a repeat.
    const std::size_t empty = first_bad(state_names, [](const auto& n) { return n.empty(); });
    const std::size_t repeat = first_repeat(state_names);
    if (empty < state_names.size() && empty <= repeat) {
      fail("state_names [" + join_names(state_names) + "] has an empty name");
    }
    if (repeat < state_names.size()) {
      fail("state_names [" + join_names(state_names) + "] repeats '" + state_names[repeat] + "'");
    }
  }
  auto check_indices = [&](const std::vector<int>& v, const char* field) {
    if (v.empty()) fail(std::string(field) + " must not be empty");
    // The first offending component is reported; out of range before a repeat.
    const std::size_t outside = first_bad(v, [&](int i) { return i < 0 || i >= state_dim; });
    const std::size_t repeat = first_repeat(v);
    if (outside < v.size() && outside <= repeat) {
      fail(std::string(field) + " " + join_ints(v) + " has component " +
           std::to_string(v[outside]) + " outside the state dimension " +
           std::to_string(state_dim));
    }
    if (repeat < v.size()) {
      fail(std::string(field) + " " + join_ints(v) + " repeats component " +
           std::to_string(v[repeat]));
    }
  };
  check_indices(observed, "observed");
  check_indices(outputs, "outputs");
  if (taps < 1) fail("taps (k) must be >= 1, got " + std::to_string(taps));
  if (skip < 1) fail("skip (s) must be >= 1, got " + std::to_string(skip));
  const std::size_t out_of_range =
      first_bad(orders, [](int p) { return p < 2 || p > kMaxMonomialOrder; });
  const std::size_t repeated_order = first_repeat(orders);
  if (out_of_range < orders.size() && out_of_range <= repeated_order) {
    fail("orders " + join_ints(orders) + " must each be in 2.." +
         std::to_string(kMaxMonomialOrder));
  }
  if (repeated_order < orders.size()) {
    fail("orders " + join_ints(orders) + " repeats " + std::to_string(orders[repeated_order]));
  }
  if (!std::isfinite(constant_value)) fail("constant_value must be finite");
  // Sizes are checked in floating point first, so that huge taps or orders
  // cannot overflow the integer arithmetic of linear_dim() and nonlinear_dim().
  if (static_cast<double>(taps - 1) * static_cast<double>(skip) + 1.0 > kMaxFeatureHistory) {
    fail("taps (k) = " + std::to_string(taps) + " with skip (s) = " + std::to_string(skip) +
         " need a delay line longer than 1000000 observations");
  }
  const double lin = static_cast<double>(taps) * static_cast<double>(observed.size());
  double features = control_dim + (constant ? 1.0 : 0.0) + lin +
                    static_cast<double>(terms.size()) * static_cast<double>(taps);
  for (int p : orders) {
    double count = 1.0;
    for (int i = 1; i <= p; ++i) count = count * (lin - 1.0 + i) / i;
    features += count;
  }
  if (features > kMaxFeatures) fail("the feature vector would have more than 100000 entries");
  (void)compile_terms(*this, "features: term");
}

std::vector<std::string> FeatureSpec::observed_names() const {
  std::vector<std::string> names;
  for (int comp : observed) names.push_back(component_name(state_names, comp));
  return names;
}

std::vector<Expression> compile_terms(const FeatureSpec& spec, std::string_view what) {
  std::vector<Expression> compiled;
  if (spec.terms.empty()) return compiled;
  const std::vector<std::string> variables = spec.observed_names();
  const std::string observed = "(observed: " + join_names(variables) + ")";
  std::set<std::string> seen;
  for (const std::string& text : spec.terms) {
    const std::string label = std::string(what) + " '" + text + "'";
    if (static_cast<int>(spec.state_names.size()) != spec.state_dim) {
      throw InputError(label + ": user terms need the names of the state components (the plant's)");
    }
    if (text.find_first_not_of(" \t") == std::string::npos) throw InputError(label + ": is empty");
    if (!seen.insert(text).second) throw InputError(label + ": is given twice");
    try {
      compiled.emplace_back(text, variables, ParameterMap{}, label);
    } catch (const InputError& e) {
      // The variables of a term are the observed components: say so.
      std::string message = e.what();
      const std::string generic = "(variables: " + join_names(variables) + ")";
      if (const auto at = message.find(generic); at != std::string::npos) {
        message.replace(at, generic.size(), observed);
      }
      throw InputError(message);
    }
    bool uses_any = false;
    for (std::size_t slot = 0; slot < variables.size(); ++slot) {
      uses_any = uses_any || compiled.back().uses(static_cast<int>(slot));
    }
    // A term of no observed component is a constant: collinear with c.
    if (!uses_any) throw InputError(label + ": names no observed component " + observed);
  }
  return compiled;
}

int FeatureSpec::nonlinear_dim() const {
  long total = 0;
  const long n = linear_dim();
  for (int p : orders) total += binomial(n + p - 1, p);
  return static_cast<int>(total);
}

std::vector<std::string> FeatureSpec::feature_names(
    const std::vector<std::string>& names_in) const {
  std::vector<std::string> names;
  if (control_dim == 1) {
    names.emplace_back("u");
  } else {
    for (int k = 0; k < control_dim; ++k) names.push_back("u" + std::to_string(k + 1));
  }
  if (constant) names.emplace_back("c");
  std::vector<std::string> lin;
  for (int j = 0; j < taps; ++j) {
    for (int comp : observed) {
      std::string base = component_name(names_in, comp);
      if (j > 0) base += "[-" + std::to_string(j * skip) + "]";
      lin.push_back(base);
    }
  }
  names.insert(names.end(), lin.begin(), lin.end());
  for (int p : orders) {
    for_each_monomial(static_cast<int>(lin.size()), p, [&](const std::vector<int>& idx) {
      std::string name;
      std::size_t q = 0;
      while (q < idx.size()) {
        std::size_t r = q;
        while (r < idx.size() && idx[r] == idx[q]) ++r;
        if (!name.empty()) name += "*";
        name += lin[static_cast<std::size_t>(idx[q])];
        if (r - q > 1) name += "^" + std::to_string(r - q);
        q = r;
      }
      names.push_back(name);
    });
  }
  for (const std::string& term : terms) {
    for (int j = 0; j < taps; ++j) {
      names.push_back(j == 0 ? term : term + "[-" + std::to_string(j * skip) + "]");
    }
  }
  return names;
}

void to_json(nlohmann::json& j, const FeatureSpec& spec) {
  j = nlohmann::json{{"state_dim", spec.state_dim},
                     {"control_dim", spec.control_dim},
                     {"observed", spec.observed},
                     {"outputs", spec.outputs},
                     {"taps", spec.taps},
                     {"skip", spec.skip},
                     {"orders", spec.orders},
                     {"constant", spec.constant},
                     {"constant_value", spec.constant_value},
                     {"state_names", spec.state_names},
                     {"terms", spec.terms},
                     {"increment", spec.increment}};
}

FeatureSpec feature_spec_from_json(const nlohmann::json& j, const std::string& where) {
  using namespace json_read;
  if (!j.is_object()) {
    throw InputError(where + ": key 'features' must be an object, got " + brief(j));
  }
  check_keys(j,
             {"state_dim", "control_dim", "observed", "outputs", "taps", "skip", "orders",
              "constant", "constant_value", "state_names", "terms", "increment"},
             where, "features");
  auto at = [&](const char* key) -> const nlohmann::json& {
    if (!j.contains(key)) throw InputError(where + ": missing key 'features." + key + "'");
    return j.at(key);
  };
  auto name = [](const char* key) { return std::string("features.") + key; };
  constexpr long long kIntMax = std::numeric_limits<int>::max();
  FeatureSpec spec;
  spec.state_dim =
      static_cast<int>(get_integer(at("state_dim"), 1, kIntMax, where, name("state_dim")));
  spec.control_dim =
      static_cast<int>(get_integer(at("control_dim"), 0, kIntMax, where, name("control_dim")));
  spec.observed = get_int_list(at("observed"), 0, kIntMax, where, name("observed"));
  spec.outputs = get_int_list(at("outputs"), 0, kIntMax, where, name("outputs"));
  spec.taps = static_cast<int>(get_integer(at("taps"), 1, kIntMax, where, name("taps")));
  spec.skip = static_cast<int>(get_integer(at("skip"), 1, kIntMax, where, name("skip")));
  spec.orders = get_int_list(at("orders"), 2, kMaxMonomialOrder, where, name("orders"));
  spec.constant = get_bool(at("constant"), where, name("constant"));
  spec.constant_value = get_double(at("constant_value"), where, name("constant_value"));
  // Added in model version 2; a version-1 spec has none of them.
  if (j.contains("state_names")) {
    spec.state_names = get_string_list(j["state_names"], where, name("state_names"));
  }
  if (j.contains("terms")) spec.terms = get_string_list(j["terms"], where, name("terms"));
  if (j.contains("increment")) spec.increment = get_bool(j["increment"], where, name("increment"));
  try {
    spec.validate();
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
  return spec;
}

FeatureBuilder::FeatureBuilder(const FeatureSpec& spec) : spec_(spec) {
  spec_.validate();
  offset_.push_back(0);
  for (int p : spec_.orders) {
    for_each_monomial(spec_.linear_dim(), p, [&](const std::vector<int>& idx) {
      index_.insert(index_.end(), idx.begin(), idx.end());
      offset_.push_back(static_cast<int>(index_.size()));
    });
  }
  quadratic_only_ = spec_.orders == std::vector<int>{2};
  terms_ = compile_terms(spec_, "features: term");
}

void FeatureBuilder::state_features(std::span<const double> lin,
                                    std::span<double> out) const noexcept {
  const double* in = lin.data();
  double* o = out.data();
  if (spec_.constant) *o++ = spec_.constant_value;
  const std::size_t n_lin = lin.size();
  for (std::size_t j = 0; j < n_lin; ++j) o[j] = in[j];
  o += n_lin;
  const int* idx = index_.data();
  const std::size_t monomials = offset_.size() - 1;
  if (quadratic_only_) {
    // The paper's case: every monomial is lin[a] * lin[b].
    for (std::size_t m = 0; m < monomials; ++m) o[m] = in[idx[2 * m]] * in[idx[2 * m + 1]];
  } else {
    const int* off = offset_.data();
    for (std::size_t m = 0; m < monomials; ++m) {
      double prod = in[idx[off[m]]];
      for (int q = off[m] + 1; q < off[m + 1]; ++q) prod *= in[idx[q]];
      o[m] = prod;
    }
  }
  if (terms_.empty()) return;
  o += monomials;
  // Tap j of lin holds the observation X_{i-js} in observed order: the slots
  // of every term. Term-major, then taps.
  const std::size_t n_obs = spec_.observed.size();
  const auto taps = static_cast<std::size_t>(spec_.taps);
  for (const Expression& term : terms_) {
    for (std::size_t j = 0; j < taps; ++j) *o++ = term(in + j * n_obs);
  }
}

ObservationHistory::ObservationHistory(const FeatureSpec& spec)
    : observed_(spec.observed),
      taps_(spec.taps),
      skip_(spec.skip),
      length_(spec.history_length()),
      buffer_(static_cast<std::size_t>(length_) * spec.observed.size(), 0.0) {}

void ObservationHistory::fill(std::span<const double> state) noexcept {
  for (int j = 0; j < length_; ++j) {
    newest_ = j;
    push_at(newest_, state);
  }
  newest_ = 0;
}

void ObservationHistory::push(std::span<const double> state) noexcept {
  newest_ = newest_ + 1 == length_ ? 0 : newest_ + 1;
  push_at(newest_, state);
}

void ObservationHistory::push_at(int slot, std::span<const double> state) noexcept {
  const std::size_t n = observed_.size();
  for (std::size_t q = 0; q < n; ++q) {
    buffer_[static_cast<std::size_t>(slot) * n + q] = state[static_cast<std::size_t>(observed_[q])];
  }
}

void ObservationHistory::linear(std::span<double> lin) const noexcept {
  const std::size_t n = observed_.size();
  const double* buffer = buffer_.data();
  double* out = lin.data();
  for (int j = 0; j < taps_; ++j) {
    // j * skip_ < length_, so one wrap suffices (no division in the hot loop).
    int slot = newest_ - j * skip_;
    if (slot < 0) slot += length_;
    const double* src = buffer + static_cast<std::size_t>(slot) * n;
    for (std::size_t q = 0; q < n; ++q) out[q] = src[q];
    out += n;
  }
}

}  // namespace ngrc
