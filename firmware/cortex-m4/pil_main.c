/*
 * pil_main.c -- processor-in-the-loop harness for the generated controller (pam_ftc.c, either
 * precision: generated/c_f32 or generated/c).
 *
 * The same file builds for the Cortex-M4F and the Cortex-M3 (QEMU mps2-an386 / mps2-an385,
 * semihosting stdio, with startup.c and an386.ld) and natively (x86-64, gcc -O2 -std=c99
 * -ffp-contract=off); the Python driver (python -m firmware pil, and the target matrix of
 * python -m firmware build) runs both on the same input files and compares the outputs bit for
 * bit. Everything under `#if defined(__arm__)` exists on the target only. Every call into the
 * generated API is in one block below ("the controller's API").
 *
 * Files, all in the current directory (QEMU: -semihosting-config enable=on,target=native makes
 * newlib's rdimon fopen/fread/fwrite act on the host's working directory):
 *   in   pil_seq.bin      closed-loop sequence: N records of 5 little-endian float32
 *                         (x1, x2, yd, yd_dot, yd_ddot); stepped in order from
 *                         pam_ftc_gains_default + pam_ftc_init, the state carried
 *   in   pil_cases.bin    single-step cases: M records of 20 float32 (x1, x2, yd, yd_dot, yd_ddot,
 *                         p_hat[3], g_hat[4], lambda_s, gamma0, gamma1, gamma2, h1, h2, eps_v, ts),
 *                         each stepped once from the given state and gains
 *   in   pil_config.txt   optional: "reps R" (timing repetitions, default 50), "timed T" (time
 *                         only the first T steps of the sequence; default all), "time 0|1",
 *                         "paint 0|1" (default 1 each)
 *   out  pil_seq_out.txt, pil_cases_out.txt
 *                         one line per step: the return code (8 hex digits), then the bit patterns
 *                         of v, s, p_hat[0..2], g_hat[0..3] after the step, each as 2*sizeof(real)
 *                         hex digits (8 for float, 16 for double); words separated by one space
 *   out  pil_icount.txt   (target) instructions per pam_ftc_step for the sequence, measured with
 *                         SysTick under QEMU -icount shift=0 (1 tick = 40 instructions)
 *   out  pil_stack.txt    (target) stack high-water mark of pam_ftc_step (painted stack)
 * A summary goes to stdout. Exit status: 0 done; 3 an input file is missing or malformed;
 * 4 more records than the harness holds; 5 an output file could not be written; 6 the timing pass
 * did not reproduce the outputs of the first pass; 7 the painted stack region was exhausted.
 * On the target the large arrays live in the boards' 16 MB PSRAM (section .psram of an386.ld):
 * the double build's results would not fit beside the inputs in the 4 MB of SSRAM.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pam_ftc.h"

#define PIL_SEQ_MAX   32768
#define PIL_CASES_MAX 8192
#define PIL_SEQ_REC   5
#define PIL_CASE_REC  20
#define PIL_RES_WORDS 10   /* rc, v, s, p_hat[3], g_hat[4]: each a bit pattern of up to 64 bits */

#if defined(__arm__)
#define PIL_BIG __attribute__((section(".psram")))   /* not zeroed by startup.c: written before read */
#else
#define PIL_BIG
#endif

static float seq_in[PIL_SEQ_MAX][PIL_SEQ_REC] PIL_BIG;
static float cases_in[PIL_CASES_MAX][PIL_CASE_REC] PIL_BIG;
static uint64_t seq_res[PIL_SEQ_MAX][PIL_RES_WORDS] PIL_BIG;
static uint64_t cases_res[PIL_CASES_MAX][PIL_RES_WORDS] PIL_BIG;
static char io_buffer[1u << 16];

/* Inlined into the step loops, so that on the target the loop calls nothing but the controller's
 * functions (the painted stack then measures pam_ftc_step alone). */
#define PIL_INLINE static inline __attribute__((always_inline))

/* ---------------------------------------------------------------- the controller's API ---------- */

/* The closed loop's start: the params file's gains (validated, their constants derived, once),
 * then the estimates p_hat(0), G_hat(0). */
PIL_INLINE int pil_start(pam_ftc_state *st, pam_ftc_gains *g)
{
    pam_ftc_gains_default(g);
    return pam_ftc_init(st, g);
}

/* One sample of the closed loop, with the gains set by pil_start (g is not used again). */
PIL_INLINE int pil_step(pam_ftc_state *st, const pam_ftc_gains *g, const pam_ftc_input *in,
                        pam_ftc_output *out)
{
    (void)g;
    return pam_ftc_step(st, in, out);
}

