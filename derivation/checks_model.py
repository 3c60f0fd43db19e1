"""Checks of eqs (1)-(9): the model, its linearization (5), faults (6), state space (7), errors (8)-(9)."""
from __future__ import annotations

import sympy as sp

from . import symbols as S
from .checks import Check, Context, check, compare, is_zero, tex
from .control_law import eq8_error_dynamics, eq9_s_dot
from .scenario import physical_subs
from .sensitivity import fmt_set, units_assumption, units_range
from .model import (eq2_3_pressures, eq4_forces, eq5_linearize, eq5_printed, eq7_printed,
                    eq7_state_space)


@check
def eq1_sign_convention(ctx: Context):
    """Eq (1): which sign of the muscle moment reproduces the signs of eq (5)."""
    printed = eq5_printed()
    lin_printed, lin_drive = eq5_linearize("printed"), eq5_linearize("muscles_drive")
    k0 = {S.k0: S.c0}
    ratio_printed = sp.simplify(lin_printed.omega1 / printed["omega1"].subs(k0))
    ratio_drive = sp.simplify(lin_drive.omega1 / printed["omega1"].subs(k0))
    wrong = ratio_printed != 1 and ratio_drive == 1
    detail = (f"with T = 0, eq (1) as printed gives omega1, omega2 of (5) times {ratio_printed}; "
              f"the muscles-drive reading J theta'' + b_v theta' + d = (F1 - F2) r gives them times "
              f"{ratio_drive} (muscle 1 pulls theta positive, eps1 = eps0 + r theta/l0); the toolkit uses it")
    yield Check("1", "T = J theta'' + b_v theta' + F1 r - F2 r + d, from which (5) follows",
                "erratum" if wrong else "verified", detail,
                r"T = J\ddot{\theta} + b_v\dot{\theta} + F_1 r - F_2 r + d",
                r"J\ddot{\theta} + b_v\dot{\theta} + d = (F_1 - F_2)\,r",
                corrected=r"J\ddot{\theta} + b_v\dot{\theta} + d = (F_1 - F_2)\,r" if wrong else "")


@check
def eq2_3_valves(ctx: Context):
    """Eqs (2)-(3): the antagonistic valve pair; the pressure difference carries c_u, not u0."""
    P1, P2 = eq2_3_pressures()
    diff_ok = is_zero(P1 - P2 - 2 * S.c0 * S.c_u * S.u) and is_zero(P1 + P2 - 2 * S.c0 * S.u0)
    yield Check("2-3", "P1 = c0 (u0 + c_u u), P2 = c0 (u0 - c_u u): u moves the pressures in opposite directions",
                "verified" if diff_ok else "erratum",
                "P1 - P2 = 2 c0 c_u u and P1 + P2 = 2 c0 u0: the input enters the moment through c_u, the "
                "bias u0 only scales the stiffness term (used at (5))",
                r"P_{1,2} = c_0(u_0 \pm c_u u)", "P_1 - P_2 = " + tex(sp.factor(P1 - P2)),
                corrected="" if diff_ok else tex(P1 - P2))


@check
def eq4_offset(ctx: Context):
    """Eq (4): the force offset is printed eps_4 (undefined); Table 1 has c1-c4. It cancels."""
    F1, F2 = eq4_forces()
    cancels = is_zero(sp.diff(F1 - F2, S.c4))
    yield Check("4", "F_i = P_i (c1 eps_i^2 + c2 eps_i + c3) + eps_4", "erratum",
                "the offset is printed as varepsilon_4, a symbol the paper never defines; Table 1 lists "
                "c1-c4, so it is c4" + ("; it cancels in (F1 - F2) r, so its value is immaterial"
                                        if cancels else ""),
                r"F_1 = P_1(c_1\varepsilon_1^2 + c_2\varepsilon_1 + c_3) + \varepsilon_4",
                tex(sp.Eq(sp.Symbol("F_1"), F1)), corrected=tex(sp.Eq(sp.Symbol("F_1"), F1)))
    yield Check("4", "the offset c4 does not enter the net moment (F1 - F2) r",
                "verified" if cancels else "erratum",
                "d/dc4 (F1 - F2) simplifies to 0" if cancels else "c4 enters the net moment",
                "", tex(sp.expand(F1 - F2)), corrected="" if cancels else tex(sp.expand(F1 - F2)))


