"""Checks of the valve limits: the admissible command, the scenario's feasibility (reach, linear range,
clamp, start), anti-windup and what the clamp does to Theorem 1. Every corrected form that recommends
a setting carries it as a remedy (derivation.remedy), run in the loop by tests/test_remedies.py."""
from __future__ import annotations

import sympy as sp

from . import symbols as S
from .actuator import (admissible_u_max, decay_factors, eq21_22_while_saturated, fault_extremes, feasibility,
                       start_command, u_l_max, u_l_min)
from .checks import Check, Context, check, is_zero  # noqa: F401
from .plant import NO_VALVE_RANGE, valve_range_declared
from .remedy import apply_remedy, start_on_reference, ts_remedy
from .sensitivity import start_note, valve_note

NOT_CHECKED = f"{NO_VALVE_RANGE}, so the valve limits are not checked"

EQ = "Actuator"


def _where(p) -> str:
    return "the paper's Section 5" if p.scenario.paper_section5 else "this scenario"


def _whose(p) -> str:
    return "the reference of the paper's Section 5" if p.scenario.paper_section5 else "this scenario's reference"


@check
def actuator_admissible_command(ctx: Context):
    """Eqs (2)-(3) with the file's valve range give a symmetric admissible command |u| <= u_max."""
    p = ctx.params
    derived = admissible_u_max()
    expected = {sp.expand((S.u0 - u_l_min) / S.c_u), sp.expand((u_l_max - S.u0) / S.c_u)}
    ok = isinstance(derived, sp.Min) and {sp.expand(a) for a in derived.args} == expected
    claim = ("u_l = u0 + c_u u and u_r = u0 - c_u u stay in [u_l_min, u_l_max] iff |u| <= u_max "
             "= min(u0 - u_l_min, u_l_max - u0)/c_u")
    if not valve_range_declared(p):
        yield Check(EQ, claim, "verified" if ok else "erratum",
                    f"solving the four bounds of (2)-(3) for u; {NOT_CHECKED} (u_max is not bounded)", "",
                    rf"u_{{max}} = {sp.latex(derived)}", corrected="" if ok else sp.latex(derived))
        return
    f = feasibility(p, ctx.values.omega1, ctx.values.omega2, 0.0)
    yield Check(EQ, claim, "verified" if ok else "erratum",
                f"solving the four bounds of (2)-(3) for u; with this file's u0 = {p.physical.u0:.6g} V, c_u = "
                f"{p.physical.c_u:.6g} and the range [{p.actuator.u_l_min:.6g}, {p.actuator.u_l_max:.6g}] V: "
                f"u_max = {f.u_max:.6g} V", "", rf"u_{{max}} = {sp.latex(derived)} = {f.u_max:.4g}\ \mathrm{{V}}",
                corrected="" if ok else sp.latex(derived))


def _start_remedy(p, u_max: float) -> dict | None:
    """Start on the reference, offered when u(0) = rho(0) v(0) + phi then fits |u| <= u_max for every phi."""
    remedy = start_on_reference(p)
    q = apply_remedy(p, remedy)
    ends = [start_command(q, phi)[2] for phi in (p.fault.phi_min, p.fault.phi_max)]
    return remedy if all(abs(u) <= u_max for u in ends) else None


