// The NG-RC feature vector (Sec. III, Eq. 11-13), with user terms:
//
//     O_total,i = u_i (+) c (+) O_lin,i (+) O_nonlin,i (+) O_terms,i,
//     O_X,i     =       c (+) O_lin,i (+) O_nonlin,i (+) O_terms,i
//
//  - u_i enters linearly only, so the model keeps the Brunovsky form of
//    Eq. 14:  Y_hat[i+1] = W_X O_X,i + W_u u_i.
//  - O_lin,i = X_i (+) X_{i-s} (+) ... (+) X_{i-(k-1)s}: the observed
//    components with k time-delay taps of skip s (the paper: k = 1).
//  - O_nonlin,i: for each order p in `orders`, the unique monomials of degree
//    p of O_lin,i, in lexicographic order of their index tuples
//    (i_1 <= i_2 <= ... <= i_p): x^2, x*y, y^2 for the paper's case. No
//    orders: no monomials.
//  - O_terms,i: user terms, expressions of the observed components (e.g.
//    abs(x) for the Lozi map, sin(x) for Ikeda), each evaluated at every tap:
//    term-major, then taps: abs(x), abs(x)[-s], ..., sin(x), sin(x)[-s], ...
//    A term is a function of one tap's observation, so W_X O_X stays a linear
//    combination of fixed functions of the past and u stays linear.
//
// With `increment` the model predicts dY_i = Y[i+1] - Y[i] (the NG-RC of
// Gauthier et al. 2021) instead of Y[i+1]; the features are the same.
//
// The observed components X (inputs) and the predicted and controlled
// components Y (outputs) are chosen separately by index into the plant state.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "ngrc/core/expression.hpp"
#include "ngrc/core/fields.hpp"

namespace ngrc {

/// Caps of FeatureSpec (validate): the delay line holds at most
/// kMaxFeatureHistory observations, O_total at most kMaxFeatures entries.
inline constexpr int kMaxFeatureHistory = 1'000'000;
inline constexpr int kMaxFeatures = 100'000;
inline constexpr int kMaxMonomialOrder = 8;

struct FeatureSpec {
  int state_dim = 2;                     ///< d_s: dimension of the plant state
  int control_dim = 1;                   ///< d_u: dimension of u (0: an autonomous model)
  std::vector<std::string> state_names;  ///< the plant's state names (empty: X0, X1, ...)
  std::vector<int> observed{0, 1};       ///< state components in X (inputs)
  std::vector<int> outputs{0};           ///< state components in Y (predicted, controlled)
  int taps = 1;                          ///< k: number of time-delay taps
  int skip = 1;                          ///< s: spacing of the taps in iterations
  std::vector<int> orders{2};            ///< monomial orders of O_nonlin (each >= 2)
  bool constant = true;                  ///< include the constant feature c
  double constant_value = 1.0;           ///< c
  /// User terms: expressions of the observed components (by state name),
  /// evaluated at every tap after the monomials. Need state_names.
  std::vector<std::string> terms;
  bool increment = false;  ///< predict dY = Y[i+1] - Y[i] instead of Y[i+1]

  /// The settings a user chooses; state_dim, control_dim and state_names
  /// come from the plant and are not visited.
  template <class V>
  void visit_fields(V& v) {
    v("observed", observed, kNonNegative, "observed state components (inputs X)");
    v("outputs", outputs, kNonNegative, "predicted and controlled components (Y)");
    v("taps", taps, Limits{1, kMaxFeatureHistory}, "time-delay taps k");
    v("skip", skip, Limits{1, kMaxFeatureHistory}, "tap spacing s");
    v("orders", orders, Limits{2, kMaxMonomialOrder}, "monomial orders of O_nonlin");
    v("constant", constant, kAny, "include the constant feature c");
    v("constant_value", constant_value, kAny, "c");
    v("terms", terms, kAny, "user terms: expressions of the observed components, e.g. abs(x)");
    v("increment", increment, kAny,
      "predict dY = Y[i+1] - Y[i] (the 2021 NG-RC) instead of Y[i+1]");
  }

  /// Throws InputError naming the field and its value; a term that does not
  /// compile is reported as by check_terms(*this, "features: term").
  void validate() const;

