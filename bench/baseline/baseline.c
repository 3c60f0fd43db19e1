/*
 * baseline.c -- hand-written reference implementation of the controller for the benchmark (bench/).
 *
 * The same job as the generated code, written as tightly as we could in portable C99, so that the
 * generated code's instruction count has something honest to be compared with. It implements the
 * contract at the top of generated/c/pam_ftc.h (regressor "paper", discretization "euler", robust
 * term "paper", no saturation) in the CMSIS-DSP manner: the gains are validated and their products
 * formed once, when they are set; the per-sample call checks only what changes every sample.
 *
 *   bl_set_gains   NULL -> PAM_FTC_ERR_ARG; a gain not finite or not > 0 -> PAM_FTC_ERR_GAINS; on
 *                  either *st is untouched. Else it stores in st->k what the step needs of the
 *                  gains (below) and marks the state ready; the estimates are kept.
 *   bl_step        the per-sample contract: NULL -> PAM_FTC_ERR_ARG (nothing written); then, in
 *                  this order, PAM_FTC_ERR_GAINS (st holds no gains set by bl_set_gains),
 *                  PAM_FTC_ERR_INPUT, PAM_FTC_ERR_STATE (an estimate not finite), PAM_FTC_ERR_RANGE
 *                  (a result not finite); on any of these *st untouched and out->v = out->s = 0.
 *                  bench checks codes, outputs and state against the generated pam_ftc_step on
 *                  some 600 invalid and edge cases (bench/records.py make_cases);
 *   bl_step_noval  the arithmetic and the commit only (no checks, always PAM_FTC_OK): the
 *                  counterpart of CasADi's and SymPy's emitted code, which validate nothing.
 *
 * The state is the generated header's pam_ftc_state (so that every harness, x86 and Cortex-M4,
 * passes the same type), but its k[] holds this file's constants in this file's order (BL_K_*)
 * and its ready word this file's mark: a state set by bl_set_gains is not ready for pam_ftc_step,
 * and the other way round.
 *
 * Precision. As is: double, against generated/c/pam_ftc.h, libm tanh (as the generated double
 * build). With -DBL_SINGLE: float, against generated/c_f32/pam_ftc.h, with bl_tanhf below (the
 * generated pam_ftc_tanhf's algorithm and constants, hence its bits), or glibc/newlib tanhf with
 * -DBL_LIBM_TANHF.
 *
 * Bits. Every product and sum is rounded in the generated code's order (its CasADi instruction
 * list: gamma1*ts, then (gamma1*ts)*h1, p_hat[2] + e2*p_hat[0] before + p_hat[1]*x1, ...), so
 * with the same tanh the outputs are bit-identical to the generated step's (bench reports it:
 * agreement.vs_generated.bitwise_identical).
 *
 * What makes it tight:
 *  1. The Euler updates are rearranged once by hand,
 *         p_i + ts*(g1*s*phi_i - h1*g1*p_i) = p_i*(1 - g1*ts*h1) + (g1*ts*s)*phi_i,
 *     with a1 = 1 - g1*ts*h1 and g1*ts formed once in bl_set_gains, so each component costs
 *     2 mul + 1 add per sample (phi_3 = 1, w_1 = 1: 1 mul + 1 add), where the literal form
 *     costs 4 mul, 1 sub, 1 add.
 *  2. After the ready test, validation is done on the results, in one test on the fast path:
 *         S - S == 0,
 *         S = s + p_hat_next[0..2] + g_hat_next[0..3] + (c + gw) + (c - gw) + yd_ddot + arg,
 *     with c = gamma0*s + p_hat^T phi and gw = G_hat^T w, so v = -(c + gw*tanh(.)). inf and NaN
 *     survive addition, so S is finite only if every term is. Given valid gains (lambda_s, gamma0
 *     finite and > 0), that implies the whole precondition: a non-finite x1, x2, yd or yd_dot
 *     makes s non-finite (s is linear in each, with a non-zero coefficient); a non-finite estimate
 *     makes its own next value non-finite (p_i*a1 + b*phi_i is inf*a1, or inf*0 = NaN, plus
 *     something); yd_ddot (unused by this regressor) is a term itself. And it implies v finite:
 *     tanh of a finite or infinite argument is in [-1, 1], so by monotone rounding
 *     fl(c + fl(gw*th)) lies between fl(c - gw) and fl(c + gw). So on the fast path the estimates
 *     and s are committed before tanh is even called, and v after it. tanh's argument
 *     arg = s*gw/eps_v is a term only for a state whose k[] was not written by bl_set_gains
 *     although it carries the ready mark (a corrupted state: eps_v = 0 gives 0/0): as in the
 *     generated step, whatever k[] holds, an OK step has finite outputs. When the test fails, the
 *     cold path bl_step_checked() runs the contract's checks in the contract's order; if all pass,
 *     either a result is non-finite (PAM_FTC_ERR_RANGE) or only a term of S overflowed, and then
 *     the results are checked one by one and committed. (Like any evaluation order, this one
 *     decides PAM_FTC_ERR_RANGE for itself right at the overflow threshold.)
 *  3. The order keeps few values live across the one library call (tanh): every XMM register is
 *     caller-saved in the x86-64 SysV ABI, so each such value costs a spill and a reload. Only c
 *     and gw have to survive it here.
 *  4. Everything is read before anything is written, so no store can force a reload.
 *  5. The cold path is a function of its own that recomputes the sample from *st and *in (they
 *     are untouched until a commit), reached by a tail call: the fast path keeps no value alive
 *     for it. Measured with gcc 12 -O2 on x86-64 (callgrind, the bench's records): the ready test
 *     first and this split took bl_step from 268 to 220 instructions per call in double and from
 *     202 to 156 in single.
 *  6. bl_tanhf (single) evaluates the small branch on x itself and sets the sign with copysignf,
 *     and tests for NaN only where both range tests have failed. With the generated
 *     pam_ftc_tanhf's formulation instead (same bits), bl_step took 166 instead of 156.5
 *     instructions on x86-64 and 149 instead of 138 on the Cortex-M4F (QEMU icount, median).
 */
