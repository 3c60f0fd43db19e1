/*
 * pam_ftc.h -- GENERATED FILE, DO NOT EDIT. Regenerate with `make regenerate`.
 *
 * Build with -ffp-contract=off (GCC, Clang). GCC's GNU C default fuses a*b + c into FMAs where the
 * target has them and changes the bits (README: by how much). -std, -O, the float ABI and
 * -ffreestanding do not change them; -ffast-math and x87 excess precision would.
 *
 * Generator: pam-ftc codegen 0.1.0, template pam_ftc.h.j2; CasADi 3.8.2
 * Params:    paper.toml, SHA-256 9cf111c2594f9e5d13a4f01332d02fc58595498ce42be8b5908ff228828c5a90
 * Variant:   regressor "paper", discretization "euler", single precision (float)
 *
 * Robust adaptive fault-tolerant angle-tracking controller for a joint driven by two pneumatic
 * artificial muscles (Ma, Yan, Zhao, Ji), eqs (18)-(22), corrected as in
 * generated/derivation/report.md (tanh in (20); see the regressor above).
 */
#ifndef PAM_FTC_H
#define PAM_FTC_H

/*
 * Build: -ffp-contract=off, as the banner says (CMakeLists.txt here sets it for pam_ftc.c). GCC's GNU C
 * default (-ffp-contract=fast) contracts into FMAs on the Cortex-M4F and on x86 with -mfma. No -std, -O,
 * float ABI or -ffreestanding choice changes the results.
 * Links without libm under any flags: every math function it calls is defined in generated/c_f32/pam_ftc.c.
 *
 * Contract
 * --------
 * pam_ftc_set_gains() validates the gains once and stores the constants the step derives from them
 * (k[] below); pam_ftc_init() does the same and sets the estimates to the params file's start.
 * pam_ftc_step() is one sample of the controller. From the estimates held at the start of the
 * call and the gains last set it computes
 *     e1 = x1 - yd,  e2 = x2 - yd_dot,  s = lambda_s*e1 + e2                          (8), (9)
 *     phi = [e2, x1, 1] ("paper") or [e2, x1, yd_ddot] ("reference")                 (13)
 *     v_a = -p_hat^T phi,  w = [1, ||x||, ||x||^2, |v_a|],  ||x|| = sqrt(x1^2 + x2^2)  (19), (17)
 *     v_r = -(G_hat^T w) * tanh(s * G_hat^T w / eps_v)                                (20)
 *     v   = -gamma0*s + v_a + v_r                                                     (18)
 * writes out->v and out->s, then advances the estimates by one sample of length ts:
 *     p_hat += ts*(gamma1*s*phi - h1*gamma1*p_hat)                                    (21), Euler
 *     G_hat += ts*(gamma2*|s|*w - h2*gamma2*G_hat)                                    (22), Euler
 *
 * pam_ftc_set_gains / pam_ftc_init: PAM_FTC_ERR_ARG (a NULL pointer) or PAM_FTC_ERR_GAINS (a gain not
 * finite or not > 0) leave *st untouched, so a controller running with valid gains keeps them.
 * Change gains at run time only through pam_ftc_set_gains (it keeps the estimates).
 *
 * pam_ftc_step: errors leave *st untouched. For every code but PAM_FTC_ERR_ARG, out->v = out->s = 0
 * (a safe command); PAM_FTC_ERR_ARG writes nothing. Checked in this order:
 *     PAM_FTC_ERR_ARG    a NULL pointer
 *     PAM_FTC_ERR_GAINS  *st holds no valid gains (pam_ftc_init / pam_ftc_set_gains never succeeded on it)
 *     PAM_FTC_ERR_INPUT  an input member not finite
 *     PAM_FTC_ERR_STATE  an estimate in *st not finite (a corrupted state)
 *     PAM_FTC_ERR_RANGE  finite inputs whose result would not be finite in this precision
 *                        (e.g. ||x||^2 overflowing), or whose tanh argument's dividend
 *                        s*G_hat^T w overflows (tanh would then see +-inf whatever eps_v is, and
 *                        v could be wrong though finite); the estimates are not advanced
 * The outcome is as if checked in this order; the step computes first and accepts on one test, a
 * sum proven (at generation, codegen/certify.py) to be finite only if every check passes (pam_ftc.c
 * says which terms); it diagnoses only a refused sample. The test does not trust k[]: whatever its
 * contents, an OK step has finite outputs and estimates (a k[] that set_gains did not write can
 * only turn a sample into PAM_FTC_ERR_RANGE). So the estimates never become non-finite.
 *
 * Properties: C99, no heap, no stdio, no file-scope mutable state; reentrant (all state is in
 * the caller's pam_ftc_state). Only this file's float type is used.
 * Pointers: *st, *in and *out must not overlap (the step writes *st and *out on success). *in is only
 * read; *out is only written (its old contents never matter); *st is written only on PAM_FTC_OK.
 * Arithmetic: non-trapping IEEE 754 (the C default) is required. The step computes before it
 * validates, so on an input it refuses (non-finite, or overflowing) it meets inf and NaN on the way,
 * and an accepted sample may overflow an intermediate it then handles (tanh's argument to +-inf, where
 * tanh = +-1). With FE_OVERFLOW, FE_INVALID or
 * FE_DIVBYZERO traps enabled such calls raise SIGFPE instead of returning. The params file's closed
 * loop raises none of the three (tests/test_api_rules.py).
 * Single-precision arithmetic only, with the file's own tanh, sqrt, |x|
 * (pam_ftc_tanhf, ...; no libm); every literal carries the f suffix.
 * The double (generated/c) and single (generated/c_f32) builds share every name: to link
 * both, or two controllers, into one image, generate them with python -m codegen --prefix NAME.
 * Units: rad, rad/s, V, s, as in paper.toml; no length, mass or pressure enters the
 * controller, so these hold whatever unit set the params file's physical constants use.
 */

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Scalar type of this build. */
typedef float pam_ftc_real;

