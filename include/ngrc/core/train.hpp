// Training a model end to end: generate data from a plant (Sec. VI A), fit the
// ridge weights (Appendix) with a fixed alpha or one selected on the test set,
// and wrap them with the spec into a Model (Eq. 14-15).
//
// Model quality: the one-step NRMSE (ridge.hpp, prediction_nrmse) on the
// training and the held-out samples. The features fail to represent the
// system (e.g. the Lozi map's |x| with monomials only) when the held-out
// pooled NRMSE exceeds
//
//     bound = max( nrmse_warning,  sqrt(SSR_noise / sum_q,j (Y_qj - mean_q)^2) ),
//
// where SSR_noise is what the process noise alone can give the sum of squared
// held-out residuals, up to a false-alarm probability kWarningFalseAlarm
// (0 without noise). Its derivation: with exact features and a least-squares
// fit, the training targets are Y = W O + d and the held-out ones Y_t = W O_t
// + d_t, with d of output q i.i.d. N(0, sigma_d,q^2) and independent of the
// sample's own features. The fitted weights miss W by delta = d O^T G^-1 (G =
// O O^T, the training Gram matrix), so the held-out residuals d_t - delta O_t
// of output q are, given the designs, Gaussian with covariance sigma_d,q^2
// (I + O_t^T G^-1 O_t). Hence SSR_q / sigma_d,q^2 = sum_j a_j z_j^2 with z_j
// i.i.d. N(0, 1) and a_j = 1 + nu_j, nu_j the eigenvalues of O_t^T G^-1 O_t
// (those of G^-1 O_t O_t^T and zeros). Laurent & Massart (2000, Lemma 1)
// bound such a sum for b = (sigma_d,q^2 a_j over q, j):
//
//     P( SSR > sum b + 2 |b|_2 sqrt(x) + 2 |b|_inf x ) <= e^-x,
//
// and x = ln(1 / kWarningFalseAlarm) gives SSR_noise. The nu_j carry the
// design: with M_train close to the n features G is nearly singular and the
// noise alone moves the weights far (the held-out error grows as n / (M_train
// - n) on average, with heavy tails), which a bound from n and M_train alone
// cannot follow. Ridge (alpha > 0) shrinks the noise's part of delta (its
// covariance is below the least-squares one), so the bound still holds for
// it; the ridge's own bias alpha W is not in it. The samples of one
// trajectory are not independent of the earlier noise, so "given the
// designs" is a first-order statement. The nu_j come from the training
// design's R factor (design_r_factor, streamed, no copy of the design) and
// its column-pivoted QR; G itself is never formed. A rank-deficient design
// (fewer points than features, or collinear ones) bounds nothing: no warning
// then under noise. Without held-out samples the training
// NRMSE is tested with a_j = 1 for every training sample (the residuals
// (I - H) d have covariance below sigma_d^2 I): the training NRMSE
// underestimates the held-out error, so exceeding the bound is conclusive,
// staying below it is not. The default nrmse_warning = 1e-2 is twelve orders
// above rounding (an exact model scores ~1e-15) and well below a missing term
// (Lozi with monomials: ~0.1).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/model.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/ridge.hpp"
#include "ngrc/core/training_data.hpp"

