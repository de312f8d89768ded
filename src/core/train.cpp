#include "ngrc/core/train.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>

#include "ngrc/core/error.hpp"

namespace ngrc {

std::string TrainResult::brief_report() const {
  switch (status) {
    case TrainStatus::ok:
      return fmt::format(
          "trained: {}{}{}{}", fit.brief_report(),
          test_rmse ? fmt::format(", test rmse {:.3g}", *test_rmse) : "",
          train_nrmse ? fmt::format(", train nrmse {:.3g}", train_nrmse->pooled) : "",
          test_nrmse ? fmt::format(", test nrmse {:.3g}", test_nrmse->pooled) : "");
    case TrainStatus::rank_deficient: {
      const auto features = data.train.features.rows();
      if (!collinear.empty()) {
        // Structural: more samples would not help, the columns are dependent
        // in every sample.
        return fmt::format(
            "training failed: the design matrix has rank {} but there are {} features, because "
            "features are collinear in every sample: {}; drop one feature of each relation "
            "(e.g. observe fewer components or use fewer taps) or use alpha > 0",
            fit.rank, features, fmt::join(collinear, "; "));
      }
      return fmt::format(
          "training failed: the design matrix has rank {} but there are {} features and only {} "
          "training points; use at least {} points or alpha > 0",
          fit.rank, features, data.train.size(), features);
    }
    case TrainStatus::non_finite: return "training failed: the data contain NaN or inf";
    case TrainStatus::escaped:
      return fmt::format(
          "training failed: {} trajectories escaped the sampling region{}", data.restarts,
          data.segments.empty() ? ""
                                : " (segments: every escape that added no sample counts toward "
                                  "max_restarts)");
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
  if (!std::isfinite(nrmse_warning) || !(nrmse_warning > 0.0)) {
    throw InputError(fmt::format("nrmse_warning must be finite and > 0, got {}", nrmse_warning));
  }
}

double nrmse_warning_bound(const TrainOptions& options, const Eigen::MatrixXd& targets) {
  double noise = 0.0;
  const auto& sigma = options.data.noise_sigma;
  if (!sigma.empty() && targets.size() > 0) {
    const Eigen::VectorXd mean = targets.rowwise().mean();
    const double spread = (targets.colwise() - mean).squaredNorm();
    double noise2 = 0.0;
    for (std::size_t q = 0; q < options.features.outputs.size(); ++q) {
      const auto k = static_cast<std::size_t>(options.features.outputs[q]);
      if (k < sigma.size()) noise2 += static_cast<double>(targets.cols()) * sigma[k] * sigma[k];
    }
    noise = spread > 0.0 ? std::sqrt(noise2 / spread) : 0.0;
  }
  const double n = options.features.total_dim();
  const double growth = std::sqrt(1.0 + n / std::max(1, options.data.train_points));
  return std::max(options.nrmse_warning, 3.0 * growth * noise);
}

FeatureSpec default_feature_spec(const Plant& plant) {
  FeatureSpec spec;
  spec.state_dim = plant.state_dim();
  spec.control_dim = plant.control_dim();
  spec.state_names = plant.state_names();
  spec.observed.clear();
  for (int k = 0; k < plant.state_dim(); ++k) spec.observed.push_back(k);
  spec.outputs.clear();
  for (int k = 0; k < plant.control_dim() && k < plant.state_dim(); ++k) spec.outputs.push_back(k);
  // A plant without controls can only be forecast: predict every component.
  if (plant.control_dim() == 0) spec.outputs = spec.observed;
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
    case FitStatus::rank_deficient: {
      result.status = TrainStatus::rank_deficient;
      const auto names = options.features.feature_names(plant.state_names());
      for (const auto& rel : result.fit.relations) result.collinear.push_back(rel.describe(names));
      return result;
    }
    case FitStatus::non_finite:
    case FitStatus::no_data: result.status = TrainStatus::non_finite; return result;
  }
  if (test.size() > 0)
    result.test_rmse = prediction_rmse(result.fit.weights, test.features, test.targets);
  result.train_nrmse = prediction_nrmse(result.fit.weights, train.features, train.targets);
  if (test.size() > 0)
    result.test_nrmse = prediction_nrmse(result.fit.weights, test.features, test.targets);
  {
    const bool held_out = result.test_nrmse.has_value();
    const double score = held_out ? result.test_nrmse->pooled : result.train_nrmse->pooled;
    const double bound = nrmse_warning_bound(options, held_out ? test.targets : train.targets);
    if (!(score <= bound)) {
      result.warning = fmt::format(
          "the {} one-step NRMSE is {:.3g}, above {:.3g}: the features do not represent the "
          "system (a term of the map is missing from the features?)",
          held_out ? "held-out" : "training", score, bound);
    }
  }

  TrainingInfo info;
  info.plant = plant.spec();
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
  info.train_nrmse = result.train_nrmse->pooled;
  if (result.test_nrmse) info.test_nrmse = result.test_nrmse->pooled;
  result.model.emplace(options.features, result.fit.weights,
                       options.features.feature_names(plant.state_names()), std::move(info));
  return result;
}

}  // namespace ngrc
