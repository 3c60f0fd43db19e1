"""Valve limits (eqs 2-3 with the [actuator] range), the saturated command and anti-windup of (21)-(22).

- Admissible command: u_l = u0 + c_u u and u_r = u0 - c_u u both in [u_l_min, u_l_max] exactly when
  |u| <= u_max = min(u0 - u_l_min, u_l_max - u0)/c_u (derived here by solving the four bounds).
- Feasibility of a scenario: tracking y_d exactly needs the feedforward u_ff of (7) along the
  reference, with the plant's d_s (friction included unless the file's d_s lumps it: derivation.plant).
  Three limits, each with its margin:
  * reach (necessary, any loop): the limited valves apply u_a = (u_l1 - u_l2)/(2 c_u), at most
    (u_l_max - u_l_min)/(2 c_u) in magnitude, so max |u_ff| above it cannot be tracked;
  * linear range: max |u_ff| <= u_max keeps both valves inside their range, where u_a = u and (7) holds;
  * clamp on v (saturate = true): u = rho v + phi with |v| <= u_max reaches at most rho u_max - |phi|
    in the adverse direction, so the worst case over the fault range needs
    (max |u_ff| + max |phi|)/rho_min <= u_max.
  The start needs u(0) = rho(0) v(0) + phi, compared with u_max.
- Anti-windup by conditional adaptation: on a saturated sample the forcing of (21)-(22) is off, so
  x_hat' = -h gamma x_hat: every estimate decays toward 0 at rate h gamma and cannot wind up. This is
  a heuristic: it keeps the estimates bounded, and gives no closed-loop stability guarantee (on a
  saturated sample s p~^T phi and |s| G~^T w are no longer cancelled and V1' gains
  (rho omega2/eta) s (sat(v) - v); checks_actuator derives both).
- A file without [actuator] declares no valve range (derivation.plant.valve_range_declared): u_max and
  the reach are then unbounded, no limit is checked, and only the needs (what a range would have to
  give) are computed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from . import symbols as S
from .model import eq2_3_valve_voltages
from .params import Params

u_l_min, u_l_max = sp.Symbol("u_{l,min}", real=True), sp.Symbol("u_{l,max}", real=True)


def admissible_u_max() -> sp.Expr:
    """|u| <= u_max from u_l_min <= u0 +- c_u u <= u_l_max (c_u > 0): the tightest of the four bounds."""
    u_l, u_r = eq2_3_valve_voltages(S.u)
    upper = [sp.solve(sp.Eq(u_l, u_l_max), S.u)[0], sp.solve(sp.Eq(u_r, u_l_min), S.u)[0]]   # u <= both
    lower = [sp.solve(sp.Eq(u_l, u_l_min), S.u)[0], sp.solve(sp.Eq(u_r, u_l_max), S.u)[0]]   # u >= both
    # symmetric valves: the admissible interval is [-u_max, u_max] with
    return sp.Min(*upper, *[-x for x in lower])


def u_max_value(params: Params) -> float:
    """u_max = min(u0 - u_l_min, u_l_max - u0)/c_u of the file's valves and bias, V: the formula that
    admissible_u_max derives (checks_actuator verifies it), in the float arithmetic the generated
    PAM_FTC_V_MAX, the oracle-free campaign limit and the CasADi step all share."""
    ph, act = params.physical, params.actuator
    return min(ph.u0 - act.u_l_min, act.u_l_max - ph.u0) / ph.c_u


def feedforward_along_reference(params: Params, omega1: float, omega2: float, n: int = 20_001) -> np.ndarray:
    """u_ff(t) = (x2d' - omega1 x1d - d_s)/omega2 over two reference periods (rho = 1, phi = 0): the
    input (7) needs to hold the state exactly on the reference, V. d_s is the plant's
    (derivation.plant.plant_d_s: the file's disturbance plus -(b_v/J) x2 unless it lumps the friction),
    evaluated on the reference (x1 = x1d, x2 = x2d)."""
    from .scenario import section5_signals
    ref = params.reference
    sig = section5_signals(params)
    t = np.linspace(0.0, 2.0 / max(ref.omega_over_pi, 1e-12), n)
    xd, xd_dot, xd_ddot = (np.broadcast_to(np.asarray(sp.lambdify(S.t, e, "numpy")(t), dtype=float), t.shape)
                           for e in (sig.yd, sig.yd_dot, sig.yd_ddot))
    d_s = np.broadcast_to(np.asarray(sp.lambdify((S.x1, S.x2), sig.d_s, "numpy")(xd, xd_dot), dtype=float), t.shape)
    return (xd_ddot - omega1 * xd - d_s) / omega2


def valve_reach(params: Params) -> float:
    """The largest |u_a| the limited valves apply, (u_l_max - u_l_min)/(2 c_u), V: u_a = (u_l1 - u_l2)/(2 c_u)
    with u_l1 = u_l_max, u_l2 = u_l_min (derivation.plant.eq7_differential_input)."""
    from .plant import eq7_differential_input, valve_range
    lo, hi = valve_range(params)
    return float(eq7_differential_input(sp.Float(hi), sp.Float(lo)).subs(S.c_u, params.physical.c_u))


def fault_extremes(params: Params) -> tuple[float, float]:
    """(rho_min, max |phi|) of the file's fault range (6)."""
    f = params.fault
    return f.rho_min, max(abs(f.phi_min), abs(f.phi_max))


def eq21_22_while_saturated(rate: sp.Expr = S.h1 * S.gamma1) -> tuple[sp.Expr, sp.Expr]:
    """(21)/(22) with the forcing switched off: x_hat' = -rate x_hat, solved from x_hat(t0) = x0.

    Returns (the ODE's solution, its time derivative's ratio to x_hat) for the checks."""
    t0, x0 = sp.symbols("t_0 xhat_0", real=True)
    xh = sp.Function("xhat")
    sol = sp.dsolve(sp.Eq(xh(S.t).diff(S.t), -rate * xh(S.t)), xh(S.t), ics={xh(t0): x0}).rhs
    return sp.simplify(sol), sp.simplify(sol.diff(S.t) / sol)


@dataclass(frozen=True)
class Feasibility:
    """The file's scenario against its valve limits (all V); each margin is limit minus need (>= 0: fits)."""
    u_max: float
    u_ff_max: float           # max |u_ff| along the reference
    u0_start: float           # u(0) = rho(0) v(0) + phi with the file's start
    tracking_ok: bool         # linear range: max |u_ff| <= u_max
    start_ok: bool
    reach: float = 0.0        # (u_l_max - u_l_min)/(2 c_u)
    reach_ok: bool = True     # max |u_ff| <= reach: necessary for tracking
    clamp_need: float = 0.0   # (max |u_ff| + max |phi|)/rho_min: the |v| the clamp must allow
    clamp_ok: bool = True     # clamp_need <= u_max

    @property
    def margins(self) -> dict[str, float]:
        return {"reach": self.reach - self.u_ff_max, "linear": self.u_max - self.u_ff_max,
                "clamp": self.u_max - self.clamp_need, "start": self.u_max - abs(self.u0_start)}


def feasibility(params: Params, omega1: float, omega2: float, u_start: float) -> Feasibility:
    u_max = u_max_value(params)
    ff = float(np.max(np.abs(feedforward_along_reference(params, omega1, omega2))))
    reach = valve_reach(params)
    rho_min, phi_abs = fault_extremes(params)
    need = (ff + phi_abs) / rho_min
    return Feasibility(u_max, ff, u_start, ff <= u_max, abs(u_start) <= u_max, reach, ff <= reach, need,
                       need <= u_max)


def decay_factors(params: Params) -> dict[str, float]:
    """The per-sample decay of p_hat and G_hat while saturated: Euler 1 - h gamma ts, exact e^(-h gamma ts)."""
    g, ts = params.gains, params.simulation.ts
    euler = params.controller.discretization == "euler"
    out = {}
    for name, rate in (("p_hat", g.h1 * g.gamma1), ("g_hat", g.h2 * g.gamma2)):
        out[name] = 1 - rate * ts if euler else float(np.exp(-rate * ts))
    return out


def start_command(params: Params, phi: float) -> tuple[float, float, float]:
    """s(0), v(0) and u(0) = rho(0) v(0) + phi of the file's start, from the law (18)-(20) at t = 0."""
    from .control_law import control_law
    from .scenario import rho_of_t
    ref, g = params.reference, params.gains
    law = control_law(params.controller.regressor)
    inputs = {S.x1: params.initial.x1, S.x2: params.initial.x2, S.x1d: ref.amplitude, S.x2d: 0.0,
              S.x2d_dot: -ref.amplitude * ref.omega**2, S.lambda_s: g.lambda_s, S.gamma0: g.gamma0,
              S.eps_v: g.eps_v, **dict(zip(S.p_hat, params.initial.p_hat)),
              **dict(zip(S.g_hat, params.initial.g_hat))}
    v0 = float(law.v.subs(inputs))
    return float(law.s.subs(inputs)), v0, rho_of_t(params, 0.0) * v0 + phi