#include "pam_ftc.h"

#include <float.h>
#include <math.h>
#include <stddef.h>

#ifdef BL_SINGLE
typedef float bl_real;
#define R(x) x##f
#define BL_SQRT sqrtf
#define BL_FABS fabsf
#define BL_MAX FLT_MAX
#ifdef BL_LIBM_TANHF
#define BL_TANH tanhf
#else
#define BL_TANH bl_tanhf
#endif
#else
typedef double bl_real;
#define R(x) x
#define BL_SQRT sqrt
#define BL_FABS fabs
#define BL_MAX DBL_MAX
#define BL_TANH tanh
#endif

/* What bl_set_gains stores in st->k, and the mark of a state it has set. */
#define BL_K_LAMBDA_S 0   /* lambda_s                    (9) */
#define BL_K_GAMMA0   1   /* gamma0                      (18) */
#define BL_K_G1TS     2   /* gamma1*ts                   (21), Euler */
#define BL_K_A1       3   /* 1 - (gamma1*ts)*h1          (21), Euler */
#define BL_K_G2TS     4   /* gamma2*ts                   (22), Euler */
#define BL_K_A2       5   /* 1 - (gamma2*ts)*h2          (22), Euler */
#define BL_K_EPS_V    6   /* eps_v                       (20) */
#define BL_N_K        7
#define BL_READY 0x424c5244u   /* "BLRD": not the generated PAM_FTC_READY */

/* The header of the other precision was included by mistake, or its state has too few constants:
 * refuse to compile. */
typedef char bl_precision_matches_header[(sizeof(pam_ftc_real) == sizeof(bl_real)) ? 1 : -1];
typedef char bl_state_holds_the_constants[(PAM_FTC_N_K >= BL_N_K) ? 1 : -1];

#if defined(BL_SINGLE) && !defined(BL_LIBM_TANHF)
/* tanh in float, the algorithm and constants of the generated pam_ftc_tanhf (codegen/portable_math.py):
 * odd polynomial below 0.55, 1 - 2/(e^(2|x|) + 1) with a Cody-Waite reduced Taylor exp up to 9.0625,
 * +-1 beyond; NaN in, NaN out. Written on x directly in the small branch (odd: same bits) and with
 * copysignf (a bit operation) instead of a compare-and-negate. */
