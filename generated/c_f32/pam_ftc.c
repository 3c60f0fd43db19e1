/*
 * pam_ftc.c -- GENERATED FILE, DO NOT EDIT. Regenerate with `make regenerate`.
 *
 * Build with -ffp-contract=off (GCC, Clang). GCC's GNU C default fuses a*b + c into FMAs where the
 * target has them and changes the bits (README: by how much). -std, -O, the float ABI and
 * -ffreestanding do not change them; -ffast-math and x87 excess precision would.
 *
 * Generator: pam-ftc codegen 0.1.0, template pam_ftc.c.j2; CasADi 3.8.2
 * Params:    paper.toml, SHA-256 9cf111c2594f9e5d13a4f01332d02fc58595498ce42be8b5908ff228828c5a90
 * Variant:   regressor "paper", discretization "euler", single precision (float)
 *
 * Robust adaptive fault-tolerant angle-tracking controller for a joint driven by two pneumatic
 * artificial muscles (Ma, Yan, Zhao, Ji), eqs (18)-(22), corrected as in
 * generated/derivation/report.md (tanh in (20); see the regressor above).
 */
#include "pam_ftc.h"

#include <math.h>
#include <stddef.h>

/* A conversion that C++ (-Wold-style-cast) and C (-Wconversion) both accept without a warning. */
#ifndef PAM_FTC_CAST
#ifdef __cplusplus
#define PAM_FTC_CAST(T, x) (static_cast<T>(x))
#else
#define PAM_FTC_CAST(T, x) ((T)(x))
#endif
#endif

/* |x| and sqrt for the single build, written here so that the object needs no libm under any flags.
 * Why: with -ffreestanding GCC no longer treats fabsf/sqrtf as builtins, and without -fno-math-errno
 * sqrtf keeps a library call for negative arguments (newlib's pulls in errno): a firmware project's
 * usual flags left undefined references (FIELD-NOTES). Both functions give the bits of IEEE-754 fabs
 * and sqrt (sqrt is correctly rounded, so any correctly rounded sqrt gives the same bits).
 * Which code computes them:
 *   PAM_FTC_SQRT_VSQRT   GCC/clang on 32-bit ARM with a single-precision FPU (__ARM_FP & 4): vsqrt.f32
 *   PAM_FTC_SQRT_SQRTSS  GCC/clang on x86 with SSE math (__SSE_MATH__, or __x86_64__ with __SSE__): sqrtss
 *   otherwise            integer arithmetic on the bit pattern (uint32_t, and uint64_t for 32x32->64
 *                        products: no float operation, no division, no libgcc helper on a Cortex-M3/M4)
 * Defining PAM_FTC_PORTABLE_MATH, or analysing with Frama-C (__FRAMAC__), selects the integer code for
 * both functions. */
#include <stdint.h>

#ifndef PAM_FTC_CAST
#ifdef __cplusplus
#define PAM_FTC_CAST(T, x) static_cast<T>(x)
#else
#define PAM_FTC_CAST(T, x) ((T)(x))
#endif
#endif

#if !defined(PAM_FTC_PORTABLE_MATH) && !defined(__FRAMAC__) && defined(__GNUC__) \
    && defined(__arm__) && defined(__ARM_FP) && (__ARM_FP & 4)
#define PAM_FTC_SQRT_VSQRT 1
#elif !defined(PAM_FTC_PORTABLE_MATH) && !defined(__FRAMAC__) && defined(__GNUC__) \
    && (defined(__SSE_MATH__) || (defined(__x86_64__) && defined(__SSE__)))
#define PAM_FTC_SQRT_SQRTSS 1
#endif

/* A float and its IEEE-754 bit pattern (reading the member not last written is defined in C99 and
 * supported by GCC and clang in C++; memcpy would be a library call under -ffreestanding -O0). */
typedef union {
    pam_ftc_real f;
    uint32_t u;
} pam_ftc_bits;
typedef char pam_ftc_real_is_binary32[(sizeof(pam_ftc_real) == sizeof(uint32_t)) ? 1 : -1];

