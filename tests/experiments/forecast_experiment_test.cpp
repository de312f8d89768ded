// The forecast experiment kind: its file parses (one alpha or a list), bad
// keys name file, line and key, every alpha gets its own result, the held-out
// choice of alpha never sees the test horizon, and the 2021 Lorenz63 task as
// shipped (examples/experiments/lorenz63-forecast.toml) gives the measured
// picture: the published alpha diverges on RK4 data, the chosen one does not.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "ngrc/core/error.hpp"
#include "ngrc/experiments/experiment_config.hpp"
#include "ngrc/experiments/experiments.hpp"

namespace {

using ngrc::ForecastConfig;
using ngrc::ForecastExperimentResult;

#define EXPECT_HAS(text, part) EXPECT_NE((text).find(part), std::string::npos) << (text)

// A small Lorenz63 forecast: the 2021 features, 400 points, 3 trials.
const std::string kLorenz = R"(kind = "forecast"
name = "f"
trials = 3
start = "17.67715816276679, 12.931379185960404, 43.91404334248268"
warmup_time = 5.0
trial_spacing_time = 10.0
horizon_time = 1.104
[plant]
name = "lorenz63"
[plant.parameters]
dt = 0.025
substeps = 10
[features]
observed = [0, 1, 2]
outputs = [0, 1, 2]
taps = 2
skip = 1
orders = [2]
constant = true
increment = true
)";

std::string error_of(const std::string& text) {
  try {
    (void)ngrc::parse_experiment_config(text, "bad.toml");
  } catch (const ngrc::InputError& e) {
    return e.what();
  }
  return "no error";
}

ForecastConfig parse(const std::string& text) {
  return std::get<ForecastConfig>(ngrc::parse_experiment_config(text, "f.toml"));
}

ForecastConfig shipped() {
  const auto path =
      std::filesystem::path(NGRC_SOURCE_DIR) / "examples/experiments/lorenz63-forecast.toml";
  return std::get<ForecastConfig>(ngrc::load_experiment_config(path));
}

}  // namespace

TEST(ForecastExperiment, AlphaIsOneNumberOrAList) {
  const auto one = parse(kLorenz + "[training]\nalpha = 1e-3\n");
  EXPECT_EQ(one.training.alpha, std::vector<double>{1e-3});
  const auto list = parse(kLorenz + "[training]\nalpha = [2.5e-6, 1e-3, 1e-1]\n");
  EXPECT_EQ(list.training.alpha, (std::vector<double>{2.5e-6, 1e-3, 1e-1}));
  // The list survives the TOML round trip; --set takes either form.
  const ngrc::ExperimentConfig config = list;
  const auto back = ngrc::parse_experiment_config(ngrc::config_to_toml(config), "round-trip");
  EXPECT_EQ(ngrc::config_to_json(back), ngrc::config_to_json(config));
  ngrc::ExperimentConfig set = one;
  ngrc::apply_override(set, "training.alpha=[1e-2, 1e-1]", "--set");
  EXPECT_EQ(std::get<ForecastConfig>(set).training.alpha, (std::vector<double>{1e-2, 1e-1}));
  ngrc::apply_override(set, "training.alpha=0.5", "--set");
  EXPECT_EQ(std::get<ForecastConfig>(set).training.alpha, std::vector<double>{0.5});
}