/* One single-step case from arbitrary gains and estimates: set the gains, write the estimates,
 * step. Gains that pam_ftc_set_gains refuses leave *st's previous gains in place, so the step is
 * not taken: the answer is PAM_FTC_ERR_GAINS with the safe command, as pam_ftc_step gives for a
 * state without valid gains. */
PIL_INLINE int pil_case_step(pam_ftc_state *st, const pam_ftc_gains *g, const float *p_hat,
                             const float *g_hat, const pam_ftc_input *in, pam_ftc_output *out)
{
    const int rc = pam_ftc_set_gains(st, g);
    int i;
    for (i = 0; i < PAM_FTC_N_P_HAT; ++i) {
        st->p_hat[i] = p_hat[i];
    }
    for (i = 0; i < PAM_FTC_N_G_HAT; ++i) {
        st->g_hat[i] = g_hat[i];
    }
    if (rc != PAM_FTC_OK) {
        out->v = out->s = 0.0f;
        return PAM_FTC_ERR_GAINS;
    }
    return pam_ftc_step(st, in, out);
}

/* ---------------------------------------------------------------- records ---------- */

/* The bit pattern of a real (float or double) in the low bits of a 64-bit word (little endian,
 * as both the Arm targets and x86-64 are). */
PIL_INLINE uint64_t bits_of(pam_ftc_real x)
{
    uint64_t u = 0u;
    memcpy(&u, &x, sizeof x);
    return u;
}

PIL_INLINE void record_result(uint64_t res[PIL_RES_WORDS], int rc, const pam_ftc_output *out,
                              const pam_ftc_state *st)
{
    int i;
    res[0] = (uint32_t)rc;
    res[1] = bits_of(out->v);
    res[2] = bits_of(out->s);
    for (i = 0; i < PAM_FTC_N_P_HAT; ++i) {
        res[3 + i] = bits_of(st->p_hat[i]);
    }
    for (i = 0; i < PAM_FTC_N_G_HAT; ++i) {
        res[6 + i] = bits_of(st->g_hat[i]);
    }
}

PIL_INLINE void input_of(pam_ftc_input *in, const float *r)
{
    in->x1 = r[0];
    in->x2 = r[1];
    in->yd = r[2];
    in->yd_dot = r[3];
    in->yd_ddot = r[4];
}

PIL_INLINE void gains_of(pam_ftc_gains *g, const float *r)
{
    g->lambda_s = r[0];
    g->gamma0 = r[1];
    g->gamma1 = r[2];
    g->gamma2 = r[3];
    g->h1 = r[4];
    g->h2 = r[5];
    g->eps_v = r[6];
    g->ts = r[7];
}

/* Read a whole file of float32 records; returns the record count or -1 (message printed). */
static long read_records(const char *name, float *dst, size_t rec_floats, size_t max_records)
{
    FILE *f = fopen(name, "rb");
    size_t want = rec_floats * sizeof(float), n = 0, got;
    unsigned char extra;
    if (f == NULL) {
        printf("pil: cannot open %s\n", name);
        return -1;
    }
    setvbuf(f, io_buffer, _IOFBF, sizeof io_buffer);
    while (n < max_records && (got = fread(dst + n * rec_floats, 1, want, f)) == want) {
        ++n;
    }
    if (n < max_records) {
        if (got != 0) {
            printf("pil: %s: %lu trailing bytes (not a whole record of %lu)\n", name,
                   (unsigned long)got, (unsigned long)want);
            fclose(f);
            return -1;
        }
    } else if (fread(&extra, 1, 1, f) == 1) {
        printf("pil: %s: more than %lu records\n", name, (unsigned long)max_records);
        fclose(f);
        return -2;
    }
    fclose(f);
    return (long)n;
}

static int write_results(const char *name, const uint64_t (*res)[PIL_RES_WORDS], long n)
{
    static const char hex[] = "0123456789abcdef";
    /* rc: 8 hex digits; each real: 2 * sizeof(pam_ftc_real); a space or the newline after each */
    char line[9 + (PIL_RES_WORDS - 1) * (2 * sizeof(pam_ftc_real) + 1)];
    long k;
    int i, j;
    FILE *f = fopen(name, "w");
    if (f == NULL) {
        printf("pil: cannot create %s\n", name);
        return 0;
    }
    setvbuf(f, io_buffer, _IOFBF, sizeof io_buffer);
    for (k = 0; k < n; ++k) {
        char *p = line;
        for (i = 0; i < PIL_RES_WORDS; ++i) {
            const int digits = i == 0 ? 8 : (int)(2 * sizeof(pam_ftc_real));
            for (j = 4 * (digits - 1); j >= 0; j -= 4) {
                *p++ = hex[(res[k][i] >> j) & 0xFu];
            }
            *p++ = (i + 1 < PIL_RES_WORDS) ? ' ' : '\n';
        }
        if (fwrite(line, 1, sizeof line, f) != sizeof line) {
            printf("pil: write error on %s\n", name);
            fclose(f);
            return 0;
        }
    }
    if (fclose(f) != 0) {
        printf("pil: write error on %s\n", name);
        return 0;
    }
    return 1;
}

