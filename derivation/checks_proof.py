"""Checks of the design and proof: eqs (13)-(31), Lemma 1 and Theorem 1."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import sympy as sp

from . import symbols as S
from .checks import Check, Context, check, compare, compare_bound, is_zero, plain, tex
from .control_law import control_law, eq21_22_sampled_update
from .lyapunov import (KAPPA_PRINTED, G_vec, dot, eq13_p, eq13_p_printed, eq16_split, eq17_G_w,
                       eq24_lines, eq27_printed_lines, eq27_V2_dot_bound, eq28_29_lines, eq30_bound,
                       kappa, lemma1_at_argmax, lemma1_kappa, p_vec,
                       theorem1_bound_printed, theorem1_comparison)
from .scenario import eq14_lambdas
from .sensitivity import units_assumption, units_range

RNG_SEED = 20261212   # dense sampling is reproducible: the same points on every run
SAMPLES = 200_000
TOL = 1e-12           # relative tolerance of sampled inequalities (float64 rounding of the terms)


def _rng() -> np.random.Generator:
    return np.random.default_rng(RNG_SEED)


@check
def eq13_V1_dot_split(ctx: Context):
    """Eq (13): V1' = s p^T phi + s(phi/rho_min + d_s/eta) + (rho/rho_min) s v, p derived."""
    p, residual = eq13_p("paper")
    yield Check("13", "V1' = s p^T phi + s(phi/rho_min + d_s/eta) + (rho/rho_min) s v",
                "verified" if residual == 0 else "erratum",
                "s s'/eta with s' from (9) and eta = rho_min omega2 splits exactly into the three printed "
                "groups (phi omega2/eta = phi/rho_min, rho omega2/eta = rho/rho_min)",
                r"\dot V_1 = s p^T\varphi + s\left(\frac{\phi}{\rho_{\min}} + \frac{d_s}{\eta}\right) + \frac{\rho}{\rho_{\min}} s v",
                f"residual = {tex(residual)}", corrected="" if residual == 0 else tex(residual))
    phi = sp.Matrix([S.e2, S.x1, 1])
    left = sp.simplify(S.s * ((eq13_p_printed() - p).T * phi)[0])
    yield compare("13", "p = [lambda_s/eta, -omega1/eta, -x2d'/eta]", eq13_p_printed(), p, lhs="p",
                  ok="p matches", bad=f"V1' contains +s omega1 x1/eta (from (9)), so p2 = +omega1/eta: the printed p "
                  f"(and the first line of (13)) is off by s (p_printed - p)^T phi = {sp.sstr(left)}, so (13) is false "
                  "as printed. The sign changes neither the controller (p is estimated, and p_hat_2 adapts to either "
                  "sign) nor Theorem 1's ||p||^2 (p2^2 is the same either way)")
    yield Check("13", "'By taking the time derivative of V_2, we get' (13)", "erratum",
                "(13) is the derivative of V1; V2 is defined only after (26)", r"\dot V_2", r"\dot V_1",
                corrected=r"\dot V_1")


