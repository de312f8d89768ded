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
// design matrix: PivotedQr (pivoted_qr.hpp) for up to PivotedQr::kMaxCols
// features, Eigen's ColPivHouseholderQR for more. Its numerical rank and the
// 1-norm condition number of its R factor are reported; for alpha = 0 a
// rank-deficient design is the status rank_deficient and no weights are
// returned.
//
// Large designs (fit_ridge_blocked): the rows of the stacked design are
// streamed in blocks through a blocked (unpivoted) Householder QR, each block
// stacked under the R of the rows before it, so the fit holds one block and R
// (n x n) beside the caller's features, never a copy of the design. A tall
// design is cut into up to 4 chunks of rows, streamed on their own (and on
// threads, set_fit_threads) and merged two by two, R of [R_a; R_b] (TSQR);
// the cut depends on the size only, so every thread count gives the same
// bits. The pivoted QR then factors only R: R P = Q2 R2 makes A P = (Q Q2) R2
// the pivoted QR of A, so rank and condition are read as for the small fit.
//
// A rank-deficient design with at least as many samples as features has
// collinear features: some column of O^T is a linear combination of others in
// every sample, e.g. with taps over x and y of the Henon map, y_i = b x_{i-1}
// makes column y equal to b times column x[-1]. collinear_features() finds
// those relations from the null space of the column-scaled design.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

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

/// A linear relation among the features that holds in every sample, to
/// rounding: feature `feature` = sum of coefficient * feature j over `terms`.
/// No terms: the feature is zero in every sample.
struct FeatureRelation {
  int feature = 0;
  std::vector<std::pair<int, double>> terms;  ///< (feature index, coefficient)
  /// "y = 0.3 * x[-1]", with `names` the feature names (index j if absent).
  [[nodiscard]] std::string describe(const std::vector<std::string>& names) const;
};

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
  /// rank_deficient with samples >= features: the collinear features
  /// (collinear_features), one relation per missing rank. Empty when there are
  /// fewer samples than features (then more samples are the remedy).
  std::vector<FeatureRelation> relations;
  [[nodiscard]] bool ok() const { return status == FitStatus::ok; }
  /// One line, e.g. "ok: rank 7/7, cond 3.1e+02, alpha 0, rmse 1.2e-16".
  [[nodiscard]] std::string brief_report() const;
};

/// Designs of at least this many values (features.size(), n x M) are fitted
/// by fit_ridge_blocked: once the design leaves the caches the unblocked
/// pivoted QR runs at a fraction of the blocked one's speed. The paper's
/// fits (n = 7) stay far below it.
inline constexpr Eigen::Index kBlockedFitValues = Eigen::Index{1} << 20;

/// The ridge fit of `targets` (d_out x M) on `features` (n x M). Throws
/// InputError for a negative or non-finite alpha or mismatched sizes. At
/// kBlockedFitValues or more it is fit_ridge_blocked.
[[nodiscard]] RidgeFit fit_ridge(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets,
                                 double alpha);

/// fit_ridge's storage, kept from one fit to the next. A Trainer or a sweep
/// fits design after design of one shape; after the first, a fit of the same
/// shape allocates nothing but what a rank-deficient fit's relations need
/// (the QR, the condition number, the solve and the training RMSE reuse the
/// workspace, the weights reuse the storage of fit.weights). fit() is
/// fit_ridge, bit for bit, with the same errors; designs of
/// kBlockedFitValues values or more go to fit_ridge_blocked as there.
class RidgeWorkspace {
 public:
  RidgeWorkspace();
  RidgeWorkspace(RidgeWorkspace&&) noexcept;
  RidgeWorkspace& operator=(RidgeWorkspace&&) noexcept;
  RidgeWorkspace(const RidgeWorkspace&) = delete;
  RidgeWorkspace& operator=(const RidgeWorkspace&) = delete;
  ~RidgeWorkspace();

