// The figures: templates filled from result structs and configurations (not
// from CSV), and rendering when gnuplot is installed. These tests check the
// scripts and that images appear, not pixels.
#include "paper/plot.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "paper/figure_data.hpp"
#include "paper/paper.hpp"
#include "test_helpers.hpp"

namespace fs = std::filesystem;

namespace {

class PlotTest : public ::testing::Test {
 protected:
  ScratchDir scratch_{"plot_test"};
  const fs::path& dir_ = scratch_.path();
};

bool contains(const std::string& text, const std::string& needle) {
  return text.find(needle) != std::string::npos;
}

ngrc::Summary summary(int trials, int failures, double mean, double se) {
  ngrc::Summary s;
  s.trials = trials;
  s.failures = failures;
  s.mean = mean;
  s.std_error = se;
  return s;
}

// A small noise sweep result with its config: two levels, three gains.
std::pair<ngrc::NoiseSweepConfig, ngrc::NoiseSweepResult> small_sweep() {
  auto config = std::get<ngrc::NoiseSweepConfig>(ngrc::paper_config("fig7"));
  config.metrics.rmse_begin = 20;
  config.metrics.rmse_end = 80;
  config.metrics.failure_band = 0.5;
  ngrc::NoiseSweepResult r;
  r.gains = {-1.0, 0.0, 0.5};
  for (double sigma : {1e-4, 0.01}) {
    ngrc::SweepLevel level;
    level.sigma = sigma;
    level.rmse = {summary(4, 3, 2.0 * sigma, 0.1 * sigma), summary(4, 0, sigma, 0.1 * sigma),
                  summary(4, 1, 1.5 * sigma, 0.1 * sigma)};
    level.best_gain = 1;
    level.runs_in_band = 8;
    level.failures_in_band = 1;
    level.failures_total = 4;
    r.levels.push_back(level);
  }
  return {config, r};
}

TEST(FillTemplate, ReplacesEveryPlaceholderAndChecksBothWays) {
  EXPECT_EQ(ngrc::fill_template("a @X@ b @Y_2@ @X@ c@d", {{"X", "1"}, {"Y_2", "two"}}, "t"),
            "a 1 b two 1 c@d");
  EXPECT_THROW((void)ngrc::fill_template("@X@ @Z@", {{"X", "1"}}, "t"), std::logic_error);
  EXPECT_THROW((void)ngrc::fill_template("@X@", {{"X", "1"}, {"UNUSED", "2"}}, "t"),
               std::logic_error);
}

TEST(GnuplotString, EscapesQuotesAndEnhancedText) {
  EXPECT_EQ(ngrc::gnuplot_string("fixed:2"), "\"fixed:2\"");
  EXPECT_EQ(ngrc::gnuplot_string("a\"b"), "\"a\\\"b\"");
  EXPECT_EQ(ngrc::gnuplot_string("x_des^2"), "\"x\\\\_des\\\\^2\"");
  EXPECT_EQ(ngrc::gnuplot_string("a\nb"), "\"a b\"");
}

TEST(FigureScript, NoiseSweepTakesWindowBandAndSeriesFromConfigAndResult) {
  const auto [config, result] = small_sweep();
  const std::string gp = ngrc::figure_script("sweep", config, result);
  // The RMSE window and the failure band come from the config's metrics.
  EXPECT_TRUE(contains(gp, "(iterations 20–80)")) << gp;
  EXPECT_FALSE(contains(gp, "50–150"));
  EXPECT_TRUE(contains(gp, "\"0.5\")"));
  // The series are the result's levels, keyed by the CSV text of sigma_d.
  EXPECT_TRUE(contains(gp, "array sigma_key[2] = [\"1e-04\", \"0.01\"]")) << gp;
  // The counts in the title are the result's: failed 4 + 4 of 2 x 3 x 4 runs,
  // 1 + 1 of 8 + 8 in the band.
  EXPECT_TRUE(contains(gp, "8, 24, 2, 16")) << gp;
  EXPECT_TRUE(contains(gp, "datafile = \"sweep.csv\""));
  EXPECT_FALSE(contains(gp, "@"));
}

TEST(FigureScript, PredictionSweepTakesMTestFromConfig) {
  auto config = std::get<ngrc::PredictionSweepConfig>(ngrc::paper_config("fig3"));
  config.training.test_points = 33;
  config.sigmas = {1e-3};
  ngrc::PredictionSweepResult r;
  for (int m : {2, 3}) {
    ngrc::PredictionPoint p;
    p.sigma = 1e-3;
    p.m_train = m;
    p.rmse = summary(4, 0, 0.01, 0.001);
    p.alpha = summary(4, 0, 0.0, 0.0);
    r.points.push_back(p);
  }
  const std::string gp = ngrc::figure_script("fig3", config, r);
  EXPECT_TRUE(contains(gp, "M_{test} = 33")) << gp;
  EXPECT_TRUE(contains(gp, "alpha_panel = 0"));  // every alpha is 0: no log panel
  EXPECT_TRUE(contains(gp, "\"σ_d = 10^{-3}\""));
}

TEST(FigureScript, NothingToPlotIsAnError) {
  auto [config, result] = small_sweep();
  result.levels.clear();
  EXPECT_THROW((void)ngrc::figure_script("sweep", config, result), ngrc::InputError);
}

TEST_F(PlotTest, ControlTaskFromARealRunRendersWhenGnuplotIsThere) {
  const auto config = ngrc::paper_config("fig4");
  const auto& task = std::get<ngrc::ControlTaskConfig>(config);
  const ngrc::ControlTaskResult r = ngrc::run_control_task(task);
  ASSERT_TRUE(r.ok()) << r.message;
  ngrc::write_file_atomically(dir_ / "fig4.csv",
                              [&](std::ostream& os) { ngrc::write_control_task_csv(os, task, r); });
  const std::string gp = ngrc::figure_script("fig4", config, r);
  EXPECT_TRUE(contains(gp, "array gain_key[4] = [\"0\", \"0.3\", \"0.6\", \"0.9\"]")) << gp;
  EXPECT_TRUE(contains(gp, "last_iteration = 100"));
  const ngrc::PlotOutcome outcome = ngrc::write_figure(dir_, "fig4", gp);
  EXPECT_TRUE(fs::exists(dir_ / "fig4.gp"));
  if (!ngrc::gnuplot_available()) {
    EXPECT_FALSE(outcome.rendered);
    EXPECT_TRUE(contains(outcome.warning, "not found"));
    GTEST_SKIP() << "gnuplot is not installed";
  }
  EXPECT_TRUE(outcome.rendered) << outcome.warning;
  EXPECT_GT(fs::file_size(dir_ / "fig4.png"), 0U);
  EXPECT_GT(fs::file_size(dir_ / "fig4.svg"), 0U);
}

TEST_F(PlotTest, MissingGnuplotIsAWarningNotAnError) {
  const auto [config, result] = small_sweep();
  ngrc::PlotOptions options;
  options.gnuplot = (dir_ / "no-such-gnuplot").string();
  const ngrc::PlotOutcome outcome =
      ngrc::write_figure(dir_, "sweep", ngrc::figure_script("sweep", config, result), options);
  EXPECT_FALSE(outcome.rendered);
  EXPECT_TRUE(contains(outcome.warning, "not found")) << outcome.warning;
  EXPECT_TRUE(fs::exists(dir_ / "sweep.gp"));
  EXPECT_FALSE(fs::exists(dir_ / "sweep.png"));
}

}  // namespace
