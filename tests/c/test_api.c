/*
 * test_api.c -- hand-written C99 test of the generated controller's public API.
 *
 * Works unchanged against either build; compile with one of
 *     gcc -std=c99 ... -I generated/c     tests/c/test_api.c generated/c/pam_ftc.c     -lm
 *     gcc -std=c99 ... -I generated/c_f32 tests/c/test_api.c generated/c_f32/pam_ftc.c -lm
 * Returns 0 when every check passes; otherwise prints file:line and the failed condition of the
 * first failing check to stderr and returns 1.
 *
 * Variants are recognised by the macros their header defines: PAM_FTC_EPS_W (robust
 * "sampled": eq (20)'s width eps_s = eps_v + min(2 ts b (G_hat^T w)^2, eps_w)) and PAM_FTC_V_MAX
 * (saturate: out->v limited to +-PAM_FTC_V_MAX, the forcing of (21)-(22) off on a saturated sample).
 *
 * Precision rules (the build may be float; -Wdouble-promotion/-Wfloat-conversion are errors):
 * a pam_ftc_real is never passed to printf without an explicit (double) cast, constants are
 * written as (pam_ftc_real)... and reference values are computed in double and cast explicitly.
 */
#include "pam_ftc.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

/* What the failing check was looking at (printed with the failure). */
static const char *g_what = "";
static int g_index = -1;

