"""Checks of the sampled loop (not in the paper): the (e1, s) dynamics under zero-order hold, the
sample-rate condition, the sampled-safe width eps_s, Lemma 1 and Theorem 1 for the continuous-time
law with that width, and the params file's numbers. Every claim is proved with SymPy or sampled
densely (seeded, tolerance stated). Theorem 1 is a guarantee of the continuous-time law: what the
sampled loop inherits of it is in checks_emulation."""
from __future__ import annotations

import numpy as np
import sympy as sp

from . import symbols as S
from .checks import Check, Context, check, is_zero, tex
from .checks_proof import RNG_SEED, SAMPLES, TOL
from .control_law import TS, control_law
from .lyapunov import eq30_bound, kappa, lemma1_at_argmax, lemma1_kappa
from .input_gain import largest_theta_for, operating_range
from .remedy import ts_remedy
from .sampled import (B_GAIN, EPS_W, G_W, K_SAMPLE, K_SLOPE, comparison_tail, eps_s, eps_s_uncapped, eps_v_min,
                      eq8_9_error_dynamics, eq30_bound_sampled, exact_fast_eigenvalue_of, g_cap, g_crit,
                      g_crit_sampled, input_gain_bound, leading_fast_eigenvalue, lemma1_any_width,
                      robust_slope, robust_slope_at, sample_condition_lhs, sample_map_eigen_series,
                      sampled_loop_values, theorem1_sampled_tight, ts_max, zoh_discretization)

EQ, LEMMA, THEOREM = "Sampled loop", "Lemma 1 (eps_s)", "Theorem 1 (continuous-time law with width eps_s)"
_ok = {True: "verified", False: "erratum"}


def _g(x) -> str:
    return "undefined" if x is None else f"{x:.6g}"


def _fails(ok: bool, corrected: str = "fails") -> str:
    return "" if ok else corrected


@check
def sampled_error_dynamics(ctx: Context):
    """The (e1, s) error dynamics and their exact ZOH discretization."""
    dyn = eq8_9_error_dynamics()
    A_note = sp.Matrix([[-S.lambda_s, 1], [S.omega1 - S.lambda_s**2, S.lambda_s]])
    B_note = sp.Matrix([0, S.rho * S.omega2])
    state_free = not ({S.e1, S.s, S.v, S.e2, S.x1, S.x2} & dyn.forcing.free_symbols)
    ab_ok = is_zero(A_note - dyn.A) and is_zero(B_note - dyn.B) and state_free
    yield Check(EQ, "(toolkit) with v held over a sample, (8)-(9) in (e1, s) are d/dt [e1, s] = A [e1, s] + B v + "
                "forcing, A = [[-lambda_s, 1], [omega1 - lambda_s^2, lambda_s]], B = [0, rho omega2]^T",
                _ok[ab_ok], "derived from (8) and the toolkit's s' of (9) with e2 = s - lambda_s e1, x1 = e1 + x1d, "
                "collected in e1, s, v; the forcing omega1 x1d + omega2 phi + d_s - x2d' holds no e1, s or v "
                "(d_s frozen over the sample)",
                f"A = {tex(A_note)},\\ B = {tex(B_note)}",
                f"A = {tex(dyn.A)},\\ B = {tex(dyn.B)},\\ " + r"\mathrm{forcing} = " + tex(dyn.forcing),
                corrected=_fails(ab_ok, tex(dyn.A)))
    zoh = zoh_discretization(dyn)
    ode = (is_zero(zoh.Phi.diff(TS) - dyn.A * zoh.Phi) and is_zero(zoh.Phi.subs(TS, 0) - sp.eye(2))
           and is_zero(zoh.Gamma.diff(TS) - zoh.Phi * dyn.B)
           and all(sp.limit(e, TS, 0) == 0 for e in zoh.Gamma))
    yield Check(EQ, "(toolkit) the exact zero-order hold: Phi = e^{A ts}, Gamma = int_0^ts e^{A tau} dtau B",
                _ok[ode], f"tr A = 0 and A^2 = q I, q = -det A = {tex(zoh.q)}, give Phi = cosh(sqrt(q) ts) I + "
                "sinh(sqrt(q) ts)/sqrt(q) A (real for either sign of omega1); SymPy confirms Phi' = A Phi, "
                "Phi(0) = I, Gamma' = Phi B, Gamma(0) = 0, which define e^{A ts} and the ZOH input matrix",
                r"\Phi = e^{A t_s},\ \Gamma = \int_0^{t_s} e^{A\tau}d\tau\,B",
                r"\Gamma = " + tex(sp.simplify(zoh.Gamma)), corrected=_fails(ode))


