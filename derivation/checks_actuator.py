"""Checks of the valve limits: the admissible command, the scenario's feasibility, anti-windup."""
from __future__ import annotations

import sympy as sp

from . import symbols as S
from .actuator import (admissible_u_max, decay_factors, eq21_22_while_saturated, feasibility, start_command,
                       u_l_max, u_l_min)
from .checks import Check, Context, check, is_zero  # noqa: F401
from .sensitivity import start_note, valve_note

EQ = "Actuator"


@check
def actuator_admissible_command(ctx: Context):
    """Eqs (2)-(3) with the file's valve range give a symmetric admissible command |u| <= u_max."""
    p = ctx.params
    derived = admissible_u_max()
    expected = {sp.expand((S.u0 - u_l_min) / S.c_u), sp.expand((u_l_max - S.u0) / S.c_u)}
    ok = isinstance(derived, sp.Min) and {sp.expand(a) for a in derived.args} == expected
    f = feasibility(p, ctx.values.omega1, ctx.values.omega2, 0.0)
    yield Check(EQ, "u_l = u0 + c_u u and u_r = u0 - c_u u stay in [u_l_min, u_l_max] iff |u| <= u_max "
                "= min(u0 - u_l_min, u_l_max - u0)/c_u", "verified" if ok else "erratum",
                f"solving the four bounds of (2)-(3) for u; with this file's u0 = {p.physical.u0:.6g} V, c_u = "
                f"{p.physical.c_u:.6g} and the range [{p.actuator.u_l_min:.6g}, {p.actuator.u_l_max:.6g}] V: "
                f"u_max = {f.u_max:.6g} V", "", rf"u_{{max}} = {sp.latex(derived)} = {f.u_max:.4g}\ \mathrm{{V}}",
                corrected="" if ok else sp.latex(derived))


@check
def actuator_feasibility(ctx: Context):
    """The file's scenario within its valve limits: tracking the reference, and the start."""
    p, val = ctx.params, ctx.values
    s0, v0, u_start = start_command(p, val.phi)
    f = feasibility(p, val.omega1, val.omega2, u_start)
    where = "the paper's Section 5" if p.scenario.paper_section5 else "this scenario"
    a = p.actuator
    wide = 2 * p.physical.u0 - a.u_l_min      # u_l_max beyond which the lower valve bound sets u_max
    assumed = (f" (with the assumed eps0 = {p.physical.eps0:.6g} and u_l_max = {a.u_l_max:.6g} V; u_max is the same "
               f"for every u_l_max >= {wide:.6g} V)" if p.scenario.paper_section5 else "")
    status, note = valve_note(p, f.u_max)
    status = status or ("verified" if f.tracking_ok else "erratum")
    yield Check(EQ, f"{where} can track its reference within the valve limits: max |u_ff| <= u_max", status,
                f"tracking y_d exactly needs |u| up to {f.u_ff_max:.4g} V against u_max = {f.u_max:.4g} V{assumed}"
                + ("" if f.tracking_ok else "; at this eps0 the valves saturate on the reference itself")
                + ("; the verdict changes with eps0 and the readings of d_v and of the units (ranges below): "
                   "the math cannot decide" if status == "assumption" else ""),
                r"\max|u_{ff}| \leq u_{max}", rf"{f.u_ff_max:.4g} \leq {f.u_max:.4g}" if f.tracking_ok
                else rf"{f.u_ff_max:.4g} > {f.u_max:.4g}",
                corrected="" if status != "erratum" else r"\text{a slower or smaller reference, or a wider valve range}",
                **note)
    yield Check(EQ, f"{where} starts within the valve limits: |u(0)| <= u_max",
                "verified" if f.start_ok else "erratum",
                f"s(0) = {s0:.6g}, v(0) = {v0:.6g}, u(0) = rho(0) v(0) + phi = {u_start:.6g} V against u_max = "
                f"{f.u_max:.4g} V" + ("" if f.start_ok else "; with [actuator] saturate = true the generated step "
                                                           "limits v to u_max"),
                r"|u(0)| \leq u_{max}", rf"|u(0)| = {abs(u_start):.4g}",
                corrected="" if f.start_ok else r"\text{saturate } |v| \leq u_{max} \text{ (anti-windup below)}",
                **start_note(p, f.u_max))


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
    yield Check(EQ, "the sampled anti-windup decay per sample lies in (0, 1) for this file's gains",
                "verified" if ok else "erratum",
                f"{p.controller.discretization} discretization: p_hat x {decay['p_hat']:.6g}, G_hat x "
                f"{decay['g_hat']:.6g} per saturated sample"
                + ("" if ok else "; Euler needs h gamma ts < 1, or use discretization = \"exact\""),
                "", rf"a_1 = {decay['p_hat']:.6g},\ a_2 = {decay['g_hat']:.6g}",
                corrected="" if ok else r"h_i\gamma_i t_s < 1")