#define PAM_FTC_OK        0
#define PAM_FTC_ERR_ARG   1  /* a NULL pointer */
#define PAM_FTC_ERR_GAINS 2  /* a gain not finite or not > 0 */
#define PAM_FTC_ERR_INPUT 3  /* an input not finite */
#define PAM_FTC_ERR_STATE 4  /* an estimate in the state not finite */
#define PAM_FTC_ERR_RANGE 5  /* the result would not be finite in this precision */

#define PAM_FTC_N_P_HAT 3
#define PAM_FTC_N_G_HAT 4
#define PAM_FTC_N_K 7  /* constants derived from the gains, in pam_ftc_state.k */
#define PAM_FTC_READY 0x50414D46u  /* pam_ftc_state.ready once valid gains are set */
#define PAM_FTC_REGRESSOR "paper"
#define PAM_FTC_DISCRETIZATION "euler"
#define PAM_FTC_PRECISION "single"
#define PAM_FTC_ROBUST "paper"
#define PAM_FTC_SATURATE 0
/* For a boot log: which generator made this file, from which params file (SHA-256 of its bytes). */
#define PAM_FTC_GENERATOR_VERSION "0.1.0"
#define PAM_FTC_PARAMS_SHA256 "9cf111c2594f9e5d13a4f01332d02fc58595498ce42be8b5908ff228828c5a90"

/* The valves, eqs (2)-(3), from paper.toml: pam_ftc_valve_voltages() gives muscle 1 the voltage
 * u_l1 = PAM_FTC_U0 + PAM_FTC_C_U*u and muscle 2 u_l2 = PAM_FTC_U0 - PAM_FTC_C_U*u, each limited to the
 * valve's physical range [PAM_FTC_U_L_MIN, PAM_FTC_U_L_MAX]. */
#define PAM_FTC_U0 0.5f  /* [V] eqs (2)-(3): bias voltage of both valves ([physical] u0) */
#define PAM_FTC_C_U 1.0f  /* [V/V] eqs (2)-(3): voltage coefficient: u_l1 = u0 + c_u*u, u_l2 = u0 - c_u*u ([physical] c_u) */
#define PAM_FTC_U_L_MIN 0.0f  /* [V] eqs (2)-(3): lowest voltage a valve takes ([actuator] u_l_min) */
#define PAM_FTC_U_L_MAX 2.0f  /* [V] eqs (2)-(3): highest voltage a valve takes ([actuator] u_l_max) */

/** Gains of eqs (9), (18)-(22) and the sample period; each must be finite and > 0. */
typedef struct {
    pam_ftc_real lambda_s;  /* [1/s] eq (9): slope of the filtered error s = lambda_s*e1 + e2 */
    pam_ftc_real gamma0;  /* [V*s/rad] eq (18): feedback gain on s in v = -gamma0*s + v_a + v_r */
    pam_ftc_real gamma1;  /* [1/s per unit of s*phi] eq (21): adaptation gain of p_hat */
    pam_ftc_real gamma2;  /* [1/s per unit of |s|*w] eq (22): adaptation gain of G_hat */
    pam_ftc_real h1;  /* [1] eq (21): leakage of p_hat (p_hat decays at rate h1*gamma1) */
    pam_ftc_real h2;  /* [1] eq (22): leakage of G_hat (G_hat decays at rate h2*gamma2) */
    pam_ftc_real eps_v;  /* [V*rad/s] eq (20): smoothing width of the robust term tanh(s*G_hat^T w/eps_v) */
    pam_ftc_real ts;  /* [s] eq (21-22): sample period: the estimates advance by ts per call */
} pam_ftc_gains;

