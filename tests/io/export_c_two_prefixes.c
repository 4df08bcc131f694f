/* Two exported controllers in one C99 program (export --format c with the prefixes
   variants and second): every name carries its prefix, so both link side by side.
   Runs each for 1000 samples of a 10 Hz sine against a first-order stand-in for the
   actuator and prints the last voltages; exit 0 when both are finite and in range. */
#include <math.h>
#include <stdio.h>

#include "second.h"
#include "variants.h"

int main(void) {
  second_state a;
  variants_state b;
  double ya = 0.0, yb = 0.0, va = 0.0, vb = 0.0;
  const double pi = 3.14159265358979323846, ts = second_sample_time(0);
  int k;
  second_init(&a, second_column_index("10Hz"));
  variants_init(&b, variants_column_index("lyapunov_reference_ff_implicit_aligned_half"));
  for (k = 0; k < 1000; ++k) {
    const double w = 2.0 * pi * 10.0, t = k * ts;
    const double xd = 5e-5 * sin(w * t), xd1 = 5e-5 * w * cos(w * t),
                 xd2 = -5e-5 * w * w * sin(w * t);
    va = second_step(&a, ya, xd, xd1, xd2);
    vb = variants_step(&b, yb, xd, xd1, xd2);
    ya += 0.2 * (6.8e-6 * va - ya);
    yb += 0.2 * (6.8e-6 * vb - yb);
  }
  printf("second: %d columns, v = %.6g V; variants: %d columns, v = %.6g V\n", SECOND_NUM_COLUMNS,
         va, VARIANTS_NUM_COLUMNS, vb);
  return isfinite(va) && isfinite(vb) && fabs(va) <= second_u_max(0) &&
                 fabs(vb) <= variants_u_max(0)
             ? 0
             : 1;
}
