"""CasADi SX Functions built from derivation/'s SymPy expressions (translated, never retyped).

- ``controller_law``:  the continuous-time controller (18)-(22): v, s, p_hat_dot, G_hat_dot.
- ``controller_step``: the sampled controller of the firmware API: v, s now, the estimates one
  sample ahead (Euler or exact leakage), inputs and outputs laid out as codegen/layout.py says.
- ``closed_loop_rhs``: plant (7) or (1)-(4) behind the fault (6) and the limited valves
  (derivation/plant.py), with the continuous controller and adaptive laws; state [x1, x2, p_hat, G_hat].
- ``valve_function``: the command the valves receive and their two limited voltages, for the records.
- ``rk4_step``: one fixed-step RK4 step of that right-hand side, from plain SX.
"""
from __future__ import annotations

import functools

import casadi as ca
import sympy as sp

from derivation import symbols as S
from derivation.control_law import TS, control_law, controller_step_program
from derivation.plant import eq2_3_limited_voltages, faulty_command, plant_x2_dot, valve_range
from derivation.params import Params
from derivation.scenario import physical_subs, scenario_values, section5_signals

from .bridge import Translator
from .layout import STEP_INPUTS, STEP_OUTPUTS, step_constants

PLANTS = ("linear", "nonlinear")

# SymPy symbol of each scalar step input (arrays map element-wise to S.p_hat, S.g_hat).
_INPUT_SYMBOLS = {
    "x1": S.x1, "x2": S.x2, "yd": S.x1d, "yd_dot": S.x2d, "yd_ddot": S.x2d_dot,
    "lambda_s": S.lambda_s, "gamma0": S.gamma0, "gamma1": S.gamma1, "gamma2": S.gamma2,
    "h1": S.h1, "h2": S.h2, "eps_v": S.eps_v, "ts": TS,
    "input_gain_max": S.input_gain_max, "eps_w": S.eps_w, "u_max": S.u_max,
}
_ARRAY_SYMBOLS = {"p_hat": S.p_hat, "g_hat": S.g_hat}


def _step_inputs(names=None, constants=()) -> tuple[list[ca.SX], dict[sp.Symbol, ca.SX], list[str]]:
    """SX symbols for the step's inputs (in layout order, then ``constants``) and the SymPy -> SX map."""
    sx, mapping, used = [], {}, []
    for m in [*STEP_INPUTS, *constants]:
        if names is not None and m.name not in names:
            continue
        sym = ca.SX.sym(m.name, m.size)
        sx.append(sym)
        used.append(m.name)
        if m.size == 1:
            mapping[_INPUT_SYMBOLS[m.name]] = sym
        else:
            mapping.update({_ARRAY_SYMBOLS[m.name][i]: sym[i] for i in range(m.size)})
    return sx, mapping, used


def constant_values(params: Params, robust: str | None = None, saturate: bool | None = None) -> list[float]:
    """Values of the variant's compile-time constants (layout.step_constants order) for a params file.

    b = rho_bar * sup d(x2')/du over the operating angles (derivation.sampled.input_gain_bound), with
    rho_bar = max(1, rho_inf, rho_inf + rho_amp) (the file's rho(t) and the campaign's profiles stay
    below it); eps_w from [controller]; u_max = min(u0 - u_l_min,
    u_l_max - u0)/c_u, the largest |u| with both valve voltages u0 +- c_u u inside [u_l_min, u_l_max].
    """
    c, a = params.controller, params.actuator
    robust = c.robust if robust is None else robust
    saturate = a.saturate if saturate is None else saturate
    from derivation.actuator import u_max_value
    from derivation.sampled import input_gain_bound
    values = {"eps_w": float(c.eps_w), "u_max": u_max_value(params)}
    if robust == "sampled":
        values["input_gain_max"] = input_gain_bound(params)[1]
    return [values[m.name] for m in step_constants(robust, saturate)]


def controller_law(regressor: str = "paper") -> ca.Function:
    """Continuous-time controller (18)-(22): (inputs, p_hat, g_hat, gains but ts) -> (v, s, p_hat_dot, g_hat_dot)."""
    sx, mapping, names = _step_inputs([m.name for m in STEP_INPUTS if m.name != "ts"])
    tr = Translator(mapping)
    law = control_law(regressor)
    outs = [tr(law.v), tr(law.s), tr(law.p_hat_dot), tr(law.g_hat_dot)]
    return ca.Function("pam_ftc_law", sx, outs, names, ["v", "s", "p_hat_dot", "g_hat_dot"])


