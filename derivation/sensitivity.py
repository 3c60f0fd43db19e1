"""What the verdicts and Theorem 1's numbers rest on beyond the printed text, and how they move.

Three things the paper leaves open, each evaluated from the params file and the derived SymPy
expressions (nothing typed in):

- eps0, the initial contraction ratio (not printed). Its admissible range is where both contraction
  ratios eps0 +/- r theta/l0 stay in [0, 1) along the reference |theta| <= |A| and omega2 > 0.
- The reading of Section 5's disturbance 'd_v' (a symbol the paper never defines): the lumped d_s
  of (7) (the toolkit's reading), or the external moment d of (1), entering through the derived (5)
  (d_s = -(b_v/J) x2 - d/J) or through the printed (5) (d_s = -(b_v/J) x2 + d).
- The units reading of the printed numbers: lengths in cm with J in kg cm^2 (the file's 'cm'), or
  the same lengths converted to SI (m, kg m^2), the other c's unchanged as printed.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
import sympy as sp
from scipy.optimize import brentq

from . import symbols as S
from .lyapunov import KAPPA_PRINTED, lemma1_kappa
from .model import eq4_contraction_ratios, eq5_linearize, eq5_printed
from .params import Params
from .scenario import eq14_lambdas_of, physical_subs, section5_disturbance, theorem1_mu, theorem1_p

UNIT_READINGS = ("cm", "SI")
# 'd_v' of Section 5 read as: the d_s of (7); the d of (1) through the derived (5); through the printed (5)
DISTURBANCE_READINGS = {
    "d_s": "d_v is the lumped d_s of (7) (the toolkit's reading)",
    "d, derived (5)": "d_v is the external moment d of (1): d_s = -(b_v/J) x2 - d_v/J (derived (5))",
    "d, printed (5)": "d_v is d of (1) in the printed (5): d_s = -(b_v/J) x2 + d_v",
}
SCAN = 161            # eps0 grid over the admissible range, refined by brentq at each sign change
_SCALE = {"r": 1, "l0": 1, "J": 2, "b_v": 2}     # powers of the length unit in each converted parameter


def units_variant(params: Params, reading: str) -> Params:
    """The file read in another unit set: the printed lengths r, l0 and J, b_v (kg length^2) converted,
    every other number as printed. 'cm' and 'SI' of a file in either unit set."""
    have = "cm" if params.scenario.length_unit == "cm" else "SI"
    if reading == have:
        return params
    factor = 0.01 if reading == "SI" else 100.0
    ph = params.physical
    physical = dataclasses.replace(ph, **{k: getattr(ph, k) * factor**n for k, n in _SCALE.items()})
    scenario = dataclasses.replace(params.scenario, length_unit="m" if reading == "SI" else "cm")
    return dataclasses.replace(params, physical=physical, scenario=scenario)


@functools.lru_cache(maxsize=1)
def _linearization():
    return eq5_linearize()


@functools.lru_cache(maxsize=16)
def eps0_interval(params: Params, theta_abs: float) -> sp.Set:
    """eps0 in [0, 1) for which both ratios of (4) stay in [0, 1) ([0, eps_max] when the file gives an
    eps_max < 1) at theta = +/-theta_abs and omega2 > 0."""
    sub = {k: v for k, v in physical_subs(params).items() if k is not S.eps0}
    eps_max = params.physical.eps_max
    upper = (lambda e: e < 1) if eps_max >= 1 else (lambda e: e <= eps_max)
    conds = [c for th in (theta_abs, -theta_abs) for e in eq4_contraction_ratios(th) for c in (e >= 0, upper(e))]
    conds.append(_linearization().omega2 > 0)
    out = sp.Interval.Ropen(0, 1)
    for c in conds:
        out = out & sp.solveset(c.subs(sub), S.eps0, sp.Interval.Ropen(0, 1))
    return out


def ratio_range_text(params: Params) -> str:
    """The contraction ratios' range as the checks state it: [0, 1), or [0, eps_max] for a file's eps_max < 1."""
    e = params.physical.eps_max
    return "[0, 1)" if e >= 1 else f"[0, {e:.6g}]"


def admissible_eps0(params: Params) -> sp.Set:
    """eps0 for which the model holds along the file's reference (|theta| <= |A|)."""
    return eps0_interval(params, abs(params.reference.amplitude))