static const float bl_pow2[28] = {
    1.0f, 2.0f, 4.0f, 8.0f, 16.0f, 32.0f, 64.0f, 128.0f, 256.0f, 512.0f, 1024.0f, 2048.0f, 4096.0f,
    8192.0f, 16384.0f, 32768.0f, 65536.0f, 131072.0f, 262144.0f, 524288.0f, 1048576.0f, 2097152.0f,
    4194304.0f, 8388608.0f, 16777216.0f, 33554432.0f, 67108864.0f, 134217728.0f
};

static float bl_tanhf(float x)
{
    float a = fabsf(x);
    if (a < 0.550000012f) {
        float z = x*x;
        return x + x*z*(-0.333333194f + z*(0.133326992f + z*(-0.05386509f + z*(0.0211273003f
                 + z*-0.00635658717f))));
    }
    if (a < 9.0625f) {
        float y = a + a;
        int k = (int)(y*1.44269502f + 0.5f);
        float kf = (float)k;
        float q = (y - kf*0.693145752f) - kf*1.42860677e-06f;
        float e = 1.0f + q*(1.0f + q*(0.5f + q*(0.166666672f + q*(0.0416666679f
                  + q*(0.00833333377f + q*(0.00138888892f + q*0.000198412701f))))));
        return copysignf(1.0f - 2.0f/(e*bl_pow2[k] + 1.0f), x);
    }
    return (a == a) ? copysignf(1.0f, x) : x;
}
#endif

static int bl_ok_gain(bl_real x)
{
    return x > R(0.0) && x <= BL_MAX;
}

static int bl_finite(bl_real x)
{
    return x - x == R(0.0);
}

int bl_set_gains(pam_ftc_state *st, const pam_ftc_gains *g)
{
    bl_real g1ts, g2ts;
    if (st == NULL || g == NULL) {
        return PAM_FTC_ERR_ARG;
    }
    if (!(bl_ok_gain(g->lambda_s) && bl_ok_gain(g->gamma0) && bl_ok_gain(g->gamma1)
          && bl_ok_gain(g->gamma2) && bl_ok_gain(g->h1) && bl_ok_gain(g->h2) && bl_ok_gain(g->eps_v)
          && bl_ok_gain(g->ts))) {
        return PAM_FTC_ERR_GAINS;
    }
    g1ts = g->gamma1*g->ts;
    g2ts = g->gamma2*g->ts;
    st->k[BL_K_LAMBDA_S] = g->lambda_s;
    st->k[BL_K_GAMMA0] = g->gamma0;
    st->k[BL_K_G1TS] = g1ts;
    st->k[BL_K_A1] = R(1.0) - g1ts*g->h1;
    st->k[BL_K_G2TS] = g2ts;
    st->k[BL_K_A2] = R(1.0) - g2ts*g->h2;
    st->k[BL_K_EPS_V] = g->eps_v;
    st->ready = BL_READY;
    return PAM_FTC_OK;
}

/* The contract's checks after PAM_FTC_ERR_GAINS, in its order, for the cold path only. */
static int bl_diagnose(const pam_ftc_state *st, const pam_ftc_input *in)
{
    if (!(bl_finite(in->x1) && bl_finite(in->x2) && bl_finite(in->yd) && bl_finite(in->yd_dot)
          && bl_finite(in->yd_ddot))) {
        return PAM_FTC_ERR_INPUT;
    }
    if (!(bl_finite(st->p_hat[0]) && bl_finite(st->p_hat[1]) && bl_finite(st->p_hat[2])
          && bl_finite(st->g_hat[0]) && bl_finite(st->g_hat[1]) && bl_finite(st->g_hat[2])
          && bl_finite(st->g_hat[3]))) {
        return PAM_FTC_ERR_STATE;
    }
    return PAM_FTC_ERR_RANGE;
}

/* A sample up to the tanh call: s, c = gamma0*s + p_hat^T phi, gw = G_hat^T w, and the next
 * estimates q (p_hat) and H (G_hat), none of which needs tanh; in the generated code's rounding
 * order. */
