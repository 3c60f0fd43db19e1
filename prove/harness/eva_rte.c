/*
 * Absence of run-time errors: Eva runs the API functions on every content of their arguments
 * (every bit of every gain, input, estimate, k[], ready and output; valid, separated pointers) and on
 * NULL pointers. IEEE semantics (-warn-special-float none): NaN and infinities are values. 0 alarms needed.
 * The single build's tanh is taken at its contract here (-eva-use-spec); eva_tanh.c proves that
 * contract and tanh's own absence of run-time errors on every float.
 */
#include "eva_common.h"

int main(void)
{
    pam_ftc_state st;
    pam_ftc_gains g;
    pam_ftc_input in;
    pam_ftc_output out;
    pam_ftc_real u_l1, u_l2;
    int rc;

    ANY(st); ANY(g);
    rc = pam_ftc_set_gains(&st, &g);
    ANY(st); ANY(g);
    rc += pam_ftc_init(&st, &g);
    ANY(st); ANY(in); ANY(out);
    rc += pam_ftc_step(&st, &in, &out);
    rc += pam_ftc_set_gains(NULL, &g) + pam_ftc_set_gains(&st, NULL) + pam_ftc_init(NULL, &g);
    rc += pam_ftc_step(NULL, &in, &out) + pam_ftc_step(&st, NULL, &out) + pam_ftc_step(&st, &in, NULL);
    pam_ftc_gains_default(&g);
    pam_ftc_gains_default(NULL);
    ANY(out);
    rc += pam_ftc_valve_voltages(&out, &u_l1, &u_l2);
    rc += pam_ftc_valve_voltages(NULL, &u_l1, &u_l2) + pam_ftc_valve_voltages(&out, NULL, &u_l2)
        + pam_ftc_valve_voltages(&out, &u_l1, NULL);
    return rc;
}
