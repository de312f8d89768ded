#include "paper/report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ngrc/core/io.hpp"
#include "paper/paper.hpp"

namespace ngrc {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string sci(double v, int digits = 3) {
  if (std::isnan(v)) return "—";
  return fmt::format("{:.{}g}", v, digits);
}

std::optional<double> finite_or_null(double v) {
  return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
}

double binomial_se(int failures, int runs) {
  if (runs <= 0) return kNaN;
  const double p = static_cast<double>(failures) / runs;
  return std::sqrt(p * (1.0 - p) / runs);
}

void add_claim(std::vector<Claim>& claims, std::string id, double measured,
               std::optional<double> se) {
  Claim c;
  c.paper = paper_value(id);
  c.id = std::move(id);
  c.measured = measured;
  c.std_error = se;
  claims.push_back(std::move(c));
}

// The runs of a control task with the smallest and the largest |K|.
struct GainExtremes {
  std::size_t fastest = 0;  // smallest |K|
  std::size_t slowest = 0;  // largest |K|
};
GainExtremes gain_extremes(const ControlTaskResult& r) {
  GainExtremes g;
  for (std::size_t j = 0; j < r.gains.size(); ++j) {
    if (std::abs(r.gains[j]) < std::abs(r.gains[g.fastest])) g.fastest = j;
    if (std::abs(r.gains[j]) > std::abs(r.gains[g.slowest])) g.slowest = j;
  }
  return g;
}

// "1pct" for 0.01.
std::string percent_label(double threshold) {
  return format_double(100.0 * threshold) + "pct";
}

// The names of the plant's state components that the features control.
std::string output_names(const PlantConfig& plant, const FeatureSpec& features) {
  const auto names = plant.make()->state_names();
  std::vector<std::string> out;
  for (int q : features.outputs) out.push_back(names[static_cast<std::size_t>(q)]);
  return fmt::format("{}", fmt::join(out, ", "));
}

std::string noise_text(const std::vector<double>& sigma) {
  if (sigma.empty() || std::all_of(sigma.begin(), sigma.end(), [](double s) { return s == 0.0; })) {
    return "no noise";
  }
  std::vector<std::string> parts;
  for (double s : sigma) parts.push_back(format_double(s));
  return fmt::format("noise sigma = [{}]", fmt::join(parts, ", "));
}

std::string training_text(const TrainingSettings& t) {
  return fmt::format("M_train = {}, sigma_u = {}, {}, alpha = {}", t.data.train_points,
                     format_double(t.data.sigma_u), noise_text(t.data.noise_sigma),
                     format_double(t.alpha));
}

std::string escape_text(const TrainingDataOptions& t) {
  const std::string bound = format_double(t.escape_bound);
  switch (t.escape) {
    case EscapeTest::region:
      return fmt::format(
          "`escape = \"region\"`: a dataset whose trajectory leaves the plant's sampling region "
          "(or exceeds |state| = {} or becomes non-finite) is discarded whole and a new initial "
          "condition is drawn, at most {} times",
          bound, t.max_restarts);
    case EscapeTest::diverge: break;
  }
  return fmt::format(
      "`escape = \"diverge\"`: a dataset whose trajectory exceeds |state| = {} in some "
      "component (or becomes non-finite) is discarded whole and a new initial condition is "
      "drawn, at most {} times",
      bound, t.max_restarts);
}

// "a=1.4, b=0.3".
std::string describe_parameters(const Plant& plant) {
  std::vector<std::string> items;
  for (const auto& p : plant.parameters()) {
    items.push_back(fmt::format("{}={}", p.name, format_double(p.value)));
  }
  return fmt::format("{}", fmt::join(items, ", "));
}

// ----------------------------------------------------------- sections --

void prediction_section(std::ostringstream& md, const ComputedRun& run, const std::string& name) {
  const auto& cfg = std::get<PredictionSweepConfig>(run.configs.at(name));
  const int m = cfg.report_m_train;
  const auto keys = run.with_readings(name);
  md << fmt::format(
      "\n### {}: one-step prediction RMSE (prediction_sweep)\n\n"
      "`noise = \"{}\"`, {} trials per (sigma_d, M_train), M_train = {} ... {}, M_test = {}; "
      "each dataset is one trajectory split into the training and the test points. Values at "
      "M_train = {} (`report_m_train`){}:\n\n",
      name, enum_name(cfg.noise), cfg.trials, cfg.m_train_min, cfg.m_train_max,
      cfg.training.test_points, m,
      keys.size() > 1 ? ", with the alternative readings (same seeds: common random numbers)" : "");
  md << "| sigma_d | reading | RMSE ± s.e. | RMSE / sigma_d | mean alpha ± s.e. | fits |\n"
        "|---|---|---|---|---|---|\n";
  int fits = 0, trials = 0;
  for (double s : cfg.sigmas) {
    for (const auto& key : keys) {
      const PredictionPoint* p = run.predictions.at(key).find(s, m);
      if (p == nullptr) continue;
      const std::string reading =
          key == name ? fmt::format("{} (default)", enum_name(cfg.noise))
                      : key.substr(name.size() + 1) + ": " + run.descriptions.at(key);
      md << fmt::format("| {} | {} | {} ± {} | {} | {} ± {} | {}/{} |\n", sigma_label(s), reading,
                        sci(p->rmse.mean), sci(p->rmse.std_error, 2), sci(p->rmse.mean / s, 3),
                        sci(p->alpha.mean), sci(p->alpha.std_error, 2), p->rmse.valid(),
                        p->rmse.trials);
      if (key == name) {
        fits += p->rmse.valid();
        trials += p->rmse.trials;
      }
    }
  }
  // The ratio RMSE / sigma_d of the default reading, as computed.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double s : cfg.sigmas) {
    const PredictionPoint* p = run.predictions.at(name).find(s, m);
    if (p == nullptr || !std::isfinite(p->rmse.mean) || s <= 0.0) continue;
    lo = std::min(lo, p->rmse.mean / s);
    hi = std::max(hi, p->rmse.mean / s);
  }
  md << fmt::format("\nDefault reading at M_train = {}: {} of {} fits gave an RMSE", m, fits,
                    trials);
  if (std::isfinite(lo)) {
    md << fmt::format("; RMSE / sigma_d ranges from {} to {} over the noise levels", sci(lo, 3),
                      sci(hi, 3));
  }
  md << ".\n";