@check
def eq5_linearization(ctx: Context):
    """Eq (5): derived Taylor expansion at theta = 0, u = 0 against each printed coefficient."""
    lin, printed = eq5_linearize(), eq5_printed()
    k0 = {S.k0: S.c0}
    yield Check("5", "theta = 0, u = 0, d = 0 is an equilibrium of (1)-(4) (the expansion point)",
                "verified" if lin.equilibrium == 0 else "erratum",
                f"theta'' at the expansion point simplifies to {lin.equilibrium}", "", tex(lin.equilibrium),
                corrected="" if lin.equilibrium == 0 else tex(lin.equilibrium))
    yield Check("5", "k0 in (5) is the pressure factor c0", "assumption",
                "k0 is printed in (5) but never defined; k0 := c0 is the only reading that makes the "
                "printed omega1 equal the derived one", r"k_0", r"k_0 = c_0")
    yield compare("5", "omega1 = 2 k0 u0 r^2 (2 c1 eps0 + c2) / (l0 J)", printed["omega1"].subs(k0),
                  lin.omega1, lhs=r"\omega_1", ok="derived coefficient of theta equals the printed one (k0 = c0)",
                  bad="coefficient of theta differs")
    ratio = sp.simplify(printed["omega2"].subs(k0) / lin.omega2)
    yield compare("5", "omega2 = 2 k0 u0 r (c1 eps0^2 + c2 eps0 + c3) / J", printed["omega2"].subs(k0),
                  lin.omega2, lhs=r"\omega_2", ok="derived coefficient of u equals the printed one",
                  bad=f"printed/derived = {ratio} = {float(ratio.subs({S.u0: ctx.params.physical.u0, S.c_u: ctx.params.physical.c_u})):.6g} "
                      "for this params file: u enters through u_l - u_r = 2 c_u u, so c_u (not u0) "
                      "multiplies it; the toolkit uses the derived omega2")
    derived_line = S.omega1 * S.theta + S.omega2 * S.u + S.d_s
    yield compare("5", "theta'' = omega1 theta' + omega2 u + d_s (second line)", printed["second_line"],
                  derived_line, lhs=r"\ddot{\theta}", ok="second line matches",
                  bad="omega1 is the coefficient of theta in the first line (and in (7)); the theta' term "
                      "is inside d_s, so the second line must read omega1 theta")
    yield compare("5", "d_s = -(b_v/J) theta' + d", printed["d_s"], lin.d_s, lhs="d_s",
                  ok="d_s matches",
                  bad="the external disturbance enters theta'' divided by J and with the sign of (1); "
                      "harmless for the design (d is any bounded signal) but not the printed d")
    rem = sp.Poly(sp.expand(lin.remainder), S.theta, S.theta_dot, S.u, S.d)
    second_order = all(sum(m) >= 2 for m in rem.monoms())
    yield Check("5", "(5) is the linearization of (1)-(4): what it drops is of second order",
                "verified" if second_order else "erratum",
                "exactly, (1)-(4) = (5) + the remainder shown (every term of degree >= 2 in theta, u); "
                "the nonlinear plant is (5) with input gain omega2 + 2 c0 c_u c1 r^3 theta^2/(J l0^2)",
                "", tex(sp.Eq(sp.Symbol(r"\ddot{\theta} - (\omega_1\theta + \omega_2 u + d_s)"), lin.remainder)),
                corrected="" if second_order else tex(lin.remainder))


