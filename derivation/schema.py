"""Every key of a params file, in one place: its type, unit, default, rule, meaning and how to find it.

Each section is a frozen dataclass; each field carries a :class:`Key` in its metadata. The loader
(derivation/params.py), the template (``python -m derivation --template``), the README's table of keys
(``python -m derivation --keys``) and the report's units table all read these records, so a key has one
home. Units may contain ``{L}``, the file's length unit (``[scenario] length_unit``: m or cm).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable

FLOAT32_MAX = 3.4028234663852886e38
FLOAT32_MIN_NORMAL = 1.1754943508222875e-38
SCENARIOS_MAX = 1_000_000    # campaign scenarios
SEED_MAX = 2**64 - 1
LENGTH_UNITS = ("m", "cm")
RHO_PROFILES = ("exponential", "step", "intermittent", "drift")
PHI_PROFILES = ("constant", "piecewise", "slow")


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()   # a key every file must give


@dataclass(frozen=True)
class Derived:
    """A default computed from the file's other sections (``text`` says from what, for the template)."""
    text: str
    value: Callable[[dict[str, Any], str], Any]    # (sections loaded so far, the file's stem) -> value;
    # the section's own keys read so far are under "_this"
    shown: bool = True    # False: the template shows no value (it depends on the file's name)


@dataclass(frozen=True)
class NoDefault:
    """A key whose absence means "none" (e.g. no valve limit); ``value`` is what the toolkit then uses."""
    text: str
    value: Any


@dataclass(frozen=True)
class Rule:
    """A value's rule: ``doc`` for tables, ``check`` returns the refusal ("must ...") or None."""
    doc: str
    check: Callable[[Any], str | None]


@dataclass(frozen=True)
class Alternative:
    """Another spelling of a key in another unit, e.g. frequency_hz for omega_over_pi (exactly one of the two)."""
    name: str
    unit: str
    meaning: str
    to_key: Callable[[Any], Any]      # the alternative's value -> the key's value
    from_key: Callable[[Any], Any]    # the key's value -> the alternative's value


@dataclass(frozen=True)
class Key:
    unit: str
    meaning: str
    find: str
    default: Any = REQUIRED
    rule: Rule | None = None
    single: bool = False               # the generated C holds it: float32 must represent it
    alternative: Alternative | None = None


def key(unit: str, meaning: str, find: str, **kw: Any) -> Any:
    return dataclasses.field(metadata={"key": Key(unit, meaning, find, **kw)})


def keys_of(cls: type) -> dict[str, tuple[Key, str]]:
    """name -> (Key, type annotation as text) of one section's dataclass, in file order."""
    return {f.name: (f.metadata["key"], str(f.type)) for f in dataclasses.fields(cls)}


def _check(doc: str, ok: Callable[[Any], bool], message: str | None = None) -> Rule:
    return Rule(doc, lambda v: None if ok(v) else (message or f"must be {doc}"))


POSITIVE = _check("> 0", lambda v: v > 0)
NONNEGATIVE = _check(">= 0", lambda v: v >= 0)
SEED = _check("in [0, 2^64 - 1]", lambda v: 0 <= v <= SEED_MAX, "must be an integer in [0, 2^64 - 1]")


def one_of(*choices: str) -> Rule:
    text = ", ".join(map(repr, choices))
    return _check(f"one of {text}", lambda v: v in choices)


def subset(allowed: tuple[str, ...]) -> Rule:
    text = f"a non-empty list of {', '.join(map(repr, allowed))}"
    return _check(text, lambda v: bool(v) and all(x in allowed for x in v))


def interval(lo_rule: str = "", lo_ok: Callable[[float], bool] = lambda lo: True) -> Rule:
    """[lo, hi] with lo <= hi (and lo obeying ``lo_rule``)."""
    def check(v: tuple) -> str | None:
        if not v[0] <= v[1]:
            return "must be [lo, hi] with lo <= hi"
        return None if lo_ok(v[0]) else f"must be [lo, hi] with {lo_rule}"
    return Rule("[lo, hi], lo <= hi" + (f", {lo_rule}" if lo_rule else ""), check)


