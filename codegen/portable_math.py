"""Constants of the single-precision build's own tanh (pam_ftc_tanhf in generated/c_f32/pam_ftc.c).

Why its own: newlib's tanhf (on the Cortex-M4) and glibc's (on x86) differ by up to a few ulp, so the
same C gave different bits on the two (FIELD-NOTES). pam_ftc_tanhf uses only +, -, *, /, float<->int
conversion and a table of powers of two, all exactly specified by IEEE 754, so every conforming target
computes the same bits (with -ffp-contract=off). Its accuracy is established by exhaustion over every
float input (tests/c/tanhf_exhaustive.c): TANH_MAX_ULP below.

- |x| < SMALL: tanh(x) = x + x^3 P(x^2), P of degree 4; coefficients from a least-squares fit of the
  relative error on [0, 0.55] (numpy.linalg.lstsq on 200,001 points), rounded to float32.
- SMALL <= |x| < SATURATE: tanh(x) = 1 - 2/(e^(2x) + 1), e^y = 2^k e^r with k = round(y/ln 2), r by a
  Cody-Waite split of ln 2 (LN2_HI has 16 trailing zero bits, so k*LN2_HI is exact for k < 2^8), and
  e^r from its Taylor polynomial of degree 7 (|r| <= 0.35: truncation below 6e-9 relative).
- |x| >= SATURATE: +-1, the float nearest tanh(x) for every x >= 9.011.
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
