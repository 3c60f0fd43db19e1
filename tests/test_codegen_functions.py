"""CasADi Functions: the law, the sampled step, the closed-loop RHS and RK4, against hand-built forms."""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from codegen.functions import closed_loop_rhs, controller_law, controller_step, rk4_step
from derivation import symbols as S
from derivation.control_law import control_law
from derivation.scenario import phi_value, scenario_values

rng = np.random.default_rng(7)


def _point():
    x = rng.uniform(-2, 2, 5)
    p, g = rng.uniform(-1, 1, 3), rng.uniform(0, 1, 4)
    gains = rng.uniform(0.5, 5, 7)
    return x, p, g, gains


@pytest.mark.parametrize("regressor", ["paper", "reference"])
def test_law_matches_sympy(regressor):
    f = controller_law(regressor)
    law = control_law(regressor)
    syms = [S.x1, S.x2, S.x1d, S.x2d, S.x2d_dot, *S.p_hat, *S.g_hat, S.lambda_s, S.gamma0, S.gamma1,
            S.gamma2, S.h1, S.h2, S.eps_v]
    ref = sp.lambdify(syms, [law.v, law.s, *law.p_hat_dot, *law.g_hat_dot], "math")
    for _ in range(200):
        x, p, g, gains = _point()
        got = np.concatenate([np.ravel(np.array(o, dtype=float)) for o in f.call([*x, p, g, *gains])])
        assert np.allclose(got, ref(*x, *p, *g, *gains), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("discretization", ["euler", "exact"])
def test_step_advances_estimates(discretization):
    """Euler: x + ts*x_dot. Exact: x + (1 - e^{-a ts})/a * x_dot with a = h*gamma (leakage solved exactly)."""
    law, step = controller_law("paper"), controller_step("paper", discretization)
    for _ in range(200):
        x, p, g, gains = _point()
        ts = 10 ** rng.uniform(-4, -1)
        v, s, p_dot, g_dot = (np.ravel(np.array(o, dtype=float)) for o in law.call([*x, p, g, *gains]))
        v2, s2, p_next, g_next = (np.ravel(np.array(o, dtype=float)) for o in step.call([*x, p, g, *gains, ts]))
        assert v2 == pytest.approx(v[0], rel=1e-14) and s2 == pytest.approx(s[0], rel=1e-14)
        h1, h2, g1, g2 = gains[4], gains[5], gains[2], gains[3]
        if discretization == "euler":
            fp, fg = ts, ts
        else:
            fp, fg = -math.expm1(-h1 * g1 * ts) / (h1 * g1), -math.expm1(-h2 * g2 * ts) / (h2 * g2)
        assert np.allclose(p_next, p + fp * p_dot, rtol=1e-12, atol=1e-15)
        assert np.allclose(g_next, g + fg * g_dot, rtol=1e-12, atol=1e-15)


def _plant_terms(params, t, X):
    """v, u and the linear x2_dot of Section 5 at (t, X), written out by hand."""
    val = scenario_values(params)
    ref, f, dist = params.reference, params.fault, params.disturbance
    w = ref.omega
    yd, yd_dot, yd_ddot = ref.amplitude * math.cos(w * t), -ref.amplitude * w * math.sin(w * t), \
        -ref.amplitude * w * w * math.cos(w * t)
    g = params.gains
    law = controller_law(params.controller.regressor)
    v = float(law.call([X[0], X[1], yd, yd_dot, yd_ddot, X[2:5], X[5:9], g.lambda_s, g.gamma0, g.gamma1,
                        g.gamma2, g.h1, g.h2, g.eps_v])[0])
    rho = f.rho_inf + f.rho_amp * math.exp(-f.rho_rate * t)
    phi = phi_value(params)
    d_s = dist.a_sin * math.sin(X[0]) * X[1] + dist.a_sgn * np.sign(X[0] * X[1])
    return v, rho * v + phi, val.omega1 * X[0] + rho * val.omega2 * v + phi * val.omega2 + d_s


def test_closed_loop_rhs_linear_and_nonlinear(paper_params):
    """With valves that never limit (the paper's model), (7) and (1)-(4) differ by exactly (5)'s remainder;
    the limited valves are tested in test_plant_chain.py."""
    import dataclasses
    paper_params = dataclasses.replace(paper_params, actuator=dataclasses.replace(
        paper_params.actuator, u_l_min=-1e12, u_l_max=1e12))
    lin, non = closed_loop_rhs(paper_params, "linear"), closed_loop_rhs(paper_params, "nonlinear")
    ph = paper_params.physical
    for _ in range(100):
        t, X = rng.uniform(0, 20), np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 7)])
        v, u, x2_dot = _plant_terms(paper_params, t, X)
        got = np.ravel(np.array(lin(t, X), dtype=float))
        assert got[0] == X[1] and got[1] == pytest.approx(x2_dot, rel=1e-12, abs=1e-12)
        extra = 2 * ph.c0 * ph.c_u * ph.c1 * ph.r**3 * X[0] ** 2 * u / (ph.J * ph.l0**2)   # remainder of (5)
        got_n = np.ravel(np.array(non(t, X), dtype=float))
        assert got_n[1] == pytest.approx(x2_dot + extra, rel=1e-11, abs=1e-11)
        assert np.array_equal(got[2:], got_n[2:])


