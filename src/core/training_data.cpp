#include "ngrc/core/training_data.hpp"

#include <fmt/format.h>
#include <cmath>

#include "ngrc/core/error.hpp"

namespace ngrc {

void TrainingDataOptions::validate(const Plant& plant) const {
  if (train_points < 1 || train_points > kMaxTrainPoints) {
    throw InputError(fmt::format("training: points (M_train) must be in 1..{}, got {}",
                                 kMaxTrainPoints, train_points));
  }
  if (test_points < 0 || test_points > kMaxTestPoints) {
    throw InputError(fmt::format("training: test_points (M_test) must be in 0..{}, got {}",
                                 kMaxTestPoints, test_points));
  }
  if (!std::isfinite(sigma_u) || sigma_u < 0.0) {
    throw InputError(fmt::format("training: sigma_u must be finite and >= 0, got {}", sigma_u));
  }
  if (!noise_sigma.empty() && static_cast<int>(noise_sigma.size()) != plant.state_dim()) {
    throw InputError(
        fmt::format("training: noise needs {} values (one per state component), got {}",
                    plant.state_dim(), noise_sigma.size()));
  }
  for (double s : noise_sigma) {
    if (!std::isfinite(s) || s < 0.0) {
      throw InputError(fmt::format("training: noise sigma must be finite and >= 0, got {}", s));
    }
  }
  if (!(escape_bound > 0.0)) {
    throw InputError(fmt::format("training: escape_bound must be > 0, got {}", escape_bound));
  }
  if (max_restarts < 0 || max_restarts > kMaxRestarts) {
    throw InputError(
        fmt::format("training: max_restarts must be in 0..{}, got {}", kMaxRestarts, max_restarts));
  }
}

void TrainingDataOptions::validate(const Plant& plant, const FeatureSpec& spec) const {
  validate(plant);
  // 64-bit: both counts are capped at 1e7, their sum and the product with the
  // row width are not representable in int.
  const long long samples = static_cast<long long>(train_points) + test_points;
  const long long width =
      static_cast<long long>(spec.total_dim()) + plant.state_dim() + plant.control_dim();
  if (samples * width > kMaxTrainingValues) {
    throw InputError(fmt::format(
        "training: points ({}) + test_points ({}) with {} values per sample need {} values, "
        "more than the {} one dataset may hold",
        train_points, test_points, width, samples * width, kMaxTrainingValues));
  }
}

Dataset dataset_from_trajectory(const FeatureSpec& spec, const Eigen::MatrixXd& states,
                                const Eigen::MatrixXd& controls) {
  spec.validate();
  if (states.cols() != spec.state_dim || controls.cols() != spec.control_dim ||
      states.rows() != controls.rows() + 1) {
    throw InputError(fmt::format(
        "trajectory: expected states N+1 x {} and controls N x {}, got {} x {} and {} x {}",
        spec.state_dim, spec.control_dim, states.rows(), states.cols(), controls.rows(),
        controls.cols()));
  }
  const FeatureBuilder builder(spec);
  ObservationHistory history(spec);
  const int warmup = spec.history_length() - 1;
  const Eigen::Index steps = controls.rows();
  const Eigen::Index samples = std::max<Eigen::Index>(0, steps - warmup);
  Dataset data;
  data.features.resize(spec.total_dim(), samples);
  data.targets.resize(spec.output_dim(), samples);
  std::vector<double> row(static_cast<std::size_t>(spec.state_dim));
  std::vector<double> lin(static_cast<std::size_t>(spec.linear_dim()));
  auto load_row = [&](Eigen::Index i) {
    for (int k = 0; k < spec.state_dim; ++k) row[static_cast<std::size_t>(k)] = states(i, k);
  };
  load_row(0);
  history.fill(row);
  for (Eigen::Index i = 0; i < steps; ++i) {
    if (i > 0) {
      load_row(i);
      history.push(row);
    }
    if (i < warmup) continue;
    const Eigen::Index col = i - warmup;
    for (int k = 0; k < spec.control_dim; ++k) data.features(k, col) = controls(i, k);
    history.linear(lin);
    builder.state_features(lin,
                           std::span<double>(data.features.col(col).data() + spec.control_dim,
                                             static_cast<std::size_t>(spec.state_feature_dim())));
    for (int q = 0; q < spec.output_dim(); ++q) {
      data.targets(q, col) = states(i + 1, spec.outputs[static_cast<std::size_t>(q)]);
    }
  }
  return data;
}

TrainingData generate_training_data(const Plant& plant, const FeatureSpec& spec,
                                    const TrainingDataOptions& options, Rng& rng) {
  spec.validate();
  options.validate(plant, spec);
  if (spec.state_dim != plant.state_dim() || spec.control_dim != plant.control_dim()) {
    throw InputError(fmt::format(
        "training: features are for state_dim {} and control_dim {}, plant '{}' has {} and {}",
        spec.state_dim, spec.control_dim, plant.name(), plant.state_dim(), plant.control_dim()));
  }
  const Region region = plant.sampling_region();
  // Eigen::Index (64-bit) throughout: the counts are capped (validate) but
  // their sum with the delay warm-up exceeds int for the largest values.
  const Eigen::Index warmup = spec.history_length() - 1;
  const Eigen::Index total = static_cast<Eigen::Index>(options.train_points) + options.test_points;
  const Eigen::Index steps = warmup + total;
  const int ds = plant.state_dim();
  const int du = plant.control_dim();

  TrainingData out;
  Eigen::MatrixXd states(steps + 1, ds);
  Eigen::MatrixXd controls(steps, du);
  std::vector<double> x(static_cast<std::size_t>(ds));
  std::vector<double> next(static_cast<std::size_t>(ds));
  std::vector<double> u(static_cast<std::size_t>(du));
  for (;;) {
    region.sample(rng, x);
    bool escaped = false;
    for (int k = 0; k < ds; ++k) states(0, k) = x[static_cast<std::size_t>(k)];
    for (Eigen::Index i = 0; i < steps && !escaped; ++i) {
      for (auto& v : u) v = rng.normal(options.sigma_u);
      advance(plant, x, u, options.noise_sigma, rng, next);
      for (int k = 0; k < du; ++k) controls(i, k) = u[static_cast<std::size_t>(k)];
      for (int k = 0; k < ds; ++k) {
        const double v = next[static_cast<std::size_t>(k)];
        states(i + 1, k) = v;
        if (!std::isfinite(v) || std::abs(v) > options.escape_bound) escaped = true;
      }
      if (options.escape == EscapeTest::region) escaped = escaped || !region.contains(next);
      x.swap(next);
    }
    if (!escaped) break;
    if (++out.restarts > options.max_restarts) {
      out.complete = false;
      return out;
    }
  }
  out.complete = true;
  const Dataset all = dataset_from_trajectory(spec, states, controls);
  out.train.features = all.features.leftCols(options.train_points);
  out.train.targets = all.targets.leftCols(options.train_points);
  out.test.features = all.features.rightCols(options.test_points);
  out.test.targets = all.targets.rightCols(options.test_points);
  out.states = std::move(states);
  out.controls = std::move(controls);
  return out;
}

}  // namespace ngrc
