"""A referee's pass over the text, beyond the equations, and the tightest Theorem 1 bound the proof supports.

Each finding is one check with its evidence: the quoted sentence, and what SymPy or the toolkit's
own run computes. The prose about the figures is compared with the toolkit's continuous-time run
of the file's scenario (derivation.closed_loop), never with the paper's figures, which the supplied
text lacks. Checks that quote Section 5's numbers or need that run apply to the paper's file only
(scenario.paper_section5); the proof's, the references' and the tight bound's apply to every file.
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from . import symbols as S
from .actuator import feedforward_along_reference, u_max_value
from .checks import Check, Context, check, tex
from .closed_loop import chattering, continuous_run, sampled_run
from .control_law import control_law
from .lyapunov import eq27_V2, lemma1_kappa
from .model import eq4_forces, eq5_linearize, eq5_printed
from .plant import NO_VALVE_RANGE, valve_range_declared
from .scenario import eq14_lambdas_of, physical_subs, scenario_values, theorem1_s_bound
from .tight_bound import (bracket_excess, envelope_identities, tight_bound, weighted_reduces_to_derived,
                          young_identity)

SAMPLED_WINDOW = 0.5   # s: the sampled loop is run over the start, where it chatters if it does


def _g(x: float) -> str:
    return f"{x:.6g}"


_NAMES = ((r"\hat{\mathcal{G}}_", "G_hat_"), (r"\hat{p}_", "p_hat_"), (r"\varphi_", "phi_"), (r"\dot{x}_{2d}", "x2d'"),
          ("x_{1d}", "x1d"), ("x_{2d}", "x2d"), (r"\dot{\theta}", "theta'"), (r"\varepsilon_0", "eps0"),
          ("omega_", "omega"))


def _text(expr) -> str:
    """An expression or symbol name as plain text for a detail (p_hat_2 for \\hat{p}_2, and so on)."""
    out = expr if isinstance(expr, str) else sp.sstr(expr)
    for old, new in _NAMES:
        out = out.replace(old, new)
    return out


def _run_label(params) -> str:
    return (f"the toolkit's run of {params.scenario.name} (continuous-time law with tanh, plant (7); "
            "not the paper's figure, which the supplied text lacks)")


def _periods(params, horizon: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The last two whole reference periods of the horizon (or its two last quarters if shorter)."""
    period = 2 * math.pi / params.reference.omega if params.reference.omega > 0 else horizon / 4
    if horizon < 2 * period:
        period = horizon / 4
    return (horizon - 2 * period, horizon - period), (horizon - period, horizon)


ON_REFERENCE = {S.x1: S.x1d, S.x2: S.x2d}   # e1 = e2 = 0


# ---------------------------------------------------------------------------------------------
# Section 5: what the figures are said to show

def _asymptotic(ctx: Context, run):
    p, val = ctx.params, ctx.values
    law = control_law(p.controller.regressor)
    on = ON_REFERENCE
    s0 = sp.simplify(law.s.subs(on))
    p_leak = sp.simplify(law.p_hat_dot.subs(on) + S.h1 * S.gamma1 * S.p_hat)
    g_leak = sp.simplify(law.g_hat_dot.subs(on) + S.h2 * S.gamma2 * S.g_hat)
    v_on = sp.simplify(law.v.subs(on))
    v_zero = sp.simplify(v_on.subs({x: 0 for x in S.p_hat}))
    leak_only = s0 == 0 and p_leak == sp.zeros(3, 1) and g_leak == sp.zeros(4, 1) and v_zero == 0
    u_ff = feedforward_along_reference(p, val.omega1, val.omega2)
    spread = float(np.max(u_ff) - np.min(u_ff))
    (a0, a1), (b0, b1) = _periods(p, p.simulation.horizon)
    m1, m2 = run.max_abs("e1", a0, a1), run.max_abs("e1", b0, b1)
    n1, n2 = run.max_abs("e2", a0, a1), run.max_abs("e2", b0, b1)
    impossible = leak_only and spread > 1e-9
    yield Check(
        "Section 5", "'Figures 2 and 3 show both angle signal and angular velocity signal may asymptotically track "
        "their desired trajectories'", "erratum" if impossible else "verified",
        "the math decides it for every value the paper leaves open: if e -> 0 then s -> 0, and at e = 0 (SymPy) "
        "(21)-(22) reduce to p_hat' = -h1 gamma1 p_hat, G_hat' = -h2 gamma2 G_hat (their forcing s phi, |s| w "
        f"vanishes) and v = {_text(v_on)} (v_r = 0), so p_hat, G_hat -> 0, v -> 0 and u = rho v + phi -> phi, "
        "a constant; but holding e = 0 needs u = u_ff(t) = (x2d' - omega1 x1d - d_s)/omega2, which sweeps "
        f"[{float(np.min(u_ff)):.4g}, {float(np.max(u_ff)):.4g}] V along y_d: with the leakage h1, h2 > 0 "
        f"the errors cannot converge to 0. In {_run_label(p)}: max |e1| = {m1:.4g} rad on [{a0:g}, {a1:g}] s "
        f"and {m2:.4g} rad on [{b0:g}, {b1:g}] s, max |e2| = {n1:.4g} and {n2:.4g} rad/s: a periodic error "
        "that does not decay",
        r"e_1, e_2 \to 0", rf"\limsup|e_1| > 0:\ u \to \phi \neq u_{{ff}}(t)",
        corrected=r"e_1, e_2 \text{ converge to a neighbourhood of } 0 \text{ (Theorem 1), not to } 0"
        if impossible else "")