  const auto& a = cfg.alpha_search;
  md << fmt::format(
      "\nalpha search (ngrc::select_alpha): {}a log grid 10^{} ... {} with {} points per decade, "
      "then {} golden-section steps in log10(alpha) around the best grid point, each evaluated "
      "on the test RMSE; exact ties go to the smaller alpha.",
      a.include_zero ? "alpha = 0 (when the design has full rank), " : "",
      format_double(a.log10_alpha_min), format_double(a.alpha_max), a.points_per_decade,
      a.refine_iterations);
  for (const auto& key : keys) {
    if (key == name) continue;
    const auto& alt = std::get<PredictionSweepConfig>(run.configs.at(key)).alpha_search;
    if (alt.points_per_decade != a.points_per_decade ||
        alt.refine_iterations != a.refine_iterations) {
      md << fmt::format(" The `{}` rows use another search.", key.substr(name.size() + 1));
    }
  }
  md << "\n";

  md << fmt::format(
      "\nDiscarded datasets: {}. How often it happened (M_train = {}, M_test = {}):\n\n"
      "| sigma_d | mean restarts per dataset | datasets restarted |\n|---|---|---|\n",
      escape_text(cfg.training), m, cfg.training.test_points);
  for (double s : cfg.sigmas) {
    const PredictionPoint* p = run.predictions.at(name).find(s, m);
    if (p == nullptr) continue;
    md << fmt::format("| {} | {} | {:.1f} % |\n", sigma_label(s), sci(p->restarts),
                      100.0 * p->restarted);
  }
}