def fraction(name: str, upper_open: bool = False) -> Rule:
    doc = f"0 <= {name} < 1" if upper_open else f"0 < {name} <= 1"
    ok = (lambda v: 0 <= v < 1) if upper_open else (lambda v: 0 < v <= 1)
    return _check(doc, ok, f"must satisfy {doc}" + (" (a contraction ratio)" if name.startswith("eps") else ""))


NAME = _check("printable, 1 to 120 characters", lambda v: bool(v.strip()) and len(v) <= 120 and v.isprintable(),
              "must be a printable name of 1 to 120 characters")
TUNE = "Start from the shipped joint's value, then check the report's sampled-loop and plausibility lines and `make simulate`."


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """[scenario]: what the file describes (optional section)."""
    name: str = key("-", "A name for figure titles, summaries and the report.", "Any name for your joint.",
                    default=Derived("the file's name without .toml", lambda s, stem: stem, shown=False), rule=NAME)
    paper_section5: bool = key("-", "True only for the paper's Section 5 file: its printed claims are then checked "
                               "against these numbers.", "Leave false for your own joint.", default=False)
    length_unit: str = key("-", "The unit of every length: r, l0, and the length in the units of "
                           "c1..c3, b_v and J.", "Use m (SI) unless you copy a set printed in cm.", default="m",
                           rule=one_of(*LENGTH_UNITS))


@dataclass(frozen=True, kw_only=True)
class Physical:
    """[physical]: the joint's model, eqs (1)-(4); lengths in the scenario's length unit."""
    c0: float = key("Pa/V", "Pressure per valve volt, P = c0*u_l (eqs 2-3).",
                    "The valve's datasheet: its pressure span over its set-point span, in Pa per V (not bar).")
    c1: float = key("{L}^2", "Force fit F = P*(c1*eps^2 + c2*eps + c3) + c4 (eq 4): the eps^2 coefficient (an area).",
                    "A static test (force against contraction at two or three pressures, least squares on F/P), or "
                    "Tondu and Lopez's model pi*r0^2*3/tan(alpha0)^2.")
    c2: float = key("{L}^2", "The force fit's eps coefficient (eq 4).",
                    "The same fit; Tondu and Lopez: -2*pi*r0^2*3/tan(alpha0)^2.")
    c3: float = key("{L}^2", "The force fit's constant term: F/P at zero contraction (eq 4).",
                    "The same fit, or the datasheet's force at zero contraction divided by its pressure.")
    c4: float = key("N", "The force fit's offset (eq 4); it cancels in the net moment (F1 - F2)*r.",
                    "Leave it at the default unless your fit has an offset.", default=0.0)
    c_u: float = key("V/V", "Valve voltage coefficient: u_l = u0 + c_u*u, u_r = u0 - c_u*u (eqs 2-3).",
                     "1 when the command u is added to and subtracted from the valves' bias directly.", default=1.0)
    b_v: float = key("N {L} s/rad", "Viscous friction of the joint: torque per angular velocity (eq 1).",
                     "A free-swing test: the velocity's decay rate times J; small for a ball-bearing joint.")
    J: float = key("kg {L}^2", "Moment of inertia of the joint and its load about the axis (eq 1).",
                   "CAD, or the sum of m*d^2 over the link's masses at their distances d.", rule=POSITIVE)
    r: float = key("{L}", "Pulley radius: each muscle's length changes by r*theta (eq 4).",
                   "Measure the pulley or lever arm.", rule=POSITIVE)
    u0: float = key("V", "Bias voltage of both valves at rest (eqs 2-3).",
                    "Usually the middle of the valve's set-point range: the pre-pressure of both muscles.")
    l0: float = key("{L}", "Muscle length at zero contraction (eq 4).", "The muscle's datasheet (nominal length).",
                    rule=POSITIVE)
    eps0: float = key("1", "Contraction ratio of both muscles at theta = 0: eps = eps0 +- r*theta/l0 (eq 4).",
                      "(l0 - length at rest)/l0 at the mounting's pre-tension; keep eps0 +- r*theta/l0 in [0, eps_max].",
                      rule=fraction("eps0", upper_open=True))
    eps_max: float = key("1", "The muscle's maximum contraction ratio; required where the force fit turns inside "
                         "[0, 1) (it must not lie past the turn).", "The muscle's datasheet (maximum contraction).",
                         default=1.0, rule=fraction("eps_max"))


