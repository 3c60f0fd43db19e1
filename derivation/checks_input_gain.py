"""Checks of the input gain the sampled loop's b bounds (derivation.input_gain): d(x2')/du of (1)-(4)
derived in SymPy, and whether (5)'s rho_bar omega2 (the linearization at theta = 0) bounds it over
the file's operating range."""
from __future__ import annotations

import sympy as sp

from .checks import Check, Context, check, is_zero, tex
from .input_gain import DELTA, input_gain_bound_of, input_gain_excess, input_gain_noted, nonlinear_input_gain, sup_gain

EQ = "Sampled loop"


def gain_form_holds(noted: sp.Expr) -> bool:
    """True when ``noted`` is d(x2')/du of (1)-(4) (derived, in delta = r theta/l0)."""
    return is_zero(nonlinear_input_gain() - noted)


@check
def sampled_input_gain(ctx: Context):
    """d(x2')/du of (1)-(4), and b = rho_bar sup of it against (5)'s rho_bar omega2."""
    p, val = ctx.params, ctx.values
    noted = input_gain_noted()
    ok = gain_form_holds(noted)
    rho_bar, b, rng = input_gain_bound_of(p)
    top, at = sup_gain(p, rng.theta_op)
    yield Check(EQ, "(toolkit) the input gain of (1)-(4) is d(x2')/du = omega2 + 2 r c0 c_u c1 delta^2/J, "
                "delta = r theta/l0: (5)'s omega2 only at theta = 0",
                "verified" if ok else "erratum",
                "SymPy's d/du of (1)-(4) (model.nonlinear_x2_dot) with theta = delta l0/r, minus the derived (5)'s "
                f"omega2: {tex(input_gain_excess())}; the two muscles' profiles c1 (eps0 +- delta)^2 + ... add "
                "2 c1 delta^2, the odd terms cancel. With a valve at its limit that muscle's term drops out, so the "
                "unlimited chain bounds the gain",
                r"\partial\dot x_2/\partial u = \omega_2 + 2rc_0c_uc_1\delta^2/J",
                r"\partial\dot x_2/\partial u = " + tex(sp.collect(nonlinear_input_gain(), DELTA)),
                corrected="" if ok else tex(nonlinear_input_gain()))
    linear = rho_bar * val.omega2
    covers = linear >= b * (1 - 1e-12)
    yield Check(EQ, f"{p.scenario.name}: (5)'s rho_bar omega2 (the linearization at theta = 0) bounds rho d(x2')/du "
                "of (1)-(4) over the operating range", "verified" if covers else "erratum",
                f"rho_bar omega2 = {rho_bar:.6g} x {val.omega2:.6g} = {linear:.6g} against rho_bar sup d(x2')/du = "
                f"{b:.6g} (at theta = {at:.6g} rad, gain {top:.6g}) over {rng.text()}, rho <= rho_bar = {rho_bar:.6g}: "
                + ("the linearization's gain is the largest (c1 <= 0)" if covers else
                   f"the linearization understates it by {100 * (b / linear - 1):.3g}% (c1 > 0); the toolkit's b is the "
                   "supremum (PAM_FTC_INPUT_GAIN_MAX, the sampled-loop condition)"),
                r"b = \bar\rho\,\omega_2", rf"b = \bar\rho\sup_{{|\theta| \leq \theta_{{op}}}}\partial\dot x_2/\partial u "
                rf"= {b:.6g}",
                corrected="" if covers else rf"b = \bar\rho\sup\partial\dot x_2/\partial u = {b:.6g}",
                remedy=None if covers else {},
                assumption=f"{rng.text()}; rho <= rho_bar = {rho_bar:.6g}",
                holds_for="every operating range (the gain is largest at theta = 0)" if covers else
                          "theta_op = 0 only (the gain grows with |theta|)")
