#include "ngrc/core/training_data.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plants/henon.hpp"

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

// Scratch of write_samples: the delay line and one state and O_lin.
struct SampleScratch {
  ObservationHistory& history;
  std::vector<double>& row;  // d_s
  std::vector<double>& lin;  // linear_dim
};

// Writes the samples of one trajectory into columns first, first + 1, ... of
// the samples: column c < split of `head`, column c >= split of `tail` (at
// c - split). The delay line is filled from this trajectory's first state, so
// no tap reaches into another trajectory.
void write_samples(const FeatureSpec& spec, const FeatureBuilder& builder, SampleScratch scratch,
                   const Eigen::MatrixXd& states, const Eigen::MatrixXd& controls,
                   Eigen::Index first, Eigen::Index split, Dataset& head, Dataset& tail) {
  ObservationHistory& history = scratch.history;
  std::vector<double>& row = scratch.row;
  std::vector<double>& lin = scratch.lin;
  const int warmup = spec.history_length() - 1;
  const Eigen::Index steps = controls.rows();
  // Once, not per sample: state_feature_dim() counts the monomials.
  const auto state_features = static_cast<std::size_t>(spec.state_feature_dim());
  auto load_row = [&](Eigen::Index i) {
    for (int k = 0; k < spec.state_dim; ++k) row[static_cast<std::size_t>(k)] = states(i, k);
  };
  // Without delay taps O_lin,i is the observed part of X_i itself: read from
  // the states directly, the values the delay line would hold.
  const bool no_delay = spec.taps == 1;
  if (!no_delay) {
    load_row(0);
    history.fill(row);
  }
  for (Eigen::Index i = 0; i < steps; ++i) {
    if (i > 0 && !no_delay) {
      load_row(i);
      history.push(row);
    }
    if (i < warmup) continue;
    const Eigen::Index sample = first + i - warmup;
    Dataset& data = sample < split ? head : tail;
    const Eigen::Index col = sample < split ? sample : sample - split;
    for (int k = 0; k < spec.control_dim; ++k) data.features(k, col) = controls(i, k);
    if (no_delay) {
      for (std::size_t q = 0; q < lin.size(); ++q) lin[q] = states(i, spec.observed[q]);
    } else {
      history.linear(lin);
    }
    builder.state_features(
        lin, std::span<double>(data.features.col(col).data() + spec.control_dim, state_features));
    for (int q = 0; q < spec.output_dim(); ++q) {
      const Eigen::Index out = spec.outputs[static_cast<std::size_t>(q)];
      // The increment form learns dY_i = Y[i+1] - Y[i] (features.hpp).
      data.targets(q, col) =
          spec.increment ? states(i + 1, out) - states(i, out) : states(i + 1, out);
    }
  }
}

// The same, all columns into `data`, with scratch of its own.
void write_samples(const FeatureSpec& spec, const FeatureBuilder& builder,
                   const Eigen::MatrixXd& states, const Eigen::MatrixXd& controls,
                   Eigen::Index first, Dataset& data) {
  ObservationHistory history(spec);
  std::vector<double> row(static_cast<std::size_t>(spec.state_dim));
  std::vector<double> lin(static_cast<std::size_t>(spec.linear_dim()));
  write_samples(spec, builder, SampleScratch{history, row, lin}, states, controls, first,
                data.features.cols(), data, data);
}

// Row-major buffers of a growing segment, copied into `segment` (its storage
// reused when the shape is the same).
void fill_segment(const std::vector<double>& states, const std::vector<double>& controls, int ds,
                  int du, bool escaped, TrainingSegment& segment) {
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const auto rows = static_cast<Eigen::Index>(states.size()) / ds;
  segment.states.resize(rows, ds);
  segment.states = Eigen::Map<const RowMajor>(states.data(), rows, ds);
  segment.controls.resize(rows - 1, du);
  if (du > 0) segment.controls = Eigen::Map<const RowMajor>(controls.data(), rows - 1, du);
  segment.escaped = escaped;
}

// Slot `used` of `segments` (appended if there is none yet), for reuse.
TrainingSegment& segment_slot(std::vector<TrainingSegment>& segments, std::size_t used) {
  if (used == segments.size()) segments.emplace_back();
  return segments[used];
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
  TrainingDataGenerator generator(plant, spec, options);
  TrainingData out;
  generator.generate(rng, out);
  return out;
}

namespace {

const FeatureSpec& checked(const Plant& plant, const FeatureSpec& spec,
                           const TrainingDataOptions& options) {
  spec.validate();
  options.validate(plant, spec);
  if (spec.state_dim != plant.state_dim() || spec.control_dim != plant.control_dim()) {
    throw InputError(fmt::format(
        "training: features are for state_dim {} and control_dim {}, plant '{}' has {} and {}",
        spec.state_dim, spec.control_dim, plant.name(), plant.state_dim(), plant.control_dim()));
  }
  return spec;
}

}  // namespace

