/*
 * baseline.c -- hand-written reference implementation of pam_ftc_step for the benchmark (bench/).
 *
 * The same job as the generated step, written as tightly as we could in portable C99, so that the
 * generated code's instruction count has something honest to be compared with. It implements the
 * contract at the top of generated/c/pam_ftc.h (regressor "paper", discretization "euler") through
 * the same API types (it includes the generated header for the struct layouts and codes only):
 *
 *   bl_step        the full contract: NULL check; gains finite and > 0, inputs finite, estimates
 *                  finite, with the contract's codes in the contract's order; every result
 *                  finite or PAM_FTC_ERR_RANGE; on any error *st untouched and out->v = out->s = 0
 *                  (nothing written for PAM_FTC_ERR_ARG). bench checks the codes, outputs and
 *                  state against the generated step on ~300 invalid and edge cases;
 *   bl_step_noval  the arithmetic and the commit only (no checks, always PAM_FTC_OK): the
 *                  counterpart of CasADi's and SymPy's emitted code, which validate nothing.
 *
 * Precision. As is: double, against generated/c/pam_ftc.h, libm tanh (as the generated double
 * build). With -DBL_SINGLE: float, against generated/c_f32/pam_ftc.h, with bl_tanhf below (the
 * generated pam_ftc_tanhf's algorithm and constants, hence its bits), or glibc/newlib tanhf with
 * -DBL_LIBM_TANHF.
 *
 * What makes it tight:
 *  1. The Euler updates are rearranged once by hand,
 *         p_i + ts*(g1*s*phi_i - h1*g1*p_i) = p_i*(1 - ts*h1*g1) + (ts*g1*s)*phi_i,
 *     so the gain products are formed once per call and each component costs 2 mul + 1 add
 *     (phi_3 = 1, w_1 = 1: 1 mul + 1 add), where the literal form costs 4 mul, 1 sub, 1 add.
 *  2. Validation is done on the results, in one test on the fast path:
 *         min(gains) > 0   and   S - S == 0,
 *         S = s + p_hat_next[0..2] + g_hat_next[0..3] + (c + gw) + (c - gw) + yd_ddot + eps_v,
 *     with c = gamma0*s + p_hat^T phi and gw = G_hat^T w, so v = -(c + gw*tanh(.)). inf and NaN
 *     survive addition, so S is finite only if every term is. That implies the whole precondition:
 *     a non-finite x1, x2, yd or yd_dot makes s non-finite (s is linear in each); a non-finite
 *     estimate makes its own next value non-finite (p_i*a + b*phi_i is inf*a, or inf*0 = NaN, plus
 *     something); a non-finite gamma1, h1 or ts makes a = 1 - ts*h1*gamma1 non-finite and so
 *     p_hat_next[2] = p_2*a + b, likewise gamma2, h2 for g_hat_next[0], lambda_s reaches s, gamma0
 *     reaches c; eps_v (it only enters tanh, and tanh(+-inf) = +-1) and yd_ddot (unused by this
 *     regressor) are terms themselves. A NaN gain may be skipped by the ternary min, but then S is
 *     NaN. And it implies v finite: tanh of a finite or infinite argument is in [-1, 1], so by
 *     monotone rounding fl(c + fl(gw*th)) lies between fl(c - gw) and fl(c + gw). So on the fast
 *     path the estimates and s are committed before tanh is even called, and v after it.
 *     When the test fails, the cold path bl_diagnose() runs the contract's checks in the
 *     contract's order; if all pass, either a result is non-finite (PAM_FTC_ERR_RANGE) or only a
 *     term of S overflowed, and then the results are checked one by one and committed.
 *     (Like any evaluation order, this one decides PAM_FTC_ERR_RANGE for itself right at the
 *     overflow threshold: an input whose result overflows in one order may not in another.)
 *  3. The order keeps few values live across the one library call (tanh): every XMM register is
 *     caller-saved in the x86-64 SysV ABI, so each such value costs a spill and a reload. Only c
 *     and gw have to survive it here.
 *  4. Everything is read before anything is written, so no store can force a reload. (The
 *     generated code writes out->v = out->s = 0 first; the two differ only if *out overlaps the
 *     inputs, which the contract does not contemplate.)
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

/* The header of the other precision was included by mistake: refuse to compile. */
typedef char bl_precision_matches_header[(sizeof(pam_ftc_real) == sizeof(bl_real)) ? 1 : -1];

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

/* The contract's checks, in its order, for the cold path only. */
static int bl_ok_gain(bl_real x)
{
    return x > R(0.0) && x <= BL_MAX;
}

static int bl_finite(bl_real x)
{
    return x - x == R(0.0);
}