void tasks_section(std::ostringstream& md, const ComputedRun& run) {
  std::vector<std::string> names;
  for (const auto& [name, r] : run.tasks) {
    if (run.is_base(name)) names.push_back(name);
  }
  if (names.empty()) return;
  md << fmt::format("\n### {}: iteration counts and one-step errors (control_task)\n\n",
                    fmt::join(names, ", "));
  for (const auto& name : names) {
    const auto& cfg = std::get<ControlTaskConfig>(run.configs.at(name));
    md << fmt::format(
        "- {}: from `{}` to `{}`, gains {}, {} steps; one model for all gains ({}).\n", name,
        cfg.start, cfg.target, fmt::join(cfg.gains, ", "), cfg.steps, training_text(cfg.training));
  }
  md << "\nThe first iteration whose relative error is below the settling threshold, measured "
        "and as predicted by e_{i+1} = K e_i (Eq. 10, perfect learning) from the measured "
        "initial error:\n\n"
        "| task | smallest abs(K): one-step relative error | largest abs(K): first below "
        "threshold, measured | Eq. 10 |\n|---|---|---|---|\n";
  int agree = 0, compared = 0;
  for (const auto& name : names) {
    const auto& r = run.tasks.at(name);
    const auto& cfg = std::get<ControlTaskConfig>(run.configs.at(name));
    const auto g = gain_extremes(r);
    const ClosedLoopResult& fast = r.runs[g.fastest];
    const ClosedLoopResult& slow = r.runs[g.slowest];
    const auto first = slow.settled_at(cfg.metrics);
    const auto predicted =
        predicted_settling(slow, r.gains[g.slowest], cfg.metrics.settle_threshold);
    md << fmt::format("| {} (K = {}; K = {}, threshold {}) | {} | {} | {} |\n", name,
                      format_double(r.gains[g.fastest]), format_double(r.gains[g.slowest]),
                      format_double(cfg.metrics.settle_threshold),
                      fast.relative_error.size() > 1 ? sci(fast.relative_error[1]) : "—",
                      first ? std::to_string(*first) : "—",
                      predicted ? std::to_string(*predicted) : "—");
    if (first || predicted) {
      ++compared;
      if (first == predicted) ++agree;
    }
  }
  md << fmt::format("\nThe measured count equals the Eq. 10 prediction for {} of {} tasks.\n",
                    agree, compared);
}