/* |x|: x with its sign bit cleared, -0 and NaN included (IEEE-754 abs). __builtin_fabsf compiles to a
 * bit operation on every GCC/clang target, never a call (checked by tests/test_portable_sqrt.py with
 * arm-none-eabi-nm -u); the portable code clears the bit itself. Bit for bit against clearing the sign
 * bit for all 2^32 inputs: tests/c/sqrtf_exhaustive.c. Exists so that |x| needs no libm (fabsf is a
 * library call under -ffreestanding). */
static pam_ftc_real pam_ftc_fabsf(pam_ftc_real x)
{
#if defined(__GNUC__) && !defined(PAM_FTC_PORTABLE_MATH) && !defined(__FRAMAC__)
    return __builtin_fabsf(x);
#else
    pam_ftc_bits b;
    b.f = x;
    b.u &= 0x7fffffffu;
    return b.f;
#endif
}

#if !defined(PAM_FTC_SQRT_VSQRT) && !defined(PAM_FTC_SQRT_SQRTSS)
/* floor(a b / 2^32): the high word of the 64-bit product (one UMULL on a Cortex-M3/M4, inline). */
static uint32_t pam_ftc_mulhi(uint32_t a, uint32_t b)
{
    return PAM_FTC_CAST(uint32_t, (PAM_FTC_CAST(uint64_t, a)*b) >> 32);
}
#endif

/* sqrt(x) correctly rounded (to nearest, ties to even), with IEEE-754 special cases: sqrt(+-0) = +-0,
 * sqrt(+inf) = +inf, sqrt of a NaN is a NaN (quieted), of any x < 0 the default NaN. The FPU instruction
 * where there is one; otherwise integer arithmetic on the bit pattern:
 *   x = m 2^(E - 23), m in [2^23, 2^24) (subnormals normalised first). With mm = m 2^(1 + (E mod 2)) in
 *   [2^24, 2^26) and M = mm 2^22, sqrt(x) = sqrt(M) 2^(floor(E/2) - 23) and sqrt(M) in [2^23, 2^24).
 *   u = mm 2^6 is m' = mm / 2^24 in [1, 4) with 30 fraction bits; y approximates 1/sqrt(m') with 31:
 *   a quadratic in m' on [1, 2) and on [2, 4) (relative error 0.32%, coefficients of a minimax fit),
 *   then two Newton steps y <- y (3 - m' y^2) / 2 (error about 1.5 e^2 each, plus truncation).
 *   q = floor(m' y 2^23) is then within 1 of floor(sqrt(M)), and d = M - q^2 is exact in 32-bit
 *   arithmetic modulo 2^32 (|d| < 2^31). One step down if d < 0, one up if d > 2q, makes
 *   q = floor(sqrt(M)), d = M - q^2 in [0, 2q]. Rounding: sqrt(M) > q + 1/2 iff M >= q^2 + q + 1 iff d > q;
 *   a tie would need M = q^2 + q + 1/4, not an integer, so never occurs. q rounded up to 2^24 carries
 *   into the exponent field by the addition, as it should. No division, no float operation, no table.
 * Correct rounding is established by exhaustion: tests/c/sqrtf_exhaustive.c compares this code with the
 * hardware sqrt for all 2^32 bit patterns (which also shows that q is within 1 of floor(sqrt(M)) for
 * every m and parity), and the FPU paths on a strided subset. Exists so that sqrt needs no libm and
 * no errno under any flags (-ffreestanding, no -fno-math-errno, soft float). */