def _neighbourhood(ctx: Context, run):
    p, val = ctx.params, ctx.values
    B = val.bounds[p.controller.regressor].s_bound
    lam = p.gains.lambda_s
    tau, T, ls = sp.symbols("tau T lambda_s", positive=True)
    kernel = sp.integrate(sp.exp(-ls * (T - tau)), (tau, 0, T))
    gain = sp.limit(kernel, T, sp.oo)
    half = p.simulation.horizon / 2
    e1m, e2m = run.max_abs("e1", half, p.simulation.horizon), run.max_abs("e2", half, p.simulation.horizon)
    ok = sp.simplify(gain - 1 / ls) == 0 and e1m <= B / lam and e2m <= 2 * B
    yield Check(
        "Section 5", "'The curves of angle tracking error and angular velocity tracking error ... converge to the "
        "neighbourhood of zero' (Figures 4 and 5)", "verified" if ok else "erratum",
        "Theorem 1 gives it: e1' = -lambda_s e1 + s (from s = lambda_s e1 + e2), so |e1(t)| <= e^(-lambda_s t)|e1(0)| "
        f"+ sup|s| int_0^t e^(-lambda_s (t - tau)) dtau and the kernel's integral tends to {_text(gain)} (SymPy): "
        f"lim sup |e1| <= B/lambda_s = {B / lam:.4g} rad and lim sup |e2| <= B + lambda_s B/lambda_s = {2 * B:.4g} "
        f"rad/s with B = {B:.6g} (the derived (23)). In {_run_label(p)}: max |e1| = {e1m:.4g} rad and max |e2| = "
        f"{e2m:.4g} rad/s on [{half:g}, {p.simulation.horizon:g}] s, inside",
        r"e_1, e_2 \to \text{neighbourhood of } 0",
        rf"\limsup|e_1| \leq B/\lambda_s = {B / lam:.4g},\ \limsup|e_2| \leq 2B = {2 * B:.4g}",
        corrected="" if ok else rf"\max|e_1| = {e1m:.4g}")


def _valve_text(p) -> str:
    """The valves' admissible |u| for the prose checks, or that the file declares no valve range."""
    return f"the valves' |u| <= {u_max_value(p):.4g} V" if valve_range_declared(p) else NO_VALVE_RANGE


def _smooth_input(ctx: Context, run):
    p = ctx.params
    law_tanh, law_tan = control_law(p.controller.regressor), control_law(p.controller.regressor, robust="tan")
    funcs = sorted({type(f).__name__ for f in law_tanh.v.atoms(sp.Function)})
    has_tan = any(isinstance(f, sp.tan) for f in law_tan.v.atoms(sp.Function))
    continuous = all(name in ("tanh", "Abs") for name in funcs) and not law_tanh.v.atoms(sp.sign)
    samp = sampled_run(p, SAMPLED_WINDOW)
    count, t0, t1 = chattering(samp)
    where = f"{count} samples in [{t0:.3g}, {t1:.3g}] s" if count else "none"
    half = p.simulation.horizon / 2
    yield Check(
        "Section 5", "'It can be seen that the signal of control input is smooth and continuous' (Figure 6)",
        "assumption",
        "which law drew Figure 6 the text cannot say. The law (18)-(20) with tanh is built from "
        f"{', '.join(funcs)}, sqrt and polynomials (SymPy atoms): continuous along the closed loop, and smooth except "
        "where v_a = 0 or x = 0 (|v_a| and ||x|| in w). With (20) as printed (tan) it has poles at s G_hat^T w/eps_v = "
        f"pi/2 + k pi{' (tan among its atoms)' if has_tan else ''}. In {_run_label(p)}: max |v| = "
        f"{run.max_abs('v', 0, p.simulation.horizon):.4g} V over the run and {run.max_abs('v', half, p.simulation.horizon):.4g} V "
        f"on [{half:g}, {p.simulation.horizon:g}] s against {_valve_text(p)}; the firmware step "
        f"at ts = {p.simulation.ts:g} s (robust = \"{p.controller.robust}\") chatters (v alternating in sign, jumps > 1 V) "
        f"on {where} of its first {SAMPLED_WINDOW:g} s, up to |v| = {samp.max_abs('v', 0, SAMPLED_WINDOW):.4g} V",
        r"v(t) \text{ smooth and continuous}", r"v \in C^0 \text{ (tanh, continuous time)}",
        assumption="Figure 6 shows the continuous-time law with tanh (the toolkit's reading of (20))",
        holds_for="the continuous-time law with tanh" + ("" if continuous else " (not shown: v has a discontinuous atom)")
        + "; not (20) as printed (tan: poles)" + (f"; not the step sampled at {p.simulation.ts:g} s (chatters)" if count else ""))


def _small(ctx: Context, run):
    p, val = ctx.params, ctx.values
    B = val.bounds[p.controller.regressor].s_bound
    half = p.simulation.horizon / 2
    s_obs = run.max_abs("s", half, p.simulation.horizon)
    amp = abs(p.reference.amplitude)
    yield Check(
        "Abstract", "'the filtering error of closed-loop system may converge to the small neighbour of origin' "
        "(also Sections 1 and 6)", "assumption",
        "'small' is not a property the math can decide. Theorem 1's neighbourhood for this file: lim sup |s| <= "
        f"{B:.4g} (the derived (23)), so lim sup |e1| <= {B / p.gains.lambda_s:.4g} rad, "
        f"{100 * B / p.gains.lambda_s / amp:.3g}% of the reference amplitude {amp:g} rad; in {_run_label(p)}: "
        f"max |s| = {s_obs:.4g} on [{half:g}, {p.simulation.horizon:g}] s, {s_obs / B:.2g} of the bound",
        r"|s| \to \text{small neighbourhood}", rf"\limsup|s| \leq {B:.4g},\ \limsup|e_1| \leq {B / p.gains.lambda_s:.4g}",
        assumption="'small' read as: the bound of Theorem 1 on lim sup |s|",
        holds_for=f"the bound {B:.4g} (lim sup |e1| <= {B / p.gains.lambda_s:.4g} rad) is what Theorem 1 gives; "
        "whether that is small is the reader's judgement")