@check
def eq14_15_bound(ctx: Context):
    """Eq (14): lambda0..2 that the scenario's faults and disturbance need; (15) follows from it."""
    prm, val = ctx.params, ctx.values
    rng = _rng()
    x = np.concatenate([rng.uniform(-20, 20, (SAMPLES, 2)),
                        rng.standard_normal((SAMPLES, 2)) * 10.0 ** rng.uniform(-6, 1, (SAMPLES, 1))])
    phi = rng.uniform(prm.fault.phi_min, prm.fault.phi_max, len(x))
    phi[:4] = [prm.fault.phi_min, prm.fault.phi_max, prm.fault.phi_min, prm.fault.phi_max]
    d_s = prm.disturbance.a_sin * np.sin(x[:, 0]) * x[:, 1] + prm.disturbance.a_sgn * np.sign(x[:, 0] * x[:, 1])
    xn = np.hypot(x[:, 0], x[:, 1])
    ref = prm.reference
    x2d_dot = -ref.amplitude * ref.omega**2 * np.cos(rng.uniform(0, 2 * math.pi, len(x)))
    worst = {}
    for regressor, extra in (("reference", 0.0), ("paper", -x2d_dot / val.eta)):
        lam0, lam1, lam2 = eq14_lambdas(prm, val.eta, regressor)
        lhs = np.abs(phi / prm.fault.rho_min + d_s / val.eta + extra)
        rhs = lam0 + lam1 * xn + lam2 * xn**2
        worst[regressor] = float(np.max(lhs - rhs * (1 + TOL)))
    ok = all(w <= 0 for w in worst.values())
    G = val.bounds["reference"].G
    yield Check("14", "|phi/rho_min + d_s/eta| <= lambda0 + lambda1 ||x|| + lambda2 ||x||^2 for some constants",
                "verified" if ok else "erratum",
                f"{prm.scenario.name}: |phi| <= {max(abs(prm.fault.phi_min), abs(prm.fault.phi_max)):.6g}, |d_s| <= "
                f"{abs(prm.disturbance.a_sin):.6g} ||x|| + {abs(prm.disturbance.a_sgn):.6g}, so lambda0 = "
                f"{G[0]:.6g}, lambda1 = {G[1]:.6g}, lambda2 = 0 (the paper asks lambda2 > 0; 0 is the tightest "
                f"and the proof needs only >= 0); paper's regressor: lambda0 = "
                f"{val.bounds['paper'].G[0]:.6g} (with |x2d'|/eta); sampled on {2 * SAMPLES} states, max "
                f"excess {max(worst.values()):.3g} <= 0",
                r"\left|\frac{\phi}{\rho_{\min}} + \frac{d_s}{\eta}\right| \leq \lambda_0 + \lambda_1\|x\| + \lambda_2\|x\|^2",
                rf"\lambda_0 = {G[0]:.6g},\ \lambda_1 = {G[1]:.6g},\ \lambda_2 = 0",
                corrected="" if ok else "bound fails",
                **(dict(assumption=units_assumption(prm),
                        holds_for="the verdict for every eta > 0, so every reading and eps0 (|a_sin sin(x1) x2| <= "
                                  "|a_sin| ||x|| and |phi| <= max |phi| do not use eta); the numbers: "
                                  + units_range(prm, ("eta",))) if prm.scenario.paper_section5 else {}))
    yield Check("15", "V1' <= s p^T phi + |s|(lambda0 + lambda1||x|| + lambda2||x||^2) + (rho/rho_min) s v",
                "verified", "from (13) and (14): s a <= |s||a| for the bracket a of (13)",
                r"\dot V_1 \leq s p^T\varphi + |s|(\lambda_0 + \lambda_1\|x\| + \lambda_2\|x\|^2) + \frac{\rho}{\rho_{\min}}sv",
                r"s\,a \leq |s|\,|a|")


@check
def eq16_17_split(ctx: Context):
    """Eqs (16)-(17): the split of rho/rho_min s v and the bound with beta; G^T w."""
    lhs, printed = eq16_split()
    yield compare("16", "(rho/rho_min) s (v_a + v_r) = s v_a + (rho/rho_min) s v_r + ((rho - rho_min)/rho_min) s v_a",
                  printed, lhs, ok="identity (difference simplifies to 0)", bad="split is wrong")
    t = np.linspace(0.0, 200.0, 200_001)
    f = ctx.params.fault
    ratio = (f.rho_inf + f.rho_amp * np.exp(-f.rho_rate * t) - f.rho_min) / f.rho_min
    ok = bool(np.all(ratio >= -TOL) and np.all(ratio <= ctx.values.beta * (1 + TOL)))
    yield Check("16", "((rho - rho_min)/rho_min) s v_a <= beta |s| |v_a|, beta = sup (rho - rho_min)/rho_min",
                "verified" if ok else "erratum",
                f"0 <= (rho(t) - rho_min)/rho_min <= beta = {ctx.values.beta:.6g} on t in [0, 200] s "
                f"(the rho of {ctx.params.scenario.name}), so the term is at most beta |s||v_a|",
                r"\beta := \sup\frac{\rho - \rho_{\min}}{\rho_{\min}}", rf"\beta = {ctx.values.beta:.6g}",
                corrected="" if ok else "beta bound fails")
    n, va = sp.symbols("n a", nonnegative=True)
    gw, printed_sum = eq17_G_w(n, va)
    yield compare("17", "G^T w(x, v_a) = lambda0 + lambda1 ||x|| + lambda2 ||x||^2 + beta |v_a|", printed_sum, gw,
                  ok="identity with G = [lambda0, lambda1, lambda2, beta], w = [1, ||x||, ||x||^2, |v_a|]",
                  bad="G^T w differs")
    yield Check("17", "w(x, v_p) = [1, ||x_k||, ||x_k||^2, |v_a|]", "erratum",
                "v_p and x_k are defined nowhere; w is a function of x and v_a, as (17)-(22) use it",
                r"w(x, v_p) = [1, \|x_k\|, \|x_k\|^2, |v_a|]^T", r"w(x, v_a) = [1, \|x\|, \|x\|^2, |v_a|]^T",
                corrected=r"w(x, v_a) = [1, \|x\|, \|x\|^2, |v_a|]^T")


