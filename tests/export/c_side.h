/* The exported headers compiled as C99 (export_wrappers.c), callable from the
 * C++ test: one wrapper per header function, with C linkage. */
#ifndef NGRC_TESTS_EXPORT_C_SIDE_H
#define NGRC_TESTS_EXPORT_C_SIDE_H

#include "henon.h"
#include "henon_limited.h"
#include "mimo.h"
#include "mimo_limited.h"
#include "terms.h"

#ifdef __cplusplus
extern "C" {
#endif

#define NGRC_C_SIDE_DECLARE(P)                                                   \
  void c_##P##_init(P##_state* s);                                               \
  void c_##P##_observe(P##_state* s, const double* measurement);                 \
  void c_##P##_features(const P##_state* s, double* o_x);                        \
  int c_##P##_step(P##_state* s, const double* measurement, const double* y_des, \
                   const double* y_des_next, double* u);

NGRC_C_SIDE_DECLARE(henon)
NGRC_C_SIDE_DECLARE(henon_limited)
NGRC_C_SIDE_DECLARE(mimo)
NGRC_C_SIDE_DECLARE(mimo_limited)
NGRC_C_SIDE_DECLARE(terms)

/* Defined in export_second_tu.c, which includes every header too. */
int c_second_unit_steps(void);

#ifdef __cplusplus
}
#endif

#endif
