#include "ngrc/experiments/target_syntax.hpp"

#include <fmt/format.h>
#include <climits>
#include <filesystem>
#include <string>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/io.hpp"
#include "ngrc/core/orbits.hpp"

namespace ngrc {

namespace {

// Runs `body`; any InputError it throws is re-thrown as
// "WHAT 'TEXT': <message>", so that every message starts with the source.
template <class F>
auto with_source(std::string_view what, std::string_view text, F&& body) {
  try {
    return body();
  } catch (const InputError& e) {
    throw InputError(fmt::format("{} '{}': {}", what, abbreviate(text), e.what()));
  }
}

// A whole-text integer in lo..hi; the messages name `name` ("period").
int bounded_int(std::string_view text, std::string_view name, int lo, int hi) {
  const long long v = parse_integer(text, name, LLONG_MIN, LLONG_MAX);
  if (v < lo || v > hi) {
    throw InputError(fmt::format("{} must be in {}..{}, got {}", name, lo, hi, text));
  }
  return static_cast<int>(v);
}

double number(std::string_view text, std::string_view name) {
  return parse_finite_double(trim(text), name);
}

// `orbits` may be null for a target that needs no plant (seq:, file:).
DesiredTrajectory parse_target_for(std::string_view text, OrbitCatalog* orbits,
                                   const FeatureSpec& spec, std::string_view what) {
  return with_source(what, text, [&] {
    const std::size_t colon = text.find(':');
    if (colon == std::string_view::npos) {
      throw InputError("expected fixed:N, orbit:P[@J], seq:v1,v2,... or file:PATH");
    }
    const std::string_view kind = text.substr(0, colon);
    const std::string_view arg = text.substr(colon + 1);
    const int d_out = spec.output_dim();
    if (orbits == nullptr && (kind == "fixed" || kind == "orbit")) {
      throw InputError(fmt::format("a {}: target needs the plant, and none is known", kind));
    }
    if (kind == "fixed") {
      const int n = bounded_int(arg, "the fixed point number", 1, INT_MAX);
      const DesiredTrajectory t = DesiredTrajectory::fixed_point(*orbits, spec, n);
      return DesiredTrajectory(t.points(), std::string(text));
    }
    if (kind == "orbit") {
      const std::size_t at = arg.find('@');
      const int period = bounded_int(arg.substr(0, at), "period", 1, kMaxOrbitPeriod);
      const int start = at == std::string_view::npos
                            ? 1
                            : bounded_int(arg.substr(at + 1), "start point", 1, period);
      const DesiredTrajectory t =
          DesiredTrajectory::periodic_orbit(*orbits, spec, period, start - 1);
      return DesiredTrajectory(t.points(), std::string(text));
    }
    if (kind == "seq") {
      const auto points = d_out == 1 ? split(arg, ',') : split(arg, ';');
      Eigen::MatrixXd y(static_cast<Eigen::Index>(points.size()), d_out);
      for (std::size_t r = 0; r < points.size(); ++r) {
        const auto comps =
            d_out == 1 ? std::vector<std::string_view>{points[r]} : split(points[r], ',');
        if (static_cast<int>(comps.size()) != d_out) {
          throw InputError(fmt::format("point {} has {} value(s), need {} (one per output)", r + 1,
                                       comps.size(), d_out));
        }
        for (int c = 0; c < d_out; ++c) {
          y(static_cast<Eigen::Index>(r), c) =
              number(comps[static_cast<std::size_t>(c)], fmt::format("point {}", r + 1));
        }
      }
      return DesiredTrajectory(std::move(y), std::string(text));
    }
    if (kind == "file") {
      if (arg.empty()) throw InputError("missing file name");
      return DesiredTrajectory::from_csv(std::filesystem::path(std::string(arg)), d_out);
    }
    throw InputError(fmt::format("unknown target kind '{}' (expected fixed, orbit, seq or file)",
                                 abbreviate(kind)));
  });
}

}  // namespace

DesiredTrajectory parse_target(std::string_view text, const Plant& plant, const FeatureSpec& spec,
                               std::string_view what) {
  OrbitCatalog orbits(plant);
  return parse_target_for(text, &orbits, spec, what);
}

DesiredTrajectory parse_target(std::string_view text, OrbitCatalog& orbits, const FeatureSpec& spec,
                               std::string_view what) {
  return parse_target_for(text, &orbits, spec, what);
}

DesiredTrajectory parse_target(std::string_view text, const FeatureSpec& spec,
                               std::string_view what) {
  return parse_target_for(text, nullptr, spec, what);
}

Eigen::VectorXd parse_state(std::string_view text, const Plant& plant, std::string_view what) {
  OrbitCatalog orbits(plant);
  return parse_state(text, orbits, what);
}

Eigen::VectorXd parse_state(std::string_view text, OrbitCatalog& orbits, std::string_view what) {
  const Plant& plant = orbits.plant();
  return with_source(what, text, [&]() -> Eigen::VectorXd {
    if (text.starts_with("fixed:")) {
      const int n = bounded_int(text.substr(6), "the fixed point number", 1, INT_MAX);
      return orbits.orbit(1, n).points.row(0).transpose();
    }
    const auto parts = split(text, ',');
    if (static_cast<int>(parts.size()) != plant.state_dim()) {
      throw InputError(fmt::format("{} value(s), plant '{}' has state dimension {}", parts.size(),
                                   plant.name(), plant.state_dim()));
    }
    Eigen::VectorXd x(plant.state_dim());
    for (int k = 0; k < plant.state_dim(); ++k) {
      x(k) = number(parts[static_cast<std::size_t>(k)], fmt::format("component {}", k + 1));
    }
    return x;
  });
}

Eigen::MatrixXd parse_gain(std::string_view text, int output_dim, std::string_view what) {
  return with_source(what, text, [&]() -> Eigen::MatrixXd {
    std::vector<std::vector<double>> rows;
    for (const auto row_text : split(text, ';')) {
      std::vector<double> row;
      for (const auto cell : split(row_text, ',')) {
        row.push_back(number(cell, fmt::format("row {}", rows.size() + 1)));
      }
      rows.push_back(std::move(row));
    }
    if (rows.size() == 1 && rows[0].size() == 1) {
      return rows[0][0] * Eigen::MatrixXd::Identity(output_dim, output_dim);
    }
    const auto n = static_cast<int>(rows.size());
    for (const auto& row : rows) {
      if (static_cast<int>(row.size()) != n) {
        throw InputError("not a square matrix (rows separated by ';')");
      }
    }
    if (n != output_dim) {
      throw InputError(fmt::format("{} x {}, but there are {} output(s)", n, n, output_dim));
    }
    Eigen::MatrixXd k(n, n);
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < n; ++c)
        k(r, c) = rows[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)];
    }
    return k;
  });
}

}  // namespace ngrc