def _lemma_quantity(x: np.ndarray, fn) -> np.ndarray:
    """(|a| - a f(a/eps))/eps with x = a/eps."""
    return np.abs(x) - x * fn(x)


@check
def eq20_robust_term(ctx: Context):
    """Eq (20): v_r is printed with tan; Lemma 1 and the smoothness claim need tanh."""
    x = 1.6   # a/eps just past the first pole pi/2 of tan
    with_tan = float(_lemma_quantity(np.array([x]), np.tan)[0])
    kap = float(lemma1_kappa())
    law = control_law("paper")
    where = "Section 5's " if ctx.params.scenario.paper_section5 else "the paper's "   # its simulation's claim
    yield Check("20", "v_r = -G_hat^T w tan(s G_hat^T w / eps_v)", "erratum",
                f"with tan, Lemma 1's (|a| - a tan(a/eps))/eps is unbounded (at a/eps = {x}: {with_tan:.4g} > "
                f"{kap:.4f}) and v_r has poles at s G_hat^T w/eps_v = pi/2 + k pi, contradicting (25) and "
                f"{where}'smooth and continuous' input; the toolkit uses tanh in every variant",
                r"v_r = -\hat{\mathcal{G}}^T w \tan\left(\frac{s\hat{\mathcal{G}}^T w}{\varepsilon_v}\right)",
                r"v_r = -\hat{\mathcal{G}}^T w \tanh\left(\frac{s\hat{\mathcal{G}}^T w}{\varepsilon_v}\right)",
                corrected=tex(sp.Eq(S.v_r, law.v_r.subs(law.g_w, sp.Symbol(r"\hat{\mathcal{G}}^T w")))))


@check
def eq18_22_law(ctx: Context):
    """Eqs (18)-(22): the law uses only measured or known signals; G_hat stays non-negative."""
    unknown = {S.rho, S.rho_min, S.phi, S.d_s, S.d, S.omega1, S.omega2, S.eta, S.c0, S.c1, S.c2, S.c3,
               S.c_u, S.u0, S.J, S.r, S.l0, S.b_v, S.eps0, S.lambda0, S.lambda1, S.lambda2, S.beta}
    for regressor in ("paper", "reference"):
        law = control_law(regressor)
        used = set().union(law.v.free_symbols, *(e.free_symbols for e in (*law.p_hat_dot, *law.g_hat_dot)))
        leaked = sorted(str(x) for x in used & unknown)
        yield Check("18-22", f"the controller needs no unknown quantity ({regressor} regressor)",
                    "verified" if not leaked else "erratum",
                    "v, p_hat', G_hat' depend only on x1, x2, the reference, the estimates and the gains"
                    + (f"; but on {leaked}" if leaked else ""),
                    "", ", ".join(sorted(tex(x) for x in used)), corrected=", ".join(leaked))
    law = control_law("paper")
    nonneg = all(sp.ask(sp.Q.nonnegative(e)) or e.is_nonnegative for e in law.w)
    yield Check("22", "G_hat' = gamma2 |s| w - h2 gamma2 G_hat", "verified" if nonneg else "erratum",
                "every entry of w is >= 0, so G_hat_i' >= -h2 gamma2 G_hat_i and G_hat(0) >= 0 keeps G_hat >= 0 "
                "for all t (a property the firmware may rely on; the proof does not need it)",
                r"\dot{\hat{\mathcal{G}}} = \gamma_2|s|w - h_2\gamma_2\hat{\mathcal{G}}", r"w \geq 0",
                corrected="" if nonneg else "w has a negative entry")


