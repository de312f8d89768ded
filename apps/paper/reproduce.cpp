#include "paper/reproduce.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/info.h>
#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include "ngrc/core/error.hpp"
#include "ngrc/experiments/experiment_config.hpp"
#include "ngrc/core/io.hpp"
#include "paper/plot.hpp"
#include "ngrc/core/random.hpp"

namespace ngrc {
namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const std::vector<double> kPaperSigmas{1e-5, 1e-4, 1e-3, 1e-2, 1e-1};

// Paper values, Sec. VI and the captions of Figs. 3, 7, 8.
const std::map<std::string, double, std::less<>>& paper_table() {
  static const std::map<std::string, double, std::less<>> table = [] {
    std::map<std::string, double, std::less<>> t;
    const double rmse3[] = {1.09e-5, 1.05e-4, 1.04e-3, 1.02e-2, 0.98e-1};
    const double alpha3[] = {9.93e-8, 8.11e-7, 6.89e-6, 1.62e-4, 1.62e-2};
    const double rmse7[] = {0.99e-5, 1.00e-4, 1.00e-3, 0.99e-2, 0.99e-1};
    const double rmse8[] = {1.64e-5, 1.51e-4, 1.56e-3, 1.64e-2, 2.08e-1};
    const double fail8[] = {0.0, 0.0, 0.0, 0.0016, 0.111};
    for (std::size_t s = 0; s < kPaperSigmas.size(); ++s) {
      const std::string l = sigma_label(kPaperSigmas[s]);
      t["fig3.rmse." + l] = rmse3[s];
      t["fig3.alpha." + l] = alpha3[s];
      t["fig7.min_rmse." + l] = rmse7[s];
      t["fig7.failure_rate." + l] = 0.0;
      t["fig8.min_rmse." + l] = rmse8[s];
      t["fig8.failure_rate." + l] = fail8[s];
    }
    t["fig4.k0.relerr1"] = 4.5e-15;
    t["fig4.k0.9.first_below_1pct"] = 48;
    t["fig5.k0.relerr1"] = 1.8e-12;
    t["fig5.k0.9.first_below_1pct"] = 50;
    t["fig6.k0.relerr1"] = 2.88e-5;
    t["fig6.k0.9.first_below_1pct"] = 44;
    return t;
  }();
  return table;
}

std::string cell(double v) {
  return std::isfinite(v) ? format_double(v) : std::string();
}

std::string sci(double v, int digits = 3) {
  if (std::isnan(v)) return "—";
  return fmt::format("{:.{}g}", v, digits);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string random_suffix() {
  Rng rng(static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
          (static_cast<std::uint64_t>(getpid()) << 32U));
  return fmt::format("{:012x}", rng.next() & 0xffffffffffffULL);
}

// ----------------------------------------------------------------- CSVs --

void write_fig2(const fs::path& path, const Fig2Result& r) {
  write_file_atomically(path, [&](std::ostream& os) {
    os << "set,index,x,y\n";
    for (Eigen::Index i = 0; i < r.attractor.rows(); ++i) {
      os << "attractor," << i << ',' << cell(r.attractor(i, 0)) << ',' << cell(r.attractor(i, 1))
         << '\n';
    }
    for (std::size_t k = 0; k < r.fixed_points.size(); ++k) {
      const auto& p = r.fixed_points[k].points;
      os << "fixed_point," << k + 1 << ',' << cell(p(0, 0)) << ',' << cell(p(0, 1)) << '\n';
    }
    if (!r.period_orbits.empty()) {
      const auto& p = r.period_orbits.front().points;
      for (Eigen::Index k = 0; k < p.rows(); ++k) {
        os << "period4," << k + 1 << ',' << cell(p(k, 0)) << ',' << cell(p(k, 1)) << '\n';
      }
    }
    for (std::size_t k = 0; k <= r.region.size() && !r.region.empty(); ++k) {
      const auto& v = r.region[k % r.region.size()];
      os << "trapping_region," << k << ',' << cell(v.x) << ',' << cell(v.y) << '\n';
    }
  });
}

void write_fig3(const fs::path& path, const Fig3Result& r) {
  write_file_atomically(path, [&](std::ostream& os) {
    os << "sigma_d,m_train,trials,rmse_mean,rmse_se,alpha_mean,alpha_se\n";
    for (const auto& p : r.points) {
      os << cell(p.sigma) << ',' << p.m_train << ',' << p.rmse.trials << ',' << cell(p.rmse.mean)
         << ',' << cell(p.rmse.std_error) << ',' << cell(p.alpha.mean) << ','
         << cell(p.alpha.std_error) << '\n';
    }
  });
}

void write_task(const fs::path& path, const ControlTaskResult& r) {
  write_file_atomically(path, [&](std::ostream& os) {
    os << "gain,iteration,x,y,u,x_des,relative_error\n";
    for (std::size_t j = 0; j < r.runs.size(); ++j) {
      const auto& run = r.runs[j];
      for (Eigen::Index i = 0; i < run.states.rows(); ++i) {
        os << cell(r.gains[j]) << ',' << i << ',' << cell(run.states(i, 0)) << ','
           << cell(run.states.cols() > 1 ? run.states(i, 1) : kNaN) << ','
           << (i < run.controls.rows() ? cell(run.controls(i, 0)) : std::string()) << ','
           << cell(run.desired(i, 0)) << ','
           << cell(run.relative_error[static_cast<std::size_t>(i)]) << '\n';
      }
    }
  });
}

void write_sweep(const fs::path& path, const NoiseSweepResult& r) {
  write_file_atomically(path, [&](std::ostream& os) {
    os << "sigma_d,gain,trials,failures,rmse_mean,rmse_se\n";
    for (const auto& level : r.levels) {
      for (std::size_t j = 0; j < r.gains.size(); ++j) {
        const Summary& s = level.rmse[j];
        os << cell(level.sigma) << ',' << cell(r.gains[j]) << ',' << s.trials << ',' << s.failures
           << ',' << cell(s.mean) << ',' << cell(s.std_error) << '\n';
      }
    }
  });
}

// ---------------------------------------------------------- the run --

struct Alternative {
  std::string reading;      // file suffix, e.g. "clean_test"
  std::string description;  // for the report
  ExperimentConfig config;
};

std::vector<Alternative> alternatives_for(const ExperimentConfig& base) {
  std::vector<Alternative> out;
  if (const auto* c = std::get_if<Fig3Config>(&base)) {
    Fig3Config a = *c;
    a.noise = NoiseReading::process_clean_test;
    out.push_back(
        {"clean_test", "process noise in the map, test targets noise-free F(X_i, u_i)", a});
    a = *c;
    a.noise = NoiseReading::measurement;
    out.push_back({"measurement", "measurement noise on x and y (clean map)", a});
    a = *c;
    a.escape = EscapeTest::region;
    a.max_restarts = 1000;
    a.m_train_min = a.m_train_max = a.report_m_train;  // restarts make it costly
    out.push_back({"region_restart",
                   "discard the dataset whenever it leaves the trapping region (at most 1000 "
                   "restarts; M_train = 10 only)",
                   a});
    a = *c;
    a.alpha_search.points_per_decade = 1;
    a.alpha_search.refine_iterations = 0;
    out.push_back({"coarse_alpha", "alpha on {0, 1e-16, 1e-15, ..., 1}, no refinement", a});
  } else if (const auto* s = std::get_if<NoiseSweepConfig>(&base)) {
    NoiseSweepConfig a = *s;
    a.k_step = 0.05;
    out.push_back({"k_step_0.05", "K grid step 0.05 (41 gains)", a});
    if (s->model_error > 0.0) {
      a = *s;
      a.perturb_control_weights = false;
      out.push_back({"fixed_wu", "dW perturbs W_X only; W_u as learned", a});
    }
  }
  return out;
}

struct Computed {
  std::map<std::string, Fig2Result> fig2;
  std::map<std::string, Fig3Result> fig3;  // key: "fig3" or "fig3_<reading>"
  std::map<std::string, ControlTaskResult> tasks;
  std::map<std::string, NoiseSweepResult> sweeps;
  std::map<std::string, ExperimentConfig> configs;
  std::map<std::string, std::string> descriptions;
};

void apply_overrides(ExperimentConfig& config, const ReproduceOptions& options) {
  std::visit(
      [&](auto& c) {
        if (options.seed) c.seed = *options.seed;
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, Fig3Config> || std::is_same_v<C, NoiseSweepConfig>) {
          if (options.trials) c.trials = *options.trials;
        }
      },
      config);
}

// Runs one config; returns false if cancelled.
bool run_one(const std::string& key, const ExperimentConfig& config, const fs::path& dir,
             const ReproduceOptions& options, Computed& computed, ReproduceResult& result) {
  MonteCarloOptions mc;
  mc.threads = options.threads;
  mc.cancel = options.cancel;
  if (options.progress) {
    mc.progress = [&](std::size_t d, std::size_t t) { options.progress(key, d, t); };
  }
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path csv = dir / (key + ".csv");
  bool cancelled = false;
  std::visit(
      [&](const auto& c) {
        using C = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<C, Fig2Config>) {
          auto r = run_fig2(c);
          write_fig2(csv, r);
          computed.fig2[key] = std::move(r);
        } else if constexpr (std::is_same_v<C, Fig3Config>) {
          auto r = run_fig3(c, mc);
          cancelled = r.outcome == RunOutcome::cancelled;
          if (!cancelled) write_fig3(csv, r);
          computed.fig3[key] = std::move(r);
        } else if constexpr (std::is_same_v<C, ControlTaskConfig>) {
          auto r = run_control_task(c);
          write_task(csv, r);
          computed.tasks[key] = std::move(r);
        } else {
          auto r = run_noise_sweep(c, mc);
          cancelled = r.outcome == RunOutcome::cancelled;
          if (!cancelled) write_sweep(csv, r);
          computed.sweeps[key] = std::move(r);
        }
      },
      config);
  if (options.cancel != nullptr && options.cancel->load()) cancelled = true;
  if (cancelled) return false;
  computed.configs[key] = config;
  ExperimentTiming timing;
  timing.name = key;
  timing.compute_seconds = seconds_since(t0);
  // Only the figure itself is plotted; alternative readings are data only.
  if (key == figure_of(config)) {
    const auto p0 = std::chrono::steady_clock::now();
    PlotOptions plot;
    plot.render = options.render;
    try {
      const PlotOutcome outcome = write_figure(dir, key, plot);
      if (!outcome.warning.empty()) result.warnings.push_back(key + ": " + outcome.warning);
    } catch (const InputError& e) {
      result.warnings.push_back(key + ": plot not written: " + e.what());
    }
    timing.plot_seconds = seconds_since(p0);
  }
  result.timings.push_back(timing);
  return true;
}

