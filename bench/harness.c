/*
 * harness.c -- the C driver of the controller-step benchmark (python -m bench).
 *
 * One executable per variant: this file is compiled with one of
 *   -DBENCH_KIND_API -DBENCH_STEP=<fn> -DBENCH_SET_GAINS=<fn>
 *                                       the pam_ftc.h API (generated builds, baselines): the gains
 *                                       are set once by set_gains, the step takes (st, in, out);
 *                                       -I selects generated/c or generated/c_f32 (the precision)
 *   -DBENCH_KIND_CASADI                 CasADi's generated pam_ftc_step(arg, res, iw, w, mem),
 *                                       casadi_step.h on the include path
 *   -DBENCH_KIND_SYMPY                  sympy_step(z, r), emitted by bench from sympy.cse + ccode
 * and linked with the variant's object file, never in the same translation unit (so it cannot be
 * inlined into the loop, and callgrind can count exactly the step function).
 *
 * Every variant does the same work per call: call the step on one 12-value record (x1, x2, yd,
 * yd_dot, yd_ddot, p_hat[3], g_hat[4]; each call independent, from the record's estimates), add
 * all nine outputs to an accumulator (written to a volatile sink at the end), count non-zero
 * status codes, and copy the record of two calls ahead into the buffers just used. The API kind
 * sets the gains once, before the loop (its set-gains call is not part of a sample: that is the
 * point of the API); CasADi's and SymPy's functions take the gains as inputs of every call.
 *
 * Usage:
 *   harness check RECORDS OUT    one call per record; OUT gets n x (rc, v, s, p_hat[3], g_hat[4])
 *   harness cases CASES OUT      per case (20 values: record then its own gains) one call from a
 *                                fresh state (set_gains(case gains) on a zeroed state: if it fails,
 *                                the state holds no gains); then (API kind) per case one call
 *                                after a runtime change of gains (set_gains(first case's gains),
 *                                then set_gains(case gains): if the second fails the first stay);
 *                                then three step calls with st, in, out NULL in turn, and two
 *                                set_gains calls with st, g NULL (row: its code and the state).
 *                                Out as above, v and s read back from a sentinel-filled output,
 *                                so "writes nothing" is visible
 *   harness count RECORDS PASSES PASSES x n calls (run under callgrind), prints "calls N"
 *   harness time RECORDS CALLS   one warm-up pass, then CALLS calls cycling through the records,
 *                                timed with CLOCK_MONOTONIC; prints "ns_per_call X"
 * File formats (little-endian double): RECORDS = n, gains[8], n x 12 values; CASES = n, n x 20.
 */
#define _POSIX_C_SOURCE 199309L

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#if defined(BENCH_KIND_CASADI)
#include "casadi_step.h"
typedef double real;
#elif defined(BENCH_KIND_SYMPY)
typedef double real;
void sympy_step(const double *z, double *r);
#elif defined(BENCH_KIND_API)
#include "pam_ftc.h"
typedef pam_ftc_real real;
/* The only two calls into the variant (generated: pam_ftc_set_gains, pam_ftc_step). */
int BENCH_SET_GAINS(pam_ftc_state *st, const pam_ftc_gains *g);
int BENCH_STEP(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out);
typedef char bench_layout_input[(sizeof(pam_ftc_input) == 5 * sizeof(real)) ? 1 : -1];
typedef char bench_layout_p_hat[(sizeof(((pam_ftc_state *)0)->p_hat) == 3 * sizeof(real)) ? 1 : -1];
typedef char bench_layout_g_hat[(sizeof(((pam_ftc_state *)0)->g_hat) == 4 * sizeof(real)) ? 1 : -1];
typedef char bench_layout_gains[(sizeof(pam_ftc_gains) == 8 * sizeof(real)) ? 1 : -1];
#else
#error "define BENCH_KIND_API, BENCH_KIND_CASADI or BENCH_KIND_SYMPY"
#endif

