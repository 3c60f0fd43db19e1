/* Exhaustive check of the single build's pam_ftc_sqrtf and pam_ftc_fabsf (codegen/templates/_portable_sqrt.j2):
 * every STRIDE-th bit pattern b in [LO, HI) (STRIDE 1: every one; HI up to 100000000 = 2^32), compared with
 * the hardware sqrt through <math.h>'s sqrtf (IEEE-754: correctly rounded): the same bits, or both NaN (ours
 * quiet); and |x| bit for bit against b with the sign bit cleared (NaN included).
 * pam_ftc_sqrt.c is the template rendered with `typedef float pam_ftc_real;` in front (tests/test_portable_sqrt.py
 * writes it). Built with -DPAM_FTC_PORTABLE_MATH it checks the integer code; without, the FPU instruction.
 * Prints the path, the count checked and the first mismatch; exits 1 on a mismatch, 2 on bad usage.
 * Usage: sqrtf_exhaustive LO_HEX HI_HEX [STRIDE]
 */
#include "pam_ftc_sqrt.c"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "float_ulp.h"

#if defined(PAM_FTC_SQRT_VSQRT)
#define PATH "vsqrt.f32"
#elif defined(PAM_FTC_SQRT_SQRTSS)
#define PATH "sqrtss"
#else
#define PATH "portable"
#endif

int main(int argc, char **argv)
{
    unsigned long long lo, hi, stride, b, n = 0;
    char *end1, *end2, *end3 = NULL;
    if (argc != 3 && argc != 4) {
        fprintf(stderr, "usage: %s LO_HEX HI_HEX [STRIDE]\n", argv[0]);
        return 2;
    }
    lo = strtoull(argv[1], &end1, 16);
    hi = strtoull(argv[2], &end2, 16);
    stride = argc == 4 ? strtoull(argv[3], &end3, 10) : 1;
    if (end1 == argv[1] || *end1 || end2 == argv[2] || *end2 || (end3 && (end3 == argv[3] || *end3)) || hi > 0x100000000ULL || lo > hi || stride == 0) {
        fprintf(stderr, "%s: want LO_HEX <= HI_HEX <= 100000000 and STRIDE >= 1\n", argv[0]);
        return 2;
    }
    for (b = lo; b < hi; b += stride, ++n) {
        float x = from_bits((unsigned long)b);
        float r = pam_ftc_sqrtf(x);
        float t = sqrtf(x);
        unsigned long a = to_bits(pam_ftc_fabsf(x));
        if (isnan(t) ? !isnan(r) || (to_bits(r) & 0x00400000UL) == 0 : to_bits(r) != to_bits(t)) {
            printf("%s: sqrt of %a (bits 0x%08llx) = %a (0x%08lx), want %a (0x%08lx)\n", PATH, (double)x, b,
                   (double)r, to_bits(r), (double)t, to_bits(t));
            return 1;
        }
        if (a != (unsigned long)(b & 0x7fffffffULL)) {
            printf("%s: |.| of bits 0x%08llx = 0x%08lx\n", PATH, b, a);
            return 1;
        }
    }
    printf("%s: %llu patterns in [0x%08llx, 0x%08llx) stride %llu: all match\n", PATH, n, lo, hi, stride);
    return 0;
}