// -------------------------------------------------------------- claims --

void add_claim(std::vector<Claim>& claims, std::string id, double measured,
               std::optional<double> se) {
  Claim c;
  c.paper = paper_value(id);
  c.id = std::move(id);
  c.measured = measured;
  c.std_error = se;
  claims.push_back(std::move(c));
}

std::optional<double> finite_or_null(double v) {
  return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
}

double binomial_se(int failures, int runs) {
  if (runs <= 0) return kNaN;
  const double p = static_cast<double>(failures) / runs;
  return std::sqrt(p * (1.0 - p) / runs);
}

std::vector<Claim> make_claims(const Computed& c) {
  std::vector<Claim> claims;
  if (auto it = c.fig3.find("fig3"); it != c.fig3.end()) {
    const auto& cfg = std::get<Fig3Config>(c.configs.at("fig3"));
    for (double s : cfg.sigmas) {
      const Fig3Point* p = it->second.find(s, cfg.report_m_train);
      if (p == nullptr) continue;
      add_claim(claims, "fig3.rmse." + sigma_label(s), p->rmse.mean,
                finite_or_null(p->rmse.std_error));
      add_claim(claims, "fig3.alpha." + sigma_label(s), p->alpha.mean,
                finite_or_null(p->alpha.std_error));
    }
  }
  for (const char* fig : {"fig4", "fig5", "fig6"}) {
    auto it = c.tasks.find(fig);
    if (it == c.tasks.end()) continue;
    const ClosedLoopResult* k0 = it->second.at_gain(0.0);
    const ClosedLoopResult* k9 = it->second.at_gain(0.9);
    const auto& cfg = std::get<ControlTaskConfig>(c.configs.at(fig));
    if (k0 != nullptr && k0->relative_error.size() > 1) {
      add_claim(claims, std::string(fig) + ".k0.relerr1", k0->relative_error[1], std::nullopt);
    }
    if (k9 != nullptr) {
      const auto first = k9->first_below(cfg.threshold);
      add_claim(claims, std::string(fig) + ".k0.9.first_below_1pct",
                first ? static_cast<double>(*first) : kNaN, std::nullopt);
    }
  }
  for (const char* fig : {"fig7", "fig8"}) {
    auto it = c.sweeps.find(fig);
    if (it == c.sweeps.end()) continue;
    for (const auto& level : it->second.levels) {
      const std::string l = sigma_label(level.sigma);
      const Summary* best =
          level.best_gain >= 0 ? &level.rmse[static_cast<std::size_t>(level.best_gain)] : nullptr;
      add_claim(claims, std::string(fig) + ".min_rmse." + l, best ? best->mean : kNaN,
                best ? finite_or_null(best->std_error) : std::nullopt);
      add_claim(claims, std::string(fig) + ".failure_rate." + l, level.failure_rate(),
                finite_or_null(binomial_se(level.failures_in_band, level.runs_in_band)));
    }
  }
  return claims;
}