#define NREC 12   /* x1 x2 yd yd_dot yd_ddot p_hat[3] g_hat[4] */
#define NZ 20     /* NREC, then lambda_s gamma0 gamma1 gamma2 h1 h2 eps_v ts */
#define NRES 9    /* v s p_hat_next[3] g_hat_next[4] */
#define SENTINEL 7777.0
#if defined(BENCH_KIND_API)
#define CASE_PASSES 2   /* cases: 0 from a fresh state, 1 after a runtime change of gains */
#else
#define CASE_PASSES 1
#endif

static volatile double sink;

/* The step's buffers, twice: the timed loop fills one slot two calls ahead of its use, so the
 * stores of the copy have long retired when the step loads them (a copy made just before the
 * call would measure store-to-load forwarding stalls of the harness, not the step). z[NREC..NZ)
 * holds the gains. */
typedef struct {
    real z[NZ];
    real r[NRES];
#if defined(BENCH_KIND_API)
    pam_ftc_input in;
    pam_ftc_state st;
    pam_ftc_gains g;
    pam_ftc_output out;
#elif defined(BENCH_KIND_CASADI)
    const casadi_real *arg[64];
    casadi_real *res[64];
#endif
} bench_slot;

typedef struct {
    bench_slot slot[2];
#if defined(BENCH_KIND_CASADI)
    casadi_int *iw;
    casadi_real *w;
#endif
} bench_ctx;

static void ctx_init(bench_ctx *c)
{
    memset(c, 0, sizeof *c);
#if defined(BENCH_KIND_CASADI)
    {
        casadi_int n_arg, n_res, n_iw, n_w;
        int k, i;
        pam_ftc_step_work(&n_arg, &n_res, &n_iw, &n_w);
        if (n_arg > 64 || n_res > 64 || pam_ftc_step_n_in() != 15 || pam_ftc_step_n_out() != 4) {
            fprintf(stderr, "unexpected CasADi signature\n");
            exit(2);
        }
        c->iw = malloc(sizeof(casadi_int) * (size_t)(n_iw + 1));
        c->w = malloc(sizeof(casadi_real) * (size_t)(n_w + 1));
        for (k = 0; k < 2; ++k) {
            bench_slot *b = &c->slot[k];
            /* inputs x1 x2 yd yd_dot yd_ddot p_hat[3] g_hat[4] then the 8 gains, all read from z */
            for (i = 0; i < 5; ++i) {
                b->arg[i] = &b->z[i];
            }
            b->arg[5] = &b->z[5];
            b->arg[6] = &b->z[8];
            for (i = 0; i < 8; ++i) {
                b->arg[7 + i] = &b->z[12 + i];
            }
            b->res[0] = &b->r[0];
            b->res[1] = &b->r[1];
            b->res[2] = &b->r[2];
            b->res[3] = &b->r[5];
        }
    }
#endif
}

/* Set the gains of both slots (API kind: through set_gains, on the slot's state as it is);
 * returns set_gains' status (0 for the other kinds). */
static int ctx_gains(bench_ctx *c, const real *gains)
{
    int k, rc = 0;
    for (k = 0; k < 2; ++k) {
        memcpy(&c->slot[k].z[NREC], gains, 8 * sizeof(real));
#if defined(BENCH_KIND_API)
        memcpy(&c->slot[k].g, gains, sizeof c->slot[k].g);
        rc = BENCH_SET_GAINS(&c->slot[k].st, &c->slot[k].g);
#endif
    }
    return rc;
}

/* A slot's state as never set: zeroed, so that it holds no valid gains. */
static void ctx_fresh(bench_slot *b)
{
#if defined(BENCH_KIND_API)
    memset(&b->st, 0, sizeof b->st);
#else
    (void)b;
#endif
}

/* Copy one record into a slot's input buffers (API kind: the inputs and the estimates; the
 * gains' constants in the state are kept). */
static inline void ctx_load(bench_slot *b, const real *rec)
{
#if defined(BENCH_KIND_API)
    memcpy(&b->in, rec, sizeof b->in);
    memcpy(b->st.p_hat, rec + 5, sizeof b->st.p_hat);
    memcpy(b->st.g_hat, rec + 8, sizeof b->st.g_hat);
#else
    memcpy(b->z, rec, NREC * sizeof(real));
#endif
}