  /// fit = fit_ridge(features, targets, alpha), every field set.
  void fit(const Eigen::MatrixXd& features, const Eigen::MatrixXd& targets, double alpha,
           RidgeFit& fit);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The same fit for large designs (see the top of this file): the stacked
/// design cut into blocked_fit_chunks chunks of rows, each streamed in blocks
/// of `block_rows` rows (0: max(4 n, 1024)) through a blocked Householder QR,
/// the chunks' R merged, then the pivoted QR of R. Extra memory: one
/// (n + block_rows) x (n + d_out) block per thread and 2 n x (n + d_out)
/// per chunk, no copy of the design.
/// The weights agree with fit_ridge's to rounding times the condition
/// number; rank, condition number and relations are computed as there.
[[nodiscard]] RidgeFit fit_ridge_blocked(const Eigen::MatrixXd& features,
                                         const Eigen::MatrixXd& targets, double alpha,
                                         Eigen::Index block_rows = 0);

/// The number of chunks into which fit_ridge_blocked and design_r_factor cut
/// the `rows` rows of a stacked design with `features` columns: 4 from 32 n
/// rows, 2 from 16 n, else 1. Each chunk is streamed on its own (on its own
/// thread where fit_threads() > 1), and their R factors are merged in a fixed
/// binary tree, so the chunks, not the threads, decide the rounding.
[[nodiscard]] Eigen::Index blocked_fit_chunks(Eigen::Index rows, Eigen::Index features) noexcept;

/// The threads a blocked fit may use for its chunks (blocked_fit_chunks):
/// 1 at start; 0 means std::thread::hardware_concurrency(). For the whole
/// process, like Eigen::setNbThreads; it changes the speed only, never a bit
/// of a result. Throws InputError for a negative count.
void set_fit_threads(int threads);
[[nodiscard]] int fit_threads() noexcept;

/// The triangular factor R (n x n, upper) of a design, O^T = Q R (features
/// n x M), without a copy of the design: its rows streamed through the
/// blocked Householder QR of fit_ridge_blocked, chunks and threads included
/// (extra memory O(n^2 + n max(4n, 1024)) per thread). R^T R = O O^T, so R
/// serves wherever the Gram matrix would, with the design's condition number
/// rather than its square.
[[nodiscard]] Eigen::MatrixXd design_r_factor(const Eigen::MatrixXd& features);

/// RMSE of W O against Y over all samples and outputs:
/// sqrt( sum (W O - Y)^2 / (d_out M) ).
[[nodiscard]] double prediction_rmse(const Eigen::MatrixXd& weights,
                                     const Eigen::MatrixXd& features,
                                     const Eigen::MatrixXd& targets);

/// The relations behind a rank gap of `gap` in the design O^T (features is
/// n x M). Each column of O^T is scaled to unit norm (a zero column stays
/// zero); the right singular vectors of the `gap` smallest singular values
/// span the null space N. N^T is brought to reduced row echelon form with the
/// pivots taken in feature order, so every relation expresses its earliest
/// feature through later ones ("y = 0.3 * x[-1]", not "x[-1] = 3.33 * y"), and
/// entries below 1e-8 (relative, in the scaled columns) are dropped.
[[nodiscard]] std::vector<FeatureRelation> collinear_features(const Eigen::MatrixXd& features,
                                                              int gap);

/// One-step prediction error relative to the spread of the data: per output
/// q, NRMSE_q = RMSE_q / std_q with std_q the (population) standard deviation
/// of target q over the samples, and pooled = sqrt(sum (W O - Y)^2 / sum
/// (Y - mean)^2) over all outputs. A target of zero spread gives 0 if it is
/// predicted exactly, else inf. rmse is prediction_rmse's value, bit for bit.
/// Up to PivotedQr::kMaxCols features every sum runs in one fixed order, the
/// same bits on every instruction set.
struct PredictionNrmse {
  std::vector<double> per_output;
  double pooled = 0.0;
  double rmse = 0.0;  ///< sqrt(sum (W O - Y)^2 / (d_out M))
};
[[nodiscard]] PredictionNrmse prediction_nrmse(const Eigen::MatrixXd& weights,
                                               const Eigen::MatrixXd& features,
                                               const Eigen::MatrixXd& targets);

/// The residual, mean and spread prediction_nrmse computes, kept from one
/// call to the next (each reused when it has the shape already).
struct NrmseStorage {
  Eigen::MatrixXd residual;
  Eigen::VectorXd mean;
  Eigen::MatrixXd spread;
};

/// prediction_nrmse(weights, features, targets) into `out`, bit for bit, on
/// kept storage: with `storage` and out.per_output's capacity warm, no
/// allocation.
void prediction_nrmse(const Eigen::MatrixXd& weights, const Eigen::MatrixXd& features,
                      const Eigen::MatrixXd& targets, NrmseStorage& storage, PredictionNrmse& out);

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

/// The training side of select_alpha, factored once and searched for any
/// number of test sets and search options: the readings of one dataset
/// (other test targets, another grid) share the QR and the SVD.
/// factor.search(test_features, test_targets, options) is select_alpha on
/// the factor's training data, bit for bit. The factor refers to
/// train_features and train_targets, which must outlive it (temporaries are
/// refused at compile time). Throws InputError when the features and targets
/// have different sample counts; empty or non-finite training data are
/// factored as nothing, and every search then returns select_alpha's answer
/// for them (fit_ridge's status, a NaN test RMSE). A moved-from factor may
/// only be assigned to or destroyed.
class AlphaSearchFactor {
 public:
  AlphaSearchFactor(const Eigen::MatrixXd& train_features, const Eigen::MatrixXd& train_targets);
  AlphaSearchFactor(const Eigen::MatrixXd&& train_features,
                    const Eigen::MatrixXd& train_targets) = delete;
  AlphaSearchFactor(const Eigen::MatrixXd& train_features,
                    const Eigen::MatrixXd&& train_targets) = delete;
  AlphaSearchFactor(AlphaSearchFactor&&) noexcept;
  AlphaSearchFactor& operator=(AlphaSearchFactor&&) noexcept;
  AlphaSearchFactor(const AlphaSearchFactor&) = delete;
  AlphaSearchFactor& operator=(const AlphaSearchFactor&) = delete;
  ~AlphaSearchFactor();

