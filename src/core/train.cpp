#include "ngrc/core/train.hpp"

#include <fmt/format.h>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>

#include "ngrc/core/error.hpp"
#include "ngrc/core/random.hpp"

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

namespace {

// The bound of the top of train.hpp, for simulated and recorded data alike
// (`sigma` empty: no known noise). `train` is the training design (n x M),
// `scored` and `targets` the samples the NRMSE is taken on: the held-out ones,
// or the training ones themselves (`held_out` false).
double warning_bound(const FeatureSpec& features, const std::vector<double>& sigma,
                     double nrmse_warning, const Eigen::MatrixXd& train,
                     const Eigen::MatrixXd& scored, const Eigen::MatrixXd& targets, bool held_out) {
  // sigma_q^2 of output q: its state component's process noise (0 if none).
  auto noise2 = [&](std::size_t q) {
    const auto k = static_cast<std::size_t>(features.outputs[q]);
    return k < sigma.size() ? sigma[k] * sigma[k] : 0.0;
  };
  double s2_max = 0.0;
  for (std::size_t q = 0; q < features.outputs.size(); ++q) s2_max = std::max(s2_max, noise2(q));
  if (!(s2_max > 0.0) || targets.size() == 0) return nrmse_warning;
  const Eigen::VectorXd mean = targets.rowwise().mean();
  const double spread = (targets.colwise() - mean).squaredNorm();
  if (!(spread > 0.0)) return nrmse_warning;

  // The weights a_j of SSR_q / sigma_q^2 = sum_j a_j z_j^2: held out, 1 + nu_j
  // for the min(n, M_test) largest eigenvalues nu_j of G^-1 G_test and 1 for
  // the other samples; on the training samples, 1 for every sample.
  const Eigen::Index m = targets.cols();
  std::vector<double> a(static_cast<std::size_t>(m), 1.0);
  if (held_out) {
    // With the training design's R factor (O^T = Q_1 R_1, streamed: no copy
    // of the design) and the column-pivoted QR R_1 P = Q_2 R, G = O O^T =
    // P R^T R P^T, and G^-1 G_test is similar to B B^T, B = R^-T P^T O_test:
    // the nu_j are the eigenvalues of the n x n matrix B B^T. G, whose
    // condition number is the design's squared, is never formed.
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(design_r_factor(train));
    const Eigen::Index n = train.rows();
    // A rank-deficient training design puts no bound on the noise's effect.
    if (qr.rank() < n) return std::numeric_limits<double>::infinity();
    Eigen::MatrixXd b = qr.colsPermutation().transpose() * scored;
    qr.matrixR().topLeftCorner(n, n).triangularView<Eigen::Upper>().transpose().solveInPlace(b);
    const Eigen::MatrixXd bbt = b * b.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(bbt, Eigen::EigenvaluesOnly);
    const Eigen::VectorXd& nu = eig.eigenvalues();  // ascending
    const Eigen::Index top = std::min(nu.size(), m);
    for (Eigen::Index j = 0; j < top; ++j) {
      a[static_cast<std::size_t>(j)] += std::max(0.0, nu(nu.size() - 1 - j));
    }
  }
  // Laurent & Massart's bound over b = sigma_q^2 a_j (all outputs, samples).
  double sum = 0.0;
  double sum2 = 0.0;
  double top = 0.0;
  for (std::size_t q = 0; q < features.outputs.size(); ++q) {
    const double v = noise2(q);
    for (const double aj : a) {
      const double b = v * aj;
      sum += b;
      sum2 += b * b;
      top = std::max(top, b);
    }
  }
  const double x = std::log(1.0 / kWarningFalseAlarm);
  const double ssr = sum + 2.0 * std::sqrt(sum2 * x) + 2.0 * top * x;
  return std::max(nrmse_warning, std::sqrt(ssr / spread));
}

// How the samples in result.data.train/test are fitted and scored.
struct FitSettings {
  const FeatureSpec& features;
  double alpha;
  bool auto_alpha;
  const AlphaSearchOptions& alpha_search;
  const std::vector<double>& noise_sigma;  // for the warning bound
  double nrmse_warning;
};

// What fit_and_score computes in: the fixed-alpha fit's and the NRMSEs'
// storage, and the NRMSEs to move into the result (their capacity reused).
struct ScoreStorage {
  RidgeWorkspace& ridge;
  Eigen::MatrixXd& weights;     // storage for the fixed-alpha fit's weights
  NrmseStorage& train_storage;  // one each: the two sample counts differ
  NrmseStorage& test_storage;
  PredictionNrmse& train_nrmse;
  PredictionNrmse& test_nrmse;
};

// The part of training shared by simulated and recorded data: the ridge fit
// (fixed alpha or selected on the test samples), the failure statuses, the
// RMSE and NRMSEs and the quality warning, in `storage`. Returns false
// (status set) when the fit failed.
bool fit_and_score(const FitSettings& settings, ScoreStorage storage, TrainResult& result) {
  const Dataset& train = result.data.train;
  const Dataset& test = result.data.test;
  if (settings.auto_alpha) {
    AlphaSearchResult search = select_alpha(train.features, train.targets, test.features,
                                            test.targets, settings.alpha_search);
    result.fit = std::move(search.fit);
  } else {
    result.fit.weights.swap(storage.weights);
    storage.ridge.fit(train.features, train.targets, settings.alpha, result.fit);
  }
  switch (result.fit.status) {
    case FitStatus::ok: break;
    case FitStatus::rank_deficient: {
      result.status = TrainStatus::rank_deficient;
      const auto names = settings.features.feature_names();
      for (const auto& rel : result.fit.relations) result.collinear.push_back(rel.describe(names));
      return false;
    }
    case FitStatus::non_finite:
    case FitStatus::no_data: result.status = TrainStatus::non_finite; return false;
  }
  if (test.size() > 0) {
    prediction_nrmse(result.fit.weights, test.features, test.targets, storage.test_storage,
                     result.test_nrmse.emplace(std::move(storage.test_nrmse)));
    // prediction_rmse on the held-out samples (the same value, bit for bit).
    result.test_rmse = result.test_nrmse->rmse;
  }
  prediction_nrmse(result.fit.weights, train.features, train.targets, storage.train_storage,
                   result.train_nrmse.emplace(std::move(storage.train_nrmse)));
  const bool held_out = result.test_nrmse.has_value();
  const double score = held_out ? result.test_nrmse->pooled : result.train_nrmse->pooled;
  const double bound = warning_bound(
      settings.features, settings.noise_sigma, settings.nrmse_warning, train.features,
      held_out ? test.features : train.features, held_out ? test.targets : train.targets, held_out);
  if (!(score <= bound)) {
    result.warning = fmt::format(
        "the {} one-step NRMSE is {:.3g}, above {:.3g}: the features do not represent the "
        "system (a term of the map is missing from the features?)",
        held_out ? "held-out" : "training", score, bound);
  }
  return true;
}

// The fit's part of the training info.
void record_fit(const TrainResult& result, bool auto_alpha, TrainingInfo& info) {
  info.alpha = result.fit.alpha;
  info.alpha_mode = auto_alpha ? "auto" : "fixed";
  info.rank = result.fit.rank;
  info.condition_number = result.fit.condition_number;
  info.train_rmse = result.fit.train_rmse;
  info.test_rmse = result.test_rmse;
  info.train_nrmse = result.train_nrmse->pooled;
  if (result.test_nrmse) info.test_nrmse = result.test_nrmse->pooled;
}

}  // namespace

