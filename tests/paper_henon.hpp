// The paper's Henon plant and model (Sec. VI), shared by the core tests that
// run the control law: make_plant("henon") with its defaults, and the model
// train_model trains with the default options (M_train = 10, sigma_u = 0.1,
// alpha = 0, seed 1), which is exact to rounding.
#pragma once

#include <stdexcept>

#include <Eigen/Core>
#include <cstddef>

#include "ngrc/core/model.hpp"
#include "ngrc/core/orbits.hpp"
#include "ngrc/core/plant.hpp"
#include "ngrc/core/train.hpp"

namespace ngrc::test {

inline const Plant& henon() {
  static const auto plant = make_plant("henon");
  return *plant;
}

inline const Model& paper_model() {
  static const Model model = [] {
    auto r = train_model(henon(), TrainOptions{});
    if (!r.ok()) throw std::runtime_error(r.brief_report());
    return *r.model;
  }();
  return model;
}

/// The n-th fixed point of the uncontrolled map (1-based, in the order of
/// orbits.hpp): P_U1 for n = 1, P_U2 for n = 2.
inline Eigen::Vector2d henon_fixed_point(int n) {
  static const auto orbits = find_periodic_orbits(henon(), {});
  return orbits.at(static_cast<std::size_t>(n - 1)).points.row(0).transpose();
}

}  // namespace ngrc::test
