#include "paper/reproduce.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/output_folder.hpp"
#include "ngrc/experiments/experiment_config.hpp"
#include "paper/figure_data.hpp"
#include "paper/paper.hpp"
#include "test_helpers.hpp"

namespace {
namespace fs = std::filesystem;

ngrc::ReproduceOptions small(const fs::path& out, int threads) {
  ngrc::ReproduceOptions o;
  o.out = out;
  o.threads = threads;
  o.render = false;
  auto fig3 = std::get<ngrc::PredictionSweepConfig>(ngrc::paper_config("fig3"));
  fig3.trials = 4;
  fig3.m_train_min = 8;
  fig3.m_train_max = 11;
  o.experiments.push_back(fig3);
  o.experiments.push_back(ngrc::paper_config("fig4"));
  auto fig8 = std::get<ngrc::NoiseSweepConfig>(ngrc::paper_config("fig8"));
  fig8.trials = 6;
  fig8.k_step = 0.5;
  o.experiments.push_back(fig8);
  return o;
}

std::size_t count_entries(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), {}));
}

bool contains(const std::string& text, const std::string& needle) {
  return text.find(needle) != std::string::npos;
}

TEST(Reproduce, ByteIdenticalForOneAndTwoThreads) {
  const ScratchDir scratch("reproduce_test");
  const fs::path& root = scratch.path();
  const auto a = ngrc::reproduce(small(root / "one", 1));
  const auto b = ngrc::reproduce(small(root / "two", 2));
  ASSERT_EQ(a.outcome, ngrc::RunOutcome::completed);
  ASSERT_EQ(b.outcome, ngrc::RunOutcome::completed);
  for (const char* f : {"fig3.csv", "fig4.csv", "fig8.csv", "report.json", "report.md"}) {
    EXPECT_EQ(ngrc::read_file(root / "one" / f), ngrc::read_file(root / "two" / f)) << f;
  }
  const auto report = nlohmann::json::parse(ngrc::read_file(root / "one" / "report.json"));
  bool found = false;
  for (const auto& c : report["claims"]) {
    if (c["id"] == "fig4.k0.9.first_below_1pct") {
      EXPECT_EQ(c["measured"], 48);
      EXPECT_EQ(c["paper"], 48);
      EXPECT_TRUE(c["stderr"].is_null());
      found = true;
    }
  }
  EXPECT_TRUE(found);
  const auto run = nlohmann::json::parse(ngrc::read_file(root / "two" / "run.json"));
  EXPECT_EQ(run["threads"], 2);
  EXPECT_EQ(run["experiments"].size(), 3U);
  EXPECT_EQ(run["experiments"][2]["config"]["trials"], 6);
  EXPECT_TRUE(run.contains("git_hash"));
  EXPECT_EQ(run["instruction_set"], std::string(ngrc::instruction_set()));
  EXPECT_TRUE(run.contains("command_line"));
  EXPECT_TRUE(fs::exists(root / "one" / "fig4.gp"));
  EXPECT_TRUE(ngrc::has_output_marker(root / "one"));
}

