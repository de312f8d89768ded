// The model file (Model::to_json / from_json, save / load) round trip, for
// random specs, random weights and random training records: what is read back
// must be the model that was written, bit for bit.
//
// The weights are drawn from the whole finite double range: random bit
// patterns (subnormals, huge and tiny exponents, every mantissa), signed
// zeros, the extremes, and ordinary values. A decimal writer that is not
// round-trip exact (e.g. 17 significant digits printed and re-read with
// rounding, or -0 written as 0) fails here.
#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "generators.hpp"
#include "ngrc/core/model.hpp"

namespace {

using ngrc::FeatureSpec;
using ngrc::Model;
using ngrc::TrainingInfo;
using ngrc_property::random_spec;
using ngrc_property::uniform;

double random_finite_double() {
  using Limits = std::numeric_limits<double>;
  switch (*rc::gen::inRange(0, 4)) {
    case 0: {  // any finite bit pattern
      const auto bits =
          *rc::gen::inRange<std::uint64_t>(0, std::numeric_limits<std::uint64_t>::max());
      const double v = std::bit_cast<double>(bits);
      return std::isfinite(v) ? v : std::bit_cast<double>(bits & 0x800FFFFFFFFFFFFFULL);
    }
    case 1:
      return *rc::gen::element(0.0, -0.0, Limits::min(), -Limits::min(), Limits::max(),
                               -Limits::max(), Limits::denorm_min(), -Limits::denorm_min(),
                               Limits::epsilon(), 1.0 / 3.0, 0.1);
    case 2: return uniform(-2.0, 2.0);
    default: return std::ldexp(uniform(-1.0, 1.0), *rc::gen::inRange(-1074, 1024));
  }
}

std::uint64_t bits(double v) {
  return std::bit_cast<std::uint64_t>(v);
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (bits(a[i]) != bits(b[i])) return false;
  return true;
}

Model random_model() {
  const FeatureSpec spec = random_spec();
  Eigen::MatrixXd w(spec.output_dim(), spec.total_dim());
  for (Eigen::Index r = 0; r < w.rows(); ++r)
    for (Eigen::Index c = 0; c < w.cols(); ++c) w(r, c) = random_finite_double();
  std::vector<std::string> state_names;
  for (int c = 0; c < spec.state_dim; ++c) state_names.push_back("s" + std::to_string(c));

  TrainingInfo info;
  info.plant.name = *rc::gen::element(std::string(), std::string("henon"), std::string("logistic"));
  const int parameters = *rc::gen::inRange(0, 4);
  for (int p = 0; p < parameters; ++p)
    info.plant.parameters["p" + std::to_string(p)] = random_finite_double();
  info.seed = *rc::gen::inRange<std::uint64_t>(0, std::numeric_limits<std::uint64_t>::max());
  info.train_points = *rc::gen::inRange(1, 1000000);
  info.test_points = *rc::gen::inRange(0, 1000000);
  info.sigma_u = std::abs(random_finite_double());
  const int noise = *rc::gen::inRange(0, 2) == 0 ? 0 : spec.state_dim;
  for (int c = 0; c < noise; ++c) info.noise_sigma.push_back(std::abs(random_finite_double()));
  info.alpha = std::abs(random_finite_double());
  info.alpha_mode = *rc::gen::element(std::string("fixed"), std::string("auto"));
  info.rank = *rc::gen::inRange(0, spec.total_dim() + 1);
  info.condition_number = std::abs(random_finite_double());
  info.train_rmse = std::abs(random_finite_double());
  if (*rc::gen::arbitrary<bool>()) info.test_rmse = std::abs(random_finite_double());
  info.restarts = *rc::gen::inRange(0, 1000);
  return Model(spec, w, spec.feature_names(state_names), info);
}

// The two models are the same, with every double compared bit for bit.
void check_same(const Model& a, const Model& b) {
  RC_ASSERT(a.spec() == b.spec());
  RC_ASSERT(bits(a.spec().constant_value) == bits(b.spec().constant_value));
  RC_ASSERT(a.feature_names() == b.feature_names());
  RC_ASSERT(a.weights().rows() == b.weights().rows());
  RC_ASSERT(a.weights().cols() == b.weights().cols());
  for (Eigen::Index r = 0; r < a.weights().rows(); ++r) {
    for (Eigen::Index c = 0; c < a.weights().cols(); ++c) {
      RC_ASSERT(bits(a.weights()(r, c)) == bits(b.weights()(r, c)));
    }
  }
  const TrainingInfo& x = a.info();
  const TrainingInfo& y = b.info();
  RC_ASSERT(x.plant.name == y.plant.name);
  RC_ASSERT(x.plant.equations == y.plant.equations);
  RC_ASSERT(x.plant.continuous_time == y.plant.continuous_time);
  RC_ASSERT(x.plant.parameters.size() == y.plant.parameters.size());
  for (const auto& [name, value] : x.plant.parameters) {
    RC_ASSERT(y.plant.parameters.count(name) == 1U);
    RC_ASSERT(bits(y.plant.parameters.at(name)) == bits(value));
  }
  RC_ASSERT(x.seed == y.seed);
  RC_ASSERT(x.train_points == y.train_points);
  RC_ASSERT(x.test_points == y.test_points);
  RC_ASSERT(bits(x.sigma_u) == bits(y.sigma_u));
  RC_ASSERT(same_bits(x.noise_sigma, y.noise_sigma));
  RC_ASSERT(bits(x.alpha) == bits(y.alpha));
  RC_ASSERT(x.alpha_mode == y.alpha_mode);
  RC_ASSERT(x.rank == y.rank);
  RC_ASSERT(bits(x.condition_number) == bits(y.condition_number));
  RC_ASSERT(bits(x.train_rmse) == bits(y.train_rmse));
  RC_ASSERT(x.test_rmse.has_value() == y.test_rmse.has_value());
  if (x.test_rmse) RC_ASSERT(bits(*x.test_rmse) == bits(*y.test_rmse));
  RC_ASSERT(x.restarts == y.restarts);
}

RC_GTEST_PROP(ModelJsonProperty, TextRoundTripIsBitExact, ()) {
  const Model model = random_model();
  const std::string text = model.to_json().dump();
  const Model back = Model::from_json(nlohmann::json::parse(text), "property");
  check_same(model, back);
  // And writing it again gives the same text.
  RC_ASSERT(back.to_json().dump() == text);
}

// A folder unique to this process, so parallel suites (release and asan) and
// parallel ctest jobs cannot collide.
const std::filesystem::path& temp_folder() {
  static const std::filesystem::path dir = [] {
    std::string pattern = (std::filesystem::path(::testing::TempDir()) /
                           ("ngrc-model-property-" + std::to_string(::getpid()) + "-XXXXXX"))
                              .string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    return std::filesystem::path(pattern);
  }();
  return dir;
}

RC_GTEST_PROP(ModelJsonProperty, FileRoundTripIsBitExact, ()) {
  const Model model = random_model();
  const auto path = temp_folder() / "model.json";
  model.save(path);
  check_same(model, Model::load(path));
}

class RemoveTempFolder : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(temp_folder(), ignored);
  }
};
const auto* const kRemoveTempFolder =
    ::testing::AddGlobalTestEnvironment(new RemoveTempFolder);  // NOLINT: gtest owns it

}  // namespace