@functools.lru_cache(maxsize=None)
def controller_step(regressor: str = "paper", discretization: str = "euler", robust: str = "paper",
                    saturate: bool = False) -> ca.Function:
    """Sampled controller step of the C contract (layout.STEP_INPUTS -> layout.STEP_OUTPUTS).

    Translated from derivation's StepProgram (the named intermediates of (8)-(22)), so that CasADi
    forms each gain product and shared quantity once; equal to derivation.control_law.controller_step.
    Variants with compile-time constants (robust 'sampled': b, eps_w; saturate: u_max) take them as
    further inputs after the layout's, in layout.step_constants order (values: constant_values).
    With saturation, output v is the limited differential command |v| <= u_max (the fault then acts on it).
    """
    sx, mapping, names = _step_inputs(constants=step_constants(robust, saturate))
    tr = Translator(mapping)
    prog = controller_step_program(regressor, discretization, robust, saturate)
    tr.assign(prog.assignments)
    outs = ca.cse([tr(prog.v), tr(prog.s), tr(prog.p_hat_next), tr(prog.g_hat_next)])
    return ca.Function("pam_ftc_step", sx, outs, names, [m.name for m in STEP_OUTPUTS])


@functools.lru_cache(maxsize=None)
def controller_step_split(regressor: str = "paper", discretization: str = "euler", robust: str = "paper",
                          saturate: bool = False) -> ca.Function:
    """controller_step with its one tanh cut out, for the certified fast path (codegen/certify.py).

    Inputs: those of controller_step, then ``tanh_value``; outputs: layout.STEP_OUTPUTS with v written
    in terms of tanh_value, then ``tanh_arg`` (s*G_hat^T w/eps_v, or /eps_s). With tanh_value =
    tanh(tanh_arg) every output is the same expression tree as controller_step's, hence the same bits.
    With saturation the anti-windup switch is cut out too: a further input ``sigma_value`` replaces
    sigma in the estimates, and two further outputs come before tanh_arg and after it: ``v_raw`` (the
    command before the limit, which the contract requires finite) first, ``sigma_arg`` (sigma in terms
    of tanh_value) last; sigma_value = sigma_arg gives controller_step's bits. Work variables are
    not reused (live_variables off), so the instruction list can be split and reordered safely.
    """
    sx, mapping, names = _step_inputs(constants=step_constants(robust, saturate))
    t = ca.SX.sym("tanh_value")
    tr = Translator(mapping)
    args = tr.hold(sp.tanh, t)
    prog = controller_step_program(regressor, discretization, robust, saturate)
    held = [t]
    sigma_arg = []
    if saturate:
        sigma = ca.SX.sym("sigma_value")
        held.append(sigma)
        for sym, expr in prog.assignments:
            if sym == prog.sigma:
                sigma_arg.append(tr(expr))
                tr.symbols[sym] = sigma
            else:
                tr.assign([(sym, expr)])
    else:
        tr.assign(prog.assignments)
    outs = [tr(prog.v), tr(prog.s), tr(prog.p_hat_next), tr(prog.g_hat_next)]
    extra = [tr(prog.v_raw)] if saturate else []
    if len(args) != 1:
        raise ValueError(f"the step has {len(args)} tanh calls; the certified fast path handles exactly one")
    outs = ca.cse(outs + extra + args + sigma_arg)
    out_names = [m.name for m in STEP_OUTPUTS] + (["v_raw"] if saturate else []) + ["tanh_arg"] + \
        (["sigma_arg"] if saturate else [])
    in_names = names + ["tanh_value"] + (["sigma_value"] if saturate else [])
    return ca.Function("pam_ftc_step_split", sx + held, outs, in_names, out_names, {"live_variables": False})