nlohmann::json claims_json(const std::vector<Claim>& claims) {
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& c : claims) {
    nlohmann::json j;
    j["id"] = c.id;
    j["paper"] = std::isfinite(c.paper) ? nlohmann::json(c.paper) : nlohmann::json(nullptr);
    j["measured"] =
        std::isfinite(c.measured) ? nlohmann::json(c.measured) : nlohmann::json(nullptr);
    j["stderr"] = c.std_error ? nlohmann::json(*c.std_error) : nlohmann::json(nullptr);
    arr.push_back(std::move(j));
  }
  return nlohmann::json{{"claims", arr}};
}

// -------------------------------------------------------------- report --

// The iteration count that e_{i+1} = K e_i predicts for a run: the first
// i >= 1 with |K^i e_0| / |Y_des,i| < threshold.
std::optional<int> analytic_first_below(const ClosedLoopResult& run, double k, double threshold) {
  if (run.outputs.rows() == 0) return std::nullopt;
  const double e0 = run.outputs(0, 0) - run.desired(0, 0);
  const long period = run.desired.rows();
  for (long i = 1; i < period; ++i) {
    const double des = std::abs(run.desired(i, 0));
    const double e = std::abs(std::pow(k, static_cast<double>(i)) * e0);
    if ((des > 0.0 ? e / des : e) < threshold) return static_cast<int>(i);
  }
  return std::nullopt;
}