@check
def referee_section5_prose(ctx: Context):
    """Section 5's claims about its figures, against the toolkit's continuous-time run (paper's file)."""
    if not ctx.params.scenario.paper_section5:
        return
    run = continuous_run(ctx.params)
    yield from _asymptotic(ctx, run)
    yield from _neighbourhood(ctx, run)
    yield from _smooth_input(ctx, run)
    yield from _small(ctx, run)


# ---------------------------------------------------------------------------------------------
# The proof: its remark on mu1 and the boundedness claim

@check
def referee_theorem1_remarks(ctx: Context):
    """'good control precision by choosing proper value of mu1', and 'all signals are bounded'."""
    p, val = ctx.params, ctx.values
    g, reg = p.gains, p.controller.regressor
    b = val.bounds[reg]
    q = sp.Symbol("q", positive=True)
    mu1, mu2, eta = sp.symbols("mu_1 mu_2 eta", positive=True)
    scaled = sp.sqrt(2 * eta * mu2 / (q * mu1))           # every gamma scaled by q: mu1 -> q mu1, mu2 unchanged
    to_zero = sp.limit(scaled, q, sp.oo) == 0
    rates = {"2 eta gamma0": 2 * val.eta * g.gamma0, "h1 gamma1": g.h1 * g.gamma1, "h2 gamma2": g.h2 * g.gamma2}
    binding = [k for k, x in rates.items() if math.isclose(x, b.mu1)]
    free = [k for k in rates if k not in binding]
    best = math.sqrt(2 * val.eta * b.mu2 / max(rates.values()))
    yield Check(
        "Theorem 1", "'we can get good control precision by choosing proper value of mu1'",
        "verified" if to_zero else "erratum",
        "mu2 = kappa eps_v + (h1/2)|p|^2 + (h2/2)|G|^2 holds no gamma, and mu1 = min(2 eta gamma0, h1 gamma1, "
        "h2 gamma2) scales with them: scaling gamma0, gamma1, gamma2 by q gives sqrt(2 eta mu2/(q mu1)) -> 0 as "
        f"q -> oo (SymPy). For this file mu1 = {b.mu1:.6g} is set by {' = '.join(binding)}"
        + (f", not by {', '.join(free)}" if free else "")
        + f" ({', '.join(f'{k} = {x:.6g}' for k, x in rates.items())}): raising only the non-binding gains leaves the "
        f"bound at {b.s_bound:.6g}; raising the binding ones up to {max(rates.values()):.6g} lowers it to {best:.6g}. "
        "The lever is the gains gamma with h and eps_v fixed (h1, h2 raise mu2 as well), and larger gains raise the "
        "sampled loop's gain (see Sampled loop)",
        r"\text{choose } \mu_1", r"\sqrt{2\eta\mu_2/(q\mu_1)} \to 0\ (q \to \infty)",
        corrected="" if to_zero else r"\mu_2 \text{ grows with } \mu_1")
    tau, T, ls = sp.symbols("tau T lambda_s", positive=True)
    kernel = sp.limit(sp.integrate(sp.exp(-ls * (T - tau)), (tau, 0, T)), T, sp.oo)
    yield Check(
        "Theorem 1", "'all signals are bounded ... we can check all signals in the closed-loop system are bounded'",
        "verified" if sp.simplify(kernel - 1 / ls) == 0 else "erratum",
        "the check the proof leaves to the reader, for the plant (7): V2 bounded gives s, p~ and G~ bounded; "
        f"e1' = -lambda_s e1 + s bounds e1 by |e1(0)| + sup|s|/lambda_s (kernel integral {_text(kernel)}, SymPy), "
        "e2 = s - lambda_s e1, x = e + x_d (y_d and its derivatives bounded), p_hat = p - p~ and G_hat = G - G~ "
        "(p constant: the toolkit's p3 := 0 for the paper's regressor, erratum at (27)), then phi, w, v_a, v_r and v",
        r"\text{all signals bounded}", r"|e_1| \leq |e_1(0)| + \sup|s|/\lambda_s,\ e_2 = s - \lambda_s e_1",
        corrected="")


# ---------------------------------------------------------------------------------------------
# Substitutions the proof makes without saying so: (16), (24), (25)

