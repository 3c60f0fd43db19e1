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
from codegen.layout import GAINS, STEP_INPUTS, STEP_OUTPUTS, step_constants
from derivation.control_law import adaptation_on, controller_step as sym_step, controller_step_program, saturation

VARIANTS = [(r, d) for r in ("paper", "reference") for d in ("euler", "exact")]
# the step variants: robust 'paper' | 'sampled' x saturate, on every regressor and discretization
VARIANTS11 = [(r, d, rob, sat) for r, d in VARIANTS for rob in ("paper", "sampled") for sat in (False, True)
              if (rob, sat) != ("paper", False)]
N_IN = sum(m.size for m in STEP_INPUTS)
GAIN_COLS = [sum(m.size for m in STEP_INPUTS[:i]) for i, m in enumerate(STEP_INPUTS) if m in GAINS]
CONSTANTS = {"input_gain_max": 3.1248, "eps_w": 50.0, "u_max": 0.5}    # the paper file's b, eps_w, u_max


def _constants(robust: str = "paper", saturate: bool = False) -> list[float]:
    return [CONSTANTS[m.name] for m in step_constants(robust, saturate)]


@pytest.mark.parametrize("regressor,discretization,robust,saturate",
                         [(r, d, "paper", False) for r, d in VARIANTS] + VARIANTS11)
def test_program_inlines_to_the_flat_step(regressor, discretization, robust, saturate):
    prog = controller_step_program(regressor, discretization, robust, saturate)
    flat = sym_step(regressor, discretization, robust, saturate)
    v, s, p_next, g_next = prog.inline()
    if saturate:   # v = min(max(v_raw, -u_max), u_max) on both sides; compare what is limited
        assert prog.v == saturation(prog.v_raw) and flat.v == saturation(flat.law.v)
        v, want_v = prog.expand_names(prog.v_raw), flat.law.v
    else:
        want_v = flat.v
        assert flat.v == flat.law.v
    pairs = [(v, want_v), (s, flat.law.s), *zip(p_next, flat.p_hat_next), *zip(g_next, flat.g_hat_next)]
    for got, want in pairs:
        assert sp.simplify(sp.expand(got - want)) == 0
    if saturate:   # the forcing terms, and only they, carry the anti-windup switch
        sigma = adaptation_on(flat.law.v)
        assert all(e.has(sigma) for e in [*flat.p_hat_next, *flat.g_hat_next])
        assert not flat.v.has(sp.Piecewise)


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


def _at(f: ca.Function) -> dict[str, int]:
    """Flat position of each output of f."""
    flat = np.cumsum([0] + [f.numel_out(i) for i in range(f.n_out())])
    return {name: int(flat[i]) for i, name in enumerate(f.name_out())}


def _split_eval(split: ca.Function, x: np.ndarray, saturate: bool) -> np.ndarray:
    """The split step fed tanh(tanh_arg) and, with saturation, sigma = sigma_arg (as the C step does)."""
    at = _at(split)
    held = [0.0, 1.0] if saturate else [0.0]
    t = float(ca.tanh(ca.DM(_eval(split, np.append(x, held))[at["tanh_arg"]])))   # tanh_arg depends on no held value
    if saturate:
        sigma = _eval(split, np.append(x, [t, 1.0]))[at["sigma_arg"]]
        assert sigma in (0.0, 1.0)
        return _eval(split, np.append(x, [t, sigma]))
    return _eval(split, np.append(x, t))


@pytest.mark.parametrize("regressor,discretization,robust,saturate",
                         [(r, d, "paper", False) for r, d in VARIANTS] + VARIANTS11)
def test_split_step_is_bitwise_the_step(regressor, discretization, robust, saturate):
    f = controller_step(regressor, discretization, robust, saturate)
    split = controller_step_split(regressor, discretization, robust, saturate)
    rng = np.random.default_rng(11)
    n_res = sum(m.size for m in STEP_OUTPUTS)
    c = _constants(robust, saturate)
    sigmas = set()
    for k in range(300):
        x = np.append(_random_valid(rng), c)
        if k % 2:                                                  # small errors: |v| often within u_max
            x[:12] *= 0.02
        got = _split_eval(split, x, saturate)
        assert np.array_equal(got[:n_res], _eval(f, x)), (x, got)
        if saturate:
            sigmas.add(got[_at(split)["sigma_arg"]])
    assert not saturate or sigmas == {0.0, 1.0}


EXPECTED_EXPLICIT = {
    ("paper", "euler"): ["yd_ddot", "eps_v"],
    ("reference", "euler"): ["eps_v"],
    ("paper", "exact"): ["yd_ddot", "gamma1", "gamma2", "h1", "h2", "eps_v", "ts"],
    ("reference", "exact"): ["gamma1", "gamma2", "h1", "h2", "eps_v", "ts"],
}


@pytest.mark.parametrize("regressor,discretization,robust,saturate",
                         [(r, d, "paper", False) for r, d in VARIANTS] + VARIANTS11)