namespace ngrc {

struct TrainOptions {
  FeatureSpec features;             ///< the NG-RC features (default: the paper's)
  TrainingDataOptions data;         ///< M_train, M_test, sigma_u, noise
  double alpha = 0.0;               ///< ridge parameter when !auto_alpha
  bool auto_alpha = false;          ///< select alpha on the test set (needs test_points > 0)
  AlphaSearchOptions alpha_search;  ///< how alpha is searched
  std::uint64_t seed = 1;           ///< seeds the data generator
  double nrmse_warning = 1e-2;      ///< quality warning threshold (see the top of this file)
  /// Throws InputError naming the offending field.
  void validate(const Plant& plant) const;
};

enum class TrainStatus {
  ok,
  rank_deficient,  ///< the training design matrix is rank deficient at alpha = 0
  non_finite,      ///< the data contain NaN or inf
  escaped,         ///< every trajectory escaped the sampling region (max_restarts)
};
template <>
struct EnumNames<TrainStatus> {
  static constexpr std::array<std::pair<TrainStatus, std::string_view>, 4> list{
      {{TrainStatus::ok, "ok"},
       {TrainStatus::rank_deficient, "rank_deficient"},
       {TrainStatus::non_finite, "non_finite"},
       {TrainStatus::escaped, "escaped"}}};
};
/// enum_name(status).
[[nodiscard]] inline std::string_view to_string(TrainStatus status) {
  return enum_name(status);
}

struct TrainResult {
  TrainStatus status = TrainStatus::ok;
  std::optional<Model> model;  ///< present iff status == ok
  RidgeFit fit;
  TrainingData data;
  std::optional<double> test_rmse;             ///< when test_points > 0
  std::optional<PredictionNrmse> train_nrmse;  ///< when the fit is ok
  std::optional<PredictionNrmse> test_nrmse;   ///< when the fit is ok and test_points > 0
  /// rank_deficient: the collinear features, one relation each ("y = 0.3 *
  /// x[-1]"), named with the spec's feature names; empty when there are fewer
  /// training points than features.
  std::vector<std::string> collinear;
  /// The quality warning (see the top of this file), once, without "warning:".
  std::optional<std::string> warning;
  [[nodiscard]] bool ok() const { return status == TrainStatus::ok; }
  /// A one-line description of the outcome.
  [[nodiscard]] std::string brief_report() const;
};

/// The false-alarm probability of the quality warning under process noise
/// (see the top of this file), per trained model.
inline constexpr double kWarningFalseAlarm = 1e-6;

/// The pooled NRMSE above which the features count as not representing the
/// system (see the top of this file), for the model fitted on data.train and
/// scored on data.test (on data.train when there is no test sample).
[[nodiscard]] double nrmse_warning_bound(const TrainOptions& options, const TrainingData& data);

/// The features spec the paper uses for `plant`: all state components
/// observed, component 0 predicted, k = 1, order {2}, c = 1. For a plant with
/// several controls, one output per control (components 0 .. d_u - 1); for a
/// plant without controls (only forecast), every component.
[[nodiscard]] FeatureSpec default_feature_spec(const Plant& plant);

[[nodiscard]] TrainResult train_model(const Plant& plant, const TrainOptions& options);

/// train_model for many seeds with one set of options (the cells and trials
/// of a sweep): the checks, the feature builder, the feature names and the
/// plant's description are made once, and each model is trained in the
/// buffers of the previous one (TrainingDataGenerator). train(seed) gives
/// exactly what train_model(plant, options with .seed = seed) gives
/// (train_model is this class, used once). Once warm it allocates nothing:
/// the fit (RidgeWorkspace), the NRMSEs (NrmseStorage), the training info and
/// the previous result's model (Model::set_training) reuse their storage.
/// What still allocates: datasets of a new shape (segments under the
/// `segment` escape rule), a model moved out of the result, the warning
/// bound under process noise with held-out samples, and auto alpha.
/// Holds `plant` by reference; one per thread.
class Trainer {
 public:
  /// Throws InputError as train_model (options.seed is not used).
  Trainer(const Plant& plant, const TrainOptions& options);
  /// Trains the model of `seed`; the result stays valid until the next call
  /// (move the model out of it to keep it).
  TrainResult& train(std::uint64_t seed);
  [[nodiscard]] TrainResult& result() { return result_; }

 private:
  const Plant& plant_;
  TrainOptions options_;
  FeatureSpec named_;               // the spec with the plant's state names
  std::vector<std::string> names_;  // the model's feature names
  PlantSpec plant_spec_;            // TrainingInfo::plant
  TrainingDataGenerator generator_;
  // What train() reuses from one model to the next, so that a training
  // allocates nothing once warm: the fits' and the NRMSEs' storage, the
  // training info, and the previous result's weights, model and NRMSEs
  // (taken out of the result when a train starts, given back when it
  // succeeds).
  RidgeWorkspace ridge_;
  Eigen::MatrixXd spare_weights_;
  NrmseStorage train_nrmse_storage_;
  NrmseStorage test_nrmse_storage_;
  TrainingInfo info_;
  std::optional<Model> spare_model_;
  PredictionNrmse spare_train_nrmse_;
  PredictionNrmse spare_test_nrmse_;
  TrainResult result_;
};

// ---- Training from measured data (trajectory.hpp) ---------------------------
//
// The same fit as train_model, on recorded segments instead of simulated
// ones: the samples of all segments, in order (dataset_from_segments: taps
// never cross a segment boundary), are split into the first M_train
// (training) and the next M_test (held-out) ones; alpha is fixed or selected
// on the held-out samples; the NRMSEs and the quality warning are those of
// train_model (the noise term of the bound is 0: the data's noise is unknown).

struct DataTrainOptions {
  /// The features: state_dim, control_dim, state_names, observed and outputs
  /// as ColumnMapping::apply gives them.
  FeatureSpec features;
  int train_points = 0;  ///< M_train; 0: every sample that is not held out
  int test_points = 0;   ///< M_test
  double alpha = 0.0;    ///< ridge parameter when !auto_alpha
  bool auto_alpha = false;
  AlphaSearchOptions alpha_search;
  double nrmse_warning = 1e-2;
  /// Where the segments came from: recorded in the model (TrainingInfo::data)
  /// and named in errors.
  DataSource source;
  /// Throws InputError naming the field.
  void validate() const;
};

/// Trains on recorded segments. Throws InputError, naming the files and the
/// counts, when the segments give no sample, fewer than M_train + M_test, or
/// (alpha 0, not auto) fewer training samples than features; a fit that
/// fails numerically is a status, as for train_model. TrainResult::data holds
/// the segments and the split; the model's info records `source`, and no
/// plant.
[[nodiscard]] TrainResult train_from_segments(std::vector<TrainingSegment> segments,
                                              const DataTrainOptions& options);

}  // namespace ngrc