@check
def referee_silent_substitutions(ctx: Context):
    """(16) substitutes v = v_a + v_r, not the controller (18); (24) uses p~, G~ undefined; (25) prints tan."""
    s, rho, rmin, g0 = S.s, S.rho, S.rho_min, S.gamma0
    v18 = -g0 * s + S.v_a + S.v_r
    split = (s * S.v_a + (rho - rmin) / rmin * s * S.v_a + rho / rmin * s * (-g0 * s + S.v_r))
    ident = sp.simplify(rho / rmin * s * v18 - split) == 0
    drop = sp.factor(rho / rmin * s * (-g0 * s) - (-g0 * s**2))
    yield Check(
        "16", "'Substituting v = v_a + v_r into equation (15)', then (24): 'By substituting equation (18) into "
        "equation (17)'", "verified" if ident else "erratum",
        "(16)-(17) are derived for v = v_a + v_r, but the controller (18) is v = -gamma0 s + v_a + v_r, which (17) "
        "does not cover as written. Read with -gamma0 s + v_r in the place of v_r the split holds (SymPy: "
        "(rho/rho_min) s v - [s v_a + ((rho - rho_min)/rho_min) s v_a + (rho/rho_min) s (-gamma0 s + v_r)] = 0), and "
        f"(24) then drops (rho/rho_min) from -gamma0 s^2: the difference {_text(drop)} <= 0 needs rho >= rho_min "
        "(and s v_r <= 0, the unprinted step checked at (24))",
        r"v = v_a + v_r", r"v = -\gamma_0 s + v_a + v_r:\ v_r \to -\gamma_0 s + v_r \text{ in (16)-(17)}",
        corrected="" if ident else "split fails")
    phi = sp.Matrix(sp.symbols(r"\varphi_1:4", real=True))
    p_true = sp.Matrix(sp.symbols("p_1:4", real=True))
    v_a = -(S.p_hat.T * phi)[0]
    lhs = s * ((p_true.T * phi)[0] + v_a)
    good = sp.expand(lhs - s * ((p_true - S.p_hat).T * phi)[0]) == 0
    other = sp.factor(sp.expand(lhs - s * ((S.p_hat - p_true).T * phi)[0]))
    yield Check(
        "24", "(24) writes s p~^T phi and |s| G~^T w; p~ and G~ are defined nowhere", "assumption",
        "the only reading that makes (17) -> (24) hold: with v_a = -p_hat^T phi (19), s(p^T phi + v_a) - s p~^T phi "
        f"is 0 for p~ = p - p_hat (SymPy: {'0' if good else 'not 0'}), and {_text(other)} for p~ = p_hat - p; "
        "likewise G~ = G - G_hat in (24)'s add-and-subtract and in V2 (the signs of (27)-(29) follow from it)",
        r"\tilde p,\ \tilde{\mathcal{G}}", r"\tilde p = p - \hat p,\ \tilde{\mathcal{G}} = \mathcal{G} - \hat{\mathcal{G}}",
        assumption="p~ := p - p_hat, G~ := G - G_hat (estimation errors; not defined in the text)")
    x = sp.Symbol("x", real=True)
    at = 1.6
    val_tan = float((sp.Abs(x) - x * sp.tan(x)).subs(x, at))
    pole = sp.limit(x - x * sp.tan(x), x, sp.pi / 2, "+")
    kap = float(lemma1_kappa())
    yield Check(
        "25", "(24)-(26) as printed, with tan: |s| G_hat^T w - s G_hat^T w tan(s G_hat^T w/eps_v) <= 0.2785 eps_v",
        "erratum" if val_tan > 0.2785 else "verified",
        "(25) applies Lemma 1, a tanh bound, to the printed tan without saying so. With a = s G_hat^T w and x = a/eps_v "
        f"the printed left side is eps_v (|x| - x tan x): {val_tan:.4g} eps_v at x = {at} (> 0.2785 eps_v), and "
        f"{sp.sstr(pole)} as x -> pi/2 from above (SymPy). It holds with tanh (max {kap:.4f} eps_v, Lemma 1), the "
        "reading the toolkit verifies at (25) and uses in (20)",
        r"|a| - a\tan(a/\varepsilon_v) \leq 0.2785\,\varepsilon_v", rf"\sup_a = \infty\ (\text{{at }} a/\varepsilon_v = {at}: {val_tan:.4g})",
        corrected=r"|a| - a\tanh(a/\varepsilon_v) \leq \kappa\,\varepsilon_v,\ \kappa = W(e^{-1}) \leq 0.2785")
    yield Check(
        "25", "'By Lemma 1, we obtain' (25)", "erratum",
        "the paper has no Lemma 1: none is stated, and none of references [1]-[9] is cited for it. The bound it "
        f"needs is 0 <= |a| - a tanh(a/eps) <= kappa eps with kappa = W(1/e) = {kap:.7f} (0.2785 rounded up; "
        "derived at 'Lemma 1' above), the lemma of Polycarpou and Ioannou (Automatica 32(3), 1996) that robust "
        "adaptive designs cite",
        r"\text{Lemma 1}", r"0 \leq |a| - a\tanh(a/\varepsilon) \leq \kappa\varepsilon",
        corrected=r"\text{state Lemma 1: } 0 \leq |a| - a\tanh(a/\varepsilon) \leq W(e^{-1})\,\varepsilon \text{, and cite its source}")


# ---------------------------------------------------------------------------------------------
# Assumptions the proof needs but never states

