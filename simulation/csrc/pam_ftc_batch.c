/* Campaign kernel: the closed loops of n scenarios over a block of samples, in C.
 *
 * Per sample k and scenario i: the generated pam_ftc_step (the firmware API, unchanged) computes v
 * from x(t_k) and the reference; v is held while `substeps` classical RK4 steps integrate the plant,
 * whose right-hand side pam_ftc_plant_x2dot is generated from the derivation's eq (7) by
 * codegen.emit.function_source (inputs x1, x2, u, a_sin, a_sgn; output x2_dot). The faults enter
 * through u = rho v + phi (eq 6), with rho and phi precomputed by Python at every stage time.
 * Not generated: the integration loop and the metric accumulators. */
#include "pam_ftc.h"

#include <math.h>
#include <stddef.h>

void pam_ftc_plant_x2dot(const double *in, double *out);

/* Metrics per scenario (acc[i*ACC + j]): sum of e1^2 over the window, max |e1| over the window,
 * max |s| over the window, max |v| over the run. */
#define ACC 4

int pam_ftc_sim_block(size_t n, size_t samples, size_t substeps, double ts, size_t k0, size_t k_window,
                      const pam_ftc_gains *g, pam_ftc_state *st, double *x, int *alive, double *acc,
                      const double *ref, const double *rho, const double *phi, const double *dist);

static double x2dot(double x1, double x2, double u, const double *d)
{
    double in[5], out[1];
    in[0] = x1;
    in[1] = x2;
    in[2] = u;
    in[3] = d[0];
    in[4] = d[1];
    pam_ftc_plant_x2dot(in, out);
    return out[0];
}

/* ref: samples x 3 x n (yd, yd_dot, yd_ddot); rho, phi: samples x substeps x 3 x n (at t0, t0 + h/2,
 * t0 + h of each RK4 step); dist: n x 2 (a_sin, a_sgn); x: n x 2. Returns the number of live scenarios. */
int pam_ftc_sim_block(size_t n, size_t samples, size_t substeps, double ts, size_t k0, size_t k_window,
                      const pam_ftc_gains *g, pam_ftc_state *st, double *x, int *alive, double *acc,
                      const double *ref, const double *rho, const double *phi, const double *dist)
{
    const double h = ts / (double)substeps;
    size_t k, i, j;
    int live = 0;
    for (k = 0; k < samples; ++k) {
        const double *rk = ref + k * 3 * n;
        for (i = 0; i < n; ++i) {
            pam_ftc_input in;
            pam_ftc_output out;
            double *xi = x + 2 * i, *ai = acc + ACC * i;
            double e1, x1, x2;
            if (!alive[i]) {
                continue;
            }
            in.x1 = xi[0];
            in.x2 = xi[1];
            in.yd = rk[i];
            in.yd_dot = rk[n + i];
            in.yd_ddot = rk[2 * n + i];
            if (pam_ftc_step(&st[i], g, &in, &out) != PAM_FTC_OK || !(fabs(xi[0]) < 1e3)) {
                alive[i] = 0;
                continue;
            }
            e1 = xi[0] - in.yd;
            if (fabs(out.v) > ai[3]) {
                ai[3] = fabs(out.v);
            }
            if (k0 + k >= k_window) {
                ai[0] += e1 * e1;
                if (fabs(e1) > ai[1]) {
                    ai[1] = fabs(e1);
                }
                if (fabs(out.s) > ai[2]) {
                    ai[2] = fabs(out.s);
                }
            }
            x1 = xi[0];
            x2 = xi[1];
            for (j = 0; j < substeps; ++j) {
                const size_t base = ((k * substeps + j) * 3) * n + i;
                const double u0 = rho[base] * out.v + phi[base];
                const double um = rho[base + n] * out.v + phi[base + n];
                const double u1 = rho[base + 2 * n] * out.v + phi[base + 2 * n];
                const double *d = dist + 2 * i;
                double a1 = x2, b1 = x2dot(x1, x2, u0, d);
                double a2 = x2 + h / 2 * b1, b2 = x2dot(x1 + h / 2 * a1, a2, um, d);
                double a3 = x2 + h / 2 * b2, b3 = x2dot(x1 + h / 2 * a2, a3, um, d);
                double a4 = x2 + h * b3, b4 = x2dot(x1 + h * a3, a4, u1, d);
                x1 += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
                x2 += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
            }
            xi[0] = x1;
            xi[1] = x2;
        }
    }
    for (i = 0; i < n; ++i) {
        live += alive[i] != 0;
    }
    return live;
}
