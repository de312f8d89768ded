#include "ngrc/core/model.hpp"

#include <fmt/format.h>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "json_read.hpp"
#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc {

namespace {
// Version 2 added features.state_names, features.terms, features.increment
// and training.plant_equations / plant_continuous_time; version 1 files are
// read with their defaults (no terms, the direct form).
// training.data (recorded data, train_from_segments) is an optional key of
// version 2: a file without it is what version 2 always was.
constexpr int kModelVersion = 2;
constexpr const char* kModelFormat = "ngrc-model";
}  // namespace

namespace {

// Throws InputError unless `weights` is d_out x total_dim of `spec` and finite.
void check_weights(const FeatureSpec& spec, const Eigen::MatrixXd& weights) {
  if (weights.rows() != spec.output_dim() || weights.cols() != spec.total_dim()) {
    throw InputError(fmt::format("model: weights are {} x {}, the features need {} x {}",
                                 weights.rows(), weights.cols(), spec.output_dim(),
                                 spec.total_dim()));
  }
  if (!weights.allFinite()) throw InputError("model: weights contain NaN or inf");
}

}  // namespace

Model::Model(FeatureSpec spec, Eigen::MatrixXd weights, std::vector<std::string> feature_names,
             TrainingInfo info)
    : spec_(std::move(spec)), names_(std::move(feature_names)), info_(std::move(info)) {
  spec_.validate();
  check_weights(spec_, weights);
  if (static_cast<int>(names_.size()) != spec_.total_dim()) {
    throw InputError(
        fmt::format("model: {} feature names for {} features", names_.size(), spec_.total_dim()));
  }
  w_ = weights;
}

