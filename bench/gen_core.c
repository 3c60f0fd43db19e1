/*
 * gen_core.c -- the generated numeric core alone (python -m bench, variants gen_*_core).
 *
 * Includes the generated pam_ftc.c verbatim (-I generated/c or generated/c_f32) and exposes its
 * static pam_ftc_core() behind the pam_ftc.h API without any validation or isfinite check: the
 * generated arithmetic on the same footing as CasADi's and SymPy's emitted code and bl_step_noval.
 */
#ifndef BENCH_GEN_CORE_INCLUDED_ALREADY  /* bench_m4 includes pam_ftc.c itself, under another step name */
#include "pam_ftc.c"
#endif

int bench_gen_core_step(pam_ftc_state *st, const pam_ftc_gains *g, const pam_ftc_input *in, pam_ftc_output *out)
{
    pam_ftc_real res[PAM_FTC_N_RES];
    int i;
    pam_ftc_core(in, st, g, res);
    out->v = res[PAM_FTC_RES_V];
    out->s = res[PAM_FTC_RES_S];
    for (i = 0; i < PAM_FTC_N_P_HAT; ++i) {
        st->p_hat[i] = res[PAM_FTC_RES_P_HAT_NEXT + i];
    }
    for (i = 0; i < PAM_FTC_N_G_HAT; ++i) {
        st->g_hat[i] = res[PAM_FTC_RES_G_HAT_NEXT + i];
    }
    return PAM_FTC_OK;
}
