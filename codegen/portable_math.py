"""Constants of the single-precision build's own tanh and expm1 (pam_ftc_tanhf, pam_ftc_expm1f in
generated/c_f32/pam_ftc.c).

Why its own: newlib's tanhf and expm1f (on the Cortex-M4) and glibc's (on x86) differ by up to a few
ulp, so the same C gave different bits on the two (FIELD-NOTES). These functions use only +, -, *, /,
float<->int conversion and a table of powers of two, all exactly specified by IEEE 754, so every
conforming target computes the same bits (with -ffp-contract=off). Their accuracy is established by
exhaustion over every float input of their domain (tests/c/tanhf_exhaustive.c, tests/c/expm1f_exhaustive.c):
TANH_MAX_ULP and EXPM1_MAX_ULP below (error in ulps of the true value).

tanh (every float):
- |x| < SMALL: tanh(x) = x + x^3 P(x^2), P of degree 4; coefficients from a least-squares fit of the
  relative error on [0, 0.55] (numpy.linalg.lstsq on 200,001 points), rounded to float32.
- SMALL <= |x| < SATURATE: tanh(x) = 1 - 2/(e^(2x) + 1), e^y = 2^k e^r with k = round(y/ln 2), r by a
  Cody-Waite split of ln 2 (LN2_HI has 16 trailing zero bits, so k*LN2_HI is exact for k < 2^8), and
  e^r from its Taylor polynomial of degree 7 (|r| <= 0.35: truncation below 6e-9 relative).
- |x| >= SATURATE: +-1, the float nearest tanh(x) for every x >= 9.011.

expm1 (emitted only for the "exact" discretization, whose argument is -h*gamma*ts <= 0). Domain x <= 0:
- -EXPM1_SMALL <= x < -EXPM1_TINY: expm1(x) = x + x^2 Q(x), Q the Taylor polynomial 1/2 + x/6 + ... +
  x^5/5040 (EXP_TAYLOR[2:]): a polynomial of x itself, not e^x - 1, so nothing cancels near 0.
- EXPM1_SATURATE <= x < -EXPM1_SMALL: x = k ln 2 + r as for tanh (k in [-25, -1], |r| <= ln 2 / 2),
  expm1(x) = 2^k expm1(r) + (2^k - 1), expm1(r) by the same polynomial, 2^k from EXPM1_POW2[-k];
  2^k - 1 is exact for k >= -24 (k = -25 rounds it to -1: within the bound, by exhaustion).
- x < EXPM1_SATURATE, -inf included: -1, the float nearest expm1(x) for every x < -25 ln 2 = -17.33.
- -EXPM1_TINY <= x <= 0, +-0 included: x, the float nearest expm1(x) (|expm1(x) - x| <= x^2/2 is below
  half an ulp of x); keeps -0 and spares the polynomial an underflowing x^2.
- NaN: NaN. x > 0 is outside the domain (never needed: the gains are > 0 whenever the step commits a
  result; codegen.emit checks that every expm1 argument is -(product of gains)) and gives +inf, which
  every finiteness check of the step rejects: non-NaN in, non-NaN out, as codegen/certify.py's rule 3
  assumes.
"""
SMALL = 0.55
SATURATE = 9.0625           # > 9.011; 9.0625 = 145/16 is exact in float
TANH_POLY = (-0.33333319425582886, 0.13332699239253998, -0.053865090012550354, 0.021127300336956978,
             -0.006356587167829275)
INV_LN2 = 1.4426950408889634
LN2_HI = 0.693145751953125
LN2_LO = 1.4286068203094173e-06
EXP_TAYLOR = tuple(1.0 / f for f in (1, 1, 2, 6, 24, 120, 720, 5040))
POW2 = tuple(float(2**k) for k in range(28))   # k = round(2x/ln 2) <= 27 for 2x < 2*SATURATE
TANH_MAX_ULP = 2.0          # proven bound (exhaustive test asserts the measured maximum is below it)

EXPM1_SMALL = 0.34657359027997264               # ln 2 / 2
EXPM1_TINY = 2.0**-25
EXPM1_SATURATE = -17.5      # < -25 ln 2; exact in float; k = round(x/ln 2) >= -25 above it
EXPM1_POW2 = tuple(2.0**-k for k in range(26))  # 2^k = EXPM1_POW2[-k], k in [-25, 0]
EXPM1_MAX_ULP = 1.0         # proven bound over x <= 0 (exhaustive test: measured maximum below it)
