/*
 * Bodies for the functions behind <math.h>'s isfinite and isnan (Frama-C's libc gives them contracts
 * only, and Eva reads "\result > 0 || \result < 0" as any int): their IEEE definitions, by
 * comparisons (every comparison with NaN is false), which Eva evaluates exactly on a class of values.
 * Comparisons are combined with & and arithmetic, not branches: Eva evaluates them forward, exactly,
 * whereas a branch on a float comparison keeps NaN in its "true" side (Frama-C 25).
 */
int __finitef(float f) { return (f >= -FLT_MAX) & (f <= FLT_MAX); }
int __finite(double d) { return (d >= -DBL_MAX) & (d <= DBL_MAX); }

/* FP_NAN (0) exactly for NaN; otherwise FP_INFINITE (1), FP_ZERO (2), FP_SUBNORMAL (3) or FP_NORMAL (4). */
int __fc_fpclassifyf(float x)
{
    int not_nan = (x >= -(float)INFINITY);
    int inf = (x > FLT_MAX) | (x < -FLT_MAX);
    int zero = (x == 0.0f);
    int sub = (x < FLT_MIN) & (x > -FLT_MIN) & !zero;
    return not_nan * (FP_NORMAL - (FP_NORMAL - FP_INFINITE) * inf - (FP_NORMAL - FP_ZERO) * zero
                      - (FP_NORMAL - FP_SUBNORMAL) * sub);
}

int __fc_fpclassify(double x)
{
    int not_nan = (x >= -(double)INFINITY);
    int inf = (x > DBL_MAX) | (x < -DBL_MAX);
    int zero = (x == 0.0);
    int sub = (x < DBL_MIN) & (x > -DBL_MIN) & !zero;
    return not_nan * (FP_NORMAL - (FP_NORMAL - FP_INFINITE) * inf - (FP_NORMAL - FP_ZERO) * zero
                      - (FP_NORMAL - FP_SUBNORMAL) * sub);
}

