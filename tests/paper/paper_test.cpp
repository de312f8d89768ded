// The paper's data: the embedded figure configurations and values.
#include "paper/paper.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "ngrc/core/error.hpp"
#include "paper/embedded.hpp"
#include "test_helpers.hpp"

namespace {

std::string source_file(const std::string& path) {
  std::ifstream in(std::string(NGRC_SOURCE_DIR) + "/apps/paper/" + path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(PaperConfig, EveryFigureParsesAndCarriesItsName) {
  const std::vector<std::string> expected{"fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "fig8"};
  EXPECT_EQ(ngrc::paper_figures(), expected);
  for (const auto& name : ngrc::paper_figures()) {
    const ngrc::ExperimentConfig config = ngrc::paper_config(name);
    EXPECT_EQ(ngrc::name_of(config), name);
  }
  EXPECT_EQ(ngrc::kind_of(ngrc::paper_config("fig3")), ngrc::ExperimentKind::prediction_sweep);
  EXPECT_EQ(ngrc::kind_of(ngrc::paper_config("fig8")), ngrc::ExperimentKind::noise_sweep);
  // The paper's Fig. 3 rule is divergence, whatever the kind's default.
  EXPECT_EQ(std::get<ngrc::PredictionSweepConfig>(ngrc::paper_config("fig3")).training.escape,
            ngrc::EscapeTest::diverge);
}

TEST(PaperConfig, UnknownFigureIsAnInputError) {
  expect_input_error([] { (void)ngrc::paper_config("fig9"); }, "unknown figure 'fig9'");
  expect_input_error([] { (void)ngrc::paper_config(""); }, "unknown figure ''");
}

TEST(Embedded, FilesMatchTheSourceTree) {
  std::size_t figures = 0, plots = 0, values = 0;
  for (const auto& f : ngrc::embedded_files()) {
    EXPECT_EQ(f.text, source_file(std::string(f.path))) << f.path;
    figures += f.path.starts_with("figures/");
    plots += f.path.starts_with("plots/");
    values += f.path == "paper_values.toml";
  }
  EXPECT_EQ(figures, 7U);
  EXPECT_EQ(plots, 6U);  // frame + one per experiment kind (five kinds)
  EXPECT_EQ(values, 1U);
}

TEST(PaperValues, ComeFromTheEmbeddedFile) {
  EXPECT_DOUBLE_EQ(ngrc::paper_value("fig8.failure_rate.1e-01"), 0.111);
  EXPECT_DOUBLE_EQ(ngrc::paper_value("fig4.k0.9.first_below_1pct"), 48.0);
  EXPECT_TRUE(std::isnan(ngrc::paper_value("nope")));
  EXPECT_EQ(ngrc::paper_values().size(), 36U);
  EXPECT_EQ(ngrc::paper_values(),
            ngrc::parse_paper_values(source_file("paper_values.toml"), "paper_values.toml"));
}

TEST(PaperValues, ParserNamesFileLineAndKey) {
  const auto parsed = ngrc::parse_paper_values("[values]\n\"a.b\" = 2\n\"c\" = 0.5\n", "v.toml");
  EXPECT_DOUBLE_EQ(parsed.at("a.b"), 2.0);
  EXPECT_DOUBLE_EQ(parsed.at("c"), 0.5);
  expect_input_error([] { (void)ngrc::parse_paper_values("[values]\nx = \"1\"\n", "v.toml"); },
                     "v.toml:2: key 'x'");
  expect_input_error([] { (void)ngrc::parse_paper_values("[values]\nx = inf\n", "v.toml"); },
                     "v.toml:2: key 'x'");
  expect_input_error([] { (void)ngrc::parse_paper_values("[other]\nx = 1\n", "v.toml"); },
                     "unknown key 'other'");
  expect_input_error([] { (void)ngrc::parse_paper_values("[values]\nx = 1\nx = 2\n", "v.toml"); },
                     "v.toml:3");
}

}  // namespace
