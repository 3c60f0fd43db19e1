/*
 * The single build's tanh (a static function of pam_ftc.c) on every float, in four classes that Eva
 * keeps apart (NaN, +inf, -inf, every finite float): 0 alarms needed. The API run (eva_rte.c) takes
 * tanh at its contract (a pure function), so its body is checked here.
 */
#include "eva_common.h"

int main(void)
{
    pam_ftc_real r = pam_ftc_tanhf(NAN_());
    r += pam_ftc_tanhf(PINF());
    r += pam_ftc_tanhf(NINF());
    r += pam_ftc_tanhf(FINITE());
    return r > (pam_ftc_real)3.0;
}
