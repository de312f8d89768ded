#include "paper/reproduce.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/info.h>
#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/task_group.h>

#include <algorithm>
#include <chrono>
#include <exception>
#include <mutex>
#include <nlohmann/json.hpp>
#include <ostream>
#include <variant>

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

// One plan item: what it runs and, once run, what it produced. Jobs fill
// only their own items, so they can run concurrently.
struct Item {
  Item(std::string name_, ExperimentConfig config_, std::string base_ = {},
       std::string description_ = {})
      : name(std::move(name_)),
        config(std::move(config_)),
        base(std::move(base_)),
        description(std::move(description_)) {}
  std::string name;
  ExperimentConfig config;
  std::string base;  // "" for a base experiment
  std::string description;
  using Result = std::variant<std::monostate, AttractorResult, PredictionSweepResult,
                              ControlTaskResult, ForecastExperimentResult, NoiseSweepResult>;
  Result result;
  std::string script;  // the figure script (base experiments only)
  bool cancelled = false;
  ExperimentTiming timing;
  std::string warning;  // from plotting
  [[nodiscard]] bool plotted() const { return base.empty(); }
};

// Checks one finished result, writes its CSV and keeps it in the item.
template <class R, class Write>
void finish(Item& item, const OutputFolder& dir, R r, Write&& write) {
  item.cancelled = r.status == ExperimentStatus::cancelled;
  if (item.cancelled) return;
  require_ok(item.name, r);
  write_file_atomically(dir.file(item.name + ".csv"), [&](std::ostream& os) { write(os, r); });
  if (item.plotted()) item.script = figure_script(item.name, item.config, r);
  item.result = std::move(r);
}

void write_prediction(std::ostream& os, const PredictionSweepResult& r) {
  write_prediction_sweep_csv(os, r);
}

// Runs one job: one experiment, or the prediction sweeps of one
// prediction_sweep_groups group jointly (their time is shared equally).
void run_job(std::vector<Item>& plan, const std::vector<std::size_t>& job, const OutputFolder& dir,
             const MonteCarloOptions& mc) {
  Item& lead = plan[job.front()];
  const auto t0 = std::chrono::steady_clock::now();
  if (std::holds_alternative<PredictionSweepConfig>(lead.config)) {
    std::vector<PredictionSweepConfig> configs;
    for (std::size_t i : job) configs.push_back(std::get<PredictionSweepConfig>(plan[i].config));
    auto results = run_prediction_sweeps(configs, mc);
    for (std::size_t k = 0; k < job.size(); ++k) {
      finish(plan[job[k]], dir, std::move(results[k]), write_prediction);
    }
  } else {
    std::visit(
        [&](const auto& c) {
          using C = std::decay_t<decltype(c)>;
          if constexpr (std::is_same_v<C, AttractorConfig>) {
            finish(lead, dir, run_attractor(c), [&](std::ostream& os, const AttractorResult& r) {
              write_attractor_csv(os, c, r);
            });
          } else if constexpr (std::is_same_v<C, ControlTaskConfig>) {
            finish(lead, dir, run_control_task(c),
                   [&](std::ostream& os, const ControlTaskResult& r) {
                     write_control_task_csv(os, c, r);
                   });
          } else if constexpr (std::is_same_v<C, ForecastConfig>) {
            finish(lead, dir, run_forecast_experiment(c),
                   [&](std::ostream& os, const ForecastExperimentResult& r) {
                     write_forecast_csv(os, c, r);
                   });
          } else if constexpr (std::is_same_v<C, NoiseSweepConfig>) {
            finish(
                lead, dir, run_noise_sweep(c, mc),
                [](std::ostream& os, const NoiseSweepResult& r) { write_noise_sweep_csv(os, r); });
          }
        },
        lead.config);
  }
  const double seconds = seconds_since(t0) / static_cast<double>(job.size());
  for (std::size_t i : job) {
    plan[i].timing.name = plan[i].name;
    plan[i].timing.compute_seconds = seconds;
  }
}

// Runs fn(k) for k < n: in order on this thread when threads == 1, else as
// concurrent tasks in an arena of `threads` threads (their nested Monte-Carlo
// runs share it, monte_carlo.hpp). An exception in fn(k) is kept in
// errors[k]; the caller rethrows them in order, so the error reported does not
// depend on the thread count.
template <class Fn>
void for_each_task(std::size_t n, int threads, std::vector<std::exception_ptr>& errors, Fn&& fn) {
  errors.assign(n, nullptr);
  auto guarded = [&](std::size_t k) {
    try {
      fn(k);
    } catch (...) {
      errors[k] = std::current_exception();
    }
  };
  if (threads == 1) {
    for (std::size_t k = 0; k < n; ++k) {
      guarded(k);
      if (errors[k]) return;  // as a serial run: nothing after a failure
    }
    return;
  }
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::task_group group;
    for (std::size_t k = 0; k < n; ++k) group.run([&guarded, k] { guarded(k); });
    group.wait();
  });
}