static int bl_diagnose(const pam_ftc_state *st, const pam_ftc_gains *g, const pam_ftc_input *in)
{
    if (!(bl_ok_gain(g->lambda_s) && bl_ok_gain(g->gamma0) && bl_ok_gain(g->gamma1)
          && bl_ok_gain(g->gamma2) && bl_ok_gain(g->h1) && bl_ok_gain(g->h2) && bl_ok_gain(g->eps_v)
          && bl_ok_gain(g->ts))) {
        return PAM_FTC_ERR_GAINS;
    }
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
 * estimates q (p_hat) and H (G_hat), none of which needs tanh. */
#define BL_SAMPLE()                                                                           \
    const bl_real x1 = in->x1, x2 = in->x2;                                                   \
    const bl_real e2 = x2 - in->yd_dot;                                                       \
    const bl_real s = g->lambda_s*(x1 - in->yd) + e2;                  /* (8), (9) */          \
    const bl_real p0 = st->p_hat[0], p1 = st->p_hat[1], p2 = st->p_hat[2];                    \
    const bl_real G0 = st->g_hat[0], G1 = st->g_hat[1], G2 = st->g_hat[2], G3 = st->g_hat[3]; \
    const bl_real pa = p0*e2 + p1*x1 + p2;                             /* -v_a, (19) */        \
    const bl_real nx2 = x1*x1 + x2*x2;                                                        \
    const bl_real nx = BL_SQRT(nx2);                                                          \
    const bl_real va = BL_FABS(pa);                                                           \
    const bl_real gw = G0 + G1*nx + G2*nx2 + G3*va;                    /* G^T w, (17) */       \
    const bl_real c = g->gamma0*s + pa;                                /* v = -(c + gw*th) */  \
    const bl_real ts = g->ts, gm1 = g->gamma1, gm2 = g->gamma2, eps = g->eps_v;               \
    const bl_real a1 = R(1.0) - ts*g->h1*gm1, b1 = ts*gm1*s;           /* (21), Euler */       \
    const bl_real a2 = R(1.0) - ts*g->h2*gm2, b2 = ts*gm2*BL_FABS(s);  /* (22), Euler */       \
    const bl_real q0 = p0*a1 + b1*e2, q1 = p1*a1 + b1*x1, q2 = p2*a1 + b1;                    \
    const bl_real H0 = G0*a2 + b2, H1 = G1*a2 + b2*nx, H2 = G2*a2 + b2*nx2, H3 = G3*a2 + b2*va

/* Commit s and the next estimates (out->v is written separately, after tanh). */
#define BL_COMMIT()                                                                           \
    do {                                                                                      \
        out->s = s;                                                                           \
        st->p_hat[0] = q0; st->p_hat[1] = q1; st->p_hat[2] = q2;                              \
        st->g_hat[0] = H0; st->g_hat[1] = H1; st->g_hat[2] = H2; st->g_hat[3] = H3;           \
    } while (0)

int bl_step(pam_ftc_state *st, const pam_ftc_gains *g, const pam_ftc_input *in, pam_ftc_output *out)
{
    int rc;
    if (st == NULL || g == NULL || in == NULL || out == NULL) {
        return PAM_FTC_ERR_ARG;
    }
    {
        BL_SAMPLE();
        bl_real m = g->lambda_s, S;
        m = (m < g->gamma0) ? m : g->gamma0;
        m = (m < gm1) ? m : gm1;
        m = (m < gm2) ? m : gm2;
        m = (m < g->h1) ? m : g->h1;
        m = (m < g->h2) ? m : g->h2;
        m = (m < eps) ? m : eps;
        m = (m < ts) ? m : ts;
        S = (((s + q0) + (q1 + q2)) + ((H0 + H1) + (H2 + H3))) + (((c + gw) + (c - gw)) + (in->yd_ddot + eps));
        if (m > R(0.0) && S - S == R(0.0)) {          /* the fast path: everything valid and finite */
            const bl_real arg = s*gw/eps;
            BL_COMMIT();
            out->v = -(c + gw*BL_TANH(arg));           /* (18), (20) */
            return PAM_FTC_OK;
        }
        rc = bl_diagnose(st, g, in);
        if (rc == PAM_FTC_ERR_RANGE) {                 /* valid inputs: are the results finite? */
            const bl_real v = -(c + gw*BL_TANH(s*gw/eps));
            if (bl_finite(v) && bl_finite(s) && bl_finite(q0) && bl_finite(q1) && bl_finite(q2)
                && bl_finite(H0) && bl_finite(H1) && bl_finite(H2) && bl_finite(H3)) {
                BL_COMMIT();                           /* only a term of S overflowed */
                out->v = v;
                return PAM_FTC_OK;
            }
        }
    }
    out->v = R(0.0);
    out->s = R(0.0);
    return rc;
}

int bl_step_noval(pam_ftc_state *st, const pam_ftc_gains *g, const pam_ftc_input *in, pam_ftc_output *out)
{
    BL_SAMPLE();
    const bl_real arg = s*gw/eps;
    BL_COMMIT();
    out->v = -(c + gw*BL_TANH(arg));                   /* (18), (20) */
    return PAM_FTC_OK;
}
