/*
 * sil_loop.c -- the SIL loop of simulation/sil.py written in C (python -m bench, closed_loop).
 *
 * At t_k = k*ts: the generated pam_ftc_step (generated/c) reads x(t_k) and the reference
 * yd = A cos(w t), yd_dot = -A w sin(w t), yd_ddot = -A w^2 cos(w t) at t_k; v_k is held while
 * bench_plant (CasADi C of codegen.functions.plant_sample_step: RK4 substeps, zero-order hold)
 * carries the plant to t_k + ts. The same arithmetic as run_sil, without the Python around it.
 *
 * Usage: sil_loop N TS A W X1_0 X2_0 REPEATS OUT
 *   runs the N-step loop REPEATS times from pam_ftc_init (the params file's gains, set once),
 *   prints "seconds t1 t2 ..." (each repeat timed with CLOCK_MONOTONIC) and "x_final x1 x2";
 *   OUT gets N x (x1, x2, v) of the first repeat.
 */
#define _POSIX_C_SOURCE 199309L

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "bench_plant.h"
#include "pam_ftc.h"

int main(int argc, char **argv)
{
    long n, k;
    int repeats, r;
    double ts, A, w, x0[2], *traj;
    casadi_int n_arg, n_res, n_iw, n_w;
    casadi_int *iw;
    casadi_real *work;
    FILE *f;
    if (argc != 9) {
        fprintf(stderr, "usage: %s N TS A W X1_0 X2_0 REPEATS OUT\n", argv[0]);
        return 2;
    }
    n = atol(argv[1]);
    ts = strtod(argv[2], NULL);
    A = strtod(argv[3], NULL);
    w = strtod(argv[4], NULL);
    x0[0] = strtod(argv[5], NULL);
    x0[1] = strtod(argv[6], NULL);
    repeats = atoi(argv[7]);
    traj = malloc(sizeof(double) * 3 * (size_t)(n > 0 ? n : 1));
    bench_plant_work(&n_arg, &n_res, &n_iw, &n_w);
    iw = malloc(sizeof(casadi_int) * (size_t)(n_iw + 1));
    work = malloc(sizeof(casadi_real) * (size_t)(n_w + 1));
    if (traj == NULL || iw == NULL || work == NULL || n_arg > 3 || n_res > 1) {
        return 3;
    }
    printf("seconds");
    for (r = 0; r < repeats; ++r) {
        pam_ftc_gains g;
        pam_ftc_state st;
        pam_ftc_input in;
        pam_ftc_output out;
        double x[2], xn[2], t;
        const casadi_real *arg[3];
        casadi_real *res[1];
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        pam_ftc_gains_default(&g);
        if (pam_ftc_init(&st, &g) != PAM_FTC_OK) {
            return 4;
        }
        x[0] = x0[0];
        x[1] = x0[1];
        arg[0] = &t;
        arg[1] = x;
        arg[2] = &out.v;
        res[0] = xn;
        for (k = 0; k < n; ++k) {
            t = (double)k * ts;
            in.x1 = x[0];
            in.x2 = x[1];
            in.yd = A * cos(w * t);
            in.yd_dot = -A * w * sin(w * t);
            in.yd_ddot = -A * w * w * cos(w * t);
            if (pam_ftc_step(&st, &in, &out) != PAM_FTC_OK) {
                fprintf(stderr, "pam_ftc_step failed at k = %ld\n", k);
                return 5;
            }
            if (r == 0) {
                traj[3 * k] = x[0];
                traj[3 * k + 1] = x[1];
                traj[3 * k + 2] = out.v;
            }
            bench_plant(arg, res, iw, work, 0);
            x[0] = xn[0];
            x[1] = xn[1];
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        printf(" %.9f", (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
        if (r == repeats - 1) {
            printf("\nx_final %.17g %.17g\n", x[0], x[1]);
        }
    }
    f = fopen(argv[8], "wb");
    if (f == NULL || fwrite(traj, sizeof(double) * 3, (size_t)n, f) != (size_t)n) {
        return 6;
    }
    fclose(f);
    return 0;
}
