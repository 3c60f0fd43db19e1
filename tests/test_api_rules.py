"""The C API's stated rules (the header's and the README's), each tested against the generated builds.

- tanh's guard: an overflowing dividend s*G_hat^T w (huge eps_v and huge G_hat) is PAM_FTC_ERR_RANGE,
  not an OK step whose tanh saw +-inf; when the dividend is finite the step is accurate.
- pointers: *in is only read, *out only written (its old contents never matter), *st written only on OK.
- arithmetic: non-trapping IEEE is required; with traps on, the params file's closed loop (its SIL
  run's inputs) raises none, and a refused overflowing input raises SIGFPE (why traps must be off).
"""
from __future__ import annotations

import math
import signal
import subprocess

import numpy as np
import pytest

from codegen.layout import GAINS
from codegen.loader import CController
from test_codegen_c import BUILDS, GENERATED, run

OK, ERR_RANGE = 0, 5


@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    lib = tmp_path_factory.mktemp("lib")
    return {b: CController(GENERATED / b, build_dir=lib) for b in BUILDS}


def _vector(c: CController, x1, g0, eps_v):
    """x1 (yd = 0, so s = lambda_s*x1), G_hat = [g0, 0, 0, 0], p_hat = 0; the params file's gains, but eps_v."""
    g = c.gains_default()
    gains = [getattr(g, m.name) for m in GAINS]
    gains[[m.name for m in GAINS].index("eps_v")] = eps_v
    return np.array([x1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0, g0, 0, 0, 0, *gains]), float(g.lambda_s), float(g.gamma0)


def test_tanh_dividend_overflow_is_range(ctl):
    """The issue's case: eps_v = 1e308, G_hat[0] = 1e308 and s of order 1: s*G overflows, tanh would see
    +inf and give 1 where tanh(s) < 1 -- once an OK step several per cent off; now PAM_FTC_ERR_RANGE."""
    for build, huge in (("c", 1e308), ("c_f32", 3e38)):
        z, lam, _ = _vector(ctl[build], 1.0, huge, huge)
        z[0] = 2.0 / lam                                           # s = 2
        rc, y = ctl[build].step_vector(z)
        assert rc == ERR_RANGE and y[0] == 0.0 and y[1] == 0.0, (build, rc)


def test_tanh_finite_dividend_is_accurate(ctl):
    """Dividend finite: v = -(gamma0*s + G*tanh(s*G/eps_v)) to rounding, even with eps_v = 1e308."""
    for s_target, g0, eps in ((2.0, 1e307, 1e308), (2.0, 0.5, 1e300), (0.6, 2.0, 0.1)):
        z, lam, gamma0 = _vector(ctl["c"], 0.0, g0, eps)
        z[0] = s_target / lam
        s = lam * z[0]
        exact = -(gamma0 * s + g0 * math.tanh(s * g0 / eps))
        rc, y = ctl["c"].step_vector(z)
        assert rc == OK and abs(y[0] - exact) <= 8e-16 * abs(exact), (s_target, g0, eps, y[0], exact)


