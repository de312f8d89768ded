#include "ngrc/core/orbits.hpp"

#include <fmt/format.h>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "ngrc/core/error.hpp"

namespace ngrc {

void OrbitOptions::validate() const {
  if (period < 1 || period > kMaxOrbitPeriod) {
    throw InputError(fmt::format("period must be in 1..{}, got {}", kMaxOrbitPeriod, period));
  }
  if (starts < 1 || starts > kMaxOrbitStarts) {
    throw InputError(fmt::format("starts must be in 1..{}, got {}", kMaxOrbitStarts, starts));
  }
  if (max_iterations < 1 || max_iterations > kMaxOrbitIterations) {
    throw InputError(fmt::format("max_iterations must be in 1..{}, got {}", kMaxOrbitIterations,
                                 max_iterations));
  }
  if (!(tolerance > 0.0) || !std::isfinite(tolerance))
    throw InputError(fmt::format("tolerance must be finite and > 0, got {}", tolerance));
  if (!(distinct > 0.0) || !std::isfinite(distinct))
    throw InputError(fmt::format("distinct must be finite and > 0, got {}", distinct));
  if (!(box_margin >= 0.0) || !std::isfinite(box_margin))
    throw InputError(fmt::format("box_margin must be finite and >= 0, got {}", box_margin));
}

void OrbitOptions::validate(const Plant& plant) const {
  validate();
  const auto ds = static_cast<std::size_t>(plant.state_dim());
  if (box_lower.empty() && box_upper.empty()) return;
  if (box_lower.size() != ds || box_upper.size() != ds) {
    throw InputError(fmt::format(
        "box_lower and box_upper need {} value(s) each (the state of plant '{}'), got {} and {}",
        ds, plant.name(), box_lower.size(), box_upper.size()));
  }
  for (std::size_t k = 0; k < ds; ++k) {
    if (!std::isfinite(box_lower[k]) || !std::isfinite(box_upper[k]) ||
        !(box_lower[k] < box_upper[k])) {
      throw InputError(fmt::format(
          "box component {} must be finite with lower < upper, got lower {} and upper {}", k + 1,
          box_lower[k], box_upper[k]));
    }
  }
}

std::pair<std::vector<double>, std::vector<double>> OrbitOptions::search_box(
    const Plant& plant) const {
  validate(plant);
  std::vector<double> lo = box_lower;
  std::vector<double> hi = box_upper;
  if (lo.empty()) {
    const Region region = plant.sampling_region();
    lo = region.lower();
    hi = region.upper();
  }
  for (std::size_t k = 0; k < lo.size(); ++k) {
    const double w = hi[k] - lo[k];
    lo[k] -= box_margin * w;
    hi[k] += box_margin * w;
  }
  return {lo, hi};
}

bool PeriodicOrbit::stable() const {
  return std::all_of(multipliers.begin(), multipliers.end(),
                     [](std::complex<double> m) { return std::abs(m) < 1.0; });
}

namespace {

// The radical-inverse (van der Corput) sequence in base `base`.
double radical_inverse(unsigned index, unsigned base) {
  double inv = 1.0 / base;
  double f = inv;
  double r = 0.0;
  while (index > 0) {
    r += f * (index % base);
    index /= base;
    f *= inv;
  }
  return r;
}

// The first n primes (trial division; n is a state dimension, so small): the
// Halton bases, one distinct prime per component. Reusing a base would put
// two components on the same van der Corput sequence, i.e. all starting points
// on a line.
std::vector<unsigned> first_primes(int n) {
  std::vector<unsigned> primes;
  for (unsigned c = 2; static_cast<int>(primes.size()) < n; ++c) {
    bool prime = true;
    for (unsigned p : primes) {
      if (p * p > c) break;
      if (c % p == 0) {
        prime = false;
        break;
      }
    }
    if (prime) primes.push_back(c);
  }
  return primes;
}

// F^n and its Jacobian on buffers kept from one call to the next: Newton's
// loop allocates nothing per iteration (the arithmetic is that of the
// expressions x = F(x), J = DF(x) J evaluated into temporaries).
struct MapEval {
  const Plant& plant;
  int ds;
  std::vector<double> u;
  std::vector<double> jx, ju;
  Eigen::VectorXd x, next;
  Eigen::MatrixXd product;

  explicit MapEval(const Plant& p)
      : plant(p),
        ds(p.state_dim()),
        u(static_cast<std::size_t>(p.control_dim()), 0.0),
        jx(static_cast<std::size_t>(ds * ds)),
        ju(static_cast<std::size_t>(ds * p.control_dim())),
        x(ds),
        next(ds),
        product(ds, ds) {}

  // F^n(x0), left in `x` (valid until the next call), and its Jacobian into
  // *jac when jac is given.
  const Eigen::VectorXd& iterate(const Eigen::VectorXd& x0, int n, Eigen::MatrixXd* jac) {
    x = x0;
    if (jac) jac->setIdentity(ds, ds);
    const auto size = static_cast<std::size_t>(ds);
    for (int j = 0; j < n; ++j) {
      if (jac) {
        plant.jacobian(std::span<const double>(x.data(), size), u, jx, ju);
        const Eigen::Map<const Eigen::MatrixXd> dj(jx.data(), ds, ds);
        product.noalias() = dj * *jac;
        jac->swap(product);
      }
      plant.step(std::span<const double>(x.data(), size), u, std::span<double>(next.data(), size));
      x.swap(next);
    }
    return x;
  }
};

// Newton's method on G(x) = F^n(x) - x, G'(x) = DF^n(x) - I, from one
// starting point, on buffers kept from one start to the next.
struct NewtonSearch {
  MapEval& map;
  Eigen::MatrixXd eye, jac, shifted;
  Eigen::VectorXd g, dx;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;

