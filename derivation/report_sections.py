"""report.md's sections on the loop as firmware runs it: the plant's reading (d_s, eps_max), the
feasibility within the valves, what the sampled loop inherits of Theorem 1, and the noise gain.
Their numbers are report.json's values["plant"], ["feasibility"], ["sampled_loop"] and ["noise"]."""
from __future__ import annotations

import dataclasses

from .actuator import fault_extremes, feasibility, start_command
from .checks import Check, Context
from .input_gain import operating_range
from .noise import FIGURE, noise_numbers
from .plant import NO_VALVE_RANGE, damping_rate, reachable_angle, valve_range_declared
from .sensitivity import eps0_interval, fmt_set


def _g(x) -> str:
    return "undefined" if x is None else f"{x:.6g}"


def plant_values(ctx: Context) -> dict:
    """Which d_s the file's plant uses, and the eps_max consequences (values["plant"])."""
    p = ctx.params
    ph, amp = p.physical, abs(p.reference.amplitude)
    span = ph.r * amp / ph.l0                                     # the contraction the reference's amplitude adds
    return {"includes_damping": p.disturbance.includes_damping, "damping_rate": damping_rate(p),
            "eps_max": ph.eps_max, "eps0": ph.eps0, "eps0_admissible": [span, ph.eps_max - span],
            "eps0_admissible_set": fmt_set(eps0_interval(p, amp)), "reachable_angle": reachable_angle(p),
            "operating_range": dataclasses.asdict(operating_range(p))}


def feasibility_values(ctx: Context) -> dict:
    """Need, limit and margin of each valve limit (values["feasibility"]), V."""
    p, val = ctx.params, ctx.values
    f = feasibility(p, val.omega1, val.omega2, start_command(p, val.phi)[2])
    rho_min, phi_abs = fault_extremes(p)
    declared = valve_range_declared(p)       # without [actuator] there is no limit: limits and margins are null
    return {"u_ff_max": f.u_ff_max, "u_max": f.u_max if declared else None, "reach": f.reach if declared else None,
            "clamp_need": f.clamp_need, "u_start": f.u0_start, "rho_min": rho_min, "phi_abs_max": phi_abs,
            "saturate": p.actuator.saturate, "margins": {k: x if declared else None for k, x in f.margins.items()}}


def noise_values(ctx: Context) -> dict:
    return dataclasses.asdict(noise_numbers(ctx.params, ctx.values)) | {"figure": f"{FIGURE}.png"}


def plant_section(pv: dict) -> list[str]:
    """## The plant as every loop drives it: the d_s reading, eps_max and the angles it allows."""
    lo, hi = pv["eps0_admissible"]
    damping = ("`includes_damping = true`: the file's d_s is (5)'s lumped d_s, the friction -(b_v/J) x2 inside "
               "it; the plants add no friction of their own" if pv["includes_damping"] else
               f"`includes_damping = false`: the file's [disturbance] is the external part; the plant's d_s adds "
               f"-(b_v/J) x2, b_v/J = {pv['damping_rate']:.6g} 1/s (also in (14)'s lambda1 and the feedforward)")
    op = pv["operating_range"]
    return ["", "## The plant as every loop drives it", "",
            f"- d_s: {damping}.",
            f"- Contraction: eps_max = {pv['eps_max']:.6g} (`[physical] eps_max`, 1 when not given). Along the "
            f"reference both ratios eps0 +- r theta/l0 stay in [0, eps_max] for eps0 in [r A/l0, eps_max - r A/l0] = "
            f"[{lo:.6g}, {hi:.6g}] (with omega2 > 0: {pv['eps0_admissible_set']}); the file's eps0 = {pv['eps0']:.6g}.",
            f"- Reachable angle min(eps0, eps_max - eps0) l0/r = {pv['reachable_angle']:.6g} rad: beyond it a "
            "contraction ratio leaves [0, eps_max] and (4) describes no muscle.",
            f"- Operating range of the input-gain bound b: |theta| <= min(A + x1_start, reachable angle) = "
            f"min({op['amplitude']:.6g} + {op['start']:.6g}, {op['reach']:.6g}) = {op['theta_op']:.6g} rad.",
            "", "Numbers in report.json under `plant`."]