static pam_ftc_real pam_ftc_sqrtf(pam_ftc_real x)
{
#if defined(PAM_FTC_SQRT_VSQRT)
    pam_ftc_real r = x;
    __asm__("vsqrt.f32 %0, %0" : "+t"(r));
    return r;
#elif defined(PAM_FTC_SQRT_SQRTSS)
    pam_ftc_real r = x;
    __asm__("sqrtss %0, %0" : "+x"(r));
    return r;
#else
    pam_ftc_bits b;
    uint32_t m;
    uint32_t ep;
    uint32_t mm;
    uint32_t u;
    uint32_t y;
    uint32_t q;
    uint32_t d;
    int k;
    b.f = x;
    if (((b.u & 0x7fffffffu) == 0u) || (b.u == 0x7f800000u)) {
        /* +-0, +inf: the result is x itself */
    } else if (b.u > 0x7f800000u) {                 /* negative or NaN */
        b.u = ((b.u & 0x7fffffffu) > 0x7f800000u) ? (b.u | 0x00400000u) : 0x7fc00000u;
    } else {
        m = b.u & 0x007fffffu;
        ep = (b.u >> 23) + 127u;                    /* E + 254: same parity as E, and > 0 */
        if (ep == 127u) {                           /* subnormal: E = -126 before normalising */
            ep = 128u;
            while ((m & 0x00800000u) == 0u) {
                m <<= 1;
                --ep;
            }
        } else {
            m |= 0x00800000u;
        }
        mm = m << (1u + (ep & 1u));
        u = mm << 6;
        /* y = c0 - m' (c1 - c2 m'), c2 with 32 fraction bits, c1 with 30, c0 with 28 */
        if ((ep & 1u) != 0u) {                      /* m' in [2, 4) */
            y = (0x11df1a77u - pam_ftc_mulhi(u, 0x10878e2fu - pam_ftc_mulhi(u, 0x06aefc01u))) << 3;
        } else {                                    /* m' in [1, 2) */
            y = (0x19462c5bu - pam_ftc_mulhi(u, 0x2ec0a565u - pam_ftc_mulhi(u, 0x25ceca13u))) << 3;
        }
        for (k = 0; k < 2; ++k) {                   /* (3 - m' y^2) with 30 fraction bits, y' with 31 */
            y = pam_ftc_mulhi(y, (0x30000000u - pam_ftc_mulhi(u, pam_ftc_mulhi(y, y))) << 2) << 1;
        }
        q = pam_ftc_mulhi(u, y) >> 6;
        d = (mm << 22) - (q * q);                   /* M - q^2 modulo 2^32 */
        if ((d >> 31) != 0u) {
            --q;
            d += (q << 1) + 1u;
        } else if (d > (q << 1)) {
            d -= (q << 1) + 1u;
            ++q;
        } else {
            /* q = floor(sqrt(M)) already */
        }
        if (d > q) {
            ++q;
        }
        b.u = (((ep >> 1) - 1u) << 23) + q;         /* biased exponent floor(E/2) + 127, implicit bit in q */
    }
    return b.f;
#endif
}
/* tanh in float with only + - * /, float<->int conversion and a table of powers of two, so that every
 * IEEE-754 target computes the same bits (libm tanhf differs between newlib and glibc). Error < 2 ulp
 * for every float input, established by exhaustion (tests/c/tanhf_exhaustive.c). Odd; tanh(+-inf) = +-1;
 * NaN in, NaN out. Constants: codegen/portable_math.py. */
static pam_ftc_real pam_ftc_tanhf(pam_ftc_real x)
{
    static const pam_ftc_real pam_ftc_pow2[28] = {
        1.0f,
        2.0f,
        4.0f,
        8.0f,
        16.0f,
        32.0f,
        64.0f,
        128.0f,
        256.0f,
        512.0f,
        1024.0f,
        2048.0f,
        4096.0f,
        8192.0f,
        16384.0f,
        32768.0f,
        65536.0f,
        131072.0f,
        262144.0f,
        524288.0f,
        1048576.0f,
        2097152.0f,
        4194304.0f,
        8388608.0f,
        16777216.0f,
        33554432.0f,
        67108864.0f,
        134217728.0f
    };
    const pam_ftc_real a = pam_ftc_fabsf(x);
    pam_ftc_real r;
    if (a < 0.550000012f) {
        /* odd polynomial on x itself: the same bits as on |x| with the sign put back (rounding is symmetric) */
        const pam_ftc_real z = x*x;
        r = x + ((x*z)*(-0.333333194f + (z*(0.133326992f + (z*(-0.05386509f + (z*(0.0211273003f + (z*(-0.00635658717f))))))))));
    } else if (a < 9.0625f) {
        const pam_ftc_real y = a + a;
        const pam_ftc_real kr = (y*1.44269502f) + 0.5f;
        const int k = PAM_FTC_CAST(int, kr);
        const pam_ftc_real kf = PAM_FTC_CAST(pam_ftc_real, k);
        const pam_ftc_real q = (y - (kf*0.693145752f)) - (kf*1.42860677e-06f);
        const pam_ftc_real e = 1.0f + (q*(1.0f + (q*(0.5f + (q*(0.166666672f + (q*(0.0416666679f
            + (q*(0.00833333377f + (q*(0.00138888892f + (q*0.000198412701f)))))))))))));
        const pam_ftc_real t = 1.0f - (2.0f/((e*pam_ftc_pow2[k]) + 1.0f));
        r = (x < 0.0f) ? -t : t;
    } else if (isnan(x) == 0) {
        r = (x < 0.0f) ? -1.0f : 1.0f;
    } else {
        r = x;                                  /* NaN in, NaN out: tested last, it is the rarest case */
    }
    return r;
}

