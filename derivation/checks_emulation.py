"""What the sampled loop inherits of Theorem 1 (a guarantee of the continuous-time law), and what not.

- The frozen scalar map of the fast eigenvalue, s+ = (1 - k) s with k = ts rho omega2 (gamma0 +
  (G_hat^T w)^2/width): one sample flips the sign of s iff k > 1; the alternation is sustained
  (|1 - k| > 1, it grows) iff k > 2. simulation/sampled_condition.py evaluates both windows along a run.
- The leakage of (21)-(22) per sample, 1 - ts h gamma (Euler) or e^(-ts h gamma) (exact), in (0, 1).
- One sample of (21)-(22) changes V2 by delta times the continuous V2' plus
  delta_1^2 gamma1 ||s phi - h1 p_hat||^2/2 + delta_2^2 gamma2 || |s| w - h2 G_hat ||^2/2 >= 0, and
  ||w||^2 = 1 + ||x||^2 + ||x||^4 + v_a^2 grows like ||x||^4: no multiple of V2 bounds the excess, so no
  explicit ts bound follows from V2; emulation gives at best semiglobal practical stability for ts
  small enough. Bounds seen in runs are "observed within", never "holds".
"""
from __future__ import annotations

import sympy as sp

from . import symbols as S
from .checks import Check, Context, check, is_zero
from .control_law import TS, eq17_w, eq21_22_sampled_update
from .remedy import ts_remedy
from .sampled import K_SAMPLE, g_crit_sustained, sample_map_eigen_series, sampled_loop_values

EQ = "Sampled loop"
_ok = {True: "verified", False: "erratum"}


def scalar_map_thresholds() -> tuple[sp.Set, sp.Set]:
    """From the fast eigenvalue's ts^0 term (1 - k): the k > 0 for which one sample flips the sign of s
    (1 - k < 0) and those for which the alternation grows (|1 - k| > 1)."""
    lam = sample_map_eigen_series().fast.coeff(TS, 0)
    k = sp.Symbol("k", positive=True)
    lam = lam.subs(K_SAMPLE, k)
    flip = sp.solveset(lam < 0, k, sp.Interval.open(0, sp.oo))
    grow = sp.solveset(sp.Abs(lam) > 1, k, sp.Interval.open(0, sp.oo))
    return flip, grow


def _interval(x: sp.Set) -> str:
    """(a, oo) as the details print intervals."""
    if isinstance(x, sp.Interval):
        return ("(" if x.left_open else "[") + f"{sp.sstr(x.start)}, {sp.sstr(x.end)}" + (")" if x.right_open else "]")
    return sp.sstr(x)


@check
def sampled_chattering_thresholds(ctx: Context):
    """k > 1 (one sample flips s) and k > 2 (sustained alternation), and where this file's loop crosses them."""
    flip, grow = scalar_map_thresholds()
    sym = flip == sp.Interval.open(1, sp.oo) and grow == sp.Interval.open(2, sp.oo)
    prm = ctx.params
    loop = sampled_loop_values(prm, ctx.values)
    below = loop.ts_b_gamma0 <= 1
    remedy = ts_remedy(prm, loop.b)
    g = prm.gains
    def fmt(x):
        return "undefined" if x is None else f"{x:.6g}"
    yield Check(EQ, "(toolkit) in the frozen scalar map s+ = (1 - k) s, k = ts rho omega2 (gamma0 + (G_hat^T w)^2/width), "
                "one sample flips the sign of s iff k > 1 and the alternation is sustained (grows) iff k > 2; this "
                "file's feedback alone stays below both (ts b gamma0 <= 1)", _ok[sym and below],
                f"the fast eigenvalue's leading term 1 - k (SymPy): 1 - k < 0 for k in {_interval(flip)}, |1 - k| > 1 for "
                f"k in {_interval(grow)}. This file (width eps_v = {g.eps_v:.6g} V rad/s): ts b gamma0 = {loop.ts_b_gamma0:.6g}; k = 1 at "
                f"|G_hat^T w| = g_crit = {fmt(loop.g_crit)} V, k = 2 at {fmt(loop.g_crit_sustained)} V (sqrt(eps_v (2/(ts b) "
                "- gamma0))). Between them a sample flips s but the alternation decays; above, it is sustained. "
                "The simulation summary gives both predicted windows beside the observed chattering",
                r"k > 1,\ k > 2", r"1 - k < 0 \iff k > 1,\ |1 - k| > 1 \iff k > 2",
                corrected="" if sym and below else rf"t_s b\gamma_0 \leq 1:\ t_s = {remedy['simulation']['ts']:.6g}\ \mathrm{{s}}",
                remedy=None if sym and below else remedy)