@check
def eq21_22_sampled(ctx: Context):
    """Not in the paper: the firmware's sampled form of (21)-(22), exact leakage step verified."""
    x0, a, b, tau, ts = sp.symbols("x_0 a b tau t_s", positive=True)
    exact = eq21_22_sampled_update(sp.Matrix([x0]), a, sp.Matrix([b]), tau, "exact")[0]
    ode_ok = is_zero(sp.diff(exact, tau) - (b - a * exact).rewrite(sp.exp)) and is_zero(exact.subs(tau, 0) - x0)
    euler = eq21_22_sampled_update(sp.Matrix([x0]), a, sp.Matrix([b]), ts, "euler")[0]
    taylor_ok = is_zero(sp.series(exact.subs(tau, ts).rewrite(sp.exp), ts, 0, 2).removeO() - euler)
    ok = ode_ok and taylor_ok
    yield Check("21-22", "(toolkit) the sampled estimate update with s phi and |s| w held over ts",
                "verified" if ok else "erratum",
                "x + (1 - e^(-a tau))(b/a - x) solves x' = b - a x with x(0) = x, so discretization = \"exact\" "
                "integrates the leakage exactly; its first-order Taylor term in ts is the Euler step",
                "", tex(sp.Eq(sp.Symbol(r"\hat x(t_s)"), exact.subs(tau, ts))), corrected="" if ok else "fails")


@check
def eq24_proof_steps(ctx: Context):
    """Eq (24): substituting (18) into (17), and the two add-and-subtract identities."""
    rng = _rng()
    a = np.concatenate([rng.standard_normal(SAMPLES) * 10.0 ** rng.uniform(-8, 3, SAMPLES),
                        np.linspace(-50, 50, 10_001)])
    s_vr_tanh = -a * np.tanh(a)          # s v_r / eps_v with a = s G_hat^T w / eps_v
    s_vr_tan = -a * np.tan(a)
    ok = bool(np.all(s_vr_tanh <= 0))
    yield Check("24", "substituting v = -gamma0 s + v_a + v_r into (17) gives the first line of (24)",
                "verified" if ok else "erratum",
                "an unprinted step: (17) carries (rho/rho_min) s v, and rho/rho_min >= 1 is dropped from "
                "-gamma0 s^2 and from s v_r (the tightest bound uniform in the unknown rho >= rho_min: equality at "
                "rho = rho_min); valid because s v_r = -a tanh(a/eps_v) <= 0 (tanh is odd and "
                f"increasing; sampled on {len(a)} points, max {float(np.max(s_vr_tanh)) + 0.0:.3g}). With the printed tan "
                f"it fails (max of -a tan a on the same points: {float(np.max(s_vr_tan)):.3g} > 0)",
                r"\frac{\rho}{\rho_{\min}} s(-\gamma_0 s + v_r) \leq -\gamma_0 s^2 + s v_r",
                r"s v_r = -a\tanh(a/\varepsilon_v) \leq 0,\ \rho/\rho_{\min} \geq 1",
                corrected="" if ok else "fails")
    lines = eq24_lines()
    same = is_zero(lines[0] - lines[1]) and is_zero(lines[1] - lines[2])
    yield Check("24", "the three right-hand sides of (24) are equal (add and subtract |s| G_hat^T w; G~ = G - G_hat)",
                "verified" if same else "erratum", "differences simplify to 0 with the components of G, G_hat, w",
                tex(lines[2]), tex(lines[0]), corrected="" if same else tex(lines[0]))


