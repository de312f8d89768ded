#include "ngrc/core/training_data.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <stdexcept>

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
  if (box_lower.empty() != box_upper.empty()) {
    throw InputError(
        fmt::format("training: box_lower and box_upper go together, got {} and {} values",
                    box_lower.size(), box_upper.size()));
  }
  if (box_lower.empty()) return;
  const auto n = static_cast<std::size_t>(plant.state_dim());
  const auto check = [&](const char* key, const std::vector<double>& box) {
    if (box.size() != n) {
      throw InputError(
          fmt::format("training: {} needs {} values (one per state component of '{}': {}), got {}",
                      key, n, plant.name(), fmt::join(plant.state_names(), ", "), box.size()));
    }
    for (double v : box) {
      if (!std::isfinite(v)) {
        throw InputError(fmt::format("training: {} must be finite, got {}", key, v));
      }
    }
  };
  check("box_lower", box_lower);
  check("box_upper", box_upper);
  for (std::size_t k = 0; k < n; ++k) {
    if (!(box_lower[k] < box_upper[k])) {
      throw InputError(fmt::format(
          "training: box_lower must be below box_upper in every component, got {} >= {} for "
          "component {} ({})",
          box_lower[k], box_upper[k], k, plant.state_names()[k]));
    }
  }
}

Region TrainingDataOptions::region(const Plant& plant) const {
  return box_lower.empty() ? plant.sampling_region() : Region::box(box_lower, box_upper);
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

namespace {

void check_trajectory(const FeatureSpec& spec, const Eigen::MatrixXd& states,
                      const Eigen::MatrixXd& controls) {
  if (states.cols() != spec.state_dim || controls.cols() != spec.control_dim ||
      states.rows() != controls.rows() + 1) {
    throw InputError(fmt::format(
        "trajectory: expected states N+1 x {} and controls N x {}, got {} x {} and {} x {}",
        spec.state_dim, spec.control_dim, states.rows(), states.cols(), controls.rows(),
        controls.cols()));
  }
}

// Samples of one trajectory: N steps give max(0, N - warm-up) of them.
Eigen::Index sample_count(const FeatureSpec& spec, const Eigen::MatrixXd& controls) {
  return std::max<Eigen::Index>(0, controls.rows() - (spec.history_length() - 1));
}

// Writes the samples of one trajectory into columns first, first + 1, ... of
// `data`. The delay line is filled from this trajectory's first state, so no
// tap reaches into another trajectory.
void write_samples(const FeatureSpec& spec, const FeatureBuilder& builder,
                   const Eigen::MatrixXd& states, const Eigen::MatrixXd& controls,
                   Eigen::Index first, Dataset& data) {
  ObservationHistory history(spec);
  const int warmup = spec.history_length() - 1;
  const Eigen::Index steps = controls.rows();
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
    const Eigen::Index col = first + i - warmup;
    for (int k = 0; k < spec.control_dim; ++k) data.features(k, col) = controls(i, k);
    history.linear(lin);
    builder.state_features(lin,
                           std::span<double>(data.features.col(col).data() + spec.control_dim,
                                             static_cast<std::size_t>(spec.state_feature_dim())));
    for (int q = 0; q < spec.output_dim(); ++q) {
      const Eigen::Index out = spec.outputs[static_cast<std::size_t>(q)];
      // The increment form learns dY_i = Y[i+1] - Y[i] (features.hpp).
      data.targets(q, col) =
          spec.increment ? states(i + 1, out) - states(i, out) : states(i + 1, out);
    }
  }
}

// Row-major buffers of a growing segment, copied into a TrainingSegment.
TrainingSegment make_segment(const std::vector<double>& states, const std::vector<double>& controls,
                             int ds, int du, bool escaped) {
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const auto rows = static_cast<Eigen::Index>(states.size()) / ds;
  TrainingSegment segment;
  segment.states = Eigen::Map<const RowMajor>(states.data(), rows, ds);
  segment.controls.resize(rows - 1, du);
  if (du > 0) segment.controls = Eigen::Map<const RowMajor>(controls.data(), rows - 1, du);
  segment.escaped = escaped;
  return segment;
}

}  // namespace

void split_off_training(Dataset& all, Eigen::Index train_points, Dataset& train) {
  all.features.conservativeResize(Eigen::NoChange, train_points);
  all.targets.conservativeResize(Eigen::NoChange, train_points);
  train = std::move(all);
}

std::pair<int, Eigen::Index> TrainingData::sample_origin(Eigen::Index sample) const {
  Eigen::Index left = sample;
  for (std::size_t s = 0; s < segments.size(); ++s) {
    const Eigen::Index n = std::max<Eigen::Index>(0, segments[s].controls.rows() - warmup);
    if (left >= 0 && left < n) return {static_cast<int>(s), warmup + left};
    left -= n;
  }
  throw std::out_of_range(fmt::format("training data: no sample {}", sample));
}