  [[nodiscard]] int linear_dim() const { return taps * static_cast<int>(observed.size()); }
  /// Number of monomials (O_nonlin).
  [[nodiscard]] int nonlinear_dim() const;
  /// Number of user-term features: terms x taps.
  [[nodiscard]] int term_dim() const { return static_cast<int>(terms.size()) * taps; }
  /// Dimension of O_X = c (+) O_lin (+) O_nonlin (+) O_terms.
  [[nodiscard]] int state_feature_dim() const {
    return (constant ? 1 : 0) + linear_dim() + nonlinear_dim() + term_dim();
  }
  /// Dimension of O_total = u (+) O_X.
  [[nodiscard]] int total_dim() const { return control_dim + state_feature_dim(); }
  [[nodiscard]] int output_dim() const { return static_cast<int>(outputs.size()); }
  /// Number of past observations the features need: (k - 1) s + 1.
  [[nodiscard]] int history_length() const { return (taps - 1) * skip + 1; }

  /// The names of O_total in order, e.g. u, c, x, y, x^2, x*y, y^2, abs(x).
  /// Delayed components are written x[-s], x[-2s], ... and so are delayed
  /// terms, abs(x)[-s]; with several controls, u1, u2. `names` names the
  /// state components (a component without a name is X<index>).
  [[nodiscard]] std::vector<std::string> feature_names(const std::vector<std::string>& names) const;
  /// feature_names(state_names).
  [[nodiscard]] std::vector<std::string> feature_names() const {
    return feature_names(state_names);
  }

  /// The names of the observed components, in observed order: the variables
  /// of the user terms.
  [[nodiscard]] std::vector<std::string> observed_names() const;

  bool operator==(const FeatureSpec&) const = default;
};

/// Compiles every user term over the observed components. Errors are
/// InputError prefixed with `what` and the term, e.g. for what = "--feature":
///   --feature 'abs(z)': unknown name 'z' at position 5 (observed: x, y)
/// Also refuses an empty or repeated term and terms without state_names.
[[nodiscard]] std::vector<Expression> compile_terms(const FeatureSpec& spec, std::string_view what);

/// The spec as JSON and back (the `features` block of a model file). The
/// parser throws InputError naming the key, prefixed with `where`.
void to_json(nlohmann::json& j, const FeatureSpec& spec);
[[nodiscard]] FeatureSpec feature_spec_from_json(const nlohmann::json& j, const std::string& where);

/// Builds O_X from a linear feature vector. Construction precomputes the
/// monomial index table and compiles the user terms; evaluation does not
/// allocate and is safe to share between threads.
class FeatureBuilder {
 public:
  explicit FeatureBuilder(const FeatureSpec& spec);

  [[nodiscard]] const FeatureSpec& spec() const { return spec_; }

  /// O_X = c (+) lin (+) monomials(lin) (+) terms(lin); `out` has
  /// state_feature_dim() entries.
  void state_features(std::span<const double> lin, std::span<double> out) const noexcept;

  /// The monomials of O_nonlin in order: monomial m is the product of
  /// lin[j] for j in monomial_factors(m).
  [[nodiscard]] int monomial_count() const { return static_cast<int>(offset_.size()) - 1; }
  [[nodiscard]] std::span<const int> monomial_factors(int m) const {
    const auto first = static_cast<std::size_t>(offset_[static_cast<std::size_t>(m)]);
    const auto last = static_cast<std::size_t>(offset_[static_cast<std::size_t>(m) + 1]);
    return std::span<const int>(index_).subspan(first, last - first);
  }

 private:
  FeatureSpec spec_;
  std::vector<Expression> terms_;  // compiled spec_.terms, slots = one tap of lin
  // Monomial m multiplies lin[index_[offset_[m]] ... index_[offset_[m+1]-1]].
  std::vector<int> index_;
  std::vector<int> offset_;
  bool quadratic_only_ = false;  // orders == {2}: a two-operand fast path
};

/// A ring buffer of the last history_length() observed vectors, for running
/// the features along a trajectory without allocation.
class ObservationHistory {
 public:
  explicit ObservationHistory(const FeatureSpec& spec);

  /// Fills the whole history with the observation of `state` (the "hold"
  /// initialisation: the plant is taken to have rested at `state`).
  void fill(std::span<const double> state) noexcept;
  /// Appends the observation of `state` as the newest entry.
  void push(std::span<const double> state) noexcept;
  /// O_lin for the newest entry.
  void linear(std::span<double> lin) const noexcept;

 private:
  void push_at(int slot, std::span<const double> state) noexcept;

  std::vector<int> observed_;
  int taps_;
  int skip_;
  int length_;
  int newest_ = 0;
  std::vector<double> buffer_;  // length_ x observed_, ring
};

}  // namespace ngrc