@check
def referee_unstated_assumptions(ctx: Context):
    """(14) 'without loss of generality'; bounds on rho; rho(t) time-varying; ||x||; T in (1); (5) as exact."""
    p, val = ctx.params, ctx.values
    y = sp.Symbol("y", positive=True)
    lam = sp.symbols("lambda_0:3", positive=True)
    ratio = sp.limit((y**3 / S.eta) / (lam[0] + lam[1] * y + lam[2] * y**2), y, sp.oo)
    yield Check(
        "14", "'Without loss of generality, we assume' (14)", "erratum" if ratio == sp.oo else "verified",
        "(14) restricts the faults and the disturbance; it is not without loss of generality: for d_s = x2^3 (x1 = 0, "
        f"x2 = y) the ratio of |d_s/eta| to lambda0 + lambda1 y + lambda2 y^2 tends to {sp.sstr(ratio)} as y -> oo for "
        "every positive lambda's (SymPy), and an unbounded phi breaks it as well. It is an assumption: phi bounded and "
        "|d_s| at most quadratic in ||x|| (and, for the regressor phi = [e2, x1, 1], the reference acceleration "
        f"bounded, lumped into lambda0). {p.scenario.name} satisfies it (check at (14))",
        r"\text{w.l.o.g. } |\phi/\rho_{\min} + d_s/\eta| \leq \lambda_0 + \lambda_1\|x\| + \lambda_2\|x\|^2",
        r"d_s = x_2^3:\ \frac{|d_s/\eta|}{\lambda_0 + \lambda_1\|x\| + \lambda_2\|x\|^2} \to \infty",
        corrected=r"\text{Assumption: } \exists\,\lambda_0, \lambda_1, \lambda_2 \geq 0 \text{ with (14) (}\phi \text{ bounded, } |d_s| = O(\|x\|^2))")
    f = p.fault
    rho_bar = max(f.rho_inf, f.rho_inf + f.rho_amp)
    rb = sp.Symbol(r"\bar\rho", positive=True)
    beta_lim = sp.limit((rb - S.rho_min) / S.rho_min, rb, sp.oo)
    yield Check(
        "16", "beta := sup (rho - rho_min)/rho_min, with only 'rho >= rho_min > 0' assumed (Section 2)", "assumption",
        f"beta is finite only if rho is bounded above, which the paper never states: (rho_bar - rho_min)/rho_min -> "
        f"{sp.sstr(beta_lim)} as rho_bar -> oo (SymPy), and beta^2 enters |G|^2 in mu2. The rho(t) of {p.scenario.name} "
        f"stays <= {_g(rho_bar)}: beta = {val.beta:.6g}",
        r"\rho \geq \rho_{\min} > 0", rf"\rho_{{\min}} \leq \rho \leq \bar\rho = {_g(rho_bar)}",
        assumption=f"rho bounded above, rho <= rho_bar (this file: rho_bar = {_g(rho_bar)})",
        holds_for=f"(16)-(31) for every bounded rho; with this file's rho_bar, beta = {val.beta:.6g}")
    V2 = eq27_V2()
    no_rho = sp.diff(V2, S.rho) == 0
    yield Check(
        "6", "rho is written as a constant in (6)-(16), while the simulated fault rho(t) varies in time",
        "verified" if no_rho else "erratum",
        "the proof holds for a time-varying rho(t): V1 and V2 contain no rho (SymPy: dV2/drho = 0), so V2' has no "
        "rho' term; rho enters only pointwise, through rho/rho_min >= 1 at (24) and (rho - rho_min)/rho_min <= beta "
        "at (16)", r"\rho", r"\partial V_2/\partial\rho = 0", corrected="" if no_rho else "rho enters V2")
    yield Check(
        "14", "||x|| in (14) and w (written ||x_k|| in (17)): x and the norm are never defined", "assumption",
        "read as x = [x1, x2]^T with the Euclidean norm (control_law.x_norm). The derived lambda1 rests on |x2| <= ||x||, "
        "true for the 2-norm and the max-norm alike; the tight bound below also uses 2|x1 x2| <= ||x||^2, true for the "
        "2-norm only (x = (1, 1): |x1 x2| = 1 > ||x||_inf^2/2 = 0.5)",
        r"\|x\|", r"\|x\| = \sqrt{x_1^2 + x_2^2}",
        assumption="x = [x1, x2]^T, ||.|| Euclidean",
        holds_for="the derived bound: any norm with |x2| <= ||x||; the tight bound: the Euclidean norm")
    T = S.T
    F1, F2 = eq4_forces()
    printed = sp.solve(sp.Eq(T, S.J * S.theta_ddot + S.b_v * S.theta_dot + F1 * S.r - F2 * S.r + S.d), S.theta_ddot)[0]
    dT = sp.simplify(sp.diff(printed, T))
    yield Check(
        "1", "(1) has the driving moment T (Table 1), which (5)-(7) do not contain", "assumption",
        f"solved for theta'', (1) gives d theta''/dT = {sp.sstr(dT)} (SymPy), but (5) has no T: (5) follows from (1)-(4) "
        "only with T = 0 (or T lumped into d), which the text does not say; the toolkit reads (1) as the moment balance "
        "J theta'' + b_v theta' + d = (F1 - F2) r (check at (1))",
        r"T", r"T = 0", assumption="T = 0: no driving moment besides the muscles' (or T counted in d)")
    lin = eq5_linearize()
    rem = lin.remainder
    exact = sp.simplify(rem) == 0
    gain = sp.simplify(sp.diff(rem, S.u) / lin.omega2)
    num = physical_subs(p)
    at_ref = float(gain.subs(num).subs(S.theta, abs(p.reference.amplitude)))
    at_x0 = float(gain.subs(num).subs(S.theta, abs(p.initial.x1)))
    yield Check(
        "5", "'From equations (1)-(4), we have' theta'' = ... (5), an equality", "verified" if exact else "erratum",
        "(5) is the linearization of (1)-(4) at theta = 0, u = 0, not an identity: exactly, theta'' of (1)-(4) is (5) plus "
        f"{_text(rem)} (SymPy), an input gain omega2 (1 + {_text(gain)}): for this file +{100 * at_ref:.3g}% at "
        f"|theta| = {_g(abs(p.reference.amplitude))} rad (the reference) and +{100 * at_x0:.3g}% at x1(0) = "
        f"{_g(p.initial.x1)} rad. Theorem 1 is a theorem about (7), the linear model (erratum at Theorem 1)",
        r"\ddot\theta = \omega_1\theta + \omega_2 u + d_s", tex(sp.Eq(sp.Symbol(r"\ddot\theta"),
                                                                   S.omega1 * S.theta + S.omega2 * S.u + S.d_s + rem)),
        corrected="" if exact else r"\ddot\theta \approx \omega_1\theta + \omega_2 u + d_s \text{ (linearized at } \theta = u = 0)")


# ---------------------------------------------------------------------------------------------
# Section 5's parameters: printed but never used, and the one it needs but does not print

