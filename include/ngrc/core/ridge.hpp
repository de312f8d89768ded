// Ridge (Tikhonov) regression for the NG-RC output weights (Appendix):
//
//     W = Y O^T (O O^T + alpha I)^{-1},      alpha >= 0,
//
// with O the feature matrix (one column per sample) and Y the targets (one
// column per sample). The explicit inverse is never formed. W solves the
// least-squares problem
//
//     min_W || [O^T; sqrt(alpha) I] W^T - [Y^T; 0] ||_F,
//
// which is solved by a column-pivoting Householder QR of the (stacked)
// design matrix. Its numerical rank and the 1-norm condition number of its R
// factor are reported; for alpha = 0 a rank-deficient design is the status
// rank_deficient and no weights are returned.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <string_view>
#include <utility>

#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/fields.hpp"

namespace ngrc {

enum class FitStatus {
  ok,              ///< weights are valid
  rank_deficient,  ///< alpha = 0 and the design matrix has rank < #features
  non_finite,      ///< the features or targets contain NaN or inf
  no_data,         ///< no training samples
};
template <>
struct EnumNames<FitStatus> {
  static constexpr std::array<std::pair<FitStatus, std::string_view>, 4> list{
      {{FitStatus::ok, "ok"},
       {FitStatus::rank_deficient, "rank_deficient"},
       {FitStatus::non_finite, "non_finite"},
       {FitStatus::no_data, "no_data"}}};
};
/// enum_name(status).
[[nodiscard]] inline std::string_view to_string(FitStatus status) {
  return enum_name(status);
}

struct RidgeFit {
  FitStatus status = FitStatus::no_data;
  Eigen::MatrixXd weights;  ///< d_out x n_features; empty unless status == ok
  int rank = 0;             ///< numerical rank of the (stacked) design matrix
  /// kappa_1(R) of the design's QR factor (inf if rank deficient); within a
  /// factor n_features of the 2-norm condition number sigma_max / sigma_min.
  double condition_number = 0.0;
  double alpha = 0.0;
  int samples = 0;
  double train_rmse = 0.0;  ///< RMSE of W O against Y on the training samples
  [[nodiscard]] bool ok() const { return status == FitStatus::ok; }
  /// One line, e.g. "ok: rank 7/7, cond 3.1e+02, alpha 0, rmse 1.2e-16".
  [[nodiscard]] std::string brief_report() const;
};

/// The ridge fit of `targets` (d_out x M) on `features` (n x M). Throws
/// InputError for a negative or non-finite alpha or mismatched sizes.
[[nodiscard]] RidgeFit fit_ridge(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets,
                                 double alpha);

/// RMSE of W O against Y over all samples and outputs:
/// sqrt( sum (W O - Y)^2 / (d_out M) ).
[[nodiscard]] double prediction_rmse(const Eigen::MatrixXd& weights,
                                     const Eigen::MatrixXd& features,
                                     const Eigen::MatrixXd& targets);

/// Caps of AlphaSearchOptions: the grid has points_per_decade per decade over
/// at most 300 decades, and each refinement step is one solve.
inline constexpr int kMaxPointsPerDecade = 1000;
inline constexpr int kMaxRefineIterations = 1000;

/// How alpha is searched on [alpha_min_search, alpha_max] (see select_alpha).
struct AlphaSearchOptions {
  double alpha_max = 1.0;          ///< upper end of the search interval
  double log10_alpha_min = -16.0;  ///< smallest non-zero grid value, 10^this
  int points_per_decade = 4;       ///< log-spaced grid density
  int refine_iterations = 40;      ///< golden-section steps in log10(alpha)
  bool include_zero = true;        ///< also try alpha = 0 (if full rank)
  template <class V>
  void visit_fields(V& v) {
    v("alpha_max", alpha_max, kPositive, "upper end of the alpha interval");
    v("log10_alpha_min", log10_alpha_min, Limits{-300, 0}, "smallest non-zero alpha, 10^this");
    v("points_per_decade", points_per_decade, Limits{1, kMaxPointsPerDecade}, "log grid density");
    v("refine_iterations", refine_iterations, Limits{0, kMaxRefineIterations},
      "golden-section steps");
    v("include_zero", include_zero, kAny, "also try alpha = 0");
  }
  /// Throws InputError naming the field.
  void validate() const;
};

struct AlphaSearchResult {
  double alpha = 0.0;      ///< the selected alpha
  double test_rmse = 0.0;  ///< held-out RMSE at that alpha
  RidgeFit fit;            ///< the fit at that alpha
};

/// Selects alpha in [0, alpha_max] minimising the held-out RMSE.
///
/// Search: the thin SVD O_train^T = U S V^T makes every candidate cheap,
/// W(alpha)^T = V diag(s / (s^2 + alpha)) U^T Y^T. The candidates are alpha = 0
/// (when the design has full rank), then a log grid 10^log10_alpha_min ...
/// alpha_max with points_per_decade per decade. The best grid point is then
/// refined by golden-section search in log10(alpha) between its neighbours.
/// On exact ties the smallest alpha wins, so a flat RMSE gives the least
/// regularised model. The returned fit is recomputed with fit_ridge().
[[nodiscard]] AlphaSearchResult select_alpha(const Eigen::MatrixXd& train_features,
                                             const Eigen::MatrixXd& train_targets,
                                             const Eigen::MatrixXd& test_features,
                                             const Eigen::MatrixXd& test_targets,
                                             const AlphaSearchOptions& options = {});

}  // namespace ngrc
