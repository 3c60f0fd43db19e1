"""The params file's closed loop, integrated in plain Python for the referee's checks of Section 5's
prose (checks_referee): what the figures are said to show, against what the toolkit computes.

It is the loop of `make simulate` (simulation.continuous and simulation.sil): the linear plant (7)
with the derived omega1, omega2, the file's faults rho(t), phi (6) and disturbance d_s, and the law
(18)-(22) with tanh, all taken from the SymPy expressions of control_law (nothing retyped), but
integrated here without CasADi so that the derivation stays self-contained:

- ``continuous_run``: classical RK4 with a step that follows the loop's stiffness,
  h = min(h_max, 0.25/(b K)), K = gamma0 + |p_hat_1| + (G_hat^T w)^2/eps_v the slope of -v in s at
  s = 0 and b = rho_bar omega2 (derivation.sampled's bound of the input gain). The robust term makes
  the loop stiff only while G_hat^T w is large (the first tenths of a second); then h = h_max.
- ``sampled_run``: the firmware step (controller_step, the file's discretization and robust
  variant) every ts with v held, the plant carried by 4 RK4 sub-steps per sample.

tests/test_referee.py checks the continuous run against the simulation package's CasADi RK4 (to 2e-6
rad over the stiff first 2 s, where make simulate's fixed h = ts/10 is itself 6e-5 rad off) and the
sampled run's chattering window against the one make simulate reports.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

from . import symbols as S
from .actuator import u_max_value
from .control_law import TS, control_law, controller_step
from .params import Params
from .sampled import input_gain_bound
from .scenario import phi_value, scenario_values

H_MAX = 1e-3        # s, the largest RK4 step of the continuous run
H_MIN = 1e-6        # s, the smallest
STIFF = 0.25        # h b K <= STIFF: well inside RK4's stability interval (2.78) on the real axis
SUBSTEPS = 4        # RK4 sub-steps of the plant per sample of the sampled run
JUMP_V = 1.0        # V: jumps of v above this count towards chattering (as in simulation.metrics)


@dataclass(frozen=True)
class Run:
    """One closed-loop run on its time grid: tracking errors, filtered error and command."""
    t: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    s: np.ndarray
    v: np.ndarray
    steps: int

    def window(self, t0: float, t1: float) -> np.ndarray:
        """Boolean mask of the grid points with t0 <= t <= t1."""
        return (self.t >= t0 - 1e-12) & (self.t <= t1 + 1e-12)

    def max_abs(self, name: str, t0: float, t1: float) -> float:
        x = getattr(self, name)[self.window(t0, t1)]
        return float(np.max(np.abs(x)))


def _gains(params: Params) -> dict:
    g = params.gains
    return {S.lambda_s: g.lambda_s, S.gamma0: g.gamma0, S.gamma1: g.gamma1, S.gamma2: g.gamma2,
            S.h1: g.h1, S.h2: g.h2, S.eps_v: g.eps_v}


_INPUTS = [S.x1, S.x2, *S.p_hat, *S.g_hat, S.x1d, S.x2d, S.x2d_dot]


class _Plant:
    """Plant (7) of the file: x2' = omega1 x1 + omega2 (rho(t) v + phi) + d_s(x)."""

    def __init__(self, params: Params):
        val = scenario_values(params)
        self.omega1, self.omega2 = val.omega1, val.omega2
        self.fault, self.dist, self.ref = params.fault, params.disturbance, params.reference
        self.phi = phi_value(params)

    def reference(self, t: float) -> tuple[float, float, float]:
        a, w = self.ref.amplitude, self.ref.omega
        return a * math.cos(w * t), -a * w * math.sin(w * t), -a * w * w * math.cos(w * t)

    def x2_dot(self, t: float, x1: float, x2: float, v: float) -> float:
        f = self.fault
        rho = f.rho_inf + f.rho_amp * math.exp(-f.rho_rate * t)
        prod = x1 * x2
        d_s = self.dist.a_sin * math.sin(x1) * x2 + self.dist.a_sgn * (0.0 if prod == 0 else math.copysign(1.0, prod))
        return self.omega1 * x1 + self.omega2 * (rho * v + self.phi) + d_s


def _record(plant: _Plant, t: float, x1: float, x2: float) -> tuple[float, float]:
    x1d, x2d, _ = plant.reference(t)
    return x1 - x1d, x2 - x2d


