// Plants given as equations at run time, with no recompiling:
//
//   map  (discrete):   X[i+1] = F(X[i], u[i])       "x = 1 - a*x^2 + y + u", "y = b*x"
//   flow (continuous): dX/dt  = f(X, u),  sampled every dt with u held constant
//                      over the interval (zero-order hold) and integrated by
//                      RK4 over `substeps` steps:                "x = s*(y - x) + u", ...
//
// The left-hand sides name the state components, in order. The controls are
// `u`, or `u1`, `u2`, ... (contiguous from 1); every name on a right-hand side
// is a state, a control or a parameter. Parameters are constants folded into
// the compiled equations (see expression.hpp); a flow also takes `dt` (> 0)
// and `substeps` (integer >= 1, default 1). Evaluation is const, noexcept,
// allocation-free and safe to share between threads.
#pragma once

#include <memory>

#include "ngrc/core/plant.hpp"

namespace ngrc {

/// The default sampling box of an expression plant: [-1, 1] in every state
/// component (the user overrides it with --box-lower/--box-upper).
inline constexpr double kExpressionPlantDefaultBox = 1.0;

/// A plant from `spec.equations` (a map, or a flow when
/// spec.continuous_time) with `spec.parameters`. Throws InputError naming
/// the equation and position for a syntax error, an unknown name, a state
/// named twice, an equation without '=', a left-hand side that is not a
/// name, a control that appears in no equation, a parameter that is never
/// used or that shadows a state or control, and dt <= 0.
[[nodiscard]] std::unique_ptr<Plant> make_expression_plant(const PlantSpec& spec);

}  // namespace ngrc
