/* null_step.c -- a step that does nothing: the harness's own per-call cost (python -m bench). */
#include "pam_ftc.h"

int bench_null_set_gains(pam_ftc_state *st, const pam_ftc_gains *g)
{
    (void)st;
    (void)g;
    return PAM_FTC_OK;
}

int bench_null_step(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
{
    (void)st;
    (void)in;
    (void)out;
    return PAM_FTC_OK;
}