std::string report_markdown(const Computed& c, const std::vector<Claim>& claims,
                            const ReproduceOptions& options) {
  std::ostringstream md;
  md << "# ngrc reproduce: Kent, Barbosa & Gauthier, *Controlling chaotic maps using "
        "next-generation reservoir computing*\n\n";
  md << fmt::format("ngrc {} ({}).", version(), git_hash());
  if (options.seed) md << fmt::format(" Seed {}.", *options.seed);
  if (options.trials) md << fmt::format(" Trials overridden to {}.", *options.trials);
  md << " Settings of every experiment: `run.json`.\n\n";
  md << "## Claims\n\n| claim | paper | measured ± s.e. | ratio |\n|---|---|---|---|\n";
  for (const auto& cl : claims) {
    const std::string measured =
        cl.std_error ? fmt::format("{} ± {}", sci(cl.measured), sci(*cl.std_error, 2))
                     : sci(cl.measured, 4);
    const double ratio =
        (std::isfinite(cl.paper) && cl.paper != 0.0) ? cl.measured / cl.paper : kNaN;
    md << fmt::format("| `{}` | {} | {} | {} |\n", cl.id, sci(cl.paper, 4), measured,
                      sci(ratio, 3));
  }
  md << "\nFailure-rate s.e. is the binomial sqrt(p(1-p)/n); other s.e. are the sample standard "
        "deviation (n-1) over sqrt(n), as in the paper.\n";

  md << "\n## Interpretations\n\n";
  md << "Each open point of the paper, the reading used by default, and how much the results "
        "move under the alternatives (same seeds: common random numbers).\n";

  // Fig. 3: noise placement and alpha search.
  if (auto it = c.fig3.find("fig3"); it != c.fig3.end()) {
    const auto& cfg = std::get<Fig3Config>(c.configs.at("fig3"));
    const int m = cfg.report_m_train;
    md << fmt::format(
        "\n### Fig. 3: which noise is in the training and test data\n\n"
        "Default (`noise = \"process\"`): the paper injects d_x, d_y into the map (Eq. 16-17) "
        "while generating one trajectory that is split into M_train training and M_test = {} "
        "test points, so both the inputs and the targets of both sets are noisy states. The "
        "test RMSE then cannot fall below sigma_d, which is what the caption's values "
        "(~1.0-1.1 sigma_d) show. Values at M_train = {}:\n\n",
        cfg.m_test, m);
    md << "| sigma_d | reading | RMSE ± s.e. | RMSE / sigma_d | mean alpha ± s.e. | fits |\n"
          "|---|---|---|---|---|---|\n";
    std::vector<std::string> keys{"fig3"};
    for (const auto& [k, v] : c.fig3) {
      if (k != "fig3") keys.push_back(k);
    }
    for (double s : cfg.sigmas) {
      for (const auto& key : keys) {
        const Fig3Point* p = c.fig3.at(key).find(s, m);
        if (p == nullptr) continue;
        const std::string reading =
            key == "fig3" ? "process (default)" : key.substr(5) + ": " + c.descriptions.at(key);
        md << fmt::format("| {} | {} | {} ± {} | {} | {} ± {} | {}/{} |\n", sigma_label(s), reading,
                          sci(p->rmse.mean), sci(p->rmse.std_error, 2), sci(p->rmse.mean / s, 3),
                          sci(p->alpha.mean), sci(p->alpha.std_error, 2), p->rmse.valid(),
                          p->rmse.trials);
      }
    }
    md << "\nReading the table: with M_train = 10 samples for 7 weights the least-squares "
          "estimate is noisy (for OLS the expected test MSE is sigma^2 (1 + p / (M - p - 1)) = "
          "4.5 sigma^2, RMSE ~2.1 sigma), so every reading gives ~1.5-2.5 sigma_d, not the "
          "caption's ~1.05 sigma_d; clean test targets remove only the irreducible sigma_d^2 "
          "part; measurement noise (errors in the inputs) is worse. No reading we can defend "
          "reaches the caption's values at M_train = 10; the caption's ratio would need about "
          "M_train ~ 45 under OLS. Means at sigma_d >= 1e-2 are inflated by a few trials whose "
          "test points lie far outside the training points (see the s.e.).\n";
    md << fmt::format(
        "\n### Fig. 3: how alpha is searched, and \"optimal alpha\" when the RMSE is flat\n\n"
        "Default: ngrc::select_alpha: alpha = 0 (when the design has full rank), a log grid "
        "10^{} ... {} with {} points per decade, then {} golden-section steps in log10(alpha) "
        "around the best grid point, all evaluated on the test RMSE through one SVD of the "
        "training design. Exact ties go to the smaller alpha, so a flat RMSE gives the least "
        "regularised model. Where the test RMSE is flat in alpha the mean alpha is set by the "
        "search rule more than by the data: the `coarse_alpha` rows show how much it moves "
        "when only decades are tried.\n",
        format_double(cfg.alpha_search.log10_alpha_min), format_double(cfg.alpha_search.alpha_max),
        cfg.alpha_search.points_per_decade, cfg.alpha_search.refine_iterations);
    md << "\n### Fig. 3: \"exits the trapping region -> restart\"\n\n"
          "Default: a dataset whose trajectory leaves Henon's trapping quadrilateral (or becomes "
          "non-finite) is discarded whole and a new initial condition is drawn (the paper: \"a "
          "new initial condition is chosen and the current dataset is discarded\"). This "
          "conditions the data on staying inside the region. How often it happens (M_train = "
       << m << ", M_test = " << cfg.m_test
       << "):\n\n| sigma_d | mean restarts per dataset | datasets restarted |\n|---|---|---|\n";
    for (double s : cfg.sigmas) {
      const Fig3Point* p = it->second.find(s, m);
      if (p == nullptr) continue;
      md << fmt::format("| {} | {} | {:.1f} % |\n", sigma_label(s), sci(p->restarts),
                        100.0 * p->restarted);
    }
    md << "\nIn control (Figs. 7, 8) the rule does not apply: P_U2 lies outside the trapping "
          "region, so a controlled run is only stopped when |x| or |y| exceeds the divergence "
          "bound (1e3), which is the paper's failure criterion (RMSE > 1e3).\n";
  }

  // Figs. 4-6: the counts and Eq. 10.
  if (!c.tasks.empty()) {
    md << "\n### Figs. 4-6: iteration counts and one-step errors\n\n"
          "Model: M_train = 10, no noise, alpha = 0, one model per figure shared by all K. The "
          "Henon map is exactly representable by the features, so the error obeys e_{i+1} = K "
          "e_i (Eq. 10) to rounding; the table compares the measured first iteration with "
          "relative error < 1 % against that prediction.\n\n"
          "| figure | K = 0 one-step relative error | K = 0.9 first < 1 %: measured | Eq. 10 |\n"
          "|---|---|---|---|\n";
    for (const auto& [fig, r] : c.tasks) {
      const ClosedLoopResult* k0 = r.at_gain(0.0);
      const ClosedLoopResult* k9 = r.at_gain(0.9);
      const auto first = k9 ? k9->first_below(0.01) : std::nullopt;
      const auto analytic = k9 ? analytic_first_below(*k9, 0.9, 0.01) : std::nullopt;
      md << fmt::format("| {} | {} | {} | {} |\n", fig,
                        k0 && k0->relative_error.size() > 1 ? sci(k0->relative_error[1]) : "—",
                        first ? std::to_string(*first) : "—",
                        analytic ? std::to_string(*analytic) : "—");
    }
    md << "\nFig. 6, K = 0: the paper reports 2.88e-5 after one iteration. With an exactly "
          "learned model the one-step error is the rounding of u = W_u^-1 (x_des - F_hat), at "
          "the 1e-16 level, which is what we measure; we find no defensible reading of the "
          "noise-free task that gives 2.88e-5 (it would need a model error of ~4e-5 in F_hat at "
          "(0, 0), e.g. from alpha > 0 or single-precision arithmetic). Figs. 4 and 5 agree "
          "with the paper's rounding-level values up to the solver's rounding.\n";
  }

  // Figs. 7, 8.
  for (const char* fig : {"fig7", "fig8"}) {
    auto it = c.sweeps.find(fig);
    if (it == c.sweeps.end()) continue;
    const auto& cfg = std::get<NoiseSweepConfig>(c.configs.at(fig));
    md << fmt::format(
        "\n### {}: minimum RMSE and failure rate — over what\n\n"
        "Default: the K grid {} ... {} in steps of {} ({} gains), {} trials per (sigma_d, K), "
        "each with its own model (M_train = 10, no noise, alpha = 0){}. The minimum RMSE is the "
        "minimum over K of the mean over trials (non-failed) of the RMSE of x - x_des over "
        "iterations {}..{}; its s.e. is that of the minimising point. The failure rate is "
        "failed runs / all runs with |K| <= {}. Alternatives: the value at K = 0, the failure "
        "rate over the whole grid (|K| = 1 included), and the other readings below.\n\n",
        fig, format_double(cfg.k_min), format_double(cfg.k_max), format_double(cfg.k_step),
        it->second.gains.size(), cfg.trials,
        cfg.model_error > 0.0
            ? fmt::format(", then W -> W + dW with dW ~ N(0, ({} sigma_d)^2) drawn once per "
                          "trial, W_u {}",
                          format_double(cfg.model_error),
                          cfg.perturb_control_weights ? "included" : "excluded")
            : "",
        cfg.rmse_begin, cfg.rmse_end, format_double(cfg.failure_k_max));
    md << "| sigma_d | reading | min RMSE ± s.e. | at K | min / sigma_d | RMSE at K = 0 | "
          "failures, abs(K) <= 0.9 | failures, all K |\n|---|---|---|---|---|---|---|---|\n";
    std::vector<std::string> keys{fig};
    for (const auto& [k, v] : c.sweeps) {
      if (k != fig && k.rfind(std::string(fig) + "_", 0) == 0) keys.push_back(k);
    }
    for (std::size_t s = 0; s < it->second.levels.size(); ++s) {
      for (const auto& key : keys) {
        const NoiseSweepResult& r = c.sweeps.at(key);
        if (s >= r.levels.size()) continue;
        const SweepLevel& level = r.levels[s];
        const Summary* best =
            level.best_gain >= 0 ? &level.rmse[static_cast<std::size_t>(level.best_gain)] : nullptr;
        double at0 = kNaN;
        for (std::size_t j = 0; j < r.gains.size(); ++j) {
          if (std::abs(r.gains[j]) < 1e-12) at0 = level.rmse[j].mean;
        }
        const int all_runs =
            static_cast<int>(r.gains.size()) * (level.rmse.empty() ? 0 : level.rmse[0].trials);
        const std::string reading =
            key == fig ? "default" : key.substr(5) + ": " + c.descriptions.at(key);
        md << fmt::format(
            "| {} | {} | {} ± {} | {} | {} | {} | {}/{} ({:.2f} %) | {}/{} ({:.2f} %) |\n",
            sigma_label(level.sigma), reading, best ? sci(best->mean) : "—",
            best ? sci(best->std_error, 2) : "—",
            best ? format_double(r.gains[static_cast<std::size_t>(level.best_gain)]) : "—",
            best ? sci(best->mean / level.sigma, 3) : "—", sci(at0), level.failures_in_band,
            level.runs_in_band, 100.0 * level.failure_rate(), level.failures_total, all_runs,
            all_runs > 0 ? 100.0 * level.failures_total / all_runs : 0.0);
      }
    }
    if (std::string(fig) == "fig7") {
      md << "\nWith an exactly learned model the closed loop is e_{i+1} = K e_i + d_x,i, so "
            "for K = 0 the RMSE is sigma_d (up to the sampling error of 101 x trials "
            "squares) and for |K| < 1 the stationary RMSE is sigma_d / sqrt(1 - K^2); the "
            "minimum over K is therefore at K = 0 and equals sigma_d, as the paper reports. "
            "No run can fail for |K| <= 0.9 because the error dynamics are linear and stable.\n";
    } else {
      md << "\nWith dW the loop no longer cancels F exactly: e_{i+1} ~ (W_u / W_u_hat) K e_i + "
            "(F - F_hat W_u / W_u_hat) + d. The fixed part dW_X O_X at P_U2 biases the error "
            "by about sigma_dW |O_X(P_U2)| ~ 2 sigma_d per trial, and the factor 1 / (1 + dW_u) "
            "together with the perturbed x-derivative of F_hat (dW_x + 2 x dW_x2 ...) moves the "
            "closed-loop multiplier, which is what makes runs near |K| = 0.9 fail at large "
            "sigma_d. The failure rate therefore depends on how many grid points sit near "
            "|K| = 0.9 (the K-step rows) and on whether W_u is perturbed (the fixed_wu row).\n";
    }
  }
  return md.str();
}

