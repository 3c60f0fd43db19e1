"""Theorem 1's tightest bound (23) that the proof supports, for a params file.

The bound lim sup |s| <= sqrt(2 eta mu2/mu1) rests on two choices the proof leaves open:

1. The coefficients lambda of (14). For Section 5's disturbance the bracket of (13) is at most
   C + k n + a |sin x1||x2|, n = ||x|| (Euclidean), with C = lambda0 and a = lambda1 of the derived
   values (derivation.scenario) and k = (b_v/J)/eta in a reading of 'd_v' that adds -(b_v/J) x2 to d_s
   (k = 0 in the toolkit's reading). The derived bound bounds |sin x1| <= 1: lambda = (C, k + a, 0).
   Also |sin x1||x2| <= |x1||x2| <= n^2/2, so the term is <= E(n) = a min(n, n^2/2), and any
   lambda0 + lambda1 n + lambda2 n^2 >= C + k n + E(n) for all n >= 0 is a valid (14). The bound
   depends on lambda only through |G|^2 = lambda0^2 + lambda1^2 + lambda2^2 + beta^2, so the best
   lambda is the least-norm polynomial above that envelope: a semi-infinite QP, solved exactly here
   (cutting planes on n; each finite QP by enumerating its active sets, KKT multipliers >= 0).
2. Young's weights in (28)-(29): h x~^T x <= (h c/2)|x~|^2 + (h/(2c))|x|^2 for every c > 0 (the
   paper takes c = 1), so V2' <= -mu1(c) V2 + mu2(c) with mu1 = min(2 eta gamma0, (2 - c1) h1 gamma1,
   (2 - c2) h2 gamma2), mu2 = kappa eps_v + h1|p|^2/(2 c1) + h2|G|^2/(2 c2). For a target rate m the
   largest admissible weights are c_i = 2 - m/(h_i gamma_i), and F(m) = mu2/m is convex in m, so
   the best m is the root of F'(m) in (0, min(2 eta gamma0, 2 h_i gamma_i)), or 2 eta gamma0.

Every step is an identity SymPy verifies (envelope_identities, young_identity,
weighted_reduces_to_derived) or a number checked with its margin (coverage_margin, the KKT
multipliers, bracket_excess: the bracket sampled against the result). The
paper's own choices (lambda2 = 0 with |sin| <= 1, c = 1) are feasible, so the result is never above
the derived bound; lambda0 >= C is forced (n -> 0+), which gives a floor no lambda can beat.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from . import symbols as S
from .lyapunov import G_vec, dot, eq30_bound, kappa as KAPPA_SYM, p_vec
from .params import Params
from .scenario import ScenarioValues

TOL = 1e-12      # feasibility and multiplier tolerance of the QP
MAX_CUTS = 60    # cutting-plane iterations (the paper's envelopes need 1 or 2)


# ---------------------------------------------------------------------------------------------
# Step 1: the envelope of the sin term, and the least-norm lambda above it

def envelope_identities() -> dict[str, bool]:
    """The identities behind |sin x1||x2| <= min(n, n^2/2), n^2 = x1^2 + x2^2, each checked by SymPy.

    - sin_le_x: x - sin x vanishes at 0 and has derivative 1 - cos x = 2 sin^2(x/2) >= 0, so
      |sin x| <= |x| (odd symmetry);
    - am_gm: n^2 - 2|x1||x2| = (|x1| - |x2|)^2 >= 0;
    - x2_le_n: n^2 - x2^2 = x1^2 >= 0 (with |sin x1| <= 1 the term is also <= n).
    """
    x = sp.Symbol("x", real=True)
    a, b = sp.symbols("a b", nonnegative=True)          # |x1|, |x2|
    x1, x2 = sp.symbols("x_1 x_2", real=True)
    return {
        "sin_le_x": (sp.simplify((x - sp.sin(x)).subs(x, 0)) == 0
                     and sp.simplify(sp.diff(x - sp.sin(x), x) - 2 * sp.sin(x / 2) ** 2) == 0),
        "am_gm": sp.expand(a**2 + b**2 - 2 * a * b - (a - b) ** 2) == 0,
        "x2_le_n": sp.expand(x1**2 + x2**2 - x2**2 - x1**2) == 0,
    }


def envelope(n: np.ndarray | float, C: float, k: float, a: float):
    """E(n) = C + k n + a min(n, n^2/2): the bound of the bracket of (14) at ||x|| = n > 0."""
    n = np.asarray(n, dtype=float)
    return C + k * n + a * np.minimum(n, n * n / 2)


def coverage_margin(lam, C: float, k: float, a: float) -> tuple[float, float]:
    """min over n > 0 of lambda0 + lambda1 n + lambda2 n^2 - E(n), exactly, and where it is attained.

    On [0, 2] the difference is the quadratic (lambda2 - a/2) n^2 + (lambda1 - k) n + (lambda0 - C),
    on [2, oo) it is lambda2 n^2 + (lambda1 - k - a) n + (lambda0 - C): each minimum is at an end
    point or at the vertex (a line or an upward parabola on [2, oo) needs lambda2 >= 0, which holds).
    """
    l0, l1, l2 = lam
    best = (math.inf, 0.0)
    for lo, hi, q2, q1 in ((0.0, 2.0, l2 - a / 2, l1 - k), (2.0, math.inf, l2, l1 - k - a)):
        cands = [lo] + ([hi] if math.isfinite(hi) else [])
        if q2 > 0:
            vert = -q1 / (2 * q2)
            if lo < vert < hi:
                cands.append(vert)
        elif not math.isfinite(hi) and (q2 < 0 or q1 < 0):
            return -math.inf, math.inf
        for n in cands:
            best = min(best, (q2 * n * n + q1 * n + (l0 - C), n))
    return best


def _qp_least_norm(points: list[float], C: float, k: float, a: float):
    """min |lambda|^2 s.t. lambda0 + lambda1 n + lambda2 n^2 >= E(n) at the given n (n = 0 stands
    for n -> 0+, i.e. lambda0 >= C) and lambda >= 0, by enumerating active sets of at most three
    constraints. Returns (lambda, active rows, multipliers) of the KKT point."""
    rows = [np.array([1.0, n, n * n]) for n in points] + [np.eye(3)[i] for i in range(3)]
    rhs = [float(envelope(n, C, k, a)) if n > 0 else C for n in points] + [0.0, 0.0, 0.0]
    best = None
    for size in range(0, 4):
        for act in itertools.combinations(range(len(rows)), size):
            A = np.array([rows[i] for i in act]).reshape(size, 3)
            b = np.array([rhs[i] for i in act])
            if size:
                gram = A @ A.T
                if np.linalg.cond(gram) > 1e12:             # dependent rows (nearby cut points): not a vertex
                    continue
                mult = np.linalg.solve(gram, b)             # lambda = A^T mult minimizes |lambda|^2 on A lambda = b
                lam = A.T @ mult
            else:
                mult, lam = np.zeros(0), np.zeros(3)
            # KKT of min |lambda|^2/2: lambda = sum mult_i row_i, mult >= 0, feasible
            if np.any(mult < -TOL) or any(r @ lam < h - 1e-10 for r, h in zip(rows, rhs)):
                continue
            val = float(lam @ lam)
            if best is None or val < best[0] - 1e-15:
                best = (val, lam, act, mult)
    _, lam, act, mult = best
    return tuple(float(x) for x in lam), act, mult


@dataclass(frozen=True)
class Lambdas:
    """The least-norm lambda of (14) above C + k n + a min(n, n^2/2), with its certificate."""
    lam: tuple[float, float, float]
    points: tuple[float, ...]      # the n of the finite QP whose optimum it is (0 stands for n -> 0+)
    multipliers: tuple[float, ...]  # its KKT multipliers (all >= 0)
    margin: float                   # min over n > 0 of the polynomial minus the envelope (>= -1e-10)
    optimal: bool                   # the finite QP's optimum is feasible for every n: optimal overall


def optimal_lambdas(C: float, k: float, a: float) -> Lambdas:
    """Cutting planes: solve the QP on finitely many n, add the n where coverage fails most, repeat.

    The finite QP relaxes the semi-infinite one, so its optimum, once it covers every n, is optimal.
    If the iterations run out, lambda0 is raised by the remaining deficit: valid, not proved optimal.
    """
    points = [0.0, 2.0]
    for _ in range(MAX_CUTS):
        lam, act, mult = _qp_least_norm(points, C, k, a)
        margin, where = coverage_margin(lam, C, k, a)
        if margin >= -1e-10:
            return Lambdas(lam, tuple(points), tuple(float(m) for m in mult), margin, True)
        if not math.isfinite(where):
            where = 2.0 * max(points) + 1.0
        if min(abs(where - q) for q in points) < 1e-9:     # the cut is already there: only rounding is left
            break
        points.append(float(where))
    lam = (lam[0] - min(margin, 0.0), lam[1], lam[2])
    return Lambdas(lam, tuple(points), tuple(float(m) for m in mult), coverage_margin(lam, C, k, a)[0], False)


# ---------------------------------------------------------------------------------------------
# Step 2: Young's weights of (28)-(29)

def young_identity() -> bool:
    """(h c/2)|x~|^2 + (h/(2c))|x|^2 - h x~^T x = (h/2)|sqrt(c) x~ - x/sqrt(c)|^2, in components (SymPy)."""
    c, h = sp.symbols("c h", positive=True)
    xt = sp.Matrix(sp.symbols("xt_1:5", real=True))
    x = sp.Matrix(sp.symbols("x_1:5", real=True))
    lhs = h * c / 2 * dot(xt, xt) + h / (2 * c) * dot(x, x) - h * dot(xt, x)
    d = sp.sqrt(c) * xt - x / sp.sqrt(c)
    return sp.simplify(sp.expand(lhs - h / 2 * dot(d, d))) == 0


def eq30_weighted() -> sp.Expr:
    """(30) with Young's weights c1, c2 in (28)-(29): at c1 = c2 = 1 it is the derived (30)."""
    c1, c2 = sp.symbols("c_1 c_2", positive=True)
    pt, Gt = p_vec - S.p_hat, G_vec - S.g_hat
    return (-2 * S.eta * S.gamma0 * S.s**2 / (2 * S.eta)
            - (2 - c1) * S.h1 * S.gamma1 * dot(pt, pt) / (2 * S.gamma1)
            - (2 - c2) * S.h2 * S.gamma2 * dot(Gt, Gt) / (2 * S.gamma2) + KAPPA_SYM * S.eps_v
            + S.h1 / (2 * c1) * dot(p_vec, p_vec) + S.h2 / (2 * c2) * dot(G_vec, G_vec))


