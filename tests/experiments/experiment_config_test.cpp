// Experiment files and --set overrides: the schema, its errors (file, line,
// key), plant parameters, caps, and overrides that must not change kind or
// name.
#include "ngrc/experiments/experiment_config.hpp"

#include <gtest/gtest.h>
#include <Eigen/SVD>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/random.hpp"
#include "ngrc/core/train.hpp"
#include "ngrc/experiments/experiments.hpp"

namespace {

const std::string kTask =
    "kind = \"control_task\"\nname = \"t\"\ntarget = \"fixed:2\"\nstart = \"fixed:1\"\n";
const std::string kSweep =
    "kind = \"noise_sweep\"\nname = \"s\"\ntarget = \"fixed:2\"\nstart = \"fixed:1\"\n";
const std::string kPrediction = "kind = \"prediction_sweep\"\nname = \"p\"\n";

std::string error_of(const std::string& text) {
  try {
    (void)ngrc::parse_experiment_config(text, "bad.toml");
  } catch (const ngrc::InputError& e) {
    return e.what();
  }
  return "no error";
}

std::string override_error(ngrc::ExperimentConfig& config, const std::string& assignment) {
  try {
    ngrc::apply_override(config, assignment, "--set");
  } catch (const ngrc::InputError& e) {
    return e.what();
  }
  return "no error";
}

#define EXPECT_HAS(text, part) EXPECT_NE((text).find(part), std::string::npos) << (text)

TEST(ExperimentConfig, UnknownKeyNamesKeyFileAndLine) {
  const auto msg = error_of(kSweep + "trials = 5\nk_stp = 0.1\n");
  EXPECT_HAS(msg, "bad.toml:6");
  EXPECT_HAS(msg, "k_stp");
}

TEST(ExperimentConfig, UnknownNestedKey) {
  const auto msg = error_of(kSweep + "[training]\npoints = 10\nsigma = 1\n");
  EXPECT_HAS(msg, "training.sigma");
  EXPECT_HAS(msg, "bad.toml:7");
}

// A prediction sweep sets M_train and sigma_d per grid point itself.
TEST(ExperimentConfig, SweptTrainingKeysAreNotSettings) {
  EXPECT_HAS(error_of(kPrediction + "[training]\npoints = 5\n"), "unknown key 'training.points'");
  EXPECT_HAS(error_of(kPrediction + "[training]\nnoise = []\n"), "unknown key 'training.noise'");
  EXPECT_EQ(error_of(kPrediction + "[training]\ntest_points = 7\nescape = \"region\"\n"),
            "no error");
}

TEST(ExperimentConfig, WrongTypeNamesKey) {
  const auto msg = error_of(kPrediction + "trials = \"many\"\n");
  EXPECT_HAS(msg, "bad.toml:3");
  EXPECT_HAS(msg, "'trials'");
  EXPECT_HAS(msg, "integer");
}

TEST(ExperimentConfig, OutOfRangeNamesKeyAndValue) {
  const auto msg = error_of(kSweep + "k_step = 0\n");
  EXPECT_HAS(msg, "'k_step'");
  EXPECT_HAS(msg, "got 0");
  const auto neg = error_of(kPrediction + "sigmas = [1e-3, -1]\n");
  EXPECT_HAS(neg, "sigmas[1]");
  // Checked on the exact value, not after narrowing to int.
  const auto big = error_of(kPrediction + "trials = 2147483648\n");
  EXPECT_HAS(big, "got 2147483648");
}

TEST(ExperimentConfig, AttractorBoxNamesFileLineAndKey) {
  const std::string head = "kind = \"attractor\"\nname = \"a\"\n";
  const auto size = error_of(head + "box_lower = [-1.0]\nbox_upper = [1.0]\n");
  EXPECT_HAS(size, "bad.toml:4: key 'box_upper'");
  EXPECT_HAS(size, "need 2 value(s) each");
  const auto order = error_of(head + "box_lower = [1.0, 0.0]\nbox_upper = [-1.0, 1.0]\n");
  EXPECT_HAS(order, "key 'box_upper'");
  EXPECT_HAS(order, "lower < upper");
  const auto one = error_of(head + "box_lower = [1.0, 0.0]\n");
  EXPECT_HAS(one, "key 'box_lower'");
}

TEST(ExperimentConfig, KindIsRequiredAndTheOldFigureKeyIsExplained) {
  EXPECT_HAS(error_of("trials = 3\n"), "missing key 'kind'");
  EXPECT_HAS(error_of("figure = \"fig7\"\n"), "'figure' is no longer read");
  const auto bad = error_of("kind = \"fig9\"\n");
  EXPECT_HAS(bad, "bad.toml:1: key 'kind'");
  EXPECT_HAS(bad, "attractor, prediction_sweep, control_task, noise_sweep or forecast");
}

TEST(ExperimentConfig, BadEnumAndCrossFieldErrors) {
  EXPECT_HAS(error_of(kPrediction + "noise = \"loud\"\n"), "key 'noise'");
  const auto cross = error_of(kPrediction + "m_train_min = 9\nm_train_max = 3\n");
  EXPECT_HAS(cross, "bad.toml:4: key 'm_train_max'");
  EXPECT_HAS(error_of(kSweep + "trials = [\n"), "bad.toml");
  const auto window = error_of(kSweep + "steps = 100\n");
  EXPECT_HAS(window, "key 'metrics.rmse_end': must be <= steps (100), got 150");
}

TEST(ExperimentConfig, NameMustBeASafeFileStem) {
  for (const char* name : {"../escaped", "a/b", "", ".hidden", "x y"}) {
    const auto msg = error_of(std::string("kind = \"attractor\"\nname = \"") + name + "\"\n");
    EXPECT_HAS(msg, "bad.toml:2: key 'name'");
  }
  EXPECT_HAS(error_of("kind = \"attractor\"\nname = \"" + std::string(65, 'a') + "\"\n"),
             "at most 64 characters");
  EXPECT_EQ(error_of("kind = \"attractor\"\nname = \"fig7_k_step_0.05\"\n"), "no error");
}

// [plant.parameters] holds only overrides of the named plant's defaults.
TEST(ExperimentConfig, PlantParametersOverrideOnlyTheNamedPlantsDefaults) {
  EXPECT_TRUE(ngrc::PlantConfig{}.parameters.empty());
  const auto config = ngrc::parse_experiment_config(
      "kind = \"attractor\"\n[plant]\nname = \"henon-mimo\"\n[plant.parameters]\nh = 0.5\n",
      "mimo.toml");
  const auto& plant = std::get<ngrc::AttractorConfig>(config).plant;
  EXPECT_EQ(plant.parameters, (ngrc::ParameterMap{{"h", 0.5}}));
  const auto made = plant.make();
  EXPECT_EQ(ngrc::parameter_value(*made, "h"), 0.5);
  EXPECT_EQ(ngrc::parameter_value(*made, "a"), 1.4);
}

TEST(ExperimentConfig, UnknownPlantParameterNamesFileLineAndKey) {
  EXPECT_EQ(error_of(kSweep + "[plant.parameters]\nq = 1\n"),
            "bad.toml:6: key 'plant.parameters.q': henon has no parameter 'q' (a, b, g)");
  std::string known;  // every registered plant, sorted
  for (const auto& n : ngrc::plant_names()) known += (known.empty() ? "" : ", ") + n;
  EXPECT_EQ(error_of(kSweep + "[plant]\nname = \"nope\"\n"),
            "bad.toml:6: key 'plant.name': unknown plant 'nope' (known: " + known + ")");
  ngrc::ExperimentConfig config = ngrc::parse_experiment_config(kSweep, "ok.toml");
  EXPECT_EQ(override_error(config, "plant.parameters.h=2"),
            "--set 'plant.parameters.h=2': key 'plant.parameters.h': henon has no parameter 'h' "
            "(a, b, g)");
}

// Targets and starts are parsed at load time and named by file, line and key.
TEST(ExperimentConfig, TargetAndStartErrorsNameFileLineAndKey) {
  const auto target =
      error_of("kind = \"control_task\"\ntarget = \"orbit:65\"\nstart = \"fixed:1\"\n");
  EXPECT_EQ(target.rfind("bad.toml:2: key 'target' 'orbit:65': ", 0), 0U) << target;
  EXPECT_EQ(target.find("--target"), std::string::npos) << target;
  const auto start = error_of("kind = \"noise_sweep\"\ntarget = \"fixed:2\"\nstart = \"1,2,3\"\n");
  EXPECT_EQ(start.rfind("bad.toml:3: key 'start' '1,2,3': ", 0), 0U) << start;
  EXPECT_HAS(error_of("kind = \"control_task\"\nstart = \"fixed:1\"\n"), "key 'target': required");
}

TEST(ExperimentConfig, EmptyListsAreErrorsNamingTheKey) {
  EXPECT_HAS(error_of(kTask + "gains = []\n"), "bad.toml:5: key 'gains': must not be empty");
  EXPECT_HAS(error_of(kSweep + "sigmas = []\n"), "bad.toml:5: key 'sigmas': must not be empty");
  EXPECT_HAS(error_of(kPrediction + "sigmas = []\n"), "key 'sigmas': must not be empty");
}

TEST(ExperimentConfig, EverySizeHasACapNamingTheKey) {
  EXPECT_HAS(error_of(kSweep + "trials = 1000001\n"), "key 'trials': must be <= 1000000");
  EXPECT_HAS(error_of(kPrediction + "m_train_max = 20000000\n"), "key 'm_train_max'");
  EXPECT_HAS(error_of(kPrediction + "[training]\ntest_points = 20000000\n"),
             "key 'training.test_points'");
  EXPECT_HAS(error_of(kTask + "steps = 20000000\n"), "key 'steps'");
  EXPECT_HAS(error_of(kTask + "steps = 9000000\n"),
             "key 'steps': 4 gains x 9000001 recorded iterations = 36000004, more than the cap");
  EXPECT_HAS(error_of(kSweep + "k_min = -10\nk_max = 10\nk_step = 1e-6\n"),
             "key 'k_step': the K grid -10 ... 10 in steps of 1e-06 has 20000001 points");
  EXPECT_HAS(error_of("kind = \"attractor\"\npoints = 20000000\n"), "key 'points'");
  // The total work of a sweep: 1e6 trials x 5 sigmas x 21 gains.
  EXPECT_HAS(error_of(kSweep + "trials = 1000000\n"), "key 'trials': 1000000 trials x 105 grid");
  EXPECT_HAS(error_of(kPrediction + "trials = 1000000\n"), "key 'trials': 1000000 trials x 95");
  std::string gains = kTask + "gains = [0";
  for (int i = 0; i < 10'000; ++i) gains += ",0";
  EXPECT_HAS(error_of(gains + "]\n"), "key 'gains': at most 10000 values, got 10001");
}

TEST(ExperimentConfig, MillionSigmasAreRefusedNamingTheKey) {
  std::string text = kSweep + "sigmas = [1e-3";
  text.reserve(text.size() + 6'000'000);
  for (int i = 1; i < 1'000'000; ++i) text += ",1e-3";
  const auto msg = error_of(text + "]\n");
  EXPECT_HAS(msg, "bad.toml:5: key 'sigmas': at most");
  EXPECT_HAS(msg, "got 1000000");
}

TEST(ExperimentConfig, TomlRoundTripOfEveryKind) {
  for (const std::string& text :
       {std::string("kind = \"attractor\"\nname = \"a\"\nseed_stream = 2\n"), kPrediction, kTask,
        kSweep + "model_error = 1\n[training]\nnoise = [0.001, 0.002]\n"}) {
    const auto config = ngrc::parse_experiment_config(text, "in.toml");
    const auto back = ngrc::parse_experiment_config(ngrc::config_to_toml(config), "round-trip");
    EXPECT_EQ(ngrc::config_to_json(back), ngrc::config_to_json(config)) << text;
  }
}

TEST(ExperimentConfig, OverridesSetOneKey) {
  auto config = ngrc::parse_experiment_config(kSweep, "s.toml");
  ngrc::apply_override(config, "trials=7", "--set");
  ngrc::apply_override(config, "plant.parameters.a=1.3", "--set");
  ngrc::apply_override(config, "perturb_control_weights=false", "--set");
  ngrc::apply_override(config, "metrics.failure_band=0.5", "--set");
  ngrc::apply_override(config, "start=-1,0", "--set");  // not TOML: taken as a string
  const auto j = ngrc::config_to_json(config);
  EXPECT_EQ(j["kind"], "noise_sweep");
  EXPECT_EQ(j["trials"], 7);
  EXPECT_EQ(j["plant"]["parameters"], (nlohmann::json{{"a", 1.3}}));
  EXPECT_EQ(j["perturb_control_weights"], false);
  EXPECT_EQ(j["metrics"]["failure_band"], 0.5);
  EXPECT_EQ(j["start"], "-1,0");
  auto prediction = ngrc::parse_experiment_config(kPrediction, "p.toml");
  ngrc::apply_override(prediction, "noise=measurement", "--set");
  EXPECT_EQ(ngrc::config_to_json(prediction)["noise"], "measurement");
  EXPECT_HAS(override_error(prediction, "nonsense=1"), "unknown key 'nonsense'");
  EXPECT_HAS(override_error(prediction, "trials"), "expected key=value");
}

// `"figure"="../escaped"`, a quoted key and an embedded newline used to get
// past a check on the raw text: the key is now checked as TOML parsed it.
TEST(ExperimentConfig, OverridesCannotChangeKindOrNameOrAddKeys) {
  auto config = ngrc::parse_experiment_config(kSweep, "s.toml");
  const auto before = ngrc::config_to_json(config);
  EXPECT_HAS(override_error(config, "\"figure\"=\"../escaped\""), "unknown key 'figure'");
  EXPECT_HAS(override_error(config, "\"kind\"=\"control_task\""), "key 'kind' cannot be changed");
  EXPECT_HAS(override_error(config, "'kind' = \"attractor\""), "key 'kind' cannot be changed");
  EXPECT_HAS(override_error(config, "name=\"../escaped\""), "key 'name' cannot be changed");
  EXPECT_HAS(override_error(config, "\"name\"=x"), "key 'name' cannot be changed");
  EXPECT_HAS(override_error(config, "trials=5\nname=\"fig8\""), "an override is one line");
  EXPECT_HAS(override_error(config, "trials=5\rname=\"fig8\""), "an override is one line");
  EXPECT_HAS(override_error(config, "plant={name=\"henon\", parameters={q=1}}"),
             "key 'plant.parameters.q'");
  EXPECT_EQ(ngrc::config_to_json(config), before);
}

TEST(ExperimentConfig, InvalidUtf8InAnOverrideHasAClearMessage) {
  auto config = ngrc::parse_experiment_config(kTask, "t.toml");
  const auto msg = override_error(config, "target=fixed:\xff");
  EXPECT_HAS(msg, "--set 'target=fixed:\\xff': not valid UTF-8 (byte 0xff at offset 13)");
  EXPECT_EQ(msg.find("json"), std::string::npos) << msg;
  EXPECT_HAS(override_error(config, "target=\xc0\xaf"), "not valid UTF-8");  // overlong '/'
}

TEST(ExperimentConfig, PaperFilesLoad) {
  const auto dir = std::filesystem::path(NGRC_SOURCE_DIR) / "apps/paper/figures";
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".toml") continue;
    const auto config = ngrc::load_experiment_config(entry.path());
    EXPECT_EQ(ngrc::name_of(config), entry.path().stem().string());
    ++files;
  }
  EXPECT_GE(files, 7);
}