DRIVER = r"""
#define _GNU_SOURCE
#include <fenv.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "pam_ftc.h"

/* Rules of the header: *in only read, *out only written, *st written only on OK. */
static int pointer_rules(void)
{
    pam_ftc_gains g;
    pam_ftc_state st, st_copy;
    pam_ftc_input in, in_copy;
    pam_ftc_output a, b;
    int k;
    pam_ftc_gains_default(&g);
    if (pam_ftc_init(&st, &g) != PAM_FTC_OK) return 1;
    for (k = 0; k < 2000; ++k) {
        int rc1, rc2;
        pam_ftc_state twin = st;
        memset(&in, 0, sizeof in);
        in.x1 = (pam_ftc_real)(1.0 - 0.001 * k);
        in.x2 = (pam_ftc_real)(0.01 * (k % 13));
        in.yd = (pam_ftc_real)0.25;
        if (k % 97 == 5) in.x2 = (pam_ftc_real)NAN;              /* a refused sample now and then */
        in_copy = in;
        st_copy = st;
        memset(&a, 0, sizeof a);
        memset(&b, 0xff, sizeof b);                              /* NaN-filled: must not matter */
        rc1 = pam_ftc_step(&st, &in, &a);
        rc2 = pam_ftc_step(&twin, &in, &b);
        if (rc1 != rc2 || memcmp(&a, &b, sizeof a) != 0 || memcmp(&st, &twin, sizeof st) != 0) return 2;
        if (memcmp(&in, &in_copy, sizeof in) != 0) return 3;
        if (rc1 != PAM_FTC_OK && memcmp(&st, &st_copy, sizeof st) != 0) return 4;
    }
    return 0;
}

/* With traps on, the params file's closed loop (its inputs, recorded by the SIL run, in a file of
 * doubles x1 x2 yd yd_dot yd_ddot per sample), valve voltages included, raises none; the caller
 * checks the exit status. */
static int trapped_loop(const char *path)
{
    pam_ftc_gains g;
    pam_ftc_state st;
    pam_ftc_input in;
    pam_ftc_output out;
    pam_ftc_real u_l1, u_l2;
    double r[5];
    long n = 0;
    FILE *f = fopen(path, "rb");
    if (f == NULL) return 8;
    pam_ftc_gains_default(&g);
    if (pam_ftc_init(&st, &g) != PAM_FTC_OK) return 1;
    feenableexcept(FE_OVERFLOW | FE_INVALID | FE_DIVBYZERO);
    while (fread(r, sizeof r, 1, f) == 1) {
        in.x1 = (pam_ftc_real)r[0];
        in.x2 = (pam_ftc_real)r[1];
        in.yd = (pam_ftc_real)r[2];
        in.yd_dot = (pam_ftc_real)r[3];
        in.yd_ddot = (pam_ftc_real)r[4];
        if (pam_ftc_step(&st, &in, &out) != PAM_FTC_OK) return 5;
        if (pam_ftc_valve_voltages(&out, &u_l1, &u_l2) != PAM_FTC_OK) return 10;
        ++n;
    }
    fclose(f);
    return n > 0 ? 0 : 9;
}

/* With traps on, a refused overflowing input: SIGFPE (the exit status tells). */
static int trapped_overflow(void)
{
    pam_ftc_gains g;
    pam_ftc_state st;
    pam_ftc_input in;
    pam_ftc_output out;
    volatile double huge = (sizeof(pam_ftc_real) == sizeof(double)) ? 1e200 : 1e30;
    pam_ftc_gains_default(&g);
    if (pam_ftc_init(&st, &g) != PAM_FTC_OK) return 1;
    memset(&in, 0, sizeof in);
    in.x1 = (pam_ftc_real)huge;
    feenableexcept(FE_OVERFLOW | FE_INVALID | FE_DIVBYZERO);
    return pam_ftc_step(&st, &in, &out) == PAM_FTC_ERR_RANGE ? 6 : 7;
}

int main(int argc, char **argv)
{
    if (argc == 1) return pointer_rules();
    if (argc == 2) return trapped_loop(argv[1]);
    return trapped_overflow();
}
"""


@pytest.fixture(scope="module")
def loop_inputs(tmp_path_factory):
    """The params file's closed-loop inputs (x1, x2 and the reference per sample), from its SIL run."""
    from derivation.params import load_params
    from simulation.sil import reference, run_sil
    params = load_params()
    res = run_sil(params, precision="double")
    rows = [[x1, x2, *reference(params, t)] for t, x1, x2 in zip(res["t"], res["x1"], res["x2"])]
    path = tmp_path_factory.mktemp("loop") / "inputs.bin"
    np.asarray(rows, dtype=np.float64).tofile(path)
    assert len(rows) > 100
    return path


@pytest.mark.parametrize("build", BUILDS)
def test_pointer_and_trap_rules(build, tmp_path, loop_inputs):
    src = tmp_path / "rules.c"
    src.write_text(DRIVER)
    exe = tmp_path / "rules"
    run(["gcc", "-std=c99", "-O2", "-ffp-contract=off", "-I", GENERATED / build, src, GENERATED / build / "pam_ftc.c",
         "-o", exe, "-lm"])
    assert subprocess.run([str(exe)]).returncode == 0                         # pointer rules
    assert subprocess.run([str(exe), str(loop_inputs)]).returncode == 0       # traps on: the loop raises none
    trapped = subprocess.run([str(exe), "overflow", "x"])
    assert trapped.returncode == -signal.SIGFPE, trapped.returncode          # why traps must be off
    header = (GENERATED / build / "pam_ftc.h").read_text()
    assert "*st, *in and *out must not overlap" in header and "non-trapping IEEE 754" in header