TEST(ForecastExperiment, BadKeysNameFileLineAndKey) {
  // kLorenz has 20 lines: the appended table header is line 21, its key line 22.
  EXPECT_HAS(error_of(kLorenz + "[training]\nalpha = -1\n"),
             "bad.toml:22: key 'training.alpha': must be >= 0, got -1");
  EXPECT_HAS(error_of(kLorenz + "[training]\nalpha = [1e-3, -1]\n"),
             "bad.toml:22: key 'training.alpha[1]': must be >= 0, got -1");
  EXPECT_HAS(error_of(kLorenz + "[training]\nalpha = []\n"),
             "bad.toml:22: key 'training.alpha': give 1..64 ridge parameters, got 0");
  EXPECT_HAS(error_of(kLorenz + "[training]\nalpha = \"big\"\n"),
             "bad.toml:22: key 'training.alpha': expected an array, got a string");
  EXPECT_HAS(error_of(kLorenz + "[training]\nalphas = [1e-3]\n"),
             "bad.toml:22: unknown key 'training.alphas'");
  // The validation forecast must leave points to fit: 400 - 400 - 1 < 1.
  EXPECT_HAS(error_of(kLorenz + "[training]\nalpha = 1e-3\nvalidation_time = 10\n"),
             "bad.toml:23: key 'training.validation_time': 10 is 400 steps of dt = 0.025");
  EXPECT_HAS(error_of(kLorenz + "[training]\nalpha = 1e-3\nvalidation_time = 0.01\n"),
             "needs at least 2 points");
  EXPECT_HAS(error_of(kLorenz + "[reference]\nalpha = -1\n"),
             "bad.toml:22: key 'reference.alpha': must be >= 0, got -1");
  std::string short_horizon = kLorenz;
  short_horizon.replace(short_horizon.find("1.104"), 5, "0.01");  // line 7: 0 steps
  EXPECT_HAS(error_of(short_horizon), "bad.toml:7: key 'horizon_time': 0.01 is 0 steps");
}

TEST(ForecastExperiment, EveryAlphaHasItsOwnResultOnTheSameTrajectory) {
  const auto config = parse(kLorenz + "[training]\nalpha = [1e-1, 1e-3]\n");
  const ForecastExperimentResult r = ngrc::run_forecast_experiment(config);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.alphas.size(), 2u);
  EXPECT_FALSE(r.selection);
  for (std::size_t a = 0; a < 2; ++a) {
    EXPECT_EQ(r.alphas[a].alpha, config.training.alpha[a]);
    ASSERT_EQ(r.alphas[a].trials.size(), 3u);
    EXPECT_EQ(r.alphas[a].nrmse.trials, 3);
    for (const auto& t : r.alphas[a].trials) {
      ASSERT_TRUE(t.model);
      EXPECT_EQ(t.model->info().alpha, config.training.alpha[a]);
    }
    // Each alpha alone gives the same forecast as in the list.
    auto single = config;
    single.training.alpha = {config.training.alpha[a]};
    const auto s = ngrc::run_forecast_experiment(single);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_EQ(s.alphas.size(), 1u);
    for (int t = 0; t < 3; ++t) {
      EXPECT_EQ(s.trials[t].forecast, r.alphas[a].trials[t].forecast);
      EXPECT_EQ(s.trials[t].truth, r.alphas[0].trials[t].truth);  // common data
    }
  }
  // Without a choice the headline is the first alpha.
  EXPECT_EQ(r.trials.front().forecast, r.alphas.front().trials.front().forecast);
  EXPECT_EQ(r.nrmse.mean, r.alphas.front().nrmse.mean);
}