@check
def lemma1(ctx: Context):
    """Lemma 1 / eq (25): the constant 0.2785 in closed form, and the inequality chain of (25)."""
    x = sp.Symbol("x", positive=True)
    f = x * (1 - sp.tanh(x))
    stationary = lemma1_at_argmax(sp.diff(f, x), x)
    value = lemma1_at_argmax(f, x)
    kap = lemma1_kappa()
    kap_f = float(kap)
    grid = np.linspace(-60.0, 60.0, 2_400_001)
    q = _lemma_quantity(grid, np.tanh)
    fine = np.linspace(0.5, 0.75, 250_001)
    q_fine = _lemma_quantity(fine, np.tanh)
    ok = (stationary == 0 and sp.simplify(value - sp.Symbol("W", positive=True)) == 0
          and float(q.min()) >= 0.0 and float(q.max()) <= kap_f * (1 + TOL)
          and abs(float(q_fine.max()) - kap_f) < 1e-9 and KAPPA_PRINTED >= kap)
    status = "erratum" if not ok else "verified" if KAPPA_PRINTED == kap else "looser"
    excess = float(KAPPA_PRINTED - kap)
    yield Check("Lemma 1", "0 <= |a| - a tanh(a/eps) <= 0.2785 eps for all real a, eps > 0", status,
                f"the paper cites Lemma 1 without stating it. With x = a/eps the bound is max x(1 - tanh x); "
                f"its stationary point solves x(1 + tanh x) = 1, i.e. 2x - 1 = W(1/e), and the maximum is "
                f"kappa = W(1/e) = {sp.N(kap, 15)} (exactly; SymPy confirms f'(x*) = 0 and f(x*) = W). "
                f"0.2785 is kappa rounded up (by {excess:.3g}): true as printed, looser than the tight W(1/e). "
                f"Sampled on [-60, 60]: min {float(q.min()):.3g}, max {float(q_fine.max()):.15f}",
                r"|a| - a\tanh(a/\varepsilon) \leq 0.2785\,\varepsilon",
                r"|a| - a\tanh(a/\varepsilon) \leq W(e^{-1})\,\varepsilon,\ W(e^{-1}) = 0.2784645\ldots",
                corrected="" if ok else "fails")
    yield Check("25", "|s| G_hat^T w - s G_hat^T w tanh(.) <= |s G_hat^T w| - s G_hat^T w tanh(.) <= 0.2785 eps_v",
                status,
                "first step: |s| c <= |s||c| = |s c| for any real c = G_hat^T w (an equality while G_hat >= 0, see "
                "(22)); second: Lemma 1 with a = s G_hat^T w, whose tight constant is kappa = W(1/e): 0.2785 eps_v "
                f"holds and exceeds kappa eps_v by {excess:.3g} eps_v",
                r"|s|\hat{\mathcal{G}}^Tw - s\hat{\mathcal{G}}^Tw\tanh(\cdot) \leq 0.2785\,\varepsilon_v",
                r"|s|\hat{\mathcal{G}}^Tw - s\hat{\mathcal{G}}^Tw\tanh(\cdot) \leq |s\hat{\mathcal{G}}^Tw| - "
                r"s\hat{\mathcal{G}}^Tw\tanh(\cdot) \leq \kappa\varepsilon_v",
                corrected="" if ok else "fails")


