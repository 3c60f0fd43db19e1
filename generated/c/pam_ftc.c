/*
 * pam_ftc.c -- GENERATED FILE, DO NOT EDIT. Regenerate with `make regenerate`.
 *
 * Generator: pam-ftc codegen 0.1.0, template pam_ftc.c.j2; CasADi 3.8.2
 * Params:    paper.toml, SHA-256 77c4aa8b4960ed17bb3df582438a5d71ad053291cbed32025fa7cb37c072ad0f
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

/* The numeric core: CasADi's instruction list of the step (85 instructions, each value
 * computed once), printed in double precision: everything that does not need tanh first, then
 * tanh and v. Reads the estimates at the start of the sample; checks nothing (pam_ftc_step does). */
static void pam_ftc_core(const pam_ftc_input *in, const pam_ftc_state *st,
                         const pam_ftc_gains *g, pam_ftc_real res[PAM_FTC_N_RES])
{
    pam_ftc_real tanh_arg;
    const pam_ftc_real w0 = st->p_hat[2];
    const pam_ftc_real w1 = in->x2;
    const pam_ftc_real w2 = in->yd_dot;
    const pam_ftc_real w3 = w1 - w2;
    const pam_ftc_real w4 = st->p_hat[0];
    const pam_ftc_real w5 = w3*w4;
    const pam_ftc_real w6 = w0 + w5;
    const pam_ftc_real w7 = st->p_hat[1];
    const pam_ftc_real w8 = in->x1;
    const pam_ftc_real w9 = w7*w8;
    const pam_ftc_real w10 = w6 + w9;
    const pam_ftc_real w11 = g->lambda_s;
    const pam_ftc_real w12 = in->yd;
    const pam_ftc_real w13 = w8 - w12;
    const pam_ftc_real w14 = w11*w13;
    const pam_ftc_real w15 = w3 + w14;
    const pam_ftc_real w16 = g->gamma0;
    const pam_ftc_real w17 = w15*w16;
    const pam_ftc_real w18 = w10 + w17;
    const pam_ftc_real w19 = st->g_hat[0];
    const pam_ftc_real w20 = w8*w8;
    const pam_ftc_real w21 = w1*w1;
    const pam_ftc_real w22 = w20 + w21;
    const pam_ftc_real w23 = sqrt(w22);
    const pam_ftc_real w24 = st->g_hat[1];
    const pam_ftc_real w25 = w23*w24;
    const pam_ftc_real w26 = w19 + w25;
    const pam_ftc_real w27 = st->g_hat[2];
    const pam_ftc_real w28 = w22*w27;
    const pam_ftc_real w29 = w26 + w28;
    const pam_ftc_real w30 = st->g_hat[3];
    const pam_ftc_real w31 = fabs(w10);
    const pam_ftc_real w32 = w30*w31;
    const pam_ftc_real w33 = w29 + w32;
    res[1] = w15;
    const pam_ftc_real w38 = 1.0;
    const pam_ftc_real w39 = g->gamma1;
    const pam_ftc_real w40 = g->ts;
    const pam_ftc_real w41 = w39*w40;
    const pam_ftc_real w42 = g->h1;
    const pam_ftc_real w43 = w41*w42;
    const pam_ftc_real w44 = w38 - w43;
    const pam_ftc_real w45 = w44*w4;
    const pam_ftc_real w46 = w41*w15;
    const pam_ftc_real w47 = w46*w3;
    const pam_ftc_real w48 = w45 + w47;
    res[2] = w48;
    const pam_ftc_real w49 = w44*w7;
    const pam_ftc_real w50 = w46*w8;
    const pam_ftc_real w51 = w49 + w50;
    res[3] = w51;
    const pam_ftc_real w52 = w44*w0;
    const pam_ftc_real w53 = w46 + w52;
    res[4] = w53;
    const pam_ftc_real w54 = g->gamma2;
    const pam_ftc_real w55 = w54*w40;
    const pam_ftc_real w56 = fabs(w15);
    const pam_ftc_real w57 = w55*w56;
    const pam_ftc_real w58 = g->h2;
    const pam_ftc_real w59 = w55*w58;
    const pam_ftc_real w60 = w38 - w59;
    const pam_ftc_real w61 = w60*w19;
    const pam_ftc_real w62 = w57 + w61;
    res[5] = w62;
    const pam_ftc_real w63 = w60*w24;
    const pam_ftc_real w64 = w57*w23;
    const pam_ftc_real w65 = w63 + w64;
    res[6] = w65;
    const pam_ftc_real w66 = w60*w27;
    const pam_ftc_real w67 = w57*w22;
    const pam_ftc_real w68 = w66 + w67;
    res[7] = w68;
    const pam_ftc_real w69 = w60*w30;
    const pam_ftc_real w70 = w57*w31;
    const pam_ftc_real w71 = w69 + w70;
    res[8] = w71;
    const pam_ftc_real w72 = w33*w15;
    const pam_ftc_real w73 = g->eps_v;
    const pam_ftc_real w74 = w72/w73;
    tanh_arg = w74;
    const pam_ftc_real w34 = tanh(tanh_arg);
    const pam_ftc_real w35 = w33*w34;
    const pam_ftc_real w36 = w18 + w35;
    const pam_ftc_real w37 = -w36;
    res[0] = w37;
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

/* The contract's checks in its order, for the slow path: PAM_FTC_OK if gains, inputs and estimates are valid. */
static int pam_ftc_diagnose(const pam_ftc_state *st, const pam_ftc_gains *g, const pam_ftc_input *in)
{
    int rc;
    if (!pam_ftc_gains_valid(g)) {
        rc = PAM_FTC_ERR_GAINS;
    } else if (!(isfinite(in->x1) && isfinite(in->x2) && isfinite(in->yd) && isfinite(in->yd_dot) && isfinite(in->yd_ddot))) {
        rc = PAM_FTC_ERR_INPUT;
    } else if (!(pam_ftc_all_finite(st->p_hat, PAM_FTC_N_P_HAT) && pam_ftc_all_finite(st->g_hat, PAM_FTC_N_G_HAT))) {
        rc = PAM_FTC_ERR_STATE;
    } else {
        rc = PAM_FTC_OK;
    }
    return rc;
}

/* The slow path: the ordered checks, then the whole core, every result tested before anything is committed. */
static int pam_ftc_step_checked(pam_ftc_state *st, const pam_ftc_gains *g,
                                const pam_ftc_input *in, pam_ftc_output *out)
{
    pam_ftc_real res[PAM_FTC_N_RES];
    int rc = pam_ftc_diagnose(st, g, in);
    if (rc == PAM_FTC_OK) {
        pam_ftc_core(in, st, g, res);
        if (!pam_ftc_all_finite(res, PAM_FTC_N_RES)) {
            rc = PAM_FTC_ERR_RANGE;
        } else {
            int i;
            out->v = res[PAM_FTC_RES_V];
            out->s = res[PAM_FTC_RES_S];
            for (i = 0; i < PAM_FTC_N_P_HAT; ++i) {
                st->p_hat[i] = res[PAM_FTC_RES_P_HAT_NEXT + i];
            }
            for (i = 0; i < PAM_FTC_N_G_HAT; ++i) {
                st->g_hat[i] = res[PAM_FTC_RES_G_HAT_NEXT + i];
            }
        }
    }
    if (rc != PAM_FTC_OK) {
        out->v = 0.0;
        out->s = 0.0;
    }
    return rc;
}

static pam_ftc_real pam_ftc_min(pam_ftc_real a, pam_ftc_real b)
{
    return (a < b) ? a : b;
}

/*
 * pam_ftc_step: the certified fast path (proof: codegen/certify.py), else the slow path.
 * Everything that does not need tanh is computed first, with v at tanh = +1 and -1. The sample is
 * accepted if every gain is > 0 and the sum of s, the next estimates, those two bounds of v and
 * the inputs no result depends on (yd_ddot, eps_v) is finite: that implies every
 * check of the contract passes (the other 18 inputs each reach a term of the sum through
 * + - * / sqrt |.| only, which keep inf and NaN; v lies between its two bounds). Then s and the
 * estimates are committed before tanh is called, and v after it.
 */
int pam_ftc_step(pam_ftc_state *st, const pam_ftc_gains *g,
                 const pam_ftc_input *in, pam_ftc_output *out)
{
    int rc;
    if ((st == NULL) || (g == NULL) || (in == NULL) || (out == NULL)) {
        rc = PAM_FTC_ERR_ARG;
    } else {
        pam_ftc_real res[PAM_FTC_N_RES];
        pam_ftc_real tanh_arg;
        pam_ftc_real v_hi;
        pam_ftc_real v_lo;
        pam_ftc_real gain_min;
        pam_ftc_real sum;
        /* before tanh: 80 instructions */
        const pam_ftc_real w0 = st->p_hat[2];
        const pam_ftc_real w1 = in->x2;
        const pam_ftc_real w2 = in->yd_dot;
        const pam_ftc_real w3 = w1 - w2;
        const pam_ftc_real w4 = st->p_hat[0];
        const pam_ftc_real w5 = w3*w4;
        const pam_ftc_real w6 = w0 + w5;
        const pam_ftc_real w7 = st->p_hat[1];
        const pam_ftc_real w8 = in->x1;
        const pam_ftc_real w9 = w7*w8;
        const pam_ftc_real w10 = w6 + w9;
        const pam_ftc_real w11 = g->lambda_s;
        const pam_ftc_real w12 = in->yd;
        const pam_ftc_real w13 = w8 - w12;
        const pam_ftc_real w14 = w11*w13;
        const pam_ftc_real w15 = w3 + w14;
        const pam_ftc_real w16 = g->gamma0;
        const pam_ftc_real w17 = w15*w16;
        const pam_ftc_real w18 = w10 + w17;
        const pam_ftc_real w19 = st->g_hat[0];
        const pam_ftc_real w20 = w8*w8;
        const pam_ftc_real w21 = w1*w1;
        const pam_ftc_real w22 = w20 + w21;
        const pam_ftc_real w23 = sqrt(w22);
        const pam_ftc_real w24 = st->g_hat[1];
        const pam_ftc_real w25 = w23*w24;
        const pam_ftc_real w26 = w19 + w25;
        const pam_ftc_real w27 = st->g_hat[2];
        const pam_ftc_real w28 = w22*w27;
        const pam_ftc_real w29 = w26 + w28;
        const pam_ftc_real w30 = st->g_hat[3];
        const pam_ftc_real w31 = fabs(w10);
        const pam_ftc_real w32 = w30*w31;
        const pam_ftc_real w33 = w29 + w32;
        res[1] = w15;
        const pam_ftc_real w38 = 1.0;
        const pam_ftc_real w39 = g->gamma1;
        const pam_ftc_real w40 = g->ts;
        const pam_ftc_real w41 = w39*w40;
        const pam_ftc_real w42 = g->h1;
        const pam_ftc_real w43 = w41*w42;
        const pam_ftc_real w44 = w38 - w43;
        const pam_ftc_real w45 = w44*w4;
        const pam_ftc_real w46 = w41*w15;
        const pam_ftc_real w47 = w46*w3;
        const pam_ftc_real w48 = w45 + w47;
        res[2] = w48;
        const pam_ftc_real w49 = w44*w7;
        const pam_ftc_real w50 = w46*w8;
        const pam_ftc_real w51 = w49 + w50;
        res[3] = w51;
        const pam_ftc_real w52 = w44*w0;
        const pam_ftc_real w53 = w46 + w52;
        res[4] = w53;
        const pam_ftc_real w54 = g->gamma2;
        const pam_ftc_real w55 = w54*w40;
        const pam_ftc_real w56 = fabs(w15);
        const pam_ftc_real w57 = w55*w56;
        const pam_ftc_real w58 = g->h2;
        const pam_ftc_real w59 = w55*w58;
        const pam_ftc_real w60 = w38 - w59;
        const pam_ftc_real w61 = w60*w19;
        const pam_ftc_real w62 = w57 + w61;
        res[5] = w62;
        const pam_ftc_real w63 = w60*w24;
        const pam_ftc_real w64 = w57*w23;
        const pam_ftc_real w65 = w63 + w64;
        res[6] = w65;
        const pam_ftc_real w66 = w60*w27;
        const pam_ftc_real w67 = w57*w22;
        const pam_ftc_real w68 = w66 + w67;
        res[7] = w68;
        const pam_ftc_real w69 = w60*w30;
        const pam_ftc_real w70 = w57*w31;
        const pam_ftc_real w71 = w69 + w70;
        res[8] = w71;
        const pam_ftc_real w72 = w33*w15;
        const pam_ftc_real w73 = g->eps_v;
        const pam_ftc_real w74 = w72/w73;
        tanh_arg = w74;
        /* v at tanh = +1 and at tanh = -1 */
        const pam_ftc_real w34_hi = 1.0;
        const pam_ftc_real w35_hi = w33*w34_hi;
        const pam_ftc_real w36_hi = w18 + w35_hi;
        const pam_ftc_real w37_hi = -w36_hi;
        v_hi = w37_hi;
        const pam_ftc_real w34_lo = -1.0;
        const pam_ftc_real w35_lo = w33*w34_lo;
        const pam_ftc_real w36_lo = w18 + w35_lo;
        const pam_ftc_real w37_lo = -w36_lo;
        v_lo = w37_lo;
        gain_min = pam_ftc_min(pam_ftc_min(pam_ftc_min(g->lambda_s, g->gamma0), pam_ftc_min(g->gamma1, g->gamma2)), pam_ftc_min(pam_ftc_min(g->h1, g->h2), pam_ftc_min(g->eps_v, g->ts)));
        sum = (((res[1] + res[2]) + (res[3] + res[4])) + ((res[5] + res[6]) + (res[7] + res[8]))) + ((v_hi + v_lo) + (in->yd_ddot + g->eps_v));
        if ((gain_min > 0.0) && isfinite(sum)) {
            out->s = res[PAM_FTC_RES_S];
            st->p_hat[0] = res[PAM_FTC_RES_P_HAT_NEXT];
            st->p_hat[1] = res[PAM_FTC_RES_P_HAT_NEXT + 1];
            st->p_hat[2] = res[PAM_FTC_RES_P_HAT_NEXT + 2];
            st->g_hat[0] = res[PAM_FTC_RES_G_HAT_NEXT];
            st->g_hat[1] = res[PAM_FTC_RES_G_HAT_NEXT + 1];
            st->g_hat[2] = res[PAM_FTC_RES_G_HAT_NEXT + 2];
            st->g_hat[3] = res[PAM_FTC_RES_G_HAT_NEXT + 3];
            {
                const pam_ftc_real w34 = tanh(tanh_arg);
                const pam_ftc_real w35 = w33*w34;
                const pam_ftc_real w36 = w18 + w35;
                const pam_ftc_real w37 = -w36;
                out->v = w37;
            }
            rc = PAM_FTC_OK;
        } else {
            rc = pam_ftc_step_checked(st, g, in, out);
        }
    }
    return rc;
}
