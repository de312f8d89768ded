// The plotting module: gnuplot scripts generated from small CSV fixtures, and
// rendering when gnuplot is installed. These tests check the data and the
// scripts, not pixels.
#include "paper/plot.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "test_helpers.hpp"

namespace fs = std::filesystem;

namespace {

// A fresh, empty directory for one test.
class PlotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("ngrc_plot_test_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  void write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  fs::path dir_;
};

std::size_t count(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) ++n;
  return n;
}

const char* const kFig2 =
    "set,index,x,y\n"
    "attractor,0,0.1,0.1\nattractor,1,1.1,0.03\nattractor,2,-0.6929,0.33\n"
    "fixed_point,1,0.6313544770895048,0.18940634312685142\n"
    "fixed_point,2,-1.1313544770895048,-0.33940634312685144\n"
    "period4,1,0.638194,-0.21203\nperiod4,2,0.217762,0.191458\n"
    "period4,3,1.12507,0.0653285\nperiod4,4,-0.706767,0.337521\n"
    "trapping_region,1,-1.33,0.42\ntrapping_region,2,1.32,0.133\n"
    "trapping_region,3,1.245,-0.14\ntrapping_region,4,-1.06,-0.5\n"
    "trapping_region,5,-1.33,0.42\n";

const char* const kFig3 =
    "sigma_d,m_train,trials,rmse_mean,rmse_se,alpha_mean,alpha_se\n"
    "1e-05,2,4,0.3,0.01,1e-07,1e-08\n1e-05,3,4,0.1,0.01,2e-07,1e-08\n"
    "0.001,2,4,0.31,0.01,1e-05,1e-06\n0.001,3,4,0.11,0.01,2e-05,1e-06\n"
    "0.1,2,4,0.4,0.02,0.01,0.001\n0.1,3,4,0.2,0.02,0.02,0.001\n";

const char* const kFig4 =
    "gain,iteration,x,y,u,x_des,relative_error\n"
    "0,0,0.63135,0.18941,-2.1,-1.13135,1.558\n0,1,-1.13135,0.189,0.4,-1.13135,1e-15\n"
    "0,2,-1.13135,-0.339,,-1.13135,1e-15\n"
    "0.9,0,0.63135,0.18941,-1.9,-1.13135,1.558\n0.9,1,0.45,0.189,-1.7,-1.13135,1.4\n"
    "0.9,2,0.29,0.135,,-1.13135,1.26\n";

const char* const kFig5 =
    "gain,iteration,x,y,u,x_des,relative_error\n"
    "0.3,0,-1,0,1,0.638194,2.5\n0.3,1,0.1,-0.3,1,0.217762,0.5\n"
    "0.3,2,1.1,0.03,1,1.12507,0.02\n0.3,3,-0.7,0.33,1,-0.706767,0.01\n"
    "0.3,4,0.63,-0.21,,0.638194,0.01\n";

const char* const kFig7 =
    "sigma_d,gain,trials,failures,rmse_mean,rmse_se\n"
    "1e-05,-1,4,4,,\n1e-05,0,4,0,1e-05,1e-07\n1e-05,0.5,4,0,2e-05,1e-07\n"
    "0.01,-1,4,1,5,2\n0.01,0,4,0,0.01,0.0001\n0.01,0.5,4,0,0.02,0.0001\n";

}  // namespace

// ----------------------------------------------------------- error paths --

TEST_F(PlotTest, UnknownFigureIsAnInputError) {
  write("fig9.csv", "a,b\n1,2\n");
  EXPECT_THROW((void)ngrc::write_figure(dir_, "fig9"), ngrc::InputError);
  EXPECT_THROW((void)ngrc::write_figure(dir_, ""), ngrc::InputError);
  EXPECT_THROW((void)ngrc::figure_script("Fig3", kFig3), ngrc::InputError);
  EXPECT_FALSE(fs::exists(dir_ / "fig9.gp"));
}

TEST_F(PlotTest, MissingCsvIsAnInputErrorNamingIt) {
  try {
    (void)ngrc::write_figure(dir_, "fig3");
    FAIL() << "expected InputError";
  } catch (const ngrc::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fig3.csv"), std::string::npos) << e.what();
  }
}

