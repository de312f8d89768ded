// Continuous-time plants (flows) sampled as maps:
//
//     dX/dt = f(X, u),     X[i+1] = Phi_dt(X[i]; u[i]),
//
// where Phi_dt integrates the flow over one sampling interval dt with u held
// constant over the interval (a zero-order hold, as a digital controller
// drives a real plant). Phi_dt is the classical fourth-order Runge-Kutta
// method over `substeps` equal substeps h = dt / substeps:
//
//     k1 = f(y, u),  k2 = f(y + h/2 k1, u),  k3 = f(y + h/2 k2, u),
//     k4 = f(y + h k3, u),  y <- y + h/6 (k1 + 2 k2 + 2 k3 + k4),
//
// whose global error over a fixed horizon is O(h^4). The closed loop and the
// NG-RC see only the sampled map, so every tool that works for maps (training,
// orbits, control) works unchanged for flows.
//
// A flow is one class deriving from FlowPlant<Derived> that lists its own
// parameters and writes f; FlowPlant appends the parameters `dt` (> 0) and
// `substeps` (integer, 1..kMaxFlowSubsteps) to the table, so
// `--param dt=0.01 --param substeps=4` works for every flow. step() keeps its
// RK4 scratch on the stack (kMaxFlowStateDim), does not allocate and is const,
// so one plant may be shared by many threads.
//
// A non-finite state is not an error here: once a substep produces NaN or inf
// the remaining substeps are skipped and `next` is filled with NaN, which the
// closed loop reports as status `diverged` and training data generation as the
// end of a segment.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "ngrc/core/error.hpp"
#include "ngrc/core/plant.hpp"

namespace ngrc {

/// The largest state a flow may have: RK4's scratch is six arrays of this
/// size on the stack (3 KB).
inline constexpr int kMaxFlowStateDim = 64;
/// The most RK4 substeps per sampling interval.
inline constexpr int kMaxFlowSubsteps = 10'000;

/// One sampling interval of dX/dt = derivative(X, u): RK4 over `substeps`
/// equal substeps of dt / substeps, u held constant (zero-order hold).
/// `derivative(x, u, dxdt)` takes std::span<const double>, std::span<const
/// double>, std::span<double>. Requires x.size() == next.size() <=
/// kMaxFlowStateDim and substeps >= 1; `next` may alias `x`. A non-finite
/// intermediate state stops the integration and sets `next` to NaN.
template <class F>
void rk4_zoh(F&& derivative, std::span<const double> x, std::span<const double> u, double dt,
             int substeps, std::span<double> next) noexcept {
  const std::size_t n = x.size();
  std::array<double, kMaxFlowStateDim> y{}, stage{}, k1{}, k2{}, k3{}, k4{};
  const std::span<double> ys(y.data(), n), ss(stage.data(), n);
  const std::span<double> s1(k1.data(), n), s2(k2.data(), n), s3(k3.data(), n), s4(k4.data(), n);
  std::copy(x.begin(), x.end(), y.begin());
  const double h = dt / substeps;
  for (int step = 0; step < substeps; ++step) {
    derivative(std::span<const double>(ys), u, s1);
    for (std::size_t j = 0; j < n; ++j) stage[j] = y[j] + 0.5 * h * k1[j];
    derivative(std::span<const double>(ss), u, s2);
    for (std::size_t j = 0; j < n; ++j) stage[j] = y[j] + 0.5 * h * k2[j];
    derivative(std::span<const double>(ss), u, s3);
    for (std::size_t j = 0; j < n; ++j) stage[j] = y[j] + h * k3[j];
    derivative(std::span<const double>(ss), u, s4);
    bool finite = true;
    for (std::size_t j = 0; j < n; ++j) {
      y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
      finite = finite && std::isfinite(y[j]);
    }
    if (!finite) {
      std::fill(next.begin(), next.end(), std::numeric_limits<double>::quiet_NaN());
      return;
    }
  }
  std::copy(y.begin(), y.begin() + static_cast<std::ptrdiff_t>(n), next.begin());
}

/// A flow with a parameter table. Derived lists its own parameters in
/// describe() through flow_info(), which appends dt and substeps and marks the
/// plant continuous-time, and implements derivative(); FlowPlant provides
/// step() (RK4 with zero-order hold) and the rest comes from PlantBase,
/// including the central-difference Jacobian of the sampled map.
template <class Derived>
class FlowPlant : public PlantBase<Derived> {
 public:
  /// `info` with the sampling parameters appended: dt (> 0, default
  /// `default_dt`) and substeps (integer in 1..kMaxFlowSubsteps, default
  /// `default_substeps`); continuous_time is set.
  [[nodiscard]] static PlantInfo flow_info(PlantInfo info, double default_dt,
                                           int default_substeps) {
    info.continuous_time = true;
    // dt > 0 is checked by the constructor (a closed range cannot say "> 0").
    ParameterInfo dt{"dt", default_dt, "sampling interval, > 0 (u is held constant over it)"};
    ParameterInfo substeps{"substeps", static_cast<double>(default_substeps),
                           "RK4 substeps per sampling interval"};
    substeps.min = 1.0;
    substeps.max = kMaxFlowSubsteps;
    substeps.integer = true;
    info.parameters.push_back(std::move(dt));
    info.parameters.push_back(std::move(substeps));
    return info;
  }

