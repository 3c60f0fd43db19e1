"""Eqs (13)-(17), (24)-(31), Lemma 1 and Theorem 1: every step of the paper's stability proof.

Each function returns the derived object; checks.py compares it with what the paper prints.
Vectors p, G and their estimates are written out in components so that every identity is a
plain polynomial identity SymPy can decide.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from . import symbols as S
from .control_law import eq9_s_dot, eq13_regressor

# ---------------------------------------------------------------------------------------------
# Lemma 1 / eq (25):  0 <= |a| - a*tanh(a/eps) <= kappa*eps  for all real a and eps > 0

KAPPA_PRINTED = sp.Rational(2785, 10000)


def lemma1_kappa() -> sp.Expr:
    """Lemma 1: kappa = max_x x*(1 - tanh x) = W(1/e), the principal Lambert W at 1/e (closed form).

    Derivation: d/dx [x(1 - tanh x)] = 0  <=>  x(1 + tanh x) = 1  <=>  (2x - 1) e^(2x - 1) = 1/e
    <=>  2x - 1 = W(1/e); at that x, x(1 - tanh x) = x(2 - 1/x) = 2x - 1 = W(1/e).
    """
    return sp.LambertW(sp.exp(-1))


def lemma1_argmax() -> sp.Expr:
    """Lemma 1: the maximizer x* = (1 + W(1/e))/2 of x*(1 - tanh x) on x > 0."""
    return (1 + lemma1_kappa()) / 2


def lemma1_f(x: sp.Expr, robust=sp.tanh) -> sp.Expr:
    """Lemma 1 with a = eps*x: (|a| - a*tanh(a/eps))/eps = |x| - x*tanh(x)."""
    return sp.Abs(x) - x * robust(x)


W_SYMBOL = sp.Symbol("W", positive=True)   # stands for W(1/e); its definition is W*e^(W+1) = 1


def lemma1_at_argmax(expr: sp.Expr, x: sp.Symbol) -> sp.Expr:
    """Evaluate an expression in x and tanh(x) at x* = (1 + W)/2, exactly.

    From W*e^(W+1) = 1: e^(2x*) = e^(1+W) = 1/W, so tanh(x*) = (1/W - 1)/(1/W + 1) = (1 - W)/(1 + W).
    The result is a rational function of the symbol W, simplified.
    """
    W = W_SYMBOL
    tau = sp.Symbol("tau")
    out = expr.subs(sp.tanh(x), tau).subs(tau, (1 - W) / (1 + W)).subs(x, (1 + W) / 2)
    return sp.simplify(out)


# ---------------------------------------------------------------------------------------------
# Eq (13): V1 = s^2/(2 eta), eta = rho_min*omega2, and V1_dot = s p^T phi + s(...) + rho/rho_min s v

def eq13_V1() -> sp.Expr:
    """Eq (13): V1 = s^2/(2*eta)."""
    return S.s**2 / (2 * S.eta)


def eq13_V1_dot() -> sp.Expr:
    """Eq (13): V1_dot = s*s_dot/eta, with s_dot from (9) and eta = rho_min*omega2 (in omega2)."""
    return sp.expand(S.s * eq9_s_dot() / (S.rho_min * S.omega2))


def eq13_uncertain_term() -> sp.Expr:
    """Eq (13): the lumped uncertainty phi/rho_min + d_s/eta of V1_dot (the bracket bounded in (14))."""
    return S.phi / S.rho_min + S.d_s / S.eta


def eq13_p(regressor: str = "paper") -> tuple[sp.Matrix, sp.Expr]:
    """Eq (13): derive p from V1_dot = s p^T phi + s(phi/rho_min + d_s/eta) + (rho/rho_min) s v.

    Returns (p, residual): residual is what of V1_dot/s the regressor cannot express (0 if exact).
    """
    to_eta = {S.omega2: S.eta / S.rho_min}
    known = S.s * eq13_uncertain_term() + S.rho / S.rho_min * S.s * S.v
    rest = sp.expand(sp.expand(eq13_V1_dot().subs(to_eta)) - sp.expand(known)) / S.s
    rest = sp.expand(rest)
    phi = eq13_regressor(regressor)
    basis = {"paper": (S.e2, S.x1, None), "reference": (S.e2, S.x1, S.x2d_dot)}[regressor]
    coeffs = []
    remaining = rest
    for b in basis[:2]:
        c = remaining.coeff(b)
        coeffs.append(c)
        remaining = sp.expand(remaining - c * b)
    if basis[2] is None:
        coeffs.append(remaining)       # the '1' entry takes whatever is left
        remaining = sp.Integer(0)
    else:
        c = remaining.coeff(basis[2])
        coeffs.append(c)
        remaining = sp.expand(remaining - c * basis[2])
    p = sp.Matrix(coeffs)
    phi_in_e2 = phi.subs(S.x2, S.e2 + S.x2d)
    return p, sp.simplify(rest - (p.T * phi_in_e2)[0])


def eq13_p_printed() -> sp.Matrix:
    """Eq (13) as printed: p = [lambda_s/eta, -omega1/eta, -x2d_dot/eta]."""
    return sp.Matrix([S.lambda_s / S.eta, -S.omega1 / S.eta, -S.x2d_dot / S.eta])


# ---------------------------------------------------------------------------------------------
# Eq (16)-(17): splitting the faulty input gain rho/rho_min

def eq16_split() -> tuple[sp.Expr, sp.Expr]:
    """Eq (16), first line: (rho/rho_min) s (v_a + v_r) against its printed split."""
    lhs = S.rho / S.rho_min * S.s * (S.v_a + S.v_r)
    printed = S.s * S.v_a + S.rho / S.rho_min * S.s * S.v_r + (S.rho - S.rho_min) / S.rho_min * S.s * S.v_a
    return lhs, printed


def eq17_G_w(x_norm: sp.Expr, v_a_abs: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """Eq (17): G^T w against the right-hand side of (16), G = [lambda0, lambda1, lambda2, beta]."""
    G = sp.Matrix([S.lambda0, S.lambda1, S.lambda2, S.beta])
    w = sp.Matrix([1, x_norm, x_norm**2, v_a_abs])
    return (G.T * w)[0], S.lambda0 + S.lambda1 * x_norm + S.lambda2 * x_norm**2 + S.beta * v_a_abs


# ---------------------------------------------------------------------------------------------
# Eqs (24)-(31) with explicit components

p_vec = sp.Matrix(sp.symbols("p_1:4", real=True))
G_vec = sp.Matrix(sp.symbols(r"\mathcal{G}_1:5", real=True))
phi_vec = sp.Matrix(sp.symbols(r"\varphi_1:4", real=True))
w_vec = sp.Matrix(sp.symbols("w_1:5", real=True))
p_dot_vec = sp.Matrix(sp.symbols(r"\dot{p}_1:4", real=True))
kappa = sp.Symbol("kappa", positive=True)


def dot(a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
    return (a.T * b)[0]


def eq24_lines() -> list[sp.Expr]:
    """Eq (24): its three printed right-hand sides (after the inequality), as functions of s, p~, G~."""
    pt, Gt = p_vec - S.p_hat, G_vec - S.g_hat
    Gw_hat, Gw = dot(S.g_hat, w_vec), dot(G_vec, w_vec)
    robust = S.s * Gw_hat * sp.tanh(S.s * Gw_hat / S.eps_v)
    base = -S.gamma0 * S.s**2 + S.s * dot(pt, phi_vec)
    return [base + sp.Abs(S.s) * Gw - robust,
            base + sp.Abs(S.s) * Gw - sp.Abs(S.s) * Gw_hat + sp.Abs(S.s) * Gw_hat - robust,
            base + sp.Abs(S.s) * dot(Gt, w_vec) + sp.Abs(S.s) * Gw_hat - robust]


def eq26_V1_dot_bound() -> sp.Expr:
    """Eq (26): V1_dot <= -gamma0 s^2 + s p~^T phi + |s| G~^T w + kappa*eps_v."""
    pt, Gt = p_vec - S.p_hat, G_vec - S.g_hat
    return -S.gamma0 * S.s**2 + S.s * dot(pt, phi_vec) + sp.Abs(S.s) * dot(Gt, w_vec) + kappa * S.eps_v


def eq27_V2() -> sp.Expr:
    """V2 = V1 + p~^T p~/(2 gamma1) + G~^T G~/(2 gamma2) (defined between (26) and (27))."""
    pt, Gt = p_vec - S.p_hat, G_vec - S.g_hat
    return eq13_V1() + dot(pt, pt) / (2 * S.gamma1) + dot(Gt, Gt) / (2 * S.gamma2)


def eq27_V2_dot_bound(p_time_varying: bool = False) -> sp.Expr:
    """Eq (27), derived: (26) + d/dt of the estimation terms with p_hat_dot (21), G_hat_dot (22).

    d/dt p~ = p_dot - p_hat_dot; the paper takes p_dot = 0. With p_time_varying the extra term
    p~^T p_dot / gamma1 is kept.
    """
    pt, Gt = p_vec - S.p_hat, G_vec - S.g_hat
    p_hat_dot = S.gamma1 * S.s * phi_vec - S.h1 * S.gamma1 * S.p_hat          # eq (21)
    g_hat_dot = S.gamma2 * sp.Abs(S.s) * w_vec - S.h2 * S.gamma2 * S.g_hat     # eq (22)
    p_dot = p_dot_vec if p_time_varying else sp.zeros(3, 1)
    return sp.expand(eq26_V1_dot_bound() + dot(pt, p_dot - p_hat_dot) / S.gamma1
                     + dot(Gt, -g_hat_dot) / S.gamma2)


def eq27_printed_lines() -> list[sp.Expr]:
    """Eq (27) as printed: its first and second right-hand sides."""
    pt, Gt = p_vec - S.p_hat, G_vec - S.g_hat
    first = (eq26_V1_dot_bound()
             + dot(pt, -S.gamma1 * S.s * phi_vec - S.h1 * S.gamma1 * S.p_hat) / S.gamma1
             + dot(Gt, -S.gamma2 * sp.Abs(S.s) * w_vec - S.h2 * S.gamma2 * S.g_hat) / S.gamma2)
    second = (-S.gamma0 * S.s**2 + kappa * S.eps_v + S.h1 * dot(pt, p_vec - pt)
              + S.h2 * dot(Gt, G_vec - Gt))
    return [sp.expand(first), sp.expand(second)]


def eq28_29_lines(h: sp.Expr, true: sp.Matrix, est: sp.Matrix) -> list[sp.Expr]:
    """Eqs (28)/(29): the three printed forms of h x~^T (x - x~), x~ = x - x_hat."""
    xt = true - est
    return [h * dot(xt, true - xt),
            -h * dot(xt, xt) + h * dot(xt, true) - h * dot(true, true) + h * dot(true, true),
            -h / 2 * dot(xt, xt) - h / 2 * dot(xt - true, xt - true) + h / 2 * dot(true, true)]


def eq30_bound(printed: bool = False) -> sp.Expr:
    """Eq (30), first line: V2_dot bound after dropping -(h/2)|x~ - x|^2 from (28)-(29).

    printed=True gives the paper's h2*G^T G; the derived term is (h2/2)*G^T G.
    """
    pt, Gt = p_vec - S.p_hat, G_vec - S.g_hat
    g_coef = S.h2 if printed else S.h2 / 2
    return (-2 * S.eta * S.gamma0 * eq13_V1() - S.h1 * S.gamma1 * dot(pt, pt) / (2 * S.gamma1)
            - S.h2 * S.gamma2 * dot(Gt, Gt) / (2 * S.gamma2) + kappa * S.eps_v
            + S.h1 / 2 * dot(p_vec, p_vec) + g_coef * dot(G_vec, G_vec))


def eq31_mu(eta, gamma0, gamma1, gamma2, h1, h2, eps_v, p_sq, G_sq, kappa_value,
            g_coef: float = 0.5) -> tuple:
    """Eq (31): mu1 = min(2 eta gamma0, h1 gamma1, h2 gamma2), mu2 = kappa eps_v + h1/2 |p|^2 + g_coef h2 |G|^2.

    g_coef = 1/2 is the derived form; the paper prints g_coef = 1.
    """
    mu1 = np.minimum(np.minimum(2 * eta * gamma0, h1 * gamma1), h2 * gamma2)   # elementwise for arrays
    mu2 = kappa_value * eps_v + h1 / 2 * p_sq + g_coef * h2 * G_sq
    return mu1, mu2


# ---------------------------------------------------------------------------------------------
# Theorem 1

@dataclass(frozen=True)
class ComparisonSolution:
    """Solution of V_dot = -mu1 V + mu2 (the comparison system of (30)) and the limit bound (23)."""
    V: sp.Expr
    printed: sp.Expr
    s_limit: sp.Expr


def theorem1_comparison() -> ComparisonSolution:
    """Theorem 1: solve V_dot = -mu1 V + mu2, V(0) = V0; lim |s| <= lim sqrt(2 eta V(t))."""
    mu1, mu2 = sp.symbols("mu_1 mu_2", positive=True)
    V0 = sp.Symbol("V_0", nonnegative=True)
    Vf = sp.Function("V")
    sol = sp.dsolve(sp.Eq(Vf(S.t).diff(S.t), -mu1 * Vf(S.t) + mu2), Vf(S.t), ics={Vf(0): V0}).rhs
    printed = sp.exp(-mu1 * S.t) * (V0 - mu2 / mu1) + mu2 / mu1
    s_limit = sp.limit(sp.sqrt(2 * S.eta * sol), S.t, sp.oo)
    return ComparisonSolution(sp.simplify(sol), printed, s_limit)


def theorem1_bound_printed() -> sp.Expr:
    """Eq (23) as printed: sqrt(2 eta mu2/mu1)."""
    mu1, mu2 = sp.symbols("mu_1 mu_2", positive=True)
    return sp.sqrt(2 * S.eta * mu2 / mu1)
