"""Generated C against the CasADi step Function: double to 1e-14, single within the derived bound."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import ROOT
from codegen.error_bound import running_error_bound
from codegen.functions import controller_step
from codegen.loader import CController
from derivation.params import load_params

N = 10_000


def _args(z: np.ndarray) -> list:
    return [*z[:5].tolist(), z[5:8], z[8:12], *z[12:20].tolist()]


def random_inputs(n: int, seed: int) -> np.ndarray:
    """Step inputs in layout order with log-uniform magnitudes, random signs, exact zeros and s ~ 0."""
    rng = np.random.default_rng(seed)

    def signed(lo, hi, shape):
        return rng.choice([-1.0, 1.0], shape) * 10.0 ** rng.uniform(lo, hi, shape)

    z = np.empty((n, 20))
    z[:, 0:5] = signed(-8, 3, (n, 5))                  # x1, x2, yd, yd_dot, yd_ddot: |.| in [1e-8, 1e3]
    z[:, 5:12] = signed(-8, 2, (n, 7))                 # p_hat, g_hat
    z[:, 12:19] = 10.0 ** rng.uniform(-3, 2, (n, 7))   # gains > 0
    z[:, 19] = 10.0 ** rng.uniform(-5, -1, n)          # ts
    zero = rng.random((n, 7)) < 0.1                    # exact zero estimates
    z[:, 5:12][zero] = 0.0
    near = rng.random(n) < 0.2                         # s = lambda_s e1 + e2 near 0: tanh changes sign
    z[near, 3] = z[near, 1] + z[near, 12] * (z[near, 0] - z[near, 2]) + signed(-12, -6, near.sum())
    return z


@pytest.fixture(scope="module")
def step_fn():
    c = load_params().controller
    return controller_step(c.regressor, c.discretization)


def test_double_matches_casadi(step_fn):
    lib = CController(ROOT / "generated" / "c")
    worst = 0.0
    for z in random_inputs(N, 1):
        rc, y = lib.step_vector(z)
        assert rc == 0
        ref = np.concatenate([np.ravel(np.array(v, dtype=float)) for v in step_fn.call(_args(z))])
        err = np.abs(y - ref) / np.maximum(np.abs(ref), np.finfo(float).tiny)
        worst = max(worst, float(err.max()))
    assert worst <= 1e-14, worst   # elementwise relative error; in practice 0: the same operations


def test_single_within_derived_bound(step_fn):
    """|y_float - y_double| <= codegen.error_bound's running-error bound, on float-representable inputs."""
    single = CController(ROOT / "generated" / "c_f32")
    double = CController(ROOT / "generated" / "c")
    z_all = random_inputs(N, 2).astype(np.float32).astype(np.float64)   # the same inputs for both
    cols = [z_all[:, i:i + 1] for i in range(5)] + [z_all[:, 5:8], z_all[:, 8:12]] + \
           [z_all[:, i:i + 1] for i in range(12, 20)]
    values, bounds = running_error_bound(step_fn, cols)
    ratios = []
    for z, val, bound in zip(z_all, values, bounds):
        rc32, y32 = single.step_vector(z)
        rc64, y64 = double.step_vector(z)
        assert rc64 == 0
        assert np.allclose(val, y64, rtol=1e-13, atol=0)   # the NumPy walk reproduces the double C
        if rc32 != 0:                            # ERR_RANGE: the float result would overflow
            assert rc32 == 5
            continue
        assert np.all(np.abs(y32 - y64) <= bound), (z, y32, y64, bound)
        finite = np.isfinite(bound) & (bound > 0)
        ratios.append(float(np.max(np.abs(y32 - y64)[finite] / bound[finite], initial=0.0)))
    assert len(ratios) > 0.95 * N
    assert max(ratios) > 0.01    # the bound is not vacuous: errors reach a visible fraction of it
