/* A C program driven by an exported controller: the Henon map, written here
 * in C, is steered from its unstable fixed point P_U1 to P_U2 (the paper's
 * Fig. 4) by ngrc_controller.h, which examples/CMakeLists.txt generates with
 *
 *   ngrc train --out henon.json            (the paper's model: 10 points)
 *   ngrc export --model henon.json --gain 0.9 --out ngrc_controller.h
 *
 * The controller needs nothing but this header: no ngrc, no malloc.
 * With e[i+1] = K e[i] (Eq. 10) and K = 0.9 the relative error
 * |x_i - x_des| / |x_des| first drops below 1 % at iteration 48. */
#include <math.h>
#include <stdio.h>

#include "ngrc_controller.h"

/* The plant: x' = 1 - a x^2 + y + u, y' = b x (a = 1.4, b = 0.3). */
static const double kA = 1.4;
static const double kB = 0.3;

static void henon(const double* x, double u, double* next) {
  next[0] = 1.0 - kA * x[0] * x[0] + x[1] + u;
  next[1] = kB * x[0];
}

int main(void) {
  /* The fixed points solve a x^2 + (1 - b) x - 1 = 0, y = b x. */
  const double root = sqrt((1.0 - kB) * (1.0 - kB) + 4.0 * kA);
  const double x_u1 = (-(1.0 - kB) + root) / (2.0 * kA);
  const double x_u2 = (-(1.0 - kB) - root) / (2.0 * kA);
  double x[NGRC_STATE_DIM];
  const double target[NGRC_OUTPUT_DIM] = {x_u2}; /* Y_des,i = Y_des,i+1 = x_U2 */
  ngrc_state controller;
  int first_below = -1;
  int i;
  x[0] = x_u1;
  x[1] = kB * x_u1;
  ngrc_init(&controller);
  printf("P_U1 = (%.6f, %.6f) -> P_U2 = (%.6f, %.6f), K = 0.9\n", x[0], x[1], x_u2, kB * x_u2);
  for (i = 0; i <= 150; ++i) {
    double u[NGRC_CONTROL_DIM];
    double next[NGRC_STATE_DIM];
    const double relative_error = fabs(x[0] - x_u2) / fabs(x_u2);
    if (i % 10 == 0)
      printf("  i = %3d  x = %+.12f  relative error %.3e\n", i, x[0], relative_error);
    if (first_below < 0 && relative_error < 0.01) first_below = i;
    if (i == 150) break;
    (void)ngrc_step(&controller, x, target, target, u); /* u_i from X_i (Eq. 8) */
    henon(x, u[0], next);
    x[0] = next[0];
    x[1] = next[1];
  }
  printf("relative error first below 1%% at iteration %d\n", first_below);
  return first_below >= 0 && fabs(x[0] - x_u2) < 1e-9 ? 0 : 1;
}