def _bound_with(p, val, *, omega2: float | None = None, rho_min: float | None = None, a_sin: float | None = None,
                a_sgn: float | None = None, k: float = 0.0) -> float:
    """The derived bound (23) with one input changed (arrays allowed for rho_min)."""
    f, dist, ref, g = p.fault, p.disturbance, p.reference, p.gains
    reg = p.controller.regressor
    rmin = f.rho_min if rho_min is None else rho_min
    eta = rmin * (val.omega2 if omega2 is None else omega2)
    rho_bar = max(f.rho_inf, f.rho_inf + f.rho_amp)
    beta = (rho_bar - rmin) / rmin
    lam0, lam1, lam2 = eq14_lambdas_of(max(abs(f.phi_min), abs(f.phi_max)), rmin,
                                       dist.a_sin if a_sin is None else a_sin, dist.a_sgn if a_sgn is None else a_sgn,
                                       eta, ref.amplitude, ref.omega, reg)
    return theorem1_s_bound(eta, val.omega1, g, (lam0, lam1 + k * 1.0, lam2), beta, reg)


@check
def referee_section5_parameters(ctx: Context):
    """b_v and c_u are printed in Section 5 but used by no printed equation; rho_min is needed but not printed."""
    p, val = ctx.params, ctx.values
    if not p.scenario.paper_section5:
        return
    ph, dist = p.physical, p.disturbance
    b_paper = val.bounds[p.controller.regressor].s_bound
    k = (ph.b_v / ph.J) / val.eta
    lin_printed5 = float(_bound_with(p, val, k=k))
    tight_printed5 = tight_bound(p, val, k=k).tight
    lin_derived5 = float(_bound_with(p, val, a_sin=dist.a_sin / ph.J, a_sgn=dist.a_sgn / ph.J, k=k))
    yield Check(
        "Section 5", f"b_v = {_g(ph.b_v)} is printed among the simulation's parameters", "assumption",
        "b_v enters the model only through d_s = -(b_v/J) theta' + d (5), and Section 5 gives the disturbance as "
        "'d_v', read by the toolkit as the d_s of (7): then b_v enters nothing that is simulated. If 'd_v' is the "
        f"external d of (1) instead, d_s gains -(b_v/J) x2 = -{_g(ph.b_v / ph.J)} x2 and lambda1 grows by "
        f"(b_v/J)/eta = {k:.6g}: Theorem 1's bound is {b_paper:.6g} (toolkit's reading), {lin_printed5:.6g} with "
        f"d_s = -(b_v/J) x2 + d_v (printed (5); {tight_printed5:.6g} with the tight lambda's below), "
        f"{lin_derived5:.6g} with d_s = -(b_v/J) x2 - d_v/J (derived (5))",
        rf"b_v = {_g(ph.b_v)}", r"d_s = d_v \text{ (b_v unused)}",
        assumption="'d_v' is the d_s of (7), so b_v is unused (the toolkit's reading)",
        holds_for=f"bound (23): {b_paper:.6g} (d_v = d_s), {lin_printed5:.6g} (d_v = d, printed (5)), "
        f"{lin_derived5:.6g} (d_v = d, derived (5))")
    printed = eq5_printed()
    uses = sorted({_text(str(x)) for key in ("omega1", "omega2") for x in printed[key].free_symbols})
    b_printed_w2 = float(_bound_with(p, val, omega2=val.omega2_printed))
    yield Check(
        "Section 5", f"c_u = {_g(ph.c_u)} is printed among the simulation's parameters", "assumption",
        f"no printed equation after (3) contains c_u: (5)'s omega1 and omega2 use {', '.join(uses)} (SymPy free "
        "symbols), the input entering with u0 where the derivation has c_u (erratum at (5)), and (6)-(31) use "
        "only omega1, omega2. Which omega2 drew "
        f"the figures the text cannot say: the derived omega2 = {val.omega2:.6g} gives the bound {b_paper:.6g}, "
        f"the printed omega2 = {val.omega2_printed:.6g} gives {b_printed_w2:.6g}",
        rf"c_u = {_g(ph.c_u)}", r"\omega_2 = 2c_0c_u r(c_1\varepsilon_0^2 + c_2\varepsilon_0 + c_3)/J",
        assumption="the simulation used the derived omega2, in which c_u enters",
        holds_for=f"bound (23): {b_paper:.6g} (derived omega2), {b_printed_w2:.6g} (printed omega2)")
    f = p.fault
    inf_rho = min(f.rho_inf, f.rho_inf + f.rho_amp)
    grid = np.linspace(inf_rho / 12, inf_rho, 12)
    bounds = np.asarray(_bound_with(p, val, rho_min=grid), dtype=float)
    decreasing = bool(np.all(np.diff(bounds) < 0))
    yield Check(
        "Section 5", "rho_min, which the design's eta = rho_min omega2 and beta need, is not printed", "assumption",
        f"the text gives rho(t) = {_g(f.rho_inf)} + {_g(f.rho_amp)} e^(-{_g(f.rho_rate)} t), whose infimum "
        f"{_g(inf_rho)} is the largest admissible rho_min (rho >= rho_min); any rho_min in (0, {_g(inf_rho)}] is "
        f"admissible, and no verdict of (13)-(31) depends on which (their numbers do). Theorem 1's bound "
        f"{'falls' if decreasing else 'varies'} as rho_min grows: {bounds[0]:.4g} at rho_min = {grid[0]:.3g}, "
        f"{bounds[len(grid) // 2 - 1]:.4g} at {grid[len(grid) // 2 - 1]:.3g}, {bounds[-1]:.6g} at {grid[-1]:.3g} "
        f"(the toolkit's choice, rho_min = {_g(f.rho_min)})",
        r"\rho_{\min}", rf"\rho_{{\min}} = \inf\rho = {_g(inf_rho)}",
        assumption=f"rho_min = {_g(f.rho_min)} = inf rho(t) (not printed)",
        holds_for=f"rho_min in (0, {_g(inf_rho)}]: bound (23) from {bounds[-1]:.4g} (rho_min = {grid[-1]:.3g}) to "
        f"{bounds[0]:.4g} (rho_min = {grid[0]:.3g})" + ("" if decreasing else " (not monotone)"))


# ---------------------------------------------------------------------------------------------
# The references