nlohmann::json run_json(const Computed& c, const ReproduceResult& result,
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

void replace_directory(const fs::path& tmp, const fs::path& out) {
  std::error_code ec;
  if (fs::exists(out, ec)) {
    const fs::path old = out.parent_path() / (out.filename().string() + ".old-" + random_suffix());
    fs::rename(out, old, ec);
    if (ec) throw InputError(fmt::format("cannot replace '{}': {}", out.string(), ec.message()));
    fs::rename(tmp, out, ec);
    if (ec) {
      std::error_code ignore;
      fs::rename(old, out, ignore);
      throw InputError(
          fmt::format("cannot move results into '{}': {}", out.string(), ec.message()));
    }
    fs::remove_all(old, ec);
  } else {
    fs::rename(tmp, out, ec);
    if (ec)
      throw InputError(
          fmt::format("cannot move results into '{}': {}", out.string(), ec.message()));
  }
}

}  // namespace

std::string sigma_label(double sigma) {
  return fmt::format("{:.0e}", sigma);
}

double paper_value(std::string_view claim_id) {
  const auto& t = paper_table();
  const auto it = t.find(claim_id);
  return it == t.end() ? kNaN : it->second;
}

void ReproduceOptions::validate() const {
  for (const auto& name : only) (void)figure_number(name);
  if (trials && *trials < 1)
    throw InputError(fmt::format("--trials must be >= 1, got {}", *trials));
  if (threads < 0) throw InputError(fmt::format("--threads must be >= 0, got {}", threads));
  if (out.empty()) throw InputError("--out must not be empty");
}

