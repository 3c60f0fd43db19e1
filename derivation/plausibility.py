"""Plausibility of a params file: six warnings a new user should read before running a design that
cannot work (a unit slip, a sample period too long for the plant, a reference the valves cannot follow).

Warnings are not errors: the file is valid and every tool runs it. Each warning is one line of at most
TEXT_MAX characters that starts with its name, names the params keys involved (``section.key``) and
gives the numbers with their units. Every number comes from the params file and the derivation
(derivation.scenario, derivation.actuator, derivation.sampled), which are reused, not re-derived; only
the force (4) is evaluated here, at the few points where its extremes lie.

- ``nyquist``: the open-loop mode sqrt(|omega1|) of (5)/(7) against the Nyquist rate pi/ts.
- ``feedforward_range``: max |u_ff| along the reference (7) against the valves of (2)-(3).
- ``sampled_gain``: ts*b*gamma0 of the sampled loop against 1/2.
- ``theorem1_bound``: Theorem 1's (23) through (9) as a bound on |e1|, against the reference amplitude.
- ``force_range``: the pressures (2)-(3) and forces (4) the file implies, against physics and the joint.
- ``reference_bandwidth``: the reference's omega against the closed loop's bandwidth of (9), (18).

A check that cannot be evaluated for a file (a non-finite number, an exception) is reported as a
warning that says so; plausibility() never raises.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .params import MESSAGE_MAX, Params

TEXT_MAX = MESSAGE_MAX   # characters of one warning: the same one-line budget as a refusal

NYQUIST_MARGIN = 10.0
"""sqrt(|omega1|) <= (pi/ts)/NYQUIST_MARGIN, i.e. at least 20 samples per period of the plant's own mode,
omega*ts <= pi/10 = 0.31: the usual rule for sampled control (sample at >= 20x the fastest mode; Astrom
and Wittenmark's rule of thumb omega_c*h = 0.15-0.5 for the crossover omega_c). The sampled loop's analysis (derivation.sampled) expands the
zero-order-hold map e^{A ts} in ts, and omega1 enters it as sqrt(omega1)*ts: at this margin the first
neglected term (sqrt(|omega1|) ts)^2/2 is 5 %; near pi/ts the sampled plant is another plant."""

SAMPLED_GAIN_MAX = 0.5
"""ts*b*gamma0 <= 1/2: the per-sample gain of the feedback -gamma0*s at the largest input gain b. One
sample contracts s without a sign flip while ts*b*(gamma0 + (G_hat^T w)^2/width) <= 1; the sampled width
eps_s keeps the robust term's share below 1/2 (derivation.control_law.eps_sampled, checks_sampled), so the
feedback may take the other half. Above 1: the feedback alone flips s every sample; above 2: it grows."""

THEOREM1_FRACTION = 1.0
"""Warn when lim sup |e1| <= s_bound/lambda_s is not below THEOREM1_FRACTION * |amplitude|: a joint that
never moves has |e1| = |y_d| <= |amplitude|, so a bound at or above it guarantees nothing about tracking."""

AUTHORITY_MAX = 1e4
"""The valves' full range may accelerate the joint at most AUTHORITY_MAX times what the reference and its
disturbance need (max |y_d'' - d_s|, the part not set by the muscles' own stiffness omega1, and at least
lambda_s^2 |A|, what closing an error of the reference's amplitude at eq 9's corner takes). Fault headroom
1/rho_min, transients and margins ask for 2-100x (the shipped files: about 2 and 70); at 1e4 the task would
use less than one step of a 12-bit valve DAC (1/4096 of its range). A force unit 1e5 off between c0 and
c1..c4 (N/bar against Pa/V) multiplies the ratio by 1e5 and so lands far beyond it."""


@dataclass(frozen=True)
class Implausible:
    """One warning: a stable name (one of NAMES), the params keys involved, and its one-line text."""
    name: str
    keys: tuple[str, ...]
    text: str


NAMES = ("nyquist", "feedforward_range", "sampled_gain", "theorem1_bound", "force_range", "reference_bandwidth")


class _NotEvaluable(Exception):
    """A number a check needs is not finite: the check reports that instead of a verdict."""


def _n(x: float) -> str:
    return f"{x:.4g}"


def _finite(**numbers: float) -> None:
    for name, x in numbers.items():
        if not math.isfinite(x):
            raise _NotEvaluable(f"{name} = {x} is not finite")


def _line(name: str, head: str, *tails: str) -> str:
    """'name: head' plus each tail while the line stays within TEXT_MAX (the head carries the keys)."""
    text = f"{name}: {head}"
    for tail in tails:
        if len(text) + len(tail) <= TEXT_MAX:
            text += tail
    text = " ".join(text.split())   # one line, whatever the numbers printed
    return text if len(text) <= TEXT_MAX else text[:TEXT_MAX - 3] + "..."


def _warn(name: str, keys: tuple[str, ...], head: str, *tails: str) -> Implausible:
    return Implausible(name, keys, _line(name, head, *tails))


def _valves_declared(params: Params) -> bool:
    """False for a file without a valve range ([actuator] absent: u_l in (-inf, inf))."""
    act = params.actuator
    return not (act.u_l_min == -math.inf and act.u_l_max == math.inf)


_OMEGA1_KEYS = ("physical.c0", "physical.c1", "physical.c2", "physical.J")   # omega1 of (5): the force model's slope
_OMEGA2_KEYS = ("physical.c0", "physical.c1", "physical.c2", "physical.c3", "physical.J")   # omega2 of (5)


def nyquist(params: Params, values) -> Implausible | None:
    """sqrt(|omega1|) of (5) (rad/s; an unstable pole for omega1 > 0, an oscillation for omega1 < 0)
    against (pi/ts)/NYQUIST_MARGIN."""
    ts = params.simulation.ts
    mode, limit = math.sqrt(abs(values.omega1)), math.pi / ts / NYQUIST_MARGIN
    _finite(omega1=values.omega1, limit=limit)
    if mode <= limit:
        return None
    keys = ("simulation.ts", *_OMEGA1_KEYS)
    return _warn("nyquist", keys,
                 f"sqrt(|omega1|) = {_n(mode)} rad/s exceeds pi/ts/{NYQUIST_MARGIN:g} = {_n(limit)} rad/s "
                 f"(simulation.ts = {_n(ts)} s; omega1 = {_n(values.omega1)} 1/s^2 of eq 5 from "
                 f"{', '.join(_OMEGA1_KEYS)})",
                 ": the plant's own mode must lie well below the Nyquist rate pi/ts (>= 20 samples per period)")


def feedforward_range(params: Params, values) -> Implausible | None:
    """max |u_ff| along the reference (derivation.actuator.feasibility) against the valves' reach
    (u_l_max - u_l_min)/(2 c_u) (no loop tracks beyond it), their linear range u_max (a valve reaches a
    limit every period beyond it) and, with saturate = true, the clamp's worst fault case."""
    if not _valves_declared(params):
        return None
    from .actuator import feasibility
    feas = feasibility(params, values.omega1, values.omega2, 0.0)   # the start's command is not checked here
    _finite(u_ff_max=feas.u_ff_max, u_max=feas.u_max, reach=feas.reach)
    ref = ("reference.amplitude", "reference.omega_over_pi")
    valves = ("physical.u0", "physical.c_u", "actuator.u_l_min", "actuator.u_l_max")
    need = f"max |u_ff| = {_n(feas.u_ff_max)} V along the reference (eq 7; {', '.join(ref)})"
    if not feas.reach_ok:
        return _warn("feedforward_range", ref + valves[1:],
                     f"{need} exceeds the valves' reach (u_l_max - u_l_min)/(2 c_u) = {_n(feas.reach)} V "
                     f"({', '.join(valves[1:])})", ": no controller can track this reference")
    if not feas.tracking_ok:
        return _warn("feedforward_range", ref + valves,
                     f"{need} exceeds u_max = {_n(feas.u_max)} V ({', '.join(valves)})",
                     ": a valve reaches its limit every period", f" (the reach {_n(feas.reach)} V still covers it)")
    if params.actuator.saturate and not feas.clamp_ok:
        keys = ("actuator.saturate", "fault.rho_min", "fault.phi_min", "fault.phi_max") + ref
        return _warn("feedforward_range", keys,
                     f"with actuator.saturate, (max |u_ff| + max |phi|)/rho_min = {_n(feas.clamp_need)} V exceeds "
                     f"u_max = {_n(feas.u_max)} V ({', '.join(keys[1:])})",
                     ": the clamp on v cannot cover the reference under the worst fault")
    return None


def sampled_gain(params: Params, values) -> Implausible | None:
    """ts*b*gamma0 against SAMPLED_GAIN_MAX, b the input-gain bound of derivation.sampled."""
    from .sampled import input_gain_bound
    ts, gamma0 = params.simulation.ts, params.gains.gamma0
    rho_bar, b = input_gain_bound(params)
    k = ts * b * gamma0
    _finite(b=b, ts_b_gamma0=k)
    if k <= SAMPLED_GAIN_MAX:
        return None
    regime = ("the feedback alone makes s alternate and grow (> 2)" if k > 2 else
              "the feedback alone flips s every sample (> 1)" if k > 1 else
              "under half the per-sample budget 1 is left to the robust term (20)")
    keys = ("simulation.ts", "gains.gamma0", *_OMEGA2_KEYS)
    return _warn("sampled_gain", keys,
                 f"ts*b*gamma0 = {_n(k)} exceeds 1/2 (simulation.ts = {_n(ts)} s, gains.gamma0 = {_n(gamma0)}; "
                 f"b = {_n(b)} 1/(V s^2) bounds rho*dx2'/du, omega2 = {_n(values.omega2)} of eq 5 from "
                 f"{', '.join(_OMEGA2_KEYS)}): {regime}")


def theorem1_bound(params: Params, values) -> Implausible | None:
    """Theorem 1's lim sup |s| <= s_bound (23) for the file's regressor; s = lambda_s e1 + e2 (9) makes e1
    a first-order low-pass of s with DC gain 1/lambda_s, so lim sup |e1| <= s_bound/lambda_s."""
    reg, lam, amp = params.controller.regressor, params.gains.lambda_s, params.reference.amplitude
    if amp == 0:
        return None   # regulation to y_d = 0: no amplitude to compare the bound with
    s_bound = values.bounds[reg].s_bound
    e1 = s_bound / lam
    _finite(s_bound=s_bound)
    if e1 < THEOREM1_FRACTION * abs(amp):
        return None
    keys = ("controller.regressor", "gains.lambda_s", "reference.amplitude")
    return _warn("theorem1_bound", keys,
                 f"Theorem 1's bound (23) lim sup |s| <= {_n(s_bound)} rad/s (controller.regressor = \"{reg}\") "
                 f"gives lim sup |e1| <= s_bound/lambda_s = {_n(e1)} rad (gains.lambda_s = {_n(lam)} 1/s, eq 9), "
                 f"not below reference.amplitude = {_n(abs(amp))} rad",
                 ": the guarantee says nothing about tracking")


def _force_findings(params: Params, values) -> list[tuple[tuple[str, ...], str]]:
    """(keys, text) of each implausible pressure or force; the most basic first."""
    from .actuator import feedforward_along_reference, valve_reach
    ph, act = params.physical, params.actuator
    declared = _valves_declared(params)
    out = []
    p0 = ph.c0 * ph.u0
    if not p0 > 0:
        out.append((("physical.c0", "physical.u0"), f"the bias pressure P0 = c0*u0 = {_n(p0)} (physical.c0 = "
                                                    f"{_n(ph.c0)}, physical.u0 = {_n(ph.u0)} V) is not > 0"))
    ff = float(abs(feedforward_along_reference(params, values.omega1, values.omega2)).max())
    _finite(u_ff_max=ff)
    if declared:
        for key, u in (("actuator.u_l_min", act.u_l_min), ("actuator.u_l_max", act.u_l_max)):
            if ph.c0 * u < 0:
                out.append(((key, "physical.c0"), f"a valve at {key} = {_n(u)} V gives P = c0*u_l = {_n(ph.c0 * u)} "
                                                  "< 0 (physical.c0): no valve makes a negative pressure"))
    lo, hi = max(ph.u0 - ph.c_u * ff, act.u_l_min), min(ph.u0 + ph.c_u * ff, act.u_l_max)   # u_l along the reference
    if not declared and min(ph.c0 * lo, ph.c0 * hi) < 0:
        out.append((("physical.c0", "physical.u0", "physical.c_u"),
                    f"the reference needs u_l = u0 -+ c_u*max|u_ff| in [{_n(lo)}, {_n(hi)}] V (physical.u0, physical.c_u),"
                    f" a negative pressure P = c0*u_l (physical.c0 = {_n(ph.c0)})"))
    # F = P*g(eps) + c4 >= 0 over the contraction the reference and the start reach, at the pressures the
    # reference needs: F is linear in P and quadratic in eps, so its minimum is at an end or g's vertex.
    theta = max(abs(params.reference.amplitude), abs(params.initial.x1))
    d = ph.r * theta / ph.l0
    eps = [ph.eps0 - d, ph.eps0 + d]
    if ph.c1 != 0 and eps[0] < -ph.c2 / (2 * ph.c1) < eps[1]:
        eps.append(-ph.c2 / (2 * ph.c1))
    force, at_eps, at_p = min((max(ph.c0 * u, 0.0) * (ph.c1 * e * e + ph.c2 * e + ph.c3) + ph.c4, e, max(ph.c0 * u, 0.0))
                              for e in eps for u in (lo, hi))
    if force < 0:
        out.append((("physical.c1", "physical.c2", "physical.c3", "physical.c4", "reference.amplitude", "initial.x1"),
                    f"eq 4 gives F = P*(c1 eps^2 + c2 eps + c3) + c4 = {_n(force)} < 0 at eps = {_n(at_eps)}, P = {_n(at_p)} "
                    f"(physical.c1, physical.c2, physical.c3, physical.c4; eps = eps0 +- r*theta/l0, |theta| <= {_n(theta)} rad "
                    "of reference.amplitude, initial.x1): a muscle only pulls"))
    # The valves' full range (or [0, 2 u0] of non-negative pressures without one) through omega2 against the
    # acceleration the reference and its disturbance need (u_ff of omega1 = 0, omega2 = 1 is y_d'' - d_s).
    reach = valve_reach(params) if declared else ph.u0 / ph.c_u
    full = values.omega2 * reach
    # A slow, small reference needs almost nothing; closing an error of its amplitude at the filtered
    # error's corner lambda_s (eq 9) needs about lambda_s^2 |A|, so the need is at least that.
    need = max(float(abs(feedforward_along_reference(params, 0.0, 1.0)).max()),
               params.gains.lambda_s ** 2 * abs(params.reference.amplitude))
    _finite(full_range_acceleration=full, need=need)
    if need > 0 and full > AUTHORITY_MAX * need:
        out.append((("physical.c0", "physical.c1", "physical.c2", "physical.c3", "physical.J"),
                    f"the valves' full range accelerates the joint by omega2*reach = {_n(full)} rad/s^2, "
                    f"{full / need:.2g} times the {_n(need)} rad/s^2 the reference and d_s need (> {AUTHORITY_MAX:g}): "
                    "check the units of physical.c0 against physical.c1, physical.c2, physical.c3 and physical.J"))
    return out


def force_range(params: Params, values) -> Implausible | None:
    """Pressures P = c0*u_l >= 0 (2)-(3), forces F >= 0 of (4) (a muscle only pulls) and the valves'
    authority against the reference's need (AUTHORITY_MAX); one warning joining what fits on the line."""
    found = _force_findings(params, values)
    if not found:
        return None
    keys, text = found[0]
    for more_keys, more in found[1:]:
        if len(f"force_range: {text}; {more}") <= TEXT_MAX:
            keys, text = keys + tuple(k for k in more_keys if k not in keys), f"{text}; {more}"
    return _warn("force_range", keys, text)


def reference_bandwidth(params: Params, values) -> Implausible | None:
    """omega of y_d against the closed loop's bandwidth min(lambda_s, eta*gamma0): e1' = -lambda_s e1 + s (9)
    is a low-pass of s with corner lambda_s, and (18)'s -gamma0 s through the input gain rho*omega2 >= eta
    gives s' = -rho omega2 gamma0 s + ... (eq 9 with v of 18), an s-loop of rate at least eta*gamma0."""
    omega, lam, gamma0 = params.reference.omega, params.gains.lambda_s, params.gains.gamma0
    s_rate = values.eta * gamma0
    bw = min(lam, s_rate)
    _finite(eta=values.eta, bandwidth=bw)
    if omega <= bw:
        return None
    keys = ("reference.omega_over_pi", "gains.lambda_s", "gains.gamma0", "fault.rho_min")
    return _warn("reference_bandwidth", keys,
                 f"the reference's omega = {_n(omega)} rad/s (reference.omega_over_pi = {_n(params.reference.omega_over_pi)})"
                 f" exceeds the closed loop's bandwidth min(lambda_s, rho_min*omega2*gamma0) = min({_n(lam)}, "
                 f"{_n(s_rate)}) = {_n(bw)} rad/s (eqs 9, 18; gains.lambda_s, gains.gamma0, fault.rho_min)",
                 ": the feedback attenuates little there")


_CHECKS = {"nyquist": (nyquist, ("simulation.ts", *_OMEGA1_KEYS)),
           "feedforward_range": (feedforward_range, ("reference.amplitude", "actuator.u_l_min", "actuator.u_l_max")),
           "sampled_gain": (sampled_gain, ("simulation.ts", "gains.gamma0")),
           "theorem1_bound": (theorem1_bound, ("controller.regressor", "gains.lambda_s", "reference.amplitude")),
           "force_range": (force_range, ("physical.c0", "physical.c1", "physical.c2", "physical.c3", "physical.u0")),
           "reference_bandwidth": (reference_bandwidth, ("reference.omega_over_pi", "gains.lambda_s"))}


def plausibility(params: Params, values=None) -> list[Implausible]:
    """The warnings of a params file, in NAMES order; ``values`` = derivation.scenario.scenario_values(params)
    (computed when None). A check that cannot be evaluated says so in its own warning; never raises."""
    failure = None
    if values is None:
        try:
            from .scenario import scenario_values
            values = scenario_values(params)
        except Exception as exc:   # a file load_checked refuses; every check then says it could not run
            failure = f"scenario values: {type(exc).__name__}"
    out = []
    for name, (check, keys) in _CHECKS.items():
        try:
            if failure is not None:
                raise _NotEvaluable(failure)
            found = check(params, values)
        except Exception as exc:   # never a traceback for a loadable file: report what could not be checked
            reason = str(exc) if isinstance(exc, _NotEvaluable) else f"{type(exc).__name__}: {str(exc)[:80]}"
            found = _warn(name, keys, f"not evaluated ({' '.join(reason.split())}); it involves {', '.join(keys)}")
        if found is not None:
            out.append(found)
    return out


def block(warnings: list[Implausible]) -> str:
    """'' without warnings; else the header line and one '  - text' line per warning (no final newline)."""
    if not warnings:
        return ""
    lines = [f"plausibility: {len(warnings)} warning(s) (not errors; --strict exits 3 on them)"]
    return "\n".join(lines + [f"  - {w.text}" for w in warnings])