def leakage_factor(method: str) -> sp.Expr:
    """The factor on x_hat of one sample of x_hat' = forcing - rate x_hat with the forcing held:
    d(x_hat+)/d(x_hat) of control_law.eq21_22_sampled_update (1 - ts rate, or e^(-ts rate))."""
    x, f, rate = sp.symbols("xhat forcing rate", positive=True)
    upd = eq21_22_sampled_update(sp.Matrix([x]), rate, sp.Matrix([f]), TS, method)[0]
    return sp.simplify(sp.diff(upd, x).rewrite(sp.exp))


@check
def eq21_22_leakage_per_sample(ctx: Context):
    """0 < leakage factor < 1 for p_hat (h1 gamma1) and G_hat (h2 gamma2), the file's discretization."""
    p = ctx.params
    method, g, ts = p.controller.discretization, p.gains, p.simulation.ts
    factor = leakage_factor(method)
    rate = sp.Symbol("rate", positive=True)
    vals = {name: float(factor.subs({TS: ts, rate: h * gm})) for name, h, gm in
            (("p_hat", g.h1, g.gamma1), ("G_hat", g.h2, g.gamma2))}
    euler = {name: 1 - ts * h * gm for name, h, gm in (("p_hat", g.h1, g.gamma1), ("G_hat", g.h2, g.gamma2))}
    ok = all(0 < v < 1 for v in vals.values())
    from .sampled import input_gain_bound
    remedy = None if ok else ts_remedy(p, input_gain_bound(p)[1])
    yield Check("21-22", "(toolkit) the sampled leakage of (21)-(22) contracts without a sign flip: 0 < 1 - ts h gamma < 1 "
                "(Euler) or 0 < e^(-ts h gamma) < 1 (exact), for p_hat and G_hat", _ok[ok],
                f"{method}: x_hat+ = a x_hat + ..., a = {sp.sstr(factor.subs(rate, sp.Symbol('h*gamma')))} (SymPy, "
                f"from the sampled update): p_hat a = {vals['p_hat']:.6g}, G_hat a = {vals['G_hat']:.6g}"
                + (f" (Euler would give {euler['p_hat']:.6g}, {euler['G_hat']:.6g})" if method == "exact" else "")
                + ("" if ok else "; a <= 0 flips the estimate's sign every sample (Euler needs ts h gamma < 1)"),
                r"0 < 1 - t_sh\gamma < 1", rf"a_1 = {vals['p_hat']:.6g},\ a_2 = {vals['G_hat']:.6g}",
                corrected="" if ok else rf"t_sh_i\gamma_i < 1:\ t_s = {remedy['simulation']['ts']:.6g}\ \mathrm{{s}}",
                remedy=remedy)


def per_sample_excess(method: str) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """(delta, derived, noted) for one estimate: delta = d(x_hat+)/d(forcing) of the sampled update; the
    change of x~^T x~/(2 gamma) over one sample minus delta times its continuous derivative
    -x~^T(forcing/gamma - h x_hat) (x~ = x - x_hat, x constant), derived; noted: delta^2 gamma ||f||^2/2,
    f = forcing/gamma - h x_hat."""
    n = 2
    xt = sp.Matrix(sp.symbols(f"xt1:{n + 1}", real=True))
    xh = sp.Matrix(sp.symbols(f"xh1:{n + 1}", real=True))
    fo = sp.Matrix(sp.symbols(f"fo1:{n + 1}", real=True))     # the forcing per gamma: s phi, or |s| w
    gm, h = sp.symbols("gamma h", positive=True)
    nxt = eq21_22_sampled_update(xh, h * gm, gm * fo, TS, method)
    delta = sp.simplify(sp.diff(nxt[0], fo[0]) / gm)
    xt_next = xt - (nxt - xh)                                  # x~ = x - x_hat with x constant
    f = fo - h * xh
    derived = sp.expand((xt_next.T * xt_next)[0] / (2 * gm) - (xt.T * xt)[0] / (2 * gm) + delta * (xt.T * f)[0])
    noted = delta**2 * gm * (f.T * f)[0] / 2
    return delta, derived, noted


