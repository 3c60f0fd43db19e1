"""Checks of the params file's scenario (Section 5 for the paper's file): its consistency, its
assumptions and its physical plausibility. The printed Section 5 claims (typos, units) are checked
only for a file with scenario.paper_section5, and their text is formatted from its numbers."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import sympy as sp

from . import symbols as S
from .checks import Check, Context, check, compare, scenario_eq, tex
from .cli import ROOT
from .actuator import feedforward_along_reference, start_command
from .model import eq2_3_valve_voltages, eq4_contraction_ratios
from .params import Params
from .scenario import physical_subs, rho_of_t
from .sensitivity import admissible_eps0, eps0_interval, fmt_set, ratio_range_text, start_note, valve_note

# A contraction ratio is a fraction of the rest length: 0 <= eps < 1 is the hard limit of the
# model; real PAMs reach 0.25-0.35 at most (typical datasheet figure, stated as context).
EPS_HARD = (0.0, 1.0)


def _g(x: float) -> str:
    return f"{x:.6g}"


def _coef(a: float) -> str:
    """A coefficient in front of a function: omitted when it is 1."""
    return "" if a == 1 else f"{_g(a)} "


def yd_text(params: Params) -> str:
    """The file's reference y_d = A cos(omega t), as printed text (omega as a multiple of pi)."""
    ref = params.reference
    return f"{_coef(ref.amplitude)}cos({_g(ref.omega_over_pi)} pi t)"


def rho_text(params: Params) -> str:
    """The file's multiplicative fault rho(t) of eq (6), as printed text."""
    f = params.fault
    if f.rho_amp == 0 or f.rho_rate == 0:
        return f"rho = {_g(f.rho_inf + f.rho_amp)}"
    return f"rho = {_g(f.rho_inf)} + {_g(f.rho_amp)} e^{{-{_g(f.rho_rate)} t}}"


def _shown(params: Params) -> str:
    """The params file as the report names it: repo-relative inside the repo, else its file name."""
    try:
        return Path(params.path).resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return Path(params.path).name


def _section5_printed(ctx: Context):
    """The printed Section 5 claims, formatted from the file's numbers (paper's file only)."""
    p = ctx.params
    ref, dist = p.reference, p.disturbance
    amp, om = sp.symbols("A omega", positive=True)
    x1d = amp * sp.cos(om * S.t)
    aw, w = _g(ref.amplitude * ref.omega_over_pi), _g(ref.omega_over_pi)
    printed = f"x_{{2,d}}(0) = -{aw} pi sin({w} pi t)"
    yield compare("Section 5", printed, -amp * om * sp.sin(om * S.t),
                  sp.diff(x1d, S.t), lhs=r"x_{2,d}(t)",
                  ok=f"x2d = d/dt {yd_text(p)} holds; the printed argument '(0)' must read '(t)' (erratum below)",
                  bad="x2d is not the derivative of x1d")
    yield Check("Section 5", printed, "erratum",
                "the left side is evaluated at 0 but the right side depends on t", r"x_{2,d}(0)", r"x_{2,d}(t)",
                corrected=rf"x_{{2,d}}(t) = -{aw}\pi\sin({w}\pi t)")
    a_sin, a_sgn = _g(dist.a_sin), _g(dist.a_sgn)
    yield Check("Section 5", f"the disturbance is 'd_v = {a_sin} sin(x1) x2 + {a_sgn} sgn(x1 x2)'", "erratum",
                "d_v is not defined; the simulated plant is (7), whose disturbance is d_s", "d_v", "d_s",
                corrected=rf"d_s = {a_sin}\sin(x_1)x_2 + {a_sgn}\,\mathrm{{sgn}}(x_1x_2)")
    yield Check("Section 5", "'the control algorithm (17)-(19) is adopted'", "erratum",
                "(17) is an inequality; the controller is (18)-(20) with the adaptive laws (21)-(22)",
                "(17)-(19)", "(18)-(22)", corrected="(18)-(22)")


def _section5_inertia(ctx: Context):
    """The printed 'J = 10 Kg.cm' (paper's file only), with the file's J in its own length unit."""
    p = ctx.params
    si = p.scenario.length_unit == "m"
    j_cm = _g(p.physical.J * (1e4 if si else 1.0))        # the value in kg*cm^2, as the paper prints it
    derived = rf"J = {j_cm}\ \mathrm{{kg\,cm^2}}" + (rf" = {_g(p.physical.J)}\ \mathrm{{kg\,m^2}}" if si else "")
    yield Check("Section 5", f"J = {j_cm} Kg.cm", "erratum",
                "kg*cm is not a unit of inertia (mass x length^2); read as " + j_cm + " kg*cm^2 in the printed unit set "
                "(lengths in cm)" + (f", {_g(p.physical.J)} kg*m^2 in this file's SI units" if si else "")
                + f", see {_shown(p)}", rf"J = {j_cm}\ \mathrm{{kg\,cm}}", derived, corrected=derived)