@check
def sampled_fast_eigenvalue(ctx: Context):
    """The fast eigenvalue of the closed sample map: series in ts, leading order, numbers of the file."""
    series = sample_map_eigen_series()
    lead = leading_fast_eigenvalue()
    lead_note = 1 - TS * S.rho * S.omega2 * K_SLOPE
    order0 = series.fast.coeff(TS, 0)
    ok = is_zero(lead - lead_note) and is_zero(order0 - (1 - K_SAMPLE))
    prm, val = ctx.params, ctx.values
    g, ts = prm.gains, prm.simulation.ts
    rho_bar, b = input_gain_bound(prm)
    loop = sampled_loop_values(prm, val)
    K = 1 / (ts * b)                                       # the boundary k = 1 at rho_bar
    first = float(series.fast.subs({K_SAMPLE: 1, S.lambda_s: g.lambda_s, TS: ts}))
    diffs = [abs(exact_fast_eigenvalue_of(g.lambda_s, val.omega1, b, 1 / (h * b), h)
                 - float(series.fast.subs({K_SAMPLE: 1, S.lambda_s: g.lambda_s, TS: h}))) for h in (ts, ts / 10)]
    exact = exact_fast_eigenvalue_of(g.lambda_s, val.omega1, b, K, ts)
    ratio = diffs[0] / diffs[1] if diffs[1] > 0 else float("inf")
    conv = diffs[0] == 0 or 50 <= ratio <= 200               # a second-order remainder: ratio 100
    yield Check(EQ, "(toolkit) to leading order in ts the fast eigenvalue of the closed sample map "
                "M = Phi - Gamma K [0, 1] is 1 - ts rho omega2 K",
                _ok[ok and conv],
                "with the per-sample gain k = ts rho omega2 K held fixed, SymPy's series of the exact map's "
                f"eigenvalues (characteristic polynomial of M) is fast = {tex(series.fast)}, slow = "
                f"{tex(series.slow)}: the ts^0 term is 1 - k, the rest is O(ts) in lambda_s. For this file at "
                f"rho omega2 = b = {b:.6g} (rho_bar = {rho_bar:.6g}), ts = {ts:.6g} s and k = 1: exact "
                f"{exact:.6g}, series {first:.6g}; the remainder shrinks by {ratio:.4g} (second order: 100) "
                f"from ts to ts/10",
                tex(sp.Eq(sp.Symbol(r"\lambda_{\mathrm{fast}}"), lead_note)),
                tex(sp.Eq(sp.Symbol(r"\lambda_{\mathrm{fast}}"), series.fast)),
                corrected=_fails(ok and conv))
    omega2_pos = sp.Symbol("omega_2", positive=True)       # eta = rho_min omega2 > 0 (checked by the CLI)
    lead_pos = lead.subs(S.omega2, omega2_pos)
    decreasing = sp.diff(lead_pos, S.rho).is_negative
    at_bar = sp.expand(lead_pos.subs(S.rho, B_GAIN / omega2_pos))
    below_one = (1 - lead_pos).is_positive
    iff = bool(decreasing and below_one and is_zero(at_bar - (1 - TS * B_GAIN * K_SLOPE)))
    cond = sample_condition_lhs()
    yield Check(EQ, "(toolkit) one sample of (7) contracts s without a sign flip, for every rho in [rho_min, rho_bar], "
                "iff ts b (gamma0 + (G_hat^T w)^2/eps_v) <= 1 with b = rho_bar omega2; the toolkit's b >= rho_bar "
                "omega2 (it also bounds the input gain of (1)-(4)) makes the condition sufficient",
                _ok[iff], "the leading eigenvalue 1 - ts rho omega2 K is < 1 (omega2 > 0, as eta > 0) and "
                "decreasing in rho, so it is >= 0 on [rho_min, rho_bar] iff it is at rho_bar (necessary: rho_bar "
                "is in the interval; sufficient: monotone), i.e. iff ts b K <= 1; K = -dv/ds at s = 0 = "
                f"{tex(robust_slope())}. For this file b = {b:.6g} (rho_bar omega2 = {rho_bar * val.omega2:.6g}), and the "
                f"condition reads {loop.ts_b_gamma0:.6g} "
                f"+ {ts * b / g.eps_v:.6g} (G_hat^T w)^2 <= 1",
                tex(sp.Le(cond, 1)), r"0 \leq 1 - t_s\rho\omega_2 K < 1\ \forall\rho\in[\rho_{\min}, \bar\rho]",
                corrected=_fails(iff))


