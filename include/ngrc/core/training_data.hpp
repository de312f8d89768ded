// Training and test data for the NG-RC (Sec. VI A):
//
//  - the initial condition is drawn uniformly from the sampling region: the
//    plant's default (for the Henon map, its trapping region) or the box
//    [box_lower, box_upper] of the options;
//  - the map is iterated with a random perturbation u_i ~ N(0, sigma_u^2) on
//    every control input, and optional process noise d_i ~ N(0, sigma_d^2) on
//    every state component;
//  - the state escapes when it leaves the region (EscapeTest::region, the
//    default) or diverges (non-finite or beyond escape_bound). What happens
//    then is EscapeAction:
//      segment (default): the escape ends the current segment, which keeps
//        every state before the escaped one, and a new initial condition
//        starts the next segment;
//      discard (the paper's rule): the whole trajectory is thrown away and a
//        new one is drawn, until one runs the full length without escaping;
//  - the samples (O_total,i, Y_{i+1}) of all segments, in order, are split
//    into the first M_train (training) and the next M_test (test) ones.
//
// With k > 1 delay taps the first (k-1)s iterations of every segment only
// fill the delay line and produce no sample: the taps never reach across a
// segment boundary, and a segment no longer than the delay line contributes
// nothing.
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

/// When a training trajectory counts as escaped.
enum class EscapeTest {
  diverge,  ///< the state is non-finite or beyond escape_bound in some component
  region,   ///< the state leaves the sampling region (or diverges)
};
template <>
struct EnumNames<EscapeTest> {
  static constexpr std::array<std::pair<EscapeTest, std::string_view>, 2> list{
      {{EscapeTest::diverge, "diverge"}, {EscapeTest::region, "region"}}};
};

/// What an escape does to the data collected so far.
enum class EscapeAction {
  segment,  ///< end the segment, keep its samples, start a new one
  discard,  ///< discard the whole trajectory and start again (Sec. VI A)
};
template <>
struct EnumNames<EscapeAction> {
  static constexpr std::array<std::pair<EscapeAction, std::string_view>, 2> list{
      {{EscapeAction::segment, "segment"}, {EscapeAction::discard, "discard"}}};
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
  int train_points = 10;            ///< M_train
  int test_points = 0;              ///< M_test
  double sigma_u = 0.1;             ///< standard deviation of the training perturbation u
  std::vector<double> noise_sigma;  ///< process noise per state component (empty: none)
  /// discard: give up after this many escapes. segment: give up after this
  /// many escapes of segments that added no sample (a segment that adds one
  /// is progress, so long data sets never run out of restarts).
  int max_restarts = 100000;
  EscapeTest escape = EscapeTest::region;          ///< the paper's rule: leaving the region
  double escape_bound = 1e3;                       ///< |X_k| beyond this always counts as escaped
  EscapeAction on_escape = EscapeAction::segment;  ///< discard: the paper's rule
  /// The sampling box (one value per state component; both empty: the plant's
  /// sampling region). Used for the initial conditions and the region test.
  std::vector<double> box_lower;
  std::vector<double> box_upper;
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
    v("on_escape", on_escape, kAny,
      "segment | discard: an escape ends a segment and keeps its data, or discards the whole "
      "trajectory (the paper's rule)");
    v("box_lower", box_lower, kAny,
      "lower corner of the sampling box, one per state component (empty: the plant's region)");
    v("box_upper", box_upper, kAny,
      "upper corner of the sampling box, one per state component (empty: the plant's region)");
  }
  /// Throws InputError naming the field; `plant` checks the sizes of
  /// noise_sigma, box_lower and box_upper.
  void validate(const Plant& plant) const;
  /// The region of starts and of the escape test: the box if given, else
  /// plant.sampling_region().
  [[nodiscard]] Region region(const Plant& plant) const;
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

/// One uninterrupted piece of trajectory: states X_0 .. X_N (N+1 rows) and
/// the inputs u_0 .. u_{N-1} (N rows) that drove it.
struct TrainingSegment {
  Eigen::MatrixXd states;
  Eigen::MatrixXd controls;
  bool escaped = false;  ///< it ended because the next state escaped
};