/* One call of the step on a slot; returns its status; the nine outputs are then in b->r
 * (API kind: read back from out and st). */
static inline int ctx_call(bench_ctx *c, bench_slot *b)
{
#if defined(BENCH_KIND_API)
    (void)c;
    return BENCH_STEP(&b->st, &b->in, &b->out);
#elif defined(BENCH_KIND_CASADI)
    return pam_ftc_step(b->arg, b->res, c->iw, c->w, 0);
#else
    (void)c;
    sympy_step(b->z, b->r);
    return 0;
#endif
}

static inline void ctx_results(bench_slot *b)
{
#if defined(BENCH_KIND_API)
    b->r[0] = b->out.v;
    b->r[1] = b->out.s;
    memcpy(&b->r[2], b->st.p_hat, sizeof b->st.p_hat);
    memcpy(&b->r[5], b->st.g_hat, sizeof b->st.g_hat);
#else
    (void)b;
#endif
}

/* The nine outputs of a call, summed (what keeps them live). */
static inline double ctx_sum(const bench_slot *b)
{
#if defined(BENCH_KIND_API)
    const pam_ftc_state *st = &b->st;
    return (double)(((b->out.v + b->out.s) + (st->p_hat[0] + st->p_hat[1]) + (st->p_hat[2] + st->g_hat[0]))
                    + ((st->g_hat[1] + st->g_hat[2]) + st->g_hat[3]));
#else
    const real *r = b->r;
    return (double)(((r[0] + r[1]) + (r[2] + r[3]) + (r[4] + r[5])) + ((r[6] + r[7]) + r[8]));
#endif
}

static double *read_doubles(const char *path, size_t *count)
{
    FILE *f = fopen(path, "rb");
    double *buf;
    long size;
    if (f == NULL || fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 8 || fseek(f, 0, SEEK_SET) != 0) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(3);
    }
    buf = malloc((size_t)size);
    if (buf == NULL || fread(buf, 1, (size_t)size, f) != (size_t)size) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(3);
    }
    fclose(f);
    *count = (size_t)size / sizeof(double);
    return buf;
}

static real *to_real(const double *x, size_t n)
{
    real *y = malloc(sizeof(real) * (n ? n : 1));
    size_t i;
    for (i = 0; i < n; ++i) {
        y[i] = (real)x[i];
    }
    return y;
}

static void write_result(FILE *f, int rc, bench_slot *b)
{
    double row[1 + NRES];
    int i;
    ctx_results(b);
    row[0] = (double)rc;
    for (i = 0; i < NRES; ++i) {
        row[1 + i] = (double)b->r[i];
    }
    fwrite(row, sizeof row, 1, f);
}