void sweep_section(std::ostringstream& md, const ComputedRun& run, const std::string& name) {
  const auto& cfg = std::get<NoiseSweepConfig>(run.configs.at(name));
  const NoiseSweepResult& base = run.sweeps.at(name);
  const std::string band = format_double(cfg.metrics.failure_band);
  const std::string out = output_names(cfg.plant, cfg.features);
  md << fmt::format(
      "\n### {}: minimum RMSE and failure rate (noise_sweep)\n\n"
      "From `{}` to `{}`: the K grid {} ... {} in steps of {} ({} gains), {} trials per "
      "(sigma_d, K), each with its own model ({}){}. A run ends when |state| exceeds {}; a run "
      "whose RMSE is above {} or non-finite is failed. The minimum RMSE is the minimum over K of "
      "the mean over the trials that did not fail of the RMSE of {} - {}_des over iterations "
      "{}..{}; its s.e. is that of the minimising point. The failure rate is failed runs / all "
      "runs with |K| <= {}.\n\n",
      name, cfg.start, cfg.target, format_double(cfg.k_min), format_double(cfg.k_max),
      format_double(cfg.k_step), base.gains.size(), cfg.trials, training_text(cfg.training),
      cfg.model_error > 0.0
          ? fmt::format(", then W -> W + dW with dW ~ N(0, ({} sigma_d)^2) drawn once per "
                        "trial, W_u {}",
                        format_double(cfg.model_error),
                        cfg.perturb_control_weights ? "included" : "excluded")
          : "",
      format_double(cfg.divergence_bound), format_double(cfg.metrics.failure_threshold), out, out,
      cfg.metrics.rmse_begin, cfg.metrics.rmse_end, band);
  md << fmt::format(
      "| sigma_d | reading | min RMSE ± s.e. | at K | min / sigma_d | RMSE at K = 0 | "
      "failures, abs(K) <= {} | failures, all K |\n|---|---|---|---|---|---|---|---|\n",
      band);
  const auto keys = run.with_readings(name);
  for (std::size_t s = 0; s < base.levels.size(); ++s) {
    for (const auto& key : keys) {
      const NoiseSweepResult& r = run.sweeps.at(key);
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
          key == name ? "default" : key.substr(name.size() + 1) + ": " + run.descriptions.at(key);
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
  // Totals of the default reading, as computed.
  long long failed = 0, runs = 0;
  std::vector<std::string> failing;
  for (const auto& level : base.levels) {
    failed += level.failures_in_band;
    runs += level.runs_in_band;
    if (level.failures_in_band > 0) failing.push_back(sigma_label(level.sigma));
  }
  md << fmt::format("\nDefault reading: {} of {} runs with |K| <= {} failed", failed, runs, band);
  if (failing.empty()) {
    md << ", at no noise level.\n";
  } else {
    md << fmt::format(", at sigma_d = {}.\n", fmt::join(failing, ", "));
  }
}

// "2.5e-06": an alpha as claim ids and tables write it.
std::string alpha_label(double alpha) {
  return format_double(alpha);
}

// "1.5e-03 ± 3e-04" or "—".
std::string published(const ForecastReference& ref) {
  if (!(ref.nrmse > 0.0)) return "—";
  return ref.std_error > 0.0 ? fmt::format("{} ± {}", sci(ref.nrmse), sci(ref.std_error, 2))
                             : sci(ref.nrmse);
}

// One row of the alpha table: diverged of trials, the mean ± s.e. of the
// trials that did not diverge, the published value and the ratio.
std::string forecast_row(std::string_view label, const Summary& nrmse, int diverged,
                         const ForecastReference& ref) {
  const double r = ref.nrmse;
  return fmt::format("| {} | {} of {} | {} | {} ± {} | {} | {} |\n", label, diverged, nrmse.trials,
                     nrmse.valid(), sci(nrmse.mean), sci(nrmse.std_error, 2), published(ref),
                     r > 0.0 ? sci(nrmse.mean / r, 3) : "—");
}

// "integrated by RK4 with 10 substeps per dt" for a sampled flow, else "".
std::string integrator_of(const Plant& plant) {
  if (!plant.info().continuous_time) return "";
  for (const auto& p : plant.parameters()) {
    if (p.name == "substeps") {
      return fmt::format(", integrated by RK4 with {} substeps per dt", format_double(p.value));
    }
  }
  return "";
}

void forecast_section(std::ostringstream& md, const ComputedRun& run, const std::string& name) {
  const auto& cfg = std::get<ForecastConfig>(run.configs.at(name));
  const ForecastExperimentResult& r = run.forecasts.at(name);
  const auto plant = cfg.plant.make();
  const auto names = plant->state_names();
  std::vector<std::string> outputs;
  for (int q : r.trials.front().outputs) outputs.push_back(names[static_cast<std::size_t>(q)]);
  const FeatureSpec& spec =
      r.trials.front().model ? r.trials.front().model->spec() : cfg.options(*plant, 0).features;
  std::vector<std::string> alphas;
  for (double a : cfg.training.alpha) alphas.push_back(alpha_label(a));
  md << fmt::format(
      "\n### {}: autonomous forecast (forecast)\n\n"
      "{} ({}{}), u = 0, from {}. Each trial: a warm-up of {} time units ({} steps of dt = {}{}), "
      "then M_train = {} training samples, then the model runs on its own predictions from the "
      "end of training. Features: k = {}, s = {}, {}{} linear, orders [{}]{} = {} features, "
      "predicting {} of ({}), alpha = {}{}.\n\n",
      name, plant->name(), describe_parameters(*plant), integrator_of(*plant),
      cfg.start.empty() ? "a random start in the sampling region per trial"
                        : "X_0 = (" + cfg.start + ")",
      format_double(cfg.warmup_time), r.warmup_steps.front(), format_double(r.dt),
      cfg.trial_spacing_time > 0.0 && cfg.trials > 1
          ? fmt::format("; trial t adds t x {} time units", format_double(cfg.trial_spacing_time))
          : "",
      cfg.training.points, spec.taps, spec.skip, spec.constant ? "constant + " : "",
      spec.linear_dim(), fmt::join(spec.orders, ", "),
      spec.terms.empty() ? "" : fmt::format(", terms {}", fmt::join(spec.terms, ", ")),
      spec.total_dim(), spec.increment ? "the increment dY = Y[i+1] - Y[i]" : "Y[i+1]",
      fmt::join(outputs, ", "), fmt::join(alphas, ", "),
      alphas.size() > 1 ? " (each trial forecast once per alpha, on the same trajectory)" : "");
  md << fmt::format(
      "NRMSE over the horizon of {} time units = {} points from the end of training (its start, "
      "the true state, included; the authors' convention): sqrt(mean over the points and the {} "
      "components of the squared error / var), var = the variance of all values of {} over the "
      "whole trajectory pooled (np.var of x, y, z together, ddof 0), as in the authors' "
      "scripts.\n\n",
      format_double(cfg.horizon_time), r.horizon_steps, outputs.size(), fmt::join(outputs, ", "));
  if (r.selection) {
    const ForecastSelection& sel = *r.selection;
    md << fmt::format(
        "Alpha chosen per trial on a held-out forecast: each alpha is trained on the first {} of "
        "the {} training samples and forecast autonomously over {} points ({} time units) that "
        "end 2 steps before the test forecast's start, inside the training window; the alpha of "
        "smallest validation NRMSE is chosen (if every one diverges, the one that diverged "
        "latest), and its test result is its forecast trained on all {} samples. No state after "
        "the test forecast's start is generated, scored or normalised by in the choice.\n\n",
        sel.fit_points, cfg.training.points, sel.validation_steps,
        format_double(cfg.training.validation_time), cfg.training.points);
  }
  md << "| alpha | diverged | not diverged | NRMSE mean ± s.e. | published ± s.e. | ratio |\n"
        "|---|---|---|---|---|---|\n";
  for (const auto& a : r.alphas)
    md << forecast_row(alpha_label(a.alpha), a.nrmse, a.diverged, cfg.reference);
  if (r.selection) {
    md << forecast_row("chosen on validation", r.selection->nrmse, r.selection->diverged,
                       cfg.reference);
  }
  md << fmt::format("\nPublished value: {}.\n",
                    cfg.reference.source.empty() ? "none given" : cfg.reference.source);
  // The plain statement: how the published alpha fares on these data.
  if (cfg.reference.alpha > 0.0) {
    const auto it = std::find_if(r.alphas.begin(), r.alphas.end(), [&](const ForecastAlphaRun& a) {
      return a.alpha == cfg.reference.alpha;
    });
    if (it != r.alphas.end()) {
      const std::string data = fmt::format("{}{}", plant->name(), integrator_of(*plant));
      if (it->diverged > 0) {
        md << fmt::format(
            "\nAt the published alpha = {}, the forecast diverges on these data ({}) in {} of {} "
            "trials.\n",
            alpha_label(it->alpha), data, it->diverged, it->nrmse.trials);
      } else {
        md << fmt::format(
            "\nAt the published alpha = {}, no forecast diverges on these data ({}) in {} "
            "trials: mean NRMSE {} against the published {}.\n",
            alpha_label(it->alpha), data, it->nrmse.trials, sci(it->nrmse.mean),
            published(cfg.reference));
      }
    }
  }
  md << "\nPer trial (warm-up steps; per alpha the horizon NRMSE or the step it diverged";
  if (r.selection) md << "; the chosen alpha and its validation NRMSE";
  md << "):\n\n| trial | warm-up |";
  for (const auto& a : alphas) md << fmt::format(" alpha {} |", a);
  if (r.selection) md << " chosen | validation NRMSE |";
  md << "\n|---|---|";
  for (std::size_t a = 0; a < alphas.size(); ++a) md << "---|";
  if (r.selection) md << "---|---|";
  md << "\n";
  for (std::size_t t = 0; t < r.trials.size(); ++t) {
    md << fmt::format("| {} | {} |", t, r.warmup_steps[t]);
    for (const auto& a : r.alphas) {
      const ForecastResult& f = a.trials[t];
      md << " "
         << (f.nrmse ? sci(*f.nrmse)
                     : fmt::format("diverged at step {}", f.diverged_at.value_or(0)))
         << " |";
    }
    if (r.selection) {
      const auto c = static_cast<std::size_t>(r.selection->chosen[t]);
      const auto& v = r.selection->validation_nrmse[t][c];
      md << fmt::format(" {} | {} |", alphas[c], v ? sci(*v) : "diverged");
    }
    md << "\n";
  }
  md << "\ns.e. is the sample standard deviation (n-1) over sqrt(n) of the trials that did not "
        "diverge (the authors' scripts divide np.std, n, by sqrt(n)).\n";
}

}  // namespace

std::vector<std::string> ComputedRun::with_readings(const std::string& base) const {
  std::vector<std::string> out{base};
  for (const auto& [reading, of] : base_of) {
    if (of == base) out.push_back(reading);
  }
  return out;
}

std::optional<int> predicted_settling(const ClosedLoopResult& run, double k, double threshold) {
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

std::vector<Claim> make_claims(const ComputedRun& run) {
  std::vector<Claim> claims;
  for (const auto& name : run.order) {
    if (!run.is_base(name)) continue;
    if (auto it = run.predictions.find(name); it != run.predictions.end()) {
      const auto& cfg = std::get<PredictionSweepConfig>(run.configs.at(name));
      for (double s : cfg.sigmas) {
        const PredictionPoint* p = it->second.find(s, cfg.report_m_train);
        if (p == nullptr) continue;
        add_claim(claims, name + ".rmse." + sigma_label(s), p->rmse.mean,
                  finite_or_null(p->rmse.std_error));
        add_claim(claims, name + ".alpha." + sigma_label(s), p->alpha.mean,
                  finite_or_null(p->alpha.std_error));
      }
    } else if (auto t = run.tasks.find(name); t != run.tasks.end()) {
      const auto& r = t->second;
      const auto& cfg = std::get<ControlTaskConfig>(run.configs.at(name));
      const auto g = gain_extremes(r);
      const ClosedLoopResult& fast = r.runs[g.fastest];
      if (fast.relative_error.size() > 1) {
        add_claim(claims, fmt::format("{}.k{}.relerr1", name, format_double(r.gains[g.fastest])),
                  fast.relative_error[1], std::nullopt);
      }
      const auto first = r.runs[g.slowest].settled_at(cfg.metrics);
      add_claim(claims,
                fmt::format("{}.k{}.first_below_{}", name, format_double(r.gains[g.slowest]),
                            percent_label(cfg.metrics.settle_threshold)),
                first ? static_cast<double>(*first) : kNaN, std::nullopt);
    } else if (auto f = run.forecasts.find(name); f != run.forecasts.end()) {
      // The published value is the experiment's own data (its [reference]):
      // <name>.nrmse and <name>.diverged for the headline (the chosen alphas,
      // else the first), and per alpha when there are several.
      const auto& cfg = std::get<ForecastConfig>(run.configs.at(name));
      const double paper = cfg.reference.nrmse > 0.0 ? cfg.reference.nrmse : kNaN;
      auto add = [&](const std::string& prefix, const Summary& nrmse, int diverged) {
        Claim c;
        c.id = prefix + ".nrmse";
        c.paper = paper;
        c.measured = nrmse.mean;
        c.std_error = finite_or_null(nrmse.std_error);
        claims.push_back(std::move(c));
        Claim d;
        d.id = prefix + ".diverged";
        d.paper = kNaN;
        d.measured = diverged;
        claims.push_back(std::move(d));
      };
      add(name, f->second.nrmse, f->second.diverged);
      if (f->second.alphas.size() > 1) {
        for (const auto& a : f->second.alphas) {
          add(fmt::format("{}.alpha_{}", name, alpha_label(a.alpha)), a.nrmse, a.diverged);
        }
      }
    } else if (auto w = run.sweeps.find(name); w != run.sweeps.end()) {
      for (const auto& level : w->second.levels) {
        const std::string l = sigma_label(level.sigma);
        const Summary* best =
            level.best_gain >= 0 ? &level.rmse[static_cast<std::size_t>(level.best_gain)] : nullptr;
        add_claim(claims, name + ".min_rmse." + l, best ? best->mean : kNaN,
                  best ? finite_or_null(best->std_error) : std::nullopt);
        add_claim(claims, name + ".failure_rate." + l, level.failure_rate(),
                  finite_or_null(binomial_se(level.failures_in_band, level.runs_in_band)));
      }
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

std::string report_markdown(const ComputedRun& run, const std::vector<Claim>& claims,
                            const ReproduceOptions& options) {
  std::ostringstream md;
  md << "# ngrc reproduce: Kent, Barbosa & Gauthier, *Controlling chaotic maps using "
        "next-generation reservoir computing*\n\n";
  md << fmt::format("ngrc {} ({}).", version(), git_hash());
  if (options.seed) md << fmt::format(" Seed {}.", *options.seed);
  if (options.trials) md << fmt::format(" Trials overridden to {}.", *options.trials);
  md << " Settings of every experiment: `run.json`.\n\n";
  md << "## Claims\n\n| claim | paper | measured ± s.e. | ratio |\n|---|---|---|---|\n";
  int with_paper = 0;
  for (const auto& cl : claims) {
    const std::string measured =
        cl.std_error ? fmt::format("{} ± {}", sci(cl.measured), sci(*cl.std_error, 2))
                     : sci(cl.measured, 4);
    const double ratio =
        (std::isfinite(cl.paper) && cl.paper != 0.0) ? cl.measured / cl.paper : kNaN;
    md << fmt::format("| `{}` | {} | {} | {} |\n", cl.id, sci(cl.paper, 4), measured,
                      sci(ratio, 3));
    if (std::isfinite(cl.paper)) ++with_paper;
  }
  md << fmt::format(
      "\n{} claims, {} with a value in the paper (apps/paper/paper_values.toml). Failure-rate "
      "s.e. is the binomial sqrt(p(1-p)/n); other s.e. are the sample standard deviation (n-1) "
      "over sqrt(n).\n",
      claims.size(), with_paper);

  md << "\n## Experiments\n";
  for (const auto& name : run.order) {
    if (!run.is_base(name)) continue;
    if (run.predictions.count(name) != 0) prediction_section(md, run, name);
  }
  tasks_section(md, run);
  for (const auto& name : run.order) {
    if (run.is_base(name) && run.sweeps.count(name) != 0) sweep_section(md, run, name);
  }
  for (const auto& name : run.order) {
    if (run.is_base(name) && run.forecasts.count(name) != 0) forecast_section(md, run, name);
  }
  return md.str();
}

}  // namespace ngrc
