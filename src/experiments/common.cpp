// Shared pieces of the experiments: plant and feature configs, the paper's
// defaults per figure, and figure names.
#include <fmt/format.h>
#include <algorithm>
#include <cmath>

#include "ngrc/core/error.hpp"
#include "ngrc/experiments/experiments.hpp"
#include "ngrc/core/train.hpp"

namespace ngrc {

std::unique_ptr<Plant> PlantConfig::make() const {
  try {
    return make_plant(name, parameters);
  } catch (const InputError& e) {
    throw InputError(fmt::format("plant: {}", e.what()));
  }
}

FeatureSpec FeatureConfig::resolve(const Plant& plant) const {
  FeatureSpec spec = default_feature_spec(plant);
  spec.observed = observed;
  spec.outputs = outputs;
  spec.taps = taps;
  spec.skip = skip;
  spec.orders = orders;
  spec.constant = constant;
  spec.constant_value = constant_value;
  try {
    spec.validate();
  } catch (const InputError& e) {
    throw InputError(fmt::format("features: {}", e.what()));
  }
  return spec;
}

AlphaSearchOptions AlphaSearchConfig::options() const {
  AlphaSearchOptions o;
  o.alpha_max = alpha_max;
  o.log10_alpha_min = log10_alpha_min;
  o.points_per_decade = points_per_decade;
  o.refine_iterations = refine_iterations;
  o.include_zero = include_zero;
  return o;
}

std::string_view to_string(NoiseReading reading) {
  switch (reading) {
    case NoiseReading::process: return "process";
    case NoiseReading::process_clean_test: return "process_clean_test";
    case NoiseReading::measurement: return "measurement";
  }
  return "unknown";
}

void parse_enum(std::string_view text, NoiseReading& out) {
  for (auto r :
       {NoiseReading::process, NoiseReading::process_clean_test, NoiseReading::measurement}) {
    if (to_string(r) == text) {
      out = r;
      return;
    }
  }
  throw InputError(fmt::format(
      "unknown noise reading '{}' (expected process, process_clean_test or measurement)", text));
}

std::string_view to_string(EscapeTest test) {
  return test == EscapeTest::diverge ? "diverge" : "region";
}

void parse_enum(std::string_view text, EscapeTest& out) {
  if (text == "diverge") {
    out = EscapeTest::diverge;
  } else if (text == "region") {
    out = EscapeTest::region;
  } else {
    throw InputError(fmt::format("unknown escape test '{}' (expected diverge or region)", text));
  }
}

void Fig3Config::validate() const {
  if (m_train_min > m_train_max) {
    throw InputError(
        fmt::format("m_train_min ({}) must be <= m_train_max ({})", m_train_min, m_train_max));
  }
  if (sigmas.empty()) throw InputError("sigmas must not be empty");
  alpha_search.options().validate();
}

void NoiseSweepConfig::validate() const {
  if (k_max < k_min) throw InputError(fmt::format("k_max ({}) < k_min ({})", k_max, k_min));
  if (gains().size() > 100000) throw InputError("the K grid has more than 100000 points");
  if (rmse_end < rmse_begin) {
    throw InputError(fmt::format("rmse_end ({}) < rmse_begin ({})", rmse_end, rmse_begin));
  }
  if (rmse_end > steps) {
    throw InputError(fmt::format("rmse_end ({}) > steps ({})", rmse_end, steps));
  }
  if (sigmas.empty()) throw InputError("sigmas must not be empty");
}

std::vector<double> NoiseSweepConfig::gains() const {
  std::vector<double> out;
  const auto n = static_cast<long>(std::floor((k_max - k_min) / k_step + 1e-9));
  for (long j = 0; j <= n && j <= 100000; ++j) {
    const double k = k_min + static_cast<double>(j) * k_step;
    out.push_back(std::round(k * 1e12) / 1e12);
  }
  return out;
}

ControlTaskConfig control_task_defaults(std::string_view figure) {
  ControlTaskConfig c;
  c.figure = std::string(figure);
  if (figure == "fig4") {
    c.target = "fixed:2";
    c.start = "fixed:1";
  } else if (figure == "fig5") {
    c.target = "orbit:4@1";
    c.start = "-1,0";
  } else if (figure == "fig6") {
    c.target = "seq:-1.5,1.5";
    c.start = "0,0";
  } else {
    throw InputError(fmt::format("'{}' is not a control task (fig4, fig5, fig6)", figure));
  }
  return c;
}

NoiseSweepConfig noise_sweep_defaults(std::string_view figure) {
  NoiseSweepConfig c;
  c.figure = std::string(figure);
  if (figure == "fig7") {
    c.model_error = 0.0;
  } else if (figure == "fig8") {
    c.model_error = 1.0;
  } else {
    throw InputError(fmt::format("'{}' is not a noise sweep (fig7, fig8)", figure));
  }
  return c;
}

const std::vector<std::string>& experiment_names() {
  static const std::vector<std::string> names{"fig2", "fig3", "fig4", "fig5",
                                              "fig6", "fig7", "fig8"};
  return names;
}

int figure_number(std::string_view figure) {
  const auto& names = experiment_names();
  const auto it = std::find(names.begin(), names.end(), figure);
  if (it == names.end()) {
    throw InputError(fmt::format("unknown figure '{}' (expected one of fig2 ... fig8)", figure));
  }
  return 2 + static_cast<int>(it - names.begin());
}

ExperimentConfig default_config(std::string_view figure) {
  switch (figure_number(figure)) {
    case 2: return Fig2Config{};
    case 3: return Fig3Config{};
    case 4:
    case 5:
    case 6: return control_task_defaults(figure);
    default: return noise_sweep_defaults(figure);
  }
}

std::string_view figure_of(const ExperimentConfig& config) {
  return std::visit([](const auto& c) -> std::string_view { return c.figure; }, config);
}

const Fig3Point* Fig3Result::find(double sigma, int m_train) const {
  for (const auto& p : points) {
    if (p.sigma == sigma && p.m_train == m_train) return &p;
  }
  return nullptr;
}

const ClosedLoopResult* ControlTaskResult::at_gain(double k) const {
  for (std::size_t j = 0; j < gains.size(); ++j) {
    if (std::abs(gains[j] - k) < 1e-12) return &runs[j];
  }
  return nullptr;
}

}  // namespace ngrc