def weighted_reduces_to_derived() -> bool:
    """SymPy: eq30_weighted at c1 = c2 = 1 minus the derived (30) (lyapunov.eq30_bound) is 0."""
    c1, c2 = sp.symbols("c_1 c_2", positive=True)
    return sp.simplify(sp.expand(eq30_weighted().subs({c1: 1, c2: 1}) - eq30_bound(printed=False))) == 0


@dataclass(frozen=True)
class Weights:
    """The best Young weights for given |p|^2, |G|^2: rate m = mu1, weights c, mu2 and F = mu2/mu1."""
    m: float
    c: tuple[float, float]
    mu2: float
    F: float
    stationary: bool     # m is the root of F'(m) (else the cap 2 eta gamma0)


def best_weights(K: float, P: float, Q: float, r1: float, r2: float, cap: float) -> Weights:
    """Minimize F(m) = (K + P/(2 - m/r1) + Q/(2 - m/r2))/m over 0 < m <= cap, m < 2 r1, 2 r2.

    K = kappa eps_v, P = h1|p|^2/2, Q = h2|G|^2/2, r_i = h_i gamma_i, cap = 2 eta gamma0. F is convex
    there (K/m and r/(m(2r - m)) are), and F -> oo at m -> 0+ and m -> 2 r_i, so the minimum is the
    one root of F' inside, found by SymPy on F's numerator polynomial, or the cap if F' < 0 up to it.
    """
    m = sp.Symbol("m", positive=True)
    K_, P_, Q_, r1_, r2_ = (sp.Float(x, 30) for x in (K, P, Q, r1, r2))
    F = (K_ + P_ / (2 - m / r1_) + Q_ / (2 - m / r2_)) / m
    num = sp.numer(sp.together(sp.diff(F, m)))
    hi = min(2 * r1, 2 * r2)
    roots = [float(sp.re(z)) for z in sp.Poly(sp.expand(num), m).nroots(n=30)
             if abs(sp.im(z)) < 1e-20 and 0 < float(sp.re(z)) < hi]
    f = sp.lambdify(m, F)
    inside = [z for z in roots if z <= cap]
    m_best, stationary = (min(inside, key=f), True) if inside else (min(cap, hi * (1 - 1e-9)), False)
    c = (2 - m_best / r1, 2 - m_best / r2)
    mu2 = K + P / c[0] + Q / c[1]
    return Weights(m_best, c, mu2, mu2 / m_best, stationary)


