"""The input gain of the nonlinear joint (1)-(4), d(x2')/du, and the bound b the sampled loop uses.

(5) linearizes (1)-(4) at theta = 0, where d(x2')/du = omega2. Away from it both muscles' force
profiles enter: d(x2')/du = (r c0 c_u / J)(g(eps0 + delta) + g(eps0 - delta)), g(eps) = c1 eps^2 +
c2 eps + c3, delta = r theta/l0, which is omega2 + 2 r c0 c_u c1 delta^2/J (derived below, not typed).
The sampled loop's b bounds rho * d(x2')/du over the operating range and the fault range:

    b = rho_bar * sup_{|theta| <= theta_op} d(x2')/du,   rho_bar = max(1, rho_inf, rho_inf + rho_amp),
    theta_op = min(A + x1_start, theta_reach),

A the largest reference amplitude the file runs (its own and, with a [campaign], the campaign's),
x1_start the largest start it allows (initial.x1 and, with a [campaign], the campaign's x1_0 range),
theta_reach the angle where a contraction ratio eps0 +- r theta/l0 leaves [0, eps_max]
(derivation.plant.reachable_angle: (4) describes no muscle beyond). With a valve at its limit the
limited muscle's term drops out of d(x2')/du, so the unlimited chain gives the supremum.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from . import symbols as S
from .model import eq5_linearize, nonlinear_x2_dot
from .params import Params
from .plant import reachable_angle

DELTA = sp.Symbol("delta", real=True)   # r theta/l0, the contraction a rotation theta adds to muscle 1


@lru_cache(maxsize=1)
def nonlinear_input_gain() -> sp.Expr:
    """d(x2')/du of (1)-(4) (model.nonlinear_x2_dot), written in delta = r theta/l0."""
    gain = sp.diff(nonlinear_x2_dot(S.theta, S.theta_dot, S.u, S.d), S.u)
    return sp.expand(gain.subs(S.theta, DELTA * S.l0 / S.r))


@lru_cache(maxsize=1)
def input_gain_excess() -> sp.Expr:
    """What (1)-(4)'s input gain adds to (5)'s omega2: d(x2')/du - omega2, derived (SymPy)."""
    return sp.factor(sp.expand(nonlinear_input_gain() - eq5_linearize().omega2))


def input_gain_noted() -> sp.Expr:
    """The form the report states, for the check to compare: omega2 + 2 r c0 c_u c1 delta^2/J."""
    return eq5_linearize().omega2 + 2 * S.r * S.c0 * S.c_u * S.c1 * DELTA**2 / S.J


def rho_bar(params: Params) -> float:
    """max(1, rho_inf, rho_inf + rho_amp): bounds the file's rho(t) and the campaign's profiles (<= 1)."""
    f = params.fault
    return max(1.0, f.rho_inf, f.rho_inf + f.rho_amp)


@dataclass(frozen=True)
class OperatingRange:
    """|theta| <= theta_op (rad): the angles the file's runs are assumed to stay within."""
    amplitude: float      # the largest reference amplitude (file, and campaign if any), rad
    start: float          # the largest |x1(0)| (file, and campaign if any), rad
    reach: float          # the reachable angle, rad
    theta_op: float       # min(amplitude + start, reach), rad

    def text(self) -> str:
        bound = "the reachable angle" if self.theta_op == self.reach else "A + x1_start"
        return (f"|theta| <= theta_op = min(A + x1_start, theta_reach) = min({self.amplitude:.6g} + {self.start:.6g}, "
                f"{self.reach:.6g}) = {self.theta_op:.6g} rad ({bound})")


def operating_range(params: Params) -> OperatingRange:
    """The file's operating range of theta for the input-gain bound (module docstring): its own reference
    amplitude and x1(0), widened by the campaign's amplitude and x1_0 ranges when it has a [campaign]."""
    c = params.campaign
    amps = (params.reference.amplitude, *(c.amplitude if c is not None else ()))
    starts = (params.initial.x1, *(c.x1_0 if c is not None else ()))
    amp, start = max(abs(a) for a in amps), max(abs(x) for x in starts)
    reach = reachable_angle(params)
    return OperatingRange(amp, start, reach, min(amp + start, reach))


def gain_coefficients(params: Params) -> tuple[float, float]:
    """(omega2, K) with d(x2')/du = omega2 + K delta^2 for this file's numbers: the derived gain is a
    polynomial in delta (checked: of degree 2 with no odd term), its coefficients evaluated here."""
    from .scenario import physical_subs
    poly = sp.Poly(nonlinear_input_gain(), DELTA)
    if poly.degree() > 2 or poly.coeff_monomial(DELTA) != 0:
        raise ValueError(f"d(x2')/du is not omega2 + K delta^2: {poly}")
    sub = physical_subs(params)
    return float(poly.coeff_monomial(1).subs(sub)), float(poly.coeff_monomial(DELTA**2).subs(sub))


def gain_at(params: Params, theta: float) -> float:
    """d(x2')/du of (1)-(4) at the angle theta with this file's numbers, 1/(V s^2)."""
    w2, k = gain_coefficients(params)
    return w2 + k * (params.physical.r * theta / params.physical.l0) ** 2


def sup_gain(params: Params, theta_op: float) -> tuple[float, float]:
    """(sup, argmax) of d(x2')/du over |theta| <= theta_op: omega2 + K delta^2 is largest at the ends
    when K > 0 (c1 > 0), at theta = 0 otherwise."""
    k = gain_coefficients(params)[1]
    theta = theta_op if k > 0 else 0.0
    return gain_at(params, theta), theta


def input_gain_bound_of(params: Params) -> tuple[float, float, OperatingRange]:
    """(rho_bar, b, operating range): b = rho_bar * sup d(x2')/du over the operating range."""
    rng = operating_range(params)
    return rho_bar(params), rho_bar(params) * sup_gain(params, rng.theta_op)[0], rng


def largest_theta_for(params: Params, limit: float) -> float | None:
    """The largest theta_op in [0, theta_reach] for which ts b(theta_op) gamma0 <= limit: theta_reach when
    it holds throughout, None when it fails already at theta = 0 (b = rho_bar omega2)."""
    w2, k = gain_coefficients(params)
    ph, reach = params.physical, reachable_angle(params)
    scale = params.simulation.ts * params.gains.gamma0 * rho_bar(params)
    if scale * w2 > limit:
        return None
    if k <= 0 or scale * gain_at(params, reach) <= limit:
        return reach
    return math.sqrt((limit / scale - w2) / k) * ph.l0 / ph.r     # delta^2 = (limit/scale - omega2)/K