@check
def sampled_boundary(ctx: Context):
    """ts_max, eps_v_min and g_crit: the boundary of the condition in each variable."""
    lhs = sample_condition_lhs()
    note = {TS: 1 / (B_GAIN * (S.gamma0 + G_W**2 / S.eps_v)),
            S.eps_v: G_W**2 / (1 / (TS * B_GAIN) - S.gamma0),
            G_W: sp.sqrt(S.eps_v * (1 / (TS * B_GAIN) - S.gamma0))}
    derived = {TS: ts_max(), S.eps_v: eps_v_min(), G_W: g_crit()}
    same = all(is_zero(sp.simplify(note[x] - derived[x])) for x in note)
    solves = all(is_zero(lhs.subs(x, derived[x]) - 1) for x in derived)
    slope = {x: sp.diff(lhs, x) for x in derived}
    mono = bool(slope[TS].is_positive and slope[S.eps_v].is_nonpositive and slope[G_W].is_nonnegative)
    ok = same and solves and mono
    loop = sampled_loop_values(ctx.params, ctx.values)
    rows = "; ".join(f"g = {r['g_over_g_crit']} g_crit = {r['g']:.6g}: ts_max = {r['ts_max']:.6g} s, "
                     f"eps_v_min = {_g(r['eps_v_min'])}" for r in loop.at_g)
    yield Check(EQ, "(toolkit) for a bound g on |G_hat^T w|: ts_max = 1/(b (gamma0 + g^2/eps_v)), "
                "eps_v_min = g^2/(1/(ts b) - gamma0) (ts b gamma0 < 1), g_crit = sqrt(eps_v (1/(ts b) - gamma0))",
                _ok[ok], "each solves ts b (gamma0 + g^2/eps_v) = 1 (SymPy's solve, substituted back: 1), and the "
                "left side increases in ts and does not decrease in g nor increase in eps_v, so the condition holds iff ts <= ts_max, "
                f"iff eps_v >= eps_v_min, iff g <= g_crit. This file: {rows or loop.null_reasons.get('at_g', '')}",
                r",\ ".join(f"{n} = {tex(note[x])}" for n, x in (("t_{s,\\max}", TS), ("\\varepsilon_{v,\\min}", S.eps_v),
                                                                  ("g_{\\mathrm{crit}}", G_W))),
                r",\ ".join(tex(derived[x]) for x in (TS, S.eps_v, G_W)), corrected=_fails(ok))


@check
def sampled_readings(ctx: Context):
    """What the linear sample map neglects: p_hat's e2 feedback, the state in w and d_s, and the
    robust term's nonlinearity (its largest slope is taken)."""
    prm, val = ctx.params, ctx.values
    law = control_law(prm.controller.regressor)
    e2 = S.s - S.lambda_s * S.e1
    v_a = law.v_a.subs({S.x2: e2 + S.x2d, S.x1: S.e1 + S.x1d})
    extra = sp.simplify(-sp.diff(v_a, S.s))
    p1 = val.bounds[prm.controller.regressor].p[0]
    yield Check(EQ, "(toolkit) the sample map neglects p_hat's feedback through e2 = s - lambda_s e1 in v_a (19), "
                "and freezes ||x||, |v_a| in w and d_s over a sample", "assumption",
                f"-dv_a/ds = {tex(extra)} (derived from (19) with the {prm.controller.regressor} regressor) adds to "
                f"K; p_hat_1 estimates p_1 = lambda_s/eta = {p1:.6g} against gamma0 = {prm.gains.gamma0:.6g} "
                "(not bounded a priori: a large p_hat_1 raises the loop gain further)",
                r"K = \gamma_0 + g^2/\varepsilon", r"K = \gamma_0 + " + tex(extra) + r" + g^2/\varepsilon")
    at = robust_slope_at()
    peak = sp.simplify(at.subs(S.s, 0) - G_W**2 / S.eps_v) == 0
    below = sp.simplify(G_W**2 / S.eps_v - at - G_W**2 / S.eps_v * sp.tanh(S.s * G_W / S.eps_v)**2) == 0
    yield Check(EQ, "(toolkit) the robust term (20) enters the sample map with its slope at s = 0, g^2/eps_v",
                "assumption",
                f"-dv_r/ds = {tex(at)} = (g^2/eps_v) sech^2(s g/eps_v) <= g^2/eps_v (sech^2 <= 1), with equality "
                f"at s = 0 (SymPy: {'both hold' if peak and below else 'fails'}), where the sign of s flips; away "
                "from s = 0 tanh saturates and the term acts like a relay of height g, which this linear "
                "reading does not cover",
                r"-\partial v_r/\partial s \leq g^2/\varepsilon_v", tex(at))