  /// The conformance declaration of a flow (plant.hpp, A3): a sampled flow is
  /// not a polynomial map, so only the held-out one-step NRMSE that features
  /// (c + linear + the monomial `orders` of `observed`, k = 1, predicting
  /// `outputs`) reach with `points` training points is declared.
  [[nodiscard]] static PlantConformance approximate(double nrmse, int points, int state_dim,
                                                    std::vector<int> observed,
                                                    std::vector<int> orders,
                                                    std::vector<int> outputs = {0}) {
    PlantConformance c;
    c.approximate_nrmse = nrmse;
    c.approximate_points = points;
    c.approximate_features.state_dim = state_dim;
    c.approximate_features.observed = std::move(observed);
    c.approximate_features.orders = std::move(orders);
    c.approximate_features.outputs = std::move(outputs);
    return c;
  }

  /// dX/dt at (x, u); writes state_dim() values. Must not allocate.
  virtual void derivative(std::span<const double> x, std::span<const double> u,
                          std::span<double> dxdt) const noexcept = 0;

  /// One sampling interval: RK4 over `substeps` substeps, u held constant.
  void step(std::span<const double> x, std::span<const double> u,
            std::span<double> next) const noexcept final {
    rk4_zoh([this](std::span<const double> s, std::span<const double> c,
                   std::span<double> d) { static_cast<const Derived*>(this)->derivative(s, c, d); },
            x, u, dt_, substeps_, next);
  }

  /// The sampling interval and the substeps in force.
  [[nodiscard]] double dt() const { return dt_; }
  [[nodiscard]] int substeps() const { return substeps_; }

 protected:
  /// `info` must come from flow_info() (its last two parameters are dt and
  /// substeps). Throws InputError for a bad override (PlantBase) and for
  /// dt <= 0; std::logic_error for a state larger than kMaxFlowStateDim.
  FlowPlant(PlantInfo info, const ParameterMap& overrides)
      : PlantBase<Derived>(std::move(info), overrides) {
    const PlantInfo& i = this->info();
    const std::size_t n = i.parameters.size();
    if (n < 2 || i.parameters[n - 2].name != "dt" || i.parameters[n - 1].name != "substeps") {
      throw std::logic_error("plant " + i.name + ": describe() must return flow_info(...)");
    }
    if (i.states.size() > static_cast<std::size_t>(kMaxFlowStateDim)) {
      throw std::logic_error("plant " + i.name + ": a flow has at most " +
                             std::to_string(kMaxFlowStateDim) + " state components");
    }
    dt_ = this->parameter(n - 2);
    substeps_ = static_cast<int>(this->parameter(n - 1));
    if (!(dt_ > 0.0)) {
      std::ostringstream text;
      text << "plant " << i.name << ": parameter 'dt' must be > 0, got " << dt_;
      throw InputError(text.str());
    }
  }

 private:
  double dt_ = 0.0;
  int substeps_ = 1;
};

}  // namespace ngrc
