#include "paper/reproduce.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/info.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <ostream>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/output_folder.hpp"
#include "ngrc/experiments/experiment_config.hpp"
#include "paper/figure_data.hpp"
#include "paper/paper.hpp"
#include "paper/plot.hpp"
#include "paper/report.hpp"

namespace ngrc {
namespace fs = std::filesystem;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// ------------------------------------------------ alternative readings --

// The paper leaves some choices open; each alternative reading runs the base
// experiment with one choice changed (same seeds), and the report puts its
// numbers beside the default's. Descriptions are built from the values used.
struct Alternative {
  std::string reading;      // file suffix, e.g. "clean_test"
  std::string description;  // for the report
  ExperimentConfig config;
};

std::string alpha_grid_text(const AlphaSearchOptions& a) {
  return fmt::format("alpha on {{{}{:g}, {:g}, ..., {}}}, no refinement",
                     a.include_zero ? "0, " : "", std::pow(10.0, a.log10_alpha_min),
                     std::pow(10.0, a.log10_alpha_min + 1.0), format_double(a.alpha_max));
}

std::vector<Alternative> alternatives_for(const ExperimentConfig& base) {
  std::vector<Alternative> out;
  if (const auto* c = std::get_if<PredictionSweepConfig>(&base)) {
    const auto names = c->plant.make()->state_names();
    PredictionSweepConfig a = *c;
    a.noise = NoiseReading::process_clean_test;
    out.push_back(
        {"clean_test", "process noise in the map, test targets noise-free F(X_i, u_i)", a});
    a = *c;
    a.noise = NoiseReading::measurement;
    out.push_back({"measurement",
                   fmt::format("measurement noise on {} (clean map)",
                               names.size() == 2 ? names[0] + " and " + names[1]
                                                 : fmt::format("{}", fmt::join(names, ", "))),
                   a});
    a = *c;
    a.training.escape = EscapeTest::region;
    a.training.max_restarts = 1000;
    a.m_train_min = a.m_train_max = a.report_m_train;  // restarts make it costly
    out.push_back({"region_restart",
                   fmt::format("discard the dataset whenever it leaves the trapping region (at "
                               "most {} restarts; M_train = {} only)",
                               a.training.max_restarts, a.report_m_train),
                   a});
    a = *c;
    a.alpha_search.points_per_decade = 1;
    a.alpha_search.refine_iterations = 0;
    out.push_back({"coarse_alpha", alpha_grid_text(a.alpha_search), a});
  } else if (const auto* s = std::get_if<NoiseSweepConfig>(&base)) {
    NoiseSweepConfig a = *s;
    a.k_step = 0.05;
    out.push_back(
        {"k_step_0.05",
         fmt::format("K grid step {} ({} gains)", format_double(a.k_step), a.gains().size()), a});
    if (s->model_error > 0.0) {
      a = *s;
      a.perturb_control_weights = false;
      out.push_back({"fixed_wu", "dW perturbs W_X only; W_u as learned", a});
    }
  }
  return out;
}

void apply_overrides(ExperimentConfig& config, const ReproduceOptions& options) {
  std::visit(
      [&](auto& c) {
        if (options.seed) c.seed = *options.seed;
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, PredictionSweepConfig> ||
                      std::is_same_v<C, NoiseSweepConfig>) {
          if (options.trials) c.trials = *options.trials;
        }
      },
      config);
}

// ---------------------------------------------------------- the run --

// A failed experiment stops the reproduction: nothing is written.
template <class R>
void require_ok(const std::string& name, const R& r) {
  if (r.status == ExperimentStatus::failed) {
    throw ExperimentFailed(fmt::format("experiment '{}' failed: {}", name,
                                       r.message.empty() ? "it produced no results" : r.message));
  }
}

// Runs one config, writes its CSV (and, for a base experiment, its figure);
// returns false if cancelled.
bool run_one(const std::string& name, const ExperimentConfig& config, bool plot,
             const OutputFolder& dir, const ReproduceOptions& options, ComputedRun& computed,
             ReproduceResult& result) {
  MonteCarloOptions mc;
  mc.threads = options.threads;
  mc.cancel = options.cancel;
  if (options.progress) {
    mc.progress = [&](std::size_t d, std::size_t t) { options.progress(name, d, t); };
  }
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path csv = dir.file(name + ".csv");
  bool cancelled = false;
  std::string script;
  // Runs, checks, writes the CSV and keeps the result in `store`.
  auto finish = [&](auto r, auto& store, auto&& write) {
    cancelled = r.status == ExperimentStatus::cancelled;
    if (cancelled) return;
    require_ok(name, r);
    write_file_atomically(csv, [&](std::ostream& os) { write(os, r); });
    if (plot) script = figure_script(name, config, r);
    store[name] = std::move(r);
  };
  std::visit(
      [&](const auto& c) {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, AttractorConfig>) {
          finish(
              run_attractor(c), computed.attractors,
              [&](std::ostream& os, const AttractorResult& r) { write_attractor_csv(os, c, r); });
        } else if constexpr (std::is_same_v<C, PredictionSweepConfig>) {
          finish(run_prediction_sweep(c, mc), computed.predictions,
                 [](std::ostream& os, const PredictionSweepResult& r) {
                   write_prediction_sweep_csv(os, r);
                 });
        } else if constexpr (std::is_same_v<C, ControlTaskConfig>) {
          finish(run_control_task(c), computed.tasks,
                 [&](std::ostream& os, const ControlTaskResult& r) {
                   write_control_task_csv(os, c, r);
                 });
        } else if constexpr (std::is_same_v<C, ForecastConfig>) {
          finish(run_forecast_experiment(c), computed.forecasts,
                 [&](std::ostream& os, const ForecastExperimentResult& r) {
                   write_forecast_csv(os, c, r);
                 });
        } else {
          finish(run_noise_sweep(c, mc), computed.sweeps,
                 [](std::ostream& os, const NoiseSweepResult& r) { write_noise_sweep_csv(os, r); });
        }
      },
      config);
  if (options.cancel != nullptr && options.cancel->load()) cancelled = true;
  if (cancelled) return false;
  computed.configs[name] = config;
  computed.order.push_back(name);
  ExperimentTiming timing;
  timing.name = name;
  timing.compute_seconds = seconds_since(t0);
  if (plot) {
    const auto p0 = std::chrono::steady_clock::now();
    PlotOptions plot_options;
    plot_options.render = options.render;
    const PlotOutcome outcome = write_figure(dir.path(), name, script, plot_options);
    if (!outcome.warning.empty()) result.warnings.push_back(name + ": " + outcome.warning);
    timing.plot_seconds = seconds_since(p0);
  }
  result.timings.push_back(timing);
  return true;
}

