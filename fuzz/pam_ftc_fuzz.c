/*
 * pam_ftc_fuzz.c -- libFuzzer harness for the generated controller (generated/c or generated/c_f32).
 *
 * Build (one binary per build folder; fuzz/run.py does this):
 *     clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
 *           -I generated/c fuzz/pam_ftc_fuzz.c generated/c/pam_ftc.c -lm -o pam_ftc_fuzz_c
 * Any variant's tree works (robust "paper" | "sampled", saturate or not): the record layout is the
 * same, and the valve-limit check below is compiled in when the header defines PAM_FTC_V_MAX.
 *
 * Input: the bytes are read, in native byte order, as the pam_ftc_real values of
 *     pam_ftc_gains | p_hat[PAM_FTC_N_P_HAT] g_hat[PAM_FTC_N_G_HAT] | pam_ftc_input   (8 + 7 + 5 reals)
 * i.e. 160 bytes for the double build, 80 for the float build. A shorter input is zero-filled,
 * bytes past the end are ignored. The gains and the input are handled as flat arrays of
 * pam_ftc_real (a new member only changes the record size); pam_ftc_state is not flat (it also
 * holds k[] and `ready`, which only pam_ftc_set_gains writes), so the record carries its
 * estimates only and the harness writes them into st->p_hat / st->g_hat.
 *
 * What one record is turned into (the header's way of stepping from an arbitrary pair of gains
 * and estimates): a fresh state (all zero bytes, and again all 0xA5 bytes), pam_ftc_set_gains(g),
 * the record's estimates written, pam_ftc_step(in).
 *
 * Oracle (every violation is __builtin_trap(), which libFuzzer reports as a crash):
 *   - pam_ftc_set_gains / pam_ftc_init: a NULL argument -> ERR_ARG with *st unchanged; gains
 *     non-finite or not > 0 -> ERR_GAINS with *st byte-identical (estimates, k[] and ready, also
 *     on a state that held valid gains before); valid gains -> OK, ready = PAM_FTC_READY, k[]
 *     a function of g alone (bit-identical whatever the state held), and set_gains keeps the
 *     estimates bit for bit; init gives the same k[] and finite estimates;
 *   - a step on a state never given valid gains (fresh, after a failed set_gains or init, or
 *     with a `ready` word taken from the record that is not PAM_FTC_READY) -> ERR_GAINS,
 *     out->v = out->s = 0, *st byte-identical;
 *   - a step on a state with valid gains: the code is in PAM_FTC_OK..PAM_FTC_ERR_RANGE, never
 *     ERR_ARG or ERR_GAINS; ERR_INPUT iff an input is non-finite; else ERR_STATE iff an estimate
 *     is non-finite; else OK or ERR_RANGE;
 *   - OK: out->v, out->s and every next estimate are finite; and for a saturated build (its
 *     header defines PAM_FTC_V_MAX: [actuator] saturate = true) -PAM_FTC_V_MAX <= out->v <=
 *     PAM_FTC_V_MAX, in the build's precision;
 *   - not OK: *st is bit-for-bit unchanged; and, but for ERR_ARG, out->v == out->s == 0;
 *   - no step writes k[] or ready; the const arguments are not written;
 *   - each NULL argument of the step gives ERR_ARG and writes neither *st nor *out (also
 *     before ERR_GAINS: a NULL beats a state without gains);
 *   - the step is a pure function of its arguments (a second call on a copy is bit-identical);
 *   - an OK step's next state, stepped again with the same input, is not ERR_STATE
 *     (the estimates never become non-finite);
 *   - the step does not trust k[]: with ready valid and k[] overwritten by the record's first
 *     PAM_FTC_N_K reals (the gains block, taken as raw values), every property of the two
 *     previous groups still holds (in particular no OK with a non-finite output or estimate);
 *   - pam_ftc_gains_default fills finite gains > 0 that pam_ftc_init accepts, and ignores NULL;
 *   - pam_ftc_valve_voltages of every step's output (all but ERR_ARG): OK, both voltages in
 *     [PAM_FTC_U_L_MIN, PAM_FTC_U_L_MAX], u_l1 >= u_l2 iff v >= 0 (muscle 1 pulls theta positive), both
 *     PAM_FTC_U0 after an error (v = 0); of each of the record's reals taken as v: ERR_INPUT with nothing
 *     written iff it is not finite, else OK within the range; a NULL pointer: ERR_ARG, nothing written.
 *
 * Every call into the generated API is in the section "The API under test" below.
 */