@check
def sampled_file_condition(ctx: Context):
    """The params file's numbers: g_crit (robust = "paper") and ts b gamma0 <= 1/2 (robust = "sampled"),
    with b = rho_bar sup d(x2')/du over the file's operating range (derivation.input_gain)."""
    prm = ctx.params
    loop = sampled_loop_values(prm, ctx.values)
    g, ts = prm.gains, loop.ts
    name = prm.scenario.name
    ok = loop.g_crit is not None
    remedy = ts_remedy(prm, loop.b)
    fix_ts = remedy["simulation"]["ts"]
    rows = "; ".join(f"at g = {r['g_over_g_crit']} g_crit: ts_max = {r['ts_max']:.6g} s, eps_v_min = {_g(r['eps_v_min'])}"
                     for r in loop.at_g if r["g_over_g_crit"] != 1)
    yield Check(EQ, f"{name}: with ts = {ts:.6g} s and eps_v = {g.eps_v:.6g}, robust = \"paper\" keeps one sample "
                f"contractive while |G_hat^T w| <= g_crit", _ok[ok],
                f"b = rho_bar sup d(x2')/du = {loop.rho_bar:.6g} x {loop.b / loop.rho_bar:.6g} = {loop.b:.6g}, ts b gamma0 = "
                f"{loop.ts_b_gamma0:.6g}, g_crit = {_g(loop.g_crit)}" + (f"; {rows}" if rows else "")
                + ("" if ok else f"; {loop.null_reasons['g_crit']}"),
                r"|\hat{\mathcal{G}}^Tw| \leq g_{\mathrm{crit}}", rf"g_{{\mathrm{{crit}}}} = {_g(loop.g_crit)}",
                corrected=_fails(ok, rf"t_s < 1/(b\gamma_0) = {1 / (loop.b * g.gamma0):.6g}\ \mathrm{{s}}:\ "
                                     rf"t_s = {fix_ts:.6g}\ \mathrm{{s}}"),
                remedy=None if ok else remedy)
    holds = loop.sampled_condition_holds
    rng = operating_range(prm)
    up_to = largest_theta_for(prm, 0.5)
    yield Check(EQ, f"{name}: the sampled variant's condition ts b gamma0 <= 1/2 holds", _ok[holds],
                f"ts b gamma0 = {loop.ts_b_gamma0:.6g}, margin 1/2 - ts b gamma0 = {0.5 - loop.ts_b_gamma0:.6g}; "
                f"eps_s = eps_v + min(2 ts b g^2, eps_w) with eps_w = "
                f"{loop.eps_w:.6g} reaches its cap at g_cap = {loop.g_cap:.6g}; the sampled variant tolerates "
                f"|G_hat^T w| <= {_g(loop.g_crit_sampled)} against g_crit = {_g(loop.g_crit)} of robust = \"paper\" "
                f"(this file selects robust = \"{prm.controller.robust}\")"
                + ("" if holds else "; ts b gamma0 > 1/2, so the widening alone does not keep every sample contractive"),
                r"t_s b\gamma_0 \leq 1/2", rf"t_s b\gamma_0 = {loop.ts_b_gamma0:.6g}",
                corrected=_fails(holds, rf"t_s \leq 1/(2b\gamma_0) = {1 / (2 * loop.b * g.gamma0):.6g}\ \mathrm{{s}}"
                                 rf":\ t_s = {fix_ts:.6g}\ \mathrm{{s}}"),
                remedy=None if holds else remedy,
                assumption=f"b = {loop.b:.6g} 1/(V s^2) bounds rho d(x2')/du: rho <= rho_bar = {loop.rho_bar:.6g} and "
                           f"{rng.text()}",
                holds_for=("no operating range (ts rho_bar omega2 gamma0 > 1/2 already at theta = 0)" if up_to is None
                           else f"every operating range |theta| <= {up_to:.6g} rad (the reachable angle is "
                                f"{rng.reach:.6g} rad)" if holds else
                           f"an operating range |theta| <= {up_to:.6g} rad only"))


