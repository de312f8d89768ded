#include "ngrc/core/model.hpp"

#include <fmt/format.h>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc {

namespace {
constexpr int kModelVersion = 1;
constexpr const char* kModelFormat = "ngrc-model";
}  // namespace

Model::Model(FeatureSpec spec, Eigen::MatrixXd weights, std::vector<std::string> feature_names,
             TrainingInfo info)
    : spec_(std::move(spec)), names_(std::move(feature_names)), info_(std::move(info)) {
  spec_.validate();
  if (weights.rows() != spec_.output_dim() || weights.cols() != spec_.total_dim()) {
    throw InputError(fmt::format("model: weights are {} x {}, the features need {} x {}",
                                 weights.rows(), weights.cols(), spec_.output_dim(),
                                 spec_.total_dim()));
  }
  if (!weights.allFinite()) throw InputError("model: weights contain NaN or inf");
  if (static_cast<int>(names_.size()) != spec_.total_dim()) {
    throw InputError(
        fmt::format("model: {} feature names for {} features", names_.size(), spec_.total_dim()));
  }
  w_ = weights;
}

Eigen::MatrixXd Model::control_weights() const {
  return w_.leftCols(spec_.control_dim);
}

Eigen::MatrixXd Model::state_weights() const {
  return w_.rightCols(spec_.state_feature_dim());
}

void Model::predict_free(std::span<const double> state_features,
                         std::span<double> out) const noexcept {
  const Eigen::Index du = spec_.control_dim;
  const Eigen::Index cols = w_.cols();
  const Eigen::Index nx = cols - du;
  const double* o = state_features.data();
  for (Eigen::Index r = 0; r < w_.rows(); ++r) {
    const double* row = w_.data() + r * cols + du;
    // Two accumulators halve the dependency chain of the dot product.
    double even = 0.0;
    double odd = 0.0;
    Eigen::Index j = 0;
    for (; j + 1 < nx; j += 2) {
      even += row[j] * o[j];
      odd += row[j + 1] * o[j + 1];
    }
    if (j < nx) even += row[j] * o[j];
    out[static_cast<std::size_t>(r)] = even + odd;
  }
}

void Model::predict(std::span<const double> state_features, std::span<const double> u,
                    std::span<double> out) const noexcept {
  predict_free(state_features, out);
  for (Eigen::Index r = 0; r < w_.rows(); ++r) {
    for (int k = 0; k < spec_.control_dim; ++k) {
      out[static_cast<std::size_t>(r)] += w_(r, k) * u[static_cast<std::size_t>(k)];
    }
  }
}

Model Model::perturbed(double sigma, Rng& rng, bool perturb_control_weights) const {
  if (!std::isfinite(sigma) || sigma < 0.0) {
    throw InputError(fmt::format("model error: sigma must be finite and >= 0, got {}", sigma));
  }
  Eigen::MatrixXd w = w_;
  for (Eigen::Index r = 0; r < w.rows(); ++r) {
    for (Eigen::Index c = 0; c < w.cols(); ++c) {
      const bool is_control = c < spec_.control_dim;
      if (!is_control || perturb_control_weights) w(r, c) += rng.normal(sigma);
    }
  }
  return Model(spec_, w, names_, info_);
}

void Model::check_compatible(const Plant& plant) const {
  if (spec_.state_dim != plant.state_dim() || spec_.control_dim != plant.control_dim()) {
    throw InputError(fmt::format(
        "model features are for state_dim {} and control_dim {}, but plant '{}' has {} and {}",
        spec_.state_dim, spec_.control_dim, plant.name(), plant.state_dim(), plant.control_dim()));
  }
  if (!info_.plant.empty() && info_.plant != plant.name()) {
    throw InputError(
        fmt::format("model was trained on plant '{}', not '{}'", info_.plant, plant.name()));
  }
  const auto expected = spec_.feature_names(plant.state_names());
  if (expected != names_) {
    throw InputError(fmt::format("model feature names [{}] do not match the plant's [{}]",
                                 fmt::join(names_, ", "), fmt::join(expected, ", ")));
  }
}

nlohmann::json Model::to_json() const {
  nlohmann::json weights = nlohmann::json::array();
  for (Eigen::Index r = 0; r < w_.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < w_.cols(); ++c) row.push_back(w_(r, c));
    weights.push_back(row);
  }
  nlohmann::json training{
      {"plant", info_.plant},
      {"plant_parameters", info_.plant_parameters},
      {"seed", info_.seed},
      {"train_points", info_.train_points},
      {"test_points", info_.test_points},
      {"sigma_u", info_.sigma_u},
      {"noise_sigma", info_.noise_sigma},
      {"alpha", info_.alpha},
      {"alpha_mode", info_.alpha_mode},
      {"rank", info_.rank},
      {"condition_number", info_.condition_number},
      {"train_rmse", info_.train_rmse},
      {"test_rmse", info_.test_rmse ? nlohmann::json(*info_.test_rmse) : nlohmann::json(nullptr)},
      {"restarts", info_.restarts}};
  nlohmann::json features;
  ngrc::to_json(features, spec_);
  return {{"format", kModelFormat},  {"version", kModelVersion}, {"features", features},
          {"feature_names", names_}, {"weights", weights},       {"training", training}};
}