@check
def eq7_state_space_check(ctx: Context):
    """Eq (7): (5) with the faulty input (6) u = rho v + phi, and the control direction eta > 0."""
    _, x2_dot = eq7_state_space()
    v = ctx.values
    yield Check("6", "u = rho v + phi with rho >= rho_min > 0 keeps the sign of the input gain",
                "verified", "rho omega2 >= rho_min omega2 = eta > 0 for every admissible fault: a multiplicative "
                "fault weakens but never reverses the actuator", r"u = \rho v + \phi", r"\rho\omega_2 \geq \eta > 0")
    yield compare("7", "x2' = omega1 x1 + rho omega2 v + phi omega2 + d_s", eq7_printed(), x2_dot,
                  lhs=r"\dot{x}_2", ok="substituting (6) into (5) (theta = x1) gives the printed (7)",
                  bad="(7) does not follow from (5)-(6)")
    yield Check("7", "the control direction is known: eta = rho_min omega2 > 0", "verified",
                f"omega2 > 0 iff c1 eps0^2 + c2 eps0 + c3 > 0 (c0, c_u, r, J > 0); here eta = "
                f"{ctx.params.fault.rho_min:.6g} * {v.omega2:.6g} = {v.eta:.6g} > 0 "
                "(a params file with eta <= 0 is refused by make verify)",
                r"\eta = \rho_{\min}\omega_2 > 0", rf"\eta = {v.eta:.6g}", **_eta_range(ctx))


def _eta_range(ctx: Context) -> dict:
    """The paper's file: eta > 0 over the eps0 for which omega2 > 0, under both units readings."""
    if not ctx.params.scenario.paper_section5:
        return {}
    sub = {k: x for k, x in physical_subs(ctx.params).items() if k is not S.eps0}
    positive = sp.solveset(eq5_linearize().omega2.subs(sub) > 0, S.eps0, sp.Interval.Ropen(0, 1))
    return dict(assumption=units_assumption(ctx.params),
                holds_for=f"eta > 0 for eps0 in {fmt_set(positive)} (omega2 > 0 there) under either units reading; "
                          + units_range(ctx.params, ("omega1", "omega2", "eta")))


@check
def eq8_9_errors(ctx: Context):
    """Eqs (8)-(9): the error dynamics and the filtered error's derivative."""
    e1_dot, e2_dot = eq8_error_dynamics()
    printed_e2_dot = S.omega1 * S.x1 + S.rho * S.omega2 * S.v + S.phi * S.omega2 + S.d_s - S.x2d_dot
    yield compare("8", "e1' = e2", S.x2 - S.x2d, e1_dot, lhs=r"\dot{e}_1",
                  ok="follows from (7) with e1 = x1 - x1d, e2 = x2 - x2d", bad="(8) does not follow")
    yield compare("8", "e2' = omega1 x1 + rho omega2 v + phi omega2 + d_s - x2d'", printed_e2_dot, e2_dot,
                  lhs=r"\dot{e}_2", ok="follows from (7) with e2 = x2 - x2d", bad="(8) does not follow")
    printed_s_dot = (S.lambda_s * S.e2 + S.omega1 * S.x1 + S.rho * S.omega2 * S.v + S.phi * S.omega2
                     + S.d_s - S.x2d_dot)
    yield compare("9", "s' = lambda_s e2 + omega1 x1 + rho omega2 v + phi omega2 + d_s - x2d'",
                  printed_s_dot, eq9_s_dot(), lhs=r"\dot{s}", ok="follows from s = lambda_s e1 + e2 and (8)",
                  bad="(9) does not follow")
    yield Check("9", "s = lambda_s e1 + e2 'with lambda > 0'", "erratum",
                "the condition names lambda, a symbol not used elsewhere; the gain is lambda_s",
                r"\lambda > 0", r"\lambda_s > 0", corrected=r"\lambda_s > 0")
    yield Check("9-13", "equations are numbered consecutively", "erratum",
                "numbering jumps from (9) to (13); there are no equations (10)-(12)",
                r"(9) \to (13)", "", corrected=r"(9) \to (10)")