TEST_F(PlotTest, WrongHeaderIsAnInputErrorNamingTheLine) {
  write("fig7.csv", "sigma,gain,trials,failures,rmse_mean,rmse_se\n1e-05,0,1,0,1e-05,0\n");
  try {
    (void)ngrc::write_figure(dir_, "fig7");
    FAIL() << "expected InputError";
  } catch (const ngrc::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fig7.csv:1"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir_ / "fig7.gp"));
}

TEST_F(PlotTest, MalformedNumberIsAnInputError) {
  EXPECT_THROW((void)ngrc::figure_script("fig7",
                                         "sigma_d,gain,trials,failures,rmse_mean,rmse_se\n"
                                         "1e-05\",0,1,0,1e-05,0\n"),
               ngrc::InputError);
  EXPECT_THROW((void)ngrc::figure_script("fig7",
                                         "sigma_d,gain,trials,failures,rmse_mean,rmse_se\n"
                                         "1e-05,0,1,0\n"),
               ngrc::InputError);
  EXPECT_THROW(
      (void)ngrc::figure_script("fig7", "sigma_d,gain,trials,failures,rmse_mean,rmse_se\n"),
      ngrc::InputError);
}

// ---------------------------------------------------------------- scripts --

TEST_F(PlotTest, EveryFigureHasAScriptThatNamesItsCsv) {
  EXPECT_EQ(ngrc::figure_names(),
            (std::vector<std::string>{"fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "fig8"}));
  const std::map<std::string, std::string> fixtures = {
      {"fig2", kFig2}, {"fig3", kFig3}, {"fig4", kFig4}, {"fig5", kFig5},
      {"fig6", kFig4}, {"fig7", kFig7}, {"fig8", kFig7}};
  ngrc::PlotOptions no_render;
  no_render.render = false;
  for (const auto& [name, csv] : fixtures) {
    write(name + ".csv", csv);
    const ngrc::PlotOutcome outcome = ngrc::write_figure(dir_, name, no_render);
    EXPECT_FALSE(outcome.rendered);
    const std::string script = ngrc::read_file(dir_ / (name + ".gp"));
    EXPECT_NE(script.find("datafile = \"" + name + ".csv\""), std::string::npos) << name;
    EXPECT_NE(script.find("set datafile separator \",\""), std::string::npos) << name;
    EXPECT_NE(script.find("cd DIR && gnuplot " + name + ".gp"), std::string::npos) << name;
    EXPECT_NE(script.find("pngcairo"), std::string::npos) << name;
    EXPECT_NE(script.find("set terminal svg"), std::string::npos) << name;
    // The script refers to the data by its plain name, so the folder moves.
    EXPECT_EQ(script.find(dir_.string()), std::string::npos) << name;
    EXPECT_EQ(script, ngrc::figure_script(name, csv)) << name;
  }
}

TEST_F(PlotTest, Fig3HasOneSeriesPerNoiseLevelAndLogAxes) {
  const std::string script = ngrc::figure_script("fig3", kFig3);
  EXPECT_NE(script.find("set logscale y"), std::string::npos);
  for (const char* sigma : {"1e-05", "0.001", "0.1"}) {
    // RMSE and alpha panels select each series by its text.
    const std::string key = "strcol(1) eq \"" + std::string(sigma) + "\" ? ";
    EXPECT_EQ(count(script, key + "$4 : 1/0) with linespoints"), 1u) << sigma;
    EXPECT_EQ(count(script, key + "($6 > 0 ? $6 : 1/0) : 1/0) with linespoints"), 1u) << sigma;
    // A dashed reference line at the noise level.
    EXPECT_EQ(count(script, ", \\\n     " + std::string(sigma) + " with lines dt 2"), 1u) << sigma;
  }
  EXPECT_EQ(count(script, "title \"σ_d = "), 6u);  // 3 levels x 2 panels
  EXPECT_EQ(count(script, "with yerrorbars"), 6u);
  EXPECT_NE(script.find("title \"σ_d = 10^{-5}\""), std::string::npos);
  EXPECT_NE(script.find("title \"σ_d = 10^{-3}\""), std::string::npos);
  EXPECT_NE(script.find("title \"σ_d = 10^{-1}\""), std::string::npos);
  EXPECT_EQ(count(script, "strcol(1) eq \"0.01\""), 0u);
}

TEST_F(PlotTest, ASeriesWithoutDataSaysSoInItsLegend) {
  const std::string csv =
      "sigma_d,m_train,trials,rmse_mean,rmse_se,alpha_mean,alpha_se\n"
      "1e-05,2,4,0.3,0.01,1e-07,0\n0.1,2,4,,,,\n0.1,3,4,,,,\n";
  const std::string script = ngrc::figure_script("fig3", csv);
  EXPECT_EQ(count(script, "title \"σ_d = 10^{-1} (no data)\""), 2u);
  EXPECT_EQ(count(script, "title \"σ_d = 10^{-5}\""), 2u);
  const std::string sweep =
      ngrc::figure_script("fig7", "sigma_d,gain,trials,failures,rmse_mean,rmse_se\n0.1,0,4,4,,\n");
  EXPECT_NE(sweep.find("title \"σ_d = 10^{-1} (no data)\""), std::string::npos);
}

TEST_F(PlotTest, Fig3WithoutPositiveAlphaHasOnlyTheRmsePanel) {
  const std::string csv =
      "sigma_d,m_train,trials,rmse_mean,rmse_se,alpha_mean,alpha_se\n"
      "1e-05,2,4,0.3,0.01,0,0\n1e-05,3,4,0.1,0.01,0,0\n";
  const std::string script = ngrc::figure_script("fig3", csv);
  EXPECT_EQ(script.find("multiplot"), std::string::npos);
  EXPECT_EQ(count(script, "title \"σ_d = "), 1u);
}

TEST_F(PlotTest, GainSweepsHaveOneSeriesPerNoiseLevelAndLogAxes) {
  for (const char* fig : {"fig7", "fig8"}) {
    const std::string script = ngrc::figure_script(fig, kFig7);
    EXPECT_NE(script.find("set logscale y"), std::string::npos) << fig;
    EXPECT_NE(script.find("set xlabel \"K\""), std::string::npos) << fig;
    EXPECT_EQ(count(script, "title \"σ_d = "), 2u) << fig;
    EXPECT_EQ(count(script, "strcol(1) eq \"1e-05\" ? $5 : 1/0) with linespoints"), 1u) << fig;
    EXPECT_EQ(count(script, "strcol(1) eq \"0.01\" ? $5 : 1/0) with linespoints"), 1u) << fig;
    EXPECT_EQ(count(script, "with yerrorbars"), 2u) << fig;
    // 5 failed trials of 24 in all, 0 of 16 with |K| <= 0.9.
    EXPECT_NE(script.find("5 of 24 in all, 0 of 16 with |K| ≤ 0.9"), std::string::npos) << fig;
    EXPECT_EQ(count(script, "1e-05 with lines dt 2"), 1u) << fig;
    EXPECT_EQ(count(script, "0.01 with lines dt 2"), 1u) << fig;
  }
  EXPECT_NE(ngrc::figure_script("fig8", kFig7).find("σ_{δW}"), std::string::npos);
}

TEST_F(PlotTest, ControlFiguresHaveOneSeriesPerGainPerPanelAndTheDesiredLevels) {
  const std::string fig4 = ngrc::figure_script("fig4", kFig4);
  EXPECT_EQ(count(fig4, "title \"K = 0\""), 3u);  // x, y and u panels
  EXPECT_EQ(count(fig4, "title \"K = 0.9\""), 3u);
  EXPECT_EQ(count(fig4, "set multiplot layout 3,1"), 1u);
  EXPECT_EQ(count(fig4, " with lines dt 2"), 1u);  // the one x_des level
  EXPECT_NE(fig4.find("-1.13135 with lines dt 2"), std::string::npos);
  EXPECT_EQ(fig4.find("set logscale"), std::string::npos);

  const std::string fig5 = ngrc::figure_script("fig5", kFig5);
  EXPECT_EQ(count(fig5, "title \"K = 0.3\""), 3u);
  EXPECT_EQ(count(fig5, " with lines dt 2"), 4u);  // the four orbit points
  for (const char* level : {"0.638194", "0.217762", "1.12507", "-0.706767"})
    EXPECT_NE(fig5.find(std::string(level) + " with lines dt 2"), std::string::npos) << level;
}

TEST_F(PlotTest, ControlFiguresShowTheRequestedIterations) {
  ngrc::PlotOptions options;
  options.max_iteration = 1;
  EXPECT_NE(ngrc::figure_script("fig4", kFig4, options).find("set xrange [0:1]"),
            std::string::npos);
  // Never beyond the data.
  EXPECT_NE(ngrc::figure_script("fig4", kFig4).find("set xrange [0:2]"), std::string::npos);
  options.max_iteration = 0;
  write("fig4.csv", kFig4);
  EXPECT_THROW((void)ngrc::write_figure(dir_, "fig4", options), ngrc::InputError);
}

TEST_F(PlotTest, Fig2LabelsThePointsAndDrawsTheRegion) {
  const std::string script = ngrc::figure_script("fig2", kFig2);
  EXPECT_NE(script.find("P_{U%d}"), std::string::npos);
  EXPECT_NE(script.find("P_{%d}"), std::string::npos);
  EXPECT_NE(script.find("strcol(1) eq \"trapping_region\""), std::string::npos);
  EXPECT_NE(script.find("dt 2"), std::string::npos);
  EXPECT_NE(script.find("pt 2"), std::string::npos);  // x's
  EXPECT_NE(script.find("pt 5"), std::string::npos);  // squares
  EXPECT_NE(script.find("pt 7"), std::string::npos);  // circles
}

// -------------------------------------------------------------- rendering --

TEST_F(PlotTest, WithoutGnuplotTheCsvAndScriptRemainAndAWarningSaysSo) {
  write("fig7.csv", kFig7);
  ngrc::PlotOptions options;
  options.gnuplot = "ngrc-no-such-gnuplot";
  EXPECT_FALSE(ngrc::gnuplot_available(options.gnuplot));
  const ngrc::PlotOutcome outcome = ngrc::write_figure(dir_, "fig7", options);
  EXPECT_FALSE(outcome.rendered);
  EXPECT_NE(outcome.warning.find("not found"), std::string::npos) << outcome.warning;
  EXPECT_TRUE(fs::exists(dir_ / "fig7.csv"));
  EXPECT_TRUE(fs::exists(dir_ / "fig7.gp"));
  EXPECT_FALSE(fs::exists(dir_ / "fig7.png"));
  EXPECT_FALSE(fs::exists(dir_ / "fig7.svg"));
}

TEST_F(PlotTest, WithAnEmptyPathTheTwoArgumentCallWarns) {
  write("fig4.csv", kFig4);
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  ::setenv("PATH", dir_.c_str(), 1);
  EXPECT_FALSE(ngrc::gnuplot_available());
  const ngrc::PlotOutcome outcome = ngrc::write_figure(dir_, "fig4");
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_FALSE(outcome.rendered);
  EXPECT_FALSE(outcome.warning.empty());
  EXPECT_TRUE(fs::exists(dir_ / "fig4.gp"));
}

TEST_F(PlotTest, AFailingGnuplotIsAWarningNotAnException) {
  write("fig7.csv", kFig7);
  ngrc::PlotOptions options;
  options.gnuplot = "/bin/false";
  if (!ngrc::gnuplot_available(options.gnuplot)) GTEST_SKIP() << "no /bin/false";
  const ngrc::PlotOutcome outcome = ngrc::write_figure(dir_, "fig7", options);
  EXPECT_FALSE(outcome.rendered);
  EXPECT_NE(outcome.warning.find("gnuplot failed"), std::string::npos) << outcome.warning;
  EXPECT_FALSE(fs::exists(dir_ / "fig7.png"));
  for (const auto& entry : fs::directory_iterator(dir_)) {
    EXPECT_EQ(entry.path().filename().string().find(".render."), std::string::npos)
        << "temporary file left behind: " << entry.path();
  }
}

TEST_F(PlotTest, GnuplotRendersPngAndSvgForEveryFigure) {
  if (!ngrc::gnuplot_available()) GTEST_SKIP() << "gnuplot is not on PATH";
  const std::map<std::string, std::string> fixtures = {
      {"fig2", kFig2}, {"fig3", kFig3}, {"fig4", kFig4}, {"fig5", kFig5},
      {"fig6", kFig4}, {"fig7", kFig7}, {"fig8", kFig7}};
  // A folder name with a space and a quote: paths never pass through a shell.
  const fs::path dir = dir_ / "out dir'\"$x";
  fs::create_directories(dir);
  for (const auto& [name, csv] : fixtures) {
    std::ofstream(dir / (name + ".csv")) << csv;
    const ngrc::PlotOutcome outcome = ngrc::write_figure(dir, name);
    EXPECT_TRUE(outcome.rendered) << name << ": " << outcome.warning;
    for (const char* ext : {".png", ".svg"}) {
      const fs::path image = dir / (name + ext);
      ASSERT_TRUE(fs::exists(image)) << image;
      EXPECT_GT(fs::file_size(image), 1000u) << image;
    }
  }
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(entry.path().filename().string().find(".render."), std::string::npos)
        << "temporary file left behind: " << entry.path();
  }
  EXPECT_EQ(files, 4 * fixtures.size());  // csv, gp, png, svg
}