// ---- Plants from equations ([plant] map / flow) ---------------------------

const std::string kHenonEquations =
    "[plant]\nmap = [\"x = 1 - a*x^2 + y + u\", \"y = b*x\"]\n"
    "[plant.parameters]\na = 1.4\nb = 0.3\n";

TEST(ExperimentConfig, PlantFromMapEquations) {
  const auto config = ngrc::parse_experiment_config(kTask + kHenonEquations, "eq.toml");
  const auto& plant = std::get<ngrc::ControlTaskConfig>(config).plant;
  EXPECT_TRUE(plant.name.empty());
  ASSERT_EQ(plant.map.size(), 2U);
  const auto made = plant.make();
  EXPECT_EQ(made->name(), "map");
  EXPECT_EQ(made->state_names(), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(made->control_dim(), 1);
  EXPECT_EQ(made->spec(), plant.spec());
  // The resolved file round-trips.
  const auto again = ngrc::parse_experiment_config(ngrc::config_to_toml(config), "again.toml");
  EXPECT_EQ(std::get<ngrc::ControlTaskConfig>(again).plant.spec(), plant.spec());
}

TEST(ExperimentConfig, PlantFromFlowEquationsTakesDtAndSubsteps) {
  const auto config = ngrc::parse_experiment_config(
      "kind = \"attractor\"\n[plant]\nflow = [\"x = s*(y - x) + u\", \"y = x*(r - z) - y\", "
      "\"z = x*y - q*z\"]\n[plant.parameters]\ns = 10\nr = 28\nq = 2.6666666666666665\n"
      "dt = 0.01\nsubsteps = 2\n",
      "lorenz.toml");
  const auto made = std::get<ngrc::AttractorConfig>(config).plant.make();
  EXPECT_EQ(made->name(), "flow");
  EXPECT_TRUE(made->info().continuous_time);
  EXPECT_EQ(ngrc::parameter_value(*made, "dt"), 0.01);
  EXPECT_EQ(ngrc::parameter_value(*made, "substeps"), 2.0);
}

TEST(ExperimentConfig, PlantEquationErrorsNameFileLineAndKey) {
  EXPECT_EQ(error_of(kTask + "[plant]\nname = \"henon\"\nmap = [\"x = x\"]\n"),
            "bad.toml:6: key 'plant.name': give a plant name or plant.map, not both");
  EXPECT_HAS(error_of(kTask + "[plant]\nmap = [\"x = 1 - q*x\"]\n"), "bad.toml:6: key 'plant.map'");
  EXPECT_HAS(error_of(kTask + "[plant]\nmap = [\"x = 1 - q*x\"]\n"),
             "map equation 1 'x = 1 - q*x': unknown name 'q' at position 9");
  EXPECT_HAS(error_of(kTask + "[plant]\nflow = [\"x = -x + u\"]\n[plant.parameters]\ndt = 0\n"),
             "dt must be > 0");
  EXPECT_HAS(error_of(kTask + "[plant]\nmap = [\"x = x + u\"]\n[plant.parameters]\nc = 1\n"),
             "parameter 'c' is used in no equation");
  EXPECT_HAS(error_of(kTask + "[plant]\nmap = [\"x = x\"]\nflow = [\"x = x\"]\n"),
             "give map or flow, not both");
  EXPECT_HAS(error_of(kTask + "[plant]\nmap = [1]\n"), "key 'plant.map[0]'");
}

// How far rounding can move the weights of a control task's fit away from
// the Henon map's own, W = (u: g, c: 1, x: 0, y: 1, x^2: -a, x*y: 0, y^2: 0):
// the training data lie on the map up to the rounding of each step (and of
// the features), the residuals r_j = Y_j - W O_j (in long double). A least
// squares fit then returns W + r O^+ to first order, |r O^+|_2 <= |r|_2 /
// sigma_min(O), and its Householder QR adds at most ~n u kappa_2(O) |W|_2 (a
// zero-residual problem; u = 2^-53, n features). The built-in map computes
// (a x) x, the equations a (x x): their data, and so their weights, differ by
// at most the sum of the two bounds. Also checks that retraining here gives
// the task's weights, so the bound is for the data the task fitted.
double fit_rounding_bound(const ngrc::ControlTaskConfig& config, const Eigen::MatrixXd& weights) {
  const auto plant = config.plant.make();
  const ngrc::FeatureSpec spec = ngrc::resolve_features(config.features, *plant);
  const std::uint64_t seed = ngrc::trial_seed(config.seed, config.seed_stream, 0, 0);
  const auto trained =
      ngrc::train_model(*plant, config.training.options(spec, ngrc::derive_seed(seed, {0})));
  EXPECT_TRUE(trained.ok());
  EXPECT_EQ(trained.fit.weights, weights);
  const std::vector<std::string> names = spec.feature_names(plant->state_names());
  const double a = config.plant.parameters.at("a");
  const std::map<std::string, double> exact{{"u", 1.0},  {"c", 1.0},   {"x", 0.0},  {"y", 1.0},
                                            {"x^2", -a}, {"x*y", 0.0}, {"y^2", 0.0}};
  Eigen::VectorXd w(static_cast<Eigen::Index>(names.size()));
  for (std::size_t j = 0; j < names.size(); ++j)
    w(static_cast<Eigen::Index>(j)) = exact.at(names[j]);
  const Eigen::MatrixXd& o = trained.data.train.features;
  const Eigen::MatrixXd& y = trained.data.train.targets;
  long double r2 = 0.0L;
  for (Eigen::Index j = 0; j < o.cols(); ++j) {
    long double r = y(0, j);
    for (Eigen::Index i = 0; i < o.rows(); ++i) r -= static_cast<long double>(w(i)) * o(i, j);
    r2 += r * r;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(o);
  const Eigen::VectorXd& sv = svd.singularValues();
  const double u = std::ldexp(1.0, -53);
  const auto n = static_cast<double>(o.rows());
  return std::sqrt(static_cast<double>(r2)) / sv(sv.size() - 1) +
         n * u * (sv(0) / sv(sv.size() - 1)) * w.norm();
}

// Acceptance (issue 7): Henon given as equations gives the built-in's
// iteration counts for the paper's three control tasks (48/50/44 at K = 0.9)
// and weights that agree to rounding: within fit_rounding_bound's sum, 4.6e-13
// to 8.0e-13 for these fits (the differences are 0.8e-14 to 1.2e-14; issue 7's
// "1e-14" was a magnitude, not a bound). The paper's files draw the
// training starts from the built-in's trapping polygon, the equations plant
// from its default box [-1, 1]^2, so the data differ; the counts agree anyway.
// With the same training box for both (the polygon's bounding box) the data
// agree to rounding and so do the weights; written as a*x*x, the equation is
// the built-in's arithmetic and every bit agrees.
TEST(ExperimentConfig, HenonAsEquationsMatchesTheBuiltInOnThePapersControlTasks) {
  const auto dir = std::filesystem::path(NGRC_SOURCE_DIR) / "apps/paper/figures";
  const std::map<std::string, int> paper{{"fig4", 48}, {"fig5", 50}, {"fig6", 44}};
  const ngrc::ControlMetrics metrics;
  for (const auto& [figure, expected] : paper) {
    for (const bool same_box : {false, true}) {
      for (const char* x_equation : {"x = 1 - a*x^2 + y + u", "x = 1 - a*x*x + y + u"}) {
        auto builtin_config = std::get<ngrc::ControlTaskConfig>(
            ngrc::load_experiment_config(dir / (figure + ".toml")));
        ASSERT_EQ(builtin_config.plant.name, "henon");
        ASSERT_EQ(builtin_config.plant.parameters.at("g"), 1.0);  // u enters with gain 1
        if (same_box) {
          builtin_config.training.data.box_lower = {-1.33, -0.5};
          builtin_config.training.data.box_upper = {1.32, 0.42};
        }
        auto equations_config = builtin_config;
        equations_config.plant.name.clear();
        equations_config.plant.map = {x_equation, "y = b*x"};
        equations_config.plant.parameters = {{"a", builtin_config.plant.parameters.at("a")},
                                             {"b", builtin_config.plant.parameters.at("b")}};
        const auto builtin = ngrc::run_control_task(builtin_config);
        const auto equations = ngrc::run_control_task(equations_config);
        const std::string what = figure + ", " + x_equation + (same_box ? ", same box" : "");
        ASSERT_TRUE(builtin.ok()) << builtin.message;
        ASSERT_TRUE(equations.ok()) << equations.message;
        ASSERT_EQ(builtin.runs.size(), equations.runs.size());
        for (std::size_t g = 0; g < builtin.runs.size(); ++g) {
          EXPECT_EQ(builtin.runs[g].status, equations.runs[g].status) << what;
          EXPECT_EQ(builtin.runs[g].settled_at(metrics), equations.runs[g].settled_at(metrics))
              << what << ", K = " << builtin.gains[g];
        }
        const auto* k09 = equations.at_gain(0.9);
        ASSERT_NE(k09, nullptr);
        if (!same_box) EXPECT_EQ(k09->settled_at(metrics), std::optional<int>(expected)) << what;
        if (same_box) {
          ASSERT_EQ(builtin.fit.weights.rows(), equations.fit.weights.rows());
          ASSERT_EQ(builtin.fit.weights.cols(), equations.fit.weights.cols());
          const double diff = (builtin.fit.weights - equations.fit.weights).cwiseAbs().maxCoeff();
          const double tolerance = fit_rounding_bound(builtin_config, builtin.fit.weights) +
                                   fit_rounding_bound(equations_config, equations.fit.weights);
          EXPECT_LE(diff, tolerance) << what;
          if (std::string_view(x_equation).find("x*x") != std::string_view::npos) {
            EXPECT_EQ(diff, 0.0) << what;
          }
        }
      }
    }
  }
}

}  // namespace
