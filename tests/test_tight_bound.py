"""Theorem 1's tightest bound: its value for paper.toml, below the paper's, and its
derivation checked against independent minimizations."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar

from conftest import PAPER
from derivation.checks import REGISTRY, Context
from derivation.params import load_params
from derivation.scenario import scenario_values
from derivation.tight_bound import (best_weights, bracket_excess, coverage_margin, envelope, envelope_identities,
                                    optimal_lambdas, tight_bound, weighted_reduces_to_derived, young_identity)
from test_derivation_model import by_claim

import derivation.checks_referee as referee  # noqa: F401  (registers the checks)

FESTO = PAPER.parent / "festo-dmsp20-elbow.toml"


@pytest.fixture(scope="module")
def paper():
    p = load_params(PAPER)
    return p, scenario_values(p)


def _independent_lambdas(C, k, a, n_max=60.0):
    """An independent least-norm lambda, by another route: for given (lambda1, lambda2) the smallest valid
    lambda0 is max(C, max_n E(n) - lambda1 n - lambda2 n^2) on a dense n grid, and the resulting |lambda|^2
    (convex: a max of affine maps, squared) is minimized by Nelder-Mead from the derived-bound choice."""
    n = np.concatenate([np.linspace(1e-7, 4, 8001), np.linspace(4, n_max, 4000)])
    E = envelope(n, C, k, a)

    def lam(x):
        l1, l2 = abs(x[0]), abs(x[1])
        return np.array([max(C, float(np.max(E - l1 * n - l2 * n * n))), l1, l2])
    res = minimize(lambda x: lam(x) @ lam(x), [k + a, 0.0], method="Nelder-Mead",
                   options={"xatol": 1e-11, "fatol": 1e-15, "maxiter": 20_000})
    return lam(res.x)


def test_each_step_is_an_identity():
    assert envelope_identities() == {"sin_le_x": True, "am_gm": True, "x2_le_n": True}
    assert young_identity() and weighted_reduces_to_derived()


def test_paper_value_and_chain(paper):
    p, v = paper
    t = tight_bound(p, v)
    b = v.bounds["paper"]
    assert t.linear == pytest.approx(b.s_bound, rel=1e-12)          # the toolkit's derived 1.32414
    assert round(t.quadratic, 4) == 1.3166                         # the quadratic bound of the sin term
    assert t.tight == pytest.approx(1.316049, abs=2e-6)
    assert t.floor <= t.tight <= t.best_lambda <= t.quadratic <= t.linear <= b.s_bound_printed
    assert t.tight < b.s_bound - 0.008                            # an improvement, not a rounding
    # with no b_v term the least-norm lambda has the closed form (C, a/5, 2a/5)
    assert t.lambdas.lam == pytest.approx((t.C, t.a / 5, 2 * t.a / 5), rel=1e-12)
    assert t.lambdas.optimal and t.lambdas.points == (0.0, 2.0)
    d = t.as_dict()
    assert d["s_bound_tight"] == t.tight and d["lambdas"] == list(t.lambdas.lam) and d["s_bound_floor"] < t.tight


def test_b_v_reading(paper):
    """d_s = -(b_v/J) x2 + d_v (the printed (5) with d_v as d): the issue's 1.3338, tightened."""
    p, v = paper
    k = (p.physical.b_v / p.physical.J) / v.eta
    t = tight_bound(p, v, k=k)
    assert round(t.linear, 4) == 1.3338
    assert t.tight == pytest.approx(1.318175, abs=2e-6) and t.tight < t.linear
    assert t.lambdas.lam[1] == pytest.approx(k, rel=1e-9)         # lambda1 = k: 4k > a keeps the linear term whole
    assert bracket_excess(p, v, t.lambdas.lam, "paper", k=k) <= 0


@pytest.mark.parametrize("C, k, a", [(1.72893, 0.0, 0.266684), (1.72893, 0.106673, 0.266684), (0.3, 0.5, 1.0),
                                     (0.05, 1.0, 0.2), (0.0, 0.0, 1.0), (2.0, 0.0, 0.0)])
