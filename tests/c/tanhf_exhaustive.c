/* Exhaustive accuracy check of the single-precision build's pam_ftc_tanhf: every float x in the
 * bit-pattern range [LO, HI) (non-negative floats are ordered like their bit patterns), compared with
 * glibc's double tanh (error < 1 double ulp, i.e. exact at float resolution). Prints the maximum error in
 * float ulps of the true value and where it occurs; exits 1 if it reaches MAX_ULP or any check fails.
 * Below 2^-12 (bits 0x39800000) |x - tanh x| < x^3/3 <= x 2^-24/3, under 2/3 ulp, so returning x is
 * within the bound; there the function returns a + a z P(z) with |z P(z)| < 2^-25, which rounds to a.
 * At and above 9.5 (bits 0x41180000) 1 - tanh x < 2 e^-19 < 2^-25, so the float nearest tanh x is 1.
 * Those two ranges are checked with STRIDE (every STRIDE-th bit pattern: r == x, resp. r == 1), the
 * rest, [2^-12, 9.5), exhaustively.
 * Usage: tanhf_exhaustive LO_HEX HI_HEX MAX_ULP
 */
#define TINY_END 0x39800000UL
#define SAT_BEGIN 0x41180000UL
#define STRIDE 101UL
#include "pam_ftc.c"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "float_ulp.h"

int main(int argc, char **argv)
{
    unsigned long lo, hi, b, worst_b = 0;
    double max_ulp, worst = 0.0;
    if (argc != 4) {
        fprintf(stderr, "usage: %s LO_HEX HI_HEX MAX_ULP\n", argv[0]);
        return 2;
    }
    lo = strtoul(argv[1], NULL, 16);
    hi = strtoul(argv[2], NULL, 16);
    max_ulp = strtod(argv[3], NULL);
    for (b = lo; b < hi; ++b) {
        float x = from_bits(b);
        float r = pam_ftc_tanhf(x);
        double t, err;
        if (b < TINY_END) {
            if (r != x) {
                printf("tiny x = %a: r = %a, not x\n", (double)x, (double)r);
                return 1;
            }
            b += STRIDE - 1;
            continue;
        }
        if (b >= SAT_BEGIN) {
            if (r != 1.0f) {
                printf("x = %a >= 9.5: r = %a, not 1\n", (double)x, (double)r);
                return 1;
            }
            b += STRIDE - 1;
            continue;
        }
        t = tanh((double)x);
        err = t == 0.0 ? fabs((double)r) / ldexp(1.0, -149) : fabs((double)r - t) / ulp_of(t);
        if (err > worst) {
            worst = err;
            worst_b = b;
        }
        if (pam_ftc_tanhf(-x) != -r) {
            printf("not odd at %a\n", (double)x);
            return 1;
        }
    }
    if (pam_ftc_tanhf(from_bits(0x7f800000UL)) != 1.0f || pam_ftc_tanhf(-from_bits(0x7f800000UL)) != -1.0f
        || !isnan(pam_ftc_tanhf(from_bits(0x7fc00000UL)))) {
        printf("special values wrong\n");
        return 1;
    }
    printf("max_ulp %.6f at %a (bits 0x%08lx) over [0x%08lx, 0x%08lx)\n", worst, (double)from_bits(worst_b), worst_b, lo, hi);
    return worst < max_ulp ? 0 : 1;
}