@check
def actuator_feasibility(ctx: Context):
    """The file's scenario within its valve limits: the linear range, the start, the valves' reach, the clamp."""
    p, val = ctx.params, ctx.values
    s0, v0, u_start = start_command(p, val.phi)
    f = feasibility(p, val.omega1, val.omega2, u_start)
    if not valve_range_declared(p):
        yield from _needs_without_range(p, f, s0, v0)
        return
    m = f.margins
    where, a, ph = _where(p), p.actuator, p.physical
    wide = 2 * ph.u0 - a.u_l_min      # u_l_max beyond which the lower valve bound sets u_max
    assumed = (f" (with the assumed eps0 = {ph.eps0:.6g} and u_l_max = {a.u_l_max:.6g} V; u_max is the same "
               f"for every u_l_max >= {wide:.6g} V)" if p.scenario.paper_section5 else "")
    status, note = valve_note(p, f.u_max)
    status = status or ("verified" if f.tracking_ok else "erratum")
    yield Check(EQ, f"{_whose(p)} keeps both valves inside their range (linear: u_a = u, so (7) holds): "
                "max |u_ff| <= u_max", status,
                f"tracking y_d exactly needs |u| up to {f.u_ff_max:.4g} V against u_max = {f.u_max:.4g} V, margin "
                f"{m['linear']:.4g} V{assumed}"
                + ("" if f.tracking_ok else "; a valve reaches its limit on the reference itself, where u_a = (u_l1 - "
                   "u_l2)/(2 c_u) falls short of u (the plant chain models it)")
                + ("; the verdict changes with eps0 and the readings of d_v and of the units (ranges below): "
                   "the math cannot decide" if status == "assumption" else ""),
                r"\max|u_{ff}| \leq u_{max}", rf"{f.u_ff_max:.4g} \leq {f.u_max:.4g}" if f.tracking_ok
                else rf"{f.u_ff_max:.4g} > {f.u_max:.4g}",
                corrected="" if status != "erratum" else
                r"u_a = (u_{l1} - u_{l2})/(2c_u) \neq u \text{ where a valve limits (derivation.plant)}", **note)
    remedy = None if f.start_ok else _start_remedy(p, f.u_max)
    yield Check(EQ, f"{where} starts within the valve limits: |u(0)| <= u_max",
                "verified" if f.start_ok else "erratum",
                f"s(0) = {s0:.6g}, v(0) = {v0:.6g}, u(0) = rho(0) v(0) + phi = {u_start:.6g} V against u_max = "
                f"{f.u_max:.4g} V, margin {m['start']:.4g} V"
                + ("" if f.start_ok else "; the valves limit u_l1, u_l2 at the start in every loop (derivation.plant)"),
                r"|u(0)| \leq u_{max}", rf"|u(0)| = {abs(u_start):.4g}",
                corrected="" if f.start_ok else (
                    r"\text{start on the reference: } x_1(0) = y_d(0),\ x_2(0) = \dot y_d(0)" if remedy is not None
                    else r"\text{the valves limit } u_{l1}, u_{l2} \text{ at the start (derivation.plant)}"),
                remedy=remedy, **start_note(p, f.u_max))
    rstatus, rnote = valve_note(p, f.reach, "the reach")
    rstatus = rstatus or ("verified" if f.reach_ok else "erratum")
    need_range = 2 * ph.c_u * f.u_ff_max       # the valve range the reference needs at least
    yield Check(EQ, f"{_whose(p)} is within the valves' reach (necessary for tracking in any loop): "
                "max |u_ff| <= (u_l_max - u_l_min)/(2 c_u)", rstatus,
                f"the limited valves apply |u_a| <= {f.reach:.4g} V; the reference needs {f.u_ff_max:.4g} V, margin "
                f"{m['reach']:.4g} V" + ("" if f.reach_ok else ": the file's reference cannot be tracked within its "
                                                             "valves, by any controller"),
                r"\max|u_{ff}| \leq (u_{l,max} - u_{l,min})/(2c_u)", rf"{f.u_ff_max:.4g} \leq {f.reach:.4g}"
                if f.reach_ok else rf"{f.u_ff_max:.4g} > {f.reach:.4g}",
                corrected="" if rstatus != "erratum" else
                rf"u_{{l,max}} - u_{{l,min}} \geq 2c_u\max|u_{{ff}}| = {need_range:.6g}\ \mathrm{{V}}"
                r"\text{ (necessary, not sufficient: no setting is recommended)}", **rnote)
    rho_min, phi_abs = fault_extremes(p)
    reachable = rho_min * f.u_max - phi_abs
    mine = "this file's setting" if a.saturate else "not this file's setting"
    unclamp = f.reach_ok          # at the file's values: without the clamp the valves can reach the command
    yield Check(EQ, f"with the clamp |v| <= u_max (saturate = true, {mine}), u = rho v + phi reaches the reference's "
                "command under every fault in range: (max |u_ff| + max |phi|)/rho_min <= u_max",
                "verified" if f.clamp_ok else "erratum",
                f"worst case over the fault range rho >= rho_min = {rho_min:.6g}, |phi| <= {phi_abs:.6g} V: the clamp "
                f"must allow |v| = {f.clamp_need:.4g} V against u_max = {f.u_max:.4g} V, margin {m['clamp']:.4g} V"
                + ("" if f.clamp_ok else f"; rho_min u_max - max |phi| = {reachable:.4g} V is below the {f.u_ff_max:.4g} V "
                                         "the reference needs, so with the clamp on v, u cannot reach it"),
                r"(\max|u_{ff}| + \max|\phi|)/\rho_{\min} \leq u_{max}",
                rf"{f.clamp_need:.4g} \leq {f.u_max:.4g}" if f.clamp_ok else rf"{f.clamp_need:.4g} > {f.u_max:.4g}",
                corrected="" if f.clamp_ok else (
                    rf"\text{{saturate = false: the valves' reach }} {f.reach:.4g} \geq \max|u_{{ff}}| = {f.u_ff_max:.4g}"
                    if unclamp else r"\text{no clamp reaches it: the reference is beyond the valves' reach (above)}"),
                remedy=None if f.clamp_ok or not unclamp else {"actuator": {"saturate": False}})


