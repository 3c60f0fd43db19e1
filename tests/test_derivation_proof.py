"""Eqs (13)-(31), Lemma 1, Theorem 1: derived results and the verdict on each printed claim."""
from __future__ import annotations

import math

import mpmath
import numpy as np
import sympy as sp

from derivation import symbols as S
from derivation.lyapunov import (eq13_p, eq27_V2_dot_bound, lemma1_argmax, lemma1_kappa, p_dot_vec,
                                 p_vec, theorem1_comparison)
from derivation.scenario import scenario_values
from test_derivation_model import by_claim, own  # noqa: F401  (own is a fixture)


def test_kappa_closed_form():
    """Lemma 1: kappa = W(1/e), checked against mpmath at 40 digits and by brute-force maximization."""
    mpmath.mp.dps = 40
    kappa = sp.N(lemma1_kappa(), 40)
    assert abs(kappa - sp.Float(mpmath.lambertw(mpmath.e**-1).real, 40)) < 1e-38
    x = mpmath.findroot(lambda y: 1 - mpmath.tanh(y) - y / mpmath.cosh(y) ** 2, 0.6)
    assert abs(x * (1 - mpmath.tanh(x)) - kappa) < 1e-35
    assert abs(sp.N(lemma1_argmax(), 40) - x) < 1e-35
    grid = np.linspace(0, 20, 2_000_001)
    assert abs(np.max(grid * (1 - np.tanh(grid))) - float(kappa)) < 1e-11
    assert 0.2785 > float(kappa) > 0.2784


def test_p_derived():
    p, residual = eq13_p("paper")
    assert residual == 0
    assert sp.simplify(p - sp.Matrix([S.lambda_s / S.eta, S.omega1 / S.eta, -S.x2d_dot / S.eta])) == sp.zeros(3, 1)
    p_ref, residual_ref = eq13_p("reference")
    assert residual_ref == 0 and sp.simplify(p_ref - sp.Matrix([S.lambda_s, S.omega1, -1]) / S.eta) == sp.zeros(3, 1)


def test_eq27_time_varying_p_adds_term():
    extra = sp.simplify(eq27_V2_dot_bound(True) - eq27_V2_dot_bound(False))
    expected = sum((p_vec[i] - S.p_hat[i]) * p_dot_vec[i] for i in range(3)) / S.gamma1
    assert sp.simplify(extra - expected) == 0


def test_eq27_constant_p_bound():
    pt, Gt = p_vec - S.p_hat, sp.Matrix(sp.symbols(r"\mathcal{G}_1:5", real=True)) - S.g_hat
    kappa = sp.Symbol("kappa", positive=True)
    expected = (-S.gamma0 * S.s**2 + kappa * S.eps_v + S.h1 * (pt.T * S.p_hat)[0]
                + S.h2 * (Gt.T * S.g_hat)[0])
    assert sp.simplify(eq27_V2_dot_bound(False) - expected) == 0


def test_comparison_solution():
    sol = theorem1_comparison()
    assert sp.simplify(sol.V - sol.printed) == 0
    mu1, mu2 = sp.symbols("mu_1 mu_2", positive=True)
    assert sp.simplify(sol.s_limit - sp.sqrt(2 * S.eta * mu2 / mu1)) == 0


def test_theorem1_numbers(paper_params):
    """mu1, mu2 and the bound (23) recomputed here from the Section 5 numbers."""
    v = scenario_values(paper_params)
    eta, g = v.eta, paper_params.gains
    kappa = float(lemma1_kappa())
    lam0 = 0.5 / 0.6 + 0.1 / eta
    lam1 = 0.5 / eta
    p = np.array([g.lambda_s, v.omega1, -1.0]) / eta
    G = np.array([lam0, lam1, 0.0, 2 / 3])
    mu1 = min(2 * eta * g.gamma0, g.h1 * g.gamma1, g.h2 * g.gamma2)
    mu2 = kappa * g.eps_v + g.h1 / 2 * p @ p + g.h2 / 2 * G @ G
    b = v.bounds["reference"]
    assert math.isclose(b.mu1, mu1) and math.isclose(b.mu2, mu2, rel_tol=1e-12)
    assert math.isclose(b.s_bound, math.sqrt(2 * eta * mu2 / mu1), rel_tol=1e-12)
    assert b.mu2_printed > b.mu2          # the printed h2|G|^2 is looser
    w = 0.4 * math.pi
    bp = v.bounds["paper"]
    assert math.isclose(bp.G[0], lam0 + w**2 / eta, rel_tol=1e-12) and bp.p[2] == 0.0


