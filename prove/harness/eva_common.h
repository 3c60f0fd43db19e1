/*
 * What the Eva drivers share: the build's contract file (for the helpers' contracts, and the double
 * build's renamed libm calls) and ways to make values of one class, each covering every float of it.
 */
#ifndef PROVE_EVA_COMMON_H
#define PROVE_EVA_COMMON_H

#include "contract.c"
#include "__fc_builtin.h"
#include <float.h>
#include <stdint.h>
#include "ieee_class.c"

#ifdef PROVE_F32
#define REAL_MAX FLT_MAX
#define REAL_TRUE_MIN FLT_TRUE_MIN
#define real_in(lo, hi) Frama_C_float_interval((lo), (hi))
#else
#define REAL_MAX DBL_MAX
#define REAL_TRUE_MIN DBL_TRUE_MIN
#define real_in(lo, hi) Frama_C_double_interval((lo), (hi))
#endif

/* Every bit pattern: any float, NaN and infinities included, and any uint32_t. */
#define ANY(obj) Frama_C_make_unknown((char *)&(obj), sizeof(obj))

/* One class of floats per call site: the classes a test needs cover all floats together. */
#define FINITE()   real_in(-REAL_MAX, REAL_MAX)
#define POSITIVE() real_in(REAL_TRUE_MIN, REAL_MAX)
#define NEGATIVE() real_in(-REAL_MAX, -REAL_TRUE_MIN)
#define ZERO()     real_in((pam_ftc_real)-0.0, (pam_ftc_real)0.0)
#define NAN_()     ((pam_ftc_real)NAN)
#define PINF()     ((pam_ftc_real)INFINITY)
#define NINF()     (-(pam_ftc_real)INFINITY)

#endif