def feasibility_section(fv: dict) -> list[str]:
    """## Feasibility within the valves: need, limit and margin of each limit (checks 'Actuator')."""
    m = fv["margins"]
    rows = [("reach (necessary, any loop)", "max abs(u_ff)", fv["u_ff_max"], "(u_l_max - u_l_min)/(2 c_u)", fv["reach"],
             m["reach"]),
            ("linear range (both valves inside)", "max abs(u_ff)", fv["u_ff_max"], "u_max", fv["u_max"], m["linear"]),
            ("clamp on v (saturate = true)", "(max abs(u_ff) + max abs(phi))/rho_min", fv["clamp_need"], "u_max",
             fv["u_max"], m["clamp"]),
            ("start", "abs(u(0))", abs(fv["u_start"]), "u_max", fv["u_max"], m["start"])]
    worst = (f"worst case over the fault range rho >= rho_min = {fv['rho_min']:.6g}, |phi| <= "
             f"{fv['phi_abs_max']:.6g} V for the clamp")
    head = ["| limit | need | need [V] | limit | limit [V] | margin [V] |", "|---|---|---|---|---|---|"]
    if fv["u_max"] is None:          # a file without [actuator]: the needs only, no limit to hold them against
        return ["", "## Feasibility within the valves", "",
                f"What the reference needs ({worst}): this file has {NO_VALVE_RANGE}, so the valve limits are not "
                "checked and no margin is given; a valve range must give at least the need.", "", *head,
                *(f"| {a} | {b} | {c:.4g} | {d} | none declared | not checked |" for a, b, c, d, _, _ in rows)]
    out = ["", "## Feasibility within the valves", "",
           f"What the reference needs against each limit ({worst}); margin = limit - need, < 0: "
           f"it does not fit. This file: saturate = {'true' if fv['saturate'] else 'false'}.", "", *head]
    out += [f"| {a} | {b} | {c:.4g} | {d} | {e:.4g} | {f:.4g} |" for a, b, c, d, e, f in rows]
    if m["reach"] < 0:
        out += ["", "**The file's reference cannot be tracked within its valves**: it needs more than the valves' "
                "reach, by any controller."]
    out += ["", "`saturate = true` is an anti-windup heuristic (conditional adaptation with leakage): it keeps the "
            "estimates bounded and gives no closed-loop stability guarantee. On a saturated sample s p~^T phi and "
            "|s| G~^T w are no longer cancelled and V1' gains (rho omega2/eta) s (sat(v) - v) (check "
            "`actuator_anti_windup:3`). Numbers in report.json under `feasibility`."]
    return out


def emulation_section(sl: dict, nv: dict, ctx: Context) -> list[str]:
    """What the sampled loop inherits of Theorem 1, the chattering thresholds, b and the noise gain."""
    op = operating_range(ctx.params)
    return ["", "### What the sampled loop inherits of Theorem 1", "",
            "Theorem 1 is a guarantee of the continuous-time law; with `robust = \"sampled\"` it is the "
            "continuous-time law with width eps_s (checks 'Theorem 1 (continuous-time law with width eps_s)'). "
            "The sampled loop (zero-order hold at ts, the file's discretization of (21)-(22)) inherits the "
            "per-sample contraction condition above (from the linearized sample map) and Lemma 1 for any width. "
            "It does not inherit the bound (23) nor the boundedness of every signal: one sample changes V2 by "
            "delta times V2' plus delta_1^2 gamma1 ||s phi - h1 p_hat||^2/2 + delta_2^2 gamma2 || |s| w - h2 G_hat ||^2/2 "
            "(delta = ts for Euler), and ||w||^2 grows like ||x||^4, so no multiple of V2 bounds that excess and no "
            "explicit ts bound follows; emulation gives at best semiglobal practical stability for ts small enough. "
            "A bound seen along runs is *observed within*, never *holds*.",
            "",
            "Chattering thresholds of the frozen scalar map s+ = (1 - k) s, k = ts rho omega2 (gamma0 + (G_hat^T w)^2/width): "
            f"k > 1, one sample flips the sign of s (at |G_hat^T w| = `g_crit` = {_g(sl['g_crit'])} V); k > 2, the "
            f"alternation is sustained (at `g_crit_sustained` = {_g(sl['g_crit_sustained'])} V). The simulation "
            "summary prints both predicted windows beside the observed chattering.",
            "",
            f"b = {_g(sl['b'])} 1/(V s^2) is rho_bar sup d(x2')/du of (1)-(4) over |theta| <= {op.theta_op:.6g} rad "
            f"(check `sampled_input_gain`); with it ts b gamma0 = {_g(sl['ts_b_gamma0'])}, margin to 1/2: "
            f"{0.5 - sl['ts_b_gamma0']:.6g}. It rests on the operating range and rho <= rho_bar.",
            "",
            "Widened bound (continuous-time law with width eps_s): lim sup V2 <= (mu2 + kappa lim sup(eps_s - eps_v))/mu1. "
            "The table's sampled column is the cap's worst case lim sup(eps_s - eps_v) = eps_w; the simulation "
            "summary evaluates the tight form with lim sup(eps_s - eps_v) observed along the run.",
            "",
            f"Noise on x2: near s = 0, |dv/dx2| = gamma0 + p_hat_1 + (G_hat^T w)^2/width. With p_hat_1 = p1 = "
            f"{nv['p1']:.6g} and G^T w = {nv['g_reference']:.6g} V along the reference: {nv['paper']:.6g} V s/rad "
            f"(eps_v), {nv['sampled']:.6g} V s/rad (eps_s); eps_s keeps it below {nv['sampled_bound']:.6g} V s/rad "
            f"(gamma0 + |p1| + 1/(2 ts b)) up to g_cap = {nv['g_cap']:.6g} V, where eps_v gives {nv['paper_at_cap']:.6g} "
            f"V s/rad. Figure: [{nv['figure']}]({nv['figure']}) (and .svg), beside this report; numbers under `noise`."]


def remedy_text(c: Check) -> str:
    """A remedy as the report prints it: section.key = value, ...; 'none needed' for {}."""
    if c.remedy is None:
        return ""
    if not c.remedy:
        return "no change to the file (the toolkit uses the corrected form)"
    from .params import toml_literal
    return ", ".join(f"{sec}.{k} = {toml_literal(v)}" for sec, keys in c.remedy.items() for k, v in keys.items())
