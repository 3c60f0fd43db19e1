"""The step program and the certified fast path (codegen/certify.py).

- derivation's StepProgram inlines to exactly controller_step's expressions (every variant);
- the split step (tanh cut out) gives the same bits as controller_step when fed tanh(tanh_arg);
- the certificate names the inputs the analysis must leave uncovered, per variant;
- certify() refuses a tail after tanh that is not monotone, an output other than v that depends
  on tanh, and a tanh argument that may be NaN;
- soundness, by brute force on special values: whenever the fast test accepts, every check of
  the contract passes (gains finite and > 0, inputs and estimates finite, all 9 results finite).
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from codegen.certify import CertificationError, certify, describe, step_certificate
from codegen.functions import _step_inputs, controller_step, controller_step_split
from codegen.layout import GAINS, STEP_INPUTS, STEP_OUTPUTS
from derivation.control_law import controller_step as sym_step, controller_step_program

VARIANTS = [(r, d) for r in ("paper", "reference") for d in ("euler", "exact")]
N_IN = sum(m.size for m in STEP_INPUTS)
GAIN_COLS = [sum(m.size for m in STEP_INPUTS[:i]) for i, m in enumerate(STEP_INPUTS) if m in GAINS]


@pytest.mark.parametrize("regressor,discretization", VARIANTS)
def test_program_inlines_to_the_flat_step(regressor, discretization):
    prog, flat = controller_step_program(regressor, discretization), sym_step(regressor, discretization)
    v, s, p_next, g_next = prog.inline()
    pairs = [(v, flat.law.v), (s, flat.law.s), *zip(p_next, flat.p_hat_next), *zip(g_next, flat.g_hat_next)]
    for got, want in pairs:
        assert sp.simplify(sp.expand(got - want)) == 0


def _columns(f: ca.Function, x: np.ndarray) -> list:
    """Split a flat input row into f's (scalar or vector) arguments."""
    out, k = [], 0
    for i in range(f.n_in()):
        n = f.numel_in(i)
        out.append(x[k:k + n] if n > 1 else x[k])
        k += n
    return out


def _eval(f: ca.Function, x: np.ndarray) -> np.ndarray:
    with np.errstate(all="ignore"):
        return np.concatenate([np.ravel(np.array(o, dtype=float)) for o in f.call(_columns(f, x))])


def _random_valid(rng) -> np.ndarray:
    x = np.concatenate([rng.uniform(-3, 3, 5), rng.uniform(-2, 2, 3), rng.uniform(0, 3, 4),
                        10 ** rng.uniform(-2, 1.5, 7), [10 ** rng.uniform(-4, -1)]])
    assert x.size == N_IN
    return x


@pytest.mark.parametrize("regressor,discretization", VARIANTS)
def test_split_step_is_bitwise_the_step(regressor, discretization):
    f, split = controller_step(regressor, discretization), controller_step_split(regressor, discretization)
    rng = np.random.default_rng(11)
    n_res = sum(m.size for m in STEP_OUTPUTS)
    for _ in range(300):
        x = _random_valid(rng)
        z = _eval(split, np.append(x, 0.0))[n_res]                 # tanh_arg does not depend on t
        t = float(ca.tanh(ca.DM(z)))                               # the tanh controller_step calls
        got = _eval(split, np.append(x, t))[:n_res]
        assert np.array_equal(got, _eval(f, x)), (x, got)


EXPECTED_EXPLICIT = {
    ("paper", "euler"): ["yd_ddot", "eps_v"],
    ("reference", "euler"): ["eps_v"],
    ("paper", "exact"): ["yd_ddot", "gamma1", "gamma2", "h1", "h2", "eps_v", "ts"],
    ("reference", "exact"): ["gamma1", "gamma2", "h1", "h2", "eps_v", "ts"],
}


@pytest.mark.parametrize("regressor,discretization", VARIANTS)
def test_certificate_leaves_exactly_the_unreaching_inputs(regressor, discretization):
    """yd_ddot is unused by the paper regressor; eps_v reaches only a denominator and tanh; with
    exact leakage, gamma_i, h_i and ts reach the results only through expm1 and a denominator."""
    cert = step_certificate(regressor, discretization)
    names = describe(cert)
    assert names["explicit"] == EXPECTED_EXPLICIT[(regressor, discretization)]
    assert len(names["explicit"]) + len(names["covered"]) == N_IN
    assert cert.post and all(k not in cert.pre for k in cert.post)