@dataclass(frozen=True, kw_only=True)
class Gains:
    """[gains]: the controller's gains, eqs (9), (18)-(22)."""
    lambda_s: float = key("1/s", "Slope of the filtered error s = lambda_s*e1 + e2 (eq 9): e1 follows s with this corner.",
                          "A few times the reference's angular frequency, far below pi/ts. " + TUNE, rule=POSITIVE, single=True)
    gamma0: float = key("V s/rad", "Feedback gain on s (eq 18).",
                        "Keep ts*b*gamma0 <= 1/2 (b: the report's input-gain bound). " + TUNE, rule=POSITIVE, single=True)
    gamma1: float = key("per entry", "Adaptation gain of p_hat (eq 21).", TUNE, rule=POSITIVE, single=True)
    gamma2: float = key("per entry", "Adaptation gain of G_hat (eq 22).", TUNE, rule=POSITIVE, single=True)
    h1: float = key("per entry", "Leakage of p_hat (eq 21): h1*gamma1 is a decay rate in 1/s.", TUNE,
                    rule=POSITIVE, single=True)
    h2: float = key("per entry", "Leakage of G_hat (eq 22): h2*gamma2 is a decay rate in 1/s.", TUNE,
                    rule=POSITIVE, single=True)
    eps_v: float = key("V rad/s", "Smoothing width of the robust term's tanh (eq 20).", TUNE, rule=POSITIVE,
                       single=True)


@dataclass(frozen=True, kw_only=True)
class Initial:
    """[initial]: the plant's state and the estimates at t = 0 (optional section)."""
    x1: float = key("rad", "theta(0), the joint's initial angle.", "Where the joint starts.", default=0.0)
    x2: float = key("rad/s", "theta_dot(0), the joint's initial angular velocity.", "0 from rest.", default=0.0)
    p_hat: tuple[float, float, float] = key("per entry", "Initial estimate p_hat(0) (eq 21).",
                                            "Zeros: no prior knowledge.", default=(0.0, 0.0, 0.0), single=True)
    g_hat: tuple[float, float, float, float] = key("per entry", "Initial estimate G_hat(0) (eq 22).",
                                                   "Zeros: no prior knowledge.", default=(0.0, 0.0, 0.0, 0.0), single=True)


FREQUENCY_HZ = Alternative("frequency_hz", "Hz", "The reference's frequency f = omega/(2 pi).",
                           lambda f: f * 2.0 if not isinstance(f, tuple) else tuple(x * 2.0 for x in f),
                           lambda w: w / 2.0 if not isinstance(w, tuple) else tuple(x / 2.0 for x in w))


@dataclass(frozen=True, kw_only=True)
class Reference:
    """[reference]: y_d(t) = amplitude*cos(omega*t), omega = omega_over_pi*pi."""
    amplitude: float = key("rad", "Amplitude of the reference angle y_d = amplitude*cos(omega*t).", "Your task's swing.")
    omega_over_pi: float = key("1", "The reference's angular frequency over pi: omega = omega_over_pi*pi rad/s.",
                               "Twice the frequency in Hz; or give frequency_hz instead (exactly one of the two).",
                               rule=NONNEGATIVE, alternative=FREQUENCY_HZ)

    @property
    def omega(self) -> float:
        return self.omega_over_pi * math.pi