def fmt_set(s: sp.Set, empty: str = "no eps0 in [0, 1)") -> str:
    """An interval or union as [a, b), numbers to 4 significant digits."""
    if s.is_empty:
        return empty
    if isinstance(s, sp.Union):
        return " and ".join(fmt_set(a) for a in s.args)
    if isinstance(s, sp.FiniteSet):
        return "{" + ", ".join(f"{float(x):.4g}" for x in s) + "}"
    return (("(" if s.left_open else "[") + f"{float(s.start):.4g}, {float(s.end):.4g}"
            + (")" if s.right_open else "]"))


@functools.lru_cache(maxsize=16)
def _omegas(params: Params):
    """omega1(eps0), omega2(eps0) of the derived (5) with the file's other values (numpy functions)."""
    lin = _linearization()
    sub = {k: v for k, v in physical_subs(params).items() if k is not S.eps0}
    return (sp.lambdify(S.eps0, lin.omega1.subs(sub), "numpy"), sp.lambdify(S.eps0, lin.omega2.subs(sub), "numpy"))


def disturbance_along_reference(params: Params, reading: str, n: int = 20_001):
    """t, x1d, x2d' and d_s along two periods of the reference, d_s per the reading of 'd_v'."""
    ref, dist = params.reference, params.disturbance
    t = np.linspace(0.0, 2.0 / max(ref.omega_over_pi, 1e-12), n)
    xd, xd_dot = ref.amplitude * np.cos(ref.omega * t), -ref.amplitude * ref.omega * np.sin(ref.omega * t)
    d_v = section5_disturbance(dist.a_sin, dist.a_sgn)
    if reading == "d_s":                  # the plant's d_s: the friction added unless the file lumps it
        from .plant import plant_d_s
        d_s = plant_d_s(params, d_v)
    else:
        form = _linearization().d_s if reading == "d, derived (5)" else eq5_printed()["d_s"]
        d_s = form.subs({S.d: d_v, S.theta_dot: S.x2}).subs(physical_subs(params))
    f = sp.lambdify((S.x1, S.x2), d_s, "numpy")
    return t, xd, -ref.omega**2 * xd, np.broadcast_to(f(xd, xd_dot), t.shape)


def u_ff_max_function(params: Params, reading: str = "d_s"):
    """eps0 (scalar or array) -> max |u_ff| over the reference, u_ff = (x2d' - omega1 x1d - d_s)/omega2
    (rho = 1, phi = 0), V: the input (7) needs to hold the state on the reference."""
    om1, om2 = _omegas(params)
    _, xd, xd_ddot, d_s = disturbance_along_reference(params, reading)
    rest = xd_ddot - d_s

    def f(eps0):
        e = np.atleast_1d(np.asarray(eps0, dtype=float))[:, None]
        w1 = np.broadcast_to(om1(e), e.shape)          # a constant omega1 (c1 = 0) lambdifies to a scalar
        return np.max(np.abs(rest - w1 * xd), axis=1) / np.ravel(om2(e) + 0.0 * e)
    return f


@dataclass(frozen=True)
class ValveRange:
    """Where the feedforward fits |u| <= u_max over the admissible eps0, for one reading."""
    disturbance: str
    units: str
    u_ff_at_file: float        # max |u_ff| at the file's eps0
    thresholds: tuple          # eps0 where max |u_ff| = u_max, inside the admissible range
    fits: sp.Set               # admissible eps0 with max |u_ff| <= u_max
    fails: sp.Set              # the rest of the admissible range


def valve_range(params: Params, u_max: float, disturbance: str = "d_s", units: str | None = None) -> ValveRange:
    """Scan the admissible eps0 for max |u_ff| - u_max, refine each sign change (brentq)."""
    units = units or ("cm" if params.scenario.length_unit == "cm" else "SI")
    uff = u_ff_max_function(units_variant(params, units), disturbance)
    adm = admissible_eps0(params)
    at_file = float(uff(params.physical.eps0)[0])
    if adm.is_empty:
        return ValveRange(disturbance, units, at_file, (), sp.EmptySet, sp.EmptySet)
    lo, hi = float(adm.inf), float(adm.sup)
    grid = np.linspace(lo, hi, SCAN)
    g = uff(grid) - u_max
    roots = tuple(sorted({float(x) for x, gx in zip(grid, g) if gx == 0}
                         | {brentq(lambda x: float(uff(x)[0]) - u_max, a, b, xtol=1e-12)
                            for a, b, ga, gb in zip(grid[:-1], grid[1:], g[:-1], g[1:]) if ga * gb < 0}))
    edges = [lo, *roots, hi]
    fits = sp.EmptySet
    for a, b in zip(edges[:-1], edges[1:]):
        if uff(0.5 * (a + b))[0] <= u_max:
            fits = fits | sp.Interval(sp.Float(a, 15), sp.Float(b, 15))
    fits = fits & adm
    return ValveRange(disturbance, units, at_file, roots, fits, sp.Complement(adm, fits))