def _split_like(v_of, others=None, tanh_arg=None) -> ca.Function:
    """A function with the split step's signature: v = v_of(inputs, t), tanh's argument tanh_arg(inputs)."""
    sx, mapping, names = _step_inputs()
    t = ca.SX.sym("tanh_value")
    flat = ca.vertcat(*[ca.vec(a) for a in sx])
    outs = [v_of(flat, t)] + [flat[1] * flat[0] if others is None else others(flat, t)]
    outs += [ca.SX.zeros(3, 1) + flat[5:8], ca.SX.zeros(4, 1) + flat[8:12]]
    arg = flat[0] * flat[1] / flat[18] if tanh_arg is None else tanh_arg(flat)
    return ca.Function("pam_ftc_step_split", sx + [t], outs + [arg], names + ["tanh_value"],
                       [m.name for m in STEP_OUTPUTS] + ["tanh_arg"], {"live_variables": False})


def test_certify_accepts_the_step_shape():
    cert = certify(_split_like(lambda x, t: -(x[0] + x[1] * t)))
    assert cert.post


def test_certify_refuses_a_tail_that_is_not_monotone():
    with pytest.raises(CertificationError, match="monotone"):
        certify(_split_like(lambda x, t: x[0] + t * t))
    with pytest.raises(CertificationError, match="monotone"):
        certify(_split_like(lambda x, t: x[0] / t))


def test_certify_refuses_another_output_depending_on_tanh():
    with pytest.raises(CertificationError, match="only v may"):
        certify(_split_like(lambda x, t: x[0] + t, others=lambda x, t: x[1] * t))


def test_certify_refuses_a_tanh_argument_that_may_be_nan():
    # x1/x2: x2 is an input, not a positive gain, so 0/0 is possible
    with pytest.raises(CertificationError, match="NaN"):
        certify(_split_like(lambda x, t: x[0] + x[1] * t, tanh_arg=lambda x: x[0] / x[1]))
    # inf - inf: the sum of two products that may overflow
    with pytest.raises(CertificationError, match="NaN"):
        certify(_split_like(lambda x, t: x[0] + x[1] * t, tanh_arg=lambda x: x[0] * x[0] * x[0] - x[1] * x[1] * x[1]))


def _fast_accepts(split: ca.Function, cert, x: np.ndarray) -> bool:
    """The generated fast test, evaluated on the split step: min(gains) > 0 and a finite sum of the
    results but v, of v at tanh = +-1, and of the explicit inputs."""
    n_res = sum(m.size for m in STEP_OUTPUTS)
    hi = _eval(split, np.append(x, 1.0))
    lo = _eval(split, np.append(x, -1.0))
    cols = np.cumsum([0] + [m.size for m in STEP_INPUTS])
    explicit = [x[cols[i] + nz] for i, nz in cert.explicit]
    with np.errstate(all="ignore"):
        total = float(np.sum(np.concatenate([hi[1:n_res], [hi[0], lo[0]], explicit])))
    gains = x[GAIN_COLS]
    return bool(np.all(gains > 0) and np.isfinite(total))


@pytest.mark.parametrize("regressor,discretization", VARIANTS)
def test_fast_test_implies_every_contract_check(regressor, discretization):
    """Brute force over special values: the fast test never accepts what the ordered checks reject."""
    split, cert = controller_step_split(regressor, discretization), step_certificate(regressor, discretization)
    step = controller_step(regressor, discretization)
    rng = np.random.default_rng(2026)
    specials = np.array([np.inf, -np.inf, np.nan, 0.0, -0.0, -1.0, 1e308, -1e308, 1e-320, 1e200])
    accepted = rejected_valid = 0
    for _ in range(4000):
        x = _random_valid(rng)
        for j in rng.choice(N_IN, size=rng.integers(0, 4), replace=False):
            x[j] = rng.choice(specials)
        gains = x[GAIN_COLS]
        inputs_ok = bool(np.all(np.isfinite(x)) and np.all(gains > 0))
        results_ok = inputs_ok and bool(np.all(np.isfinite(_eval(step, x))))
        if _fast_accepts(split, cert, x):
            accepted += 1
            assert results_ok, f"fast path accepted an invalid sample: {x.tolist()}"
        elif results_ok:
            rejected_valid += 1      # allowed: only overflow of the sum itself, decided by the slow path
    assert accepted > 1000           # the test is not vacuous
    assert rejected_valid < accepted // 10