def excess_unbounded_in_v2(noted_w_norm2: sp.Expr) -> bool:
    """True when the per-sample excess gamma2 delta^2 ||s| w - h2 G_hat||^2/2 over V2 = s^2/(2 eta) + ...
    grows without bound along ||x|| -> oo (s, p~, G~ held, G_hat = G): ||w||^2 given as a function of ||x||."""
    n, s_, d, gm, eta = sp.symbols("n s delta gamma eta", positive=True)
    ratio = (d**2 * gm * s_**2 * noted_w_norm2.subs(sp.Symbol("xnorm", positive=True), n) / 2) / (s_**2 / (2 * eta))
    return sp.limit(ratio, n, sp.oo) is sp.oo


@check
def sampled_v2_per_sample(ctx: Context):
    """One sample of (21)-(22) in V2: the excess over the continuous V2', and why no ts bound follows."""
    method = ctx.params.controller.discretization
    delta, derived, noted = per_sample_excess(method)
    same = is_zero(derived - noted)
    xn = sp.Symbol("xnorm", positive=True)
    w = eq17_w(S.v_a).subs({S.x1: xn, S.x2: 0})
    w2 = sp.expand((w.T * w)[0])
    grows = excess_unbounded_in_v2(w2.subs(S.v_a, 0)) and sp.degree(w2.subs(S.v_a, 0), xn) == 4
    ok = same and grows
    loop = sampled_loop_values(ctx.params, ctx.values)
    yield Check(EQ, "(toolkit) one sample of the file's discretization of (21)-(22) changes V2 by delta times (27)'s V2' "
                "plus delta_1^2 gamma1 ||s phi - h1 p_hat||^2/2 + delta_2^2 gamma2 || |s| w - h2 G_hat ||^2/2 >= 0, "
                "which no multiple of V2 bounds: no explicit ts bound follows from V2", _ok[ok],
                f"{method}: delta = {sp.sstr(delta)} (SymPy, d(x_hat+)/d(forcing) of the sampled update); the change of "
                "x~^T x~/(2 gamma) minus delta x~'s continuous term is delta^2 gamma ||f||^2/2 (SymPy: "
                f"{'difference 0' if same else 'differs'}); ||w||^2 = {sp.sstr(w2).replace('xnorm', '||x||')} (x = (||x||, 0)), of degree "
                f"4 in ||x||, so excess/V2 -> oo as ||x|| -> oo ({'SymPy limit' if grows else 'not shown'}). Under zero-order "
                "hold the sampled loop inherits the per-sample contraction condition (linearized) and Lemma 1 for any "
                "width; not the bound (23) nor the boundedness of every signal: emulation gives at best semiglobal "
                f"practical stability for ts small enough (this file: ts = {loop.ts:.6g} s); a bound seen in runs is "
                "observed within, not proved",
                r"\Delta V_2 \leq t_s\dot V_2 \text{ (no } t_s^2 \text{ term)}",
                r"\Delta V_2 = \delta\dot V_2 + \tfrac{\delta_1^2\gamma_1}{2}\|s\varphi - h_1\hat p\|^2 + "
                r"\tfrac{\delta_2^2\gamma_2}{2}\||s|w - h_2\hat{\mathcal{G}}\|^2",
                corrected="" if ok else sp.latex(derived))


def g_crit_sustained_of(ts: float, b: float, gamma0: float, eps_v: float) -> float | None:
    """g_crit_sustained evaluated; None when ts b gamma0 > 2."""
    from .sampled import _num
    return _num(g_crit_sustained(), ts=ts, b=b, gamma0=gamma0, eps_v=eps_v) if ts * b * gamma0 <= 2 else None