@dataclass(frozen=True)
class Theorem1Numbers:
    """omega1, omega2, eta, mu1, mu2 (derived and printed form) and the bound (23), one eps0 and reading."""
    units: str
    eps0: float
    omega1: float
    omega2: float
    eta: float
    mu1: float
    mu2: float
    mu2_printed: float
    s_bound: float
    s_bound_printed: float


def theorem1_numbers(params: Params, eps0: float, units: str | None = None) -> Theorem1Numbers:
    """Theorem 1's numbers for the file's regressor at one eps0 in one units reading."""
    units = units or ("cm" if params.scenario.length_unit == "cm" else "SI")
    prm = units_variant(params, units)
    om1, om2 = (float(f(eps0)) for f in _omegas(prm))
    f, dist, ref, g = prm.fault, prm.disturbance, prm.reference, prm.gains
    regressor = prm.controller.regressor
    eta = f.rho_min * om2
    lam = eq14_lambdas_of(max(abs(f.phi_min), abs(f.phi_max)), f.rho_min, dist.a_sin, dist.a_sgn, eta,
                          ref.amplitude, ref.omega, regressor)
    beta = (max(f.rho_inf, f.rho_inf + f.rho_amp) - f.rho_min) / f.rho_min
    p = theorem1_p(eta, om1, g.lambda_s, regressor)
    mu1, mu2 = (float(x) for x in theorem1_mu(eta, g, p, (*lam, beta), float(lemma1_kappa())))
    mu2_p = float(theorem1_mu(eta, g, p, (*lam, beta), float(KAPPA_PRINTED), g_coef=1.0)[1])
    return Theorem1Numbers(units, float(eps0), om1, om2, eta, mu1, mu2, mu2_p,
                           math.sqrt(2 * eta * mu2 / mu1), math.sqrt(2 * eta * mu2_p / mu1))


def eps0_points(params: Params) -> list[tuple[str, float]]:
    """The eps0 values of the sensitivity table: the admissible range's ends, the file's value and
    the valve threshold (toolkit's reading of d_v) when inside; labelled, sorted, without repeats."""
    adm = admissible_eps0(params)
    if adm.is_empty:
        return [("file", params.physical.eps0)]
    from .actuator import u_max_value
    pts = {float(adm.inf): "lower end", float(adm.sup): "upper end" + (" (limit)" if adm.right_open else "")}
    for r in valve_range(params, u_max_value(params)).thresholds:
        pts.setdefault(float(r), "valve threshold")
    e = params.physical.eps0
    if e in pts:
        pts[e] = "file, " + pts[e]
    else:
        pts[e] = "file"
    return [(label, x) for x, label in sorted(pts.items())]


def sensitivity_values(params: Params) -> dict | None:
    """The report's sensitivity data (report.json values['sensitivity']): the paper's file only."""
    if not params.scenario.paper_section5:
        return None
    from .actuator import u_max_value
    from .plant import NO_VALVE_RANGE, valve_range_declared
    u_max = u_max_value(params)
    declared = valve_range_declared(params)      # without [actuator]: u_max null, fits/fails not checked
    adm = admissible_eps0(params)
    valve = []
    for units in UNIT_READINGS:
        for dist in DISTURBANCE_READINGS:
            vr = valve_range(params, u_max, dist, units)
            unchecked = f"not checked ({NO_VALVE_RANGE})"
            valve.append({"units": units, "disturbance": dist, "u_ff_max": vr.u_ff_at_file,
                          "u_max": u_max if declared else None, "thresholds": list(vr.thresholds),
                          "fits": fmt_set(vr.fits, "none") if declared else unchecked,
                          "fails": fmt_set(vr.fails, "none") if declared else unchecked})
    rows = [{"label": label, **dataclasses.asdict(theorem1_numbers(params, e, units))}
            for units in UNIT_READINGS for label, e in eps0_points(params)]
    return {"eps0": params.physical.eps0, "eps0_admissible": fmt_set(adm), "regressor": params.controller.regressor,
            "valve": valve, "theorem1": rows}


def theorem1_spread(params: Params, units: str, n: int = 81) -> dict[str, tuple[float, float]]:
    """min and max of each Theorem 1 number over the admissible eps0 (n grid points, ends included)."""
    adm = admissible_eps0(params)
    if adm.is_empty:
        return {}
    rows = [theorem1_numbers(params, e, units) for e in np.linspace(float(adm.inf), float(adm.sup), n)]
    keys = ("omega1", "omega2", "eta", "mu2", "mu2_printed", "s_bound", "s_bound_printed")
    return {k: (min(getattr(r, k) for r in rows), max(getattr(r, k) for r in rows)) for k in keys}