@check
def sampled_width(ctx: Context):
    """eps_s keeps ts b K <= 1 while 2 ts b g^2 <= eps_w when ts b gamma0 <= 1/2; the tolerated g."""
    width = eps_s_uncapped()
    delta = sp.Symbol("delta", nonnegative=True)
    branch = is_zero(eps_s().subs(EPS_W, 2 * TS * B_GAIN * G_W**2 + delta) - width)
    margin = sp.factor(sp.Rational(1, 2) - TS * B_GAIN * G_W**2 / width)
    proved = bool(branch and margin.is_positive)
    rng = np.random.default_rng(RNG_SEED)
    n = SAMPLES
    ts, b, ev = (10.0 ** rng.uniform(lo, hi, n) for lo, hi in ((-6, -1), (-2, 3), (-4, 1)))
    gamma0 = rng.uniform(0, 0.5, n) / (ts * b)                 # ts b gamma0 <= 1/2
    g = 10.0 ** rng.uniform(-3, 3, n)
    ew = 2 * ts * b * g**2 * (1 + rng.uniform(0, 10, n))        # 2 ts b g^2 <= eps_w
    gain = ts * b * (gamma0 + g**2 / (ev + np.minimum(2 * ts * b * g**2, ew)))
    worst = float(np.max(gain))
    ok = proved and worst <= 1 + TOL
    yield Check(EQ, "(toolkit) with eps_s = eps_v + min(2 ts b (G_hat^T w)^2, eps_w): while 2 ts b (G_hat^T w)^2 <= eps_w "
                "and ts b gamma0 <= 1/2, ts b (gamma0 + (G_hat^T w)^2/eps_s) < 1", _ok[ok],
                f"on that branch eps_s = eps_v + 2 ts b g^2 and 1/2 - ts b g^2/eps_s = {tex(margin)} > 0 (SymPy), so "
                f"ts b K < ts b gamma0 + 1/2 <= 1; sampled on {n} random (ts, b, eps_v, gamma0, g, eps_w) in the "
                f"region: max ts b K = {worst:.12g} <= 1 (tolerance {TOL:g})",
                r"t_s b(\gamma_0 + g^2/\varepsilon_s) \leq 1", r"\tfrac12 - t_s b g^2/\varepsilon_s = " + tex(margin),
                corrected=_fails(ok))
    capped, uncapped = g_crit_sampled()
    solves = (is_zero(sample_condition_lhs(S.eps_v + EPS_W).subs(G_W, capped) - 1)
              and is_zero(sample_condition_lhs(width).subs(G_W, uncapped) - 1))
    grows = all(sp.factor(sp.diff(G_W**2 / w, G_W)).is_nonnegative for w in (width, S.eps_v + EPS_W))
    cap = g_cap()
    joins = is_zero((G_W**2 / width - G_W**2 / (S.eps_v + EPS_W)).subs(G_W, cap))
    m = sp.Rational(1, 2) + delta                                # 1 - ts b gamma0 >= 1/2
    gap = sp.expand(((capped**2 - cap**2) * TS * B_GAIN).subs(S.gamma0, (1 - m) / (TS * B_GAIN)))
    covers = bool(gap.is_positive)
    ok2 = solves and grows and joins and covers
    loop = sampled_loop_values(ctx.params, ctx.values)
    yield Check(EQ, "(toolkit) robust = \"sampled\" keeps the condition for every |G_hat^T w| <= g_crit_s, "
                "g_crit_s = sqrt((eps_v + eps_w)(1/(ts b) - gamma0)) when ts b gamma0 <= 1/2", _ok[ok2],
                "the per-sample robust gain ts b g^2/eps_s increases in g on both branches and is continuous at "
                "g_cap = sqrt(eps_w/(2 ts b)); each branch's root solves its boundary equation (SymPy), and with "
                f"1 - ts b gamma0 = 1/2 + delta: (g_crit_s^2 - g_cap^2) ts b = {tex(gap)} > 0, so the cap is "
                f"passed before the limit. This file: g_cap = {loop.g_cap:.6g}, g_crit_s = {_g(loop.g_crit_sampled)} "
                f"(uncapped-branch root when ts b gamma0 > 1/2: {tex(uncapped)})",
                r"g \leq g_{\mathrm{crit},s}", tex(sp.Eq(sp.Symbol(r"g_{\mathrm{crit},s}"), capped)),
                corrected=_fails(ok2))