def closed_loop_rhs(params: Params, plant: str = "linear", regressor: str | None = None) -> ca.Function:
    """Closed-loop ODE of Section 5: (t, X) -> X_dot with X = [x1, x2, p_hat(3), G_hat(4)].

    plant 'linear' is (7) with the derived omega1, omega2; 'nonlinear' is (1)-(4); both driven through
    the fault (6) and the limited valves, with the friction of derivation/plant.py.
    """
    if plant not in PLANTS:
        raise ValueError(f"plant must be one of {PLANTS}, got {plant!r}")
    regressor = regressor or params.controller.regressor
    t = ca.SX.sym("t")
    X = ca.SX.sym("X", 9)
    sig = section5_signals(params)
    g = params.gains
    mapping = {S.t: t, S.x1: X[0], S.x2: X[1], **{S.p_hat[i]: X[2 + i] for i in range(3)},
               **{S.g_hat[i]: X[5 + i] for i in range(4)}}
    law = control_law(regressor)
    gains = {S.lambda_s: g.lambda_s, S.gamma0: g.gamma0, S.gamma1: g.gamma1, S.gamma2: g.gamma2,
             S.h1: g.h1, S.h2: g.h2, S.eps_v: g.eps_v}
    ref = {S.x1d: sig.yd, S.x2d: sig.yd_dot, S.x2d_dot: sig.yd_ddot}
    tr = Translator(mapping)
    tr.symbols[S.v] = tr(law.v.subs(ref).subs(gains))                     # (18), then the faults (6):
    tr.symbols[S.u] = tr(faulty_command(S.v, sig.rho, sig.phi))
    xdot = ca.vertcat(X[1], tr(_plant_x2_dot(params, plant)), tr(law.p_hat_dot.subs(ref).subs(gains)),
                      tr(law.g_hat_dot.subs(ref).subs(gains)))
    return ca.Function(f"pam_ftc_closed_loop_{plant}", [t, X], [ca.cse(xdot)], ["t", "X"], ["X_dot"])


def rk4_step(rhs: ca.Function, h: float) -> ca.Function:
    """One classical RK4 step of length h of an (t, X) -> X_dot Function, from plain SX."""
    t, X = ca.SX.sym("t"), ca.SX.sym("X", rhs.size1_in(1))
    return ca.Function(rhs.name() + "_rk4", [t, X], [_rk4(lambda tt, xx: rhs(tt, xx), t, X, h)], ["t", "X"], ["X_next"])


def _rk4(f, t, x, h):
    """One classical RK4 step of x' = f(t, x): stages at t, t + h/2, t + h/2, t + h."""
    k1 = f(t, x)
    k2 = f(t + h / 2, x + h / 2 * k1)
    k3 = f(t + h / 2, x + h / 2 * k2)
    k4 = f(t + h, x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def plant_rhs(params: Params, plant: str = "linear") -> ca.Function:
    """Plant alone, for sampled-data loops: (t, x[2], v) -> x_dot, with Section 5's faults and d_s."""
    if plant not in PLANTS:
        raise ValueError(f"plant must be one of {PLANTS}, got {plant!r}")
    t, x, v = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("v")
    sig = section5_signals(params)
    tr = Translator({S.t: t, S.x1: x[0], S.x2: x[1], S.v: v})
    tr.symbols[S.u] = tr(faulty_command(S.v, sig.rho, sig.phi))
    return ca.Function(f"pam_ftc_plant_{plant}", [t, x, v], [ca.vertcat(x[1], tr(_plant_x2_dot(params, plant)))],
                       ["t", "x", "v"], ["x_dot"])


def _plant_x2_dot(params: Params, plant: str) -> sp.Expr:
    """x2_dot of plant (7) or of (1)-(4) in x1, x2, t and the command u the valves receive: the
    derivation's chain (derivation/plant.py): valves limited to [u_l_min, u_l_max], friction b_v in d_s
    unless the file's d_s lumps it."""
    sig, vals = section5_signals(params), scenario_values(params)
    return plant_x2_dot(params, plant, S.u, sig.external, vals.omega1, vals.omega2)


def valve_function(params: Params) -> ca.Function:
    """(t, v) -> (u, u_l1, u_l2): the command the valves receive (6) and their limited voltages (2)-(3)."""
    t, v = ca.SX.sym("t"), ca.SX.sym("v")
    sig = section5_signals(params)
    tr = Translator({S.t: t, S.v: v})
    u = faulty_command(S.v, sig.rho, sig.phi)
    lo, hi = valve_range(params)
    volts = [x.subs(physical_subs(params)) for x in eq2_3_limited_voltages(u, lo, hi)]
    return ca.Function("pam_ftc_valves", [t, v], [tr(u), *map(tr, volts)], ["t", "v"], ["u", "u_l1", "u_l2"])


def plant_sample_step(rhs: ca.Function, ts: float, substeps: int) -> ca.Function:
    """(t_k, x_k, v_k) -> x(t_k + ts): v held (zero-order hold), `substeps` RK4 steps of ts/substeps.

    Sub-step j starts at t_k + j*h, h = ts/substeps; its stages are at t, t + h/2, t + h/2, t + h.
    """
    t0, x0, v = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("v")
    h, x = ts / substeps, x0
    for j in range(substeps):
        x = _rk4(lambda tt, xx: rhs(tt, xx, v), t0 + j * h, x, h)
    return ca.Function(rhs.name() + "_zoh", [t0, x0, v], [x], ["t", "x", "v"], ["x_next"])