// Fig. 3 with its readings, small: base, clean_test and coarse_alpha run
// jointly on one draw, measurement and region_restart on their own. Every
// file equals that of the reading run alone, for one and two threads.
TEST(Reproduce, JointReadingsEqualSeparateRunsForOneAndTwoThreads) {
  const ScratchDir scratch("reproduce_test");
  const fs::path& root = scratch.path();
  auto options = [&](const char* dir, int threads) {
    ngrc::ReproduceOptions o;
    o.out = root / dir;
    o.threads = threads;
    o.render = false;
    o.only = {"fig2", "fig3", "fig4"};
    o.trials = 2;
    return o;
  };
  ASSERT_EQ(ngrc::reproduce(options("one", 1)).outcome, ngrc::RunOutcome::completed);
  ASSERT_EQ(ngrc::reproduce(options("two", 2)).outcome, ngrc::RunOutcome::completed);
  const auto run = nlohmann::json::parse(ngrc::read_file(root / "one" / "run.json"));
  std::vector<std::string> names;
  for (const auto& e : run["experiments"]) names.push_back(e["name"]);
  const std::vector<std::string> plan{"fig2",
                                      "fig3",
                                      "fig3_clean_test",
                                      "fig3_measurement",
                                      "fig3_region_restart",
                                      "fig3_coarse_alpha",
                                      "fig4"};
  EXPECT_EQ(names, plan);
  for (const auto& entry : fs::directory_iterator(root / "one")) {
    const std::string f = entry.path().filename().string();
    if (f == "run.json") continue;
    EXPECT_EQ(ngrc::read_file(entry.path()), ngrc::read_file(root / "two" / f)) << f;
  }
  // The joint group's readings, each run alone.
  auto fig3 = std::get<ngrc::PredictionSweepConfig>(ngrc::paper_config("fig3"));
  fig3.trials = 2;
  auto clean = fig3;
  clean.noise = ngrc::NoiseReading::process_clean_test;
  auto coarse = fig3;
  coarse.alpha_search.points_per_decade = 1;
  coarse.alpha_search.refine_iterations = 0;
  const std::vector<std::pair<std::string, ngrc::PredictionSweepConfig>> alone{
      {"fig3", fig3}, {"fig3_clean_test", clean}, {"fig3_coarse_alpha", coarse}};
  for (const auto& [name, config] : alone) {
    SCOPED_TRACE(name);
    bool checked = false;
    for (const auto& e : run["experiments"]) {
      if (e["name"] != name) continue;
      EXPECT_EQ(e["config"], ngrc::config_to_json(config));
      checked = true;
    }
    EXPECT_TRUE(checked);
    ngrc::MonteCarloOptions mc;
    mc.threads = 1;
    std::ostringstream csv;
    ngrc::write_prediction_sweep_csv(csv, ngrc::run_prediction_sweep(config, mc));
    EXPECT_EQ(csv.str(), ngrc::read_file(root / "one" / (name + ".csv")));
  }
}

TEST(Reproduce, InterruptLeavesNoOutputBehind) {
  const ScratchDir scratch("reproduce_test");
  const fs::path& root = scratch.path();
  std::atomic<bool> cancel{false};
  auto options = small(root / "results", 1);
  options.cancel = &cancel;
  options.progress = [&](std::string_view, std::size_t done, std::size_t) {
    if (done >= 3) cancel = true;
  };
  const auto r = ngrc::reproduce(options);
  EXPECT_EQ(r.outcome, ngrc::RunOutcome::cancelled);
  EXPECT_FALSE(fs::exists(root / "results"));
  EXPECT_EQ(count_entries(root), 0U);  // no temporary folder either
}

TEST(Reproduce, InterruptKeepsOldResultsAndRerunReplacesThem) {
  const ScratchDir scratch("reproduce_test");
  const fs::path& root = scratch.path();
  auto options = small(root / "results", 2);
  ASSERT_EQ(ngrc::reproduce(options).outcome, ngrc::RunOutcome::completed);
  const std::string before = ngrc::read_file(root / "results" / "report.json");
  std::atomic<bool> cancel{false};
  auto interrupted = options;
  interrupted.cancel = &cancel;
  interrupted.progress = [&](std::string_view, std::size_t, std::size_t) { cancel = true; };
  EXPECT_EQ(ngrc::reproduce(interrupted).outcome, ngrc::RunOutcome::cancelled);
  EXPECT_EQ(ngrc::read_file(root / "results" / "report.json"), before);
  EXPECT_EQ(count_entries(root), 1U);  // no results.tmp-* left behind
  ASSERT_EQ(ngrc::reproduce(options).outcome, ngrc::RunOutcome::completed);
  EXPECT_EQ(ngrc::read_file(root / "results" / "report.json"), before);
  EXPECT_EQ(count_entries(root), 1U);  // no .old or .tmp siblings left
}

TEST(Reproduce, RefusesToReplaceAForeignFolder) {
  const ScratchDir scratch("reproduce_test");
  const fs::path& root = scratch.path();
  fs::create_directories(root / "home");
  ngrc::write_file_atomically(root / "home" / "thesis.tex", [](std::ostream& os) { os << "x"; });
  EXPECT_THROW((void)ngrc::reproduce(small(root / "home", 1)), ngrc::InputError);
  EXPECT_TRUE(fs::exists(root / "home" / "thesis.tex"));
}

