/*
 * pam_ftc.c -- GENERATED FILE, DO NOT EDIT. Regenerate with `make regenerate`.
 *
 * Generator: pam-ftc codegen 0.1.0, template pam_ftc.c.j2; CasADi 3.8.2
 * Params:    paper.toml, SHA-256 9095508b05a6055fd435756e88c4525994fa71be65fdba24f6c1734df438113b
 * Variant:   regressor "paper", discretization "euler", double precision (double)
 *
 * Robust adaptive fault-tolerant angle-tracking controller for a joint driven by two pneumatic
 * artificial muscles (Ma, Yan, Zhao, Ji), eqs (18)-(22), corrected as in
 * generated/derivation/report.md (tanh in (20); see the regressor above).
 */
#include "pam_ftc.h"

#include <math.h>
#include <stddef.h>

/* Results of the numeric core, in this order. */
#define PAM_FTC_RES_V 0  /* 1 value */
#define PAM_FTC_RES_S 1  /* 1 value */
#define PAM_FTC_RES_P_HAT_NEXT 2  /* 3 values */
#define PAM_FTC_RES_G_HAT_NEXT 5  /* 4 values */
#define PAM_FTC_N_RES 9

/* The numeric core: CasADi's instruction list of the step (94 instructions),
 * printed in double precision. Reads the estimates at the start of the sample. */
static void pam_ftc_core(const pam_ftc_input *in, const pam_ftc_state *st,
                         const pam_ftc_gains *g, pam_ftc_real res[PAM_FTC_N_RES])
{
    pam_ftc_real w0;
    pam_ftc_real w1;
    pam_ftc_real w2;
    pam_ftc_real w3;
    pam_ftc_real w4;
    pam_ftc_real w5;
    pam_ftc_real w6;
    pam_ftc_real w7;
    pam_ftc_real w8;
    pam_ftc_real w9;
    pam_ftc_real w10;
    pam_ftc_real w11;
    pam_ftc_real w12;
    pam_ftc_real w13;
    pam_ftc_real w14;
    pam_ftc_real w15;
    pam_ftc_real w16;
    pam_ftc_real w17;
    w0 = st->p_hat[2];
    w1 = st->g_hat[0];
    w2 = st->g_hat[1];
    w3 = in->x1;
    w4 = w3*w3;
    w5 = in->x2;
    w6 = w5*w5;
    w4 = w4 + w6;
    w6 = sqrt(w4);
    w7 = w2*w6;
    w7 = w1 + w7;
    w8 = st->g_hat[2];
    w9 = w8*w4;
    w7 = w7 + w9;
    w9 = st->g_hat[3];
    w10 = st->p_hat[0];
    w11 = in->yd_dot;
    w5 = w5 - w11;
    w11 = w10*w5;
    w12 = w0 + w11;
    w13 = st->p_hat[1];
    w14 = w13*w3;
    w12 = w12 + w14;
    w12 = fabs(w12);
    w15 = w9*w12;
    w7 = w7 + w15;
    w15 = g->lambda_s;
    w16 = in->yd;
    w16 = w3 - w16;
    w15 = w15*w16;
    w15 = w5 + w15;
    w16 = g->eps_v;
    w16 = w15/w16;
    w16 = w16*w7;
    w16 = tanh(w16);
    w7 = w7*w16;
    w7 = w0 + w7;
    w7 = w7 + w11;
    w7 = w7 + w14;
    w14 = g->gamma0;
    w14 = w14*w15;
    w7 = w7 + w14;
    w7 = -w7;
    res[0] = w7;
    res[1] = w15;
    w7 = 1.0;
    w14 = g->gamma1;
    w11 = g->h1;
    w11 = w14*w11;
    w16 = g->ts;
    w11 = w11*w16;
    w11 = w7 - w11;
    w10 = w10*w11;
    w17 = w14*w16;
    w5 = w17*w5;
    w5 = w5*w15;
    w10 = w10 + w5;
    res[2] = w10;
    w13 = w13*w11;
    w3 = w3*w14;
    w3 = w3*w16;
    w3 = w3*w15;
    w13 = w13 + w3;
    res[3] = w13;
    w0 = w0*w11;
    w17 = w17*w15;
    w0 = w0 + w17;
    res[4] = w0;
    w0 = g->gamma2;
    w17 = g->h2;
    w17 = w0*w17;
    w17 = w17*w16;
    w7 = w7 - w17;
    w1 = w1*w7;
    w0 = w0*w16;
    w15 = fabs(w15);
    w16 = w0*w15;
    w1 = w1 + w16;
    res[5] = w1;
    w2 = w2*w7;
    w6 = w0*w6;
    w6 = w6*w15;
    w2 = w2 + w6;
    res[6] = w2;
    w8 = w8*w7;
    w4 = w0*w4;
    w4 = w4*w15;
    w8 = w8 + w4;
    res[7] = w8;
    w9 = w9*w7;
    w0 = w0*w12;
    w0 = w0*w15;
    w9 = w9 + w0;
    res[8] = w9;
}

void pam_ftc_gains_default(pam_ftc_gains *g)
{
    if (g != NULL) {
        g->lambda_s = 2.0;
        g->gamma0 = 10.0;
        g->gamma1 = 5.0;
        g->gamma2 = 5.0;
        g->h1 = 2.0;
        g->h2 = 2.0;
        g->eps_v = 0.1;
        g->ts = 0.001;
    }
}