int main(int argc, char **argv)
{
    static bench_ctx ctx;
    bench_ctx *c = &ctx;
    bench_slot *b0 = &ctx.slot[0];
    size_t count, n, i;
    double *raw;
    const char *mode;
    if (argc != 4) {
        fprintf(stderr, "usage: %s check|cases|count|time FILE ARG\n", argv[0]);
        return 2;
    }
    mode = argv[1];
    raw = read_doubles(argv[2], &count);
    n = (size_t)raw[0];
    ctx_init(c);
    if (strcmp(mode, "cases") == 0) {
        real *cases;
        FILE *f = fopen(argv[3], "wb");
        int pass;
        if (count != 1 + n * NZ || f == NULL || n == 0) {
            fprintf(stderr, "bad cases file or output\n");
            return 3;
        }
        cases = to_real(raw + 1, n * NZ);
        for (pass = 0; pass < CASE_PASSES; ++pass) {
            for (i = 0; i < n; ++i) {
                int rc;
                ctx_fresh(&c->slot[0]);
                ctx_fresh(&c->slot[1]);
                if (pass == 1) {
                    (void)ctx_gains(c, cases + NREC);
                }
                (void)ctx_gains(c, cases + i * NZ + NREC);
                ctx_load(b0, cases + i * NZ);
#if defined(BENCH_KIND_API)
                b0->out.v = (real)SENTINEL;
                b0->out.s = (real)SENTINEL;
#endif
                rc = ctx_call(c, b0);
                write_result(f, rc, b0);
            }
        }
#if defined(BENCH_KIND_API)
        {
            int k;
            for (k = 0; k < 5; ++k) {   /* step: st, in, out NULL in turn; set_gains: st, g NULL */
                int rc;
                ctx_fresh(b0);
                (void)ctx_gains(c, cases + NREC);         /* the first case's gains, in b0->g too */
                ctx_load(b0, cases);
                b0->out.v = (real)SENTINEL;
                b0->out.s = (real)SENTINEL;
                if (k < 3) {
                    rc = BENCH_STEP(k == 0 ? NULL : &b0->st, k == 1 ? NULL : &b0->in, k == 2 ? NULL : &b0->out);
                } else {
                    rc = BENCH_SET_GAINS(k == 3 ? NULL : &b0->st, k == 4 ? NULL : &b0->g);
                }
                write_result(f, rc, b0);
            }
        }
#endif
        fclose(f);
        return 0;
    }
    {
        real *gains, *recs;
        if (count != 1 + 8 + n * NREC || n < 2) {
            fprintf(stderr, "bad records file\n");
            return 3;
        }
        gains = to_real(raw + 1, 8);
        recs = to_real(raw + 9, n * NREC);
        if (ctx_gains(c, gains) != 0) {
            fprintf(stderr, "the records' gains are refused by set_gains\n");
            return 4;
        }
        if (strcmp(mode, "check") == 0) {
            FILE *f = fopen(argv[3], "wb");
            if (f == NULL) {
                return 5;
            }
            for (i = 0; i < n; ++i) {
                int rc;
                ctx_load(b0, recs + i * NREC);
                rc = ctx_call(c, b0);
                write_result(f, rc, b0);
            }
            fclose(f);
            return 0;
        }
        if (strcmp(mode, "count") == 0 || strcmp(mode, "time") == 0) {
            int timed = strcmp(mode, "time") == 0;
            long long calls = atoll(argv[3]), k;
            double acc = 0.0;
            long bad = 0;
            struct timespec t0, t1;
            size_t j;
            if (!timed) {
                calls *= (long long)n;   /* count: argv[3] is the number of passes */
            }
            ctx_load(&c->slot[0], recs);
            ctx_load(&c->slot[1], recs + NREC);
            if (timed) {                  /* warm-up pass: caches, branch predictors */
                for (k = 0, j = 2; k < (long long)n; ++k) {
                    bench_slot *b = &c->slot[k & 1];
                    bad += ctx_call(c, b) != 0;
                    acc += ctx_sum(b);
                    ctx_load(b, recs + j * NREC);
                    j = (j + 1 == n) ? 0 : j + 1;
                }
                ctx_load(&c->slot[0], recs);
                ctx_load(&c->slot[1], recs + NREC);
            }
            clock_gettime(CLOCK_MONOTONIC, &t0);
            for (k = 0, j = 2; k < calls; ++k) {
                bench_slot *b = &c->slot[k & 1];
                bad += ctx_call(c, b) != 0;
                acc += ctx_sum(b);
                ctx_load(b, recs + j * NREC);   /* record k + 2, two calls ahead */
                j = (j + 1 == n) ? 0 : j + 1;
            }
            clock_gettime(CLOCK_MONOTONIC, &t1);
            sink = acc;
            if (timed) {
                double ns = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec));
                printf("ns_per_call %.6f\n", calls > 0 ? ns / (double)calls : 0.0);
            }
            printf("calls %lld\nbad %ld\nsink %.17g\n", calls, bad, (double)sink);
            return bad != 0 ? 6 : 0;
        }
    }
    fprintf(stderr, "unknown mode %s\n", mode);
    return 2;
}
