#include "ngrc/core/train.hpp"

#include <fmt/format.h>

#include "ngrc/core/error.hpp"

namespace ngrc {

std::string TrainResult::brief_report() const {
  switch (status) {
    case TrainStatus::ok:
      return fmt::format("trained: {}{}", fit.brief_report(),
                         test_rmse ? fmt::format(", test rmse {:.3g}", *test_rmse) : "");
    case TrainStatus::rank_deficient:
      return fmt::format(
          "training failed: the design matrix has rank {} but there are {} features; use more "
          "points or alpha > 0",
          fit.rank, fit.weights.cols() > 0 ? fit.weights.cols() : data.train.features.rows());
    case TrainStatus::non_finite: return "training failed: the data contain NaN or inf";
    case TrainStatus::escaped:
      return fmt::format("training failed: {} trajectories escaped the sampling region",
                         data.restarts);
  }
  return "unknown";
}

void TrainOptions::validate(const Plant& plant) const {
  features.validate();
  data.validate(plant, features);
  if (features.state_dim != plant.state_dim() || features.control_dim != plant.control_dim()) {
    throw InputError(fmt::format(
        "features are for state_dim {} and control_dim {}, but plant '{}' has {} and {}",
        features.state_dim, features.control_dim, plant.name(), plant.state_dim(),
        plant.control_dim()));
  }
  if (auto_alpha) {
    alpha_search.validate();
    if (data.test_points < 1) {
      throw InputError("alpha auto needs test points (M_test >= 1) to select alpha on");
    }
  } else if (!std::isfinite(alpha) || alpha < 0.0) {
    throw InputError(fmt::format("alpha must be finite and >= 0, got {}", alpha));
  }
}

FeatureSpec default_feature_spec(const Plant& plant) {
  FeatureSpec spec;
  spec.state_dim = plant.state_dim();
  spec.control_dim = plant.control_dim();
  spec.observed.clear();
  for (int k = 0; k < plant.state_dim(); ++k) spec.observed.push_back(k);
  spec.outputs.clear();
  for (int k = 0; k < plant.control_dim() && k < plant.state_dim(); ++k) spec.outputs.push_back(k);
  return spec;
}

TrainResult train_model(const Plant& plant, const TrainOptions& options) {
  options.validate(plant);
  TrainResult result;
  Rng rng(options.seed);
  result.data = generate_training_data(plant, options.features, options.data, rng);
  if (!result.data.complete) {
    result.status = TrainStatus::escaped;
    return result;
  }
  const Dataset& train = result.data.train;
  const Dataset& test = result.data.test;
  if (options.auto_alpha) {
    AlphaSearchResult search = select_alpha(train.features, train.targets, test.features,
                                            test.targets, options.alpha_search);
    result.fit = std::move(search.fit);
  } else {
    result.fit = fit_ridge(train.features, train.targets, options.alpha);
  }
  switch (result.fit.status) {
    case FitStatus::ok: break;
    case FitStatus::rank_deficient: result.status = TrainStatus::rank_deficient; return result;
    case FitStatus::non_finite:
    case FitStatus::no_data: result.status = TrainStatus::non_finite; return result;
  }
  if (test.size() > 0)
    result.test_rmse = prediction_rmse(result.fit.weights, test.features, test.targets);

  TrainingInfo info;
  info.plant = std::string(plant.name());
  for (const auto& p : plant.parameters()) info.plant_parameters[p.name] = p.value;
  info.seed = options.seed;
  info.train_points = options.data.train_points;
  info.test_points = options.data.test_points;
  info.sigma_u = options.data.sigma_u;
  info.noise_sigma = options.data.noise_sigma;
  info.alpha = result.fit.alpha;
  info.alpha_mode = options.auto_alpha ? "auto" : "fixed";
  info.rank = result.fit.rank;
  info.condition_number = result.fit.condition_number;
  info.train_rmse = result.fit.train_rmse;
  info.test_rmse = result.test_rmse;
  info.restarts = result.data.restarts;
  result.model.emplace(options.features, result.fit.weights,
                       options.features.feature_names(plant.state_names()), std::move(info));
  return result;
}

}  // namespace ngrc
