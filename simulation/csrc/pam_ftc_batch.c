/* Campaign kernel: the closed loops of n scenarios over a block of samples, in C.
 *
 * Per sample k and scenario i: the generated pam_ftc_step (the firmware API, unchanged) computes v
 * from x(t_k) and the reference, with the gains set once per call by pam_ftc_set_gains and scenario
 * i's estimates est[7*i .. 7*i + 6] (p_hat, then G_hat) copied in and out; v is held while `substeps` classical RK4 steps integrate the plant,
 * whose right-hand side pam_ftc_plant_x2dot is generated from the derivation's eq (7) by
 * codegen.emit.function_source (inputs x1, x2, u, a_sin, a_sgn; output x2_dot). The faults enter
 * through u = rho v + phi (eq 6), with rho and phi precomputed by Python at every stage time.
 * v is the step's output, i.e. after the valve limit when the generated file saturates.
 * Not generated: the integration loop and the metric accumulators. */
#include "pam_ftc.h"

#include <math.h>
#include <stddef.h>

void pam_ftc_plant_x2dot(const double *in, double *out);

/* Metrics per scenario (acc[i*ACC + j]), carried across blocks:
 *   0 sum of e1^2 over the window       4 chattering samples over the run (see chatter())
 *   1 max |e1| over the window          5 saturated samples over the run: |v| >= v_max
 *   2 max |s| over the window           6 the previous sample's v
 *   3 max |v| over the run              7 0: no previous v, 1: previous v, 2: ... and it reversed */
#define ACC 8

int pam_ftc_sim_block(size_t n, size_t samples, size_t substeps, double ts, size_t k0, size_t k_window,
                      double v_max, double jump, const pam_ftc_gains *g, double *est, double *x,
                      int *alive, double *acc, const double *ref, const double *rho, const double *phi,
                      const double *dist);

static int sgn(double v)
{
    return (v > 0) - (v < 0);
}

/* simulation.metrics.chattering, one sample at a time: v_{k-1} -> v_k reverses when the signs differ
 * and |v_k - v_{k-1}| > jump; sample k counts when this reversal follows a reversal v_{k-2} -> v_{k-1}
 * (the metric's index is k - 2, the first of the three alternating samples). */
static void chatter(double *a, double v, double jump)
{
    if (a[7] > 0) {
        const int rev = sgn(v) != sgn(a[6]) && fabs(v - a[6]) > jump;
        if (rev && a[7] > 1) {
            a[4] += 1;
        }
        a[7] = rev ? 2 : 1;
    } else {
        a[7] = 1;
    }
    a[6] = v;
}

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
 * t0 + h of each RK4 step); dist: n x 2 (a_sin, a_sgn); x: n x 2; v_max: the generated file's
 * PAM_FTC_V_MAX (HUGE_VAL when it does not saturate); jump: the chattering metric's jump, V.
 * Returns the number of live scenarios, or -1 if pam_ftc_set_gains refuses *g. */
int pam_ftc_sim_block(size_t n, size_t samples, size_t substeps, double ts, size_t k0, size_t k_window,
                      double v_max, double jump, const pam_ftc_gains *g, double *est, double *x,
                      int *alive, double *acc, const double *ref, const double *rho, const double *phi,
                      const double *dist)
{
    const double h = ts / (double)substeps;
    size_t k, i, j;
    int live = 0;
    pam_ftc_state st;
    if (pam_ftc_set_gains(&st, g) != PAM_FTC_OK) {
        return -1;
    }
    for (k = 0; k < samples; ++k) {
        const double *rk = ref + k * 3 * n;
        for (i = 0; i < n; ++i) {
            pam_ftc_input in;
            pam_ftc_output out;
            double *xi = x + 2 * i, *ai = acc + ACC * i, *ei = est + 7 * i;
            double e1, x1, x2;
            int rc;
            if (!alive[i]) {
                continue;
            }
            for (j = 0; j < 3; ++j) {
                st.p_hat[j] = ei[j];
            }
            for (j = 0; j < 4; ++j) {
                st.g_hat[j] = ei[3 + j];
            }
            in.x1 = xi[0];
            in.x2 = xi[1];
            in.yd = rk[i];
            in.yd_dot = rk[n + i];
            in.yd_ddot = rk[2 * n + i];
            rc = pam_ftc_step(&st, &in, &out);
            if (rc != PAM_FTC_OK || !(fabs(xi[0]) < 1e3)) {
                alive[i] = 0;
                continue;
            }
            for (j = 0; j < 3; ++j) {
                ei[j] = st.p_hat[j];
            }
            for (j = 0; j < 4; ++j) {
                ei[3 + j] = st.g_hat[j];
            }
            e1 = xi[0] - in.yd;
            if (fabs(out.v) > ai[3]) {
                ai[3] = fabs(out.v);
            }
            if (fabs(out.v) >= v_max) {
                ai[5] += 1;
            }
            chatter(ai, out.v, jump);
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