double nrmse_warning_bound(const TrainOptions& options, const TrainingData& data) {
  const bool held_out = data.test.size() > 0;
  const Dataset& scored = held_out ? data.test : data.train;
  return warning_bound(options.features, options.data.noise_sigma, options.nrmse_warning,
                       data.train.features, scored.features, scored.targets, held_out);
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
  Trainer trainer(plant, options);
  trainer.train(options.seed);
  return std::move(trainer.result());
}

namespace {

const TrainOptions& checked(const Plant& plant, const TrainOptions& options) {
  options.validate(plant);
  return options;
}

}  // namespace

Trainer::Trainer(const Plant& plant, const TrainOptions& options)
    : plant_(plant),
      options_(checked(plant, options)),
      // The spec's names are the plant's (FeatureFlags and
      // default_feature_spec set them); a spec without them names the
      // components as the plant does.
      named_(options.features),
      names_(options.features.feature_names(plant.state_names())),
      plant_spec_(plant.spec()),
      generator_(plant, options.features, options.data) {
  named_.state_names = plant.state_names();
}

TrainResult& Trainer::train(std::uint64_t seed) {
  TrainResult& result = result_;
  // Everything starts afresh, as in a new TrainResult; the storage of the
  // data, the fit's weights, the model and the NRMSEs is kept for reuse. A
  // model moved out of the result (or of its optional) is not reused.
  result.status = TrainStatus::ok;
  // A model of this trainer's features stays in place, to be given the new
  // weights; a training that fails parks it in spare_model_ (a failed
  // result has no model).
  if (result.model && !(result.model->feature_names().size() == names_.size() &&
                        result.model->spec() == options_.features)) {
    result.model.reset();
  }
  const auto fail = [&]() -> TrainResult& {
    if (result.model) {
      spare_model_ = std::move(result.model);
      result.model.reset();
    }
    return result;
  };
  if (result.train_nrmse) spare_train_nrmse_ = std::move(*result.train_nrmse);
  if (result.test_nrmse) spare_test_nrmse_ = std::move(*result.test_nrmse);
  if (result.fit.weights.size() > 0) spare_weights_.swap(result.fit.weights);
  result.fit = RidgeFit{};
  result.test_rmse.reset();
  result.train_nrmse.reset();
  result.test_nrmse.reset();
  result.collinear.clear();
  result.warning.reset();
  // An exception (out of memory) leaves no model behind either.
  try {
    Rng rng(seed);
    generator_.generate(rng, result.data);
    if (!result.data.complete) {
      result.status = TrainStatus::escaped;
      return fail();
    }
    const FitSettings settings{named_,
                               options_.alpha,
                               options_.auto_alpha,
                               options_.alpha_search,
                               options_.data.noise_sigma,
                               options_.nrmse_warning};
    if (!fit_and_score(settings,
                       {ridge_, spare_weights_, train_nrmse_storage_, test_nrmse_storage_,
                        spare_train_nrmse_, spare_test_nrmse_},
                       result)) {
      return fail();
    }

    // A fresh info, but in the kept one's storage: the fields that hold
    // storage (the plant's description, the noise levels) are carried over the
    // reset and then assigned.
    TrainingInfo& info = info_;
    PlantSpec plant = std::move(info.plant);
    std::vector<double> noise_sigma = std::move(info.noise_sigma);
    info = TrainingInfo{};
    info.plant = std::move(plant);
    info.noise_sigma = std::move(noise_sigma);
    info.plant = plant_spec_;
    info.seed = seed;
    info.train_points = options_.data.train_points;
    info.test_points = options_.data.test_points;
    info.sigma_u = options_.data.sigma_u;
    info.noise_sigma = options_.data.noise_sigma;
    info.restarts = result.data.restarts;
    record_fit(result, options_.auto_alpha, info);
    if (result.model) {
      result.model->set_training(result.fit.weights, info);
    } else if (spare_model_) {
      spare_model_->set_training(result.fit.weights, info);
      result.model = std::move(spare_model_);
      spare_model_.reset();
    } else {
      result.model.emplace(options_.features, result.fit.weights, names_, info);
    }
  } catch (...) {
    fail();
    throw;
  }
  return result;
}

