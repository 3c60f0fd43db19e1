/*
 * The error order of pam_ftc_step (contract (d)), by Eva on classes of values that together cover
 * every state and input with valid, separated pointers:
 *   NULL pointer                                   -> PAM_FTC_ERR_ARG
 *   st->ready != PAM_FTC_READY                     -> PAM_FTC_ERR_GAINS
 *   ready, an input not finite                     -> PAM_FTC_ERR_INPUT
 *   ready, every input finite, an estimate not     -> PAM_FTC_ERR_STATE
 * Every value not named is arbitrary (every bit pattern). "Not finite" is three classes (NaN, +inf,
 * -inf); where the step multiplies the non-finite value by a k[] constant before the test sees it,
 * that constant is split into its six sign classes (> 0, < 0, +-0, NaN, +inf, -inf), so that Eva's
 * intervals keep the product non-finite. A class Eva cannot decide leaves its assertion unknown:
 * the run then proves nothing about it, never a wrong thing.
 *
 * isfinite and isnan have the bodies of ieee_class.c (eva_common.h).
 */
#include "eva_common.h"

/* The assertions, one function each (ACSL in a macro would be lost with the comments): Eva checks
 * an assertion in every call's context, so it is valid only if it holds after every call. */
static void d_null(int r) { /*@ assert d_null: r == PAM_FTC_ERR_ARG; */ }
static void d_not_ready(int r) { /*@ assert d_not_ready: r == PAM_FTC_ERR_GAINS; */ }
static void d_input(int r) { /*@ assert d_input: r == PAM_FTC_ERR_INPUT; */ }
static void d_state(int r) { /*@ assert d_state: r == PAM_FTC_ERR_STATE; */ }

static pam_ftc_state st;
static pam_ftc_input in;
static pam_ftc_output out;
static int rc;

/* ready, every other member arbitrary */
#define READY() do { ANY(st); ANY(in); ANY(out); st.ready = PAM_FTC_READY; } while (0)
/* ... and every input finite */
#define INPUTS_FINITE() do { in.x1 = FINITE(); in.x2 = FINITE(); in.yd = FINITE(); \
                             in.yd_dot = FINITE(); in.yd_ddot = FINITE(); } while (0)
#define STEP() (rc = pam_ftc_step(&st, &in, &out))

/* member m takes value v; for each of the six sign classes of k[j] (which multiplies it) */
#define INPUT_BAD(m, v) do { READY(); in.m = (v); STEP(); d_input(rc); } while (0)
#define INPUT_BAD_K(m, v, j) do { \
        READY(); in.m = (v); st.k[j] = POSITIVE(); STEP(); d_input(rc); \
        READY(); in.m = (v); st.k[j] = NEGATIVE(); STEP(); d_input(rc); \
        READY(); in.m = (v); st.k[j] = ZERO(); STEP();     d_input(rc); \
        READY(); in.m = (v); st.k[j] = NAN_(); STEP();     d_input(rc); \
        READY(); in.m = (v); st.k[j] = PINF(); STEP();     d_input(rc); \
        READY(); in.m = (v); st.k[j] = NINF(); STEP();     d_input(rc); \
    } while (0)
#define INPUT_ALL(m) do { INPUT_BAD(m, NAN_()); INPUT_BAD(m, PINF()); INPUT_BAD(m, NINF()); } while (0)
#define INPUT_ALL_K(m, j) do { INPUT_BAD(m, NAN_()); INPUT_BAD_K(m, PINF(), j); INPUT_BAD_K(m, NINF(), j); } while (0)

#define EST_BAD_K(lv, v, j) do { \
        READY(); INPUTS_FINITE(); lv = (v); st.k[j] = POSITIVE(); STEP(); d_state(rc); \
        READY(); INPUTS_FINITE(); lv = (v); st.k[j] = NEGATIVE(); STEP(); d_state(rc); \
        READY(); INPUTS_FINITE(); lv = (v); st.k[j] = ZERO(); STEP();     d_state(rc); \
        READY(); INPUTS_FINITE(); lv = (v); st.k[j] = NAN_(); STEP();     d_state(rc); \
        READY(); INPUTS_FINITE(); lv = (v); st.k[j] = PINF(); STEP();     d_state(rc); \
        READY(); INPUTS_FINITE(); lv = (v); st.k[j] = NINF(); STEP();     d_state(rc); \
    } while (0)
#define EST_ALL_K(lv, j) do { \
        READY(); INPUTS_FINITE(); lv = NAN_(); STEP(); d_state(rc); \
        EST_BAD_K(lv, PINF(), j); EST_BAD_K(lv, NINF(), j); } while (0)

/* the k[] constant that multiplies each input / estimate on its way to the test (pam_ftc.c:
 * x1 and yd through k[0]*(x1 - yd); p_hat through k[3]; g_hat through k[5]) */
#ifndef K_INPUT
#define K_INPUT 0
#endif
#ifndef K_P_HAT
#define K_P_HAT 3
#endif
#ifndef K_G_HAT
#define K_G_HAT 5
#endif

int main(void)
{
    ANY(st); ANY(in); ANY(out);
    rc = pam_ftc_step(NULL, &in, &out);
    d_null(rc);
    rc = pam_ftc_step(&st, NULL, &out);
    d_null(rc);
    rc = pam_ftc_step(&st, &in, NULL);
    d_null(rc);

    ANY(st); ANY(in); ANY(out);
    st.ready = Frama_C_unsigned_int_interval(0u, PAM_FTC_READY - 1u);
    STEP();
    d_not_ready(rc);
    ANY(st); ANY(in); ANY(out);
    st.ready = Frama_C_unsigned_int_interval(PAM_FTC_READY + 1u, 0xffffffffu);
    STEP();
    d_not_ready(rc);

    INPUT_ALL_K(x1, K_INPUT);
    INPUT_ALL(x2);
    INPUT_ALL_K(yd, K_INPUT);
    INPUT_ALL(yd_dot);
    INPUT_ALL(yd_ddot);

    EST_ALL_K(st.p_hat[0], K_P_HAT);
    EST_ALL_K(st.p_hat[1], K_P_HAT);
    EST_ALL_K(st.p_hat[2], K_P_HAT);
    EST_ALL_K(st.g_hat[0], K_G_HAT);
    EST_ALL_K(st.g_hat[1], K_G_HAT);
    EST_ALL_K(st.g_hat[2], K_G_HAT);
    EST_ALL_K(st.g_hat[3], K_G_HAT);
    return rc;
}