@lru_cache(maxsize=8)
def _continuous(params: Params) -> Run:
    plant = _Plant(params)
    law = control_law(params.controller.regressor)
    sub = _gains(params)
    rhs_law = sp.lambdify(_INPUTS, [e.subs(sub) for e in (law.v, *law.p_hat_dot, *law.g_hat_dot, law.s, law.g_w)],
                          modules="math", cse=True)
    _, b = input_gain_bound(params)
    g = params.gains

    def rhs(t: float, X: list[float]):
        out = rhs_law(*X, *plant.reference(t))
        return [X[1], plant.x2_dot(t, X[0], X[1], out[0]), *out[1:8]], out[0], out[8], out[9]

    X = [params.initial.x1, params.initial.x2, *params.initial.p_hat, *params.initial.g_hat]
    horizon = params.simulation.horizon
    t, rows, steps = 0.0, [], 0
    while True:
        k1, v, s, g_w = rhs(t, X)
        rows.append((t, *_record(plant, t, X[0], X[1]), s, v))
        if t >= horizon - 1e-12:
            break
        loop_gain = b * (g.gamma0 + abs(X[2]) + g_w * g_w / g.eps_v)
        h = min(max(min(H_MAX, STIFF / loop_gain), H_MIN), horizon - t)
        k2 = rhs(t + h / 2, [x + h / 2 * k for x, k in zip(X, k1)])[0]
        k3 = rhs(t + h / 2, [x + h / 2 * k for x, k in zip(X, k2)])[0]
        k4 = rhs(t + h, [x + h * k for x, k in zip(X, k3)])[0]
        X = [x + h / 6 * (a + 2 * bb + 2 * c + d) for x, a, bb, c, d in zip(X, k1, k2, k3, k4)]
        t += h
        steps += 1
        if not all(math.isfinite(x) for x in X):
            break
    cols = np.array(rows).T
    return Run(cols[0], cols[1], cols[2], cols[3], cols[4], steps)


def continuous_run(params: Params) -> Run:
    """The continuous-time law with the plant over the file's horizon (cached per params file)."""
    return _continuous(params)


@lru_cache(maxsize=8)
def _sampled(params: Params, horizon: float) -> Run:
    plant = _Plant(params)
    ctl = params.controller
    step = controller_step(ctl.regressor, ctl.discretization, ctl.robust, params.actuator.saturate)
    _, b = input_gain_bound(params)
    sub = {**_gains(params), TS: params.simulation.ts, S.input_gain_max: b, S.eps_w: ctl.eps_w,
           S.u_max: u_max_value(params)}
    fn = sp.lambdify(_INPUTS, [e.subs(sub) for e in (step.v, step.law.s, *step.p_hat_next, *step.g_hat_next)],
                     modules="math", cse=True)
    ts = params.simulation.ts
    x1, x2 = params.initial.x1, params.initial.x2
    est = [*params.initial.p_hat, *params.initial.g_hat]
    rows, n = [], round(horizon / ts)
    for k in range(n + 1):
        t = k * ts
        v, s, *est = fn(x1, x2, *est, *plant.reference(t))
        rows.append((t, *_record(plant, t, x1, x2), s, v))
        if k == n:
            break
        h = ts / SUBSTEPS
        for j in range(SUBSTEPS):
            tj = t + j * h

            def f(tt, a, bb):
                return bb, plant.x2_dot(tt, a, bb, v)
            a1, b1 = f(tj, x1, x2)
            a2, b2 = f(tj + h / 2, x1 + h / 2 * a1, x2 + h / 2 * b1)
            a3, b3 = f(tj + h / 2, x1 + h / 2 * a2, x2 + h / 2 * b2)
            a4, b4 = f(tj + h, x1 + h * a3, x2 + h * b3)
            x1 += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            x2 += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
    cols = np.array(rows).T
    return Run(cols[0], cols[1], cols[2], cols[3], cols[4], n)


def sampled_run(params: Params, horizon: float) -> Run:
    """The firmware step at ts with v held, over [0, horizon] (cached per params file and horizon)."""
    return _sampled(params, float(horizon))


def chattering(run: Run, jump: float = JUMP_V) -> tuple[int, float | None, float | None]:
    """The sampled loop's chattering as `make simulate` counts it: samples where v reverses sign twice in
    a row (v_k, v_k+1, v_k+2 alternate), each jump larger than ``jump`` V. Returns (count, first t, last t)."""
    v = run.v
    rev = (np.sign(v[1:]) != np.sign(v[:-1])) & (np.abs(np.diff(v)) > jump)
    alt = np.flatnonzero(rev[1:] & rev[:-1])
    if not len(alt):
        return 0, None, None
    return int(len(alt)), float(run.t[alt[0]]), float(run.t[alt[-1] + 2])