Dataset dataset_from_trajectory(const FeatureSpec& spec, const Eigen::MatrixXd& states,
                                const Eigen::MatrixXd& controls) {
  spec.validate();
  check_trajectory(spec, states, controls);
  const FeatureBuilder builder(spec);
  const Eigen::Index samples = sample_count(spec, controls);
  Dataset data;
  data.features.resize(spec.total_dim(), samples);
  data.targets.resize(spec.output_dim(), samples);
  write_samples(spec, builder, states, controls, 0, data);
  return data;
}

Dataset dataset_from_segments(const FeatureSpec& spec,
                              const std::vector<TrainingSegment>& segments) {
  spec.validate();
  Eigen::Index samples = 0;
  for (const auto& s : segments) {
    check_trajectory(spec, s.states, s.controls);
    samples += sample_count(spec, s.controls);
  }
  const FeatureBuilder builder(spec);
  Dataset data;
  data.features.resize(spec.total_dim(), samples);
  data.targets.resize(spec.output_dim(), samples);
  Eigen::Index first = 0;
  for (const auto& s : segments) {
    write_samples(spec, builder, s.states, s.controls, first, data);
    first += sample_count(spec, s.controls);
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
  const Region region = options.region(plant);
  // Eigen::Index (64-bit) throughout: the counts are capped (validate) but
  // their sum with the delay warm-up exceeds int for the largest values.
  const Eigen::Index warmup = spec.history_length() - 1;
  const Eigen::Index total = static_cast<Eigen::Index>(options.train_points) + options.test_points;
  const int ds = plant.state_dim();
  const int du = plant.control_dim();

  TrainingData out;
  out.warmup = static_cast<int>(warmup);
  std::vector<double> x(static_cast<std::size_t>(ds));
  std::vector<double> next(static_cast<std::size_t>(ds));
  std::vector<double> u(static_cast<std::size_t>(du));
  // One step from x: draws u and the noise, and tells whether `next` escaped.
  const auto step = [&] {
    for (auto& v : u) v = rng.normal(options.sigma_u);
    advance(plant, x, u, options.noise_sigma, rng, next);
    bool escaped = false;
    for (double v : next) {
      if (!std::isfinite(v) || std::abs(v) > options.escape_bound) escaped = true;
    }
    if (options.escape == EscapeTest::region) escaped = escaped || !region.contains(next);
    return escaped;
  };

  if (options.on_escape == EscapeAction::discard) {
    // The paper's rule: one trajectory of the full length, restarted whole
    // on every escape.
    const Eigen::Index steps = warmup + total;
    TrainingSegment kept;
    kept.states.resize(steps + 1, ds);
    kept.controls.resize(steps, du);
    for (;;) {
      region.sample(rng, x);
      bool escaped = false;
      for (int k = 0; k < ds; ++k) kept.states(0, k) = x[static_cast<std::size_t>(k)];
      for (Eigen::Index i = 0; i < steps && !escaped; ++i) {
        escaped = step();
        for (int k = 0; k < du; ++k) kept.controls(i, k) = u[static_cast<std::size_t>(k)];
        for (int k = 0; k < ds; ++k) kept.states(i + 1, k) = next[static_cast<std::size_t>(k)];
        x.swap(next);
      }
      if (!escaped) break;
      if (++out.restarts > options.max_restarts) {
        out.complete = false;
        return out;
      }
    }
    out.segments.push_back(std::move(kept));
  } else {
    // Segments: an escape ends the current one (the escaped state is not
    // kept) and the next starts from a new initial condition. Each segment
    // runs at most as long as the samples still missing need, so the last one
    // ends exactly at M_train + M_test samples.
    Eigen::Index collected = 0;
    int fruitless = 0;
    std::vector<double> seg_states;
    std::vector<double> seg_controls;
    while (collected < total) {
      region.sample(rng, x);
      seg_states.assign(x.begin(), x.end());
      seg_controls.clear();
      const Eigen::Index needed = warmup + (total - collected);
      Eigen::Index steps = 0;
      bool escaped = false;
      while (steps < needed) {
        escaped = step();
        if (escaped) break;
        seg_controls.insert(seg_controls.end(), u.begin(), u.end());
        seg_states.insert(seg_states.end(), next.begin(), next.end());
        ++steps;
        x.swap(next);
      }
      const Eigen::Index samples = std::max<Eigen::Index>(0, steps - warmup);
      out.segments.push_back(make_segment(seg_states, seg_controls, ds, du, escaped));
      collected += samples;
      if (escaped) {
        ++out.restarts;
        if (samples == 0 && ++fruitless > options.max_restarts) {
          out.complete = false;
          return out;
        }
      }
    }
  }
  out.complete = true;
  // The training samples keep the dataset's storage (shrunk in place), so a
  // large design is held once.
  Dataset all = dataset_from_segments(spec, out.segments);
  out.test.features = all.features.rightCols(options.test_points);
  out.test.targets = all.targets.rightCols(options.test_points);
  split_off_training(all, options.train_points, out.train);
  return out;
}

}  // namespace ngrc
