"""Eqs (1)-(9): the derived model against expectations typed here from first principles."""
from __future__ import annotations

import math

import pytest
import sympy as sp

from derivation import symbols as S
from derivation.model import eq1_theta_ddot, eq5_linearize, eq7_state_space
from derivation.scenario import scenario_values


# The modules whose checks these tests pin down one by one (others, such as a referee's pass, add their own).
OWN_MODULES = ("derivation.checks_model", "derivation.checks_proof", "derivation.checks_section5",
               "derivation.checks_actuator", "derivation.checks_sampled")


@pytest.fixture(scope="session")
def own(outcome):
    """The paper's checks from OWN_MODULES only, in the paper's order: (ctx, checks)."""
    from derivation.checks import REGISTRY, run_all
    ctx, _ = outcome
    run_all(ctx)                                        # imports (registers) every module first
    return ctx, [c for fn in REGISTRY if fn.__module__ in OWN_MODULES for c in fn(ctx)]


def by_claim(checks, equation, fragment):
    hits = [c for c in checks if c.equation == equation and fragment in c.claim]
    assert len(hits) == 1, (equation, fragment, [c.claim for c in checks if c.equation == equation])
    return hits[0]


def test_eq5_coefficients_exact():
    lin = eq5_linearize()
    g0 = S.c1 * S.eps0**2 + S.c2 * S.eps0 + S.c3
    assert sp.simplify(lin.omega1 - 2 * S.c0 * S.u0 * S.r**2 * (2 * S.c1 * S.eps0 + S.c2) / (S.l0 * S.J)) == 0
    assert sp.simplify(lin.omega2 - 2 * S.c0 * S.c_u * S.r * g0 / S.J) == 0
    assert sp.simplify(lin.d_s - (-S.b_v * S.theta_dot / S.J - S.d / S.J)) == 0
    assert sp.simplify(lin.remainder - 2 * S.c0 * S.c_u * S.c1 * S.r**3 * S.theta**2 * S.u / (S.J * S.l0**2)) == 0
    assert lin.equilibrium == 0


def test_printed_convention_flips_signs():
    a, b = eq5_linearize("printed"), eq5_linearize("muscles_drive")
    assert sp.simplify(a.omega1 + b.omega1) == 0 and sp.simplify(a.omega2 + b.omega2) == 0


def test_nonlinear_model_numbers(paper_params):
    """theta'' from (1)-(4) at a test point, computed by hand from the paper's numbers (eps0 = 0.2)."""
    f = eq1_theta_ddot()
    c0, c1, c2, c3, cu, bv, J, r, u0, l0, e0 = 0.9, 1, 1.5, 4, 1, 2, 10, 4, 0.5, 20, paper_params.physical.eps0
    th, thd, u, d = 0.3, -0.7, 0.2, 0.05
    e1, e2 = e0 + r * th / l0, e0 - r * th / l0
    F1 = c0 * (u0 + cu * u) * (c1 * e1**2 + c2 * e1 + c3)
    F2 = c0 * (u0 - cu * u) * (c1 * e2**2 + c2 * e2 + c3)
    expected = ((F1 - F2) * r - bv * thd - d) / J
    from derivation.scenario import physical_subs
    got = float(f.subs(physical_subs(paper_params)).subs({S.theta: th, S.theta_dot: thd, S.u: u, S.d: d}))
    assert math.isclose(got, expected, rel_tol=1e-13)


def test_scenario_numbers(paper_params):
    v = scenario_values(paper_params)
    e0 = paper_params.physical.eps0
    assert math.isclose(v.omega1, 2 * 0.9 * 0.5 * 16 * (2 * e0 + 1.5) / (20 * 10), rel_tol=1e-12)
    assert math.isclose(v.omega2, 2 * 0.9 * 1 * 4 * (e0**2 + 1.5 * e0 + 4) / 10, rel_tol=1e-12)
    assert math.isclose(v.omega2_printed / v.omega2, 0.5, rel_tol=1e-12)   # u0/c_u
    assert math.isclose(v.eta, 0.6 * v.omega2, rel_tol=1e-12)
    assert math.isclose(v.beta, 2 / 3, rel_tol=1e-12)
    assert -0.5 <= v.phi <= 0.5


def test_eq7_from_5_and_6():
    _, x2_dot = eq7_state_space()
    assert sp.expand(x2_dot - (S.omega1 * S.x1 + S.rho * S.omega2 * S.v + S.phi * S.omega2 + S.d_s)) == 0


def test_model_check_statuses(own):
    _, checks = own
    assert by_claim(checks, "1", "T = J").status == "erratum"
    assert by_claim(checks, "4", "eps_4").status == "erratum"
    assert by_claim(checks, "4", "does not enter").status == "verified"
    assert by_claim(checks, "5", "omega1 = 2 k0").status == "verified"
    w2 = by_claim(checks, "5", "omega2 = 2 k0")
    assert w2.status == "erratum" and "c_{u}" in w2.corrected and "u_0/c_u = 0.5" in w2.detail
    assert by_claim(checks, "5", "second line").status == "erratum"
    assert by_claim(checks, "5", "d_s =").status == "erratum"
    assert by_claim(checks, "5", "second order").status == "verified"
    assert by_claim(checks, "5", "k0 in (5)").status == "assumption"
    assert by_claim(checks, "7", "x2' =").status == "verified"
    assert by_claim(checks, "7", "control direction").status == "verified"
    assert by_claim(checks, "8", "e2' =").status == "verified"
    assert by_claim(checks, "9", "s' =").status == "verified"