void pam_ftc_gains_default(pam_ftc_gains *g)
{
    if (g != NULL) {
        g->lambda_s = 2.0f;
        g->gamma0 = 10.0f;
        g->gamma1 = 5.0f;
        g->gamma2 = 5.0f;
        g->h1 = 2.0f;
        g->h2 = 2.0f;
        g->eps_v = 0.100000001f;
        g->ts = 0.00100000005f;
    }
}

static int pam_ftc_gains_valid(const pam_ftc_gains *g)
{
    return isfinite(g->lambda_s) && (g->lambda_s > 0.0f)
        && isfinite(g->gamma0) && (g->gamma0 > 0.0f)
        && isfinite(g->gamma1) && (g->gamma1 > 0.0f)
        && isfinite(g->gamma2) && (g->gamma2 > 0.0f)
        && isfinite(g->h1) && (g->h1 > 0.0f)
        && isfinite(g->h2) && (g->h2 > 0.0f)
        && isfinite(g->eps_v) && (g->eps_v > 0.0f)
        && isfinite(g->ts) && (g->ts > 0.0f);
}

/* Validate the gains, then compute the coefficients k[] the step reads: the 15 instructions of the
 * step that depend on the gains alone, evaluated here once instead of every sample (same operations, same
 * bits). The header lists k[]. */
int pam_ftc_set_gains(pam_ftc_state *st, const pam_ftc_gains *g)
{
    int rc;
    if ((st == NULL) || (g == NULL)) {
        rc = PAM_FTC_ERR_ARG;
    } else if (!pam_ftc_gains_valid(g)) {
        rc = PAM_FTC_ERR_GAINS;
    } else {
        const pam_ftc_real w11 = g->lambda_s;
        const pam_ftc_real w16 = g->gamma0;
        const pam_ftc_real w38 = 1.0f;
        const pam_ftc_real w39 = g->gamma1;
        const pam_ftc_real w40 = g->ts;
        const pam_ftc_real w41 = w39*w40;
        const pam_ftc_real w42 = g->h1;
        const pam_ftc_real w43 = w41*w42;
        const pam_ftc_real w44 = w38 - w43;
        const pam_ftc_real w54 = g->gamma2;
        const pam_ftc_real w55 = w54*w40;
        const pam_ftc_real w58 = g->h2;
        const pam_ftc_real w59 = w55*w58;
        const pam_ftc_real w60 = w38 - w59;
        const pam_ftc_real w73 = g->eps_v;
        st->k[0] = w11;
        st->k[1] = w16;
        st->k[2] = w41;
        st->k[3] = w44;
        st->k[4] = w55;
        st->k[5] = w60;
        st->k[6] = w73;
        st->ready = PAM_FTC_READY;
        rc = PAM_FTC_OK;
    }
    return rc;
}