def units_assumption(params: Params) -> str:
    """What a Theorem 1 number of the paper's file rests on: the units reading and the unprinted eps0."""
    return (f"units reading: lengths in cm, J in kg cm^2 (J printed 'Kg.cm'); eps0 = {params.physical.eps0:.6g} "
            "(not printed)")


def units_range(params: Params, keys: tuple[str, ...]) -> str:
    """Each named Theorem 1 number under the cm and SI readings at the file's eps0, with its spread
    over the admissible eps0 (see the report's sensitivity table)."""
    adm = fmt_set(admissible_eps0(params))
    parts = []
    for units in UNIT_READINGS:
        at = theorem1_numbers(params, params.physical.eps0, units)
        spread = theorem1_spread(params, units)
        vals = ", ".join(f"{k} = {getattr(at, k):.6g}" + (f" ({spread[k][0]:.6g} to {spread[k][1]:.6g})"
                                                          if spread else "") for k in keys)
        parts.append(f"{units}: {vals}")
    return "; ".join(parts) + f" (in parentheses: over eps0 in {adm})"


def _reading_text(params: Params) -> str:
    return "cm (J in kg cm^2)" if params.scenario.length_unit == "cm" else "SI"


def valve_note(params: Params, u_max: float, name: str = "u_max") -> tuple[str | None, dict]:
    """The verdict of 'the feedforward fits |u| <= u_max along the reference' over eps0 (and, for the
    paper's file, over the readings of d_v and of the units): (status, assumption and holds_for).

    status is 'assumption' for the paper's file when the verdict changes inside the admissible eps0
    or between readings (the paper prints neither eps0 nor what d_v is), else None (the verdict at
    the file's values stands)."""
    paper = params.scenario.paper_section5
    vr = valve_range(params, u_max)
    adm = fmt_set(admissible_eps0(params))
    tag = "not printed" if paper else "set by this file"
    assumption = f"eps0 = {params.physical.eps0:.6g} ({tag})"
    text = (f"max |u_ff| <= {name} = {u_max:.4g} V for eps0 in {fmt_set(vr.fits, 'none')}, > {name} for "
            f"{fmt_set(vr.fails, 'none')} (of the admissible {adm}: both ratios in {ratio_range_text(params)} along the reference)")
    if not paper:
        return None, dict(assumption=assumption, holds_for=text)
    assumption += f", d_v read as the d_s of (7), units reading {_reading_text(params)}"
    others, flips = [], not vr.fits.is_empty and not vr.fails.is_empty
    for units in UNIT_READINGS:
        for dist in DISTURBANCE_READINGS:
            if (units, dist) == (vr.units, "d_s"):
                continue
            o = valve_range(params, u_max, dist, units)
            flips = flips or (o.fits.is_empty != vr.fits.is_empty) or (o.fails.is_empty != vr.fails.is_empty)
            others.append(f"{units}, d_v as {dist}: {o.u_ff_at_file:.4g} V, fits for {fmt_set(o.fits, 'no eps0')}")
    holds = (f"{text}, with d_v as the d_s of (7) in the file's units; at the file's eps0 in the other readings "
             f"(d_v as the d of (1) through the derived or the printed (5); SI lengths): " + "; ".join(others))
    return ("assumption" if flips else None), dict(assumption=assumption, holds_for=holds)


def start_note(params: Params, u_max: float) -> dict:
    """The start u(0) = rho(0) v(0) + phi at both ends of the phi range: it involves the law's gains and
    initial estimates, not the plant's eps0 or units."""
    from .actuator import start_command
    f, ini = params.fault, params.initial
    tag = "not printed" if params.scenario.paper_section5 else "set by this file"
    ends = [start_command(params, phi)[2] for phi in (f.phi_min, f.phi_max)]
    fits = [abs(u) <= u_max for u in ends]
    verdict = ("within" if all(fits) else "outside" if not any(fits) else "depending on phi, in or outside")
    return dict(assumption=f"p_hat(0) = {list(ini.p_hat)}, G_hat(0) = {list(ini.g_hat)} ({tag})",
                holds_for=f"every phi in [{f.phi_min:.6g}, {f.phi_max:.6g}]: u(0) from {min(ends):.6g} to "
                          f"{max(ends):.6g} V, {verdict} |u| <= {u_max:.4g} V; every eps0 and units reading "
                          "(u(0) holds no plant parameter)")
