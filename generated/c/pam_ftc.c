/*
 * pam_ftc.c -- GENERATED FILE, DO NOT EDIT. Regenerate with `make regenerate`.
 *
 * Build with -ffp-contract=off (GCC, Clang). GCC's GNU C default fuses a*b + c into FMAs where the
 * target has them and changes the bits (README: by how much). -std, -O, the float ABI and
 * -ffreestanding do not change them; -ffast-math and x87 excess precision would.
 *
 * Generator: pam-ftc codegen 0.1.0, template pam_ftc.c.j2; CasADi 3.8.2
 * Params:    paper.toml, SHA-256 9cf111c2594f9e5d13a4f01332d02fc58595498ce42be8b5908ff228828c5a90
 * Variant:   regressor "paper", discretization "euler", double precision (double)
 *
 * Robust adaptive fault-tolerant angle-tracking controller for a joint driven by two pneumatic
 * artificial muscles (Ma, Yan, Zhao, Ji), eqs (18)-(22), corrected as in
 * generated/derivation/report.md (tanh in (20); see the regressor above).
 */
#include "pam_ftc.h"

#include <math.h>
#include <stddef.h>

/* A conversion that C++ (-Wold-style-cast) and C (-Wconversion) both accept without a warning. */
#ifndef PAM_FTC_CAST
#ifdef __cplusplus
#define PAM_FTC_CAST(T, x) (static_cast<T>(x))
#else
#define PAM_FTC_CAST(T, x) ((T)(x))
#endif
#endif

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

/* Validate the gains, then compute the coefficients k[] the step reads: the 15 instructions of the
 * step that depend on the gains alone, evaluated here once instead of every sample (same operations, same
 * bits). The header lists k[]. */
int pam_ftc_set_gains(pam_ftc_state *st, const pam_ftc_gains *g)
{
    int rc;
    if ((st == NULL) || (g == NULL)) {
        rc = PAM_FTC_ERR_ARG;
    } else if (!pam_ftc_gains_valid(g)) {
        rc = PAM_FTC_ERR_GAINS;
    } else {
        const pam_ftc_real w11 = g->lambda_s;
        const pam_ftc_real w16 = g->gamma0;
        const pam_ftc_real w38 = 1.0;
        const pam_ftc_real w39 = g->gamma1;
        const pam_ftc_real w40 = g->ts;
        const pam_ftc_real w41 = w39*w40;
        const pam_ftc_real w42 = g->h1;
        const pam_ftc_real w43 = w41*w42;
        const pam_ftc_real w44 = w38 - w43;
        const pam_ftc_real w54 = g->gamma2;
        const pam_ftc_real w55 = w54*w40;
        const pam_ftc_real w58 = g->h2;
        const pam_ftc_real w59 = w55*w58;
        const pam_ftc_real w60 = w38 - w59;
        const pam_ftc_real w73 = g->eps_v;
        st->k[0] = w11;
        st->k[1] = w16;
        st->k[2] = w41;
        st->k[3] = w44;
        st->k[4] = w55;
        st->k[5] = w60;
        st->k[6] = w73;
        st->ready = PAM_FTC_READY;
        rc = PAM_FTC_OK;
    }
    return rc;
}

