/* Float bit patterns and float ulps, shared by the exhaustive accuracy checks (tanhf, expm1f). */
#ifndef FLOAT_ULP_H
#define FLOAT_ULP_H

#include <math.h>
#include <string.h>

/* The float with bit pattern b (b < 2^32). */
static inline float from_bits(unsigned long b)
{
    unsigned int u = (unsigned int)b;
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* The bit pattern of f. */
static inline unsigned long to_bits(float f)
{
    unsigned int u;
    memcpy(&u, &f, sizeof u);
    return (unsigned long)u;
}

/* The spacing of floats at the (double) value t: 2^(e - 24) for t = m 2^e, m in [0.5, 1). */
static inline double ulp_of(double t)
{
    int e;
    (void)frexp(t, &e);
    if (e < -125) {
        e = -125;                    /* subnormal range: fixed spacing 2^-149 */
    }
    return ldexp(1.0, e - 24);
}

#endif
