/* Runs the exported two-link controller (arm.h / arm.c, from `tvadapt export paper-two-link --prefix arm --out .`)
 * on a recorded measurement file and writes the torques: what a real-time loop does once per sample period.
 *
 *   ./controller measurements.txt > torques.txt
 *
 * Input: one sample per line, "t q[0] .. q[n-1] dq[0] .. dq[n-1]" (n = ARM_N_JOINTS), in time order, one line per
 * ARM_TS seconds. Output: one line per sample, "tau[0] .. tau[n-1]" with 17 significant digits. A sample the
 * controller refuses (t, q or dq not finite: arm_step returns 0; a finite but absurd one whose torque or estimates
 * would not be finite or exceed ARM_TORQUE_BOUND: it returns 3; either way it leaves its state) is written as nan
 * torques, as tvadapt's loop logs it; the next sample goes on from the state before it. */
#include <math.h>
#include <stdio.h>

#include "arm.h"

int main(int argc, char **argv) {
    arm_state st; /* the controller's whole state: the caller's, here on the stack */
    double row[1 + 2 * ARM_N_JOINTS], tau[ARM_N_JOINTS];
    FILE *in;
    long line = 0;
    int i;
    if (argc != 2) {
        fprintf(stderr, "usage: %s MEASUREMENTS (lines of: t q[0..%d] dq[0..%d])\n", argv[0], ARM_N_JOINTS - 1, ARM_N_JOINTS - 1);
        return 2;
    }
    in = fopen(argv[1], "r");
    if (in == NULL) {
        perror(argv[1]);
        return 2;
    }
    arm_init(&st);
    for (;;) {
        int got = 0;
        for (i = 0; i < 1 + 2 * ARM_N_JOINTS; i++) got += fscanf(in, "%lf", &row[i]) == 1;
        if (got == 0 && feof(in)) break;
        line++;
        if (got != 1 + 2 * ARM_N_JOINTS) {
            fprintf(stderr, "%s: line %ld: needs %d numbers (t, q, dq)\n", argv[1], line, 1 + 2 * ARM_N_JOINTS);
            fclose(in);
            return 1;
        }
        if (arm_step(&st, row[0], row + 1, row + 1 + ARM_N_JOINTS, tau) != 1)
            for (i = 0; i < ARM_N_JOINTS; i++) tau[i] = NAN;
        for (i = 0; i < ARM_N_JOINTS; i++) printf(i ? " %.17g" : "%.17g", tau[i]);
        printf("\n");
    }
    fclose(in);
    return 0;
}