@check
def section5_scenario(ctx: Context):
    """The scenario's fault bound; for the paper's file also the printed Section 5 typos."""
    p = ctx.params
    if p.scenario.paper_section5:
        yield from _section5_printed(ctx)
    f = p.fault
    t = np.linspace(0.0, 200.0, 200_001)
    rho = f.rho_inf + f.rho_amp * np.exp(-f.rho_rate * t)
    ok = bool(np.all(rho >= f.rho_min))
    shape = (f"rho decreases from {rho_of_t(p, 0.0):.6g} to its infimum {f.rho_inf:.6g} (not attained)"
             if f.rho_amp > 0 and f.rho_rate > 0 else f"rho is constant at {rho_of_t(p, 0.0):.6g}")
    yield Check(scenario_eq(p), f"{rho_text(p)} satisfies rho >= rho_min > 0", "verified" if ok else "erratum",
                f"{shape}; rho_min = {f.rho_min:.6g} and beta = sup(rho - rho_min)/rho_min = {ctx.values.beta:.6g}",
                r"\rho \geq \rho_{\min} > 0", rf"\rho_{{\min}} = {f.rho_min:.6g}", corrected="" if ok else "fails")
    if p.scenario.paper_section5:
        yield from _section5_inertia(ctx)


@check
def section5_assumptions(ctx: Context):
    """Every value the paper leaves out, as an explicit assumption; for another file, its own choices."""
    p = ctx.params
    paper = p.scenario.paper_section5
    unprinted = ", not printed" if paper else ""
    rows = [
        ("eps0", rf"\varepsilon_0 = {p.physical.eps0:.6g}", f"initial contraction ratio{unprinted}"),
        ("c4", rf"c_4 = {p.physical.c4:.6g}", f"force offset{unprinted}; cancels in the net moment"),
        ("ts", rf"t_s = {p.simulation.ts:.6g}\ \mathrm{{s}}", "sample period of the firmware step"),
        ("horizon", rf"t_f = {p.simulation.horizon:.6g}\ \mathrm{{s}}",
         "simulated horizon" + ("; the supplied text of the paper lacks its figures (Figures 2-6 are captions "
                                "only), whose time axis would give it" if paper else "")),
        ("p_hat(0)", r"\hat p(0) = " + tex(sp.Matrix(p.initial.p_hat).T), f"initial estimate{unprinted}"),
        ("G_hat(0)", r"\hat{\mathcal{G}}(0) = " + tex(sp.Matrix(p.initial.g_hat).T), f"initial estimate{unprinted}"),
        ("phi", rf"\phi = {ctx.values.phi:.6g}", f"one uniform draw in [{p.fault.phi_min:.6g}, {p.fault.phi_max:.6g}] "
                f"(seed {p.fault.phi_seed}), held constant"
                + ("; the paper does not say whether phi is redrawn" if paper else " (phi_mode = \"constant\")")),
    ]
    tag = "not printed" if paper else "set by this file"
    adm = admissible_eps0(p)
    for key, derived, why in rows:
        claim_tag = "not in the supplied text" if paper and key == "horizon" else tag
        extra = (dict(assumption=f"eps0 = {p.physical.eps0:.6g} ({tag})",
                      holds_for=f"admissible eps0: {fmt_set(adm)} (both ratios in {ratio_range_text(p)} along the reference "
                                f"|theta| <= {_g(abs(p.reference.amplitude))} rad)") if key == "eps0" else {})
        yield Check(scenario_eq(p), f"{key} ({claim_tag})", "assumption", why, "", derived, **extra)


def _on_reference_fits(params: Params, u_max: float) -> dict | None:
    """The start on the reference (derivation.remedy), offered when its u(0) fits |u| <= u_max for every phi."""
    from .remedy import apply_remedy, start_on_reference
    remedy = start_on_reference(params)
    q = apply_remedy(params, remedy)
    fits = all(abs(start_command(q, phi)[2]) <= u_max for phi in (params.fault.phi_min, params.fault.phi_max))
    return remedy if fits else None