TrainingDataGenerator::TrainingDataGenerator(const Plant& plant, const FeatureSpec& spec,
                                             const TrainingDataOptions& options)
    : plant_(plant),
      spec_(checked(plant, spec, options)),
      options_(options),
      region_(options.region(plant)),
      builder_(spec),
      history_(spec),
      x_(static_cast<std::size_t>(plant.state_dim())),
      next_(static_cast<std::size_t>(plant.state_dim())),
      u_(static_cast<std::size_t>(plant.control_dim())),
      row_(static_cast<std::size_t>(spec.state_dim)),
      lin_(static_cast<std::size_t>(spec.linear_dim())) {
  if (const auto* h = dynamic_cast<const HenonMap*>(&plant);
      h != nullptr && plant.control_dim() == 1) {
    henon_ = true;
    const HenonMap::Parameters p = h->values();
    henon_a_ = p.a;
    henon_b_ = p.b;
    henon_g_ = p.g;
    if (!options_.noise_sigma.empty()) {
      noise_x_ = options_.noise_sigma[0];
      noise_y_ = options_.noise_sigma[1];
    }
  }
}

bool TrainingDataGenerator::henon_step(Rng& rng, double x, double y, double& u,
                                       std::array<double, 2>& next) const {
  u = rng.normal(options_.sigma_u);
  // HenonMap::step with one control (Eq. 16-17), then advance()'s noise,
  // x before y.
  double nx = 1.0 - henon_a_ * x * x + y + henon_g_ * u;
  double ny = henon_b_ * x + 0.0;
  if (noise_x_ != 0.0) nx += rng.normal(noise_x_);
  if (noise_y_ != 0.0) ny += rng.normal(noise_y_);
  next = {nx, ny};
  const double bound = options_.escape_bound;
  bool escaped =
      !std::isfinite(nx) || std::abs(nx) > bound || !std::isfinite(ny) || std::abs(ny) > bound;
  if (options_.escape == EscapeTest::region) escaped = escaped || !region_.contains(next);
  return escaped;
}

bool TrainingDataGenerator::step_henon(Rng& rng) {
  std::array<double, 2> next{};
  const bool escaped = henon_step(rng, x_[0], x_[1], u_[0], next);
  next_[0] = next[0];
  next_[1] = next[1];
  return escaped;
}

bool TrainingDataGenerator::henon_trajectory(Rng& rng, double* states, double* controls,
                                             Eigen::Index steps) const {
  // The stream is copied in and out, so that its state can live in
  // registers for the whole loop instead of memory the stores might alias:
  // the same draws in the same order.
  Rng stream = rng;
  const Eigen::Index ld = steps + 1;
  double x = states[0];
  double y = states[ld];
  bool escaped = false;
  for (Eigen::Index i = 0; i < steps && !escaped; ++i) {
    std::array<double, 2> next{};
    escaped = henon_step(stream, x, y, controls[i], next);
    states[i + 1] = next[0];
    states[i + 1 + ld] = next[1];
    x = next[0];
    y = next[1];
  }
  rng = stream;
  return escaped;
}

bool TrainingDataGenerator::step(Rng& rng) {
  if (henon_) return step_henon(rng);
  for (auto& v : u_) v = rng.normal(options_.sigma_u);
  advance(plant_, x_, u_, options_.noise_sigma, rng, next_);
  bool escaped = false;
  for (double v : next_) {
    if (!std::isfinite(v) || std::abs(v) > options_.escape_bound) escaped = true;
  }
  if (options_.escape == EscapeTest::region) escaped = escaped || !region_.contains(next_);
  return escaped;
}

void TrainingDataGenerator::write_datasets(std::size_t used, TrainingData& out) {
  // The first M_train samples are the training set, the next M_test the test
  // set, each written in place (one copy of the design).
  const Eigen::Index n_total = spec_.total_dim();
  const Eigen::Index d_out = spec_.output_dim();
  const Eigen::Index train = options_.train_points;
  out.train.features.resize(n_total, train);
  out.train.targets.resize(d_out, train);
  out.test.features.resize(n_total, options_.test_points);
  out.test.targets.resize(d_out, options_.test_points);
  Eigen::Index first = 0;
  for (std::size_t s = 0; s < used; ++s) {
    const TrainingSegment& seg = out.segments[s];
    write_samples(spec_, builder_, SampleScratch{history_, row_, lin_}, seg.states, seg.controls,
                  first, train, out.train, out.test);
    first += sample_count(spec_, seg.controls);
  }
}