// Regression: a folder that merely contained a file named run.json used to
// be taken for a results folder and replaced.
TEST(Reproduce, RefusesAFolderWithRunJsonButNoMarker) {
  const ScratchDir scratch("reproduce_test");
  const fs::path& root = scratch.path();
  fs::create_directories(root / "work");
  ngrc::write_file_atomically(root / "work" / "run.json", [](std::ostream& os) { os << "{}"; });
  ngrc::write_file_atomically(root / "work" / "notes.txt", [](std::ostream& os) { os << "mine"; });
  expect_input_error([&] { (void)ngrc::reproduce(small(root / "work", 1)); }, "refusing");
  EXPECT_EQ(ngrc::read_file(root / "work" / "notes.txt"), "mine");
  EXPECT_EQ(ngrc::read_file(root / "work" / "run.json"), "{}");
  EXPECT_EQ(count_entries(root), 1U);
}

// Regression: a control task whose model cannot be trained exited 0 with an
// empty CSV and no claims.
TEST(Reproduce, AnExperimentThatProducesNothingIsAnError) {
  const ScratchDir scratch("reproduce_test");
  const fs::path& root = scratch.path();
  ngrc::ReproduceOptions o;
  o.out = root / "results";
  o.render = false;
  auto fig4 = std::get<ngrc::ControlTaskConfig>(ngrc::paper_config("fig4"));
  fig4.training.data.train_points = 1;  // 1 sample for 7 weights, alpha = 0: no model
  o.experiments.push_back(fig4);
  try {
    (void)ngrc::reproduce(o);
    ADD_FAILURE() << "expected ExperimentFailed";
  } catch (const ngrc::ExperimentFailed& e) {
    EXPECT_TRUE(contains(e.what(), "experiment 'fig4' failed")) << e.what();
  }
  EXPECT_EQ(count_entries(root), 0U);
}

// The report states what the run computed: the task's own M_train, and
// failure counts summed from the results (no fixed conclusions).
TEST(Reproduce, ReportStatesOnlyWhatWasComputed) {
  const ScratchDir scratch("reproduce_test");
  const fs::path& root = scratch.path();
  auto options = small(root / "results", 1);
  std::get<ngrc::ControlTaskConfig>(options.experiments[1]).training.data.train_points = 12;
  const auto r = ngrc::reproduce(options);
  const std::string md = ngrc::read_file(root / "results" / "report.md");
  EXPECT_TRUE(contains(md, "M_train = 12, sigma_u = 0.1")) << md;
  EXPECT_FALSE(contains(md, "No run can fail"));
  EXPECT_FALSE(contains(md, "trapping quadrilateral"));  // fig3 here discards on divergence
  EXPECT_TRUE(contains(md, "`escape = \"diverge\"`"));
  const auto report = nlohmann::json::parse(ngrc::read_file(root / "results" / "report.json"));
  int failed = 0;
  for (const auto& c : report["claims"]) {
    const std::string id = c["id"];
    if (id.rfind("fig8.failure_rate.", 0) == 0) failed += 1;
  }
  EXPECT_EQ(failed, 5);
  EXPECT_TRUE(contains(md, "Default reading: ")) << md;
  EXPECT_TRUE(contains(md, "runs with |K| <= 0.9 failed")) << md;
  EXPECT_FALSE(r.claims.empty());
}

TEST(Reproduce, RejectsUnknownFigureAndBadTrials) {
  ngrc::ReproduceOptions o;
  o.only = {"fig9"};
  EXPECT_THROW((void)ngrc::reproduce(o), ngrc::InputError);
  o.only = {};
  o.trials = 0;
  EXPECT_THROW((void)ngrc::reproduce(o), ngrc::InputError);
}

TEST(Reproduce, SigmaLabels) {
  EXPECT_EQ(ngrc::sigma_label(1e-5), "1e-05");
  EXPECT_EQ(ngrc::sigma_label(0.1), "1e-01");
}

}  // namespace