@check
def eq26_27_V2(ctx: Context):
    """Eqs (26)-(27): V1' bound and V2' with the adaptive laws; the constant-p step."""
    yield Check("26", "'combining equation (23) with equation (24)' gives (26)", "erratum",
                "(26) is (24) bounded with (25); (23) is Theorem 1's conclusion", "(23)", "(25)",
                corrected="(25)")
    derived = eq27_V2_dot_bound(p_time_varying=False)
    first, second = eq27_printed_lines()
    pt, Gt = p_vec - S.p_hat, G_vec - S.g_hat
    gap = sp.expand(first - derived)                                 # the same kappa on both sides
    compact = is_zero(gap + 2 * S.h1 * dot(pt, S.p_hat) + 2 * S.h2 * dot(Gt, S.g_hat))
    half = {**{S.p_hat[i]: p_vec[i] / 2 for i in range(3)}, **{S.g_hat[i]: G_vec[i] / 2 for i in range(4)}}
    at_half = is_zero(gap.subs(half) + (S.h1 * dot(p_vec, p_vec) + S.h2 * dot(G_vec, G_vec)) / 2)
    witness = ("-2 h1 p~^T p_hat - 2 h2 G~^T G_hat (SymPy), which is -(h1 ||p||^2 + h2 ||G||^2)/2 < 0 at "
               "p_hat = p/2, G_hat = G/2" if compact and at_half else plain(gap))
    yield compare("27", "V2' <= ... + (1/gamma1) p~^T(-gamma1 s phi - h1 gamma1 p_hat) + (1/gamma2) G~^T(-gamma2 |s| w - h2 gamma2 G_hat)",
                  first, derived, lhs=r"\dot V_2", rel=r"\leq",
                  show=(r"\ldots + \tfrac{1}{\gamma_1}\tilde p^T(-\gamma_1 s\varphi - h_1\gamma_1\hat p) + \tfrac{1}{\gamma_2}\tilde{\mathcal{G}}^T(-\gamma_2|s|w - h_2\gamma_2\hat{\mathcal{G}})",
                        r"\ldots + \tfrac{1}{\gamma_1}\tilde p^T(-\gamma_1 s\varphi + h_1\gamma_1\hat p) + \tfrac{1}{\gamma_2}\tilde{\mathcal{G}}^T(-\gamma_2|s|w + h_2\gamma_2\hat{\mathcal{G}})"),
                  ok="first line matches", bad="with p~ = p - p_hat and (21), d/dt p~ = -p_hat' = -gamma1 s phi "
                  "+ h1 gamma1 p_hat: the leakage terms enter with +, as the printed second line (correctly) uses. "
                  f"False as printed: its right side minus the derived one is {witness}, so the printed line "
                  "does not bound V2'")
    kap_sub = {kappa: lemma1_kappa()}
    yield compare_bound("27", "V2' <= -gamma0 s^2 + 0.2785 eps_v + p~^T h1 (p - p~) + G~^T h2 (G - G~)",
                        second.subs(kappa, KAPPA_PRINTED), derived.subs(kap_sub),
                        show=(r"\dot V_2 \leq -\gamma_0 s^2 + 0.2785\varepsilon_v + \tilde p^T h_1(p - \tilde p) + \tilde{\mathcal{G}}^T h_2(\mathcal{G} - \tilde{\mathcal{G}})",
                              r"\dot V_2 \leq -\gamma_0 s^2 + \kappa\varepsilon_v + h_1\tilde p^T\hat p + h_2\tilde{\mathcal{G}}^T\hat{\mathcal{G}}"),
                        ok="second line equals the derived bound when p and G are constant",
                        looser="the second line is the derived bound (p and G constant) with Lemma 1's 0.2785 for "
                               "kappa = W(1/e): true as printed, larger by {gap} >= 0 (SymPy)",
                        bad="the second line is below the derived bound by {gap}: it does not follow")
    extra = sp.simplify(eq27_V2_dot_bound(p_time_varying=True) - derived)
    ref = ctx.params.reference
    p3_dot_amp = ref.amplitude * ref.omega**3 / ctx.values.eta
    yield Check("27", "(27) holds for the regressor phi = [e2, x1, 1] of (13), whose p must be constant",
                "erratum",
                f"d/dt p~ = p' - p_hat', and the paper's p3 = -x2d'/eta varies with the reference: for "
                f"y_d = {ref.amplitude:.6g} cos({ref.omega_over_pi:.6g} pi t), |p3'| reaches {p3_dot_amp:.6g} V/s, "
                "so V2' has the extra term p~^T p'/gamma1 and (27)-(31) do not follow. Corrected: regressor "
                "phi = [e2, x1, x2d'] with constant p = [lambda_s, omega1, -1]/eta (params regressor = "
                "\"reference\"), or keep phi = [e2, x1, 1] with p3 := 0 and |x2d'|/eta added to lambda0 "
                "(the paper's regressor, default; its bound is in the values)",
                r"\dot{\tilde p} = -\dot{\hat p}", r"\dot V_2 \leq \ldots + " + tex(extra),
                corrected=r"\varphi = [e_2,\ x_1,\ \dot{x}_{2,d}]^T,\ p = [\lambda_s,\ \omega_1,\ -1]^T/\eta")