// ---- Training from recorded data ----------------------------------------------

void DataTrainOptions::validate() const {
  features.validate();
  if (train_points < 0 || train_points > kMaxTrainPoints) {
    throw InputError(fmt::format("training: points (M_train) must be in 0..{} (0: all), got {}",
                                 kMaxTrainPoints, train_points));
  }
  if (test_points < 0 || test_points > kMaxTestPoints) {
    throw InputError(fmt::format("training: test_points (M_test) must be in 0..{}, got {}",
                                 kMaxTestPoints, test_points));
  }
  if (auto_alpha) {
    alpha_search.validate();
    if (test_points < 1) {
      throw InputError("alpha auto needs test points (M_test >= 1) to select alpha on");
    }
  } else if (!std::isfinite(alpha) || alpha < 0.0) {
    throw InputError(fmt::format("alpha must be finite and >= 0, got {}", alpha));
  }
  if (!std::isfinite(nrmse_warning) || !(nrmse_warning > 0.0)) {
    throw InputError(fmt::format("nrmse_warning must be finite and > 0, got {}", nrmse_warning));
  }
}

TrainResult train_from_segments(std::vector<TrainingSegment> segments,
                                const DataTrainOptions& options) {
  options.validate();
  const FeatureSpec& spec = options.features;
  const std::string files = options.source.files.empty()
                                ? std::string("data")
                                : fmt::format("{}", fmt::join(options.source.files, ", "));
  TrainResult result;
  result.data.warmup = spec.history_length() - 1;
  result.data.complete = true;
  // The counts, before any feature is built: rows and samples per segment
  // (N rows give N - 1 transitions, of which the first (k-1)s only fill the
  // delay line).
  Eigen::Index rows = 0;
  Eigen::Index samples = 0;
  for (const auto& s : segments) {
    if (s.states.cols() != spec.state_dim || s.controls.cols() != spec.control_dim ||
        s.states.rows() != s.controls.rows() + 1) {
      throw InputError(fmt::format(
          "{}: a segment has states {} x {} and controls {} x {}; the features need N+1 x {} and "
          "N x {}",
          files, s.states.rows(), s.states.cols(), s.controls.rows(), s.controls.cols(),
          spec.state_dim, spec.control_dim));
    }
    rows += s.states.rows();
    samples += std::max<Eigen::Index>(0, s.controls.rows() - result.data.warmup);
  }
  const auto counts = fmt::format(
      "{} row(s) in {} segment(s) give {} sample(s) (a segment of R rows gives R - {}: its first "
      "{} row(s) fill the delay line of {} tap(s), skip {}, and its last has no next state)",
      rows, segments.size(), samples, spec.history_length(), result.data.warmup, spec.taps,
      spec.skip);
  if (samples == 0) throw InputError(fmt::format("{}: too few rows: {}", files, counts));
  const Eigen::Index test_points = options.test_points;
  const Eigen::Index train_points =
      options.train_points > 0 ? options.train_points : samples - test_points;
  if (train_points < 1 || train_points + test_points > samples) {
    throw InputError(
        fmt::format("{}: too few rows: {}; M_train = {} and M_test = {} need {}", files, counts,
                    options.train_points > 0 ? fmt::format("{}", train_points)
                                             : std::string("all not held out"),
                    test_points, std::max<Eigen::Index>(train_points, 1) + test_points));
  }
  if (!options.auto_alpha && options.alpha == 0.0 && train_points < spec.total_dim()) {
    throw InputError(fmt::format(
        "{}: too few rows: {}; M_train = {} training samples for {} features, and a fit with "
        "alpha 0 needs at least {} (record more rows, use fewer features, or alpha > 0)",
        files, counts, train_points, spec.total_dim(), spec.total_dim()));
  }
  const long long width =
      static_cast<long long>(spec.total_dim()) + spec.state_dim + spec.control_dim;
  if (static_cast<long long>(samples) * width > kMaxTrainingValues) {
    throw InputError(fmt::format(
        "{}: {} samples with {} values per sample need {} values, more than the {} one dataset "
        "may hold",
        files, samples, width, static_cast<long long>(samples) * width, kMaxTrainingValues));
  }
  result.data.segments = std::move(segments);
  Dataset all = dataset_from_segments(spec, result.data.segments);
  result.data.test.features = all.features.middleCols(train_points, test_points);
  result.data.test.targets = all.targets.middleCols(train_points, test_points);
  split_off_training(all, train_points, result.data.train);

  static const std::vector<double> no_noise;
  const FitSettings settings{
      spec,     options.alpha,        options.auto_alpha, options.alpha_search,
      no_noise, options.nrmse_warning};
  RidgeWorkspace ridge;
  Eigen::MatrixXd weights;
  NrmseStorage train_storage;
  NrmseStorage test_storage;
  PredictionNrmse train_nrmse;
  PredictionNrmse test_nrmse;
  if (!fit_and_score(settings,
                     {ridge, weights, train_storage, test_storage, train_nrmse, test_nrmse},
                     result)) {
    return result;
  }

  TrainingInfo info;
  info.train_points = static_cast<int>(train_points);
  info.test_points = static_cast<int>(test_points);
  info.data = options.source;
  info.data->segments = static_cast<int>(result.data.segments.size());
  record_fit(result, options.auto_alpha, info);
  result.model.emplace(spec, result.fit.weights, spec.feature_names(), std::move(info));
  return result;
}

}  // namespace ngrc