void Model::set_training(const Eigen::MatrixXd& weights, const TrainingInfo& info) {
  check_weights(spec_, weights);
  w_ = weights;
  info_ = info;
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

void Model::predict_next(std::span<const double> state_features, std::span<const double> u,
                         std::span<const double> y, std::span<double> out) const noexcept {
  predict(state_features, u, out);
  if (!spec_.increment) return;
  for (Eigen::Index r = 0; r < w_.rows(); ++r) {
    out[static_cast<std::size_t>(r)] += y[static_cast<std::size_t>(r)];
  }
}

Model Model::perturbed(double sigma, Rng& rng, bool perturb_control_weights) const {
  Model out(*this);
  out.perturb(sigma, rng, perturb_control_weights);
  return out;
}

void Model::perturb(double sigma, Rng& rng, bool perturb_control_weights) {
  if (!std::isfinite(sigma) || sigma < 0.0) {
    throw InputError(fmt::format("model error: sigma must be finite and >= 0, got {}", sigma));
  }
  // W + dW row by row, as the draws have always been made; `apply` false
  // only tests that every perturbed weight is finite.
  const auto step = [&](Rng& draws, bool apply) {
    for (Eigen::Index r = 0; r < w_.rows(); ++r) {
      for (Eigen::Index c = 0; c < w_.cols(); ++c) {
        const bool is_control = c < spec_.control_dim;
        if (!is_control || perturb_control_weights) {
          const double v = w_(r, c) + draws.normal(sigma);
          if (!apply && !std::isfinite(v)) return false;
          if (apply) w_(r, c) = v;
        }
      }
    }
    return true;
  };
  // Every normal draw has |z| < 15 (the ziggurat's tail ends at
  // r - ln(2^-53) / r = 14.1, random.hpp), so below this reach no weight can
  // leave the doubles. Beyond it a copy of the stream tests first, so that a
  // refused step leaves the weights as they were.
  const double reach = w_.cwiseAbs().maxCoeff() + 16.0 * sigma;
  if (!(reach <= 0x1p1000)) {
    Rng probe = rng;
    if (!step(probe, false)) {
      throw InputError(
          fmt::format("model error: sigma = {} makes a weight non-finite (the largest is {})",
                      sigma, w_.cwiseAbs().maxCoeff()));
    }
  }
  step(rng, true);
}

void Model::check_compatible(const Plant& plant) const {
  PlantCompatibility(plant, spec_).check(*this);
}

PlantCompatibility::PlantCompatibility(const Plant& plant, const FeatureSpec& spec)
    : name_(plant.name()),
      state_dim_(plant.state_dim()),
      control_dim_(plant.control_dim()),
      plant_spec_(plant.spec()),
      state_names_(plant.state_names()),
      spec_(spec) {
  // The names are built only where check() gets to them: a spec for another
  // state dimension fails the first test.
  if (spec_.state_dim == state_dim_) feature_names_ = spec_.feature_names(state_names_);
}

void PlantCompatibility::check(const Model& model) const {
  const FeatureSpec& spec = model.spec();
  const TrainingInfo& info = model.info();
  if (spec.state_dim != state_dim_ || (spec.control_dim != control_dim_ && spec.control_dim != 0)) {
    throw InputError(fmt::format(
        "model features are for state_dim {} and control_dim {}, but plant '{}' has {} and {}",
        spec.state_dim, spec.control_dim, name_, state_dim_, control_dim_));
  }
  if (!info.plant.name.empty() && info.plant.name != name_) {
    throw InputError(
        fmt::format("model was trained on plant '{}', not '{}'", info.plant.name, name_));
  }
  if (!info.plant.equations.empty()) {
    if (plant_spec_.equations != info.plant.equations ||
        plant_spec_.continuous_time != info.plant.continuous_time) {
      throw InputError(fmt::format("model was trained on the {} [{}], not on plant '{}'",
                                   info.plant.continuous_time ? "flow" : "map",
                                   fmt::join(info.plant.equations, "; "), name_));
    }
  }
  if (!spec.state_names.empty() && spec.state_names != state_names_) {
    throw InputError(fmt::format("model was trained on states [{}], plant '{}' has [{}]",
                                 fmt::join(spec.state_names, ", "), name_,
                                 fmt::join(state_names_, ", ")));
  }
  const bool built = !feature_names_.empty() && spec == spec_;
  const std::vector<std::string> expected =
      built ? std::vector<std::string>{} : spec.feature_names(state_names_);
  const std::vector<std::string>& names = built ? feature_names_ : expected;
  if (names != model.feature_names()) {
    throw InputError(fmt::format("model feature names [{}] do not match the plant's [{}]",
                                 fmt::join(model.feature_names(), ", "), fmt::join(names, ", ")));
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
      {"plant", info_.plant.name},
      {"plant_parameters", info_.plant.parameters},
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
  if (!info_.plant.equations.empty()) {
    training["plant_equations"] = info_.plant.equations;
    training["plant_continuous_time"] = info_.plant.continuous_time;
  }
  // Optional keys; an infinite NRMSE (a target of zero spread) is null.
  for (const auto& [key, value] :
       {std::pair{"train_nrmse", &info_.train_nrmse}, std::pair{"test_nrmse", &info_.test_nrmse}}) {
    if (*value) training[key] = std::isfinite(**value) ? nlohmann::json(**value) : nullptr;
  }
  if (info_.data) {
    const DataSource& d = *info_.data;
    training["data"] = {{"files", d.files},
                        {"controls", d.controls},
                        {"observe", d.observe},
                        {"outputs", d.outputs},
                        {"segments", d.segments}};
  }
  nlohmann::json features;
  ngrc::to_json(features, spec_);
  return {{"format", kModelFormat},  {"version", kModelVersion}, {"features", features},
          {"feature_names", names_}, {"weights", weights},       {"training", training}};
}

Model Model::from_json(const nlohmann::json& j, const std::string& where) {
  using namespace json_read;
  auto fail = [&](const std::string& msg) { throw InputError(where + ": " + msg); };
  if (!j.is_object()) fail("a model file must hold a JSON object, got " + brief(j));
  check_keys(j, {"format", "version", "features", "feature_names", "weights", "training"}, where,
             "");
  for (const char* key : {"format", "version", "features", "feature_names", "weights"}) {
    if (!j.contains(key)) fail(std::string("missing key '") + key + "'");
  }
  if (!j["format"].is_string() || j["format"].get<std::string>() != kModelFormat) {
    fail("key 'format' must be \"ngrc-model\", got " + brief(j["format"]));
  }
  const auto& version = j["version"];
  const bool known_version =
      version.is_number_integer() &&
      (version.get<long long>() == 1 || version.get<long long>() == kModelVersion);
  if (!known_version) {
    fail("unsupported model version " + brief(j["version"]) +
         " (this build reads versions 1 and 2)");
  }
  FeatureSpec spec = feature_spec_from_json(j["features"], where);
  const auto& nj = j["feature_names"];
  if (!nj.is_array()) fail("key 'feature_names' must be an array of strings, got " + brief(nj));
  std::vector<std::string> names;
  for (std::size_t k = 0; k < nj.size(); ++k) {
    names.push_back(get_string(nj[k], where, fmt::format("feature_names[{}]", k)));
  }
  const auto& wj = j["weights"];
  if (!wj.is_array() || static_cast<int>(wj.size()) != spec.output_dim()) {
    fail(fmt::format("key 'weights' must be an array of {} rows, got {}", spec.output_dim(),
                     brief(wj)));
  }
  Eigen::MatrixXd w(spec.output_dim(), spec.total_dim());
  for (int r = 0; r < spec.output_dim(); ++r) {
    const auto& row = wj[static_cast<std::size_t>(r)];
    if (!row.is_array() || static_cast<int>(row.size()) != spec.total_dim()) {
      fail(fmt::format("weights row {} must hold {} numbers, got {}", r, spec.total_dim(),
                       brief(row)));
    }
    for (int c = 0; c < spec.total_dim(); ++c) {
      w(r, c) =
          get_double(row[static_cast<std::size_t>(c)], where, fmt::format("weights[{}][{}]", r, c));
    }
  }
  TrainingInfo info;
  if (j.contains("training")) {
    const auto& t = j["training"];
    if (!t.is_object()) fail("key 'training' must be an object, got " + brief(t));
    check_keys(t,
               {"plant", "plant_parameters", "plant_equations", "plant_continuous_time", "seed",
                "train_points", "test_points", "sigma_u", "noise_sigma", "alpha", "alpha_mode",
                "rank", "condition_number", "train_rmse", "test_rmse", "restarts", "train_nrmse",
                "test_nrmse", "data"},
               where, "training");
    constexpr long long kIntMax = std::numeric_limits<int>::max();
    auto has = [&](const char* key) { return t.contains(key); };
    auto name = [](const char* key) { return std::string("training.") + key; };
    if (has("plant")) info.plant.name = get_string(t["plant"], where, name("plant"));
    if (has("plant_equations")) {
      info.plant.equations = get_string_list(t["plant_equations"], where, name("plant_equations"));
    }
    if (has("plant_continuous_time")) {
      info.plant.continuous_time =
          get_bool(t["plant_continuous_time"], where, name("plant_continuous_time"));
    }
    if (has("plant_parameters")) {
      const auto& p = t["plant_parameters"];
      if (!p.is_object())
        fail("key 'training.plant_parameters' must be an object, got " + brief(p));
      for (const auto& [k, v] : p.items()) {
        info.plant.parameters[k] = get_double(v, where, "training.plant_parameters." + k);
      }
    }
    if (has("seed")) info.seed = get_unsigned(t["seed"], where, name("seed"));
    auto count = [&](const char* key, int& field) {
      if (has(key)) field = static_cast<int>(get_integer(t[key], 0, kIntMax, where, name(key)));
    };
    count("train_points", info.train_points);
    count("test_points", info.test_points);
    count("rank", info.rank);
    count("restarts", info.restarts);
    if (has("sigma_u")) info.sigma_u = get_double(t["sigma_u"], where, name("sigma_u"));
    if (has("noise_sigma")) {
      info.noise_sigma = get_double_list(t["noise_sigma"], where, name("noise_sigma"));
    }
    if (has("alpha")) info.alpha = get_double(t["alpha"], where, name("alpha"));
    if (has("alpha_mode")) {
      info.alpha_mode = get_string(t["alpha_mode"], where, name("alpha_mode"));
      if (info.alpha_mode != "fixed" && info.alpha_mode != "auto") {
        fail(fmt::format("key 'training.alpha_mode' must be \"fixed\" or \"auto\", got {}",
                         brief(t["alpha_mode"])));
      }
    }
    // JSON has no infinity: an infinite condition number is written as null.
    if (has("condition_number")) {
      info.condition_number =
          t["condition_number"].is_null()
              ? std::numeric_limits<double>::infinity()
              : get_double(t["condition_number"], where, name("condition_number"));
    }
    if (has("train_rmse")) info.train_rmse = get_double(t["train_rmse"], where, name("train_rmse"));
    if (has("test_rmse") && !t["test_rmse"].is_null()) {
      info.test_rmse = get_double(t["test_rmse"], where, name("test_rmse"));
    }
    for (const auto& [key, field] :
         {std::pair{"train_nrmse", &info.train_nrmse}, std::pair{"test_nrmse", &info.test_nrmse}}) {
      if (has(key)) {
        *field = t[key].is_null() ? std::numeric_limits<double>::infinity()
                                  : get_double(t[key], where, name(key));
      }
    }
    if (has("data")) {
      const auto& d = t["data"];
      if (!d.is_object()) fail("key 'training.data' must be an object, got " + brief(d));
      check_keys(d, {"files", "controls", "observe", "outputs", "segments"}, where,
                 "training.data");
      for (const char* key : {"files", "controls", "observe", "outputs", "segments"}) {
        if (!d.contains(key)) fail(std::string("missing key 'training.data.") + key + "'");
      }
      DataSource source;
      const auto dname = [](const char* key) { return std::string("training.data.") + key; };
      source.files = get_string_list(d["files"], where, dname("files"));
      source.controls = get_string_list(d["controls"], where, dname("controls"));
      source.observe = get_string_list(d["observe"], where, dname("observe"));
      source.outputs = get_string_list(d["outputs"], where, dname("outputs"));
      source.segments =
          static_cast<int>(get_integer(d["segments"], 0, kIntMax, where, dname("segments")));
      info.data = std::move(source);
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
  return from_json(json_read::parse_json_document(text, path.string()), path.string());
}

}  // namespace ngrc