# ---------------------------------------------------------------------------------------------
# The bound for a params file

@dataclass(frozen=True)
class Tight:
    """Theorem 1's bound (23) under successive tightenings, for one regressor and one reading of d_s."""
    regressor: str
    k: float                        # (b_v/J)/eta of the reading (0: the toolkit's)
    C: float
    a: float
    linear: float                   # lambda = (C, k + a, 0), c = 1: the toolkit's derived bound in this reading
    quadratic: float                # lambda = (C, k, a/2) (|sin x1 x2| <= n^2/2), c = 1
    lambdas: Lambdas                # the least-norm lambda
    best_lambda: float              # with it, c = 1
    weights: Weights                # the best Young weights with it
    tight: float                    # both: the tightest bound
    floor: float                    # lambda1 = lambda2 = 0 (not a valid (14)): no lambda choice goes below
    mu1: float
    mu2: float

    def as_dict(self) -> dict:
        """The numbers for a report's values (e.g. report.json): the tight bound beside the chain's steps."""
        return {"regressor": self.regressor, "s_bound_tight": self.tight, "s_bound_linear": self.linear,
                "s_bound_quadratic": self.quadratic, "s_bound_best_lambda": self.best_lambda,
                "s_bound_floor": self.floor, "lambdas": list(self.lambdas.lam), "young_c": list(self.weights.c),
                "mu1": self.mu1, "mu2": self.mu2}