@dataclass(frozen=True, kw_only=True)
class Fault:
    """[fault]: the actuator faults of eq (6), rho(t) = rho_inf + rho_amp*exp(-rho_rate*t), phi in
    [phi_min, phi_max] (optional section: absent is a healthy actuator)."""
    rho_inf: float = key("1", "Limit of the multiplicative fault rho(t) as t -> infinity (eq 6).",
                         "1 for a healthy valve; the fraction of its gain a worn valve keeps.", default=1.0, rule=POSITIVE)
    rho_amp: float = key("1", "Initial excess of rho: rho(0) = rho_inf + rho_amp (eq 6).", "0 for a constant rho.",
                         default=0.0, rule=NONNEGATIVE)
    rho_rate: float = key("1/s", "Decay rate of rho(t)'s excess (eq 6).", "How fast the fault develops.",
                          default=0.0, rule=NONNEGATIVE)
    rho_min: float = key("1", "The lower bound rho >= rho_min > 0 the controller is designed for (eq 13's eta = "
                         "rho_min*omega2).", "The worst valve gain you must tolerate.",
                         default=Derived("min(rho_inf, rho_inf + rho_amp)",
                                         lambda s, stem: min(s["_this"]["rho_inf"], s["_this"]["rho_inf"] + s["_this"]["rho_amp"])),
                         rule=fraction("rho_min"))
    phi_min: float = key("V", "Lower end of the additive fault phi (eq 6).", "The valve's worst negative offset.",
                         default=0.0)
    phi_max: float = key("V", "Upper end of the additive fault phi (eq 6).", "The valve's worst positive offset.",
                         default=0.0)
    phi_mode: str = key("-", "How phi is drawn: once at t = 0, uniformly in [phi_min, phi_max].", "Keep the default.",
                        default="constant", rule=one_of("constant"))
    phi_seed: int = key("-", "Seed of that draw (numpy's default_rng), for reproducible runs.", "Any integer.",
                        default=0, rule=SEED)


@dataclass(frozen=True, kw_only=True)
class Disturbance:
    """[disturbance]: d = a_sin*sin(x1)*x2 + a_sgn*sgn(x1*x2), an acceleration (rad/s^2). The plant's d_s of
    (5) adds the viscous friction -(b_v/J)*x2 to it, unless ``includes_damping`` declares it the paper's
    lumped d_s, which already contains the friction (optional section: absent is no disturbance)."""
    a_sin: float = key("1/s", "Coefficient of sin(x1)*x2 in the disturbance d.", "0 unless you model it.", default=0.0)
    a_sgn: float = key("rad/s^2", "Coefficient of sgn(x1*x2): Coulomb friction over J.",
                       "The joint's breakaway torque over J.", default=0.0)
    includes_damping: bool = key("-", "True: d is eq (5)'s lumped d_s, friction included; false: the plants add "
                                 "-(b_v/J)*x2.", "Leave false when b_v is your joint's friction.", default=False)


@dataclass(frozen=True, kw_only=True)
class Simulation:
    """[simulation]: the firmware step's sample period and the simulated horizon."""
    ts: float = key("s", "Sample period of the firmware's control task.", "1/(your control task's rate in Hz).",
                    rule=POSITIVE, single=True)
    horizon: float = key("s", "Simulated time of `make simulate`.", "A few reference periods.", rule=POSITIVE)


@dataclass(frozen=True, kw_only=True)
class Controller:
    """[controller]: the variant of the law (optional section)."""
    regressor: str = key("-", "'paper': phi = [e2, x1, 1] as printed; 'reference': [e2, x1, x2d_dot], the corrected "
                         "regressor (report, erratum at eq 27).", "'reference' for the corrected law.",
                         default="paper", rule=one_of("paper", "reference"))
    discretization: str = key("-", "'euler': p_hat += ts*p_hat_dot; 'exact': the leakage integrated exactly over a "
                              "sample.", "'exact' when h*gamma*ts is not small.", default="euler",
                              rule=one_of("euler", "exact"))
    robust: str = key("-", "'paper': eq (20) with the width eps_v; 'sampled': the width widened with the sampled "
                      "loop's gain, up to eps_w.", "'sampled' when the report predicts chattering at your rate.",
                      default="paper", rule=one_of("paper", "sampled"))
    eps_w: float = key("V rad/s", "Cap of the sampled width's widening; required with robust = 'sampled'.",
                       "Theorem 1's mu2 grows by kappa*eps_w: the smallest cap for which your runs do not chatter.",
                       default=0.0, rule=NONNEGATIVE)


