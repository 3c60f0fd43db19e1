"""The sampled loop of the firmware step (not in the paper): the (e1, s) error dynamics (8)-(9)
under zero-order hold, the condition under which one sample contracts s without a sign flip, and
the sampled-safe width eps_s of the robust term (20), with Lemma 1 and Theorem 1 re-derived for it.

Definitions shared by every target (derivation, C, simulation):
- b = rho_bar * sup d(x2')/du, rho_bar = max(1, rho_inf, rho_inf + rho_amp): an upper bound of the
  input gain of (7) (rho omega2, omega2 the derived (5)) and of (1)-(4) (rho (omega2 + 2 r c0 c_u c1
  delta^2/J), delta = r theta/l0) over the file's operating range |theta| <= theta_op
  (derivation.input_gain);
- K = gamma0 + g^2/eps, g = G_hat^T w: the slope of -v in s at s = 0 of (18) with (20) of width eps,
  with v_a and G_hat^T w frozen over a sample (the largest slope: sech^2 <= 1);
- robust = "sampled": (20) with eps_s = eps_v + min(2 ts b g^2, eps_w).
checks_sampled.py proves each claim; nothing here is typed twice: every form is derived from
control_law's (8), (9), (18), (20) and lyapunov's (30)-(31).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

from . import symbols as S
from .control_law import TS, eps_sampled, eq8_error_dynamics, eq9_s_dot, eq18_v, eq20_v_r
from .lyapunov import eq30_bound, lemma1_f, lemma1_kappa
from .params import Params
from .scenario import ScenarioValues, theorem1_mu

G_W = sp.Symbol("g", nonnegative=True)                 # |G_hat^T w|, frozen over one sample
B_GAIN = S.input_gain_max   # b = rho_bar*omega2, bound of the input gain
EPS_W = S.eps_w             # cap of the widening (params controller.eps_w)
K_SLOPE = sp.Symbol("K", positive=True)                # slope of -v in s
K_SAMPLE = sp.Symbol("k", positive=True)               # per-sample loop gain ts*rho*omega2*K
G_FACTORS = (1, 10)                                    # g = g_crit * these, in the report's table


# ---------------------------------------------------------------------------------------------
# The (e1, s) error dynamics and their exact zero-order-hold discretization

@dataclass(frozen=True)
class ErrorDynamics:
    """d/dt [e1, s] = A [e1, s] + B v + forcing; forcing holds what does not depend on (e1, s, v)."""
    A: sp.Matrix
    B: sp.Matrix
    forcing: sp.Matrix


def _in_e1_s(expr: sp.Expr) -> sp.Expr:
    """An expression of (8)-(9) written in (e1, s): e2 = s - lambda_s e1 (9), x1 = e1 + x1d (8)."""
    e2 = S.s - S.lambda_s * S.e1
    return sp.expand(expr.subs({S.x2: e2 + S.x2d, S.e2: e2, S.x1: S.e1 + S.x1d}))


def eq8_9_error_dynamics() -> ErrorDynamics:
    """Eqs (8)-(9) in the state (e1, s): e1' from (8), s' from (9) (eq9_s_dot), collected in e1, s, v.

    Result: A = [[-lambda_s, 1], [omega1 - lambda_s^2, lambda_s]], B = [0, rho omega2]^T; the forcing
    omega1 x1d + omega2 phi + d_s - x2d' is state-independent once d_s is frozen over a sample.
    """
    rows = [_in_e1_s(eq8_error_dynamics()[0]), _in_e1_s(eq9_s_dot())]
    A = sp.Matrix([[r.coeff(S.e1), r.coeff(S.s)] for r in rows])
    B = sp.Matrix([r.coeff(S.v) for r in rows])
    forcing = sp.Matrix([sp.expand(r - A[i, 0] * S.e1 - A[i, 1] * S.s - B[i] * S.v) for i, r in enumerate(rows)])
    return ErrorDynamics(A, B, forcing)


@dataclass(frozen=True)
class ZOH:
    """One sample of length ts with v held: x_{k+1} = Phi x_k + Gamma v_k (+ the forcing's share)."""
    Phi: sp.Matrix
    Gamma: sp.Matrix
    q: sp.Expr            # -det(A) = omega1: A^2 = q I


def zoh_discretization(dyn: ErrorDynamics | None = None, ts: sp.Expr = TS) -> ZOH:
    """Exact ZOH of the (e1, s) dynamics: Phi = e^{A ts}, Gamma = int_0^ts e^{A tau} dtau B.

    tr A = 0, so Cayley-Hamilton gives A^2 = q I with q = -det A (= omega1), hence
    e^{A t} = cosh(sqrt(q) t) I + sinh(sqrt(q) t)/sqrt(q) A (real for either sign of q) and
    Gamma = sinh(sqrt(q) ts)/sqrt(q) B + (cosh(sqrt(q) ts) - 1)/q A B.
    """
    dyn = dyn or eq8_9_error_dynamics()
    A, B = dyn.A, dyn.B
    if sp.simplify(A.trace()) != 0:
        raise ValueError(f"tr A = {A.trace()} != 0: the closed form of e^(A ts) does not apply")
    q = sp.simplify(-A.det())
    root = sp.sqrt(q)
    c, sh = sp.cosh(root * ts), sp.sinh(root * ts) / root
    return ZOH(c * sp.eye(2) + sh * A, sh * B + (c - 1) / q * A * B, q)


def robust_slope(width: sp.Expr = S.eps_v) -> sp.Expr:
    """K = -dv/ds at s = 0 of (18) with (20) of the given width, v_a and g = G_hat^T w frozen:
    gamma0 + g^2/width."""
    v = eq18_v(S.s, S.v_a, eq20_v_r(S.s, G_W).subs(S.eps_v, width))
    return sp.simplify(-sp.diff(v, S.s).subs(S.s, 0))


def robust_slope_at(width: sp.Expr = S.eps_v) -> sp.Expr:
    """-dv_r/ds of (20) at any s: (g^2/width) (1 - tanh^2(s g/width)) = (g^2/width) sech^2(.)."""
    return -sp.diff(eq20_v_r(S.s, G_W).subs(S.eps_v, width), S.s)


def closed_sample_map(zoh: ZOH, K: sp.Expr = K_SLOPE) -> sp.Matrix:
    """The closed sample map with v = -K s (+ state-independent terms): M = Phi - Gamma K [0, 1]."""
    return zoh.Phi - zoh.Gamma * K * sp.Matrix([[0, 1]])


@dataclass(frozen=True)
class EigenSeries:
    """Eigenvalues of M to first order in ts at a fixed per-sample gain k = ts rho omega2 K."""
    fast: sp.Expr     # 1 - k + ts lambda_s (1 - k/2)
    slow: sp.Expr     # 1 - ts lambda_s


@lru_cache(maxsize=1)
def sample_map_eigen_series() -> EigenSeries:
    """Series in ts of the exact ZOH map's eigenvalues, K = k/(ts rho omega2) with k held fixed.

    Phi to O(ts^3) and Gamma to O(ts^4) (Gamma K then to O(ts^3)) make M exact to O(ts^2), so the
    eigenvalues' first-order terms are those of the exact map; they come from the characteristic
    polynomial, (tr -+ sqrt(tr^2 - 4 det))/2, the minus branch being 1 - k at ts = 0.
    """
    zoh = zoh_discretization()
    Phi = zoh.Phi.applyfunc(lambda e: sp.series(e, TS, 0, 3).removeO())
    Gamma = zoh.Gamma.applyfunc(lambda e: sp.series(e, TS, 0, 4).removeO())
    M = sp.expand(closed_sample_map(ZOH(Phi, Gamma, zoh.q), K_SAMPLE / (TS * S.rho * S.omega2)))
    tr, det = sp.expand(M.trace()), sp.expand(M.det())
    root = sp.sqrt(tr**2 - 4 * det)
    fast, slow = ((tr + sign * root) / 2 for sign in (-1, 1))
    return EigenSeries(*(sp.expand(sp.series(e, TS, 0, 2).removeO()) for e in (fast, slow)))


def exact_fast_eigenvalue_of(lambda_s: float, omega1: float, rho_omega2: float, K: float, ts: float) -> float:
    """The exact ZOH map's fast eigenvalue for numbers (the one nearest 1 - ts rho omega2 K).

    Evaluated in complex arithmetic, so that sqrt(q) of a negative q = omega1 is imaginary and
    cosh, sinh/sqrt(q) come out real, as they are."""
    M = np.array(_sample_map_numeric()(complex(lambda_s), complex(omega1), complex(rho_omega2), complex(K),
                                       complex(ts)), dtype=complex).real
    eig = np.linalg.eigvals(M)
    return float(eig[np.argmin(np.abs(eig - (1 - ts * rho_omega2 * K)))].real)


@lru_cache(maxsize=1)
def _sample_map_numeric():
    rho_omega2 = sp.Symbol("rho_omega2")
    M = closed_sample_map(zoh_discretization()).subs(S.rho, rho_omega2 / S.omega2)
    return sp.lambdify((S.lambda_s, S.omega1, rho_omega2, K_SLOPE, TS), M, "numpy")


def leading_fast_eigenvalue() -> sp.Expr:
    """The fast eigenvalue's leading order (its ts^0 term at fixed k), with k = ts rho omega2 K
    put back: 1 - ts rho omega2 K."""
    lead = sample_map_eigen_series().fast.coeff(TS, 0)
    return sp.expand(lead.subs(K_SAMPLE, TS * S.rho * S.omega2 * K_SLOPE))


# ---------------------------------------------------------------------------------------------
# The sample-rate condition and its boundary

@lru_cache(maxsize=None)
def sample_condition_lhs(width: sp.Expr = S.eps_v) -> sp.Expr:
    """ts b (gamma0 + g^2/width): one minus the leading fast eigenvalue at rho omega2 = b; the
    condition for every rho in [rho_min, rho_bar] is this <= 1."""
    at_bar = leading_fast_eigenvalue().subs(S.rho, B_GAIN / S.omega2)
    return sp.expand(1 - at_bar).subs(K_SLOPE, robust_slope(width))


def _root(eq: sp.Eq, x: sp.Symbol) -> sp.Expr:
    """The one root in x of an equation that is linear in x, or the non-negative one of a pair +-r
    (g and the widths are >= 0)."""
    roots = sp.solve(eq, x)
    if len(roots) == 2:
        roots = [r for r in roots if not r.could_extract_minus_sign()]
    if len(roots) != 1:
        raise ValueError(f"{eq} in {x}: expected one non-negative root, got {roots}")
    return sp.simplify(roots[0])


def _solve_boundary(x: sp.Symbol, width: sp.Expr = S.eps_v) -> sp.Expr:
    """The root in x of the boundary ts b (gamma0 + g^2/width) = 1."""
    return _root(sp.Eq(sample_condition_lhs(width), 1), x)


@lru_cache(maxsize=None)
def g_crit_sustained(width: sp.Expr = S.eps_v) -> sp.Expr:
    """The |G_hat^T w| at which the per-sample loop gain reaches k = 2 (sustained alternation of the
    frozen scalar map s+ = (1 - k) s): sqrt(width (2/(ts b) - gamma0))."""
    return _root(sp.Eq(sample_condition_lhs(width), 2), G_W)


@lru_cache(maxsize=None)
def ts_max() -> sp.Expr:
    """Largest ts for a bound g on |G_hat^T w|: 1/(b (gamma0 + g^2/eps_v))."""
    return _solve_boundary(TS)


@lru_cache(maxsize=None)
def eps_v_min() -> sp.Expr:
    """Smallest eps_v for a bound g: g^2/(1/(ts b) - gamma0), defined when ts b gamma0 < 1."""
    return _solve_boundary(S.eps_v)


@lru_cache(maxsize=None)
def g_crit() -> sp.Expr:
    """Largest |G_hat^T w| the file's ts and eps_v tolerate: sqrt(eps_v (1/(ts b) - gamma0))."""
    return _solve_boundary(G_W)


def eps_s() -> sp.Expr:
    """robust = "sampled": the width eps_s = eps_v + min(2 ts b g^2, eps_w) of (20), as the step uses it."""
    return eps_sampled(G_W, TS)


def eps_s_uncapped() -> sp.Expr:
    """eps_s while 2 ts b g^2 <= eps_w: eps_v + 2 ts b g^2."""
    return S.eps_v + 2 * TS * B_GAIN * G_W**2


@lru_cache(maxsize=None)
def g_cap() -> sp.Expr:
    """The g at which the widening reaches its cap: 2 ts b g^2 = eps_w."""
    return _root(sp.Eq(2 * TS * B_GAIN * G_W**2, EPS_W), G_W)


@lru_cache(maxsize=None)
def g_crit_sampled() -> tuple[sp.Expr, sp.Expr]:
    """Largest g for which the sampled variant keeps ts b (gamma0 + g^2/eps_s) <= 1, per branch:
    (capped: width eps_v + eps_w; uncapped: width eps_v + 2 ts b g^2, only when ts b gamma0 > 1/2)."""
    return _solve_boundary(G_W, S.eps_v + EPS_W), _solve_boundary(G_W, eps_s_uncapped())


# ---------------------------------------------------------------------------------------------
# Lemma 1 and Theorem 1 with the width eps_s

def lemma1_any_width(a: sp.Expr, width: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """Lemma 1 for a width > 0: (|a| - a tanh(a/width), width * f(a/width)), f = lemma1_f, whose
    maximum kappa = W(1/e) does not depend on the width."""
    return sp.Abs(a) - a * sp.tanh(a / width), width * lemma1_f(a / width)


def eq30_bound_sampled() -> sp.Expr:
    """Eq (30) for robust = "sampled": kappa eps_s <= kappa (eps_v + eps_w) in place of kappa eps_v."""
    return eq30_bound().subs(S.eps_v, S.eps_v + EPS_W)


def theorem1_sampled(values: ScenarioValues, params: Params, regressor: str) -> tuple[float, float]:
    """Eq (31)'s mu2 and the bound (23) sqrt(2 eta mu2_s/mu1) for the continuous-time law with width
    eps_s, at the cap's worst case lim sup(eps_s - eps_v) = eps_w (mu1 unchanged)."""
    return theorem1_sampled_tight(values, params, regressor, params.controller.eps_w)


def theorem1_sampled_tight(values: ScenarioValues, params: Params, regressor: str, widening: float) -> tuple[float, float]:
    """The tight form for the continuous-time law with width eps_s: V2' <= -mu1 V2 + mu2 + kappa (eps_s - eps_v)
    gives lim sup V2 <= (mu2 + kappa L)/mu1, L = lim sup(eps_s - eps_v) = ``widening`` (V rad/s, taken
    along a run, or eps_w as the worst case); returns (mu2 + kappa L, sqrt(2 eta (mu2 + kappa L)/mu1))."""
    b = values.bounds[regressor]
    gains = dataclasses.replace(params.gains, eps_v=params.gains.eps_v + widening)
    mu1, mu2 = (float(m) for m in theorem1_mu(values.eta, gains, b.p, b.G, float(lemma1_kappa())))
    return mu2, math.sqrt(2 * values.eta * mu2 / mu1)


def comparison_tail() -> sp.Expr:
    """The comparison lemma's weight of an offset held from T on: int_T^t e^(-mu1 (t - tau)) dtau as
    t -> oo (SymPy): 1/mu1, so lim sup V2 <= (mu2 + kappa lim sup(eps_s - eps_v))/mu1."""
    tau, t, T, mu1 = sp.symbols("tau t T mu_1", positive=True)
    return sp.limit(sp.integrate(sp.exp(-mu1 * (t - tau)), (tau, T, t)), t, sp.oo)


# ---------------------------------------------------------------------------------------------
# Numbers for a params file

def input_gain_bound(params: Params) -> tuple[float, float]:
    """(rho_bar, b): rho_bar = max(1, rho_inf, rho_inf + rho_amp) bounds the file's rho(t) and the
    campaign's profiles (<= 1); b = rho_bar sup d(x2')/du, the nonlinear (1)-(4)'s input gain
    omega2 + 2 r c0 c_u c1 delta^2/J over the operating range |theta| <= theta_op
    (derivation.input_gain.input_gain_bound_of, the one place it is computed)."""
    from .input_gain import input_gain_bound_of
    rho_bar, b, _ = input_gain_bound_of(params)
    return rho_bar, b


def _num(expr: sp.Expr, **values: float) -> float:
    names = {"ts": TS, "b": B_GAIN, "g": G_W, "eps_v": S.eps_v, "eps_w": EPS_W, "gamma0": S.gamma0}
    return float(expr.subs({names[k]: v for k, v in values.items()}))


def ts_max_of(b: float, gamma0: float, eps_v: float, g: float) -> float:
    """ts_max() evaluated."""
    return _num(ts_max(), b=b, gamma0=gamma0, eps_v=eps_v, g=g)


def eps_v_min_of(ts: float, b: float, gamma0: float, g: float) -> float | None:
    """eps_v_min() evaluated; None when ts b gamma0 >= 1 (no eps_v satisfies the condition)."""
    return _num(eps_v_min(), ts=ts, b=b, gamma0=gamma0, g=g) if ts * b * gamma0 < 1 else None


def g_crit_of(ts: float, b: float, gamma0: float, eps_v: float) -> float | None:
    """g_crit() evaluated; None when ts b gamma0 > 1 (the condition fails even at g = 0)."""
    return _num(g_crit(), ts=ts, b=b, gamma0=gamma0, eps_v=eps_v) if ts * b * gamma0 <= 1 else None


def g_crit_sampled_of(ts: float, b: float, gamma0: float, eps_v: float, eps_w: float) -> float | None:
    """The sampled variant's tolerated |G_hat^T w|: the loop gain ts b g^2/eps_s grows with g through
    both branches, so the capped branch's root applies when the margin 1 - ts b gamma0 is at least
    its value at the cap, (eps_w/2)/(eps_v + eps_w), the uncapped one otherwise; None if ts b gamma0 > 1."""
    if ts * b * gamma0 > 1:
        return None
    capped, uncapped = g_crit_sampled()
    at_cap = (eps_w / 2) / (eps_v + eps_w)
    branch = capped if 1 - ts * b * gamma0 >= at_cap else uncapped
    return _num(branch, ts=ts, b=b, gamma0=gamma0, eps_v=eps_v, eps_w=eps_w)


@lru_cache(maxsize=2)
def loop_gain_numeric(robust: str = "paper"):
    """The per-sample loop gain ts rho omega2 K (one minus the leading fast eigenvalue; > 1: the
    sample flips the sign of s), K = robust_slope of eps_v ("paper") or eps_s ("sampled"), as a numpy
    function of (ts, rho, omega2, gamma0, g, eps_v, b, eps_w)."""
    width = eps_s() if robust == "sampled" else S.eps_v
    gain = sp.expand(1 - leading_fast_eigenvalue()).subs(K_SLOPE, robust_slope(width))
    return sp.lambdify((TS, S.rho, S.omega2, S.gamma0, G_W, S.eps_v, B_GAIN, EPS_W), gain, "numpy")


@dataclass(frozen=True)
class SampledLoop:
    """The sampled-loop numbers of one params file (report.json values["sampled_loop"])."""
    rho_bar: float
    b: float
    ts: float
    gamma0: float
    eps_v: float
    eps_w: float
    robust: str
    ts_b_gamma0: float
    sampled_condition_holds: bool            # ts b gamma0 <= 1/2
    g_crit: float | None
    g_crit_sustained: float | None           # |G_hat^T w| at k = 2 (robust = "paper"): sustained alternation above
    g_cap: float
    g_crit_sampled: float | None
    at_g: tuple[dict, ...]                   # g = g_crit * G_FACTORS: ts_max, eps_v_min
    bounds: dict                             # regressor -> mu2, s_bound, mu2_sampled, s_bound_sampled
    null_reasons: dict

    def as_dict(self) -> dict:
        """JSON-safe: a non-finite number becomes None, with its reason in null_reasons."""
        reasons = dict(self.null_reasons)

        def clean(x, key):
            if isinstance(x, dict):
                return {k: clean(v, k) for k, v in x.items()}
            if isinstance(x, (list, tuple)):
                return [clean(v, key) for v in x]
            if isinstance(x, float) and not math.isfinite(x):
                reasons.setdefault(key, f"{x} is not a finite number for this file")
                return None
            return x
        out = clean({k: v for k, v in dataclasses.asdict(self).items() if k != "null_reasons"}, "")
        return out | {"null_reasons": reasons}


def sampled_loop_values(params: Params, values: ScenarioValues) -> SampledLoop:
    """Evaluate the condition, its boundary and the sampled variant's Theorem 1 for a params file."""
    g, c = params.gains, params.controller
    ts = params.simulation.ts
    rho_bar, b = input_gain_bound(params)
    tbg = ts * b * g.gamma0
    reasons = {}
    gc = g_crit_of(ts, b, g.gamma0, g.eps_v)
    gcs = g_crit_sampled_of(ts, b, g.gamma0, g.eps_v, c.eps_w)
    rows = []
    if gc is None:
        reasons["g_crit"] = reasons["g_crit_sampled"] = (
            f"ts b gamma0 = {tbg:.6g} > 1: one sample flips the sign of s even at G_hat^T w = 0")
        reasons["at_g"] = "no g_crit to scale"
    else:
        for factor in G_FACTORS:
            gv = gc * factor
            evm = eps_v_min_of(ts, b, g.gamma0, gv)
            if evm is None:
                reasons["eps_v_min"] = f"ts b gamma0 = {tbg:.6g} >= 1: no eps_v satisfies the condition"
            rows.append({"g_over_g_crit": factor, "g": gv, "ts_max": ts_max_of(b, g.gamma0, g.eps_v, gv),
                         "eps_v_min": evm})
    bounds = {}
    for reg, bd in sorted(values.bounds.items()):
        mu2_s, sb_s = theorem1_sampled(values, params, reg)
        bounds[reg] = {"mu2": bd.mu2, "s_bound": bd.s_bound, "mu2_sampled": mu2_s, "s_bound_sampled": sb_s}
    gc2 = _num(g_crit_sustained(), ts=ts, b=b, gamma0=g.gamma0, eps_v=g.eps_v) if tbg <= 2 else None
    if gc2 is None:
        reasons["g_crit_sustained"] = f"ts b gamma0 = {tbg:.6g} > 2: the feedback alone sustains the alternation"
    return SampledLoop(rho_bar, b, ts, g.gamma0, g.eps_v, c.eps_w, c.robust, tbg, tbg <= 0.5, gc, gc2,
                       _num(g_cap(), ts=ts, b=b, eps_w=c.eps_w), gcs, tuple(rows), bounds, reasons)