// The choice is the argmin of the validation NRMSE, the validation data end
// at the test forecast's start, and nothing about the test horizon (here its
// length) changes the choice. The shipped 10-trial task at these alphas has
// trials whose best alpha on the test horizon is not the one chosen (measured:
// trial 0 chooses 0.1, validation 3.1e-3, while 1e-3 forecasts the test
// horizon at 1.1e-3 against 3.3e-3), so a choice made on the test horizon
// fails the last check.
TEST(ForecastExperiment, AlphaIsChosenOnValidationNeverOnTheTestHorizon) {
  auto config = shipped();
  config.training.alpha = {2.5e-6, 1e-3, 1e-1};
  config.training.validation_time = 1.104;
  const ForecastExperimentResult r = ngrc::run_forecast_experiment(config);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_TRUE(r.selection);
  const ngrc::ForecastSelection& s = *r.selection;
  EXPECT_EQ(s.validation_steps, 44);
  EXPECT_EQ(s.fit_points, 400 - 44 - 1);
  int test_disagrees = 0;
  for (int t = 0; t < config.trials; ++t) {
    const int t0 = r.alphas[0].trials[t].start_index;
    EXPECT_EQ(t0, r.warmup_steps[t] + 400 - 1);
    // The validation forecast's points lie before t0; its trajectory ends there.
    EXPECT_EQ(s.last_state[t], t0);
    EXPECT_EQ(s.validation_start[t] + s.validation_steps - 1, t0 - 2);
    // The chosen alpha is the validation argmin (ties: the first).
    int argmin = -1;
    for (std::size_t a = 0; a < 3; ++a) {
      const auto& v = s.validation_nrmse[t][a];
      if (v && (argmin < 0 || *v < *s.validation_nrmse[t][static_cast<std::size_t>(argmin)])) {
        argmin = static_cast<int>(a);
      }
    }
    ASSERT_GE(argmin, 0) << "trial " << t;
    EXPECT_EQ(s.chosen[t], argmin) << "trial " << t;
    // Its test result is that alpha's forecast, unchanged.
    EXPECT_EQ(s.trials[t].forecast, r.alphas[static_cast<std::size_t>(argmin)].trials[t].forecast);
    int best_on_test = -1;
    for (std::size_t a = 0; a < 3; ++a) {
      const auto& n = r.alphas[a].trials[t].nrmse;
      if (n && (best_on_test < 0 ||
                *n < *r.alphas[static_cast<std::size_t>(best_on_test)].trials[t].nrmse)) {
        best_on_test = static_cast<int>(a);
      }
    }
    if (best_on_test != s.chosen[t]) ++test_disagrees;
  }
  EXPECT_GE(test_disagrees, 1);

  // A longer test horizon changes every test NRMSE but not the choice.
  auto longer = config;
  longer.horizon_time = 3.0;
  const auto l = ngrc::run_forecast_experiment(longer);
  ASSERT_TRUE(l.ok()) << l.message;
  ASSERT_TRUE(l.selection);
  EXPECT_EQ(l.selection->chosen, s.chosen);
  EXPECT_EQ(l.selection->validation_nrmse, s.validation_nrmse);
  EXPECT_NE(l.alphas[2].trials[0].nrmse, r.alphas[2].trials[0].nrmse);
}

// The 2021 Lorenz63 task as shipped: RK4 with 10 substeps per dt, the
// authors' ten trials. Measured (this build, Release): alpha = 2.5e-6
// diverges in 9 of 10 trials (within 8 to 35 steps of one Lyapunov time),
// 1e-3 in 2, 1e-1 in none; alpha chosen on validation diverges in none, mean
// NRMSE 4.6e-3 +- 1.7e-3, 3.1 x the published 1.5e-3. The bounds leave
// margin for other compilers (a chaotic forecast can move a divergence by a
// step or two, not the picture): most trials diverge at the published alpha,
// none with the chosen one, whose mean is within 5 x the published value.
TEST(ForecastExperiment, Lorenz63PublishedAlphaDivergesOnRk4DataTheChosenOneDoesNot) {
  const ForecastConfig config = shipped();
  ASSERT_EQ(config.trials, 10);
  ASSERT_EQ(config.reference.alpha, 2.5e-6);
  ASSERT_EQ(config.training.alpha.front(), 2.5e-6);
  const ForecastExperimentResult r = ngrc::run_forecast_experiment(config);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.horizon_steps, 44);
  EXPECT_EQ(r.trials.front().model->spec().total_dim(), 28);
  EXPECT_GE(r.alphas.front().diverged, 7);
  ASSERT_TRUE(r.selection);
  EXPECT_EQ(r.selection->diverged, 0);
  EXPECT_EQ(r.diverged, 0);
  const double ratio = r.nrmse.mean / config.reference.nrmse;
  EXPECT_GT(ratio, 1.0 / 5.0) << r.nrmse.mean;
  EXPECT_LT(ratio, 5.0) << r.nrmse.mean;
}