def _needs_without_range(p, f, s0: float, v0: float):
    """actuator_feasibility's four checks for a file without [actuator]: no limit to check them against,
    so each says so and gives what a valve range would have to provide (holds_for), computed."""
    ph = p.physical
    u_max = "u_max = min(u0 - u_l_min, u_l_max - u0)/c_u"
    phis = (p.fault.phi_min, p.fault.phi_max)
    start_need = max(abs(start_command(p, phi)[2]) for phi in phis)
    rows = [(f"{_whose(p)} keeps both valves inside their range (linear: u_a = u, so (7) holds): max |u_ff| <= u_max",
             f"tracking y_d exactly needs |u| up to {f.u_ff_max:.4g} V", r"\max|u_{ff}| \leq u_{max}",
             rf"\max|u_{{ff}}| = {f.u_ff_max:.4g}", f"a valve range with {u_max} >= {f.u_ff_max:.4g} V"),
            (f"{_where(p)} starts within the valve limits: |u(0)| <= u_max",
             f"s(0) = {s0:.6g}, v(0) = {v0:.6g}, u(0) = rho(0) v(0) + phi = {f.u0_start:.6g} V",
             r"|u(0)| \leq u_{max}", rf"|u(0)| = {abs(f.u0_start):.4g}",
             f"a valve range with {u_max} >= {start_need:.6g} V (every phi in [{phis[0]:.6g}, {phis[1]:.6g}])"),
            (f"{_whose(p)} is within the valves' reach (necessary for tracking in any loop): "
             "max |u_ff| <= (u_l_max - u_l_min)/(2 c_u)", f"the reference needs |u_a| up to {f.u_ff_max:.4g} V",
             r"\max|u_{ff}| \leq (u_{l,max} - u_{l,min})/(2c_u)", rf"\max|u_{{ff}}| = {f.u_ff_max:.4g}",
             f"a valve range with u_l_max - u_l_min >= 2 c_u max |u_ff| = {2 * ph.c_u * f.u_ff_max:.6g} V"),
            ("with the clamp |v| <= u_max (saturate = true, not this file's setting), u = rho v + phi reaches the "
             "reference's command under every fault in range: (max |u_ff| + max |phi|)/rho_min <= u_max",
             f"the clamp needs a valve range (saturate = true is refused without one); it would have to allow |v| = "
             f"{f.clamp_need:.4g} V", r"(\max|u_{ff}| + \max|\phi|)/\rho_{\min} \leq u_{max}",
             rf"(\max|u_{{ff}}| + \max|\phi|)/\rho_{{\min}} = {f.clamp_need:.4g}",
             f"a valve range with {u_max} >= {f.clamp_need:.4g} V")]
    for claim, need, printed, derived, holds in rows:
        yield Check(EQ, claim, "assumption", f"{NOT_CHECKED}: {need}", printed, derived,
                    assumption=NO_VALVE_RANGE, holds_for=holds)


def saturated_v2_dot_excess() -> tuple[sp.Expr, sp.Expr]:
    """V2' on a saturated sample (forcing of (21)-(22) off, v_out = sat(v)) minus V2' with the law as
    proved (forcing on, v_out = v), from V2 = s^2/(2 eta) + p~^T p~/(2 gamma1) + G~^T G~/(2 gamma2):
    (derived, noted) = both forms of s p~^T phi + |s| G~^T w + (rho omega2/eta) s (sat v - v)."""
    pt, phi = sp.Matrix(sp.symbols("pt1:4", real=True)), sp.Matrix(sp.symbols("phi1:4", real=True))
    gt, w = sp.Matrix(sp.symbols("gt1:5", real=True)), sp.Matrix(sp.symbols("w1:5", real=True))
    v_sat, rest = sp.symbols("v_sat s_rest", real=True)     # sat(v); the part of s' without v

    def v2_dot(sigma, v_out):
        s_dot = rest + S.rho * S.omega2 * v_out
        p_dot = sigma * S.gamma1 * S.s * phi - S.h1 * S.gamma1 * S.p_hat      # (21), p constant: p~' = -p_hat'
        g_dot = sigma * S.gamma2 * sp.Abs(S.s) * w - S.h2 * S.gamma2 * S.g_hat
        return S.s * s_dot / S.eta - (pt.T * p_dot)[0] / S.gamma1 - (gt.T * g_dot)[0] / S.gamma2
    derived = sp.expand(v2_dot(0, v_sat) - v2_dot(1, S.v))
    noted = S.s * (pt.T * phi)[0] + sp.Abs(S.s) * (gt.T * w)[0] + S.rho * S.omega2 * S.s * (v_sat - S.v) / S.eta
    return derived, noted