  explicit NewtonSearch(MapEval& m)
      : map(m),
        eye(Eigen::MatrixXd::Identity(m.ds, m.ds)),
        jac(m.ds, m.ds),
        shifted(m.ds, m.ds),
        g(m.ds),
        dx(m.ds),
        lu(m.ds) {}

  // Iterates x in place; true if it converged to |G(x)| <= tolerance
  // max(1, |x|) (or stalled at a step below 1e-15 |x| within 1e3 times that).
  bool converge(Eigen::VectorXd& x, int n, const OrbitOptions& options) {
    for (int it = 0; it < options.max_iterations; ++it) {
      g = map.iterate(x, n, &jac) - x;
      if (!g.allFinite() || g.norm() > 1e12) return false;
      if (g.norm() <= options.tolerance * std::max(1.0, x.norm())) return true;
      shifted = jac - eye;
      lu.compute(shifted);
      dx = lu.solve(-g);
      if (!dx.allFinite()) return false;
      x += dx;
      if (dx.norm() <= 1e-15 * std::max(1.0, x.norm())) {
        return (map.iterate(x, n, nullptr) - x).norm() <=
               1e3 * options.tolerance * std::max(1.0, x.norm());
      }
    }
    return false;
  }
};

}  // namespace

std::vector<PeriodicOrbit> find_periodic_orbits(const Plant& plant, const OrbitOptions& options) {
  const auto [lo, hi] = options.search_box(plant);
  const int ds = plant.state_dim();
  const int n = options.period;
  const std::vector<unsigned> bases = first_primes(ds);
  MapEval map(plant);
  std::vector<Eigen::VectorXd> found;  // one converged point per start, before dedup
  NewtonSearch newton(map);
  Eigen::VectorXd start(ds);
  for (int s = 0; s < options.starts; ++s) {
    for (int k = 0; k < ds; ++k) {
      const double t =
          radical_inverse(static_cast<unsigned>(s + 1), bases[static_cast<std::size_t>(k)]);
      start(k) = lo[static_cast<std::size_t>(k)] +
                 t * (hi[static_cast<std::size_t>(k)] - lo[static_cast<std::size_t>(k)]);
    }
    if (newton.converge(start, n, options) && start.allFinite()) found.push_back(start);
  }

  std::vector<PeriodicOrbit> orbits;
  auto known = [&](const Eigen::VectorXd& x) {
    for (const auto& o : orbits) {
      for (Eigen::Index r = 0; r < o.points.rows(); ++r) {
        if ((o.points.row(r).transpose() - x).norm() < options.distinct) return true;
      }
    }
    return false;
  };
  for (const auto& x0 : found) {
    if (known(x0)) continue;
    // Build the orbit and check the minimal period.
    Eigen::MatrixXd pts(n, ds);
    Eigen::VectorXd x = x0;
    bool minimal = true;
    for (int j = 0; j < n; ++j) {
      pts.row(j) = x.transpose();
      x = map.iterate(x, 1, nullptr);
      if (j + 1 < n && (x - x0).norm() < options.distinct) minimal = false;
    }
    if (!minimal) continue;
    // Rotate: first point has the smallest last component (ties: first component).
    int first = 0;
    for (int j = 1; j < n; ++j) {
      const double a = pts(j, ds - 1);
      const double b = pts(first, ds - 1);
      if (a < b || (a == b && pts(j, 0) < pts(first, 0))) first = j;
    }
    PeriodicOrbit orbit;
    orbit.period = n;
    orbit.points.resize(n, ds);
    for (int j = 0; j < n; ++j) orbit.points.row(j) = pts.row((j + first) % n);
    for (int j = 0; j < n; ++j) {
      const Eigen::VectorXd next = map.iterate(orbit.points.row(j).transpose(), 1, nullptr);
      orbit.residual =
          std::max(orbit.residual, (next - orbit.points.row((j + 1) % n).transpose()).norm());
    }
    Eigen::MatrixXd jac(ds, ds);
    (void)map.iterate(orbit.points.row(0).transpose(), n, &jac);
    const Eigen::EigenSolver<Eigen::MatrixXd> eig(jac, false);
    for (Eigen::Index k = 0; k < eig.eigenvalues().size(); ++k)
      orbit.multipliers.push_back(eig.eigenvalues()(k));
    std::sort(orbit.multipliers.begin(), orbit.multipliers.end(),
              [](std::complex<double> a, std::complex<double> b) {
                return std::abs(a) > std::abs(b) ||
                       (std::abs(a) == std::abs(b) && a.real() > b.real());
              });
    orbits.push_back(std::move(orbit));
  }
  std::sort(orbits.begin(), orbits.end(), [](const PeriodicOrbit& a, const PeriodicOrbit& b) {
    return a.points(0, 0) > b.points(0, 0);
  });
  return orbits;
}

PeriodicOrbit find_orbit(const Plant& plant, int period, int number) {
  OrbitCatalog catalog(plant);
  return catalog.orbit(period, number);
}

const PeriodicOrbit& OrbitCatalog::orbit(int period, int number) {
  auto found = by_period_.find(period);
  if (found == by_period_.end()) {
    OrbitOptions options;
    options.period = period;
    found = by_period_.emplace(period, find_periodic_orbits(plant_, options)).first;
  }
  const std::vector<PeriodicOrbit>& orbits = found->second;
  if (number < 1 || number > static_cast<int>(orbits.size())) {
    throw InputError(fmt::format("plant '{}' has {} {} of period {}, asked for number {}",
                                 plant_.name(), orbits.size(),
                                 period == 1 ? "fixed point(s)" : "orbit(s)", period, number));
  }
  return orbits[static_cast<std::size_t>(number - 1)];
}

}  // namespace ngrc