typedef struct {
    unsigned long reps, timed;
    int time, paint;
} pil_config;

static unsigned long config_value(const char *text, const char *key, unsigned long dflt)
{
    const char *p = strstr(text, key);
    if (p == NULL) {
        return dflt;
    }
    return strtoul(p + strlen(key), NULL, 10);
}

static void read_config(pil_config *c)
{
    char text[256];
    size_t n = 0;
    FILE *f = fopen("pil_config.txt", "r");
    c->reps = 50;
    c->timed = PIL_SEQ_MAX;
    c->time = 1;
    c->paint = 1;
    if (f == NULL) {
        return;
    }
    n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = '\0';
    c->reps = config_value(text, "reps ", c->reps);
    c->timed = config_value(text, "timed ", c->timed);
    c->time = (int)config_value(text, "time ", (unsigned long)c->time);
    c->paint = (int)config_value(text, "paint ", (unsigned long)c->paint);
    if (c->reps < 1) {
        c->reps = 1;
    }
}

#if defined(__arm__)
static uint32_t *run_all_sp;  /* run_all's stack pointer: pam_ftc_step's frames lie below it */
static inline uint32_t *current_sp(void)
{
    uint32_t *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}
#endif

/* The outputs pass: every step of the sequence and of the cases, no I/O in between (so that on
 * the target the painted stack below this function's frame is touched only by pam_ftc_step and
 * what it calls). */
static __attribute__((noinline)) int run_all(long n_seq, long n_cases)
{
    pam_ftc_gains g;
    pam_ftc_state st;
    pam_ftc_input in;
    pam_ftc_output out;
    long k;
    int rc;
#if defined(__arm__)
    run_all_sp = current_sp();
#endif
    rc = pil_start(&st, &g);
    if (rc != PAM_FTC_OK) {
        return rc;
    }
    for (k = 0; k < n_seq; ++k) {
        input_of(&in, seq_in[k]);
        out.v = out.s = -1.0f;
        rc = pil_step(&st, &g, &in, &out);
        record_result(seq_res[k], rc, &out, &st);
    }
    for (k = 0; k < n_cases; ++k) {
        const float *r = cases_in[k];
        input_of(&in, r);
        gains_of(&g, r + 12);
        out.v = out.s = -1.0f;
        rc = pil_case_step(&st, &g, r + 5, r + 8, &in, &out);
        record_result(cases_res[k], rc, &out, &st);
    }
    return PAM_FTC_OK;
}

#if defined(__arm__)
/* ---------------------------------------------------------------- target only ---------- */

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_MASK 0x00FFFFFFu
#define PIL_INSN_PER_TICK 40u     /* QEMU -icount shift=0: 1 ns per instruction, 25 MHz SysTick */
#define PIL_OVERHEAD_RUNS 64u

#define PIL_PAINT_WORDS 4096u     /* 16 KB below the caller's stack pointer */
#define PIL_PAINT_PATTERN 0xC5A5A5C5u

static uint32_t seq_ticks[PIL_SEQ_MAX] PIL_BIG;

static inline uint32_t systick_now(void)
{
    uint32_t t;
    __asm__ volatile("" ::: "memory");
    t = SYST_CVR;
    __asm__ volatile("" ::: "memory");
    return t;
}

static void systick_start(void)
{
    SYST_CSR = 0u;
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0u;              /* any write clears the counter; it reloads on the next tick */
    SYST_CSR = (1u << 2) | 1u;  /* CLKSOURCE = processor clock, ENABLE, no interrupt */
}

/* R repetitions of one step, each from the saved state; the last one leaves the advanced state. */
static __attribute__((noinline)) uint32_t time_step(pam_ftc_state *st, const pam_ftc_gains *g,
                                                    const pam_ftc_input *in, pam_ftc_output *out,
                                                    uint32_t reps, int *rc)
{
    const pam_ftc_state saved = *st;
    uint32_t t0, t1, r;
    int c = 0;
    t0 = systick_now();
    for (r = 0; r < reps; ++r) {
        *st = saved;
        c = pil_step(st, g, in, out);
    }
    t1 = systick_now();
    *rc = c;
    return (t0 - t1) & SYST_MASK;
}