def test_rk4_step(paper_params):
    rhs = closed_loop_rhs(paper_params, "linear")
    h = 1e-3
    step = rk4_step(rhs, h)
    f = lambda t, X: np.ravel(np.array(rhs(t, X), dtype=float))
    t, X = 0.3, np.array([3.0, 0, 0.1, -0.2, 0.3, 0.1, 0.2, 0.3, 0.4])
    k1 = f(t, X)
    k2 = f(t + h / 2, X + h / 2 * k1)
    k3 = f(t + h / 2, X + h / 2 * k2)
    k4 = f(t + h, X + h * k3)
    expected = X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.allclose(np.ravel(np.array(step(t, X), dtype=float)), expected, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("robust,saturate", [("sampled", False), ("paper", True), ("sampled", True)])
@pytest.mark.parametrize("discretization", ["euler", "exact"])
def test_step_variants_match_sympy(robust, saturate, discretization):
    """The step variants: the CasADi step (from the program) against derivation's flat controller_step,
    lambdified; b, eps_w, u_max as the step's further inputs. (lambdify rebuilds Abs(v) <= u_max and
    Min/Max of v slowly, so the switch sigma enters as a symbol evaluated from law.v, and the limit of
    v = min(max(law.v, -u_max), u_max) is applied to the lambdified law.v.)"""
    from derivation.control_law import TS, adaptation_on, controller_step as sym_step, saturation
    from codegen.layout import step_constants
    flat = sym_step("paper", discretization, robust, saturate)
    consts = {"input_gain_max": S.input_gain_max, "eps_w": S.eps_w, "u_max": S.u_max}
    extra = [consts[m.name] for m in step_constants(robust, saturate)]
    sig = sp.Symbol("sig")
    syms = [S.x1, S.x2, S.x1d, S.x2d, S.x2d_dot, *S.p_hat, *S.g_hat, S.lambda_s, S.gamma0, S.gamma1,
            S.gamma2, S.h1, S.h2, S.eps_v, TS, *extra, sig]
    estimates = [*flat.p_hat_next, *flat.g_hat_next]
    if saturate:
        assert flat.v == saturation(flat.law.v)
        estimates = [e.xreplace({adaptation_on(flat.law.v): sig}) for e in estimates]
        assert all(e.has(sig) and not e.has(sp.Piecewise) for e in estimates)
    ref = sp.lambdify(syms, [flat.law.v, flat.law.s, *estimates], "math")
    step = controller_step("paper", discretization, robust, saturate)
    values = {S.input_gain_max: 3.1248, S.eps_w: 50.0, S.u_max: 0.5}
    limited = free = 0
    for _ in range(200):
        x, p, g, gains = _point()
        scale = rng.choice([0.02, 1.0])
        x, p, g = x * scale, p * scale, g * scale
        ts = 10 ** rng.uniform(-4, -1)
        c = [values[s] for s in extra]
        got = np.concatenate([np.ravel(np.array(o, dtype=float)) for o in step.call([*x, p, g, *gains, ts, *c])])
        v_law = ref(*x, *p, *g, *gains, ts, *c, 1.0)[0]
        want = np.array(ref(*x, *p, *g, *gains, ts, *c, float(abs(v_law) <= 0.5) if saturate else 1.0), dtype=float)
        if saturate:
            want[0] = min(max(v_law, -0.5), 0.5)
        assert np.allclose(got, want, rtol=1e-12, atol=1e-14)
        if saturate:
            assert abs(got[0]) <= 0.5
            limited += abs(got[0]) == 0.5
            free += abs(got[0]) < 0.5
    assert not saturate or (limited > 20 and free > 20)
