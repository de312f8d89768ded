#include "paper/reproduce.hpp"

#include <gtest/gtest.h>
#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace {
namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("ngrc_reproduce_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

ngrc::ReproduceOptions small(const fs::path& out, int threads) {
  ngrc::ReproduceOptions o;
  o.out = out;
  o.threads = threads;
  o.render = false;
  auto fig3 = ngrc::Fig3Config{};
  fig3.trials = 4;
  fig3.m_train_min = 8;
  fig3.m_train_max = 11;
  o.experiments.push_back(fig3);
  o.experiments.push_back(ngrc::control_task_defaults("fig4"));
  auto fig8 = ngrc::noise_sweep_defaults("fig8");
  fig8.trials = 6;
  fig8.k_step = 0.5;
  o.experiments.push_back(fig8);
  return o;
}

std::size_t count_entries(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), {}));
}

TEST(Reproduce, ByteIdenticalForOneAndTwoThreads) {
  const fs::path root = fresh_dir("threads");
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
  EXPECT_TRUE(fs::exists(root / "one" / "fig4.gp"));
}

TEST(Reproduce, InterruptLeavesNoOutputBehind) {
  const fs::path root = fresh_dir("cancel");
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
  const fs::path root = fresh_dir("rerun");
  auto options = small(root / "results", 2);
  ASSERT_EQ(ngrc::reproduce(options).outcome, ngrc::RunOutcome::completed);
  const std::string before = ngrc::read_file(root / "results" / "report.json");
  std::atomic<bool> cancel{false};
  auto interrupted = options;
  interrupted.cancel = &cancel;
  interrupted.progress = [&](std::string_view, std::size_t, std::size_t) { cancel = true; };
  EXPECT_EQ(ngrc::reproduce(interrupted).outcome, ngrc::RunOutcome::cancelled);
  EXPECT_EQ(ngrc::read_file(root / "results" / "report.json"), before);
  ASSERT_EQ(ngrc::reproduce(options).outcome, ngrc::RunOutcome::completed);
  EXPECT_EQ(ngrc::read_file(root / "results" / "report.json"), before);
  EXPECT_EQ(count_entries(root), 1U);  // no .old or .tmp siblings left
}

TEST(Reproduce, RefusesToReplaceAForeignFolder) {
  const fs::path root = fresh_dir("foreign");
  fs::create_directories(root / "home");
  ngrc::write_file_atomically(root / "home" / "thesis.tex", [](std::ostream& os) { os << "x"; });
  EXPECT_THROW((void)ngrc::reproduce(small(root / "home", 1)), ngrc::InputError);
  EXPECT_TRUE(fs::exists(root / "home" / "thesis.tex"));
}

TEST(Reproduce, RejectsUnknownFigureAndBadTrials) {
  ngrc::ReproduceOptions o;
  o.only = {"fig9"};
  EXPECT_THROW((void)ngrc::reproduce(o), ngrc::InputError);
  o.only = {};
  o.trials = 0;
  EXPECT_THROW((void)ngrc::reproduce(o), ngrc::InputError);
}

TEST(Reproduce, PaperValuesAndLabels) {
  EXPECT_EQ(ngrc::sigma_label(1e-5), "1e-05");
  EXPECT_EQ(ngrc::sigma_label(0.1), "1e-01");
  EXPECT_DOUBLE_EQ(ngrc::paper_value("fig8.failure_rate.1e-01"), 0.111);
  EXPECT_TRUE(std::isnan(ngrc::paper_value("nope")));
}

}  // namespace
