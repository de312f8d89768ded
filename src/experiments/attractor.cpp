// The attractor kind: the uncontrolled orbit from a random start in the
// sampling region, the fixed points, the orbits of one period and the region.
#include <fmt/format.h>
#include <cmath>

#include "ngrc/core/random.hpp"
#include "ngrc/experiments/experiments.hpp"

namespace ngrc {

AttractorResult run_attractor(const AttractorConfig& config) {
  config.validate();
  const auto plant = config.plant.make();
  const int ds = plant->state_dim();
  AttractorResult result;
  const Region region = config.box_lower.empty() ? plant->sampling_region()
                                                 : Region::box(config.box_lower, config.box_upper);
  result.region = region.vertices();

  // A start drawn uniformly in the region, a transient, then `points`
  // iterates of the uncontrolled, noise-free map (the single trial (0, 0) of
  // the experiment's seed stream).
  Rng rng(derive_seed(config.seed, {config.seed_stream, 0, 0}));
  std::vector<double> x(static_cast<std::size_t>(ds));
  std::vector<double> next(x.size());
  const std::vector<double> u(static_cast<std::size_t>(plant->control_dim()), 0.0);
  auto finite = [&] {
    for (double v : x) {
      if (!std::isfinite(v)) return false;
    }
    return true;
  };
  region.sample(rng, x);
  const long total = static_cast<long>(config.transient) + config.points;
  result.attractor.resize(config.points, ds);
  for (long i = 0; i < total; ++i) {
    plant->step(x, u, next);
    x.swap(next);
    if (!finite()) {
      result.status = ExperimentStatus::failed;
      result.message = fmt::format(
          "attractor '{}': the orbit of {} left the finite numbers at iteration {} (the map "
          "diverges from its sampling region at these parameters)",
          config.name, plant->name(), i + 1);
      result.attractor.resize(0, ds);
      return result;
    }
    const long k = i - config.transient;
    if (k >= 0) {
      for (int c = 0; c < ds; ++c) result.attractor(k, c) = x[static_cast<std::size_t>(c)];
    }
  }

  OrbitOptions orbit_options;
  orbit_options.box_lower = config.box_lower;
  orbit_options.box_upper = config.box_upper;
  orbit_options.period = 1;
  result.fixed_points = find_periodic_orbits(*plant, orbit_options);
  orbit_options.period = config.period;
  result.period_orbits = find_periodic_orbits(*plant, orbit_options);
  return result;
}

}  // namespace ngrc