_EQ30_SHOW = (r"\dot V_2 \leq -2\eta\gamma_0 V_1 - \tfrac{{h_1}}{{2}}\|\tilde p\|^2 - \tfrac{{h_2}}{{2}}\|\tilde{{\mathcal{{G}}}}\|^2"
              r" + {k}\,\varepsilon_v + \tfrac{{h_1}}{{2}}\|p\|^2 + {g}\|\mathcal{{G}}\|^2")


@check
def eq28_30_completion(ctx: Context):
    """Eqs (28)-(30): completing the square, the dropped terms and the min step."""
    for eq, h, true, est in (("28", S.h1, p_vec, S.p_hat), ("29", S.h2, G_vec, S.g_hat)):
        lines = eq28_29_lines(h, true, est)
        ok = is_zero(lines[0] - lines[1]) and is_zero(lines[1] - lines[2])
        yield Check(eq, f"the three lines of ({eq}) are equal", "verified" if ok else "erratum",
                    "polynomial identities in the components (the second line adds and subtracts h x^T x)",
                    tex(lines[2]), tex(sp.expand(lines[0])), corrected="" if ok else tex(sp.expand(lines[0])))
    derived = eq30_bound(printed=False).subs(kappa, lemma1_kappa())
    printed = eq30_bound(printed=True).subs(kappa, KAPPA_PRINTED)
    yield compare_bound("30", "V2' <= -2 eta gamma0 V1 - (h1/2)|p~|^2 - (h2/2)|G~|^2 + 0.2785 eps_v + (h1/2)|p|^2 + h2 |G|^2",
                        printed, derived,
                        show=(_EQ30_SHOW.format(g=r"h_2", k="0.2785"), _EQ30_SHOW.format(g=r"\tfrac{h_2}{2}", k=r"\kappa")),
                        ok="(30) as printed is what (28)-(29) give",
                        looser="(28)-(29) give (h2/2)|G|^2, as for p, and Lemma 1 gives kappa = W(1/e): the printed "
                               "right side exceeds the derived one by {gap} >= 0 (SymPy), so the printed line is true "
                               "and follows from (29), but is looser than the derived one",
                        bad="the printed right side is below the derived one by {gap}: it does not follow from (29)")
    rng = _rng()
    parts = rng.uniform(0, 10, (SAMPLES, 3))
    coeffs = rng.uniform(0.01, 100, (SAMPLES, 3))
    mu1 = coeffs.min(axis=1)
    ok = bool(np.all(-(coeffs * parts).sum(axis=1) <= -mu1 * parts.sum(axis=1) * (1 - TOL)))
    yield Check("30", "-2 eta gamma0 V1 - h1 gamma1 P - h2 gamma2 Q <= -min(2 eta gamma0, h1 gamma1, h2 gamma2) V2",
                "verified" if ok else "erratum",
                f"each part of V2 = V1 + P + Q is >= 0 and each coefficient >= the min (sampled {SAMPLES} cases)",
                r"-\mu_1 V_2", r"\mu_1 = \min(2\eta\gamma_0, h_1\gamma_1, h_2\gamma_2)", corrected="" if ok else "fails")


