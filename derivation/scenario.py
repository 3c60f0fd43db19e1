"""Numbers of one scenario (a params file): eq (5) coefficients, eta, the bound (14), mu1, mu2, (23).

Everything here is evaluated from the derived SymPy expressions with the file's values; nothing is
typed twice. The Section 5 quantities (lambda0, lambda1, lambda2, beta) are derived from the
disturbance and fault models of the params file, for both regressors.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from . import symbols as S
from .lyapunov import eq31_mu, lemma1_kappa, KAPPA_PRINTED
from .model import eq5_linearize, eq5_printed
from .params import Params, ParamsError


class ControlDirectionError(ParamsError):
    """eta = rho_min*omega2 <= 0: the design of Section 3 (V1 = s^2/(2 eta)) does not apply."""


def physical_subs(params: Params) -> dict[sp.Symbol, float]:
    """Table 1 symbols -> the params file's values (k0 := c0, the reading that reproduces omega1)."""
    ph = params.physical
    return {S.c0: ph.c0, S.c1: ph.c1, S.c2: ph.c2, S.c3: ph.c3, S.c4: ph.c4, S.c_u: ph.c_u,
            S.b_v: ph.b_v, S.J: ph.J, S.r: ph.r, S.u0: ph.u0, S.l0: ph.l0, S.eps0: ph.eps0,
            S.k0: ph.c0}


def phi_value(params: Params) -> float:
    """The additive fault phi of eq (6): one uniform draw in [phi_min, phi_max] (phi_mode 'constant')."""
    f = params.fault
    return float(np.random.default_rng(f.phi_seed).uniform(f.phi_min, f.phi_max))


def rho_of_t(params: Params, t: float) -> float:
    """Section 5: rho(t) = rho_inf + rho_amp*exp(-rho_rate*t)."""
    f = params.fault
    return f.rho_inf + f.rho_amp * math.exp(-f.rho_rate * t)


@dataclass(frozen=True)
class Bound:
    """Theorem 1 for one regressor: the true p and G of this scenario, mu1, mu2 and the bound (23)."""
    p: tuple[float, ...]
    G: tuple[float, float, float, float]   # lambda0, lambda1, lambda2, beta
    mu1: float
    mu2: float
    mu2_printed: float                     # with the paper's h2*|G|^2 and kappa = 0.2785
    s_bound: float                         # sqrt(2 eta mu2/mu1), derived mu2
    s_bound_printed: float                 # sqrt(2 eta mu2_printed/mu1)


@dataclass(frozen=True)
class ScenarioValues:
    omega1: float
    omega2: float
    omega2_printed: float
    eta: float
    kappa: float
    beta: float
    phi: float
    bounds: dict[str, Bound]   # 'reference' and 'paper'


def eq14_lambdas(params: Params, eta: float, regressor: str) -> tuple[float, float, float]:
    """Eq (14) for Section 5: |phi/rho_min + d_s/eta| <= lambda0 + lambda1 ||x|| + lambda2 ||x||^2.

    |phi| <= max(|phi_min|, |phi_max|) and |a_sin sin(x1) x2 + a_sgn sgn(x1 x2)| <= |a_sin| ||x|| + |a_sgn|.
    For the paper's regressor phi = [e2, x1, 1] the true p is [lambda_s/eta, omega1/eta, 0] and the
    reference acceleration -x2d_dot/eta (|x2d_dot| <= A omega^2) is lumped into lambda0 instead.
    """
    from .plant import damping_rate
    f, dist, ref = params.fault, params.disturbance, params.reference
    return eq14_lambdas_of(max(abs(f.phi_min), abs(f.phi_max)), f.rho_min, dist.a_sin, dist.a_sgn, eta,
                           ref.amplitude, ref.omega, regressor, damping_rate(params))


def eq14_lambdas_of(phi_abs, rho_min, a_sin, a_sgn, eta, amplitude, omega, regressor: str, damping=0.0):
    """Eq (14)'s lambda0, lambda1, lambda2 from the bounds of the faults and disturbance (arrays allowed).

    ``damping`` is the b_v/J of the plant's d_s (0 when the file's d_s lumps it): |-(b_v/J) x2| <=
    (b_v/J)||x|| adds to lambda1."""
    lam0 = phi_abs / rho_min + np.abs(a_sgn) / eta
    if regressor == "paper":
        lam0 = lam0 + np.abs(amplitude) * omega**2 / eta
    return lam0, (np.abs(a_sin) + damping) / eta, 0.0 * lam0


