/*
 * The contract of the generated C API in ACSL, proven by Frama-C WP (python -m prove; plan.py lists
 * every property and who proves it).
 *
 * One translation unit with the generated pam_ftc.c, which it includes, so that it can give contracts
 * to that file's static helpers (a contract on a prototype before the definition belongs to the
 * definition). prove/ passes -I <build folder>, and -DPROVE_F32 for the single-precision build, whose
 * tanh, sqrt and |x| are static functions of pam_ftc.c (the double build calls libm's).
 *
 * The contract is stated on wrappers (prove_step, prove_set_gains) that call the API on four distinct
 * objects whose contents are arbitrary: the pointers are valid and separated, as the contract requires.
 * WP inlines pam_ftc_step, pam_ftc_set_gains and the step's slow path and tail into them.
 *
 * ACSL compares floats as values: "==" below is ACSL equality of the members' values, the strongest
 * equality WP's IEEE model can state (it has one NaN and no payload bits).
 */
#include "pam_ftc.h"
#include <math.h>
#include <stddef.h>

/*@ predicate est_same{L1, L2}(pam_ftc_state *st) =
        \at(st->p_hat[0], L1) == \at(st->p_hat[0], L2) && \at(st->p_hat[1], L1) == \at(st->p_hat[1], L2)
     && \at(st->p_hat[2], L1) == \at(st->p_hat[2], L2)
     && \at(st->g_hat[0], L1) == \at(st->g_hat[0], L2) && \at(st->g_hat[1], L1) == \at(st->g_hat[1], L2)
     && \at(st->g_hat[2], L1) == \at(st->g_hat[2], L2) && \at(st->g_hat[3], L1) == \at(st->g_hat[3], L2);

    predicate k_same{L1, L2}(pam_ftc_state *st) =
        \at(st->k[0], L1) == \at(st->k[0], L2) && \at(st->k[1], L1) == \at(st->k[1], L2)
     && \at(st->k[2], L1) == \at(st->k[2], L2) && \at(st->k[3], L1) == \at(st->k[3], L2)
     && \at(st->k[4], L1) == \at(st->k[4], L2) && \at(st->k[5], L1) == \at(st->k[5], L2)
     && \at(st->k[6], L1) == \at(st->k[6], L2);

    predicate state_same{L1, L2}(pam_ftc_state *st) =
        est_same{L1, L2}(st) && k_same{L1, L2}(st) && \at(st->ready, L1) == \at(st->ready, L2);

    predicate est_finite(pam_ftc_state *st) =
        \is_finite(st->p_hat[0]) && \is_finite(st->p_hat[1]) && \is_finite(st->p_hat[2])
     && \is_finite(st->g_hat[0]) && \is_finite(st->g_hat[1]) && \is_finite(st->g_hat[2])
     && \is_finite(st->g_hat[3]);

    predicate gain_ok(pam_ftc_real x) = \is_finite(x) && x > 0;

    predicate gains_ok(pam_ftc_gains *g) =
        gain_ok(g->lambda_s) && gain_ok(g->gamma0) && gain_ok(g->gamma1) && gain_ok(g->gamma2)
     && gain_ok(g->h1) && gain_ok(g->h2) && gain_ok(g->eps_v) && gain_ok(g->ts);
*/

#ifdef PROVE_F32
/* The single build's own math: pure functions of their argument (Eva's output analysis checks that
 * they write nothing outside their locals). */
/*@ assigns \nothing; */
static pam_ftc_real pam_ftc_tanhf(pam_ftc_real x);
/*@ assigns \nothing; */
static pam_ftc_real pam_ftc_fabsf(pam_ftc_real x);
/*@ assigns \nothing; */
static pam_ftc_real pam_ftc_sqrtf(pam_ftc_real x);
#else
/* libm's sqrt, |x| and tanh. The step calls them on any value (it computes first and validates
 * after), which IEEE-754 allows; Frama-C's libc contracts require finite arguments, so the calls are
 * renamed to these declarations, whose contract (a function of the argument, writing nothing) is an
 * assumption on the C library. */
/*@ assigns \result \from x; */
extern double prove_sqrt(double x);
/*@ assigns \result \from x; */
extern double prove_fabs(double x);
/*@ assigns \result \from x; */
extern double prove_tanh(double x);
#define sqrt prove_sqrt
#define fabs prove_fabs
#define tanh prove_tanh
#endif

/*@ assigns \nothing; */
static int pam_ftc_all_finite(const pam_ftc_real *x, int n);

/*@ requires \valid_read(g);
    assigns \nothing;
    ensures valid_iff: \result != 0 <==> gains_ok(g); */
static int pam_ftc_gains_valid(const pam_ftc_gains *g);

/*@ assigns \nothing;
    ensures diagnose_range: PAM_FTC_ERR_INPUT <= \result <= PAM_FTC_ERR_RANGE; */
static int pam_ftc_diagnose(const pam_ftc_state *st, const pam_ftc_input *in);

#include "pam_ftc.c"

pam_ftc_state prove_st;
pam_ftc_input prove_in;
pam_ftc_output prove_out;
pam_ftc_gains prove_g;

/*@ ensures a_rc_range: PAM_FTC_OK <= \result <= PAM_FTC_ERR_RANGE;
    ensures b_ok_s_estimates: \result == PAM_FTC_OK ==> \is_finite(prove_out.s) && est_finite(&prove_st);
    ensures b_ok_v: \result == PAM_FTC_OK ==> \is_finite(prove_out.v);
    ensures c_err_state: \result != PAM_FTC_OK ==> state_same{Pre, Post}(&prove_st);
    ensures c_err_output: \result != PAM_FTC_OK ==> prove_out.v == 0 && prove_out.s == 0; */
int prove_step(void) { return pam_ftc_step(&prove_st, &prove_in, &prove_out); }

/*@ behavior invalid_gains:
      assumes !gains_ok(&prove_g);
      ensures e_invalid: \result == PAM_FTC_ERR_GAINS && state_same{Pre, Post}(&prove_st);
    behavior valid_gains:
      assumes gains_ok(&prove_g);
      ensures e_valid: \result == PAM_FTC_OK && prove_st.ready == PAM_FTC_READY && est_same{Pre, Post}(&prove_st);
    complete behaviors;
    disjoint behaviors; */
int prove_set_gains(void) { return pam_ftc_set_gains(&prove_st, &prove_g); }