  /// The test side of searches on one set of test features: O_test^T V
  /// scaled by U^T Y^T and its QR (select_alpha). Searches for several
  /// test targets on the same test features (Fig. 3's clean-test and
  /// coarse-grid readings) share it. It refers to this factor and to
  /// test_features, which must outlive it; a moved-from one may only be
  /// assigned to or destroyed.
  class Projection {
   public:
    Projection(Projection&&) noexcept;
    Projection& operator=(Projection&&) noexcept;
    Projection(const Projection&) = delete;
    Projection& operator=(const Projection&) = delete;
    ~Projection();

   private:
    friend class AlphaSearchFactor;
    struct Impl;
    explicit Projection(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
  };

  /// Throws InputError when test_features has another row count than the
  /// training features, or no column.
  [[nodiscard]] Projection project(const Eigen::MatrixXd& test_features) const;
  Projection project(const Eigen::MatrixXd&& test_features) const = delete;

  /// select_alpha(train_features, train_targets, test_features,
  /// test_targets, options) on the stored factorisation.
  [[nodiscard]] AlphaSearchResult search(const Eigen::MatrixXd& test_features,
                                         const Eigen::MatrixXd& test_targets,
                                         const AlphaSearchOptions& options = {}) const;
  /// The same search on a projection of its test features, bit for bit.
  /// Throws std::invalid_argument for a projection made by another factor.
  [[nodiscard]] AlphaSearchResult search(const Projection& test,
                                         const Eigen::MatrixXd& test_targets,
                                         const AlphaSearchOptions& options = {}) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Selects alpha in [0, alpha_max] minimising the held-out RMSE.
///
/// Search: one factorisation serves every candidate and the returned fit:
/// the rank-revealing QR of fit_ridge at alpha = 0, O_train^T P = Q R, and
/// the SVD of its small factor, R P^T = U_r S V^T, so that O_train^T =
/// (Q U_r) S V^T and W(alpha)^T = V diag(s / (s^2 + alpha)) U^T Y^T. The test
/// set is projected once (X_test^T V, then a QR of it scaled by U^T Y^T), so
/// a candidate costs O(r^2). With fewer samples than features (M < n) the
/// SVD is that of R P^T padded with zero rows, its M leading triplets kept.
/// Up to PivotedQr::kMaxCols features the SVD is SmallSvd and every sum runs
/// in one fixed order (the test set's QR is a PivotedQr), so alpha and the
/// weights do not depend on the instruction set (NGRC_ARCH) either.
/// The candidates are alpha = 0 (when the design
/// has full rank), then a log grid 10^log10_alpha_min ... alpha_max with
/// points_per_decade per decade (computed once per thread and grid). The best
/// grid point is then refined by golden-section search in log10(alpha)
/// between its neighbours. On exact ties the smallest alpha wins, so a flat
/// RMSE gives the least regularised model. Steps that cannot change the
/// answer are skipped: the rest of the grid once the RMSE reaches its floor
/// (the part of the test targets no filter reaches), and the refinement once
/// its bracket is a single double.
///
/// The returned fit: at alpha = 0, fit_ridge's (the same QR, bit for bit); at
/// alpha > 0 the weights from the SVD, the rank of the stacked design by
/// fit_ridge's threshold on its singular values sqrt(s_i^2 + alpha), and as
/// condition number its kappa_2 = sigma_max / sigma_min (fit_ridge reports
/// kappa_1(R), within a factor n_features of it). A design of at least
/// kBlockedFitValues values takes fit_ridge's blocked path: its rows are
/// streamed into R (no copy of the design), R's pivoted QR stands for the
/// design's, and the alpha = 0 fit is fit_ridge_blocked's, bit for bit.
/// Several searches on one training set: AlphaSearchFactor.
[[nodiscard]] AlphaSearchResult select_alpha(const Eigen::MatrixXd& train_features,
                                             const Eigen::MatrixXd& train_targets,
                                             const Eigen::MatrixXd& test_features,
                                             const Eigen::MatrixXd& test_targets,
                                             const AlphaSearchOptions& options = {});

}  // namespace ngrc