# As printed: the citations in order of appearance, and each entry's title, as the text gives them.
CITED = ((1, 2), (3,), (4,), (5,), (6,), (7,), (8, 9))
TITLES = {
    3: "Advanced nonlinear PID-based antagonistic control for pneumatic muscle actuators",
    4: "Tracking control of pneumatic artificial muscle actuators based on sliding mode and non-linear disturbance observer",
    5: "Output feedback control for pneumatic muscle joint system with saturation input",
    6: "An iterative fuzzy controller for pneumatic muscle driven rehabilitation robot",
    7: "Angle tracking robust learning control for pneumatic artificial muscle systems",
    8: "Robust model-based fault diagnosis for dynamic systems",
    9: "Fault tolerant cooperative control for a class of nonlinear multi-agent systems",
}
# What Section 1 says each one does, with the words that should appear in its title
SAID = {
    3: ("PID control algorithm for PAM systems", ("pid",)),
    4: ("sliding mode control and disturbance observer", ("sliding mode", "disturbance observer")),
    5: ("output-feedback adaptive control for PAM systems with saturation input", ("output feedback", "adaptive", "saturation")),
    6: ("iterative fuzzy control for pneumatic muscle driven rehabilitation robot", ("iterative fuzzy", "rehabilitation")),
    7: ("an adaptive learning control algorithm for a PAM actuated mechanism", ("adaptive", "learning")),
    8: ("performance degradation of PAM systems once faults occur", ("pneumatic", "fault")),
    9: ("performance degradation of PAM systems once faults occur", ("pneumatic", "fault")),
}
PAGES = {5: (3901, 83906), 7: (142232, 142238), 1: (4566, 4576), 2: (969, 979), 3: (6926, 6937), 4: (2058, 2070),
         6: (8128, 8137), 9: (271, 277)}


@check
def referee_references(ctx: Context):
    """Numbering and order, page ranges, and the claims Section 1 attributes to each reference."""
    first = []
    for group in CITED:
        first += [n for n in group if n not in first]
    in_order = first == list(range(1, 10))
    yield Check("References", "references [1]-[9] are numbered in order of first citation, each cited",
                "verified" if in_order else "erratum",
                f"Section 1 cites {', '.join('[' + ','.join(map(str, g)) + ']' for g in CITED)}: first citations "
                f"{first}", "", ", ".join(map(str, first)), corrected="" if in_order else "renumber")
    spans = {n: hi - lo + 1 for n, (lo, hi) in PAGES.items()}
    odd = {n: s for n, s in spans.items() if s > 100}
    others = sorted(s for n, s in spans.items() if n not in odd)
    yield Check("References", "[5] Cai et al., IEEE Access 8(1), 3901-83906 (2020)", "erratum" if odd else "verified",
                f"the printed range spans {spans[5]} pages; the other entries span {others[0]}-{others[-1]}. A start page "
                "missing a digit: 83901-83906 (6 pages) is the likely reading", "3901-83906", "83901-83906",
                corrected="83901-83906" if odd else "")
    missing = {n: [w for w in words if w not in TITLES[n].lower().replace("-", " ")] for n, (_, words) in SAID.items()}
    bad = {n: m for n, m in missing.items() if m}
    no_fault = all("fault" not in TITLES[n].lower() for n in range(3, 8))
    yield Check(
        "References", "the claims Section 1 attributes to [3]-[9]", "assumption",
        "only the titles are in the text, so the claims are compared with them (the cited works are not at hand): "
        + "; ".join(f"[{n}] is said to give '{SAID[n][0]}', its title lacks {', '.join(repr(w) for w in m)}"
                    for n, m in bad.items())
        + " ([8] is on fault diagnosis of dynamic systems, [9] on multi-agent systems: general works for a claim "
        "about PAM systems); [6] is 'Xie et al.' for two authors; 'None of above results has considered ... faults' "
        + ("agrees with" if no_fault else "is contradicted by") + " the titles of [3]-[7]"
        + (", none of which names a fault" if no_fault else ""),
        "", ", ".join(f"[{n}]" for n in bad), assumption="the titles stand for the works' content")
    yield Check(
        "References", "[8] Jie, C. and Patton, R. J., 'Robust model-based fault diagnosis for dynamic systems', "
        "The International Series on Asian Studies in Computer and Information Science, (1999)", "assumption",
        "a book entry without publisher or place; its first author is usually cited as Chen, J. (given name Jie; "
        "Kluwer, 1999): the text alone cannot settle it", "Jie, C.", "Chen, J.",
        assumption="the book is Chen and Patton (Kluwer, 1999)")


# ---------------------------------------------------------------------------------------------
# The tightest Theorem 1 bound (derivation/tight_bound.py), as a check

def _units_numbers(ctx: Context, fn) -> str:
    """fn(params, values) under the other units reading of the paper's file, for holds_for."""
    from .sensitivity import units_variant
    other = "SI" if ctx.params.scenario.length_unit == "cm" else "cm"
    q = units_variant(ctx.params, other)
    return f"{fn(q, scenario_values(q)):.6g} ({other} reading)"


