/* The exported headers compiled as C99 (-std=c99 -Wall -Wextra -Werror
 * -pedantic): every function wrapped with C linkage for the C++ test. */
#include "c_side.h"

#define NGRC_C_SIDE_DEFINE(P)                                                    \
  void c_##P##_init(P##_state* s) {                                              \
    P##_init(s);                                                                 \
  }                                                                              \
  void c_##P##_observe(P##_state* s, const double* measurement) {                \
    P##_observe(s, measurement);                                                 \
  }                                                                              \
  void c_##P##_features(const P##_state* s, double* o_x) {                       \
    P##_features(s, o_x);                                                        \
  }                                                                              \
  int c_##P##_step(P##_state* s, const double* measurement, const double* y_des, \
                   const double* y_des_next, double* u) {                        \
    return P##_step(s, measurement, y_des, y_des_next, u);                       \
  }

NGRC_C_SIDE_DEFINE(henon)
NGRC_C_SIDE_DEFINE(henon_limited)
NGRC_C_SIDE_DEFINE(mimo)
NGRC_C_SIDE_DEFINE(mimo_limited)
NGRC_C_SIDE_DEFINE(terms)