def test_lambdas_are_least_norm(C, k, a):
    mine = optimal_lambdas(C, k, a)
    assert mine.optimal and coverage_margin(mine.lam, C, k, a)[0] >= -1e-10
    n = np.linspace(1e-9, 200, 400_001)
    assert np.min(mine.lam[0] + mine.lam[1] * n + mine.lam[2] * n * n - envelope(n, C, k, a)) >= -1e-9
    other = _independent_lambdas(C, k, a)
    assert np.dot(mine.lam, mine.lam) <= np.dot(other, other) * (1 + 1e-7)    # grid-based: a hair optimistic


def test_lambdas_cover_the_worst_bracket(paper):
    """The bracket of (14) with every sign aligned (phi at its bound, the reference term at its peak) on a
    grid of states, against the tight lambda: never above."""
    p, v = paper
    lam = tight_bound(p, v).lambdas.lam
    x1, x2 = np.meshgrid(np.linspace(-12, 12, 1201), np.linspace(-12, 12, 1201))
    worst = (0.5 / 0.6 + 0.1 / v.eta + (0.4 * math.pi) ** 2 / v.eta + 0.5 * np.abs(np.sin(x1) * x2) / v.eta)
    n = np.hypot(x1, x2)
    assert np.max(worst - (lam[0] + lam[1] * n + lam[2] * n * n)) <= 1e-12


def test_young_weights_minimize(paper):
    p, v = paper
    g, b = p.gains, v.bounds["paper"]
    t = tight_bound(p, v)
    K = v.kappa * g.eps_v
    P = g.h1 / 2 * sum(x * x for x in b.p)
    Q = g.h2 / 2 * (sum(x * x for x in t.lambdas.lam) + v.beta**2)

    def F(c):     # mu2/mu1 for equal weights, by hand from (28)-(31) with Young's c (here r1 = r2 = 10)
        return (K + (P + Q) / c) / min(2 * v.eta * g.gamma0, (2 - c) * g.h1 * g.gamma1, (2 - c) * g.h2 * g.gamma2)
    res = minimize_scalar(F, bounds=(0.5, 1.5), method="bounded", options={"xatol": 1e-12})
    assert t.weights.c[0] == pytest.approx(res.x, abs=1e-6) and t.weights.c[0] == pytest.approx(t.weights.c[1])
    assert t.weights.F == pytest.approx(res.fun, rel=1e-12) and t.weights.stationary
    assert t.tight == pytest.approx(math.sqrt(2 * v.eta * res.fun), rel=1e-12)
    assert 0.99 < t.weights.c[0] < 1.0                              # the paper's c = 1 is nearly optimal here


def test_weights_with_a_binding_cap():
    """When 2 eta gamma0 is the smallest rate the best mu1 is that cap, and F is minimal there."""
    w = best_weights(0.01, 1.0, 2.0, 10.0, 10.0, cap=5.0)
    assert not w.stationary and w.m == 5.0
    assert w.c == (1.5, 1.5) and w.mu2 == pytest.approx(0.01 + 1.0 / 1.5 + 2.0 / 1.5)


def test_tight_check_in_the_report(paper):
    p, v = paper
    ctx = Context(p, v)
    checks = [c for fn in REGISTRY if fn.__name__ == "tight_theorem1_bound" for c in fn(ctx)]
    c = by_claim(checks, "23", "toolkit's improvement")
    assert c.status == "verified" and "1.31605" in c.claim and "1.75144" in c.claim and "1.32414" in c.claim
    assert "SI reading" in c.holds_for and "units reading" in c.assumption
    moved = by_claim(checks, "23", "if phi is constant")
    assert moved.status == "assumption" and "phi constant" in moved.assumption
    q = 0.5 / 0.6
    alt = tight_bound(p, v, "paper", C=v.bounds["paper"].G[0] - q, p=(*v.bounds["paper"].p[:2], q))
    assert f"{alt.tight:.6g}" in moved.claim and alt.tight < 1.1


def test_festo_tight_bound():
    p = load_params(FESTO)
    v = scenario_values(p)
    t = tight_bound(p, v)
    assert t.tight < v.bounds[p.controller.regressor].s_bound
    assert t.weights.c[1] > 1 > t.weights.c[0]        # h1 gamma1 = 8 < h2 gamma2 = 10: unequal weights pay
    checks = [c for fn in REGISTRY if fn.__name__ == "tight_theorem1_bound" for c in fn(Context(p, v))]
    assert [c.status for c in checks] == ["verified"]   # reference regressor: no phi-into-p variant