@check
def lemma1_sampled(ctx: Context):
    """Lemma 1 with any width > 0, and kappa eps_s <= kappa (eps_v + eps_w)."""
    a = sp.Symbol("a", real=True)
    width = sp.Symbol(r"\varepsilon", positive=True)
    lhs, scaled = lemma1_any_width(a, width)
    identity = is_zero(lhs - scaled)
    x = sp.Symbol("x", positive=True)
    f = x * (1 - sp.tanh(x))
    peak = lemma1_at_argmax(sp.diff(f, x), x) == 0 and sp.simplify(lemma1_at_argmax(f, x) - sp.Symbol("W", positive=True)) == 0
    kap = float(lemma1_kappa())
    g = ctx.params.gains
    widths = np.linspace(g.eps_v, g.eps_v + ctx.params.controller.eps_w, 21)
    grid = np.linspace(-60.0, 60.0, 240_001)
    q = np.array([w * (np.abs(grid) - grid * np.tanh(grid)) for w in widths])   # a = w x
    worst = float(np.max(q / widths[:, None]))
    ok = identity and peak and float(q.min()) >= 0 and worst <= kap * (1 + TOL)
    yield Check(LEMMA, "0 <= |a| - a tanh(a/eps) <= kappa eps for every width eps > 0, so also for eps = eps_s",
                _ok[ok], "|a| - a tanh(a/eps) = eps f(a/eps), f(x) = |x| - x tanh x (SymPy: difference 0), whose "
                f"maximum kappa = W(1/e) = {kap:.10f} is Lemma 1's (f'(x*) = 0, f(x*) = W, as above) and does not "
                f"depend on eps; sampled for {len(widths)} widths in [eps_v, eps_v + eps_w] = [{widths[0]:.6g}, "
                f"{widths[-1]:.6g}]: min {float(q.min()):.3g}, max/eps {worst:.10f}. The bound holds pointwise in t, "
                "so a width that varies with G_hat^T w is allowed",
                r"|a| - a\tanh(a/\varepsilon_s) \leq \kappa\varepsilon_s", f"{tex(lhs)} = {tex(scaled)}",
                corrected=_fails(ok))
    delta = sp.Symbol("delta", nonnegative=True)
    es = eps_s()
    below = all(is_zero(sp.expand(S.eps_v + EPS_W - es.subs(G_W, gv) - gap))
                for gv, gap in ((sp.sqrt((EPS_W - delta) / (2 * TS * B_GAIN)), delta),
                                (sp.sqrt((EPS_W + delta) / (2 * TS * B_GAIN)), 0)))
    positive = bool(es.is_positive)
    rng = np.random.default_rng(RNG_SEED)
    s_g = rng.standard_normal(SAMPLES) * 10.0 ** rng.uniform(-6, 3, SAMPLES)
    s_vr = -s_g * np.tanh(s_g / rng.uniform(g.eps_v, g.eps_v + ctx.params.controller.eps_w, SAMPLES))
    ok2 = below and positive and float(np.max(s_vr)) <= 0
    yield Check(LEMMA, "kappa eps_s <= kappa (eps_v + eps_w), and (24)'s step s v_r <= 0 holds with eps_s", _ok[ok2],
                "min(2 ts b g^2, eps_w) <= eps_w on both branches (SymPy, at g^2 = (eps_w -+ delta)/(2 ts b)) and "
                "eps_s >= eps_v > 0; s v_r = -a tanh(a/eps_s) <= 0 with a = s G_hat^T w for any width (sampled "
                f"on {SAMPLES} points, max {float(np.max(s_vr)) + 0.0:.3g}), so (24)-(26) hold with kappa eps_s in "
                "place of kappa eps_v",
                r"\kappa\varepsilon_s \leq \kappa(\varepsilon_v + \varepsilon_w)",
                r"\varepsilon_s = " + tex(es), corrected=_fails(ok2))