#define BL_SAMPLE()                                                                           \
    const bl_real *k = st->k;                                                                 \
    const bl_real x1 = in->x1, x2 = in->x2;                                                   \
    const bl_real e2 = x2 - in->yd_dot;                                                       \
    const bl_real s = e2 + k[BL_K_LAMBDA_S]*(x1 - in->yd);             /* (8), (9) */          \
    const bl_real p0 = st->p_hat[0], p1 = st->p_hat[1], p2 = st->p_hat[2];                    \
    const bl_real G0 = st->g_hat[0], G1 = st->g_hat[1], G2 = st->g_hat[2], G3 = st->g_hat[3]; \
    const bl_real pa = (p2 + e2*p0) + p1*x1;                           /* -v_a, (19) */        \
    const bl_real nx2 = x1*x1 + x2*x2;                                                        \
    const bl_real nx = BL_SQRT(nx2);                                                          \
    const bl_real va = BL_FABS(pa);                                                           \
    const bl_real gw = ((G0 + nx*G1) + nx2*G2) + G3*va;                /* G^T w, (17) */       \
    const bl_real c = pa + s*k[BL_K_GAMMA0];                           /* v = -(c + gw*th) */  \
    const bl_real eps = k[BL_K_EPS_V];                                                        \
    const bl_real a1 = k[BL_K_A1], b1 = k[BL_K_G1TS]*s;                /* (21), Euler */       \
    const bl_real a2 = k[BL_K_A2], b2 = k[BL_K_G2TS]*BL_FABS(s);       /* (22), Euler */       \
    const bl_real q0 = a1*p0 + b1*e2, q1 = a1*p1 + b1*x1, q2 = b1 + a1*p2;                    \
    const bl_real H0 = b2 + a2*G0, H1 = a2*G1 + b2*nx, H2 = a2*G2 + b2*nx2, H3 = a2*G3 + b2*va

/* Commit s and the next estimates (out->v is written separately, after tanh). */
#define BL_COMMIT()                                                                           \
    do {                                                                                      \
        out->s = s;                                                                           \
        st->p_hat[0] = q0; st->p_hat[1] = q1; st->p_hat[2] = q2;                              \
        st->g_hat[0] = H0; st->g_hat[1] = H1; st->g_hat[2] = H2; st->g_hat[3] = H3;           \
    } while (0)

/* The cold path, for a ready state whose sample failed the fast test: the ordered checks, then
 * (all passed) the sample again with every result tested. A function of its own with external
 * linkage, so that the compiler keeps it out of bl_step (see 5. above). */
int bl_step_checked(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out);

int bl_step_checked(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
{
    const int rc = bl_diagnose(st, in);
    if (rc == PAM_FTC_ERR_RANGE) {                     /* valid inputs: are the results finite? */
        BL_SAMPLE();
        const bl_real v = -(c + gw*BL_TANH(s*gw/eps));
        if (bl_finite(v) && bl_finite(s) && bl_finite(q0) && bl_finite(q1) && bl_finite(q2)
            && bl_finite(H0) && bl_finite(H1) && bl_finite(H2) && bl_finite(H3)) {
            BL_COMMIT();                               /* only a term of S overflowed */
            out->v = v;
            return PAM_FTC_OK;
        }
    }
    out->v = R(0.0);
    out->s = R(0.0);
    return rc;
}

int bl_step(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
{
    if (st == NULL || in == NULL || out == NULL) {
        return PAM_FTC_ERR_ARG;
    }
    if (st->ready != BL_READY) {
        out->v = R(0.0);
        out->s = R(0.0);
        return PAM_FTC_ERR_GAINS;
    }
    {
        BL_SAMPLE();
        const bl_real arg = s*gw/eps;
        const bl_real S = (((s + q0) + (q1 + q2)) + ((H0 + H1) + (H2 + H3)))
                          + (((c + gw) + (c - gw)) + (in->yd_ddot + arg));
        if (S - S == R(0.0)) {                         /* the fast path: valid and finite */
            BL_COMMIT();
            out->v = -(c + gw*BL_TANH(arg));           /* (18), (20) */
            return PAM_FTC_OK;
        }
    }
    return bl_step_checked(st, in, out);
}

int bl_step_noval(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
{
    BL_SAMPLE();
    const bl_real arg = s*gw/eps;
    BL_COMMIT();
    out->v = -(c + gw*BL_TANH(arg));                   /* (18), (20) */
    return PAM_FTC_OK;
}