void rethrow_first(const std::vector<std::exception_ptr>& errors) {
  for (const auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

nlohmann::json run_json(const ComputedRun& c, const ReproduceResult& result,
                        const ReproduceOptions& options) {
  nlohmann::json j;
  j["format"] = "ngrc-run";
  j["version"] = std::string(version());
  j["git_hash"] = std::string(git_hash());
  j["instruction_set"] = std::string(instruction_set());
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
  // The plan: the base experiments in order, each followed by its readings.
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
  const bool overridden = options.seed.has_value() || options.trials.has_value();
  for (auto& base : bases) {
    apply_overrides(base, options);
    const std::string name = name_of(base);
    // Before anything runs. The paper's own configs were validated when
    // paper_config parsed them (their orbit searches are a few percent of
    // the reproduction), so they are validated again only with an override.
    if (!defaults || overridden) validate_config(base, name);
    plan.emplace_back(name, base);
    if (defaults && options.alternatives) {
      for (auto& alt : alternatives_for(base)) {
        plan.emplace_back(name + "_" + alt.reading, std::move(alt.config), name, alt.description);
      }
    }
  }
  // The jobs: prediction sweeps that draw the same data run jointly
  // (run_prediction_sweeps); every other experiment is a job of its own.
  std::vector<std::vector<std::size_t>> jobs;
  {
    std::vector<std::size_t> sweeps;
    std::vector<PredictionSweepConfig> configs;
    for (std::size_t i = 0; i < plan.size(); ++i) {
      if (const auto* c = std::get_if<PredictionSweepConfig>(&plan[i].config)) {
        sweeps.push_back(i);
        configs.push_back(*c);
      }
    }
    const auto groups = prediction_sweep_groups(configs);
    std::vector<int> group_of(plan.size(), -1);
    for (std::size_t g = 0; g < groups.size(); ++g) {
      for (std::size_t k : groups[g]) group_of[sweeps[k]] = static_cast<int>(g);
    }
    std::vector<bool> placed(groups.size(), false);
    for (std::size_t i = 0; i < plan.size(); ++i) {
      if (group_of[i] < 0) {
        jobs.push_back({i});
      } else if (!placed[static_cast<std::size_t>(group_of[i])]) {
        placed[static_cast<std::size_t>(group_of[i])] = true;
        std::vector<std::size_t> job;
        for (std::size_t k : groups[static_cast<std::size_t>(group_of[i])]) {
          job.push_back(sweeps[k]);
        }
        jobs.push_back(std::move(job));
      }
    }
  }

  // Everything is written into a temporary sibling, moved into place at the
  // end; a failed or interrupted run leaves DIR as it was.
  OutputFolder dir(options.out, "--out");
  ReproduceResult result;
  const int threads = options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  std::mutex progress_mutex;  // concurrent experiments report one at a time
  std::vector<std::exception_ptr> errors;
  for_each_task(jobs.size(), threads, errors, [&](std::size_t j) {
    MonteCarloOptions mc;
    mc.threads = options.threads;
    mc.cancel = options.cancel;
    if (options.progress) {
      // A joint group reports under the name of its first experiment.
      const std::string& label = plan[jobs[j].front()].name;
      mc.progress = [&, label](std::size_t d, std::size_t t) {
        std::lock_guard lock(progress_mutex);
        options.progress(label, d, t);
      };
    }
    run_job(plan, jobs[j], dir, mc);
  });
  rethrow_first(errors);
  const bool cancelled = std::any_of(plan.begin(), plan.end(), [](const Item& i) {
    return i.cancelled || std::holds_alternative<std::monostate>(i.result);
  });
  if (cancelled || (options.cancel != nullptr && options.cancel->load())) {
    result.outcome = RunOutcome::cancelled;
    result.total_seconds = seconds_since(t0);
    return result;
  }
  // Only a base experiment is plotted; alternative readings are data only.
  const auto p0 = std::chrono::steady_clock::now();
  std::vector<std::size_t> plotted;
  for (std::size_t i = 0; i < plan.size(); ++i) {
    if (plan[i].plotted()) plotted.push_back(i);
  }
  for_each_task(plotted.size(), threads, errors, [&](std::size_t k) {
    Item& item = plan[plotted[k]];
    const auto q0 = std::chrono::steady_clock::now();
    PlotOptions plot_options;
    plot_options.render = options.render;
    const PlotOutcome outcome = write_figure(dir.path(), item.name, item.script, plot_options);
    item.warning = outcome.warning;
    item.timing.plot_seconds = seconds_since(q0);
  });
  rethrow_first(errors);
  result.plot_seconds = seconds_since(p0);

  ComputedRun computed;
  for (Item& item : plan) {
    if (!item.base.empty()) {
      computed.base_of[item.name] = item.base;
      computed.descriptions[item.name] = item.description;
    }
    computed.configs[item.name] = item.config;
    computed.order.push_back(item.name);
    std::visit(
        [&](auto& r) {
          using R = std::decay_t<decltype(r)>;
          if constexpr (std::is_same_v<R, AttractorResult>) {
            computed.attractors[item.name] = std::move(r);
          } else if constexpr (std::is_same_v<R, PredictionSweepResult>) {
            computed.predictions[item.name] = std::move(r);
          } else if constexpr (std::is_same_v<R, ControlTaskResult>) {
            computed.tasks[item.name] = std::move(r);
          } else if constexpr (std::is_same_v<R, ForecastExperimentResult>) {
            computed.forecasts[item.name] = std::move(r);
          } else if constexpr (std::is_same_v<R, NoiseSweepResult>) {
            computed.sweeps[item.name] = std::move(r);
          }
        },
        item.result);
    if (!item.warning.empty()) result.warnings.push_back(item.name + ": " + item.warning);
    result.timings.push_back(item.timing);
  }
  result.claims = make_claims(computed);
  write_file_atomically(dir.file("report.json"), [&](std::ostream& os) {
    os << claims_json(result.claims).dump(2) << '\n';
  });
  const std::string md = report_markdown(computed, result.claims, options);
  write_file_atomically(dir.file("report.md"), [&](std::ostream& os) { os << md; });
  result.total_seconds = seconds_since(t0);
  // Wall time: the experiments run concurrently when threads > 1.
  result.compute_seconds = result.total_seconds - result.plot_seconds;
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