struct TrainingData {
  Dataset train;
  Dataset test;
  /// The kept trajectory pieces, in the order their samples appear in train
  /// then test. discard: exactly one (none if incomplete).
  std::vector<TrainingSegment> segments;
  int restarts = 0;       ///< escapes: discarded trajectories, or segments ended by one
  bool complete = false;  ///< false if max_restarts was exhausted
  int warmup = 0;         ///< (k-1) s: steps of each segment that only fill the delay line
  /// Where sample `sample` (0-based over train then test) comes from: the
  /// segment, and the row i of its states that is X_i (its target is X_{i+1}
  /// and its input row i of the controls).
  [[nodiscard]] std::pair<int, Eigen::Index> sample_origin(Eigen::Index sample) const;
};

/// Generates one dataset. The Rng is advanced; the result is a pure function
/// of its state, the plant, the spec and the options.
[[nodiscard]] TrainingData generate_training_data(const Plant& plant, const FeatureSpec& spec,
                                                  const TrainingDataOptions& options, Rng& rng);

/// generate_training_data for many datasets of one plant, spec and options:
/// the checks, the sampling region, the feature builder (user terms are
/// compiled once) and the scratch buffers are made once, and each dataset is
/// written into the storage of the previous one. generate(rng, out) gives
/// exactly what generate_training_data(plant, spec, options, rng) gives
/// (generate_training_data is this class, used once). Once `out` has held a
/// dataset of the same shape (the same segment lengths), generating another
/// allocates nothing. Holds `plant` by reference; one generator per thread.
class TrainingDataGenerator {
 public:
  /// Throws InputError as generate_training_data.
  TrainingDataGenerator(const Plant& plant, const FeatureSpec& spec,
                        const TrainingDataOptions& options);
  void generate(Rng& rng, TrainingData& out);
  /// Writes data.train and data.test again from data.segments, as generate()
  /// wrote them: for a dataset of this generator whose states were changed
  /// afterwards (measurement noise added to every state, Fig. 3). The samples
  /// are dataset_from_segments' split after train_points, written in place
  /// (no allocation when the shapes are those of the last call). Throws
  /// InputError if the segments do not fit this generator's plant, or do not
  /// hold train_points + test_points samples.
  void rewrite_datasets(TrainingData& data);

 private:
  // One step from x_: draws u_ and the noise into next_; true if next_ escaped.
  bool step(Rng& rng);
  // step() for the one-input Henon map: HenonMap::step and advance() inline,
  // the same operations and draws in the same order (the same bits).
  bool step_henon(Rng& rng);
  // That step from (x, y): draws u, writes the next state; true if it escaped.
  bool henon_step(Rng& rng, double x, double y, double& u, std::array<double, 2>& next) const;
  // The discard rule's whole trajectory of `steps` steps for the Henon map,
  // from the state in states[0] and states[steps + 1] (column-major
  // (steps + 1) x 2 states, steps x 1 controls), until the first escape; true
  // if it escaped. The same draws and bits as step_henon, step by step.
  bool henon_trajectory(Rng& rng, double* states, double* controls, Eigen::Index steps) const;
  // The samples of out.segments[0 .. used) into out.train and out.test.
  void write_datasets(std::size_t used, TrainingData& out);

  const Plant& plant_;
  FeatureSpec spec_;
  TrainingDataOptions options_;
  Region region_;
  FeatureBuilder builder_;
  ObservationHistory history_;
  std::vector<double> x_, next_, u_, row_, lin_, seg_states_, seg_controls_;
  // The plant is the one-input HenonMap: its a, b, g, and sigma_d per component.
  bool henon_ = false;
  double henon_a_ = 0.0, henon_b_ = 0.0, henon_g_ = 0.0;
  double noise_x_ = 0.0, noise_y_ = 0.0;
};

/// The feature/target pairs of a recorded trajectory: states (N+1 rows) and
/// controls (N rows), as measured on a real plant. Samples start once the
/// delay line is full.
[[nodiscard]] Dataset dataset_from_trajectory(const FeatureSpec& spec,
                                              const Eigen::MatrixXd& states,
                                              const Eigen::MatrixXd& controls);

/// The union of dataset_from_trajectory over the segments, in order: every
/// segment fills its own delay line, so no sample has taps from two segments.
[[nodiscard]] Dataset dataset_from_segments(const FeatureSpec& spec,
                                            const std::vector<TrainingSegment>& segments);

/// Moves the first `train_points` samples of `all` into `train`: the storage
/// is shrunk in place (realloc), so a large design is never held twice.
/// `all` is left empty; take the held-out samples from it first.
void split_off_training(Dataset& all, Eigen::Index train_points, Dataset& train);

}  // namespace ngrc