/** The controller's memory: the adaptive estimates, advanced by every pam_ftc_step(), and the
 *  constants pam_ftc_set_gains() derived from the gains (read-only for the caller):
 *      k[0] = lambda_s
 *      k[1] = gamma0
 *      k[2] = gamma1*ts
 *      k[3] = 1 - gamma1*ts*h1
 *      k[4] = gamma2*ts
 *      k[5] = 1 - gamma2*ts*h2
 *      k[6] = eps_v
 */
typedef struct {
    pam_ftc_real p_hat[3];  /* [V/(rad/s), V/rad, V (paper) or V*s^2/rad (reference)] eq (19, 21): estimate of p, the regressor weights of v_a = -p_hat^T phi */
    pam_ftc_real g_hat[4];  /* [V, V/rad, V/rad^2, 1] eq (20, 22): estimate of G = [lambda0, lambda1, lambda2, beta], the robust term's bound weights */
    pam_ftc_real k[PAM_FTC_N_K];  /* set by pam_ftc_set_gains / pam_ftc_init */
    uint32_t ready;               /* PAM_FTC_READY once valid gains are set */
} pam_ftc_state;

/** Measurements and reference of one sample. */
typedef struct {
    pam_ftc_real x1;  /* [rad] eq (7): measured joint angle theta */
    pam_ftc_real x2;  /* [rad/s] eq (7): measured joint angular velocity */
    pam_ftc_real yd;  /* [rad] eq (8): reference angle x_{1,d} */
    pam_ftc_real yd_dot;  /* [rad/s] eq (8): reference velocity x_{2,d} = d/dt yd */
    pam_ftc_real yd_ddot;  /* [rad/s^2] eq (8): reference acceleration d/dt x_{2,d} (used by the 'reference' regressor) */
} pam_ftc_input;

/** Results of one sample. */
typedef struct {
    pam_ftc_real v;  /* [V] eq (18): v = -gamma0*s + v_a + v_r: the differential command u of eqs (2)-(3), V (under a fault the valves receive rho*v + phi; pam_ftc_valve_voltages gives u_l1, u_l2) */
    pam_ftc_real s;  /* [rad/s] eq (9): filtered tracking error s = lambda_s*(x1 - yd) + (x2 - yd_dot) */
} pam_ftc_output;

/** Fill *g with the params file's gains (paper.toml). Does nothing if g is NULL. */
void pam_ftc_gains_default(pam_ftc_gains *g);

/** Validate *g and store its derived constants in st->k; the estimates are kept. PAM_FTC_ERR_ARG if a
 *  pointer is NULL, PAM_FTC_ERR_GAINS (state untouched) if *g is invalid; else PAM_FTC_OK. */
int pam_ftc_set_gains(pam_ftc_state *st, const pam_ftc_gains *g);

/** pam_ftc_set_gains(), then the estimates := the params file's p_hat(0), G_hat(0) (only on PAM_FTC_OK). */
int pam_ftc_init(pam_ftc_state *st, const pam_ftc_gains *g);

/** One controller sample, as the contract above says. Returns PAM_FTC_OK or an error code. */
int pam_ftc_step(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out);

/** The two valve voltages of eqs (2)-(3) for the command out->v of a step (a failed step's v = 0 gives
 *  both u0):
 *      *u_l1 = PAM_FTC_U0 + PAM_FTC_C_U*u   muscle 1: contraction eps1 = eps0 + r*theta/l0, it pulls theta positive
 *      *u_l2 = PAM_FTC_U0 - PAM_FTC_C_U*u   muscle 2: contraction eps2 = eps0 - r*theta/l0, it pulls theta negative
 *  (J*theta_ddot + b_v*theta_dot + d = (F1 - F2)*r), each limited to the valve's physical range
 *  [PAM_FTC_U_L_MIN, PAM_FTC_U_L_MAX]; a voltage so limited is exactly that bound. out->v is the
 *  differential command u of eqs (2)-(3) as the controller sends it: an actuator fault, if any, acts
 *  between, and the valves then receive u = rho*v + phi, which the firmware cannot know.
 *  PAM_FTC_ERR_ARG if a pointer is NULL, PAM_FTC_ERR_INPUT if out->v is not finite (nothing written in
 *  either case); else PAM_FTC_OK. out->v is read before anything is written (u_l1 may point into *out). */
int pam_ftc_valve_voltages(const pam_ftc_output *out, pam_ftc_real *u_l1, pam_ftc_real *u_l2);

#ifdef __cplusplus
}
#endif

#endif /* PAM_FTC_H */
