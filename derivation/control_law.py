"""Eqs (8)-(9) and (18)-(22): tracking errors, filtered error, control law and adaptive laws.

These SymPy expressions are the single source of the controller's math: codegen/ translates them
to CasADi and never retypes them. Inputs are the measured state (x1, x2), the reference
(x1d, x2d, x2d_dot), the estimates p_hat (3) and G_hat (4); gains are Table 1's symbols.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import sympy as sp

from . import symbols as S
from .model import eq7_state_space

REGRESSORS = ("paper", "reference")


def eq8_errors() -> tuple[sp.Expr, sp.Expr]:
    """Eq (8): e1 = x1 - x_{1,d}, e2 = x2 - x_{2,d}."""
    return S.x1 - S.x1d, S.x2 - S.x2d


def eq8_error_dynamics() -> tuple[sp.Expr, sp.Expr]:
    """Eq (8): (e1_dot, e2_dot) from the state space (7)."""
    x1_dot, x2_dot = eq7_state_space()
    return x1_dot - S.x2d, x2_dot - S.x2d_dot


def eq9_filtered_error() -> sp.Expr:
    """Eq (9): s = lambda_s*e1 + e2."""
    e1, e2 = eq8_errors()
    return S.lambda_s * e1 + e2


def eq9_s_dot() -> sp.Expr:
    """Eq (9): s_dot = lambda_s*e2 + e2_dot, written in e2 and the plant terms of (8)."""
    e1_dot, e2_dot = eq8_error_dynamics()
    return sp.expand(sp.expand(S.lambda_s * e1_dot + e2_dot).subs(S.x2, S.e2 + S.x2d))


def eq13_regressor(kind: str = "paper") -> sp.Matrix:
    """Eq (13): phi = [e2, x1, 1] as printed ('paper') or [e2, x1, x2d_dot] ('reference').

    The 'reference' regressor moves the reference acceleration into phi, so that the unknown
    vector p = [lambda_s/eta, omega1/eta, -1/eta] is constant, as the proof's step (27) needs.
    """
    e2 = eq8_errors()[1]
    if kind == "paper":
        return sp.Matrix([e2, S.x1, 1])
    if kind == "reference":
        return sp.Matrix([e2, S.x1, S.x2d_dot])
    raise ValueError(f"regressor must be one of {REGRESSORS}, got {kind!r}")


def x_norm() -> sp.Expr:
    """||x||, the Euclidean norm of the state (x1, x2), used in (14) and w."""
    return sp.sqrt(S.x1**2 + S.x2**2)


def eq17_w(v_a: sp.Expr) -> sp.Matrix:
    """Eq (17): w(x, v_a) = [1, ||x||, ||x||^2, |v_a|]."""
    n = x_norm()
    return sp.Matrix([1, n, S.x1**2 + S.x2**2, sp.Abs(v_a)])


def eq19_v_a(phi: sp.Matrix) -> sp.Expr:
    """Eq (19): v_a = -p_hat^T phi."""
    return -(S.p_hat.T * phi)[0]


def eq20_v_r(s: sp.Expr, g_w: sp.Expr, robust: str = "tanh") -> sp.Expr:
    """Eq (20): v_r = -G_hat^T w * tanh(s*G_hat^T w/eps_v); robust='tan' is the printed (erroneous) form."""
    f = {"tanh": sp.tanh, "tan": sp.tan}[robust]
    return -g_w * f(s * g_w / S.eps_v)


ROBUST = ("paper", "sampled")


def eps_sampled(g_w: sp.Expr, ts: sp.Expr) -> sp.Expr:
    """The sampled-safe width of (20): eps_s = eps_v + min(2 ts b (G_hat^T w)^2, eps_w).

    While 2 ts b g_w^2 <= eps_w the robust term's slope at s = 0 is g_w^2/eps_s < 1/(2 ts b), so one
    sample of the sampled loop contracts s without a sign flip whenever ts b gamma0 <= 1/2 (the
    derivation report's "Sampled loop"); eps_s <= eps_v + eps_w keeps Lemma 1's bound kappa eps_s.
    """
    return S.eps_v + sp.Min(2 * ts * S.input_gain_max * g_w**2, S.eps_w)


def eq20_v_r_sampled(s: sp.Expr, g_w: sp.Expr, ts: sp.Expr) -> sp.Expr:
    """Eq (20) with the sampled-safe width: v_r = -G_hat^T w * tanh(s*G_hat^T w/eps_s)."""
    return -g_w * sp.tanh(s * g_w / eps_sampled(g_w, ts))


def saturation(v: sp.Expr) -> sp.Expr:
    """The valve limit: v_out = min(max(v, -u_max), u_max)."""
    return sp.Min(sp.Max(v, -S.u_max), S.u_max)


def adaptation_on(v: sp.Expr) -> sp.Expr:
    """Anti-windup switch sigma = 1 while |v| <= u_max (the command is applied), else 0.

    Multiplies the forcing terms of (21)-(22): on a saturated sample the estimates only leak."""
    return sp.Piecewise((1, sp.Abs(v) <= S.u_max), (0, True))


def eq18_v(s: sp.Expr, v_a: sp.Expr, v_r: sp.Expr) -> sp.Expr:
    """Eq (18): v = -gamma0*s + v_a + v_r."""
    return -S.gamma0 * s + v_a + v_r


def eq21_p_hat_dot(s: sp.Expr, phi: sp.Matrix) -> sp.Matrix:
    """Eq (21): p_hat_dot = gamma1*s*phi - h1*gamma1*p_hat."""
    return S.gamma1 * s * phi - S.h1 * S.gamma1 * S.p_hat


def eq22_g_hat_dot(s: sp.Expr, w: sp.Matrix) -> sp.Matrix:
    """Eq (22): G_hat_dot = gamma2*|s|*w - h2*gamma2*G_hat."""
    return S.gamma2 * sp.Abs(s) * w - S.h2 * S.gamma2 * S.g_hat


@dataclass(frozen=True)
class ControlLaw:
    """The controller (18)-(22) as SymPy expressions of (x1, x2, x1d, x2d, x2d_dot, p_hat, G_hat)."""
    regressor: str
    e1: sp.Expr
    e2: sp.Expr
    s: sp.Expr
    phi: sp.Matrix
    v_a: sp.Expr
    w: sp.Matrix
    g_w: sp.Expr        # G_hat^T w
    v_r: sp.Expr
    v: sp.Expr
    p_hat_dot: sp.Matrix
    g_hat_dot: sp.Matrix


def control_law(regressor: str = "paper", robust: str = "tanh") -> ControlLaw:
    """Assemble eqs (8), (9), (18)-(22) for one regressor variant."""
    e1, e2 = eq8_errors()
    s = eq9_filtered_error()
    phi = eq13_regressor(regressor)
    v_a = eq19_v_a(phi)
    w = eq17_w(v_a)
    g_w = (S.g_hat.T * w)[0]
    v_r = eq20_v_r(s, g_w, robust)
    return ControlLaw(regressor, e1, e2, s, phi, v_a, w, g_w, v_r, eq18_v(s, v_a, v_r),
                      eq21_p_hat_dot(s, phi), eq22_g_hat_dot(s, w))


DISCRETIZATIONS = ("euler", "exact")


def eq21_22_sampled_update(x_hat: sp.Matrix, rate: sp.Expr, forcing: sp.Matrix, ts: sp.Expr,
                           method: str = "euler") -> sp.Matrix:
    """One sample of length ts of x_hat' = forcing - rate*x_hat, the form of (21) and (22).

    forcing (gamma1 s phi, or gamma2 |s| w) is held over the sample (zero-order hold).
    euler:  x_hat + ts*(forcing - rate*x_hat).
    exact:  the ODE's solution, x_hat + (1 - e^(-rate ts))*(forcing/rate - x_hat), written with
            expm1 so that small rate*ts loses no digits.
    """
    if method == "euler":
        # x_hat + ts*(forcing - rate*x_hat), written as decay*x_hat + ts*forcing so that the
        # gain product 1 - ts*rate is one shared subexpression of every component
        decay = 1 - ts * rate
        return decay * x_hat + ts * forcing
    if method == "exact":
        from sympy.codegen.cfunctions import expm1
        return x_hat - expm1(-rate * ts) * (forcing / rate - x_hat)
    raise ValueError(f"discretization must be one of {DISCRETIZATIONS}, got {method!r}")


@dataclass(frozen=True)
class ControllerStep:
    """The sampled controller of the firmware step: outputs from the estimates at the start of the
    sample, then the estimates advanced by one sample ts (eqs 18-22 with zero-order hold).

    ``law.v`` is the variant's command before any limit; ``v`` what the step outputs (the valve's
    command: min(max(law.v, -u_max), u_max) with saturation, else law.v)."""
    law: ControlLaw
    p_hat_next: sp.Matrix
    g_hat_next: sp.Matrix
    v: sp.Expr = None

    def __post_init__(self):
        if self.v is None:
            object.__setattr__(self, "v", self.law.v)


TS = sp.Symbol("t_s", positive=True)   # sample period of the firmware step


def _check_variant(discretization: str, robust: str) -> None:
    if discretization not in DISCRETIZATIONS:
        raise ValueError(f"discretization must be one of {DISCRETIZATIONS}, got {discretization!r}")
    if robust not in ROBUST:
        raise ValueError(f"robust must be one of {ROBUST}, got {robust!r}")


def controller_step(regressor: str = "paper", discretization: str = "euler", robust: str = "paper",
                    saturate: bool = False) -> ControllerStep:
    """Eqs (18)-(22) sampled: v, s now; p_hat, G_hat one sample ahead.

    robust='sampled': (20) with the width eps_s of :func:`eps_sampled`. saturate: v limited to
    |v| <= u_max, and the forcing terms of (21)-(22) multiplied by sigma (:func:`adaptation_on`):
    while the command saturates, p_hat and G_hat only decay, at rates h1 gamma1 and h2 gamma2.
    """
    _check_variant(discretization, robust)
    law = control_law(regressor)
    if robust == "sampled":
        v_r = eq20_v_r_sampled(law.s, law.g_w, TS)
        law = dataclasses.replace(law, v_r=v_r, v=eq18_v(law.s, law.v_a, v_r))
    sigma = adaptation_on(law.v) if saturate else 1
    p_next = eq21_22_sampled_update(S.p_hat, S.h1 * S.gamma1, sigma * S.gamma1 * law.s * law.phi, TS, discretization)
    g_next = eq21_22_sampled_update(S.g_hat, S.h2 * S.gamma2, sigma * S.gamma2 * sp.Abs(law.s) * law.w, TS,
                                    discretization)
    return ControllerStep(law, p_next, g_next, saturation(law.v) if saturate else law.v)


@dataclass(frozen=True)
class StepProgram:
    """The sampled step (18)-(22) as a straight-line program over the paper's named quantities.

    ``assignments`` are (symbol, expression) pairs in order; each expression is in the step's inputs
    and the symbols assigned before it. ``v``, ``s``, ``p_hat_next``, ``g_hat_next`` are in the same
    terms. SymPy flattens sums and products, so the flat :func:`controller_step` loses the grouping
    a tight implementation needs; this form keeps it: s phi enters (21) through the one gain product
    b1 = k1 s and the decay a1 = 1 - h1 k1, k1 = gamma1 ts (Euler), p_hat^T phi is formed once and
    shared by v_a and |v_a|, and so on. :meth:`inline` gives back expressions equal to
    :func:`controller_step`'s (tests/test_certify.py checks the difference is 0).

    With saturation, ``v`` is the limited command, ``v_raw`` the symbol of the command before the
    limit and ``sigma`` that of the anti-windup switch (both assigned in the program); else None.
    """
    assignments: tuple[tuple[sp.Symbol, sp.Expr], ...]
    v: sp.Expr
    s: sp.Expr
    p_hat_next: sp.Matrix
    g_hat_next: sp.Matrix
    v_raw: sp.Symbol | None = None
    sigma: sp.Symbol | None = None

    def inline(self) -> tuple[sp.Expr, sp.Expr, sp.Matrix, sp.Matrix]:
        """(v, s, p_hat_next, g_hat_next) with every named intermediate substituted away."""
        return tuple(self.expand_names(o) for o in (self.v, self.s, self.p_hat_next, self.g_hat_next))

    def expand_names(self, expr):
        """``expr`` (in the program's names) with every named intermediate substituted away."""
        for sym, value in reversed(self.assignments):
            expr = expr.subs(sym, value)
        return expr


def controller_step_program(regressor: str = "paper", discretization: str = "euler", robust: str = "paper",
                            saturate: bool = False) -> StepProgram:
    """Eqs (8), (9), (13), (17)-(22) sampled, as a :class:`StepProgram` (same math as controller_step).

    robust='sampled' adds the width eps_s = eps_v + min(2 ts b g_w^2, eps_w) as a named quantity;
    saturate adds v_raw (the unlimited command), sigma = (|v_raw| <= u_max) and gates the forcing
    gains: b_i -> sigma b_i (Euler), c_i -> sigma c_i (exact); v is then min(max(v_raw, -u_max), u_max).
    """
    _check_variant(discretization, robust)
    q = sp.Symbol
    e2, s, sigma_a, nx2, nx, g_w, v_ar, v_r = (q("e_2"), q("s"), q("sigma_a"), q("xnorm2"), q("xnorm"),
                                               q("g_w"), q("v_ar"), q("v_r"))
    prog: list[tuple[sp.Symbol, sp.Expr]] = [
        (e2, S.x2 - S.x2d),                                   # (8)
        (s, S.lambda_s * (S.x1 - S.x1d) + e2),                # (9)
    ]
    phi = eq13_regressor(regressor).subs(S.x2 - S.x2d, e2)    # (13), e2 by name
    prog += [
        (sigma_a, (S.p_hat.T * phi)[0]),                      # -v_a, (19)
        (nx2, S.x1**2 + S.x2**2),
        (nx, sp.sqrt(nx2)),
    ]
    w = sp.Matrix([1, nx, nx2, sp.Abs(sigma_a)])              # (17): |v_a| = |p_hat^T phi|
    prog += [
        (g_w, (S.g_hat.T * w)[0]),                            # G_hat^T w
        (v_ar, -S.gamma0 * s - sigma_a),                      # (18) without v_r
    ]
    if robust == "sampled":
        eps_s = q("eps_s")
        prog += [(eps_s, eps_sampled(g_w, TS)),               # the sampled-safe width
                 (v_r, -g_w * sp.tanh(s * g_w / eps_s))]      # (20) with eps_s
    else:
        prog += [(v_r, -g_w * sp.tanh(s * g_w / S.eps_v))]    # (20)
    v_out, v_raw, sig = v_ar + v_r, None, None
    if saturate:
        v_raw, sig = q("v_raw"), q("sigma")
        prog += [(v_raw, v_ar + v_r), (sig, adaptation_on(v_raw))]
        v_out = saturation(v_raw)
    nexts = []
    for name, x_hat, gain, h, forcing_dir, size in (("1", S.p_hat, S.gamma1, S.h1, phi, 3),
                                                     ("2", S.g_hat, S.gamma2, S.h2, w, 4)):
        mag = s if name == "1" else sp.Abs(s)                 # (21): s phi;  (22): |s| w
        if discretization == "euler":
            k, a, b = q("k_" + name), q("a_" + name), q("b_" + name)   # k = gamma ts, shared by a and b
            prog += [(k, gain * TS), (a, 1 - h * k), (b, k * mag)]
            if saturate:
                b_on = q("bs_" + name)                        # sigma b: the forcing switched off when saturated
                prog += [(b_on, sig * b)]
                b = b_on
            nexts.append(sp.Matrix([a * x_hat[i] + b * forcing_dir[i] for i in range(size)]))
        else:
            from sympy.codegen.cfunctions import expm1
            m, c = q("m_" + name), q("c_" + name)             # x - m (c w - x), m = e^(-rate ts) - 1
            prog += [(m, expm1(-TS * h * gain)), (c, mag / h)]
            if saturate:
                c_on = q("cs_" + name)
                prog += [(c_on, sig * c)]
                c = c_on
            nexts.append(sp.Matrix([x_hat[i] - m * (c * forcing_dir[i] - x_hat[i]) for i in range(size)]))
    return StepProgram(tuple(prog), v_out, s, nexts[0], nexts[1], v_raw, sig)