@check
def eq31_theorem1(ctx: Context):
    """Eq (31), Theorem 1 and eq (23): mu1, mu2, the comparison solution and the limit bound."""
    val = ctx.values
    b = val.bounds[ctx.params.controller.regressor]
    mu2_printed = kappa * S.eps_v + S.h1 / 2 * dot(p_vec, p_vec) + S.h2 * dot(G_vec, G_vec)
    mu2_derived = kappa * S.eps_v + S.h1 / 2 * dot(p_vec, p_vec) + S.h2 / 2 * dot(G_vec, G_vec)
    paper = ctx.params.scenario.paper_section5
    units = (dict(assumption=units_assumption(ctx.params),
                  holds_for="the verdict for every reading and eps0 (the gap is >= 0 symbolically); the numbers: "
                            + units_range(ctx.params, ("mu2", "mu2_printed"))) if paper else {})
    c = compare_bound("31", "mu2 = 0.2785 eps_v + (h1/2) p^T p + h2 G^T G",
                      mu2_printed.subs(kappa, KAPPA_PRINTED), mu2_derived.subs(kappa, lemma1_kappa()),
                      show=(r"\mu_2 = 0.2785\,\varepsilon_v + \tfrac{h_1}{2}p^Tp + h_2\mathcal{G}^T\mathcal{G}",
                            r"\mu_2 = \kappa\varepsilon_v + \tfrac{h_1}{2}p^Tp + \tfrac{h_2}{2}\mathcal{G}^T\mathcal{G}"),
                      ok="mu2 as printed is what (30) gives",
                      looser="follows the printed (30): the derived mu2 has kappa = W(1/e) and (h2/2) G^T G, the printed "
                             "one exceeds it by {gap} >= 0 (SymPy), a valid but looser offset; for this params file "
                             f"mu2 = {b.mu2:.6g} (printed form: {b.mu2_printed:.6g}); mu1 = min(2 eta gamma0, h1 gamma1, "
                             f"h2 gamma2) = {b.mu1:.6g} as printed",
                      bad="the printed mu2 is below the derived one by {gap}")
    yield dataclasses.replace(c, **units)
    sol = theorem1_comparison()
    same = is_zero(sol.V - sol.printed)
    yield Check("Theorem 1", "V2(t) <= e^{-mu1 t}[V2(0) - mu2/mu1] + mu2/mu1 from V2' <= -mu1 V2 + mu2",
                "verified" if same else "erratum",
                "SymPy's dsolve of V' = -mu1 V + mu2, V(0) = V0 equals the printed solution (comparison lemma)",
                tex(sol.printed), tex(sol.V), corrected="" if same else tex(sol.V))
    bound_ok = is_zero(sol.s_limit - theorem1_bound_printed())
    units = (dict(assumption=units_assumption(ctx.params),
                  holds_for="the verdict (lim sup, not lim) for every reading and eps0; the numbers: "
                            + units_range(ctx.params, ("s_bound", "s_bound_printed"))) if paper else {})
    yield Check("23", "lim_{t->oo} |s(t)| <= sqrt(2 eta mu2/mu1)", "erratum",
                ("s^2/(2 eta) <= V2 and the comparison solution give the printed bound (SymPy: lim sqrt(2 eta V(t)) "
                 "= sqrt(2 eta mu2/mu1)), but for lim sup: " if bound_ok else
                 "the limit of sqrt(2 eta V(t)) differs from the printed bound; ") +
                f"|s(t)| need not converge. Values: {ctx.params.controller.regressor} regressor, eta = {val.eta:.6g}, "
                f"mu1 = {b.mu1:.6g}, mu2 = {b.mu2:.6g}: bound {b.s_bound:.6g} (printed mu2: {b.s_bound_printed:.6g})",
                r"\lim_{t\to\infty}|s(t)| \leq \sqrt{2\eta\mu_2/\mu_1}",
                rf"\limsup_{{t\to\infty}}|s(t)| \leq {tex(sol.s_limit)} = {b.s_bound:.6g}",
                corrected=r"\limsup_{t\to\infty}|s(t)| \leq \sqrt{2\eta\mu_2/\mu_1}", **units)
    yield Check("Theorem 1", "for the closed loop 'comprised of equations (1), (18)-(22)'", "erratum",
                "the proof uses the linearized plant (7) (omega1, omega2 constant), not the nonlinear (1)-(4), "
                "whose input gain omega2 + 2 c0 c_u c1 r^3 x1^2/(J l0^2) makes beta depend on x1",
                "(1),\\ (18)-(22)", "(7),\\ (18)-(22)", corrected="(7),\\ (18)-(22)")
