"""The plant as every closed loop drives it: fault (6), valves (2)-(3) limited to their range, and the
joint (7) or (1)-(4) with its viscous friction. One chain, derived here once; SIL, the continuous-law
runs, the campaign kernel, bench and the figures all translate these expressions.

- Fault (6): the valves receive u = rho*v + phi.
- Valves (2)-(3): u_l1 = u0 + c_u*u, u_l2 = u0 - c_u*u, each limited to [u_l_min, u_l_max] (a valve
  cannot make a pressure outside its range). Muscle 1 (u_l1, eps1 = eps0 + r*theta/l0) pulls theta
  positive.
- Plant (7) is the linearization (5) in the differential command; the limited valves drive it with
  u_a = (u_l1 - u_l2)/(2*c_u), which equals u exactly while both valves are inside their range.
- Plant (1)-(4) takes the two limited voltages as they are (two pressures P_i = c0*u_li).
- Viscous friction b_v is physics: (5) lumps it into d_s = -(b_v/J)*x2 - d/J. A file's
  [disturbance] describes the external part, so the plant's d_s gains -(b_v/J)*x2, unless the file
  declares ``includes_damping = true`` (its d_s is the paper's lumped d_s, as Section 5 reads).
- A file without [actuator] declares no valve range: the loader gives (-inf, inf), and every consumer
  leaves the valve limit out (valve_range_declared), which is the paper's own unlimited model.
"""
from __future__ import annotations

import math

import sympy as sp

from . import symbols as S
from .model import eq2_3_valve_voltages, eq4_contraction_ratios, eq4_force_profile, eq6_faulty_input
from .params import Params

u_l1, u_l2 = sp.symbols("u_l1 u_l2", real=True)   # the two valve voltages after their limits, V


def valve_limit(x: sp.Expr, lo: float | sp.Expr, hi: float | sp.Expr) -> sp.Expr:
    """A valve voltage limited to its range [lo, hi] (min(max(x, lo), hi)); an infinite bound (a file
    without [actuator]) is no limit and leaves no term, so every translation (CasADi, C) is unclipped."""
    lo, hi = sp.sympify(lo), sp.sympify(hi)
    low = x if lo == -sp.oo else sp.Max(x, lo)
    return low if hi == sp.oo else sp.Min(low, hi)


def eq2_3_limited_voltages(u: sp.Expr, lo, hi) -> tuple[sp.Expr, sp.Expr]:
    """Eqs (2)-(3) with the valves' range: (u_l1, u_l2) = limit(u0 +- c_u*u)."""
    a, b = eq2_3_valve_voltages(u)
    return valve_limit(a, lo, hi), valve_limit(b, lo, hi)


def eq7_differential_input(v1: sp.Expr = u_l1, v2: sp.Expr = u_l2) -> sp.Expr:
    """The differential command the two valve voltages apply, (u_l1 - u_l2)/(2 c_u): the input u of (5)."""
    return (v1 - v2) / (2 * S.c_u)


def eq1_4_x2_dot_valves(x1: sp.Expr, x2: sp.Expr, v1: sp.Expr, v2: sp.Expr, d: sp.Expr) -> sp.Expr:
    """Eqs (1)-(4) with each muscle's own valve voltage: J x2' + b_v x2 + d = (F1 - F2) r,
    F_i = c0 u_li (c1 eps_i^2 + c2 eps_i + c3) + c4."""
    eps1, eps2 = eq4_contraction_ratios(x1)
    F1 = S.c0 * v1 * eq4_force_profile(eps1) + S.c4
    F2 = S.c0 * v2 * eq4_force_profile(eps2) + S.c4
    return sp.expand(((F1 - F2) * S.r - S.b_v * x2 - d) / S.J)


def damping_in_d_s(params: Params) -> sp.Expr:
    """The viscous friction term the plant's d_s carries besides the file's [disturbance]: -(b_v/J) x2,
    or 0 when the file's d_s is the paper's lumped one (includes_damping)."""
    if params.disturbance.includes_damping:
        return sp.Integer(0)
    return -sp.Float(params.physical.b_v / params.physical.J) * S.x2


def damping_rate(params: Params) -> float:
    """b_v/J of the plant's d_s (1/s): what |d_s| <= (|a_sin| + b_v/J)||x|| + |a_sgn| of (14) adds."""
    return 0.0 if params.disturbance.includes_damping else params.physical.b_v / params.physical.J


def plant_d_s(params: Params, external: sp.Expr) -> sp.Expr:
    """d_s of (5) as the plant sees it: the file's (external) disturbance plus the friction term."""
    return external + damping_in_d_s(params)


NO_VALVE_RANGE = "no valve range declared ([actuator] absent)"   # how every consumer says it


def valve_range(params: Params) -> tuple[float, float]:
    """The valves' physical range [u_l_min, u_l_max] of [actuator], V ((-inf, inf) without [actuator])."""
    return params.actuator.u_l_min, params.actuator.u_l_max


def valve_range_declared(params: Params) -> bool:
    """True when the file has an [actuator] range; False when the valves have no limits to apply."""
    return all(math.isfinite(x) for x in valve_range(params))


def plant_x2_dot(params: Params, plant: str, u: sp.Expr, external: sp.Expr, omega1: float,
                 omega2: float) -> sp.Expr:
    """x2' of plant (7) ('linear') or (1)-(4) ('nonlinear') driven by the command u through the
    limited valves, with d_s = external + friction; an expression of x1, x2 and u's own symbols.

    The nonlinear plant's moment d is -J*external: it then shares the file's disturbance with (7) and
    has its own friction -(b_v/J) x2, except under includes_damping, where d = -J*d_s - b_v*x2 keeps
    the friction inside the lumped d_s (the two plants then differ by exactly (5)'s remainder)."""
    from .scenario import physical_subs
    lo, hi = valve_range(params)
    limited = tuple(x.subs(physical_subs(params)) for x in eq2_3_limited_voltages(u, lo, hi))
    if plant == "linear":
        u_a = eq7_differential_input(*limited).subs(S.c_u, params.physical.c_u)
        return omega1 * S.x1 + omega2 * u_a + plant_d_s(params, external)
    if plant != "nonlinear":
        raise ValueError(f"plant must be 'linear' or 'nonlinear', got {plant!r}")
    ph = params.physical
    d = -ph.J * external - (ph.b_v * S.x2 if params.disturbance.includes_damping else 0)
    return eq1_4_x2_dot_valves(S.x1, S.x2, *limited, d).subs(physical_subs(params))


def faulty_command(v: sp.Expr, rho: sp.Expr, phi: sp.Expr) -> sp.Expr:
    """Eq (6): the command the valves receive, u = rho*v + phi."""
    return eq6_faulty_input(v).subs({S.rho: rho, S.phi: phi})


def contraction_range(params: Params) -> tuple[float, float]:
    """The contraction ratios a muscle can reach, [0, eps_max] ([physical] eps_max, default 1)."""
    return 0.0, params.physical.eps_max


def reachable_angle(params: Params) -> float:
    """The largest |theta| with both eps0 +- r*theta/l0 inside [0, eps_max], rad."""
    ph = params.physical
    return min(ph.eps0, ph.eps_max - ph.eps0) * ph.l0 / ph.r