ReproduceResult reproduce(const ReproduceOptions& options) {
  options.validate();
  const auto t0 = std::chrono::steady_clock::now();
  // The plan: (key, config, description) in order.
  struct Item {
    std::string key;
    ExperimentConfig config;
    std::string description;
  };
  std::vector<Item> plan;
  const bool defaults = options.experiments.empty();
  std::vector<ExperimentConfig> bases = options.experiments;
  if (defaults) {
    for (const auto& name : experiment_names()) {
      if (options.only.empty() ||
          std::find(options.only.begin(), options.only.end(), name) != options.only.end()) {
        bases.push_back(default_config(name));
      }
    }
  }
  for (auto& base : bases) {
    apply_overrides(base, options);
    validate_config(base, std::string(figure_of(base)));
    const std::string fig(figure_of(base));
    plan.push_back({fig, base, ""});
    if (defaults && options.alternatives) {
      for (auto& alt : alternatives_for(base)) {
        plan.push_back({fig + "_" + alt.reading, std::move(alt.config), alt.description});
      }
    }
  }

  // Output into a fresh temporary sibling, renamed into place at the end.
  fs::path out = options.out;
  if (out.filename().empty()) out = out.parent_path();
  std::error_code ec;
  if (fs::exists(out, ec)) {
    if (!fs::is_directory(out, ec)) {
      throw InputError(fmt::format("--out '{}' exists and is not a directory", out.string()));
    }
    if (!fs::is_empty(out, ec) && !fs::exists(out / "run.json", ec)) {
      throw InputError(fmt::format(
          "--out '{}' exists and is not an ngrc results folder (no run.json); refusing to "
          "replace it",
          out.string()));
    }
  }
  const fs::path parent = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  fs::create_directories(parent, ec);
  if (ec) throw InputError(fmt::format("cannot create '{}': {}", parent.string(), ec.message()));
  const fs::path tmp = parent / (out.filename().string() + ".tmp-" + random_suffix());
  fs::create_directory(tmp, ec);
  if (ec) throw InputError(fmt::format("cannot create '{}': {}", tmp.string(), ec.message()));

  ReproduceResult result;
  try {
    Computed computed;
    for (const auto& item : plan) {
      if (!item.description.empty()) computed.descriptions[item.key] = item.description;
      if (!run_one(item.key, item.config, tmp, options, computed, result)) {
        fs::remove_all(tmp, ec);
        result.outcome = RunOutcome::cancelled;
        result.total_seconds = seconds_since(t0);
        return result;
      }
    }
    result.claims = make_claims(computed);
    write_file_atomically(tmp / "report.json", [&](std::ostream& os) {
      os << claims_json(result.claims).dump(2) << '\n';
    });
    const std::string md = report_markdown(computed, result.claims, options);
    write_file_atomically(tmp / "report.md", [&](std::ostream& os) { os << md; });
    for (const auto& t : result.timings) {
      result.compute_seconds += t.compute_seconds;
      result.plot_seconds += t.plot_seconds;
    }
    result.total_seconds = seconds_since(t0);
    const nlohmann::json run = run_json(computed, result, options);
    write_file_atomically(tmp / "run.json", [&](std::ostream& os) { os << run.dump(2) << '\n'; });
    if (options.cancel != nullptr && options.cancel->load()) {
      fs::remove_all(tmp, ec);
      result.outcome = RunOutcome::cancelled;
      return result;
    }
    replace_directory(tmp, out);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  result.out = out;
  result.total_seconds = seconds_since(t0);
  return result;
}

}  // namespace ngrc
