/*
 * pam_ftc_fuzz.c -- libFuzzer harness for the generated controller (generated/c or generated/c_f32).
 *
 * Build (one binary per build folder; fuzz/run.py does this):
 *     clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
 *           -I generated/c fuzz/pam_ftc_fuzz.c generated/c/pam_ftc.c -lm -o pam_ftc_fuzz_c
 * Any variant's tree works (robust "paper" | "sampled", saturate or not): the record layout is the
 * same, and the valve-limit check below is compiled in when the header defines PAM_FTC_V_MAX.
 *
 * Input: the bytes are read, in native byte order, as the pam_ftc_real members of
 *     pam_ftc_gains | pam_ftc_state | pam_ftc_input          (8 + 7 + 5 reals, no padding)
 * i.e. 160 bytes for the double build, 80 for the float build. A shorter input is zero-filled,
 * bytes past the end are ignored. Nothing else is assumed about the layout: the members are
 * handled as flat arrays of pam_ftc_real, so a new member only changes the record size.
 *
 * Oracle (every violation is __builtin_trap(), which libFuzzer reports as a crash). For the
 * decoded (g, st, in):
 *   - pam_ftc_step returns a code in PAM_FTC_OK..PAM_FTC_ERR_RANGE;
 *   - the code is the first applicable one of the header's checking order: ERR_GAINS iff a gain
 *     is non-finite or not > 0; else ERR_INPUT iff an input is non-finite; else ERR_STATE iff
 *     an estimate is non-finite; else OK or ERR_RANGE. (In particular: all finite and gains > 0
 *     never gives ERR_GAINS/ERR_INPUT/ERR_STATE.)
 *   - OK: out->v, out->s and every next estimate are finite; and for a saturated build (its
 *     header defines PAM_FTC_V_MAX: [actuator] saturate = true) -PAM_FTC_V_MAX <= out->v <=
 *     PAM_FTC_V_MAX, in the build's precision;
 *   - not OK: *st is bit-for-bit unchanged; and, but for ERR_ARG, out->v == out->s == 0;
 *   - each NULL argument gives ERR_ARG and writes neither *st nor *out;
 *   - the step is a pure function of its arguments (a second call on a copy is bit-identical);
 *   - an OK step's next state, stepped again with the same g and in, is not ERR_STATE
 *     (the estimates never become non-finite);
 *   - pam_ftc_init: NULL -> ERR_ARG; invalid g -> ERR_GAINS with *st unchanged; valid g -> OK
 *     with a finite state, from which pam_ftc_step with finite inputs is not ERR_STATE;
 *   - pam_ftc_gains_default fills finite gains > 0 that pam_ftc_init accepts, and ignores NULL.
 */
#include "pam_ftc.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define N_GAINS (sizeof(pam_ftc_gains) / sizeof(pam_ftc_real))
#define N_STATE (sizeof(pam_ftc_state) / sizeof(pam_ftc_real))
#define N_INPUT (sizeof(pam_ftc_input) / sizeof(pam_ftc_real))
#define N_OUTPUT (sizeof(pam_ftc_output) / sizeof(pam_ftc_real))
#define N_RECORD (N_GAINS + N_STATE + N_INPUT)

/* Every struct must be a plain array of pam_ftc_real for the flat handling above. */
typedef char assert_gains_flat[(sizeof(pam_ftc_gains) % sizeof(pam_ftc_real)) == 0 ? 1 : -1];
typedef char assert_state_flat[(sizeof(pam_ftc_state) % sizeof(pam_ftc_real)) == 0 ? 1 : -1];
typedef char assert_input_flat[(sizeof(pam_ftc_input) % sizeof(pam_ftc_real)) == 0 ? 1 : -1];
typedef char assert_output_flat[(sizeof(pam_ftc_output) % sizeof(pam_ftc_real)) == 0 ? 1 : -1];

#define REQUIRE(cond)            \
    do {                         \
        if (!(cond)) {           \
            __builtin_trap();    \
        }                        \
    } while (0)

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

/* The code the header's checking order demands, or -1 for "OK or ERR_RANGE". */
static int expected_code(const pam_ftc_gains *g, const pam_ftc_state *st, const pam_ftc_input *in)
{
    if (!gains_ok(g)) {
        return PAM_FTC_ERR_GAINS;
    }
    if (!all_finite(in, N_INPUT)) {
        return PAM_FTC_ERR_INPUT;
    }
    if (!all_finite(st, N_STATE)) {
        return PAM_FTC_ERR_STATE;
    }
    return -1;
}

/* Fill with a byte pattern no correct implementation produces by accident. */
static void poison(void *p, size_t n)
{
    memset(p, 0xA5, n);
}