#define CHECK(cond)                                                                    \
    do {                                                                               \
        if (!(cond)) {                                                                 \
            fprintf(stderr, "%s:%d: check failed: %s", __FILE__, __LINE__, #cond);     \
            if (g_what[0] != '\0') {                                                   \
                fprintf(stderr, " [%s, index %d]", g_what, g_index);                   \
            }                                                                          \
            fprintf(stderr, "\n");                                                     \
            return 1;                                                                  \
        }                                                                              \
    } while (0)

/* Run one test function; stop at its first failure. */
#define RUN(fn)                                                                        \
    do {                                                                               \
        g_what = "";                                                                   \
        g_index = -1;                                                                  \
        if ((fn)() != 0) {                                                             \
            fprintf(stderr, "FAILED: %s (%s precision)\n", #fn, PAM_FTC_PRECISION);    \
            return 1;                                                                  \
        }                                                                              \
    } while (0)

#define N_GAINS (sizeof(pam_ftc_gains) / sizeof(pam_ftc_real))
#define N_INPUTS (sizeof(pam_ftc_input) / sizeof(pam_ftc_real))

static const double PI = 3.14159265358979323846;

static int is_double_build(void)
{
    return sizeof(pam_ftc_real) == sizeof(double);
}

static int is_paper_euler(void)
{
    return strcmp(PAM_FTC_DISCRETIZATION, "euler") == 0
        && strcmp(PAM_FTC_REGRESSOR, "paper") == 0;
}

static pam_ftc_real absr(pam_ftc_real x)
{
    return x < (pam_ftc_real)0 ? -x : x;
}

/* |a - b| <= rel*|b|, or <= rel when b == 0. */
static int near_rel(pam_ftc_real a, pam_ftc_real b, pam_ftc_real rel)
{
    pam_ftc_real scale = absr(b) > (pam_ftc_real)0 ? absr(b) : (pam_ftc_real)1;
    return absr(a - b) <= rel * scale;
}

/* Same in double, for comparisons against a double reference: |a - b| <= tol*(1 + |b|). */
static int near_d(double a, double b, double tol)
{
    double d = a - b;
    double m = b < 0.0 ? -b : b;
    if (d < 0.0) {
        d = -d;
    }
    return d <= tol * (1.0 + m);
}

static int state_all_finite(const pam_ftc_state *st)
{
    int i;
    for (i = 0; i < PAM_FTC_N_P_HAT; ++i) {
        if (!isfinite(st->p_hat[i])) {
            return 0;
        }
    }
    for (i = 0; i < PAM_FTC_N_G_HAT; ++i) {
        if (!isfinite(st->g_hat[i])) {
            return 0;
        }
    }
    return 1;
}

/* A state whose every estimate is a distinctive finite value. */
static void fill_state_sentinel(pam_ftc_state *st)
{
    int i;
    memset(st, 0, sizeof *st);
    for (i = 0; i < PAM_FTC_N_P_HAT; ++i) {
        st->p_hat[i] = (pam_ftc_real)(1.25 + 0.5 * (double)i);
    }
    for (i = 0; i < PAM_FTC_N_G_HAT; ++i) {
        st->g_hat[i] = (pam_ftc_real)(-3.5 + 0.75 * (double)i);
    }
}

static void fill_out_sentinel(pam_ftc_output *out)
{
    memset(out, 0, sizeof *out);
    out->v = (pam_ftc_real)12345.5;
    out->s = (pam_ftc_real)-777.25;
}

/* The paper's initial condition: x(0) = [3, 0], yd = cos(0.4*pi*t) at t = 0. */
static pam_ftc_input paper_first_input(void)
{
    pam_ftc_input in;
    double w = 0.4 * PI;
    memset(&in, 0, sizeof in);
    in.x1 = (pam_ftc_real)3;
    in.x2 = (pam_ftc_real)0;
    in.yd = (pam_ftc_real)1;
    in.yd_dot = (pam_ftc_real)0;
    in.yd_ddot = (pam_ftc_real)(-(w * w));
    return in;
}

/* A slowly varying sample at time t: yd = cos(0.4*pi*t) and its derivatives, and a measured
 * angle that starts at 3 (the paper's x1(0)) and converges to yd: x1 = yd + 2*exp(-t). */
static pam_ftc_input smooth_input(double t)
{
    pam_ftc_input in;
    double w = 0.4 * PI;
    double c = cos(w * t), sn = sin(w * t), ex = exp(-t);
    memset(&in, 0, sizeof in);
    in.yd = (pam_ftc_real)c;
    in.yd_dot = (pam_ftc_real)(-w * sn);
    in.yd_ddot = (pam_ftc_real)(-w * w * c);
    in.x1 = (pam_ftc_real)(c + 2.0 * ex);
    in.x2 = (pam_ftc_real)(-w * sn - 2.0 * ex);
    return in;
}

/* Whether the build limits v (saturate = true); its limit, or 0. */
static int is_saturated_build(void)
{
#ifdef PAM_FTC_V_MAX
    return 1;
#else
    return 0;
#endif
}

static double v_max(void)
{
#ifdef PAM_FTC_V_MAX
    return (double)PAM_FTC_V_MAX;
#else
    return 0.0;
#endif
}

/* Double-precision reference of one Euler step of eqs (8)-(22) from the estimates in *st
 * (the contract in pam_ftc.h), for the "paper" or the "reference" regressor, robust "paper" or
 * "sampled", with or without the valve limit. *ambiguous is set when |v| is so close to the
 * limit that this precision may decide sigma either way (then the estimates are not comparable). */
static void reference_step(const pam_ftc_state *st, const pam_ftc_gains *g,
                           const pam_ftc_input *in, double *v, double *s,
                           double p_next[PAM_FTC_N_P_HAT], double g_next[PAM_FTC_N_G_HAT], int *ambiguous)
{
    double x1 = (double)in->x1, x2 = (double)in->x2;
    double e1 = x1 - (double)in->yd, e2 = x2 - (double)in->yd_dot;
    double lambda_s = (double)g->lambda_s, eps_v = (double)g->eps_v, ts = (double)g->ts;
    double gamma0 = (double)g->gamma0, gamma1 = (double)g->gamma1, gamma2 = (double)g->gamma2;
    double h1 = (double)g->h1, h2 = (double)g->h2;
    double phi[PAM_FTC_N_P_HAT], w[PAM_FTC_N_G_HAT];
    double sv, va = 0.0, gw = 0.0, nx, eps = eps_v, sigma = 1.0;
    int i;
    sv = lambda_s * e1 + e2;
    phi[0] = e2;
    phi[1] = x1;
    phi[2] = strcmp(PAM_FTC_REGRESSOR, "paper") == 0 ? 1.0 : (double)in->yd_ddot;
    for (i = 0; i < PAM_FTC_N_P_HAT; ++i) {
        va -= (double)st->p_hat[i] * phi[i];
    }
    nx = sqrt(x1 * x1 + x2 * x2);
    w[0] = 1.0;
    w[1] = nx;
    w[2] = nx * nx;
    w[3] = fabs(va);
    for (i = 0; i < PAM_FTC_N_G_HAT; ++i) {
        gw += (double)st->g_hat[i] * w[i];
    }
    *s = sv;
#ifdef PAM_FTC_EPS_W
    {
        double widen = 2.0 * ts * (double)PAM_FTC_INPUT_GAIN_MAX * gw * gw;
        eps = eps_v + (widen < (double)PAM_FTC_EPS_W ? widen : (double)PAM_FTC_EPS_W);
    }
#endif
    *v = -gamma0 * sv + va - gw * tanh(sv * gw / eps);
    *ambiguous = 0;
    if (is_saturated_build()) {
        double a = fabs(*v);
        sigma = a <= v_max() ? 1.0 : 0.0;
        *ambiguous = fabs(a - v_max()) <= 1e-3 * v_max();
        *v = *v > v_max() ? v_max() : (*v < -v_max() ? -v_max() : *v);
    }
    for (i = 0; i < PAM_FTC_N_P_HAT; ++i) {
        double p = (double)st->p_hat[i];
        p_next[i] = p + ts * (sigma * gamma1 * sv * phi[i] - h1 * gamma1 * p);
    }
    for (i = 0; i < PAM_FTC_N_G_HAT; ++i) {
        double gh = (double)st->g_hat[i];
        g_next[i] = gh + ts * (sigma * gamma2 * fabs(sv) * w[i] - h2 * gamma2 * gh);
    }
}

/* n samples k = 1..n at t = k*ts along smooth_input(t) (plus wobble*sin(5t) on x1, x2 so
 * p_hat^T phi changes sign): every one OK with finite results; for an Euler build each also
 * matches reference_step() from the estimates held at the start of that sample. */
static int run_samples(const pam_ftc_gains *g, pam_ftc_state *st, long n, double wobble)
{
    double tol = is_double_build() ? 1e-9 : 1e-4;
    pam_ftc_input in;
    pam_ftc_output out;
    long k;
    int i;
    g_what = "run: sample";
    for (k = 1; k <= n; ++k) {
        pam_ftc_state before = *st;
        double t = (double)k * (double)g->ts;
        double rv, rs, rp[PAM_FTC_N_P_HAT], rg[PAM_FTC_N_G_HAT];
        int ambiguous = 0;
        g_index = (int)k;
        in = smooth_input(t);
        in.x1 = (pam_ftc_real)((double)in.x1 + wobble * sin(5.0 * t));
        in.x2 = (pam_ftc_real)((double)in.x2 + wobble * 5.0 * cos(5.0 * t));
        CHECK(pam_ftc_step(st, &in, &out) == PAM_FTC_OK);
        CHECK(isfinite(out.v));
        CHECK(isfinite(out.s));
        CHECK(state_all_finite(st));
        if (is_saturated_build()) {
            CHECK((double)absr(out.v) <= v_max());
        }
        if (strcmp(PAM_FTC_DISCRETIZATION, "euler") == 0) {
            reference_step(&before, g, &in, &rv, &rs, rp, rg, &ambiguous);
            CHECK(near_d((double)out.s, rs, tol));
            CHECK(near_d((double)out.v, rv, tol));
            for (i = 0; i < PAM_FTC_N_P_HAT && !ambiguous; ++i) {
                CHECK(near_d((double)st->p_hat[i], rp[i], tol));
            }
            for (i = 0; i < PAM_FTC_N_G_HAT && !ambiguous; ++i) {
                CHECK(near_d((double)st->g_hat[i], rg[i], tol));
            }
        }
    }
    g_what = "";
    g_index = -1;
    return 0;
}

/* A gain value that must be rejected: 0, -1, NaN, +inf. */
#define N_BAD_GAINS 4
static pam_ftc_real bad_gain(int k)
{
    switch (k) {
    case 0: return (pam_ftc_real)0;
    case 1: return (pam_ftc_real)-1;
    case 2: return (pam_ftc_real)NAN;
    default: return (pam_ftc_real)INFINITY;
    }
}

/* A non-finite value: NaN, +inf, -inf. */
#define N_NONFINITE 3
static pam_ftc_real nonfinite(int k)
{
    switch (k) {
    case 0: return (pam_ftc_real)NAN;
    case 1: return (pam_ftc_real)INFINITY;
    default: return (pam_ftc_real)-INFINITY;
    }
}

/* ------------------------------------------------------------------------------------------ */

static int test_gains_default(void)
{
    pam_ftc_gains g;
    pam_ftc_real *gv = (pam_ftc_real *)&g;
    const pam_ftc_real rel = (pam_ftc_real)1e-6;
    size_t i;
    CHECK(N_GAINS == 8);
    memset(&g, 0, sizeof g);
    pam_ftc_gains_default(&g);
    g_what = "gain";
    for (i = 0; i < N_GAINS; ++i) {
        g_index = (int)i;
        CHECK(isfinite(gv[i]));
        CHECK(gv[i] > (pam_ftc_real)0);
    }
    g_what = "";
    g_index = -1;
    CHECK(near_rel(g.lambda_s, (pam_ftc_real)2, rel));
    CHECK(near_rel(g.gamma0, (pam_ftc_real)10, rel));
    CHECK(near_rel(g.gamma1, (pam_ftc_real)5, rel));
    CHECK(near_rel(g.gamma2, (pam_ftc_real)5, rel));
    CHECK(near_rel(g.h1, (pam_ftc_real)2, rel));
    CHECK(near_rel(g.h2, (pam_ftc_real)2, rel));
    CHECK(near_rel(g.eps_v, (pam_ftc_real)0.1, rel));
    CHECK(near_rel(g.ts, (pam_ftc_real)0.001, rel));
    pam_ftc_gains_default(NULL); /* must not crash */
    return 0;
}

static int test_init(void)
{
    pam_ftc_gains g, bad;
    pam_ftc_state st, ref;
    size_t i;
    int k;
    pam_ftc_gains_default(&g);
    fill_state_sentinel(&st);
    CHECK(pam_ftc_init(NULL, &g) == PAM_FTC_ERR_ARG);
    CHECK(pam_ftc_init(&st, NULL) == PAM_FTC_ERR_ARG);
    CHECK(pam_ftc_init(NULL, NULL) == PAM_FTC_ERR_ARG);
    fill_state_sentinel(&ref);
    CHECK(memcmp(&st, &ref, sizeof st) == 0);

    g_what = "init: gain i*10+k set to bad value k";
    for (i = 0; i < N_GAINS; ++i) {
        for (k = 0; k < N_BAD_GAINS; ++k) {
            g_index = (int)i * 10 + k;
            bad = g;
            ((pam_ftc_real *)&bad)[i] = bad_gain(k);
            fill_state_sentinel(&st);
            CHECK(pam_ftc_init(&st, &bad) == PAM_FTC_ERR_GAINS);
            CHECK(memcmp(&st, &ref, sizeof st) == 0);
        }
    }
    g_what = "";
    g_index = -1;

    fill_state_sentinel(&st);
    CHECK(pam_ftc_init(&st, &g) == PAM_FTC_OK);
    for (k = 0; k < PAM_FTC_N_P_HAT; ++k) {
        CHECK(st.p_hat[k] == (pam_ftc_real)0);
    }
    for (k = 0; k < PAM_FTC_N_G_HAT; ++k) {
        CHECK(st.g_hat[k] == (pam_ftc_real)0);
    }
    return 0;
}

static int test_first_step_and_run(void)
{
    pam_ftc_gains g;
    pam_ftc_state st;
    pam_ftc_input in;
    pam_ftc_output out;
    const pam_ftc_real rel = (pam_ftc_real)1e-5;
    int k;

    pam_ftc_gains_default(&g);
    CHECK(pam_ftc_init(&st, &g) == PAM_FTC_OK);
    in = paper_first_input();
    fill_out_sentinel(&out);
    CHECK(pam_ftc_step(&st, &in, &out) == PAM_FTC_OK);
    CHECK(near_rel(out.s, (pam_ftc_real)4, rel));
    CHECK(state_all_finite(&st));
    if (is_saturated_build() && v_max() < 40.0) {
        /* v = -40 is beyond the valve limit: the valve gets -v_max, and the estimates (0) only leak */
        CHECK(near_d((double)out.v, -v_max(), 0.0));
        for (k = 0; k < PAM_FTC_N_P_HAT; ++k) {
            CHECK(st.p_hat[k] == (pam_ftc_real)0);
        }
        for (k = 0; k < PAM_FTC_N_G_HAT; ++k) {
            CHECK(st.g_hat[k] == (pam_ftc_real)0);
        }
    } else {
        CHECK(near_rel(out.v, (pam_ftc_real)-40, rel));
    }
    if (is_paper_euler() && !(is_saturated_build() && v_max() < 40.0)) {
        CHECK(near_rel(st.p_hat[0], (pam_ftc_real)0, rel));
        CHECK(near_rel(st.p_hat[1], (pam_ftc_real)0.06, rel));
        CHECK(near_rel(st.p_hat[2], (pam_ftc_real)0.02, rel));
        CHECK(near_rel(st.g_hat[0], (pam_ftc_real)0.02, rel));
        CHECK(near_rel(st.g_hat[1], (pam_ftc_real)0.06, rel));
        CHECK(near_rel(st.g_hat[2], (pam_ftc_real)0.18, rel));
        CHECK(near_rel(st.g_hat[3], (pam_ftc_real)0, rel));
    }

    /* 1000 further samples along a slowly varying input: all OK and finite; for the Euler
     * build, each sample also agrees with a double reference of the contract in pam_ftc.h. */
    CHECK(run_samples(&g, &st, 1000, 0.0) == 0);
    if (is_saturated_build() && v_max() < 7.0) {
        /* v ~ -20 exp(-t) stays beyond the limit over this second: anti-windup keeps G_hat at 0 */
        for (k = 0; k < PAM_FTC_N_G_HAT; ++k) {
            CHECK(st.g_hat[k] == (pam_ftc_real)0);
        }
    } else {
        /* The adaptation did something (the estimates are not stuck at zero). */
        CHECK(st.g_hat[0] > (pam_ftc_real)0);
    }
    return 0;
}

/* Every gain distinct (so a swapped gain shows) and mixed-sign estimates, against the
 * reference (Euler builds). */
static int test_distinct_gains(void)
{
    pam_ftc_gains g;
    pam_ftc_state st;
    g.lambda_s = (pam_ftc_real)1.5;
    g.gamma0 = (pam_ftc_real)7;
    g.gamma1 = (pam_ftc_real)3;
    g.gamma2 = (pam_ftc_real)4;
    g.h1 = (pam_ftc_real)0.5;
    g.h2 = (pam_ftc_real)1.25;
    g.eps_v = (pam_ftc_real)0.3;
    g.ts = (pam_ftc_real)0.002;
    CHECK(pam_ftc_init(&st, &g) == PAM_FTC_OK);
    st.p_hat[0] = (pam_ftc_real)-0.75;
    st.p_hat[1] = (pam_ftc_real)0.5;
    st.p_hat[2] = (pam_ftc_real)-0.25;
    st.g_hat[0] = (pam_ftc_real)0.125;
    st.g_hat[1] = (pam_ftc_real)0.25;
    st.g_hat[2] = (pam_ftc_real)0.375;
    st.g_hat[3] = (pam_ftc_real)0.5;
    CHECK(run_samples(&g, &st, 1500, 0.8) == 0);
    return 0;
}

/* A valid, non-trivial state: the paper's first step and a few more. */
static int prepare(pam_ftc_gains *g, pam_ftc_state *st, pam_ftc_input *in)
{
    pam_ftc_output out;
    int k;
    pam_ftc_gains_default(g);
    CHECK(pam_ftc_init(st, g) == PAM_FTC_OK);
    *in = paper_first_input();
    for (k = 0; k < 5; ++k) {
        CHECK(pam_ftc_step(st, in, &out) == PAM_FTC_OK);
    }
    CHECK(state_all_finite(st));
    return 0;
}

static int test_step_null_args(void)
{
    pam_ftc_gains g;
    pam_ftc_state st, ref;
    pam_ftc_input in;
    pam_ftc_output out, out_ref;
    CHECK(prepare(&g, &st, &in) == 0);
    ref = st;
    fill_out_sentinel(&out_ref);

    fill_out_sentinel(&out);
    CHECK(pam_ftc_step(NULL, &in, &out) == PAM_FTC_ERR_ARG);
    CHECK(memcmp(&out, &out_ref, sizeof out) == 0);

    CHECK(pam_ftc_set_gains(&st, NULL) == PAM_FTC_ERR_ARG);
    CHECK(pam_ftc_set_gains(NULL, &g) == PAM_FTC_ERR_ARG);
    CHECK(memcmp(&st, &ref, sizeof st) == 0);

    fill_out_sentinel(&out);
    CHECK(pam_ftc_step(&st, NULL, &out) == PAM_FTC_ERR_ARG);
    CHECK(memcmp(&out, &out_ref, sizeof out) == 0);
    CHECK(memcmp(&st, &ref, sizeof st) == 0);

    CHECK(pam_ftc_step(&st, &in, NULL) == PAM_FTC_ERR_ARG);
    CHECK(memcmp(&st, &ref, sizeof st) == 0);

    /* A NULL pointer wins over every other error (here: a state that holds no gains). */
    {
        pam_ftc_state fresh;
        memset(&fresh, 0, sizeof fresh);
        fill_out_sentinel(&out);
        CHECK(pam_ftc_step(&fresh, &in, NULL) == PAM_FTC_ERR_ARG);
        CHECK(pam_ftc_step(NULL, &in, &out) == PAM_FTC_ERR_ARG);
        CHECK(memcmp(&out, &out_ref, sizeof out) == 0);
    }
    return 0;
}

/* Bad gains: pam_ftc_set_gains refuses them and leaves the state (estimates, k, ready) as it was, so the
 * controller goes on with the gains it had; a state that never got valid gains refuses every step. */
static int test_step_bad_gains(void)
{
    pam_ftc_gains g, bad;
    pam_ftc_state st, ref, fresh, fresh_ref;
    pam_ftc_input in;
    pam_ftc_output out, out_ok;
    size_t i;
    int k;
    CHECK(prepare(&g, &st, &in) == 0);
    ref = st;
    memset(&fresh, 0, sizeof fresh);
    fresh_ref = fresh;
    g_what = "set_gains: gain i*10+k set to bad value k";
    for (i = 0; i < N_GAINS; ++i) {
        for (k = 0; k < N_BAD_GAINS; ++k) {
            g_index = (int)i * 10 + k;
            bad = g;
            ((pam_ftc_real *)&bad)[i] = bad_gain(k);
            CHECK(pam_ftc_set_gains(&st, &bad) == PAM_FTC_ERR_GAINS);
            CHECK(memcmp(&st, &ref, sizeof st) == 0);
            CHECK(pam_ftc_set_gains(&fresh, &bad) == PAM_FTC_ERR_GAINS);
            CHECK(memcmp(&fresh, &fresh_ref, sizeof fresh) == 0);
            fill_out_sentinel(&out);
            CHECK(pam_ftc_step(&fresh, &in, &out) == PAM_FTC_ERR_GAINS);
            CHECK(out.v == (pam_ftc_real)0);
            CHECK(out.s == (pam_ftc_real)0);
            CHECK(memcmp(&fresh, &fresh_ref, sizeof fresh) == 0);
        }
    }
    g_what = "";
    g_index = -1;
    /* The refused gains changed nothing: the next step is the one the valid gains give. */
    {
        pam_ftc_state twin = ref;
        pam_ftc_output out_twin;
        CHECK(pam_ftc_step(&st, &in, &out_ok) == PAM_FTC_OK);
        CHECK(pam_ftc_step(&twin, &in, &out_twin) == PAM_FTC_OK);
        CHECK(memcmp(&st, &twin, sizeof st) == 0);
        CHECK(memcmp(&out_ok, &out_twin, sizeof out_ok) == 0);
    }
    /* No valid gains is reported before a bad input. */
    in.x1 = (pam_ftc_real)NAN;
    fill_out_sentinel(&out);
    CHECK(pam_ftc_step(&fresh, &in, &out) == PAM_FTC_ERR_GAINS);
    CHECK(memcmp(&fresh, &fresh_ref, sizeof fresh) == 0);
    return 0;
}

/* pam_ftc_set_gains keeps the estimates bit for bit, and a step after it equals a step from a state
 * initialised with those gains and given the same estimates. */
static int test_set_gains(void)
{
    pam_ftc_gains g, g2;
    pam_ftc_state st, other;
    pam_ftc_input in;
    pam_ftc_output out, out2;
    CHECK(prepare(&g, &st, &in) == 0);
    g2 = g;
    g2.gamma0 = (pam_ftc_real)((double)g.gamma0 * 1.5);
    g2.eps_v = (pam_ftc_real)((double)g.eps_v * 0.5);
    other = st;
    CHECK(pam_ftc_set_gains(&st, &g2) == PAM_FTC_OK);
    CHECK(memcmp(st.p_hat, other.p_hat, sizeof st.p_hat) == 0);
    CHECK(memcmp(st.g_hat, other.g_hat, sizeof st.g_hat) == 0);
    CHECK(st.ready == PAM_FTC_READY);
    CHECK(pam_ftc_init(&other, &g2) == PAM_FTC_OK);
    memcpy(other.p_hat, st.p_hat, sizeof st.p_hat);
    memcpy(other.g_hat, st.g_hat, sizeof st.g_hat);
    CHECK(memcmp(st.k, other.k, sizeof st.k) == 0 && other.ready == st.ready);
    CHECK(pam_ftc_step(&st, &in, &out) == PAM_FTC_OK);
    CHECK(pam_ftc_step(&other, &in, &out2) == PAM_FTC_OK);
    CHECK(memcmp(&out, &out2, sizeof out) == 0);
    return 0;
}

/* The step's test does not trust k[]: whatever a coefficient holds, a step is either OK with finite
 * outputs and estimates, or an error with the state untouched and v = s = 0. */
static int test_corrupted_coefficients(void)
{
    pam_ftc_gains g;
    pam_ftc_state st, bad, bad_ref;
    pam_ftc_input in;
    pam_ftc_output out;
    int j, k;
    const double values[] = {0.0, -0.0, -1.0, 1e-30, 1e30, 1e300};
    CHECK(prepare(&g, &st, &in) == 0);
    g_what = "step: k[j] set to value k (NaN, inf, -inf, then the table)";
    for (j = 0; j < PAM_FTC_N_K; ++j) {
        for (k = 0; k < N_NONFINITE + (int)(sizeof values / sizeof values[0]); ++k) {
            int rc;
            g_index = j * 10 + k;
            bad = st;
            bad.k[j] = (k < N_NONFINITE) ? nonfinite(k) : (pam_ftc_real)values[k - N_NONFINITE];
            bad_ref = bad;
            fill_out_sentinel(&out);
            rc = pam_ftc_step(&bad, &in, &out);
            if (rc == PAM_FTC_OK) {
                CHECK(isfinite(out.v) && isfinite(out.s));
                CHECK(state_all_finite(&bad));
            } else {
                CHECK(rc == PAM_FTC_ERR_RANGE);
                CHECK(out.v == (pam_ftc_real)0 && out.s == (pam_ftc_real)0);
                CHECK(memcmp(&bad, &bad_ref, sizeof bad) == 0);
            }
        }
    }
    g_what = "";
    g_index = -1;
    return 0;
}

static int test_step_bad_input(void)
{
    pam_ftc_gains g;
    pam_ftc_state st, ref;
    pam_ftc_input in, bad;
    pam_ftc_output out;
    size_t i;
    int k;
    CHECK(N_INPUTS == 5);
    CHECK(prepare(&g, &st, &in) == 0);
    ref = st;
    g_what = "step: input i*10+k set to non-finite value k";
    for (i = 0; i < N_INPUTS; ++i) {
        for (k = 0; k < N_NONFINITE; ++k) {
            g_index = (int)i * 10 + k;
            bad = in;
            ((pam_ftc_real *)&bad)[i] = nonfinite(k);
            fill_out_sentinel(&out);
            CHECK(pam_ftc_step(&st, &bad, &out) == PAM_FTC_ERR_INPUT);
            CHECK(out.v == (pam_ftc_real)0);
            CHECK(out.s == (pam_ftc_real)0);
            CHECK(memcmp(&st, &ref, sizeof st) == 0);
        }
    }
    /* A bad input is reported before a bad state. */
    g_what = "";
    g_index = -1;
    {
        pam_ftc_state corrupt = st;
        pam_ftc_state corrupt_ref;
        corrupt.g_hat[1] = (pam_ftc_real)NAN;
        corrupt_ref = corrupt;
        bad = in;
        bad.x2 = (pam_ftc_real)INFINITY;
        fill_out_sentinel(&out);
        CHECK(pam_ftc_step(&corrupt, &bad, &out) == PAM_FTC_ERR_INPUT);
        CHECK(memcmp(&corrupt, &corrupt_ref, sizeof corrupt) == 0);
    }
    return 0;
}

static int test_step_bad_state(void)
{
    pam_ftc_gains g;
    pam_ftc_state st, bad, bad_ref;
    pam_ftc_input in;
    pam_ftc_output out;
    int i, k, n = PAM_FTC_N_P_HAT + PAM_FTC_N_G_HAT;
    CHECK(prepare(&g, &st, &in) == 0);
    g_what = "step: estimate i*10+k (p_hat then g_hat) set to NaN (k=0) / +inf (k=1)";
    for (i = 0; i < n; ++i) {
        for (k = 0; k < 2; ++k) {
            pam_ftc_real value = nonfinite(k);
            g_index = i * 10 + k;
            bad = st;
            if (i < PAM_FTC_N_P_HAT) {
                bad.p_hat[i] = value;
            } else {
                bad.g_hat[i - PAM_FTC_N_P_HAT] = value;
            }
            bad_ref = bad;
            fill_out_sentinel(&out);
            CHECK(pam_ftc_step(&bad, &in, &out) == PAM_FTC_ERR_STATE);
            CHECK(out.v == (pam_ftc_real)0);
            CHECK(out.s == (pam_ftc_real)0);
            CHECK(memcmp(&bad, &bad_ref, sizeof bad) == 0);
        }
    }
    return 0;
}

static int test_step_range(void)
{
    pam_ftc_gains g;
    pam_ftc_state st, ref;
    pam_ftc_input in, big;
    pam_ftc_output out;
    /* Finite in this precision, but its square is not. */
    volatile double huge_d = is_double_build() ? 1e200 : 1e30;
    pam_ftc_real huge = (pam_ftc_real)huge_d;
    CHECK(isfinite(huge));
    CHECK(!isfinite(huge * huge));
    CHECK(prepare(&g, &st, &in) == 0);
    ref = st;

    big = in;
    big.x1 = huge;
    fill_out_sentinel(&out);
    CHECK(pam_ftc_step(&st, &big, &out) == PAM_FTC_ERR_RANGE);
    CHECK(out.v == (pam_ftc_real)0);
    CHECK(out.s == (pam_ftc_real)0);
    CHECK(memcmp(&st, &ref, sizeof st) == 0);

    big = in;
    big.x2 = -huge;
    fill_out_sentinel(&out);
    CHECK(pam_ftc_step(&st, &big, &out) == PAM_FTC_ERR_RANGE);
    CHECK(out.v == (pam_ftc_real)0);
    CHECK(out.s == (pam_ftc_real)0);
    CHECK(memcmp(&st, &ref, sizeof st) == 0);

    /* After the refused samples the controller still works from the same state. */
    CHECK(pam_ftc_step(&st, &in, &out) == PAM_FTC_OK);
    CHECK(isfinite(out.v));
    CHECK(state_all_finite(&st));
    return 0;
}

/* Eqs (2)-(3): pam_ftc_valve_voltages gives muscle 1 u0 + c_u*v and muscle 2 u0 - c_u*v, each limited
 * to [PAM_FTC_U_L_MIN, PAM_FTC_U_L_MAX] (exactly the bound when limited); NULL -> ERR_ARG and a
 * non-finite v -> ERR_INPUT, writing nothing. */
static double valve_limit(double x)
{
    return x < (double)PAM_FTC_U_L_MIN ? (double)PAM_FTC_U_L_MIN
         : (x > (double)PAM_FTC_U_L_MAX ? (double)PAM_FTC_U_L_MAX : x);
}

/* One valve voltage u against its double reference u0 + sign*c_u*v: near it, and exactly the bound
 * when the reference is clearly beyond one (by more than this precision's rounding). */
static int valve_check(pam_ftc_real u, double v, double sign)
{
    const double raw = (double)PAM_FTC_U0 + sign * (double)PAM_FTC_C_U * v;
    const double tol = is_double_build() ? 1e-15 : 1e-6;
    CHECK(near_d((double)u, valve_limit(raw), tol));
    if (raw < (double)PAM_FTC_U_L_MIN - tol * (1.0 + fabs((double)PAM_FTC_U_L_MIN))) {
        CHECK(u == PAM_FTC_U_L_MIN);
    }
    if (raw > (double)PAM_FTC_U_L_MAX + tol * (1.0 + fabs((double)PAM_FTC_U_L_MAX))) {
        CHECK(u == PAM_FTC_U_L_MAX);
    }
    return 0;
}

static int test_valve_voltages(void)
{
    const double span = (double)PAM_FTC_U_L_MAX - (double)PAM_FTC_U_L_MIN;
    const double c_u = (double)PAM_FTC_C_U;
    const double vs[] = {0.0, -0.0, 0.01, -0.01, 0.1 * span / c_u, -0.1 * span / c_u,
                         ((double)PAM_FTC_U_L_MAX - (double)PAM_FTC_U0) / c_u,
                         ((double)PAM_FTC_U0 - (double)PAM_FTC_U_L_MIN) / c_u,
                         -((double)PAM_FTC_U_L_MAX - (double)PAM_FTC_U0) / c_u,
                         -((double)PAM_FTC_U0 - (double)PAM_FTC_U_L_MIN) / c_u,
                         2.0 * span / c_u, -2.0 * span / c_u, 1e6, -1e6, 1e30, -1e30};
    pam_ftc_output out;
    pam_ftc_real u_l1, u_l2;
    const pam_ftc_real sentinel = (pam_ftc_real)-12345.5;
    size_t i;
    int k;
    CHECK(PAM_FTC_U_L_MIN < PAM_FTC_U0 && PAM_FTC_U0 < PAM_FTC_U_L_MAX && PAM_FTC_C_U > (pam_ftc_real)0);
    g_what = "valve_voltages: v = vs[index]";
    for (i = 0; i < sizeof vs / sizeof vs[0]; ++i) {
        g_index = (int)i;
        fill_out_sentinel(&out);
        out.v = (pam_ftc_real)vs[i];
        CHECK(pam_ftc_valve_voltages(&out, &u_l1, &u_l2) == PAM_FTC_OK);
        CHECK(u_l1 >= PAM_FTC_U_L_MIN && u_l1 <= PAM_FTC_U_L_MAX);
        CHECK(u_l2 >= PAM_FTC_U_L_MIN && u_l2 <= PAM_FTC_U_L_MAX);
        CHECK(out.v > (pam_ftc_real)0 ? u_l1 >= u_l2 : (out.v < (pam_ftc_real)0 ? u_l1 <= u_l2 : u_l1 == u_l2));
        CHECK(valve_check(u_l1, (double)out.v, 1.0) == 0);
        CHECK(valve_check(u_l2, (double)out.v, -1.0) == 0);
        if (vs[i] == 0.0) {
            CHECK(u_l1 == PAM_FTC_U0 && u_l2 == PAM_FTC_U0);
        }
        if (vs[i] >= 1e6) {
            CHECK(u_l1 == PAM_FTC_U_L_MAX && u_l2 == PAM_FTC_U_L_MIN);
        } else if (vs[i] <= -1e6) {
            CHECK(u_l1 == PAM_FTC_U_L_MIN && u_l2 == PAM_FTC_U_L_MAX);
        }
    }
    g_what = "valve_voltages: v set to non-finite value index";
    for (k = 0; k < N_NONFINITE; ++k) {
        g_index = k;
        out.v = nonfinite(k);
        u_l1 = sentinel;
        u_l2 = sentinel;
        CHECK(pam_ftc_valve_voltages(&out, &u_l1, &u_l2) == PAM_FTC_ERR_INPUT);
        CHECK(u_l1 == sentinel && u_l2 == sentinel);
    }
    g_what = "";
    g_index = -1;
    out.v = (pam_ftc_real)0.25;
    u_l1 = sentinel;
    u_l2 = sentinel;
    CHECK(pam_ftc_valve_voltages(NULL, &u_l1, &u_l2) == PAM_FTC_ERR_ARG);
    CHECK(pam_ftc_valve_voltages(&out, NULL, &u_l2) == PAM_FTC_ERR_ARG);
    CHECK(pam_ftc_valve_voltages(&out, &u_l1, NULL) == PAM_FTC_ERR_ARG);
    CHECK(pam_ftc_valve_voltages(NULL, NULL, NULL) == PAM_FTC_ERR_ARG);
    CHECK(u_l1 == sentinel && u_l2 == sentinel && out.v == (pam_ftc_real)0.25);
    /* out->v is read before anything is written: u_l1 may be out.v itself */
    CHECK(pam_ftc_valve_voltages(&out, &out.v, &u_l2) == PAM_FTC_OK);
    CHECK(valve_check(out.v, 0.25, 1.0) == 0 && valve_check(u_l2, 0.25, -1.0) == 0);
    /* after a refused step (out.v = 0) both valves get u0 */
    {
        pam_ftc_gains g;
        pam_ftc_state st;
        pam_ftc_input in;
        CHECK(prepare(&g, &st, &in) == 0);
        in.x1 = (pam_ftc_real)NAN;
        fill_out_sentinel(&out);
        CHECK(pam_ftc_step(&st, &in, &out) == PAM_FTC_ERR_INPUT);
        CHECK(pam_ftc_valve_voltages(&out, &u_l1, &u_l2) == PAM_FTC_OK);
        CHECK(u_l1 == PAM_FTC_U0 && u_l2 == PAM_FTC_U0);
    }
    return 0;
}

int main(void)
{
    RUN(test_gains_default);
    RUN(test_init);
    RUN(test_first_step_and_run);
    RUN(test_distinct_gains);
    RUN(test_step_null_args);
    RUN(test_step_bad_gains);
    RUN(test_set_gains);
    RUN(test_corrupted_coefficients);
    RUN(test_step_bad_input);
    RUN(test_step_bad_state);
    RUN(test_step_range);
    RUN(test_valve_voltages);
#ifdef PAM_FTC_EPS_W
#define VARIANT_ROBUST ", robust sampled"
#else
#define VARIANT_ROBUST ""
#endif
#ifdef PAM_FTC_V_MAX
#define VARIANT_SATURATE ", saturated"
#else
#define VARIANT_SATURATE ""
#endif
    printf("test_api: all checks passed (%s precision, regressor %s, discretization %s%s%s)\n",
           PAM_FTC_PRECISION, PAM_FTC_REGRESSOR, PAM_FTC_DISCRETIZATION, VARIANT_ROBUST, VARIANT_SATURATE);
    return 0;
}