def test_certificate_leaves_exactly_the_unreaching_inputs(regressor, discretization, robust, saturate):
    """yd_ddot is unused by the paper regressor; eps_v reaches only a denominator and tanh; with
    exact leakage, gamma_i, h_i and ts reach the results only through expm1 and a denominator.
    The sampled width (ts and g_w under min) and the limit (min, max, |.|, <=) change none of it:
    the compile-time constants b, eps_w, u_max are no run-time inputs."""
    cert = step_certificate(regressor, discretization, robust, saturate)
    names = describe(cert)
    assert names["explicit"] == EXPECTED_EXPLICIT[(regressor, discretization)]
    assert len(names["explicit"]) + len(names["covered"]) == N_IN
    assert cert.post and all(k not in cert.pre for k in cert.post)
    f = cert.function
    assert [f.name_in(i) for i in cert.constants] == [m.name for m in step_constants(robust, saturate)]
    if saturate:   # the estimates follow sigma, v and v_raw follow tanh, sigma's own computation is cut out
        assert {f.name_out(o) for o in cert.outputs_of(cert.post_sigma)} == {"p_hat_next", "g_hat_next"}
        assert {f.name_out(o) for o in cert.outputs_of(cert.post)} == {"v", "v_raw"}
        assert [f.name_out(o) for o in cert.outputs_of(cert.post, tested=True)] == ["v_raw"]   # v is clamped
        assert cert.selector and cert.selector <= set(cert.post)
    else:
        assert not cert.post_sigma and not cert.selector and cert.tested == cert.checked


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


def _checked_positions(split: ca.Function, cert) -> list[int]:
    """Flat positions of the results the contract requires finite (v_raw too, with saturation)."""
    at = _at(split)
    return [at[split.name_out(o)] + i for o in cert.checked for i in range(split.numel_out(o))]


def _fast_accepts(split: ca.Function, cert, x: np.ndarray) -> bool:
    """The generated fast test, evaluated on the split step: min(gains) > 0 and a finite sum of the
    results that follow no held value, of v (and v_raw) at tanh = +-1, of the estimates at sigma = 1
    and 0, and of the explicit inputs."""
    f, at = split, _at(split)
    saturate = cert.sigma_input is not None
    # (t, sigma) = (1, 1), (-1, 1), (1, 0): v follows t only, the estimates sigma only
    corners = [(1.0, 1.0), (-1.0, 1.0), (1.0, 0.0)] if saturate else [(1.0,), (-1.0,)]
    evals = [_eval(split, np.append(x, c)) for c in corners]
    terms = []
    for o in cert.tested:
        part = slice(at[f.name_out(o)], at[f.name_out(o)] + f.numel_out(o))
        if o in cert.outputs_of(cert.post):            # at t = +-1 (v_raw; the limited v is never tested)
            terms += [evals[0][part], evals[1][part]]
        elif o in cert.outputs_of(cert.post_sigma):    # at sigma = 1 and 0
            terms += [evals[0][part], evals[2][part]]
        else:
            terms.append(evals[0][part])
    cols = np.cumsum([0] + [m.size for m in STEP_INPUTS])
    explicit = [x[cols[i] + nz] for i, nz in cert.explicit]
    with np.errstate(all="ignore"):
        total = float(np.sum(np.concatenate(terms + [explicit])))
    gains = x[GAIN_COLS]
    return bool(np.all(gains > 0) and np.isfinite(total))


@pytest.mark.parametrize("regressor,discretization,robust,saturate",
                         [(r, d, "paper", False) for r, d in VARIANTS] + [v for v in VARIANTS11 if v[1] == "euler"]
                         + [("reference", "exact", "sampled", True)])
def test_fast_test_implies_every_contract_check(regressor, discretization, robust, saturate):
    """Brute force over special values: the fast test never accepts what the ordered checks reject
    (with saturation, the ordered checks include v before the limit: a NaN there is not clipped)."""
    split = controller_step_split(regressor, discretization, robust, saturate)
    cert = step_certificate(regressor, discretization, robust, saturate)
    step = controller_step(regressor, discretization, robust, saturate)
    rng = np.random.default_rng(2026)
    specials = np.array([np.inf, -np.inf, np.nan, 0.0, -0.0, -1.0, 1e308, -1e308, 1e-320, 1e200])
    c = _constants(robust, saturate)
    accepted = rejected_valid = 0
    for k in range(4000):
        x = _random_valid(rng)
        if k % 2:
            x[:12] *= 0.02
        for j in rng.choice(N_IN, size=rng.integers(0, 4), replace=False):
            x[j] = rng.choice(specials)
        x = np.append(x, c)
        gains = x[GAIN_COLS]
        inputs_ok = bool(np.all(np.isfinite(x)) and np.all(gains > 0))
        results = _split_eval(split, x, saturate) if inputs_ok else None
        results_ok = inputs_ok and bool(np.all(np.isfinite(results[_checked_positions(split, cert)])))
        if results_ok:
            assert np.array_equal(results[:sum(m.size for m in STEP_OUTPUTS)], _eval(step, x))
        if _fast_accepts(split, cert, x):
            accepted += 1
            assert results_ok, f"fast path accepted an invalid sample: {x.tolist()}"
        elif results_ok:
            rejected_valid += 1      # allowed: only overflow of the sum itself, decided by the slow path
    assert accepted > 1000           # the test is not vacuous
    assert rejected_valid < accepted // 10