int pam_ftc_init(pam_ftc_state *st, const pam_ftc_gains *g)
{
    int rc = pam_ftc_set_gains(st, g);
    if (rc == PAM_FTC_OK) {
        st->p_hat[0] = 0.0f;
        st->p_hat[1] = 0.0f;
        st->p_hat[2] = 0.0f;
        st->g_hat[0] = 0.0f;
        st->g_hat[1] = 0.0f;
        st->g_hat[2] = 0.0f;
        st->g_hat[3] = 0.0f;
    }
    return rc;
}

static int pam_ftc_all_finite(const pam_ftc_real *x, int n)
{
    int i;
    int ok = 1;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            ok = 0;
        }
    }
    return ok;
}

/* The slow path's verdict on a sample the step refused: the contract's first failing check. */
static int pam_ftc_diagnose(const pam_ftc_state *st, const pam_ftc_input *in)
{
    int rc;
    if (!(isfinite(in->x1) && isfinite(in->x2) && isfinite(in->yd) && isfinite(in->yd_dot) && isfinite(in->yd_ddot))) {
        rc = PAM_FTC_ERR_INPUT;
    } else if (!(pam_ftc_all_finite(st->p_hat, PAM_FTC_N_P_HAT) && pam_ftc_all_finite(st->g_hat, PAM_FTC_N_G_HAT))) {
        rc = PAM_FTC_ERR_STATE;
    } else {
        rc = PAM_FTC_ERR_RANGE;
    }
    return rc;
}

/* What tail[] holds after pam_ftc_tail. */
#define PAM_FTC_TAIL_V 0
#define PAM_FTC_N_TAIL 1

/* tanh and the instructions after it: v from tanh's argument w74 and the
 * values before tanh that they read (called by the fast path and by the slow path). */
static void pam_ftc_tail(pam_ftc_real w74, pam_ftc_real w33, pam_ftc_real w18, pam_ftc_real tail[PAM_FTC_N_TAIL])
{
    const pam_ftc_real w34 = pam_ftc_tanhf(w74);
    const pam_ftc_real w35 = w33*w34;
    const pam_ftc_real w36 = w18 + w35;
    const pam_ftc_real w37 = -w36;
    tail[PAM_FTC_TAIL_V] = w37;
}

/* The slow path is out of line, so that the fast path keeps nothing alive for it. */
#if defined(__GNUC__)
#define PAM_FTC_COLD __attribute__((noinline, cold))
#else
#define PAM_FTC_COLD
#endif
#define PAM_FTC_N_SLOW 12

/* The slow path: a sample whose fast test (a sum) was not finite. r[] holds the step's values
 * (w15, w48, w51, w53, w62, w65, w68, w71, w72, w74, w33, w18). It accepts the sample if every
 * value the test sums is finite one by one (the sum may just have overflowed), deciding v from tanh
 * itself rather than from its bounds; otherwise it writes v = s = 0 and the contract's code. */
static PAM_FTC_COLD int pam_ftc_slow(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out,
                                     const pam_ftc_real r[PAM_FTC_N_SLOW])
{
    int rc = PAM_FTC_ERR_RANGE;
    pam_ftc_real tail[PAM_FTC_N_TAIL];
    if (isfinite(r[0]) && isfinite(r[1]) && isfinite(r[2]) && isfinite(r[3]) && isfinite(r[4]) && isfinite(r[5]) && isfinite(r[6]) && isfinite(r[7]) && isfinite(in->yd_ddot) && isfinite(r[8]) && !isnan(r[9])) {
        pam_ftc_tail(r[9], r[10], r[11], tail);
        if (isfinite(tail[PAM_FTC_TAIL_V]) != 0) {
            out->s = r[0];
            st->p_hat[0] = r[1];
            st->p_hat[1] = r[2];
            st->p_hat[2] = r[3];
            st->g_hat[0] = r[4];
            st->g_hat[1] = r[5];
            st->g_hat[2] = r[6];
            st->g_hat[3] = r[7];
            out->v = tail[PAM_FTC_TAIL_V];
            rc = PAM_FTC_OK;
        }
    }
    if (rc != PAM_FTC_OK) {
        rc = pam_ftc_diagnose(st, in);
        out->v = 0.0f;
        out->s = 0.0f;
    }
    return rc;
}