def theorem1_p(eta, omega1, lambda_s, regressor: str) -> tuple:
    """The true (constant) p of the corrected proof: [lambda_s, omega1, -1]/eta ('reference') or
    [lambda_s, omega1, 0]/eta ('paper', the reference acceleration moved into lambda0)."""
    return lambda_s / eta, omega1 / eta, (-1.0 / eta if regressor == "reference" else 0.0 * eta)


def theorem1_mu(eta, gains, p, G, kappa_value, g_coef: float = 0.5):
    """Eq (31)'s mu1, mu2 for the true p and G = [lambda0, lambda1, lambda2, beta] (arrays allowed)."""
    p_sq, G_sq = sum(x * x for x in p), sum(x * x for x in G)
    return eq31_mu(eta, gains.gamma0, gains.gamma1, gains.gamma2, gains.h1, gains.h2, gains.eps_v,
                   p_sq, G_sq, kappa_value, g_coef=g_coef)


def theorem1_s_bound(eta, omega1, gains, lam, beta, regressor: str):
    """Theorem 1's bound (23) sqrt(2 eta mu2/mu1), derived mu2, for arrays of scenarios."""
    mu1, mu2 = theorem1_mu(eta, gains, theorem1_p(eta, omega1, gains.lambda_s, regressor), (*lam, beta),
                           float(lemma1_kappa()))
    return np.sqrt(2 * eta * mu2 / mu1)


def scenario_values(params: Params) -> ScenarioValues:
    """Evaluate the derived model and Theorem 1 for a params file; raise ControlDirectionError if eta <= 0."""
    lin = eq5_linearize()
    sub = physical_subs(params)
    omega1 = float(lin.omega1.subs(sub))
    omega2 = float(lin.omega2.subs(sub))
    omega2_printed = float(eq5_printed()["omega2"].subs(sub))
    f, g = params.fault, params.gains
    eta = f.rho_min * omega2
    if not eta > 0:
        raise ControlDirectionError(
            "derived eta = rho_min*omega2", eta,
            f"is not > 0 (rho_min = {f.rho_min:.6g}, omega2 = {omega2:.6g}): the control direction is wrong "
            "or zero, and the design of Section 3 does not apply to these parameters", params.path)
    kappa = float(lemma1_kappa())
    beta = (max(f.rho_inf, f.rho_inf + f.rho_amp) - f.rho_min) / f.rho_min
    bounds = {}
    for regressor in ("reference", "paper"):
        p = tuple(float(x) for x in theorem1_p(eta, omega1, g.lambda_s, regressor))
        G = tuple(float(x) for x in (*eq14_lambdas(params, eta, regressor), beta))
        mu1, mu2 = (float(m) for m in theorem1_mu(eta, g, p, G, kappa))
        mu2_printed = float(theorem1_mu(eta, g, p, G, float(KAPPA_PRINTED), g_coef=1.0)[1])
        bounds[regressor] = Bound(p, G, mu1, mu2, mu2_printed,
                                  math.sqrt(2 * eta * mu2 / mu1), math.sqrt(2 * eta * mu2_printed / mu1))
    return ScenarioValues(omega1, omega2, omega2_printed, eta, kappa, beta, phi_value(params), bounds)


@dataclass(frozen=True)
class Section5Signals:
    """Section 5's exogenous signals as SymPy expressions with this file's numbers: functions of t
    (reference and its derivatives, rho) and of the state (the file's disturbance ``external``, and
    d_s of (5) as the plant sees it, friction included: derivation.plant.plant_d_s); phi is the drawn
    constant."""
    yd: sp.Expr
    yd_dot: sp.Expr
    yd_ddot: sp.Expr
    rho: sp.Expr
    phi: float
    d_s: sp.Expr
    external: sp.Expr


def section5_disturbance(a_sin, a_sgn) -> sp.Expr:
    """Section 5's disturbance (printed 'd_v', read as d_s): a_sin sin(x1) x2 + a_sgn sgn(x1 x2)."""
    return a_sin * sp.sin(S.x1) * S.x2 + a_sgn * sp.sign(S.x1 * S.x2)


def section5_signals(params: Params) -> Section5Signals:
    """y_d = A cos(omega t) differentiated by SymPy; rho(t); d_s = a_sin sin(x1) x2 + a_sgn sgn(x1 x2)."""
    ref, f, dist = params.reference, params.fault, params.disturbance
    yd = ref.amplitude * sp.cos(sp.Float(ref.omega) * S.t)
    rho = f.rho_inf + f.rho_amp * sp.exp(-f.rho_rate * S.t)
    from .plant import plant_d_s
    external = section5_disturbance(dist.a_sin, dist.a_sgn)
    return Section5Signals(yd, sp.diff(yd, S.t), sp.diff(yd, S.t, 2), rho, phi_value(params),
                           plant_d_s(params, external), external)
