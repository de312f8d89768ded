/* A second C99 translation unit that includes every exported header: the
 * static inline functions and static const tables must not clash at link
 * time, and unused ones must not warn (-Werror). */
#include "henon.h"
#include "henon_limited.h"
#include "mimo.h"
#include "mimo_limited.h"
#include "terms.h"

#include "c_side.h"

int c_second_unit_steps(void) {
  henon_state s;
  const double x[HENON_STATE_DIM] = {0.5, 0.1};
  const double target[HENON_OUTPUT_DIM] = {-1.0};
  double u[HENON_CONTROL_DIM];
  int i;
  henon_init(&s);
  for (i = 0; i < 3; ++i) (void)henon_step(&s, x, target, target, u);
  return (int)s.steps;
}