#include "pam_ftc.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define N_GAINS (sizeof(pam_ftc_gains) / sizeof(pam_ftc_real))
#define N_EST (PAM_FTC_N_P_HAT + PAM_FTC_N_G_HAT)
#define N_INPUT (sizeof(pam_ftc_input) / sizeof(pam_ftc_real))
#define N_OUTPUT (sizeof(pam_ftc_output) / sizeof(pam_ftc_real))
#define N_RECORD (N_GAINS + N_EST + N_INPUT)

/* The gains, input and output must be plain arrays of pam_ftc_real for the flat handling above,
 * and k[] is overwritten from the gains block. */
typedef char assert_gains_flat[(sizeof(pam_ftc_gains) % sizeof(pam_ftc_real)) == 0 ? 1 : -1];
typedef char assert_input_flat[(sizeof(pam_ftc_input) % sizeof(pam_ftc_real)) == 0 ? 1 : -1];
typedef char assert_output_flat[(sizeof(pam_ftc_output) % sizeof(pam_ftc_real)) == 0 ? 1 : -1];
typedef char assert_k_from_gains[(PAM_FTC_N_K <= N_GAINS) ? 1 : -1];

#define REQUIRE(cond)            \
    do {                         \
        if (!(cond)) {           \
            __builtin_trap();    \
        }                        \
    } while (0)

/* One decoded fuzz record. */
typedef struct {
    pam_ftc_gains g;
    pam_ftc_real est[N_EST];   /* p_hat then g_hat */
    pam_ftc_input in;
    pam_ftc_real raw[N_RECORD]; /* the record's reals as read (k[] overwrites come from here) */
} record;

/* ------------------------------------------------------------------------------------------ */
/* The API under test: every call into the generated code is here.                             */
/* ------------------------------------------------------------------------------------------ */

static int api_set_gains(pam_ftc_state *st, const pam_ftc_gains *g)
{
    return pam_ftc_set_gains(st, g);
}

static int api_init(pam_ftc_state *st, const pam_ftc_gains *g)
{
    return pam_ftc_init(st, g);
}