@dataclass(frozen=True, kw_only=True)
class Actuator:
    """[actuator]: the valves' command range, eqs (2)-(3): u_l = u0 + c_u*u and u_r = u0 - c_u*u in
    [u_l_min, u_l_max] (optional section: absent is no valve range)."""
    u_l_min: float = key("V", "The valves' lowest command voltage (give both limits or neither).",
                         "The valve's datasheet (set-point range).",
                         default=NoDefault("none (no lower limit)", -math.inf))
    u_l_max: float = key("V", "The valves' highest command voltage.", "The valve's datasheet (set-point range).",
                         default=NoDefault("none (no upper limit)", math.inf))
    saturate: bool = key("-", "True: the generated step limits v to the admissible |u| <= u_max (an anti-windup "
                         "heuristic, no closed-loop guarantee).", "Needs the range above.", default=False)


def _span(lo: Callable[[dict], float], hi: Callable[[dict], float] | None = None) -> Callable[[dict, str], tuple]:
    return lambda s, stem: (float(lo(s)), float((hi or lo)(s)))


@dataclass(frozen=True, kw_only=True)
class Campaign:
    """[campaign]: fault campaigns, N scenarios drawn uniformly on each [lo, hi] (optional section; only the
    campaign needs it). rho profiles, each within [rho_min, 1]: 'exponential' rho_min + (1 - rho_min)
    e^(-r t), r in rho_rate; 'step' 1 until a time in rho_step_time, then rho_min; 'intermittent'
    alternating 1 / rho_min with a half-period in rho_period; 'drift' linear from 1 to rho_min over the
    horizon. phi profiles, |phi| <= phi_max: 'constant'; 'piecewise' redrawn every phi_period seconds;
    'slow' phi_max sin(2 pi f t + c), f in phi_freq. The reference is y_d = A cos(omega t)."""
    seed: int = key("-", "Seed of every draw.", "Any integer.", default=0, rule=SEED)
    scenarios: int = key("-", "Number of scenarios.", "Thousands give percentages to a few tenths.", default=1000,
                         rule=_check(f"in [1, {SCENARIOS_MAX}]", lambda v: 1 <= v <= SCENARIOS_MAX))
    horizon: float = key("s", "Simulated time of each scenario.", "The simulation's horizon.",
                         default=Derived("simulation.horizon", lambda s, stem: s["simulation"].horizon), rule=POSITIVE)
    substeps: int = key("-", "RK4 sub-steps of the plant per controller sample.", "1; more for a stiff plant.",
                        default=1, rule=_check("in [1, 1000]", lambda v: 1 <= v <= 1000))
    rho_min: float = key("1", "Every rho profile stays in [rho_min, 1].", "The worst valve gain to test.",
                         default=Derived("fault.rho_min", lambda s, stem: s["fault"].rho_min),
                         rule=fraction("rho_min"))
    rho_profiles: tuple[str, ...] = key("-", "The rho profiles drawn from.", "All of them.", default=RHO_PROFILES,
                                        rule=subset(RHO_PROFILES))
    phi_max: float = key("V", "Every phi profile stays in [-phi_max, phi_max].", "The worst valve offset to test.",
                         default=Derived("max(|fault.phi_min|, |fault.phi_max|)",
                                         lambda s, stem: max(abs(s["fault"].phi_min), abs(s["fault"].phi_max))),
                         rule=NONNEGATIVE)
    phi_profiles: tuple[str, ...] = key("-", "The phi profiles drawn from.", "All of them.", default=PHI_PROFILES,
                                        rule=subset(PHI_PROFILES))
    disturbance_scale: tuple[float, float] = key("1", "Multiplies the file's disturbance (a_sin, a_sgn).",
                                                 "[0, 2] to test twice the modelled disturbance.", default=(1.0, 1.0),
                                                 rule=interval())
    x1_0: tuple[float, float] = key("rad", "Initial angle.", "The angles the joint may start from.",
                                    default=Derived("[initial.x1, initial.x1]", _span(lambda s: s["initial"].x1)),
                                    rule=interval())
    x2_0: tuple[float, float] = key("rad/s", "Initial angular velocity.", "0 from rest.",
                                    default=Derived("[initial.x2, initial.x2]", _span(lambda s: s["initial"].x2)),
                                    rule=interval())
    amplitude: tuple[float, float] = key("rad", "Reference amplitude A.", "Your tasks' swings.",
                                         default=Derived("[reference.amplitude, reference.amplitude]",
                                                         _span(lambda s: s["reference"].amplitude)), rule=interval())
    omega_over_pi: tuple[float, float] = key("1", "Reference angular frequency over pi.",
                                             "Or frequency_hz in Hz (exactly one of the two).",
                                             default=Derived("[reference.omega_over_pi, reference.omega_over_pi]",
                                                             _span(lambda s: s["reference"].omega_over_pi)),
                                             rule=interval("lo >= 0", lambda lo: lo >= 0), alternative=FREQUENCY_HZ)
    rho_rate: tuple[float, float] = key("1/s", "Decay rate of the 'exponential' profile.", "How fast faults develop.",
                                        default=Derived("[fault.rho_rate, fault.rho_rate]",
                                                        _span(lambda s: s["fault"].rho_rate)),
                                        rule=interval("lo >= 0", lambda lo: lo >= 0))
    rho_step_time: tuple[float, float] = key("s", "Time of the 'step' profile's drop to rho_min.", "Anywhere in the run.",
                                             default=Derived("[0, horizon]", lambda s, stem: (0.0, _horizon(s))),
                                             rule=interval("lo >= 0", lambda lo: lo >= 0))
    rho_period: tuple[float, float] = key("s", "Half-period of the 'intermittent' profile.", "Your valve's dropouts.",
                                          default=Derived("[horizon/10, horizon/2]",
                                                          lambda s, stem: (_horizon(s) / 10, _horizon(s) / 2)),
                                          rule=interval("lo > 0", lambda lo: lo > 0))
    phi_period: float = key("s", "Hold time of each draw of the 'piecewise' phi profile.", "Your offsets' drift.",
                            default=Derived("horizon/10", lambda s, stem: _horizon(s) / 10), rule=POSITIVE)
    phi_freq: tuple[float, float] = key("Hz", "Frequency of the 'slow' phi profile.", "Slow against the reference.",
                                        default=Derived("[0.5/horizon, 5/horizon]",
                                                        lambda s, stem: (0.5 / _horizon(s), 5 / _horizon(s))),
                                        rule=interval("lo >= 0", lambda lo: lo >= 0))


def _horizon(s: dict[str, Any]) -> float:
    """The campaign's horizon while its section loads (given or defaulted before the keys that use it)."""
    return s["_this"]["horizon"]


# The file's sections in load order (a Derived default reads only the sections before it); the
# optional ones may be absent, and "campaign" is then None.
SECTIONS: dict[str, type] = {
    "scenario": Scenario, "physical": Physical, "gains": Gains, "initial": Initial, "reference": Reference,
    "fault": Fault, "disturbance": Disturbance, "simulation": Simulation, "controller": Controller,
    "actuator": Actuator, "campaign": Campaign,
}
REQUIRED_SECTIONS = ("physical", "gains", "reference", "simulation")