static int pam_ftc_gains_valid(const pam_ftc_gains *g)
{
    return isfinite(g->lambda_s) && (g->lambda_s > 0.0)
        && isfinite(g->gamma0) && (g->gamma0 > 0.0)
        && isfinite(g->gamma1) && (g->gamma1 > 0.0)
        && isfinite(g->gamma2) && (g->gamma2 > 0.0)
        && isfinite(g->h1) && (g->h1 > 0.0)
        && isfinite(g->h2) && (g->h2 > 0.0)
        && isfinite(g->eps_v) && (g->eps_v > 0.0)
        && isfinite(g->ts) && (g->ts > 0.0);
}

static int pam_ftc_all_finite(const pam_ftc_real *x, int n)
{
    int i;
    int ok = 1;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            ok = 0;
        }
    }
    return ok;
}

int pam_ftc_init(pam_ftc_state *st, const pam_ftc_gains *g)
{
    int rc;
    if ((st == NULL) || (g == NULL)) {
        rc = PAM_FTC_ERR_ARG;
    } else if (!pam_ftc_gains_valid(g)) {
        rc = PAM_FTC_ERR_GAINS;
    } else {
        st->p_hat[0] = 0.0;
        st->p_hat[1] = 0.0;
        st->p_hat[2] = 0.0;
        st->g_hat[0] = 0.0;
        st->g_hat[1] = 0.0;
        st->g_hat[2] = 0.0;
        st->g_hat[3] = 0.0;
        rc = PAM_FTC_OK;
    }
    return rc;
}

/* Fast acceptance: every gain > 0 and the sum of every gain, input, estimate and result finite. A NaN
 * or an infinity anywhere makes the sum non-finite (inf + x = inf, inf - inf = NaN), so this accepts
 * exactly a subset of what the ordered checks in pam_ftc_step accept; finite values whose sum
 * overflows only take the slow path, which then decides. */
static int pam_ftc_fast_ok(const pam_ftc_gains *g, const pam_ftc_input *in, const pam_ftc_state *st,
                           const pam_ftc_real res[PAM_FTC_N_RES])
{
    pam_ftc_real sum = g->lambda_s + g->gamma0 + g->gamma1 + g->gamma2 + g->h1 + g->h2 + g->eps_v + g->ts;
    sum = sum + in->x1 + in->x2 + in->yd + in->yd_dot + in->yd_ddot;
    sum = sum + st->p_hat[0] + st->p_hat[1] + st->p_hat[2];
    sum = sum + st->g_hat[0] + st->g_hat[1] + st->g_hat[2] + st->g_hat[3];
    sum = sum + res[0] + res[1] + res[2] + res[3] + res[4] + res[5] + res[6] + res[7] + res[8];
    return (g->lambda_s > 0.0) && (g->gamma0 > 0.0) && (g->gamma1 > 0.0) && (g->gamma2 > 0.0) && (g->h1 > 0.0) && (g->h2 > 0.0) && (g->eps_v > 0.0) && (g->ts > 0.0) && isfinite(sum);
}

int pam_ftc_step(pam_ftc_state *st, const pam_ftc_gains *g,
                 const pam_ftc_input *in, pam_ftc_output *out)
{
    pam_ftc_real res[PAM_FTC_N_RES];
    int rc;
    if ((st == NULL) || (g == NULL) || (in == NULL) || (out == NULL)) {
        rc = PAM_FTC_ERR_ARG;
    } else {
        /* compute first (pure arithmetic on the caller's values), then accept or diagnose */
        pam_ftc_core(in, st, g, res);
        if (pam_ftc_fast_ok(g, in, st, res) != 0) {
            rc = PAM_FTC_OK;
        } else if (!pam_ftc_gains_valid(g)) {
            rc = PAM_FTC_ERR_GAINS;
        } else if (!(isfinite(in->x1) && isfinite(in->x2) && isfinite(in->yd) && isfinite(in->yd_dot) && isfinite(in->yd_ddot))) {
            rc = PAM_FTC_ERR_INPUT;
        } else if (!(pam_ftc_all_finite(st->p_hat, PAM_FTC_N_P_HAT) && pam_ftc_all_finite(st->g_hat, PAM_FTC_N_G_HAT))) {
            rc = PAM_FTC_ERR_STATE;
        } else if (!pam_ftc_all_finite(res, PAM_FTC_N_RES)) {
            rc = PAM_FTC_ERR_RANGE;
        } else {
            rc = PAM_FTC_OK;
        }
        if (rc == PAM_FTC_OK) {
            int i;
            out->v = res[PAM_FTC_RES_V];
            out->s = res[PAM_FTC_RES_S];
            for (i = 0; i < PAM_FTC_N_P_HAT; ++i) {
                st->p_hat[i] = res[PAM_FTC_RES_P_HAT_NEXT + i];
            }
            for (i = 0; i < PAM_FTC_N_G_HAT; ++i) {
                st->g_hat[i] = res[PAM_FTC_RES_G_HAT_NEXT + i];
            }
        } else {
            out->v = 0.0;
            out->s = 0.0;
        }
    }
    return rc;
}