static int api_step(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
{
    return pam_ftc_step(st, in, out);
}

static void api_gains_default(pam_ftc_gains *g)
{
    pam_ftc_gains_default(g);
}

static int api_valve_voltages(const pam_ftc_output *out, pam_ftc_real *u_l1, pam_ftc_real *u_l2)
{
    return pam_ftc_valve_voltages(out, u_l1, u_l2);
}

/* ------------------------------------------------------------------------------------------ */
/* Predicates                                                                                  */
/* ------------------------------------------------------------------------------------------ */

static int all_finite(const void *p, size_t n)
{
    pam_ftc_real v[N_RECORD];
    size_t i;
    memcpy(v, p, n * sizeof(pam_ftc_real));
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

static int gains_ok(const pam_ftc_gains *g)
{
    pam_ftc_real v[N_GAINS];
    size_t i;
    memcpy(v, g, sizeof v);
    for (i = 0; i < N_GAINS; ++i) {
        if (!(isfinite(v[i]) && v[i] > (pam_ftc_real)0)) {
            return 0;
        }
    }
    return 1;
}

static int estimates_finite(const pam_ftc_state *st)
{
    return all_finite(st->p_hat, PAM_FTC_N_P_HAT) && all_finite(st->g_hat, PAM_FTC_N_G_HAT);
}

/* The estimates of a and b have the same bits. */
static int same_estimates(const pam_ftc_state *a, const pam_ftc_state *b)
{
    return memcmp(a->p_hat, b->p_hat, sizeof a->p_hat) == 0
        && memcmp(a->g_hat, b->g_hat, sizeof a->g_hat) == 0;
}

/* k[] and ready of a and b have the same bits (what only set_gains / init may write). */
static int same_gains_part(const pam_ftc_state *a, const pam_ftc_state *b)
{
    return memcmp(a->k, b->k, sizeof a->k) == 0 && a->ready == b->ready;
}

static void write_estimates(pam_ftc_state *st, const pam_ftc_real est[N_EST])
{
    memcpy(st->p_hat, est, sizeof st->p_hat);
    memcpy(st->g_hat, est + PAM_FTC_N_P_HAT, sizeof st->g_hat);
}

/* The command is within the valve limit (saturated builds; always true otherwise). */
static int v_within_limit(const pam_ftc_output *o)
{
#ifdef PAM_FTC_V_MAX
    const pam_ftc_real lim = PAM_FTC_V_MAX;
    return o->v >= -lim && o->v <= lim;
#else
    (void)o;
    return 1;
#endif
}

static int out_zero(const pam_ftc_output *o)
{
    pam_ftc_real v[N_OUTPUT];
    size_t i;
    memcpy(v, o, sizeof v);
    for (i = 0; i < N_OUTPUT; ++i) {
        if (!(v[i] == (pam_ftc_real)0)) {
            return 0;
        }
    }
    return 1;
}

/* The code the header's checking order demands of a state holding gains, or -1 for "OK or ERR_RANGE". */
static int expected_code(const pam_ftc_state *st, const pam_ftc_input *in)
{
    if (!all_finite(in, N_INPUT)) {
        return PAM_FTC_ERR_INPUT;
    }
    if (!estimates_finite(st)) {
        return PAM_FTC_ERR_STATE;
    }
    return -1;
}

/* Fill with a byte pattern no correct implementation produces by accident. */
static void poison(void *p, size_t n)
{
    memset(p, 0xA5, n);
}

/* ------------------------------------------------------------------------------------------ */
/* Checked calls                                                                               */
/* ------------------------------------------------------------------------------------------ */

/* pam_ftc_valve_voltages of *out against the header: returns rc. */
static int checked_valve_voltages(const pam_ftc_output *out)
{
    pam_ftc_output out_copy;
    pam_ftc_real u[2], before[2];
    int rc;
    poison(u, sizeof u);
    memcpy(before, u, sizeof u);
    memcpy(&out_copy, out, sizeof out_copy);
    rc = api_valve_voltages(out, &u[0], &u[1]);
    REQUIRE(memcmp(&out_copy, out, sizeof out_copy) == 0); /* the const output is not written */
    if (isfinite(out->v)) {
        REQUIRE(rc == PAM_FTC_OK);
        REQUIRE(u[0] >= PAM_FTC_U_L_MIN && u[0] <= PAM_FTC_U_L_MAX);
        REQUIRE(u[1] >= PAM_FTC_U_L_MIN && u[1] <= PAM_FTC_U_L_MAX);
        REQUIRE((out->v >= (pam_ftc_real)0) ? (u[0] >= u[1]) : (u[0] <= u[1]));
        if (out->v == (pam_ftc_real)0) {
            REQUIRE(u[0] == PAM_FTC_U0 && u[1] == PAM_FTC_U0);
        }
    } else {
        REQUIRE(rc == PAM_FTC_ERR_INPUT);
        REQUIRE(memcmp(before, u, sizeof u) == 0);
    }
    REQUIRE(api_valve_voltages(NULL, &u[0], &u[1]) == PAM_FTC_ERR_ARG);
    REQUIRE(api_valve_voltages(out, NULL, &u[1]) == PAM_FTC_ERR_ARG);
    REQUIRE(api_valve_voltages(out, &u[0], NULL) == PAM_FTC_ERR_ARG);
    if (rc != PAM_FTC_OK) {
        REQUIRE(memcmp(before, u, sizeof u) == 0);
    }
    return rc;
}

/* Each of the record's reals as a command v. */
static void check_valve_voltages(const record *r)
{
    pam_ftc_output out;
    size_t i;
    for (i = 0; i < N_RECORD; ++i) {
        memset(&out, 0, sizeof out);
        out.v = r->raw[i];
        (void)checked_valve_voltages(&out);
    }
}

/* One checked pam_ftc_step on a state whose `ready` is PAM_FTC_READY; *st is advanced as the
 * call does. Returns rc. */
static int checked_step(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
{
    pam_ftc_state before, st2;
    pam_ftc_output out2;
    pam_ftc_input in_copy;
    int want, rc, rc2;

    memcpy(&before, st, sizeof before);
    memcpy(&in_copy, in, sizeof in_copy);
    want = expected_code(st, in);

    poison(out, sizeof *out);
    rc = api_step(st, in, out);
    REQUIRE(rc >= PAM_FTC_OK && rc <= PAM_FTC_ERR_RANGE);
    REQUIRE(rc != PAM_FTC_ERR_ARG);   /* no pointer was NULL */
    REQUIRE(rc != PAM_FTC_ERR_GAINS); /* the state holds gains */
    REQUIRE(memcmp(&in_copy, in, sizeof in_copy) == 0); /* the const input is not written */
    REQUIRE(same_gains_part(&before, st));              /* the step never writes k[] or ready */
    if (want >= 0) {
        REQUIRE(rc == want);
    } else {
        REQUIRE(rc == PAM_FTC_OK || rc == PAM_FTC_ERR_RANGE);
    }
    if (rc == PAM_FTC_OK) {
        REQUIRE(all_finite(out, N_OUTPUT));
        REQUIRE(estimates_finite(st));
        REQUIRE(v_within_limit(out));
    } else {
        REQUIRE(memcmp(&before, st, sizeof before) == 0);
        REQUIRE(out_zero(out));
    }
    REQUIRE(checked_valve_voltages(out) == PAM_FTC_OK); /* every step's v is finite */

    /* pure function of the arguments: the same call again, on a copy, is bit-identical */
    memcpy(&st2, &before, sizeof st2);
    poison(&out2, sizeof out2);
    rc2 = api_step(&st2, in, &out2);
    REQUIRE(rc2 == rc);
    REQUIRE(memcmp(&st2, st, sizeof st2) == 0);
    REQUIRE(memcmp(&out2, out, sizeof out2) == 0);
    return rc;
}

/* checked_step, and after an OK step a second one from the committed estimates: never ERR_STATE. */
static void checked_steps(pam_ftc_state *st, const pam_ftc_input *in)
{
    pam_ftc_output out;
    if (checked_step(st, in, &out) == PAM_FTC_OK) {
        const int rc = checked_step(st, in, &out);
        REQUIRE(rc == PAM_FTC_OK || rc == PAM_FTC_ERR_RANGE);
    }
}

/* A step on a state that holds no valid gains: ERR_GAINS, v = s = 0, *st untouched. */
static void check_step_without_gains(pam_ftc_state *st, const pam_ftc_input *in)
{
    pam_ftc_state before;
    pam_ftc_output out;
    REQUIRE(st->ready != PAM_FTC_READY);
    memcpy(&before, st, sizeof before);
    poison(&out, sizeof out);
    REQUIRE(api_step(st, in, &out) == PAM_FTC_ERR_GAINS);
    REQUIRE(out_zero(&out));
    REQUIRE(memcmp(&before, st, sizeof before) == 0);
}

/* pam_ftc_set_gains(g) on *st, checked against the contract; returns rc. */
static int checked_set_gains(pam_ftc_state *st, const pam_ftc_gains *g)
{
    pam_ftc_state before;
    pam_ftc_gains g_copy;
    int rc;
    memcpy(&before, st, sizeof before);
    memcpy(&g_copy, g, sizeof g_copy);
    rc = api_set_gains(st, g);
    REQUIRE(memcmp(&g_copy, g, sizeof g_copy) == 0); /* the const gains are not written */
    if (gains_ok(g)) {
        REQUIRE(rc == PAM_FTC_OK);
        REQUIRE(st->ready == PAM_FTC_READY);
        REQUIRE(same_estimates(&before, st)); /* set_gains keeps the estimates bit for bit */
    } else {
        REQUIRE(rc == PAM_FTC_ERR_GAINS);
        REQUIRE(memcmp(&before, st, sizeof before) == 0);
    }
    return rc;
}

/* Every NULL argument gives ERR_ARG and writes nothing, on st (with or without gains). */
static void check_null_arguments(pam_ftc_state *st, const pam_ftc_gains *g, const pam_ftc_input *in)
{
    pam_ftc_state before;
    pam_ftc_output out, out_before;
    memcpy(&before, st, sizeof before);
    poison(&out, sizeof out);
    memcpy(&out_before, &out, sizeof out);

    REQUIRE(api_step(NULL, in, &out) == PAM_FTC_ERR_ARG);
    REQUIRE(api_step(st, NULL, &out) == PAM_FTC_ERR_ARG);
    REQUIRE(api_step(st, in, NULL) == PAM_FTC_ERR_ARG);
    REQUIRE(api_step(NULL, NULL, NULL) == PAM_FTC_ERR_ARG);
    REQUIRE(memcmp(&out_before, &out, sizeof out) == 0); /* ERR_ARG writes nothing */

    REQUIRE(api_set_gains(NULL, g) == PAM_FTC_ERR_ARG);
    REQUIRE(api_set_gains(st, NULL) == PAM_FTC_ERR_ARG);
    REQUIRE(api_set_gains(NULL, NULL) == PAM_FTC_ERR_ARG);
    REQUIRE(api_init(NULL, g) == PAM_FTC_ERR_ARG);
    REQUIRE(api_init(st, NULL) == PAM_FTC_ERR_ARG);
    REQUIRE(api_init(NULL, NULL) == PAM_FTC_ERR_ARG);
    REQUIRE(memcmp(&before, st, sizeof before) == 0);
}

/* ------------------------------------------------------------------------------------------ */
/* The properties, per record                                                                  */
/* ------------------------------------------------------------------------------------------ */

/* set_gains(g) on a fresh state filled with `fill`, the record's estimates, step. Returns the
 * state right after set_gains in *after (for comparing k[] across fills). */
static void check_fresh_state(const record *r, int fill, pam_ftc_state *after)
{
    pam_ftc_state st;
    memset(&st, fill, sizeof st);
    check_null_arguments(&st, &r->g, &r->in);
    if (checked_set_gains(&st, &r->g) == PAM_FTC_OK) {
        memcpy(after, &st, sizeof st);
        write_estimates(&st, r->est);
        check_null_arguments(&st, &r->g, &r->in);
        checked_steps(&st, &r->in);
    } else {
        memcpy(after, &st, sizeof st);
        write_estimates(&st, r->est);
        check_step_without_gains(&st, &r->in);
    }
}

/* States that never received valid gains: a failed init, and k[] / ready from the record. */
static void check_states_without_gains(const record *r)
{
    pam_ftc_state st, before;
    uint32_t ready;

    memset(&st, 0, sizeof st);
    if (!gains_ok(&r->g)) {
        memcpy(&before, &st, sizeof st);
        REQUIRE(api_init(&st, &r->g) == PAM_FTC_ERR_GAINS);
        REQUIRE(memcmp(&before, &st, sizeof st) == 0);
        write_estimates(&st, r->est);
        check_step_without_gains(&st, &r->in);
    }

    /* every word from the record: estimates, k[] = its first reals, ready = its first 4 bytes */
    memcpy(st.k, r->raw, sizeof st.k);
    memcpy(&ready, r->raw, sizeof ready);
    st.ready = ready;
    write_estimates(&st, r->est);
    if (st.ready != PAM_FTC_READY) {
        check_step_without_gains(&st, &r->in);
    } else {
        checked_steps(&st, &r->in); /* the fuzzer found the pattern: the k[] test below applies */
    }
}

/* The step does not trust k[]: valid gains set, then k[] overwritten with the record's reals. */
static void check_untrusted_k(const record *r)
{
    pam_ftc_state st;
    pam_ftc_gains d;
    poison(&st, sizeof st);
    api_gains_default(&d);
    REQUIRE(api_init(&st, &d) == PAM_FTC_OK);
    memcpy(st.k, r->raw, sizeof st.k);
    write_estimates(&st, r->est);
    checked_steps(&st, &r->in);
}

/* init: same k[] as set_gains, finite estimates; a change of gains at run time keeps the estimates;
 * invalid gains leave a running controller's state byte-identical. */
static void check_init_and_gain_change(const record *r, const pam_ftc_state *k_ref)
{
    pam_ftc_state st, before;
    pam_ftc_gains d;
    int rc;

    poison(&st, sizeof st);
    memcpy(&before, &st, sizeof st);
    rc = api_init(&st, &r->g);
    if (gains_ok(&r->g)) {
        REQUIRE(rc == PAM_FTC_OK);
        REQUIRE(st.ready == PAM_FTC_READY);
        REQUIRE(memcmp(st.k, k_ref->k, sizeof st.k) == 0);
        REQUIRE(estimates_finite(&st));
        checked_steps(&st, &r->in);
    } else {
        REQUIRE(rc == PAM_FTC_ERR_GAINS);
        REQUIRE(memcmp(&before, &st, sizeof st) == 0);
    }

    /* a running controller (default gains, the record's estimates) is given the record's gains */
    poison(&d, sizeof d);
    api_gains_default(&d);
    REQUIRE(gains_ok(&d));
    poison(&st, sizeof st);
    REQUIRE(api_init(&st, &d) == PAM_FTC_OK);
    REQUIRE(st.ready == PAM_FTC_READY && estimates_finite(&st));
    write_estimates(&st, r->est);
    checked_steps(&st, &r->in);  /* may advance the estimates; set_gains must keep what is there */
    if (checked_set_gains(&st, &r->g) == PAM_FTC_OK) {
        REQUIRE(memcmp(st.k, k_ref->k, sizeof st.k) == 0);
    }
    checked_steps(&st, &r->in);  /* with the new gains, or the old ones if they were refused */
    api_gains_default(NULL);     /* must not crash */
}

static void decode(const uint8_t *data, size_t size, record *r)
{
    unsigned char bytes[N_RECORD * sizeof(pam_ftc_real)];
    size_t off = 0;
    memset(bytes, 0, sizeof bytes);
    memcpy(bytes, data, size < sizeof bytes ? size : sizeof bytes);
    memcpy(r->raw, bytes, sizeof r->raw);
    memcpy(&r->g, bytes + off, sizeof r->g);
    off += sizeof r->g;
    memcpy(r->est, bytes + off, sizeof r->est);
    off += sizeof r->est;
    memcpy(&r->in, bytes + off, sizeof r->in);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    record r;
    pam_ftc_state after_zero, after_poison;

    decode(data, size, &r);
    check_fresh_state(&r, 0x00, &after_zero);
    check_fresh_state(&r, 0xA5, &after_poison);
    if (gains_ok(&r.g)) {
        /* k[] is a function of the gains alone */
        REQUIRE(memcmp(after_zero.k, after_poison.k, sizeof after_zero.k) == 0);
    }
    check_states_without_gains(&r);
    check_untrusted_k(&r);
    check_init_and_gain_change(&r, &after_zero);
    check_valve_voltages(&r);
    return 0;
}