@check
def actuator_anti_windup(ctx: Context):
    """While the command saturates, (21)-(22) without their forcing: the estimates only leak."""
    p = ctx.params
    for name, rate, sym in (("p_hat", S.h1 * S.gamma1, "21"), ("G_hat", S.h2 * S.gamma2, "22")):
        sol, ratio = eq21_22_while_saturated(rate)
        ok = is_zero(ratio + rate)
        yield Check(EQ, f"anti-windup of ({sym}): on a saturated sample the forcing is off and {name} decays toward "
                    "0 at rate h gamma, so it cannot wind up", "verified" if ok else "erratum",
                    f"x_hat' = -{sp.sstr(rate)} x_hat gives x_hat(t) = x_hat(t0) e^(-{sp.sstr(rate)} (t - t0)): "
                    "each component keeps its sign and shrinks in magnitude while the command saturates",
                    "", rf"\hat x(t) = {sp.latex(sol)}", corrected="" if ok else sp.latex(sol))
    decay = decay_factors(p)
    ok = all(0 < d < 1 for d in decay.values())
    from .sampled import input_gain_bound
    remedy = None if ok else ts_remedy(p, input_gain_bound(p)[1])
    yield Check(EQ, "the sampled anti-windup decay per sample lies in (0, 1) for this file's gains",
                "verified" if ok else "erratum",
                f"{p.controller.discretization} discretization: p_hat x {decay['p_hat']:.6g}, G_hat x "
                f"{decay['g_hat']:.6g} per saturated sample"
                + ("" if ok else "; Euler needs h gamma ts < 1"),
                "", rf"a_1 = {decay['p_hat']:.6g},\ a_2 = {decay['g_hat']:.6g}",
                corrected="" if ok else rf"h_i\gamma_i t_s < 1:\ t_s = {remedy['simulation']['ts']:.6g}\ \mathrm{{s}}",
                remedy=remedy)
    derived, noted = saturated_v2_dot_excess()
    same = is_zero(derived - noted)
    clamps = p.actuator.saturate
    yield Check(EQ, "this file's loop keeps the cancellations Theorem 1's proof makes: v is not clamped "
                "(saturate = false)", ("assumption" if clamps else "verified") if same else "erratum",
                ("saturate = true: an anti-windup heuristic (conditional adaptation with leakage). It keeps p_hat "
                 "and G_hat bounded (they only decay on saturated samples), with no closed-loop stability "
                 "guarantee: " if clamps else "saturate = false: nothing voids the proof's steps; with saturate = "
                 "true it would not hold: ")
                + "on a saturated sample V2' differs from the proved one by s p~^T phi + |s| G~^T w + (rho omega2/eta) "
                f"s (sat v - v) (SymPy, (21)-(22) without forcing and sat(v) in s': {'difference 0' if same else 'differs'}): "
                "s p~^T phi and |s| G~^T w are no longer cancelled "
                "and (rho omega2/eta) s (sat v - v) = (rho/rho_min) s (sat v - v) appears, >= 0 when sat v and v "
                "have the sign of -s"
                + ("; the loop's behaviour with the clamp is observed in runs, not proved" if clamps else ""),
                r"\dot V_2 \leq -\mu_1 V_2 + \mu_2",
                r"\Delta\dot V_2 = s\tilde p^T\varphi + |s|\tilde{\mathcal{G}}^Tw + \frac{\rho\omega_2}{\eta}s(\mathrm{sat}(v) - v)",
                corrected="" if same else sp.latex(derived),
                assumption="saturate = true (this file)" if clamps and same else "",
                holds_for="no setting of the clamp carries the proof; saturate = false does" if clamps and same else "")
