#include "ngrc/core/simulate.hpp"

#include <fmt/format.h>
#include <cmath>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"

namespace ngrc {

double lowpass_coefficient(double tau) {
  return std::exp(-1.0 / tau);
}

void SimulateOptions::validate(const Plant& plant) const {
  if (steps < 1 || steps > kMaxSimulateRows - 1) {
    throw InputError(
        fmt::format("simulate: steps must be in 1..{}, got {}", kMaxSimulateRows - 1, steps));
  }
  if (segments < 1 || segments > kMaxSimulateSegments) {
    throw InputError(
        fmt::format("simulate: segments must be in 1..{}, got {}", kMaxSimulateSegments, segments));
  }
  const long long rows = static_cast<long long>(segments) * (static_cast<long long>(steps) + 1);
  if (rows > kMaxSimulateRows) {
    throw InputError(fmt::format(
        "simulate: {} segments of {} steps are {} rows, more than the {} one recording may hold",
        segments, steps, rows, kMaxSimulateRows));
  }
  if (!std::isfinite(sigma_u) || sigma_u < 0.0) {
    throw InputError(fmt::format("simulate: sigma_u must be finite and >= 0, got {}", sigma_u));
  }
  if (!std::isfinite(tau) || !(tau > 0.0)) {
    throw InputError(fmt::format("simulate: tau must be finite and > 0, got {}", tau));
  }
  if (input == InputKind::file) {
    if (inputs.cols() != plant.control_dim()) {
      throw InputError(
          fmt::format("simulate: the input sequence has {} columns, plant '{}' has {} "
                      "control(s)",
                      inputs.cols(), plant.name(), plant.control_dim()));
    }
    if (inputs.rows() < rows) {
      throw InputError(fmt::format(
          "simulate: the input sequence has {} rows; {} segment(s) of {} steps need {} ({} rows "
          "each)",
          inputs.rows(), segments, steps, rows, static_cast<long long>(steps) + 1));
    }
    if (!inputs.allFinite()) throw InputError("simulate: the input sequence is not finite");
  }
  const auto ds = static_cast<std::size_t>(plant.state_dim());
  const std::string names = fmt::format("{}", fmt::join(plant.state_names(), ", "));
  const auto check_size = [&](const char* key, const std::vector<double>& v) {
    if (!v.empty() && v.size() != ds) {
      throw InputError(
          fmt::format("simulate: {} needs {} values (one per state component of '{}': {}), got {}",
                      key, ds, plant.name(), names, v.size()));
    }
  };
  check_size("noise", noise_sigma);
  for (double s : noise_sigma) {
    if (!std::isfinite(s) || s < 0.0) {
      throw InputError(fmt::format("simulate: noise sigma must be finite and >= 0, got {}", s));
    }
  }
  check_size("x0", x0);
  for (double v : x0) {
    if (!std::isfinite(v)) throw InputError(fmt::format("simulate: x0 must be finite, got {}", v));
  }
  if (box_lower.empty() != box_upper.empty()) {
    throw InputError(
        fmt::format("simulate: box_lower and box_upper go together, got {} and {} values",
                    box_lower.size(), box_upper.size()));
  }
  check_size("box_lower", box_lower);
  check_size("box_upper", box_upper);
  for (std::size_t k = 0; k < box_lower.size(); ++k) {
    if (!std::isfinite(box_lower[k]) || !std::isfinite(box_upper[k]) ||
        !(box_lower[k] < box_upper[k])) {
      throw InputError(fmt::format(
          "simulate: the box needs finite box_lower < box_upper in every component, got {} and {} "
          "for {}",
          box_lower[k], box_upper[k], plant.state_names()[k]));
    }
  }
  if (!(escape_bound > 0.0)) {
    throw InputError(fmt::format("simulate: escape_bound must be > 0, got {}", escape_bound));
  }
  if (max_restarts < 0) {
    throw InputError(fmt::format("simulate: max_restarts must be >= 0, got {}", max_restarts));
  }
}

SimulateResult simulate(const Plant& plant, const SimulateOptions& options) {
  options.validate(plant);
  const Region region = options.box_lower.empty()
                            ? plant.sampling_region()
                            : Region::box(options.box_lower, options.box_upper);
  const auto ds = static_cast<std::size_t>(plant.state_dim());
  const auto du = static_cast<std::size_t>(plant.control_dim());
  // AR(1): u_i = a u_{i-1} + sqrt(1 - a^2) sigma_u w_i; 1 - a^2 = -expm1(-2/tau)
  // keeps its digits for long time constants.
  const double a = lowpass_coefficient(options.tau);
  const double kick = std::sqrt(-std::expm1(-2.0 / options.tau)) * options.sigma_u;

  Rng rng(options.seed);
  SimulateResult result;
  Trajectory& t = result.trajectory;
  t.columns = plant.info().controls;
  for (const auto& name : plant.state_names()) t.columns.push_back(name);
  const std::size_t width = du + ds;
  std::vector<double> buffer;  // row-major: u, then X
  buffer.reserve(static_cast<std::size_t>(options.segments) *
                 (static_cast<std::size_t>(options.steps) + 1) * width);
  std::vector<double> x(ds);
  std::vector<double> next(ds);
  std::vector<double> u(du);
  Eigen::Index rows = 0;
  Eigen::Index used_inputs = 0;  // rows of options.inputs consumed
  // Draws u_i (row i of the current segment) and records the row (u_i, X_i).
  const auto record = [&](Eigen::Index i) {
    if (options.input == InputKind::file && du > 0) {
      if (used_inputs >= options.inputs.rows()) {
        throw InputError(fmt::format(
            "simulate: the input sequence has {} rows and ran out ({} segment(s) escaped and "
            "were restarted, each needing rows of its own)",
            options.inputs.rows(), result.escapes + result.restarts));
      }
      for (std::size_t k = 0; k < du; ++k)
        u[k] = options.inputs(used_inputs, static_cast<Eigen::Index>(k));
      ++used_inputs;
    }
    for (std::size_t k = 0; k < du; ++k) {
      switch (options.input) {
        case InputKind::normal: u[k] = rng.normal(options.sigma_u); break;
        case InputKind::lowpass:
          u[k] = i == 0 ? rng.normal(options.sigma_u) : a * u[k] + kick * rng.normal();
          break;
        case InputKind::file: break;
      }
    }
    buffer.insert(buffer.end(), u.begin(), u.end());
    buffer.insert(buffer.end(), x.begin(), x.end());
    ++rows;
  };
  long long label = 0;
  for (int s = 0; s < options.segments; ++s) {
    Eigen::Index missing = options.steps;  // steps the planned segment still lacks
    while (missing > 0) {
      if (options.x0.empty()) {
        region.sample(rng, x);
      } else {
        x = options.x0;
      }
      const Eigen::Index first = rows;
      record(0);
      Eigen::Index steps = 0;
      bool escaped = false;
      while (steps < missing) {
        advance(plant, x, u, options.noise_sigma, rng, next);
        for (double v : next) {
          if (!std::isfinite(v) || std::abs(v) > options.escape_bound) escaped = true;
        }
        if (options.escape == EscapeTest::region) escaped = escaped || !region.contains(next);
        if (escaped) break;
        x.swap(next);
        ++steps;
        record(steps);
      }
      if (steps == 0) {
        // Escaped in its first step: a single row holds no step.
        buffer.resize(buffer.size() - width);
        rows = first;
        if (++result.restarts > options.max_restarts) {
          throw InputError(fmt::format(
              "simulate: {} segments escaped in their first step ({}, or sigma_u too large for "
              "the region?)",
              result.restarts,
              options.x0.empty() ? "starts at the edge of the region" : "x0 outside the region"));
        }
        continue;
      }
      t.segment_starts.push_back(first);
      t.segment_labels.push_back(label++);
      if (escaped) ++result.escapes;
      missing -= steps;
    }
  }
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  t.values = Eigen::Map<const RowMajor>(buffer.data(), rows, static_cast<Eigen::Index>(width));
  return result;
}

}  // namespace ngrc