/* One checked pam_ftc_step on (g, *st, in); *st is advanced as the call does. Returns rc. */
static int checked_step(pam_ftc_state *st, const pam_ftc_gains *g, const pam_ftc_input *in,
                        pam_ftc_output *out)
{
    pam_ftc_state before, st2;
    pam_ftc_output out2;
    pam_ftc_gains g_copy;
    pam_ftc_input in_copy;
    int want, rc, rc2;

    memcpy(&before, st, sizeof before);
    memcpy(&g_copy, g, sizeof g_copy);
    memcpy(&in_copy, in, sizeof in_copy);
    want = expected_code(g, st, in);

    poison(out, sizeof *out);
    rc = pam_ftc_step(st, g, in, out);
    REQUIRE(rc >= PAM_FTC_OK && rc <= PAM_FTC_ERR_RANGE);
    REQUIRE(rc != PAM_FTC_ERR_ARG); /* no pointer was NULL */
    /* the const inputs are not written */
    REQUIRE(memcmp(&g_copy, g, sizeof g_copy) == 0);
    REQUIRE(memcmp(&in_copy, in, sizeof in_copy) == 0);
    if (want >= 0) {
        REQUIRE(rc == want);
    } else {
        REQUIRE(rc == PAM_FTC_OK || rc == PAM_FTC_ERR_RANGE);
    }
    if (rc == PAM_FTC_OK) {
        REQUIRE(all_finite(out, N_OUTPUT));
        REQUIRE(all_finite(st, N_STATE));
        REQUIRE(v_within_limit(out));
    } else {
        REQUIRE(memcmp(&before, st, sizeof before) == 0);
        REQUIRE(out_zero(out));
    }

    /* pure function of the arguments: the same call again, on a copy, is bit-identical */
    memcpy(&st2, &before, sizeof st2);
    poison(&out2, sizeof out2);
    rc2 = pam_ftc_step(&st2, g, in, &out2);
    REQUIRE(rc2 == rc);
    REQUIRE(memcmp(&st2, st, sizeof st2) == 0);
    REQUIRE(memcmp(&out2, out, sizeof out2) == 0);
    return rc;
}

static void check_null_arguments(pam_ftc_state *st, const pam_ftc_gains *g, const pam_ftc_input *in)
{
    pam_ftc_state before;
    pam_ftc_output out, out_before;
    memcpy(&before, st, sizeof before);
    poison(&out, sizeof out);
    memcpy(&out_before, &out, sizeof out);

    REQUIRE(pam_ftc_step(NULL, g, in, &out) == PAM_FTC_ERR_ARG);
    REQUIRE(pam_ftc_step(st, NULL, in, &out) == PAM_FTC_ERR_ARG);
    REQUIRE(pam_ftc_step(st, g, NULL, &out) == PAM_FTC_ERR_ARG);
    REQUIRE(pam_ftc_step(st, g, in, NULL) == PAM_FTC_ERR_ARG);
    REQUIRE(pam_ftc_step(NULL, NULL, NULL, NULL) == PAM_FTC_ERR_ARG);
    REQUIRE(memcmp(&out_before, &out, sizeof out) == 0); /* ERR_ARG writes nothing */
    REQUIRE(memcmp(&before, st, sizeof before) == 0);

    REQUIRE(pam_ftc_init(NULL, g) == PAM_FTC_ERR_ARG);
    REQUIRE(pam_ftc_init(st, NULL) == PAM_FTC_ERR_ARG);
    REQUIRE(pam_ftc_init(NULL, NULL) == PAM_FTC_ERR_ARG);
    REQUIRE(memcmp(&before, st, sizeof before) == 0);
}

static void check_init(const pam_ftc_state *fuzz_state, const pam_ftc_gains *g, const pam_ftc_input *in)
{
    pam_ftc_state st, before;
    pam_ftc_output out;
    pam_ftc_gains d;
    int rc;

    memcpy(&st, fuzz_state, sizeof st);
    memcpy(&before, fuzz_state, sizeof before);
    rc = pam_ftc_init(&st, g);
    if (gains_ok(g)) {
        REQUIRE(rc == PAM_FTC_OK);
        REQUIRE(all_finite(&st, N_STATE));
        if (all_finite(in, N_INPUT)) {
            rc = checked_step(&st, g, in, &out);
            REQUIRE(rc == PAM_FTC_OK || rc == PAM_FTC_ERR_RANGE);
        }
    } else {
        REQUIRE(rc == PAM_FTC_ERR_GAINS);
        REQUIRE(memcmp(&before, &st, sizeof st) == 0);
    }

    /* the defaults are valid gains and init accepts them */
    poison(&d, sizeof d);
    pam_ftc_gains_default(&d);
    REQUIRE(gains_ok(&d));
    memcpy(&st, fuzz_state, sizeof st);
    REQUIRE(pam_ftc_init(&st, &d) == PAM_FTC_OK);
    REQUIRE(all_finite(&st, N_STATE));
    pam_ftc_gains_default(NULL); /* must not crash */
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    unsigned char record[N_RECORD * sizeof(pam_ftc_real)];
    pam_ftc_gains g;
    pam_ftc_state st;
    pam_ftc_input in;
    pam_ftc_output out;
    size_t off = 0;
    int rc;

    memset(record, 0, sizeof record);
    memcpy(record, data, size < sizeof record ? size : sizeof record);
    memcpy(&g, record + off, sizeof g);
    off += sizeof g;
    memcpy(&st, record + off, sizeof st);
    off += sizeof st;
    memcpy(&in, record + off, sizeof in);

    check_null_arguments(&st, &g, &in);
    check_init(&st, &g, &in);

    rc = checked_step(&st, &g, &in, &out);
    if (rc == PAM_FTC_OK) {
        /* the committed estimates are finite, so a second sample is never ERR_STATE */
        rc = checked_step(&st, &g, &in, &out);
        REQUIRE(rc == PAM_FTC_OK || rc == PAM_FTC_ERR_RANGE);
    }
    return 0;
}