@check
def section5_plausibility(ctx: Context):
    """The scenario: contraction ratios and valve voltages along the reference and at t = 0."""
    prm, val = ctx.params, ctx.values
    eq = scenario_eq(prm)
    ph, ref = prm.physical, prm.reference
    sub = physical_subs(prm)
    eps1, eps2 = (sp.lambdify(S.theta, e.subs(sub)) for e in eq4_contraction_ratios())
    theta_max = ph.l0 / (2 * ph.r)   # eps1 - eps2 = 2 r theta/l0 < 1 for both in [0, 1)
    tag = "not printed" if prm.scenario.paper_section5 else "set by this file"
    for label, theta in ((f"along the reference |theta| <= A = {_g(abs(ref.amplitude))} rad", ref.amplitude),
                         (f"at x1(0) = {_g(prm.initial.x1)} rad", prm.initial.x1)):
        lo, hi = sorted((eps1(-abs(theta)), eps1(abs(theta))))
        inside = EPS_HARD[0] <= lo and hi < EPS_HARD[1]
        fits = eps0_interval(prm, abs(theta))
        yield Check(eq, f"contraction ratios eps1, eps2 stay in [0, 1) {label}",
                    "verified" if inside else "erratum",
                    f"theta = +/-{abs(theta):.6g} rad gives eps in [{lo:.6g}, {hi:.6g}] (eps0 = {ph.eps0:.6g}); "
                    f"both fit in [0, 1) iff r|theta|/l0 <= eps0 < 1 - r|theta|/l0, an interval that is empty "
                    f"unless |theta| < l0/(2r) = {theta_max:.6g} rad (strict)",
                    rf"|\theta| = {abs(theta):.6g}", rf"\varepsilon \in [{lo:.4g}, {hi:.4g}]",
                    corrected="" if inside else rf"|\theta| < l_0/(2r) = {theta_max:.6g}\ \mathrm{{rad}}",
                    assumption=f"eps0 = {ph.eps0:.6g} ({tag})",
                    holds_for=(f"eps0 in {fmt_set(fits)}" if inside else
                               f"every eps0 in [0, 1) (no eps0 fits at |theta| = {abs(theta):.6g} rad)" if fits.is_empty
                               else f"eps0 outside {fmt_set(fits)}")
                    + ("; the units reading does not enter (only r/l0 does)" if prm.scenario.paper_section5 else ""))
    # valve voltages: pressures are >= 0 only if u_l, u_r >= 0, i.e. |u| <= u0/c_u
    u_max = ph.u0 / ph.c_u
    u_ff = feedforward_along_reference(prm, val.omega1, val.omega2)   # (7) on the reference, rho v + phi = u
    ok_ff = bool(np.max(np.abs(u_ff)) <= u_max)
    status, note = valve_note(prm, u_max)
    status = status or ("verified" if ok_ff else "erratum")
    undecided = (f"; the paper prints neither eps0 nor what d_v is, and the verdict changes with them (ranges "
                 f"below): the math cannot decide" if status == "assumption" else "")
    yield Check(eq, f"the valves can follow the reference y_d = {yd_text(prm)}: u_l, u_r >= 0 (non-negative pressure)",
                status,
                f"tracking y_d exactly needs u = (x2d' - omega1 x1d - d_s)/omega2 up to {float(np.max(np.abs(u_ff))):.4g} V "
                f"at eps0 = {ph.eps0:.6g}; u_l = u0 + c_u u >= 0 and u_r = u0 - c_u u >= 0 allow |u| <= u0/c_u = "
                f"{u_max:.4g} V{undecided}",
                r"u_l, u_r \geq 0", rf"\max|u_{{ff}}| = {float(np.max(np.abs(u_ff))):.4g}\ \mathrm{{V}}",
                corrected="" if status != "erratum" else rf"|u| \leq u_0/c_u = {u_max:.4g}\ \mathrm{{V}}", **note)
    s0, v0, u0_val = start_command(prm, val.phi)
    u_l, u_r = (float(e.subs(sub).subs(S.u, u0_val)) for e in eq2_3_valve_voltages())
    ok0 = min(u_l, u_r) >= 0
    remedy = None if ok0 else _on_reference_fits(prm, u_max)
    which = "the paper's Section 5" if prm.scenario.paper_section5 else "this scenario"
    yield Check(eq, f"the valve voltages at t = 0 (x1 = {_g(prm.initial.x1)} rad, x2 = {_g(prm.initial.x2)} rad/s) "
                "are physical (u_l, u_r >= 0)", "verified" if ok0 else "erratum",
                f"s(0) = {s0:.6g}, v(0) = {v0:.6g}, u(0) = rho(0) v(0) + phi = {u0_val:.6g}, "
                f"so u_l = {u_l:.6g} V, u_r = {u_r:.6g} V"
                + ("" if ok0 else f"; {which} is a simulation of the linear model (7), not of a realizable PAM joint"),
                r"u_l(0), u_r(0)", rf"u_l(0) = {u_l:.4g},\ u_r(0) = {u_r:.4g}",
                corrected="" if ok0 else (r"\text{start on the reference: } x_1(0) = y_d(0),\ x_2(0) = \dot y_d(0)"
                                          if remedy is not None else
                                          r"\text{the valves limit } u_l, u_r \text{ to their range (derivation.plant)}"),
                remedy=remedy, **start_note(prm, u_max))
