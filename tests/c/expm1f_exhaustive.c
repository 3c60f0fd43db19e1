/* Exhaustive accuracy check of the single-precision build's pam_ftc_expm1f over its domain x <= 0: every
 * negative float x = -m, m a bit pattern in [0, 0x7f800000) (all of them, in order of magnitude), then
 * the special values. Compiled against an "exact"-discretization pam_ftc.c (the only one that has it).
 * - m < 2^-25 (bits 0x33000000): |expm1 x - x| <= x^2/2 < |x| 2^-26, less than half the float spacing
 *   next to x towards zero (>= |x| 2^-24), so x is the float nearest expm1 x; checked r == x, bit for bit
 *   (so -0 gives -0).
 * - m >= 17.5 (bits 0x418c0000): x < -25 ln 2, so -1 < expm1 x < -1 + 2^-25 and -1 is the float nearest
 *   expm1 x; checked r == -1.
 * - the rest, [2^-25, 17.5) (2.4e8 floats, including the last ones below -25 ln 2 where the function is not
 *   yet saturated): compared with glibc's double expm1 (error < 1 double ulp, i.e. exact at float
 *   resolution), error in float ulps of the true value.
 * Specials: -inf gives -1, NaN gives NaN, +0 gives +0; x > 0 (outside the domain) gives +inf.
 * Prints the maximum error and where it occurs; exits 1 if it reaches MAX_ULP or any check fails.
 * Usage: expm1f_exhaustive MAX_ULP
 */
#define TINY_END 0x33000000UL
#define SAT_BEGIN 0x418c0000UL
#define INF_BITS 0x7f800000UL
#include "pam_ftc.c"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "float_ulp.h"

int main(int argc, char **argv)
{
    unsigned long b, worst_b = 0;
    double max_ulp, worst = 0.0;
    const float inf = from_bits(INF_BITS);
    const float positive[] = {1.4e-45f, 1e-30f, 0.25f, 1.0f, 88.0f, 89.0f, 3.4e38f};
    size_t i;
    if (argc != 2) {
        fprintf(stderr, "usage: %s MAX_ULP\n", argv[0]);
        return 2;
    }
    max_ulp = strtod(argv[1], NULL);
    for (b = 0; b < INF_BITS; ++b) {
        float x = -from_bits(b);
        float r = pam_ftc_expm1f(x);
        double t, err;
        if (b < TINY_END) {
            if (to_bits(r) != to_bits(x)) {
                printf("tiny x = %a: r = %a, not x\n", (double)x, (double)r);
                return 1;
            }
            continue;
        }
        if (b >= SAT_BEGIN) {
            if (r != -1.0f) {
                printf("x = %a <= -17.5: r = %a, not -1\n", (double)x, (double)r);
                return 1;
            }
            continue;
        }
        t = expm1((double)x);
        err = fabs((double)r - t) / ulp_of(t);
        if (err > worst) {
            worst = err;
            worst_b = b;
        }
    }
    if (pam_ftc_expm1f(-inf) != -1.0f || !isnan(pam_ftc_expm1f(from_bits(0x7fc00000UL)))
        || !isnan(pam_ftc_expm1f(from_bits(0xffc00000UL))) || to_bits(pam_ftc_expm1f(0.0f)) != 0UL
        || pam_ftc_expm1f(inf) != inf) {
        printf("special values wrong\n");
        return 1;
    }
    for (i = 0; i < sizeof positive / sizeof positive[0]; ++i) {
        if (pam_ftc_expm1f(positive[i]) != inf) {
            printf("x = %a > 0 (outside the domain): r = %a, not +inf\n", (double)positive[i],
                   (double)pam_ftc_expm1f(positive[i]));
            return 1;
        }
    }
    printf("max_ulp %.6f at -%a (bits 0x%08lx) over all x <= 0\n", worst, (double)from_bits(worst_b),
           worst_b | 0x80000000UL);
    return worst < max_ulp ? 0 : 1;
}