void TrainingDataGenerator::rewrite_datasets(TrainingData& data) {
  const int ds = plant_.state_dim();
  const int du = plant_.control_dim();
  const Eigen::Index total =
      static_cast<Eigen::Index>(options_.train_points) + options_.test_points;
  Eigen::Index samples = 0;
  for (std::size_t s = 0; s < data.segments.size(); ++s) {
    const TrainingSegment& seg = data.segments[s];
    if (seg.states.cols() != ds || seg.controls.cols() != du ||
        seg.states.rows() != seg.controls.rows() + 1) {
      throw InputError(fmt::format(
          "training data: segment {} has states {} x {} and controls {} x {}; this plant needs "
          "{} state and {} control columns and one more state row than control rows",
          s, seg.states.rows(), seg.states.cols(), seg.controls.rows(), seg.controls.cols(), ds,
          du));
    }
    samples += sample_count(spec_, seg.controls);
  }
  if (samples != total) {
    throw InputError(fmt::format(
        "training data: the segments hold {} samples, the generator writes train_points + "
        "test_points = {}",
        samples, total));
  }
  write_datasets(data.segments.size(), data);
}

void TrainingDataGenerator::generate(Rng& rng, TrainingData& out) {
  // Eigen::Index (64-bit) throughout: the counts are capped (validate) but
  // their sum with the delay warm-up exceeds int for the largest values.
  const Eigen::Index warmup = spec_.history_length() - 1;
  const Eigen::Index total =
      static_cast<Eigen::Index>(options_.train_points) + options_.test_points;
  const int ds = plant_.state_dim();
  const int du = plant_.control_dim();

  out.restarts = 0;
  out.complete = false;
  out.warmup = static_cast<int>(warmup);
  // An incomplete dataset has no samples (and, for discard, no segment).
  auto give_up = [&](std::size_t used) {
    out.segments.resize(used);
    out.train = Dataset{};
    out.test = Dataset{};
  };
  std::size_t used = 0;
  if (options_.on_escape == EscapeAction::discard) {
    // The paper's rule: one trajectory of the full length, restarted whole
    // on every escape.
    const Eigen::Index steps = warmup + total;
    TrainingSegment& kept = segment_slot(out.segments, 0);
    kept.states.resize(steps + 1, ds);
    kept.controls.resize(steps, du);
    kept.escaped = false;
    for (;;) {
      region_.sample(rng, x_);
      bool escaped = false;
      // Column-major (steps + 1) x ds states and steps x du controls, written
      // through pointers taken once (the step is a call; Eigen's indexing
      // would reload the matrices' data and sizes after each one).
      double* const states = kept.states.data();
      double* const controls = kept.controls.data();
      for (int k = 0; k < ds; ++k) states[k * (steps + 1)] = x_[static_cast<std::size_t>(k)];
      if (henon_) {
        escaped = henon_trajectory(rng, states, controls, steps);
      } else {
        for (Eigen::Index i = 0; i < steps && !escaped; ++i) {
          escaped = step(rng);
          for (int k = 0; k < du; ++k) controls[i + k * steps] = u_[static_cast<std::size_t>(k)];
          for (int k = 0; k < ds; ++k) {
            states[i + 1 + k * (steps + 1)] = next_[static_cast<std::size_t>(k)];
          }
          x_.swap(next_);
        }
      }
      if (!escaped) break;
      if (++out.restarts > options_.max_restarts) {
        give_up(0);
        return;
      }
    }
    used = 1;
  } else {
    // Segments: an escape ends the current one (the escaped state is not
    // kept) and the next starts from a new initial condition. Each segment
    // runs at most as long as the samples still missing need, so the last one
    // ends exactly at M_train + M_test samples.
    Eigen::Index collected = 0;
    int fruitless = 0;
    while (collected < total) {
      region_.sample(rng, x_);
      seg_states_.assign(x_.begin(), x_.end());
      seg_controls_.clear();
      const Eigen::Index needed = warmup + (total - collected);
      Eigen::Index steps = 0;
      bool escaped = false;
      while (steps < needed) {
        escaped = step(rng);
        if (escaped) break;
        seg_controls_.insert(seg_controls_.end(), u_.begin(), u_.end());
        seg_states_.insert(seg_states_.end(), next_.begin(), next_.end());
        ++steps;
        x_.swap(next_);
      }
      const Eigen::Index samples = std::max<Eigen::Index>(0, steps - warmup);
      fill_segment(seg_states_, seg_controls_, ds, du, escaped, segment_slot(out.segments, used));
      ++used;
      collected += samples;
      if (escaped) {
        ++out.restarts;
        if (samples == 0 && ++fruitless > options_.max_restarts) {
          give_up(used);
          return;
        }
      }
    }
  }
  out.segments.resize(used);
  out.complete = true;
  write_datasets(used, out);
}

}  // namespace ngrc
