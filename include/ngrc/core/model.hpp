// A trained NG-RC model: the feature spec plus the output weights W, split
// as in Eq. 14-15 into the control block W_u and the state block W_X:
//
//     W = [ W_u | W_X ],     Y_hat[i+1] = F_hat(X_i) + W_u u_i,
//     F_hat(X_i) = W_X O_X,i.
//
// In the increment form (spec().increment, the NG-RC of Gauthier et al.
// 2021) W predicts the step dY_i = Y[i+1] - Y[i]:
//
//     Y_hat[i+1] = Y_i + F_hat(X_i) + W_u u_i,
//
// u still enters linearly, so the control law keeps its form (controller.hpp).
// An autonomous model (control_dim 0, for forecasting) has no W_u.
//
// Models are saved as versioned JSON ("format": "ngrc-model", "version": 2)
// holding the plant, the spec (with its user terms as text, the state names
// and the form), the feature names, W and the training metadata. Version 1
// files (no terms, state names or form) still load. A model trained from
// recorded data (train_from_segments) has the optional training.data object
// (DataSource: files, column mapping, segments) and no training.plant.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "ngrc/core/features.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/random.hpp"

namespace ngrc {

/// The recorded data a model was trained on (train_from_segments): the files
/// and the column mapping (trajectory.hpp, ColumnMapping). Stored as the
/// optional "data" object of the model file's "training" block.
struct DataSource {
  std::vector<std::string> files;
  std::vector<std::string> controls;
  std::vector<std::string> observe;
  std::vector<std::string> outputs;
  int segments = 0;  ///< segments over all files
  bool operator==(const DataSource&) const = default;
};

/// How a model was trained; stored with it and echoed in summaries.
struct TrainingInfo {
  /// The plant trained on, as Plant::spec() gives it (name and parameter
  /// values, or its equations); an empty name and no equations: none recorded.
  PlantSpec plant;
  std::uint64_t seed = 0;
  int train_points = 0;
  int test_points = 0;
  double sigma_u = 0.0;
  std::vector<double> noise_sigma;
  double alpha = 0.0;
  std::string alpha_mode = "fixed";  ///< "fixed" or "auto"
  int rank = 0;
  double condition_number = 0.0;
  double train_rmse = 0.0;
  std::optional<double> test_rmse;
  int restarts = 0;
  /// Pooled one-step NRMSE on the training / held-out samples (train.hpp);
  /// absent in files written before they were recorded.
  std::optional<double> train_nrmse;
  std::optional<double> test_nrmse;
  /// Trained from recorded data (then `plant` is empty): where they came from.
  std::optional<DataSource> data;
};

class Model {
 public:
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  /// `weights` is d_out x total_dim(); throws InputError if the shape does not
  /// match the spec or a weight is not finite.
  Model(FeatureSpec spec, Eigen::MatrixXd weights, std::vector<std::string> feature_names,
        TrainingInfo info);

  /// The same model retrained: new weights and training info, the spec and
  /// the feature names kept, in the model's own storage (a Trainer does this
  /// for model after model without allocating). Throws InputError as the
  /// constructor for the weights' shape or a non-finite weight, and then
  /// leaves the model as it was.
  void set_training(const Eigen::MatrixXd& weights, const TrainingInfo& info);

  [[nodiscard]] const FeatureSpec& spec() const { return spec_; }
  [[nodiscard]] const RowMatrix& weights() const { return w_; }
  [[nodiscard]] const std::vector<std::string>& feature_names() const { return names_; }
  [[nodiscard]] const TrainingInfo& info() const { return info_; }
  /// W_u: d_out x d_u.
  [[nodiscard]] Eigen::MatrixXd control_weights() const;
  /// W_X: d_out x (total_dim - d_u).
  [[nodiscard]] Eigen::MatrixXd state_weights() const;

  /// F_hat = W_X O_X (the prediction without control). No allocation.
  void predict_free(std::span<const double> state_features, std::span<double> out) const noexcept;
  /// W O_total = F_hat + W_u u (Eq. 14): Y_hat[i+1], or dY_hat_i for an
  /// increment model.
  void predict(std::span<const double> state_features, std::span<const double> u,
               std::span<double> out) const noexcept;
  /// Y_hat[i+1] in both forms: predict(), plus Y_i (`y`) for an increment
  /// model. No allocation.
  void predict_next(std::span<const double> state_features, std::span<const double> u,
                    std::span<const double> y, std::span<double> out) const noexcept;

  /// The model with W -> W + dW, dW_jk ~ N(0, sigma^2) drawn once (Sec. VI C),
  /// row by row. With `perturb_control_weights` false, W_u is left as learned.
  [[nodiscard]] Model perturbed(double sigma, Rng& rng, bool perturb_control_weights) const;
  /// perturbed() in place: the same draws, the same weights, no allocation.
  /// Throws InputError for a bad sigma or a weight the step makes non-finite,
  /// and then leaves the model (not the stream) as it was.
  void perturb(double sigma, Rng& rng, bool perturb_control_weights);

  /// Throws InputError if the spec does not fit `plant` (state or control
  /// dimension, state names), naming both. An autonomous model (control_dim
  /// 0) fits a plant with controls: it forecasts the plant left uncontrolled.
  /// PlantCompatibility makes the same check for many models.
  void check_compatible(const Plant& plant) const;

  [[nodiscard]] nlohmann::json to_json() const;
  /// Parses a model document; `where` (a file name) prefixes every error.
  [[nodiscard]] static Model from_json(const nlohmann::json& j, const std::string& where);
  /// Writes atomically (temporary file, then rename).
  void save(const std::filesystem::path& path) const;
  /// Throws InputError naming the file (and line, for a JSON syntax error).
  /// The text is checked before it is parsed: valid UTF-8, at most 64 levels
  /// of nesting, finite numbers, no repeated key in an object. Every key is
  /// known (unknown ones, also inside "training", are errors), integers are
  /// JSON integers checked in range before narrowing, and messages quote at
  /// most ~60 characters of a value.
  [[nodiscard]] static Model load(const std::filesystem::path& path);

 private:
  FeatureSpec spec_;
  RowMatrix w_;
  std::vector<std::string> names_;
  TrainingInfo info_;
};

/// Model::check_compatible against one plant, for many models: the plant's
/// dimensions, name, spec and state names, and the feature names that a spec
/// gives on them, are read once (BatchClosedLoop::set checks the model of
/// every slot; building the names per model was 2% of `ngrc reproduce`).
class PlantCompatibility {
 public:
  /// Reads `plant`; `spec` is the spec most checked models have (others are
  /// checked too, their feature names built per check).
  PlantCompatibility(const Plant& plant, const FeatureSpec& spec);
  /// model.check_compatible(plant): the same verdict, the same message.
  void check(const Model& model) const;

 private:
  std::string name_;
  int state_dim_ = 0;
  int control_dim_ = 0;
  PlantSpec plant_spec_;
  std::vector<std::string> state_names_;
  FeatureSpec spec_;
  std::vector<std::string> feature_names_;  // spec_'s on state_names_; empty: not built
};

}  // namespace ngrc
