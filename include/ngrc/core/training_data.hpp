// Training and test data for the NG-RC (Sec. VI A):
//
//  - the initial condition is drawn uniformly from the plant's sampling
//    region (for the Henon map, its trapping region);
//  - the map is iterated with a random perturbation u_i ~ N(0, sigma_u^2) on
//    every control input, and optional process noise d_i ~ N(0, sigma_d^2) on
//    every state component;
//  - if the state leaves the region (EscapeTest::region, the default) or
//    diverges (non-finite or beyond escape_bound), the whole dataset is
//    discarded and a new initial condition is drawn;
//  - the samples (O_total,i, Y_{i+1}) are split into the first M_train
//    (training) and the next M_test (test) ones.
//
// With k > 1 delay taps the first (k-1)s iterations only fill the delay line
// and produce no sample.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string_view>
#include <utility>
#include <vector>

#include "ngrc/core/enum_names.hpp"
#include "ngrc/core/features.hpp"
#include "ngrc/core/fields.hpp"
#include "ngrc/core/plant.hpp"

namespace ngrc {

/// When a training trajectory counts as escaped (and is discarded whole, with
/// a new initial condition drawn).
enum class EscapeTest {
  diverge,  ///< the state is non-finite or beyond escape_bound in some component
  region,   ///< the state leaves the sampling region (or diverges)
};
template <>
struct EnumNames<EscapeTest> {
  static constexpr std::array<std::pair<EscapeTest, std::string_view>, 2> list{
      {{EscapeTest::diverge, "diverge"}, {EscapeTest::region, "region"}}};
};

/// Caps of TrainingDataOptions. One dataset keeps the whole trajectory and
/// the feature matrix, (M_train + M_test) x (n_total + d_s + d_u) doubles;
/// kMaxTrainingValues bounds that product (at both count caps and the paper's
/// 7 features it is 2e8 values, 1.6 GB).
inline constexpr int kMaxTrainPoints = 10'000'000;
inline constexpr int kMaxTestPoints = 10'000'000;
inline constexpr long long kMaxTrainingValues = 250'000'000;  // 2 GB of doubles
inline constexpr int kMaxRestarts = 10'000'000;

struct TrainingDataOptions {
  int train_points = 10;                   ///< M_train
  int test_points = 0;                     ///< M_test
  double sigma_u = 0.1;                    ///< standard deviation of the training perturbation u
  std::vector<double> noise_sigma;         ///< process noise per state component (empty: none)
  int max_restarts = 100000;               ///< give up after this many escapes
  EscapeTest escape = EscapeTest::region;  ///< the paper's rule: leaving the region
  double escape_bound = 1e3;               ///< |X_k| beyond this always counts as escaped
  template <class V>
  void visit_fields(V& v) {
    v("points", train_points, Limits{1, kMaxTrainPoints}, "M_train: training samples");
    v("test_points", test_points, Limits{0, kMaxTestPoints}, "M_test: held-out samples");
    v("sigma_u", sigma_u, kNonNegative, "sigma_u of the training perturbation u");
    v("noise", noise_sigma, kNonNegative,
      "process noise sigma_d per state component during training (empty: none)");
    v("max_restarts", max_restarts, Limits{0, kMaxRestarts},
      "escapes before a dataset is given up");
    v("escape", escape, kAny, "diverge | region: when a data trajectory is discarded");
    v("escape_bound", escape_bound, kPositive, "|state| beyond this counts as escaped");
  }
  /// Throws InputError naming the field; `plant` checks noise_sigma's size.
  void validate(const Plant& plant) const;
  /// As validate(plant), and also the size of the dataset for features of
  /// `spec` (kMaxTrainingValues).
  void validate(const Plant& plant, const FeatureSpec& spec) const;
};

/// Feature/target pairs: column j of `features` is O_total,i and column j of
/// `targets` is Y_{i+1}.
struct Dataset {
  Eigen::MatrixXd features;  ///< n_total x M
  Eigen::MatrixXd targets;   ///< d_out x M
  [[nodiscard]] int size() const { return static_cast<int>(features.cols()); }
};

struct TrainingData {
  Dataset train;
  Dataset test;
  Eigen::MatrixXd states;    ///< the kept trajectory, one state per row
  Eigen::MatrixXd controls;  ///< the perturbations applied, one per row
  int restarts = 0;          ///< how many trajectories escaped and were discarded
  bool complete = false;     ///< false if max_restarts was exhausted
};

/// Generates one dataset. The Rng is advanced; the result is a pure function
/// of its state, the plant, the spec and the options.
[[nodiscard]] TrainingData generate_training_data(const Plant& plant, const FeatureSpec& spec,
                                                  const TrainingDataOptions& options, Rng& rng);

/// The feature/target pairs of a recorded trajectory: states (N+1 rows) and
/// controls (N rows), as measured on a real plant. Samples start once the
/// delay line is full.
[[nodiscard]] Dataset dataset_from_trajectory(const FeatureSpec& spec,
                                              const Eigen::MatrixXd& states,
                                              const Eigen::MatrixXd& controls);

}  // namespace ngrc