def _bound(eta: float, F: float) -> float:
    return math.sqrt(2 * eta * F)


def tight_bound(params: Params, values: ScenarioValues, regressor: str | None = None, k: float = 0.0,
                C: float | None = None, p: tuple[float, ...] | None = None) -> Tight:
    """The chain linear -> quadratic -> least-norm lambda -> + Young weights for the file's numbers.

    ``k`` adds a linear term k ||x|| to the bracket (the b_v reading: k = (b_v/J)/eta); ``C`` and ``p``
    replace lambda0's floor and the true p (the variant that moves a constant phi into p3); beta and
    the gains are the file's.
    """
    regressor = regressor or params.controller.regressor
    b = values.bounds[regressor]
    g = params.gains
    eta, beta = values.eta, values.beta
    C = b.G[0] if C is None else C
    a = b.G[1]
    K = values.kappa * g.eps_v
    P = g.h1 / 2 * sum(x * x for x in (b.p if p is None else p))
    r1, r2, cap = g.h1 * g.gamma1, g.h2 * g.gamma2, 2 * eta * g.gamma0
    mu1_paper = min(cap, r1, r2)

    def at_c1(lam) -> float:
        return _bound(eta, (K + P + g.h2 / 2 * (sum(x * x for x in lam) + beta**2)) / mu1_paper)

    lams = optimal_lambdas(C, k, a)
    Q = g.h2 / 2 * (sum(x * x for x in lams.lam) + beta**2)
    w = best_weights(K, P, Q, r1, r2, cap)
    floor_w = best_weights(K, P, g.h2 / 2 * (C * C + beta**2), r1, r2, cap)
    return Tight(regressor, k, C, a, at_c1((C, k + a, 0.0)), at_c1((C, k, a / 2)), lams, at_c1(lams.lam), w,
                 _bound(eta, w.F), _bound(eta, floor_w.F), w.m, w.mu2)


def bracket_excess(params: Params, values: ScenarioValues, lam, regressor: str, k: float = 0.0,
                   phi_scale: float = 1.0, samples: int = 200_000, seed: int = 20261213) -> float:
    """Numeric spot check of (14) with ``lam``: max over sampled states, phi and reference phases of
    |phi/rho_min + d_s/eta (+ reference term)| - (lambda0 + lambda1 n + lambda2 n^2); <= 0 when valid.
    d_s is the file's disturbance, plus -(b_v/J) x2 scaled so that its bound is k ||x|| (k > 0);
    phi_scale = 0 drops phi (the variant with phi in p)."""
    rng = np.random.default_rng(seed)
    f, dist, ref = params.fault, params.disturbance, params.reference
    x = np.concatenate([rng.uniform(-20, 20, (samples, 2)),
                        rng.standard_normal((samples, 2)) * 10.0 ** rng.uniform(-4, 1, (samples, 1))])
    phi = phi_scale * rng.choice([f.phi_min, f.phi_max], len(x))
    d_s = dist.a_sin * np.sin(x[:, 0]) * x[:, 1] + dist.a_sgn * np.sign(x[:, 0] * x[:, 1]) - k * values.eta * x[:, 1]
    extra = 0.0
    if regressor == "paper":
        extra = ref.amplitude * ref.omega**2 * np.cos(rng.uniform(0, 2 * math.pi, len(x))) / values.eta
    n = np.hypot(x[:, 0], x[:, 1])
    lhs = np.abs(phi / f.rho_min + d_s / values.eta + extra)
    return float(np.max(lhs - (lam[0] + lam[1] * n + lam[2] * n * n)))