/*
 * pam_ftc_step: CasADi's instruction list of the step (85 instructions, each value computed
 * once; 15 of them, on the gains alone, live in pam_ftc_set_gains), each statement printed once.
 * Everything that does not need tanh is computed first, with v at tanh = +1 and -1. The sample is
 * accepted at once if the sum of s, the next estimates, those two bounds of v, the inputs no result
 * depends on (yd_ddot), tanh's dividend s*G_hat^T w and its argument is finite
 * (proof: codegen/certify.py; the other 18 inputs and the estimates each reach a term through
 * + - * / sqrt |.| only, which keep inf and NaN; v lies between its two bounds). Then s and the
 * estimates are committed before tanh is called, and v after it. Any other sample goes to pam_ftc_slow.
 * tanh's dividend is in the test so that its overflow (huge eps_v with huge s*G_hat^T w) is
 * PAM_FTC_ERR_RANGE, not a tanh of +-inf; its argument, so that a k[] set_gains never wrote cannot
 * make it NaN.
 */
int pam_ftc_step(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
{
    int rc;
    if ((st == NULL) || (in == NULL) || (out == NULL)) {
        rc = PAM_FTC_ERR_ARG;
    } else if (st->ready != PAM_FTC_READY) {
        out->v = 0.0f;
        out->s = 0.0f;
        rc = PAM_FTC_ERR_GAINS;
    } else {
        /* before tanh: 63 statements */
        const pam_ftc_real w0 = st->p_hat[2];
        const pam_ftc_real w1 = in->x2;
        const pam_ftc_real w2 = in->yd_dot;
        const pam_ftc_real w3 = w1 - w2;
        const pam_ftc_real w4 = st->p_hat[0];
        const pam_ftc_real w5 = w3*w4;
        const pam_ftc_real w6 = w0 + w5;
        const pam_ftc_real w7 = st->p_hat[1];
        const pam_ftc_real w8 = in->x1;
        const pam_ftc_real w9 = w7*w8;
        const pam_ftc_real w10 = w6 + w9;
        const pam_ftc_real w11 = st->k[0];
        const pam_ftc_real w12 = in->yd;
        const pam_ftc_real w13 = w8 - w12;
        const pam_ftc_real w14 = w11*w13;
        const pam_ftc_real w15 = w3 + w14;
        const pam_ftc_real w16 = st->k[1];
        const pam_ftc_real w17 = w15*w16;
        const pam_ftc_real w18 = w10 + w17;
        const pam_ftc_real w19 = st->g_hat[0];
        const pam_ftc_real w20 = w8*w8;
        const pam_ftc_real w21 = w1*w1;
        const pam_ftc_real w22 = w20 + w21;
        const pam_ftc_real w23 = pam_ftc_sqrtf(w22);
        const pam_ftc_real w24 = st->g_hat[1];
        const pam_ftc_real w25 = w23*w24;
        const pam_ftc_real w26 = w19 + w25;
        const pam_ftc_real w27 = st->g_hat[2];
        const pam_ftc_real w28 = w22*w27;
        const pam_ftc_real w29 = w26 + w28;
        const pam_ftc_real w30 = st->g_hat[3];
        const pam_ftc_real w31 = pam_ftc_fabsf(w10);
        const pam_ftc_real w32 = w30*w31;
        const pam_ftc_real w33 = w29 + w32;
        const pam_ftc_real w41 = st->k[2];
        const pam_ftc_real w44 = st->k[3];
        const pam_ftc_real w45 = w44*w4;
        const pam_ftc_real w46 = w41*w15;
        const pam_ftc_real w47 = w46*w3;
        const pam_ftc_real w48 = w45 + w47;
        const pam_ftc_real w49 = w44*w7;
        const pam_ftc_real w50 = w46*w8;
        const pam_ftc_real w51 = w49 + w50;
        const pam_ftc_real w52 = w44*w0;
        const pam_ftc_real w53 = w46 + w52;
        const pam_ftc_real w55 = st->k[4];
        const pam_ftc_real w56 = pam_ftc_fabsf(w15);
        const pam_ftc_real w57 = w55*w56;
        const pam_ftc_real w60 = st->k[5];
        const pam_ftc_real w61 = w60*w19;
        const pam_ftc_real w62 = w57 + w61;
        const pam_ftc_real w63 = w60*w24;
        const pam_ftc_real w64 = w57*w23;
        const pam_ftc_real w65 = w63 + w64;
        const pam_ftc_real w66 = w60*w27;
        const pam_ftc_real w67 = w57*w22;
        const pam_ftc_real w68 = w66 + w67;
        const pam_ftc_real w69 = w60*w30;
        const pam_ftc_real w70 = w57*w31;
        const pam_ftc_real w71 = w69 + w70;
        const pam_ftc_real w72 = w33*w15;
        const pam_ftc_real w73 = st->k[6];
        const pam_ftc_real w74 = w72/w73;
        /* v at tanh = +1 and at tanh = -1 */
        const pam_ftc_real w34_hi = 1.0f;
        const pam_ftc_real w35_hi = w33*w34_hi;
        const pam_ftc_real w36_hi = w18 + w35_hi;
        const pam_ftc_real w37_hi = -w36_hi;
        const pam_ftc_real w34_lo = -1.0f;
        const pam_ftc_real w35_lo = w33*w34_lo;
        const pam_ftc_real w36_lo = w18 + w35_lo;
        const pam_ftc_real w37_lo = -w36_lo;
        const pam_ftc_real sum = (((w15 + w48) + (w51 + w53)) + ((w62 + w65) + (w68 + w71))) + (((w37_hi + w37_lo) + (in->yd_ddot + w72)) + w74);
        if (isfinite(sum) != 0) {
            pam_ftc_real tail[PAM_FTC_N_TAIL];
            out->s = w15;
            st->p_hat[0] = w48;
            st->p_hat[1] = w51;
            st->p_hat[2] = w53;
            st->g_hat[0] = w62;
            st->g_hat[1] = w65;
            st->g_hat[2] = w68;
            st->g_hat[3] = w71;
            pam_ftc_tail(w74, w33, w18, tail);
            out->v = tail[PAM_FTC_TAIL_V];
            rc = PAM_FTC_OK;
        } else {
            const pam_ftc_real r[PAM_FTC_N_SLOW] = {w15, w48, w51, w53, w62, w65, w68, w71, w72, w74, w33, w18};
            rc = pam_ftc_slow(st, in, out, r);
        }
    }
    return rc;
}

/* x limited to the valve's physical range [PAM_FTC_U_L_MIN, PAM_FTC_U_L_MAX] by comparisons alone (no
 * libm): a limited value is exactly the bound. x is never NaN here (u0 +- c_u*v of a finite v). */
static pam_ftc_real pam_ftc_valve_limit(pam_ftc_real x)
{
    return (x < PAM_FTC_U_L_MIN) ? PAM_FTC_U_L_MIN : ((x > PAM_FTC_U_L_MAX) ? PAM_FTC_U_L_MAX : x);
}

/* Eqs (2)-(3): muscle 1's valve gets u0 + c_u*v, muscle 2's u0 - c_u*v, each limited to the valve's range. */
int pam_ftc_valve_voltages(const pam_ftc_output *out, pam_ftc_real *u_l1, pam_ftc_real *u_l2)
{
    int rc;
    if ((out == NULL) || (u_l1 == NULL) || (u_l2 == NULL)) {
        rc = PAM_FTC_ERR_ARG;
    } else if (isfinite(out->v) == 0) {
        rc = PAM_FTC_ERR_INPUT;
    } else {
        const pam_ftc_real c_u_v = PAM_FTC_C_U*out->v;
        *u_l1 = pam_ftc_valve_limit(PAM_FTC_U0 + c_u_v);
        *u_l2 = pam_ftc_valve_limit(PAM_FTC_U0 - c_u_v);
        rc = PAM_FTC_OK;
    }
    return rc;
}