def test_proof_check_statuses(own):
    _, checks = own
    expect = {
        ("13", "V1' = s p^T phi"): "verified",
        ("13", "p = [lambda_s/eta, -omega1/eta"): "erratum",
        ("14", "lambda0 + lambda1"): "verified",
        ("16", "(rho/rho_min) s (v_a + v_r)"): "verified",
        ("16", "beta |s| |v_a|"): "verified",
        ("17", "G^T w(x, v_a) ="): "verified",
        ("20", "tan(s G_hat"): "erratum",
        ("24", "substituting v"): "verified",
        ("24", "three right-hand sides"): "verified",
        ("Lemma 1", "0.2785 eps"): "looser",
        ("25", "|s| G_hat^T w"): "looser",
        ("27", "h1 gamma1 p_hat) +"): "erratum",
        ("27", "p~^T h1 (p - p~)"): "looser",
        ("27", "whose p must be constant"): "erratum",
        ("28", "three lines of (28)"): "verified",
        ("29", "three lines of (29)"): "verified",
        ("30", "+ h2 |G|^2"): "looser",
        ("30", "-min("): "verified",
        ("31", "mu2 ="): "looser",
        ("Theorem 1", "V2(t) <="): "verified",
        ("23", "lim_{t->oo}"): "erratum",
        ("22", "G_hat' ="): "verified",
    }
    for (eq, fragment), status in expect.items():
        assert by_claim(checks, eq, fragment).status == status, (eq, fragment)
    for c in checks:
        if c.equation == "18-22":
            assert c.status == "verified", c.detail


def test_section5_check_statuses(own):
    _, checks = own
    s5 = [c for c in checks if c.equation == "Section 5"]
    x0 = by_claim(s5, "Section 5", "at x1(0)")
    assert x0.status == "erratum" and "every eps0 in [0, 1)" in x0.holds_for      # 3 rad >= l0/(2r) = 2.5 rad
    assert r"|\theta| < l_0/(2r) = 2.5" in x0.corrected and "<= l0/(2r)" not in x0.detail   # the condition is strict
    along = by_claim(s5, "Section 5", "along the reference")
    assert along.status == "verified" and along.holds_for.startswith("eps0 in [0.2, 0.8)")   # eps0 = 0.2: [0, 0.4]
    valves = by_claim(s5, "Section 5", "valves can follow")
    # the verdict at eps0 = 0.2 (0.6053 V > 0.5 V) flips at eps0 = 0.6623 inside [0.2, 0.8): the math cannot decide
    assert valves.status == "assumption" and not valves.corrected
    assert "eps0 = 0.2 (not printed)" in valves.assumption
    assert "[0.6623, 0.8)" in valves.holds_for and "[0.2, 0.6623)" in valves.holds_for
    assert "[0.4936, 0.8)" in valves.holds_for and "[0.7495, 0.8)" in valves.holds_for
    t0 = by_claim(s5, "Section 5", "at t = 0")
    assert t0.status == "erratum" and "v(0) = -40" in t0.detail            # s(0) = 4, -gamma0 s(0) = -40
    assert "every phi in [-0.5, 0.5]" in t0.holds_for and "outside" in t0.holds_for
    assert by_claim(s5, "Section 5", "rho >= rho_min").status == "verified"
    assert sum(c.status == "assumption" for c in s5) == 8
    horizon = by_claim(s5, "Section 5", "horizon")
    assert horizon.claim == "horizon (not in the supplied text)" and "supplied text" in horizon.detail


def test_looser_checks_hold_as_printed(own):
    """Each looser check: printed - derived is >= 0 (recomputed here), and the tight form is in `derived`."""
    from derivation.lyapunov import KAPPA_PRINTED, eq30_bound, kappa
    _, checks = own
    looser = [c for c in checks if c.status == "looser"]
    assert {c.equation for c in looser} == {"Lemma 1", "25", "27", "30", "31"}
    assert all(c.derived and not c.corrected for c in looser)
    assert float(KAPPA_PRINTED - lemma1_kappa()) > 0                      # 0.2785 >= W(1/e)
    gap = sp.expand(eq30_bound(True).subs(kappa, KAPPA_PRINTED) - eq30_bound(False).subs(kappa, lemma1_kappa()))
    G = sp.Matrix(sp.symbols(r"\mathcal{G}_1:5", real=True))
    expected = (KAPPA_PRINTED - lemma1_kappa()) * S.eps_v + S.h2 / 2 * (G.T * G)[0]
    assert sp.simplify(gap - expected) == 0                               # both parts >= 0


def test_theorem1_units_readings(own, paper_params):
    """(23) and (31) give their numbers under the cm and the SI reading; SI: omega1 = 13.68, omega2 = 312.48."""
    from derivation.sensitivity import theorem1_numbers
    _, checks = own
    si = theorem1_numbers(paper_params, paper_params.physical.eps0, "SI")
    assert math.isclose(si.omega1, 13.68, rel_tol=1e-12) and math.isclose(si.omega2, 312.48, rel_tol=1e-12)
    cm = theorem1_numbers(paper_params, paper_params.physical.eps0, "cm")
    v = scenario_values(paper_params).bounds[paper_params.controller.regressor]
    assert math.isclose(cm.s_bound, v.s_bound, rel_tol=1e-12) and math.isclose(cm.mu2_printed, v.mu2_printed, rel_tol=1e-12)
    for eq, fragment in (("23", "lim_{t->oo}"), ("31", "mu2 =")):
        c = by_claim(checks, eq, fragment)
        assert "units reading" in c.assumption and "SI:" in c.holds_for and "cm:" in c.holds_for
    assert f"{si.s_bound:.6g}" in by_claim(checks, "23", "lim_{t->oo}").holds_for
