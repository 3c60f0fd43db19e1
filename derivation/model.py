"""Eqs (1)-(7): the nonlinear joint model, its derived linearization (5), faults (6), state space (7).

Sign convention. Eq (1) prints T = J*theta_ddot + b_v*theta_dot + F1*r - F2*r + d. Muscle 1
contracts as theta grows (eq 4: eps1 = eps0 + r*theta/l0), so it is the muscle that pulls theta
positive, and the net moment the pair applies is (F1 - F2)*r. The toolkit's convention is
therefore ``"muscles_drive"``:  J*theta_ddot + b_v*theta_dot + d = (F1 - F2)*r. Reading eq (1) as
printed with no external moment (T = 0), ``"printed"``, gives the same coefficients with the
opposite sign; only ``"muscles_drive"`` reproduces the signs of eq (5) (a check in checks.py).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from . import symbols as S

CONVENTIONS = ("muscles_drive", "printed")


def eq4_contraction_ratios(theta: sp.Expr = S.theta) -> tuple[sp.Expr, sp.Expr]:
    """Eq (4): eps1 = eps0 + r*theta/l0, eps2 = eps0 - r*theta/l0."""
    return S.eps0 + S.r * theta / S.l0, S.eps0 - S.r * theta / S.l0


def eq2_3_valve_voltages(u: sp.Expr = S.u) -> tuple[sp.Expr, sp.Expr]:
    """Eqs (2)-(3): u_l = u0 + c_u*u, u_r = u0 - c_u*u."""
    return S.u0 + S.c_u * u, S.u0 - S.c_u * u


def eq2_3_pressures(u: sp.Expr = S.u) -> tuple[sp.Expr, sp.Expr]:
    """Eqs (2)-(3): P1 = c0*u_l, P2 = c0*u_r."""
    u_l, u_r = eq2_3_valve_voltages(u)
    return S.c0 * u_l, S.c0 * u_r


def eq4_force_profile(eps: sp.Expr) -> sp.Expr:
    """Eq (4): the force per unit pressure, c1*eps^2 + c2*eps + c3."""
    return S.c1 * eps**2 + S.c2 * eps + S.c3


def eq4_forces(theta: sp.Expr = S.theta, u: sp.Expr = S.u) -> tuple[sp.Expr, sp.Expr]:
    """Eq (4): F_i = P_i*(c1*eps_i^2 + c2*eps_i + c3) + c4 (the paper prints the offset as eps_4)."""
    (P1, P2), (eps1, eps2) = eq2_3_pressures(u), eq4_contraction_ratios(theta)
    return P1 * eq4_force_profile(eps1) + S.c4, P2 * eq4_force_profile(eps2) + S.c4


def eq1_theta_ddot(convention: str = "muscles_drive", theta: sp.Expr = S.theta,
                   theta_dot: sp.Expr = S.theta_dot, u: sp.Expr = S.u, d: sp.Expr = S.d) -> sp.Expr:
    """Eqs (1)-(4): theta_ddot of the nonlinear model under the chosen sign convention."""
    return _eq1_theta_ddot(convention, theta, theta_dot, u, d)     # one cache entry however it is called


@lru_cache(maxsize=64)   # pure, and solved by SymPy: every check and plant asks for the same few forms
def _eq1_theta_ddot(convention: str, theta: sp.Expr, theta_dot: sp.Expr, u: sp.Expr, d: sp.Expr) -> sp.Expr:
    F1, F2 = eq4_forces(theta, u)
    moment = (F1 - F2) * S.r
    if convention == "muscles_drive":
        eq = sp.Eq(S.J * S.theta_ddot + S.b_v * theta_dot + d, moment)
    elif convention == "printed":
        eq = sp.Eq(0, S.J * S.theta_ddot + S.b_v * theta_dot + F1 * S.r - F2 * S.r + d)
    else:
        raise ValueError(f"convention must be one of {CONVENTIONS}, got {convention!r}")
    return sp.expand(sp.solve(eq, S.theta_ddot)[0])


@dataclass(frozen=True)
class Linearization:
    """Eq (5) as derived: theta_ddot = omega1*theta + omega2*u + d_s, plus what linearization drops."""
    equilibrium: sp.Expr   # theta_ddot at theta = theta_dot = u = d = 0 (must be 0)
    omega1: sp.Expr        # coefficient of theta
    omega2: sp.Expr        # coefficient of u
    d_s: sp.Expr           # the theta_dot and d terms, lumped as in eq (5)
    remainder: sp.Expr     # nonlinear model minus the linearization (exact)


@lru_cache(maxsize=4)
def eq5_linearize(convention: str = "muscles_drive") -> Linearization:
    """Eq (5): first-order Taylor expansion of eqs (1)-(4) at theta = 0, u = 0."""
    f = eq1_theta_ddot(convention)
    at0 = {S.theta: 0, S.theta_dot: 0, S.u: 0, S.d: 0}
    grad = {x: sp.factor(sp.diff(f, x).subs(at0)) for x in (S.theta, S.theta_dot, S.u, S.d)}
    d_s = grad[S.theta_dot] * S.theta_dot + grad[S.d] * S.d
    linear = grad[S.theta] * S.theta + grad[S.u] * S.u + d_s
    return Linearization(sp.simplify(f.subs(at0)), grad[S.theta], grad[S.u], d_s,
                         sp.factor(sp.expand(f - linear)))


def eq5_printed() -> dict[str, sp.Expr]:
    """Eq (5) exactly as printed, with the undefined k0 kept as a symbol."""
    g0 = S.c1 * S.eps0**2 + S.c2 * S.eps0 + S.c3
    return {
        "omega1": 2 * S.k0 * S.u0 * S.r**2 * (2 * S.c1 * S.eps0 + S.c2) / (S.l0 * S.J),
        "omega2": 2 * S.k0 * S.u0 * S.r * g0 / S.J,
        "d_s": -S.b_v / S.J * S.theta_dot + S.d,
        # second line of (5): omega1 multiplies theta_dot there, theta in the first line
        "second_line": S.omega1 * S.theta_dot + S.omega2 * S.u + S.d_s,
    }


def eq6_faulty_input(v: sp.Expr = S.v) -> sp.Expr:
    """Eq (6): u = rho*v + phi (multiplicative fault rho, additive fault phi)."""
    return S.rho * v + S.phi


def eq7_state_space(omega1: sp.Expr = S.omega1, omega2: sp.Expr = S.omega2,
                    d_s: sp.Expr = S.d_s) -> tuple[sp.Expr, sp.Expr]:
    """Eq (7): (x1_dot, x2_dot) from the linearized model (5) with the faulty input (6)."""
    x2_dot = (omega1 * S.theta + omega2 * S.u + d_s).subs({S.u: eq6_faulty_input(), S.theta: S.x1})
    return S.x2, sp.expand(x2_dot)


def eq7_printed() -> sp.Expr:
    """Eq (7) second row as printed: omega1*x1 + rho*omega2*v + phi*omega2 + d_s."""
    return S.omega1 * S.x1 + S.rho * S.omega2 * S.v + S.phi * S.omega2 + S.d_s


def nonlinear_x2_dot(x1: sp.Expr, x2: sp.Expr, u: sp.Expr, d: sp.Expr) -> sp.Expr:
    """Eqs (1)-(4) as a state equation: x2_dot = theta_ddot(x1, x2, u, d), convention 'muscles_drive'."""
    return eq1_theta_ddot("muscles_drive", x1, x2, u, d)
