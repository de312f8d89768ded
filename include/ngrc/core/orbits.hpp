// Periodic orbits of the uncontrolled map (u = 0): fixed points and period-n
// orbits, found by Newton's method on G(x) = F^n(x) - x from many starting
// points and deduplicated.
//
// Order (documented and deterministic):
//  - each orbit is rotated so that its first point has the smallest last
//    state component (ties: the smallest first component), and its points
//    then follow the map, x_{j+1} = F(x_j);
//  - orbits are sorted by the first component of their first point, largest
//    first.
// For the Henon map at a = 1.4, b = 0.3 this gives P_U1 = (0.63135, 0.18941)
// before P_U2 = (-1.13135, -0.33941), and the period-4 orbit in the order
// P1 -> P2 -> P3 -> P4 of the paper's Fig. 2.
#pragma once

#include <Eigen/Core>
#include <complex>
#include <map>
#include <utility>
#include <vector>

#include "ngrc/core/plant.hpp"

namespace ngrc {

/// Documented caps of OrbitOptions (validate() refuses larger values): the
/// work is starts x max_iterations x period map evaluations.
inline constexpr int kMaxOrbitPeriod = 64;
inline constexpr int kMaxOrbitStarts = 1'000'000;
inline constexpr int kMaxOrbitIterations = 10'000;

struct OrbitOptions {
  int period = 1;     ///< n: the minimal period sought (1..kMaxOrbitPeriod)
  int starts = 1024;  ///< Newton starting points (Halton points in the search box; one
                      ///< prime base per state component), 1..kMaxOrbitStarts
  /// The search box [box_lower_k, box_upper_k], one entry per state component;
  /// both empty (the default): the plant's region's bounding box. Either way
  /// the box is widened by box_margin of its width on each side.
  std::vector<double> box_lower, box_upper;
  double box_margin = 0.5;   ///< the search box is widened by this fraction of its width
  int max_iterations = 60;   ///< Newton iterations per start
  double tolerance = 1e-13;  ///< |F^n(x) - x| accepted as converged
  double distinct = 1e-7;    ///< points closer than this are the same
  /// Throws InputError naming the field, e.g. "starts must be in 1..1000000,
  /// got 2147483647" (callers prefix the flag or key).
  void validate() const;
  /// validate(), and the box against the plant: box_lower and box_upper both
  /// empty or both of size state_dim, finite, lower < upper componentwise.
  void validate(const Plant& plant) const;
  /// The Newton starting box [lower, upper] for `plant`, margin included.
  [[nodiscard]] std::pair<std::vector<double>, std::vector<double>> search_box(
      const Plant& plant) const;
};

struct PeriodicOrbit {
  int period = 0;
  Eigen::MatrixXd points;  ///< period x d_s, in map order (see the ordering above)
  /// Eigenvalues of D(F^n) at the first point, largest modulus first.
  std::vector<std::complex<double>> multipliers;
  double residual = 0.0;  ///< max_j |F(x_j) - x_{j+1}|
  [[nodiscard]] bool stable() const;
};

/// All orbits of minimal period `options.period` reached from the starting
/// points, in the documented order.
[[nodiscard]] std::vector<PeriodicOrbit> find_periodic_orbits(const Plant& plant,
                                                              const OrbitOptions& options);

/// Orbit `number` (1-based, in the documented order) of minimal period
/// `period`, searched with the default options. Throws InputError if the plant
/// has fewer ("plant 'henon' has 2 fixed point(s) of period 1, asked for
/// number 3") or the period is out of range.
[[nodiscard]] PeriodicOrbit find_orbit(const Plant& plant, int period, int number);

/// The orbits of one plant, each period searched once, on its first request
/// (default options): what reads several orbits of a plant, such as a target
/// fixed:2 and a start state fixed:1, shares one search. orbit() is
/// find_orbit's answer and error, bit for bit. Holds `plant` by reference.
class OrbitCatalog {
 public:
  explicit OrbitCatalog(const Plant& plant) : plant_(plant) {}
  [[nodiscard]] const Plant& plant() const { return plant_; }
  /// find_orbit(plant(), period, number).
  [[nodiscard]] const PeriodicOrbit& orbit(int period, int number);

 private:
  const Plant& plant_;
  std::map<int, std::vector<PeriodicOrbit>> by_period_;
};

}  // namespace ngrc