nlohmann::json run_json(const ComputedRun& c, const ReproduceResult& result,
                        const ReproduceOptions& options) {
  nlohmann::json j;
  j["format"] = "ngrc-run";
  j["version"] = std::string(version());
  j["git_hash"] = std::string(git_hash());
  j["command_line"] = options.command_line;
  j["seed"] = options.seed ? nlohmann::json(*options.seed) : nlohmann::json(nullptr);
  j["trials_override"] = options.trials ? nlohmann::json(*options.trials) : nlohmann::json(nullptr);
  j["threads_requested"] = options.threads;
  j["threads"] = options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  nlohmann::json exps = nlohmann::json::array();
  for (const auto& t : result.timings) {
    nlohmann::json e;
    e["name"] = t.name;
    e["config"] = config_to_json(c.configs.at(t.name));
    if (auto d = c.descriptions.find(t.name); d != c.descriptions.end()) e["reading"] = d->second;
    e["compute_seconds"] = t.compute_seconds;
    e["plot_seconds"] = t.plot_seconds;
    exps.push_back(std::move(e));
  }
  j["experiments"] = exps;
  j["compute_seconds"] = result.compute_seconds;
  j["plot_seconds"] = result.plot_seconds;
  j["total_seconds"] = result.total_seconds;
  j["warnings"] = result.warnings;
  return j;
}

}  // namespace

std::string sigma_label(double sigma) {
  return fmt::format("{:.0e}", sigma);
}

void ReproduceOptions::validate() const {
  for (const auto& name : only) (void)paper_config_text(name);
  if (trials && *trials < 1)
    throw InputError(fmt::format("--trials must be >= 1, got {}", *trials));
  if (threads < 0) throw InputError(fmt::format("--threads must be >= 0, got {}", threads));
  if (out.empty()) throw InputError("--out must not be empty");
}

ReproduceResult reproduce(const ReproduceOptions& options) {
  options.validate();
  const auto t0 = std::chrono::steady_clock::now();
  // The plan: (name, config, base name or "" , description) in order.
  struct Item {
    std::string name;
    ExperimentConfig config;
    std::string base;
    std::string description;
  };
  std::vector<Item> plan;
  const bool defaults = options.experiments.empty();
  std::vector<ExperimentConfig> bases = options.experiments;
  if (defaults) {
    for (const auto& name : paper_figures()) {
      if (options.only.empty() ||
          std::find(options.only.begin(), options.only.end(), name) != options.only.end()) {
        bases.push_back(paper_config(name));
      }
    }
  }
  for (auto& base : bases) {
    apply_overrides(base, options);
    const std::string name = name_of(base);
    validate_config(base, name);
    plan.push_back({name, base, "", ""});
    if (defaults && options.alternatives) {
      for (auto& alt : alternatives_for(base)) {
        plan.push_back({name + "_" + alt.reading, std::move(alt.config), name, alt.description});
      }
    }
  }

  // Everything is written into a temporary sibling, moved into place at the
  // end; a failed or interrupted run leaves DIR as it was.
  OutputFolder dir(options.out, "--out");
  ReproduceResult result;
  ComputedRun computed;
  for (const auto& item : plan) {
    if (!item.base.empty()) {
      computed.base_of[item.name] = item.base;
      computed.descriptions[item.name] = item.description;
    }
    // Only a base experiment is plotted; alternative readings are data only.
    if (!run_one(item.name, item.config, item.base.empty(), dir, options, computed, result)) {
      result.outcome = RunOutcome::cancelled;
      result.total_seconds = seconds_since(t0);
      return result;
    }
  }
  result.claims = make_claims(computed);
  write_file_atomically(dir.file("report.json"), [&](std::ostream& os) {
    os << claims_json(result.claims).dump(2) << '\n';
  });
  const std::string md = report_markdown(computed, result.claims, options);
  write_file_atomically(dir.file("report.md"), [&](std::ostream& os) { os << md; });
  for (const auto& t : result.timings) {
    result.compute_seconds += t.compute_seconds;
    result.plot_seconds += t.plot_seconds;
  }
  result.total_seconds = seconds_since(t0);
  const nlohmann::json run = run_json(computed, result, options);
  write_file_atomically(dir.file("run.json"), [&](std::ostream& os) { os << run.dump(2) << '\n'; });
  if (options.cancel != nullptr && options.cancel->load()) {
    result.outcome = RunOutcome::cancelled;
    return result;
  }
  dir.commit();
  result.out = dir.destination();
  result.total_seconds = seconds_since(t0);
  return result;
}

}  // namespace ngrc