Model Model::from_json(const nlohmann::json& j, const std::string& where) {
  auto fail = [&](const std::string& msg) { throw InputError(where + ": " + msg); };
  if (!j.is_object()) fail("a model file must hold a JSON object");
  static const std::set<std::string> known{"format",        "version", "features",
                                           "feature_names", "weights", "training"};
  for (const auto& [key, value] : j.items()) {
    if (!known.contains(key)) fail("unknown key '" + key + "'");
  }
  for (const char* key : {"format", "version", "features", "feature_names", "weights"}) {
    if (!j.contains(key)) fail(std::string("missing key '") + key + "'");
  }
  if (!j["format"].is_string() || j["format"].get<std::string>() != kModelFormat) {
    fail("key 'format' must be \"ngrc-model\", got " + j["format"].dump());
  }
  if (!j["version"].is_number_integer() || j["version"].get<int>() != kModelVersion) {
    fail("unsupported model version " + j["version"].dump() + " (this build reads version 1)");
  }
  FeatureSpec spec = feature_spec_from_json(j["features"], where);
  std::vector<std::string> names;
  try {
    names = j["feature_names"].get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception&) {
    fail("key 'feature_names' must be an array of strings");
  }
  const auto& wj = j["weights"];
  if (!wj.is_array() || static_cast<int>(wj.size()) != spec.output_dim()) {
    fail(fmt::format("key 'weights' must be an array of {} rows", spec.output_dim()));
  }
  Eigen::MatrixXd w(spec.output_dim(), spec.total_dim());
  for (int r = 0; r < spec.output_dim(); ++r) {
    const auto& row = wj[static_cast<std::size_t>(r)];
    if (!row.is_array() || static_cast<int>(row.size()) != spec.total_dim()) {
      fail(fmt::format("weights row {} must hold {} numbers", r, spec.total_dim()));
    }
    for (int c = 0; c < spec.total_dim(); ++c) {
      const auto& v = row[static_cast<std::size_t>(c)];
      if (!v.is_number()) fail(fmt::format("weights[{}][{}] is not a number: {}", r, c, v.dump()));
      w(r, c) = v.get<double>();
    }
  }
  TrainingInfo info;
  if (j.contains("training")) {
    const auto& t = j["training"];
    if (!t.is_object()) fail("key 'training' must be an object");
    try {
      info.plant = t.value("plant", std::string());
      if (t.contains("plant_parameters")) {
        for (const auto& [k, v] : t["plant_parameters"].items())
          info.plant_parameters[k] = v.get<double>();
      }
      info.seed = t.value("seed", std::uint64_t{0});
      info.train_points = t.value("train_points", 0);
      info.test_points = t.value("test_points", 0);
      info.sigma_u = t.value("sigma_u", 0.0);
      info.noise_sigma = t.value("noise_sigma", std::vector<double>{});
      info.alpha = t.value("alpha", 0.0);
      info.alpha_mode = t.value("alpha_mode", std::string("fixed"));
      info.rank = t.value("rank", 0);
      info.condition_number = t.value("condition_number", 0.0);
      info.train_rmse = t.value("train_rmse", 0.0);
      if (t.contains("test_rmse") && !t["test_rmse"].is_null()) {
        info.test_rmse = t["test_rmse"].get<double>();
      }
      info.restarts = t.value("restarts", 0);
    } catch (const nlohmann::json::exception& e) {
      fail(std::string("key 'training' has a value of the wrong type (") + e.what() + ")");
    }
  }
  try {
    return Model(std::move(spec), w, std::move(names), std::move(info));
  } catch (const InputError& e) {
    fail(e.what());
  }
  throw std::logic_error("unreachable");
}

void Model::save(const std::filesystem::path& path) const {
  const std::string text = to_json().dump(2) + "\n";
  write_file_atomically(path, [&](std::ostream& out) { out << text; });
}

Model Model::load(const std::filesystem::path& path) {
  const std::string text = read_file(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Translate the byte offset into a line number.
    const std::size_t upto = std::min<std::size_t>(e.byte, text.size());
    const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(upto), '\n');
    throw InputError(fmt::format("{}:{}: malformed JSON ({})", path.string(), line,
                                 upto >= text.size() ? "truncated file" : "syntax error"));
  }
  return from_json(j, path.string());
}

}  // namespace ngrc