@check
def theorem1_sampled_bound(ctx: Context):
    """Theorem 1 for the continuous-time law with width eps_s: mu2 gains kappa (eps_s - eps_v) <= kappa eps_w,
    mu1 unchanged; the tight form with lim sup(eps_s - eps_v), the cap as the worst case; the file's numbers."""
    gap = sp.simplify(eq30_bound_sampled() - eq30_bound())
    tail = comparison_tail()
    mu1 = sp.Symbol("mu_1", positive=True)
    ok = is_zero(gap - kappa * EPS_W) and bool(gap.is_nonnegative) and is_zero(tail - 1 / mu1)
    yield Check(THEOREM, "for the continuous-time law with width eps_s (robust = \"sampled\"), (30)-(31) hold with "
                "kappa eps_s(t) in place of kappa eps_v: lim sup V2 <= (mu2 + kappa lim sup(eps_s - eps_v))/mu1 <= "
                "(mu2 + kappa eps_w)/mu1, mu1 unchanged, and lim sup |s| <= sqrt(2 eta mu2_s/mu1)",
                _ok[ok], "Lemma 1 holds pointwise for the width eps_s(t), so V2' <= -mu1 V2 + mu2 + kappa (eps_s(t) - "
                "eps_v); the comparison solution weights an offset held from T on by int_T^t e^(-mu1 (t - tau)) dtau "
                f"-> {sp.sstr(tail)} (SymPy), which gives the tight form with L = lim sup(eps_s - eps_v), taken along a run "
                "(the simulation summary); the cap L <= eps_w is its worst case, the sampled (30) minus the paper's at "
                f"the cap being {tex(gap)} >= 0 with no term in s, p~ or G~ (mu1 = min(2 eta gamma0, h1 gamma1, "
                "h2 gamma2) unchanged). A guarantee of the continuous-time law, not of the sampled loop (Sampled loop "
                "checks: what the sampled loop inherits)",
                r"\mu_{2,s} = \mu_2 + \kappa\varepsilon_w",
                r"\limsup V_2 \leq (\mu_2 + \kappa\limsup(\varepsilon_s - \varepsilon_v))/\mu_1 \leq "
                r"(\mu_2 + \kappa\varepsilon_w)/\mu_1", corrected=_fails(ok))
    loop = sampled_loop_values(ctx.params, ctx.values)
    kw = float(lemma1_kappa()) * loop.eps_w
    num_ok = all(abs(r["mu2_sampled"] - r["mu2"] - kw) <= 1e-9 * max(1.0, r["mu2_sampled"])
                 and r["s_bound_sampled"] >= r["s_bound"] for r in loop.bounds.values())
    text = "; ".join(f"{reg}: mu2 = {r['mu2']:.6g} -> {r['mu2_sampled']:.6g}, bound {r['s_bound']:.6g} (L = 0) to "
                     f"{r['s_bound_sampled']:.6g} (L = eps_w)" for reg, r in loop.bounds.items())
    half = theorem1_sampled_tight(ctx.values, ctx.params, ctx.params.controller.regressor, loop.eps_w / 2)[1]
    yield Check(THEOREM, f"{ctx.params.scenario.name}: the widened mu2 and bound (23) of the continuous-time law with "
                "width eps_s, both regressors", _ok[num_ok],
                f"eps_w = {loop.eps_w:.6g} V rad/s, kappa eps_w = {kw:.6g}, eta = {ctx.values.eta:.6g}; {text}. The tight "
                f"bound sqrt(2 eta (mu2 + kappa L)/mu1) lies between them (L = eps_w/2: {half:.6g} for the "
                f"{ctx.params.controller.regressor} regressor); the simulation summary evaluates it with L observed "
                "along the run",
                r"\sqrt{2\eta(\mu_2 + \kappa L)/\mu_1},\ 0 \leq L \leq \varepsilon_w",
                r",\ ".join(f"{reg}: [{r['s_bound']:.6g}, {r['s_bound_sampled']:.6g}]" for reg, r in loop.bounds.items()),
                corrected=_fails(num_ok))