/* The same loop without the step call: the calibrated overhead. */
static __attribute__((noinline)) uint32_t time_overhead(pam_ftc_state *st, const pam_ftc_gains *g,
                                                        const pam_ftc_input *in, pam_ftc_output *out,
                                                        uint32_t reps, int *rc)
{
    const pam_ftc_state saved = *st;
    uint32_t t0, t1, r;
    int c = 0;
    t0 = systick_now();
    for (r = 0; r < reps; ++r) {
        *st = saved;
        __asm__ volatile("" : "+r"(c) : "r"(st), "r"(g), "r"(in), "r"(out) : "memory");
    }
    t1 = systick_now();
    *rc = c;
    return (t0 - t1) & SYST_MASK;
}

static __attribute__((noinline)) uint32_t time_nops(void)
{
    uint32_t t0, t1;
    t0 = systick_now();
    __asm__ volatile(".rept 4000\n\tnop\n\t.endr" ::: "memory");
    t1 = systick_now();
    return (t0 - t1) & SYST_MASK;
}

/* Paint the words below the caller's stack pointer. A leaf: its own frame (if any) is above its
 * stack pointer, the painted words below it. */
static __attribute__((noinline)) void stack_paint(void)
{
    uint32_t *sp = current_sp();
    uint32_t *p;
    for (p = sp - PIL_PAINT_WORDS; p < sp; ++p) {
        *(volatile uint32_t *)p = PIL_PAINT_PATTERN;
    }
}

/* run_all on a painted stack; returns the bytes below run_all's stack pointer that were written
 * (by pam_ftc_step and everything it calls), or 0 if the painted region was exhausted. */
static __attribute__((noinline)) uint32_t painted_run(long n_seq, long n_cases, int *rc)
{
    uint32_t *sp = current_sp();
    uint32_t *low = sp - PIL_PAINT_WORDS, *p;
    stack_paint();
    *rc = run_all(n_seq, n_cases);
    for (p = low; p < sp && *(volatile uint32_t *)p == PIL_PAINT_PATTERN; ++p) {
    }
    if (p == low) {
        return 0u;
    }
    return (uint32_t)((uintptr_t)run_all_sp - (uintptr_t)p);
}

/* Unsigned 64-bit value with two decimals (value / 100) into buf. */
static void fmt_centi(char *buf, uint64_t v)
{
    char tmp[24];
    int n = 0;
    uint64_t ip = v / 100u;
    unsigned frac = (unsigned)(v % 100u);
    do {
        tmp[n++] = (char)('0' + (int)(ip % 10u));
        ip /= 10u;
    } while (ip != 0u);
    while (n > 0) {
        *buf++ = tmp[--n];
    }
    *buf++ = '.';
    *buf++ = (char)('0' + frac / 10u);
    *buf++ = (char)('0' + frac % 10u);
    *buf = '\0';
}

