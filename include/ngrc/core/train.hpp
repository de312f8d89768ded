// Training a model end to end: generate data from a plant (Sec. VI A), fit the
// ridge weights (Appendix) with a fixed alpha or one selected on the test set,
// and wrap them with the spec into a Model (Eq. 14-15).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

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
  std::optional<double> test_rmse;  ///< when test_points > 0
  [[nodiscard]] bool ok() const { return status == TrainStatus::ok; }
  /// A one-line description of the outcome.
  [[nodiscard]] std::string brief_report() const;
};

/// The features spec the paper uses for `plant`: all state components
/// observed, component 0 predicted, k = 1, order {2}, c = 1. For a plant with
/// several controls, one output per control (components 0 .. d_u - 1).
[[nodiscard]] FeatureSpec default_feature_spec(const Plant& plant);

[[nodiscard]] TrainResult train_model(const Plant& plant, const TrainOptions& options);

}  // namespace ngrc