def _split_like_sat(v_raw_of, est_of=None, sigma_of=None, v_of=None) -> ca.Function:
    """A saturated split step: inputs layout + u_max + (t, sigma); outputs v, s, estimates, v_raw,
    tanh_arg, sigma_arg. Defaults: the shape of the generated step."""
    sx, mapping, names = _step_inputs()
    u, t, sigma = ca.SX.sym("u_max"), ca.SX.sym("tanh_value"), ca.SX.sym("sigma_value")
    x = ca.vertcat(*[ca.vec(a) for a in sx])
    v_raw = v_raw_of(x, t)
    v = ca.fmin(ca.fmax(v_raw, -u), u) if v_of is None else v_of(v_raw, u)
    est = (x[5:12] * x[14] + sigma * x[15] * x[0]) if est_of is None else est_of(x, t, sigma)
    sig = (ca.fabs(v_raw) <= u) if sigma_of is None else sigma_of(v_raw, u)
    outs = [v, x[1] * x[0], est[:3], est[3:], v_raw, x[0] * x[1] / x[18], sig]
    return ca.Function("pam_ftc_step_split", sx + [u, t, sigma], outs, names + ["u_max", "tanh_value", "sigma_value"],
                       [m.name for m in STEP_OUTPUTS] + ["v_raw", "tanh_arg", "sigma_arg"], {"live_variables": False})


def test_certify_accepts_the_saturated_shape():
    cert = certify(_split_like_sat(lambda x, t: -(x[0] + x[1] * t)))
    f = cert.function
    assert cert.selector and cert.post_sigma and f.name_in(cert.constants[0]) == "u_max"
    assert {f.name_out(o) for o in cert.outputs_of(cert.post_sigma)} == {"p_hat_next", "g_hat_next"}
    assert (0, 0) in cert.covered and (cert.constants[0], 0) not in cert.covered + cert.explicit
    assert [f.name_out(o) for o in cert.tested] == ["s", "p_hat_next", "g_hat_next", "v_raw"]
    # clamped on one side only, v may still be +inf: then it is tested like any result
    one_sided = certify(_split_like_sat(lambda x, t: -(x[0] + x[1] * t), v_of=lambda v, u: ca.fmax(v, -u)))
    assert 0 in one_sided.tested


def test_certify_refuses_broken_saturated_steps():
    v_raw = lambda x, t: -(x[0] + x[1] * t)  # noqa: E731
    with pytest.raises(CertificationError, match="only v may"):          # an estimate follows tanh itself
        certify(_split_like_sat(v_raw, est_of=lambda x, t, s: x[5:12] + t * x[2]))
    with pytest.raises(CertificationError, match="both tanh and sigma"):
        certify(_split_like_sat(v_raw, est_of=lambda x, t, s: x[5:12] + (t * s) * x[2]))
    with pytest.raises(CertificationError, match="0/1"):                 # sigma must be exactly 0 or 1
        certify(_split_like_sat(v_raw, sigma_of=lambda v, u: ca.fabs(v) / u))
    with pytest.raises(CertificationError, match="monotone"):            # |v| on the way to the output
        certify(_split_like_sat(v_raw, v_of=lambda v, u: ca.fmin(ca.fabs(v), u)))


def test_certify_needs_the_cap_of_the_sampled_width():
    """tanh's argument s g/(eps_v + min(2 ts b g^2, eps_w)) is never NaN; without min it may be (inf/inf)."""
    sx, mapping, names = _step_inputs()
    b, eps_w = ca.SX.sym("input_gain_max"), ca.SX.sym("eps_w")

    def split(capped: bool) -> ca.Function:
        t = ca.SX.sym("tanh_value")
        x = ca.vertcat(*[ca.vec(a) for a in sx])
        g = x[8] + x[9] * x[0]
        widen = (2 * x[19] * b) * (g * g)
        eps_s = x[18] + (ca.fmin(widen, eps_w) if capped else widen)
        outs = [x[2] - g * t, x[1] * x[0], ca.SX.zeros(3, 1) + x[5:8], ca.SX.zeros(4, 1) + x[8:12], x[0] * g / eps_s]
        return ca.Function("pam_ftc_step_split", sx + [b, eps_w, t], outs,
                           names + ["input_gain_max", "eps_w", "tanh_value"],
                           [m.name for m in STEP_OUTPUTS] + ["tanh_arg"], {"live_variables": False})
    assert certify(split(True)).constants
    with pytest.raises(CertificationError, match="NaN"):
        certify(split(False))