int pam_ftc_init(pam_ftc_state *st, const pam_ftc_gains *g)
{
    int rc = pam_ftc_set_gains(st, g);
    if (rc == PAM_FTC_OK) {
        st->p_hat[0] = 0.0;
        st->p_hat[1] = 0.0;
        st->p_hat[2] = 0.0;
        st->g_hat[0] = 0.0;
        st->g_hat[1] = 0.0;
        st->g_hat[2] = 0.0;
        st->g_hat[3] = 0.0;
    }
    return rc;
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

/* The slow path's verdict on a sample the step refused: the contract's first failing check. */
static int pam_ftc_diagnose(const pam_ftc_state *st, const pam_ftc_input *in)
{
    int rc;
    if (!(isfinite(in->x1) && isfinite(in->x2) && isfinite(in->yd) && isfinite(in->yd_dot) && isfinite(in->yd_ddot))) {
        rc = PAM_FTC_ERR_INPUT;
    } else if (!(pam_ftc_all_finite(st->p_hat, PAM_FTC_N_P_HAT) && pam_ftc_all_finite(st->g_hat, PAM_FTC_N_G_HAT))) {
        rc = PAM_FTC_ERR_STATE;
    } else {
        rc = PAM_FTC_ERR_RANGE;
    }
    return rc;
}

/* What tail[] holds after pam_ftc_tail. */
#define PAM_FTC_TAIL_V 0
#define PAM_FTC_N_TAIL 1

/* tanh and the instructions after it: v from tanh's argument w74 and the
 * values before tanh that they read (called by the fast path and by the slow path). */
static void pam_ftc_tail(pam_ftc_real w74, pam_ftc_real w33, pam_ftc_real w18, pam_ftc_real tail[PAM_FTC_N_TAIL])
{
    const pam_ftc_real w34 = tanh(w74);
    const pam_ftc_real w35 = w33*w34;
    const pam_ftc_real w36 = w18 + w35;
    const pam_ftc_real w37 = -w36;
    tail[PAM_FTC_TAIL_V] = w37;
}

/* The slow path is out of line, so that the fast path keeps nothing alive for it. */
#if defined(__GNUC__)
#define PAM_FTC_COLD __attribute__((noinline, cold))
#else
#define PAM_FTC_COLD
#endif
#define PAM_FTC_N_SLOW 12

/* The slow path: a sample whose fast test (a sum) was not finite. r[] holds the step's values
 * (w15, w48, w51, w53, w62, w65, w68, w71, w72, w74, w33, w18). It accepts the sample if every
 * value the test sums is finite one by one (the sum may just have overflowed), deciding v from tanh
 * itself rather than from its bounds; otherwise it writes v = s = 0 and the contract's code. */
static PAM_FTC_COLD int pam_ftc_slow(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out,
                                     const pam_ftc_real r[PAM_FTC_N_SLOW])
{
    int rc = PAM_FTC_ERR_RANGE;
    pam_ftc_real tail[PAM_FTC_N_TAIL];
    if (isfinite(r[0]) && isfinite(r[1]) && isfinite(r[2]) && isfinite(r[3]) && isfinite(r[4]) && isfinite(r[5]) && isfinite(r[6]) && isfinite(r[7]) && isfinite(in->yd_ddot) && isfinite(r[8]) && !isnan(r[9])) {
        pam_ftc_tail(r[9], r[10], r[11], tail);
        if (isfinite(tail[PAM_FTC_TAIL_V]) != 0) {
            out->s = r[0];
            st->p_hat[0] = r[1];
            st->p_hat[1] = r[2];
            st->p_hat[2] = r[3];
            st->g_hat[0] = r[4];
            st->g_hat[1] = r[5];
            st->g_hat[2] = r[6];
            st->g_hat[3] = r[7];
            out->v = tail[PAM_FTC_TAIL_V];
            rc = PAM_FTC_OK;
        }
    }
    if (rc != PAM_FTC_OK) {
        rc = pam_ftc_diagnose(st, in);
        out->v = 0.0;
        out->s = 0.0;
    }
    return rc;
}

/*
 * pam_ftc_step: CasADi's instruction list of the step (85 instructions, each value computed
 * once; 15 of them, on the gains alone, live in pam_ftc_set_gains), each statement printed once.
 * Everything that does not need tanh is computed first, with v at tanh = +1 and -1. The sample is
 * accepted at once if the sum of s, the next estimates, those two bounds of v, the inputs no result
 * depends on (yd_ddot), tanh's dividend s*G_hat^T w and its argument is finite
 * (proof: codegen/certify.py; the other 18 inputs and the estimates each reach a term through
 * + - * / sqrt |.| only, which keep inf and NaN; v lies between its two bounds). Then s and the
 * estimates are committed before tanh is called, and v after it. Any other sample goes to pam_ftc_slow.
 * tanh's dividend is in the test so that its overflow (huge eps_v with huge s*G_hat^T w) is
 * PAM_FTC_ERR_RANGE, not a tanh of +-inf; its argument, so that a k[] set_gains never wrote cannot
 * make it NaN.
 */
int pam_ftc_step(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
{
    int rc;
    if ((st == NULL) || (in == NULL) || (out == NULL)) {
        rc = PAM_FTC_ERR_ARG;
    } else if (st->ready != PAM_FTC_READY) {
        out->v = 0.0;
        out->s = 0.0;
        rc = PAM_FTC_ERR_GAINS;
    } else {
        /* before tanh: 63 statements */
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
        const pam_ftc_real w11 = st->k[0];
        const pam_ftc_real w12 = in->yd;
        const pam_ftc_real w13 = w8 - w12;
        const pam_ftc_real w14 = w11*w13;
        const pam_ftc_real w15 = w3 + w14;
        const pam_ftc_real w16 = st->k[1];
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
        const pam_ftc_real w41 = st->k[2];
        const pam_ftc_real w44 = st->k[3];
        const pam_ftc_real w45 = w44*w4;
        const pam_ftc_real w46 = w41*w15;
        const pam_ftc_real w47 = w46*w3;
        const pam_ftc_real w48 = w45 + w47;
        const pam_ftc_real w49 = w44*w7;
        const pam_ftc_real w50 = w46*w8;
        const pam_ftc_real w51 = w49 + w50;
        const pam_ftc_real w52 = w44*w0;
        const pam_ftc_real w53 = w46 + w52;
        const pam_ftc_real w55 = st->k[4];
        const pam_ftc_real w56 = fabs(w15);
        const pam_ftc_real w57 = w55*w56;
        const pam_ftc_real w60 = st->k[5];
        const pam_ftc_real w61 = w60*w19;
        const pam_ftc_real w62 = w57 + w61;
        const pam_ftc_real w63 = w60*w24;
        const pam_ftc_real w64 = w57*w23;
        const pam_ftc_real w65 = w63 + w64;
        const pam_ftc_real w66 = w60*w27;
        const pam_ftc_real w67 = w57*w22;
        const pam_ftc_real w68 = w66 + w67;
        const pam_ftc_real w69 = w60*w30;
        const pam_ftc_real w70 = w57*w31;
        const pam_ftc_real w71 = w69 + w70;
        const pam_ftc_real w72 = w33*w15;
        const pam_ftc_real w73 = st->k[6];
        const pam_ftc_real w74 = w72/w73;
        /* v at tanh = +1 and at tanh = -1 */
        const pam_ftc_real w34_hi = 1.0;
        const pam_ftc_real w35_hi = w33*w34_hi;
        const pam_ftc_real w36_hi = w18 + w35_hi;
        const pam_ftc_real w37_hi = -w36_hi;
        const pam_ftc_real w34_lo = -1.0;
        const pam_ftc_real w35_lo = w33*w34_lo;
        const pam_ftc_real w36_lo = w18 + w35_lo;
        const pam_ftc_real w37_lo = -w36_lo;
        const pam_ftc_real sum = (((w15 + w48) + (w51 + w53)) + ((w62 + w65) + (w68 + w71))) + (((w37_hi + w37_lo) + (in->yd_ddot + w72)) + w74);
        if (isfinite(sum) != 0) {
            pam_ftc_real tail[PAM_FTC_N_TAIL];
            out->s = w15;
            st->p_hat[0] = w48;
            st->p_hat[1] = w51;
            st->p_hat[2] = w53;
            st->g_hat[0] = w62;
            st->g_hat[1] = w65;
            st->g_hat[2] = w68;
            st->g_hat[3] = w71;
            pam_ftc_tail(w74, w33, w18, tail);
            out->v = tail[PAM_FTC_TAIL_V];
            rc = PAM_FTC_OK;
        } else {
            const pam_ftc_real r[PAM_FTC_N_SLOW] = {w15, w48, w51, w53, w62, w65, w68, w71, w72, w74, w33, w18};
            rc = pam_ftc_slow(st, in, out, r);
        }
    }
    return rc;
}

/* x limited to the valve's physical range [PAM_FTC_U_L_MIN, PAM_FTC_U_L_MAX] by comparisons alone (no
 * libm): a limited value is exactly the bound. x is never NaN here (u0 +- c_u*v of a finite v). */
static pam_ftc_real pam_ftc_valve_limit(pam_ftc_real x)
{
    return (x < PAM_FTC_U_L_MIN) ? PAM_FTC_U_L_MIN : ((x > PAM_FTC_U_L_MAX) ? PAM_FTC_U_L_MAX : x);
}

/* Eqs (2)-(3): muscle 1's valve gets u0 + c_u*v, muscle 2's u0 - c_u*v, each limited to the valve's range. */
int pam_ftc_valve_voltages(const pam_ftc_output *out, pam_ftc_real *u_l1, pam_ftc_real *u_l2)
{
    int rc;
    if ((out == NULL) || (u_l1 == NULL) || (u_l2 == NULL)) {
        rc = PAM_FTC_ERR_ARG;
    } else if (isfinite(out->v) == 0) {
        rc = PAM_FTC_ERR_INPUT;
    } else {
        const pam_ftc_real c_u_v = PAM_FTC_C_U*out->v;
        *u_l1 = pam_ftc_valve_limit(PAM_FTC_U0 + c_u_v);
        *u_l2 = pam_ftc_valve_limit(PAM_FTC_U0 - c_u_v);
        rc = PAM_FTC_OK;
    }
    return rc;
}
