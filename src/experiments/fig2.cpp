// Fig. 2: the Henon attractor, its fixed points, the period-4 orbit and the
// trapping region.
#include <fmt/format.h>

#include "ngrc/core/error.hpp"
#include "ngrc/experiments/experiments.hpp"
#include "ngrc/core/random.hpp"

namespace ngrc {

Fig2Result run_fig2(const Fig2Config& config) {
  const auto plant = config.plant.make();
  const int ds = plant->state_dim();
  if (ds < 2) throw InputError("fig2: the plant needs at least two state components to plot");
  Fig2Result result;
  const Region region = plant->sampling_region();
  result.region = region.vertices();

  // The attractor: a start drawn uniformly in the region, a transient, then
  // `points` iterates of the uncontrolled, noise-free map.
  Rng rng(derive_seed(config.seed, {2, 0, 0}));
  std::vector<double> x(static_cast<std::size_t>(ds));
  std::vector<double> next(x.size());
  const std::vector<double> u(static_cast<std::size_t>(plant->control_dim()), 0.0);
  region.sample(rng, x);
  for (int i = 0; i < config.transient; ++i) {
    plant->step(x, u, next);
    x.swap(next);
  }
  result.attractor.resize(config.points, ds);
  for (int i = 0; i < config.points; ++i) {
    plant->step(x, u, next);
    x.swap(next);
    for (int k = 0; k < ds; ++k) result.attractor(i, k) = x[static_cast<std::size_t>(k)];
  }

  OrbitOptions orbit_options;
  orbit_options.period = 1;
  result.fixed_points = find_periodic_orbits(*plant, orbit_options);
  orbit_options.period = config.period;
  result.period_orbits = find_periodic_orbits(*plant, orbit_options);
  return result;
}

}  // namespace ngrc
