/*
 * pam_ftc_valve_voltages (eqs 2-3), by Eva on classes of out->v that together cover every float
 * (valid, separated pointers, or NULL ones):
 *   v finite                      -> PAM_FTC_OK, u_l1 and u_l2 in [PAM_FTC_U_L_MIN, PAM_FTC_U_L_MAX]
 *   v = +-0 (a refused step's v)  -> PAM_FTC_OK, u_l1 = u_l2 = PAM_FTC_U0
 *   v NaN, +inf or -inf           -> PAM_FTC_ERR_INPUT, nothing written
 *   a NULL pointer (any v)        -> PAM_FTC_ERR_ARG, nothing written
 * "Nothing written": both results keep the sentinel they held before the call.
 *
 * isfinite has the body of ieee_class.c (eva_common.h).
 */
#include "eva_common.h"

#define SENTINEL ((pam_ftc_real)-12345.5)

/* The assertions, one function each (Eva checks each in every call's context). */
static void f_valves_ok(int r, pam_ftc_real a, pam_ftc_real b)
{
    /*@ assert f_valves_ok: r == PAM_FTC_OK && PAM_FTC_U_L_MIN <= a <= PAM_FTC_U_L_MAX
                            && PAM_FTC_U_L_MIN <= b <= PAM_FTC_U_L_MAX; */
}
static void f_valves_zero(int r, pam_ftc_real a, pam_ftc_real b)
{
    /*@ assert f_valves_zero: r == PAM_FTC_OK && a == PAM_FTC_U0 && b == PAM_FTC_U0; */
}
static void f_valves_input(int r, pam_ftc_real a, pam_ftc_real b)
{
    /*@ assert f_valves_input: r == PAM_FTC_ERR_INPUT && a == SENTINEL && b == SENTINEL; */
}
static void f_valves_null(int r, pam_ftc_real a, pam_ftc_real b)
{
    /*@ assert f_valves_null: r == PAM_FTC_ERR_ARG && a == SENTINEL && b == SENTINEL; */
}

static pam_ftc_output out;
static pam_ftc_real u_l1, u_l2;
static int rc;

/* out->v takes value x (every other member arbitrary); the results start at the sentinel */
#define CALL(x) do { ANY(out); out.v = (x); u_l1 = SENTINEL; u_l2 = SENTINEL; \
                     rc = pam_ftc_valve_voltages(&out, &u_l1, &u_l2); } while (0)

int main(void)
{
    CALL(NEGATIVE()); f_valves_ok(rc, u_l1, u_l2);
    CALL(ZERO());     f_valves_ok(rc, u_l1, u_l2);
    CALL(POSITIVE()); f_valves_ok(rc, u_l1, u_l2);
    CALL(ZERO());     f_valves_zero(rc, u_l1, u_l2);
    CALL(NAN_());     f_valves_input(rc, u_l1, u_l2);
    CALL(PINF());     f_valves_input(rc, u_l1, u_l2);
    CALL(NINF());     f_valves_input(rc, u_l1, u_l2);

    ANY(out); u_l1 = SENTINEL; u_l2 = SENTINEL;
    rc = pam_ftc_valve_voltages(NULL, &u_l1, &u_l2);
    f_valves_null(rc, u_l1, u_l2);
    rc = pam_ftc_valve_voltages(&out, NULL, &u_l2);
    f_valves_null(rc, u_l1, u_l2);
    rc = pam_ftc_valve_voltages(&out, &u_l1, NULL);
    f_valves_null(rc, u_l1, u_l2);
    return rc;
}