@check
def tight_theorem1_bound(ctx: Context):
    """(toolkit) the lambda's of (14) and Young's weights of (28)-(29) that minimize (23), beside the paper's."""
    p, val = ctx.params, ctx.values
    reg = p.controller.regressor
    b = val.bounds[reg]
    try:
        t = tight_bound(p, val)
        other = tight_bound(p, val, "reference" if reg == "paper" else "paper")
    except Exception as exc:     # a numeric root finder that does not converge for this file's numbers
        yield Check("23", "(toolkit's improvement) the lambda's of (14) and Young's weights of (28)-(29) that "
                    "minimize (23)", "assumption",
                    f"not computed for {p.scenario.name}: the optimization's numeric step failed "
                    f"({type(exc).__name__}: {str(exc)[:120]}); the paper's bound {b.s_bound_printed:.6g} and the "
                    f"derived {b.s_bound:.6g} stand", "", "")
        return
    ids = envelope_identities()
    steps_ok = all(ids.values()) and young_identity() and weighted_reduces_to_derived()
    excess = bracket_excess(p, val, t.lambdas.lam, reg)
    chain = (t.tight <= t.best_lambda * (1 + 1e-12) and t.best_lambda <= t.quadratic * (1 + 1e-12)
             and t.quadratic <= t.linear * (1 + 1e-12) and math.isclose(t.linear, b.s_bound, rel_tol=1e-9)
             and t.floor <= t.tight * (1 + 1e-12))
    ok = steps_ok and t.lambdas.margin >= -1e-10 and excess <= 1e-9 and chain
    l0, l1, l2 = t.lambdas.lam
    c1, c2 = t.weights.c
    extra = {}
    if p.scenario.paper_section5:
        from .sensitivity import units_assumption
        extra = dict(assumption=units_assumption(p),
                     holds_for="the verdict (tight <= derived <= printed) for every reading and eps0, since the paper's "
                     f"choices are feasible in the minimization; the number: {t.tight:.6g} (file's reading), "
                     + _units_numbers(ctx, lambda q, v: tight_bound(q, v).tight))
    yield Check(
        "23", "(toolkit's improvement, not in the paper) the lambda's of (14) and Young's weights of (28)-(29) chosen to "
        f"minimize (23): lim sup |s| <= {t.tight:.6g}, against the paper's printed {b.s_bound_printed:.6g} and the "
        f"derived {b.s_bound:.6g}", "verified" if ok else "erratum",
        f"{reg} regressor. Steps, each checked: |sin x1||x2| <= min(||x||, ||x||^2/2) (SymPy: x - sin x = 0 at 0 with "
        "derivative 2 sin^2(x/2); n^2 - 2|x1||x2| = (|x1| - |x2|)^2), so the bracket of (14) is <= C + a min(n, n^2/2) "
        f"with C = {t.C:.6g}, a = {t.a:.6g}; the least-norm lambda above that envelope (a QP solved exactly: KKT at "
        f"n = {', '.join(f'{x:g}' for x in t.lambdas.points)}, then covering every n > 0 with margin "
        f"{'0 to rounding' if abs(t.lambdas.margin) < 1e-12 else f'{t.lambdas.margin:.3g}'}) is "
        f"({l0:.6g}, {l1:.6g}, {l2:.6g}), sampled against the bracket on 400000 states: max excess {excess:.3g} <= 0; "
        "Young's h x~^T x <= (h c/2)|x~|^2 + (h/(2c))|x|^2 (SymPy: the difference is (h/2)|sqrt(c) x~ - x/sqrt(c)|^2; "
        "c = 1 gives the derived (30)) with the best weights c = "
        f"({c1:.6g}, {c2:.6g}) (F = mu2/mu1 convex, F'(mu1) = 0 by SymPy's roots): mu1 = {t.mu1:.6g}, mu2 = {t.mu2:.6g}. "
        f"Bound (23): printed {b.s_bound_printed:.6g} -> derived {b.s_bound:.6g} -> |sin x1 x2| <= ||x||^2/2 "
        f"{t.quadratic:.6g} -> least-norm lambda {t.best_lambda:.6g} -> with Young's weights {t.tight:.6g}; no lambda goes "
        f"below {t.floor:.6g} (lambda0 >= C is forced as ||x|| -> 0). The {other.regressor} regressor: {other.linear:.6g} -> "
        f"{other.tight:.6g}",
        rf"\limsup|s| \leq \sqrt{{2\eta\mu_2/\mu_1}} = {b.s_bound_printed:.6g}",
        rf"\limsup|s| \leq {t.tight:.6g}\ (\lambda = ({l0:.4g}, {l1:.4g}, {l2:.4g}),\ c = ({c1:.4g}, {c2:.4g}))",
        corrected="" if ok else rf"\limsup|s| \leq {b.s_bound:.6g}", **extra)
    f = p.fault
    if reg != "paper" or f.phi_mode != "constant":
        return
    q = max(abs(f.phi_min), abs(f.phi_max)) / f.rho_min
    moved = tight_bound(p, val, "paper", C=t.C - q, p=(b.p[0], b.p[1], q))
    excess0 = bracket_excess(p, val, moved.lambdas.lam, reg, phi_scale=0.0)
    yield Check(
        "23", "(toolkit, if phi is constant) phi/rho_min moved from lambda0 into p3, the estimate of the regressor's "
        f"constant entry: lim sup |s| <= {moved.tight:.6g}", "assumption",
        "with phi = [e2, x1, 1] and a constant phi the proof may take p = [lambda_s, omega1, 0]/eta + [0, 0, phi/rho_min] "
        f"(constant, as (27) needs) and leave lambda0 = {t.C - q:.6g} to the disturbance and the reference; the worst "
        f"case |phi| = {max(abs(f.phi_min), abs(f.phi_max)):g} gives p3 = {q:.6g}. Bound (23): {moved.linear:.6g} with "
        f"the derived lambda's, {moved.tight:.6g} tight (bracket without phi sampled: max excess {excess0:.3g} <= 0). "
        "A phi redrawn in time stays in lambda0",
        r"\lambda_0 \ni |\phi|/\rho_{\min}", rf"p_3 = \phi/\rho_{{\min}}:\ \limsup|s| \leq {moved.tight:.6g}",
        assumption=f"phi constant in time (phi_mode = \"{f.phi_mode}\"; the paper: 'a random number')",
        holds_for=f"every constant phi in [{_g(f.phi_min)}, {_g(f.phi_max)}]; not a phi redrawn in time")
