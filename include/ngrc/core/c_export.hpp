// The C export: a trained controller as one C99 header, for a microcontroller
// or any C program that should run the control law without ngrc.
//
// The header holds the weights as `static const double` (W_X, the W_u^+ the
// Controller computed, K, the limits), the dimensions as macros, a state
// struct (the delay line as a ring buffer, a primed flag, u_{i-1}) and
//
//     void PREFIX_init(PREFIX_state* s);
//     void PREFIX_observe(PREFIX_state* s, const double* measurement);
//     int  PREFIX_step(PREFIX_state* s, const double* measurement,
//                      const double* y_des, const double* y_des_next, double* u);
//
// with the semantics of OnlineController::observe and ::step(measurement,
// y_des, y_des_next, u) (online_controller.hpp): the first measurement fills
// the delay line, u_i is Eq. 8 (or its increment form), then clamped into the
// actuator limits; step returns 1 if the limits changed u, else 0.
//
// The C code performs the library's IEEE operations in the library's order:
// ObservationHistory::linear, FeatureBuilder::state_features (monomials
// multiplied left to right in index order; user terms as muparser's optimised
// program, Expression::to_c), Model::predict_free (two accumulators, even and
// odd features), Controller::compute (its single-input single-output path or
// the general one, whichever the library takes) and saturate(). Compiled
// without floating-point contraction (no a*b+c fused into an FMA) and with the
// same <math.h>, the result is bit-identical to OnlineController::step.
//
// The header has no malloc, no global mutable state, no I/O; every function
// is `static inline`, so it can be included in several translation units. It
// includes <math.h> only if a user term needs a function from it (or an
// infinite limit needs HUGE_VAL).
#pragma once

#include <Eigen/Core>
#include <string>

#include "ngrc/core/actuator_limits.hpp"
#include "ngrc/core/controller.hpp"
#include "ngrc/core/model.hpp"

namespace ngrc {

struct CExportOptions {
  /// The C identifier that starts every name in the header: PREFIX_step,
  /// PREFIX_state, PREFIX_STATE_DIM (upper case for the macros). A letter,
  /// then letters, digits and '_', at most 32 characters.
  std::string prefix = "ngrc";
  /// Where the model came from (e.g. the model file), for the header comment.
  std::string model_source;
  /// The header's file name, for its first comment line (may be empty).
  std::string file_name;
};

/// The header text for `controller` with `limits`. Throws InputError for a
/// bad prefix ("--prefix '1x': ..."), limits that do not fit the controls
/// (ActuatorLimits::validate), and a user term the C export cannot write
/// ("term 'TEXT': ..." naming the construct).
[[nodiscard]] std::string export_c_header(const Controller& controller,
                                          const ActuatorLimits& limits = {},
                                          const CExportOptions& options = {});

/// As above for Controller(model, gain): also refuses a model without
/// controls, a gain of the wrong shape and an unusable W_u (controller.hpp).
[[nodiscard]] std::string export_c_header(const Model& model, const Eigen::MatrixXd& gain,
                                          const ActuatorLimits& limits = {},
                                          const CExportOptions& options = {});

/// Throws InputError ("--prefix 'NAME': ...") unless `prefix` is a valid
/// CExportOptions::prefix.
void check_c_prefix(const std::string& prefix);

/// A C literal that reads back to exactly `value`: the shortest round-trip
/// decimal, with ".0" added where it would read as an integer ("1.0",
/// "-0.0", "1e-05", "0.30000000000000004"), a negative value in parentheses,
/// and HUGE_VAL / (-HUGE_VAL) for the infinities. Throws InputError for NaN.
[[nodiscard]] std::string c_double_literal(double value);

}  // namespace ngrc