static int timing_pass(long n_seq, const pil_config *cfg, long *n_timed, long *mismatches)
{
    pam_ftc_gains g;
    pam_ftc_state st;
    pam_ftc_input in;
    pam_ftc_output out;
    uint64_t res[PIL_RES_WORDS];
    uint32_t reps = (uint32_t)cfg->reps, ovh_sum = 0u, nop_ticks, i;
    long k, n = n_seq < (long)cfg->timed ? n_seq : (long)cfg->timed;
    int rc;
    FILE *f;
    char num[32];

    systick_start();
    nop_ticks = time_nops();
    (void)pil_start(&st, &g);
    input_of(&in, seq_in[0]);
    for (i = 0; i < PIL_OVERHEAD_RUNS; ++i) {
        ovh_sum += time_overhead(&st, &g, &in, &out, reps, &rc);
    }
    *mismatches = 0;
    for (k = 0; k < n; ++k) {
        input_of(&in, seq_in[k]);
        out.v = out.s = -1.0f;
        seq_ticks[k] = time_step(&st, &g, &in, &out, reps, &rc);
        record_result(res, rc, &out, &st);
        if (memcmp(res, seq_res[k], sizeof res) != 0) {
            ++*mismatches;
        }
    }
    *n_timed = n;

    f = fopen("pil_icount.txt", "w");
    if (f == NULL) {
        printf("pil: cannot create pil_icount.txt\n");
        return 0;
    }
    setvbuf(f, io_buffer, _IOFBF, sizeof io_buffer);
    fprintf(f, "# pam_ftc_step instructions on the Cortex-M (QEMU -icount shift=0): SysTick ticks of"
               " `reps` repetitions\n# from a saved state, minus the mean of %lu runs of the same loop"
               " without the call;\n# instructions = (ticks - overhead_ticks) * %lu / reps\n",
            (unsigned long)PIL_OVERHEAD_RUNS, (unsigned long)PIL_INSN_PER_TICK);
    fprintf(f, "insn_per_tick %lu\n", (unsigned long)PIL_INSN_PER_TICK);
    fprintf(f, "reps %lu\n", (unsigned long)reps);
    fprintf(f, "overhead_runs %lu\n", (unsigned long)PIL_OVERHEAD_RUNS);
    fprintf(f, "overhead_ticks_sum %lu\n", (unsigned long)ovh_sum);
    fprintf(f, "nop4000_ticks %lu\n", (unsigned long)nop_ticks);
    fprintf(f, "mismatches %ld\n", *mismatches);
    fprintf(f, "steps %ld\n", n);
    for (k = 0; k < n; ++k) {
        /* 100 * (ticks - ovh_sum/runs) * 40 / reps, rounded to nearest, clamped at 0 */
        uint64_t num64 = (uint64_t)seq_ticks[k] * PIL_OVERHEAD_RUNS;
        uint64_t den = (uint64_t)PIL_OVERHEAD_RUNS * reps;
        uint64_t centi = 0u;
        if (num64 > ovh_sum) {
            centi = ((num64 - ovh_sum) * PIL_INSN_PER_TICK * 100u + den / 2u) / den;
        }
        fmt_centi(num, centi);
        fprintf(f, "%lu %s\n", (unsigned long)seq_ticks[k], num);
    }
    if (fclose(f) != 0) {
        printf("pil: write error on pil_icount.txt\n");
        return 0;
    }
    return 1;
}
#endif /* __arm__ */

int main(void)
{
    pil_config cfg;
    long n_seq, n_cases;
    int rc;
#if defined(__arm__)
    uint32_t stack_bytes = 0u;
#endif

    read_config(&cfg);
    n_seq = read_records("pil_seq.bin", &seq_in[0][0], PIL_SEQ_REC, PIL_SEQ_MAX);
    n_cases = read_records("pil_cases.bin", &cases_in[0][0], PIL_CASE_REC, PIL_CASES_MAX);
    if (n_seq == -2 || n_cases == -2) {
        return 4;
    }
    if (n_seq < 0 || n_cases < 0) {
        return 3;
    }

#if defined(__arm__)
    if (cfg.paint) {
        stack_bytes = painted_run(n_seq, n_cases, &rc);
    } else {
        rc = run_all(n_seq, n_cases);
    }
#else
    rc = run_all(n_seq, n_cases);
#endif
    if (rc != PAM_FTC_OK) {
        printf("pil: pam_ftc_init(gains_default) returned %d\n", rc);
        return 6;
    }
    if (!write_results("pil_seq_out.txt", (const uint64_t(*)[PIL_RES_WORDS])seq_res, n_seq)
        || !write_results("pil_cases_out.txt", (const uint64_t(*)[PIL_RES_WORDS])cases_res, n_cases)) {
        return 5;
    }
    printf("pil: %ld sequence steps, %ld single-step cases\n", n_seq, n_cases);

#if defined(__arm__)
    if (cfg.paint) {
        FILE *f = fopen("pil_stack.txt", "w");
        if (f == NULL || fprintf(f, "# painted stack high-water mark of pam_ftc_step over every step"
                                    " (bytes below the caller's stack pointer)\n"
                                    "paint_bytes %lu\nstack_bytes %lu\n",
                                 (unsigned long)(PIL_PAINT_WORDS * 4u),
                                 (unsigned long)stack_bytes) < 0 || fclose(f) != 0) {
            printf("pil: cannot write pil_stack.txt\n");
            return 5;
        }
        printf("pil: stack high-water mark of pam_ftc_step: %lu bytes\n", (unsigned long)stack_bytes);
        if (stack_bytes == 0u) {
            printf("pil: the painted region (%lu bytes) was exhausted\n",
                   (unsigned long)(PIL_PAINT_WORDS * 4u));
            return 7;
        }
    }
    if (cfg.time && n_seq > 0) {
        long n_timed = 0, mismatches = 0;
        if (!timing_pass(n_seq, &cfg, &n_timed, &mismatches)) {
            return 5;
        }
        printf("pil: timed %ld steps x %lu repetitions\n", n_timed, cfg.reps);
        if (mismatches != 0) {
            printf("pil: %ld timed steps did not reproduce the first pass's outputs\n", mismatches);
            return 6;
        }
    }
#endif
    return 0;
}
