"""Load and validate a params file (params/*.toml) into a frozen dataclass.

This is the one place where a scenario's numbers enter the toolkit. Every rule a value must obey
is checked here, and a violation raises :class:`ParamsError` naming the key, the value and the
rule, so that nothing downstream ever sees a half-valid scenario.
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

DEFAULT_PARAMS = Path(__file__).resolve().parent.parent / "params" / "paper.toml"


MESSAGE_MAX = 300      # characters of a refusal: the key path, the value as TOML spells it, the rule
MAGNITUDE = 1e12       # |x| of every non-zero number lies in [1/MAGNITUDE, MAGNITUDE]: beyond, derived values overflow
FLOAT32_MAX = 3.4028234663852886e38
FLOAT32_MIN_NORMAL = 1.1754943508222875e-38
SAMPLES_MAX = 1_000_000      # horizon/ts of one closed loop: the continuous-law run keeps 10 grid points per sample
SCENARIOS_MAX = 1_000_000    # campaign scenarios
SEED_MAX = 2**64 - 1


def toml_literal(value: Any, limit: int = 60) -> str:
    """The value as TOML spells it, cut to about ``limit`` characters (a long list shows its length)."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, int):
        text = str(value) if abs(value) < 10**30 else f"{str(value)[:12]}... ({len(str(abs(value)))} digits)"
    elif isinstance(value, float):
        text = "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    elif isinstance(value, str):
        text = '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    elif isinstance(value, (list, tuple)):
        items, text = [], ""
        for v in value:
            items.append(toml_literal(v, limit))
            text = "[" + ", ".join(items) + "]"
            if len(text) > limit:
                return "[" + ", ".join(items[:-1] + ["..."]) + f"] ({len(value)} entries)"
        text = "[" + ", ".join(items) + "]"
    elif isinstance(value, dict):
        text = "{...}"
    elif value is None:
        text = "(missing)"
    else:
        text = str(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _short_path(path: Path | str) -> str:
    text = str(path)
    return text if len(text) <= 80 else "..." + text[-77:]


class ParamsError(ValueError):
    """A params file that cannot be used: names the key, the offending value and the rule.

    The message is at most MESSAGE_MAX characters: ``path: key = <value as TOML spells it>: rule``."""

    def __init__(self, key: str, value: Any, rule: str, path: Path | str | None = None):
        self.key, self.value, self.rule = key, value, rule
        where = f"{_short_path(path)}: " if path is not None else ""
        text = f"{where}{key} = {toml_literal(value)}: {rule}"
        if len(text) > MESSAGE_MAX:
            text = text[:MESSAGE_MAX - 3] + "..."
        super().__init__(text)


LENGTH_UNITS = ("cm", "m")


@dataclass(frozen=True)
class Scenario:
    """What the file describes: a name for titles and reports, whether it is the paper's Section 5
    (then the printed Section 5 claims are checked against its numbers), and its length unit
    ('cm': the paper's printed set, J in kg cm^2; 'm': SI, J in kg m^2)."""
    name: str
    paper_section5: bool
    length_unit: str


@dataclass(frozen=True)
class Physical:
    """Physical model constants of eqs (1)-(4); lengths in the file's scenario.length_unit."""
    c0: float
    c1: float
    c2: float
    c3: float
    c4: float
    c_u: float
    b_v: float
    J: float
    r: float
    u0: float
    l0: float
    eps0: float
    eps_max: float = 1.0   # the muscle's maximum contraction ratio (optional; required where the force fit turns in [0, 1))


@dataclass(frozen=True)
class Gains:
    """Controller gains of eqs (9), (18)-(22)."""
    lambda_s: float
    gamma0: float
    gamma1: float
    gamma2: float
    h1: float
    h2: float
    eps_v: float


@dataclass(frozen=True)
class Initial:
    """Initial plant state and initial estimates p_hat(0), G_hat(0)."""
    x1: float
    x2: float
    p_hat: tuple[float, float, float]
    g_hat: tuple[float, float, float, float]


@dataclass(frozen=True)
class Reference:
    """y_d(t) = amplitude * cos(omega_over_pi * pi * t)."""
    amplitude: float
    omega_over_pi: float

    @property
    def omega(self) -> float:
        return self.omega_over_pi * math.pi


@dataclass(frozen=True)
class Fault:
    """Actuator faults of eq (6): rho(t) = rho_inf + rho_amp*exp(-rho_rate*t), phi in [phi_min, phi_max]."""
    rho_inf: float
    rho_amp: float
    rho_rate: float
    rho_min: float
    phi_min: float
    phi_max: float
    phi_mode: str
    phi_seed: int


@dataclass(frozen=True)
class Disturbance:
    """Section 5: d = a_sin*sin(x1)*x2 + a_sgn*sgn(x1*x2), an acceleration (rad/s^2). The plant's d_s of
    (5) adds the viscous friction -(b_v/J)*x2 to it, unless ``includes_damping`` (optional, default
    false) declares it the paper's lumped d_s, which already contains the friction (Section 5's reading)."""
    a_sin: float
    a_sgn: float
    includes_damping: bool = False


@dataclass(frozen=True)
class Simulation:
    """Sample period of the firmware step and the simulated horizon, s."""
    ts: float
    horizon: float


@dataclass(frozen=True)
class Controller:
    """Variant of the law: regressor 'paper' | 'reference', discretization 'euler' | 'exact',
    robust 'paper' | 'sampled' (eq 20's width eps_v, or widened for the sampled loop up to eps_w)."""
    regressor: str
    discretization: str
    robust: str
    eps_w: float


@dataclass(frozen=True)
class Actuator:
    """The valves' command range (eqs 2-3): u_l = u0 + c_u u and u_r = u0 - c_u u in [u_l_min, u_l_max];
    ``saturate``: the generated step limits v to the admissible |u| <= u_max that follows."""
    u_l_min: float
    u_l_max: float
    saturate: bool


RHO_PROFILES = ("exponential", "step", "intermittent", "drift")
PHI_PROFILES = ("constant", "piecewise", "slow")


@dataclass(frozen=True)
class Campaign:
    """Fault campaigns: N scenarios drawn from these distributions (uniform on each [lo, hi]).

    rho profiles, each within [rho_min, 1]: 'exponential' rho_min + (1 - rho_min) e^(-r t), r in
    rho_rate; 'step' 1 until a time in rho_step_time, then rho_min; 'intermittent' alternating
    1 / rho_min with a period in rho_period; 'drift' linear from 1 to rho_min over the horizon.
    phi profiles, |phi| <= phi_max: 'constant'; 'piecewise' redrawn every phi_period seconds;
    'slow' phi_max sin(2 pi f t + c), f in phi_freq. The reference is y_d = A cos(omega t), A in
    amplitude, omega = omega_over_pi * pi.
    """
    seed: int
    scenarios: int
    horizon: float
    substeps: int
    rho_min: float
    rho_profiles: tuple[str, ...]
    phi_max: float
    phi_profiles: tuple[str, ...]
    disturbance_scale: tuple[float, float]
    x1_0: tuple[float, float]
    x2_0: tuple[float, float]
    amplitude: tuple[float, float]
    omega_over_pi: tuple[float, float]
    rho_rate: tuple[float, float]
    rho_step_time: tuple[float, float]
    rho_period: tuple[float, float]
    phi_period: float
    phi_freq: tuple[float, float]


@dataclass(frozen=True)
class Params:
    """A validated scenario; ``sha256`` is the hash of the file's bytes (for generated banners)."""
    scenario: Scenario
    physical: Physical
    gains: Gains
    initial: Initial
    reference: Reference
    fault: Fault
    disturbance: Disturbance
    simulation: Simulation
    controller: Controller
    actuator: Actuator
    campaign: Campaign | None      # None: the file has no [campaign] section (only the campaign needs one)
    path: str
    sha256: str


def _positive(v: float) -> str | None:
    return None if v > 0 else "must be > 0"


def _nonnegative(v: float) -> str | None:
    return None if v >= 0 else "must be >= 0"


def _seed(v: int) -> str | None:
    return None if 0 <= v <= SEED_MAX else "must be an integer in [0, 2^64 - 1]"


def _subset(values: tuple[str, ...], allowed: tuple[str, ...]) -> str | None:
    bad = [v for v in values if v not in allowed]
    return None if values and not bad else f"must be a non-empty list of {', '.join(map(repr, allowed))}"


def _one_of(*choices: str) -> Callable[[str], str | None]:
    return lambda v: None if v in choices else f"must be one of {', '.join(map(repr, choices))}"


def _range(lo_ok: Callable[[float], bool] = lambda lo: True, what: str = "") -> Callable[[tuple], str | None]:
    def rule(v: tuple) -> str | None:
        if not v[0] <= v[1]:
            return "must be [lo, hi] with lo <= hi"
        return None if lo_ok(v[0]) else f"must be [lo, hi] with {what}"
    return rule


def _single(v: float) -> str | None:
    """A value of the C gains or estimates: the single-precision build must hold it exactly enough."""
    if v != 0 and abs(v) < FLOAT32_MIN_NORMAL:
        return "rounds to 0 in the single-precision build (float32 holds |x| >= 1.2e-38)"
    if abs(v) > FLOAT32_MAX:
        return "rounds to inf in the single-precision build (float32 holds |x| <= 3.4e38)"
    return None


# Per-key rules beyond type, finiteness and magnitude: (section, key) -> rule returning a message or None.
_GAINS = ("lambda_s", "gamma0", "gamma1", "gamma2", "h1", "h2", "eps_v")
_RULES: dict[tuple[str, str], Callable[[Any], str | None]] = {
    ("scenario", "name"): lambda v: None if v.strip() and len(v) <= 120 and v.isprintable()
    else "must be a printable name of 1 to 120 characters",
    ("scenario", "length_unit"): _one_of(*LENGTH_UNITS),
    ("physical", "J"): _positive,
    ("physical", "r"): _positive,
    ("physical", "l0"): _positive,
    ("physical", "eps0"): lambda v: None if 0 <= v < 1 else "must satisfy 0 <= eps0 < 1 (a contraction ratio)",
    ("physical", "eps_max"): lambda v: None if 0 < v <= 1 else "must satisfy 0 < eps_max <= 1 (a contraction ratio)",
    **{("gains", k): _positive for k in _GAINS},
    ("reference", "omega_over_pi"): _nonnegative,
    ("fault", "rho_inf"): _positive,
    ("fault", "rho_amp"): _nonnegative,
    ("fault", "rho_rate"): _nonnegative,
    ("fault", "rho_min"): lambda v: None if 0 < v <= 1 else "must satisfy 0 < rho_min <= 1",
    ("fault", "phi_mode"): _one_of("constant"),
    ("fault", "phi_seed"): _seed,
    ("simulation", "ts"): _positive,
    ("simulation", "horizon"): _positive,
    ("controller", "regressor"): _one_of("paper", "reference"),
    ("controller", "discretization"): _one_of("euler", "exact"),
    ("controller", "robust"): _one_of("paper", "sampled"),
    ("controller", "eps_w"): _nonnegative,
    ("campaign", "seed"): _seed,
    ("campaign", "scenarios"): lambda v: None if 1 <= v <= SCENARIOS_MAX else f"must be in [1, {SCENARIOS_MAX}]",
    ("campaign", "substeps"): lambda v: None if 1 <= v <= 1000 else "must be in [1, 1000]",
    ("campaign", "horizon"): _positive,
    ("campaign", "rho_min"): lambda v: None if 0 < v <= 1 else "must satisfy 0 < rho_min <= 1",
    ("campaign", "phi_max"): _nonnegative,
    ("campaign", "rho_profiles"): lambda v: _subset(v, RHO_PROFILES),
    ("campaign", "phi_profiles"): lambda v: _subset(v, PHI_PROFILES),
    ("campaign", "phi_period"): _positive,
    **{("campaign", k): _range() for k in ("disturbance_scale", "x1_0", "x2_0", "amplitude")},
    ("campaign", "omega_over_pi"): _range(lambda lo: lo >= 0, "lo >= 0"),
    ("campaign", "rho_rate"): _range(lambda lo: lo >= 0, "lo >= 0"),
    ("campaign", "rho_step_time"): _range(lambda lo: lo >= 0, "lo >= 0"),
    ("campaign", "rho_period"): _range(lambda lo: lo > 0, "lo > 0"),
    ("campaign", "phi_freq"): _range(lambda lo: lo >= 0, "lo >= 0"),
}
# Values the generated C holds (the gains struct and the initial estimates): float32 must hold them.
_SINGLE = {("gains", k) for k in _GAINS} | {("simulation", "ts"), ("initial", "p_hat"), ("initial", "g_hat")}

_SECTIONS = {
    "scenario": Scenario, "physical": Physical, "gains": Gains, "initial": Initial, "reference": Reference,
    "fault": Fault, "disturbance": Disturbance, "simulation": Simulation, "controller": Controller,
    "actuator": Actuator, "campaign": Campaign,
}


def _coerce(key: str, value: Any, annotation: str, path: Path, single: bool) -> Any:
    """Check one value against its field type; numbers must be finite and of a sane magnitude."""
    def number(v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParamsError(key, v, "must be a number", path)
        try:
            x = float(v)
        except OverflowError:
            raise ParamsError(key, v, "overflows a double (must be finite)", path) from None
        if not math.isfinite(x):
            raise ParamsError(key, v, "must be finite", path)
        if single and (msg := _single(x)) is not None:
            raise ParamsError(key, v, msg, path)
        if x != 0 and not 1 / MAGNITUDE <= abs(x) <= MAGNITUDE:
            raise ParamsError(key, v, "must be 0 or of magnitude in [1e-12, 1e12] (beyond, derived values "
                                      "overflow or vanish)", path)
        return x

    if annotation == "float":
        return number(value)
    if annotation == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamsError(key, value, "must be an integer", path)
        return value
    if annotation == "bool":
        if not isinstance(value, bool):
            raise ParamsError(key, value, "must be true or false", path)
        return value
    if annotation == "str":
        if not isinstance(value, str):
            raise ParamsError(key, value, "must be a string", path)
        return value
    if annotation == "tuple[str, ...]":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ParamsError(key, value, "must be a list of strings", path)
        return tuple(value)
    if annotation.startswith("tuple"):
        n = annotation.count("float")
        if not isinstance(value, list) or len(value) != n:
            raise ParamsError(key, value, f"must be a list of {n} numbers", path)
        return tuple(number(v) for v in value)
    raise TypeError(f"unsupported field type {annotation}")  # a bug in this module, not in the file


def _section(name: str, raw: dict[str, Any], path: Path) -> Any:
    cls = _SECTIONS[name]
    table = raw.get(name)
    if table is None and name == "actuator":
        return Actuator(u_l_min=-math.inf, u_l_max=math.inf, saturate=False)   # no valve range
    if table is None and name == "campaign":
        return None
    if not isinstance(table, dict):
        raise ParamsError(f"[{name}]", table, "section missing or not a table", path)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for extra in sorted(set(table) - set(fields)):
        raise ParamsError(f"{name}.{extra}", table[extra], f"unknown key (allowed: {', '.join(fields)})", path)
    values = {}
    for fname, f in fields.items():
        key = f"{name}.{fname}"
        if fname not in table:
            if f.default is not dataclasses.MISSING:
                values[fname] = f.default
                continue
            raise ParamsError(key, None, "missing", path)
        v = _coerce(key, table[fname], str(f.type), path, (name, fname) in _SINGLE)
        rule = _RULES.get((name, fname))
        if rule is not None and (msg := rule(v)) is not None:
            raise ParamsError(key, table[fname], msg, path)
        values[fname] = v
    return cls(**values)


def _contraction_checks(ph: Physical, raw: dict[str, Any], path: Path) -> None:
    """eps_max above eps0, and given (at or before the turn) wherever the force fit c1 eps^2 + c2 eps + c3
    turns inside [0, 1): past its vertex the fit rises again, as no muscle does."""
    vertex = -ph.c2 / (2 * ph.c1) if ph.c1 != 0 else None
    if vertex is not None and 0 <= vertex < 1:
        if "eps_max" not in raw:
            raise ParamsError("physical.eps_max", None, f"required: the force fit c1*eps^2 + c2*eps + c3 turns at "
                                                         f"eps = {vertex:.4g}, inside [0, 1); give the muscle's maximum "
                                                         f"contraction (<= {vertex:.4g})", path)
        if ph.eps_max > vertex:
            raise ParamsError("physical.eps_max", ph.eps_max, f"lies past the force fit's vertex at eps = {vertex:.4g}, "
                                                              "where the fit rises again (not a muscle's force)", path)
    if not ph.eps0 < ph.eps_max:
        raise ParamsError("physical.eps0", ph.eps0, f"must be < physical.eps_max = {ph.eps_max!r}", path)


def _cross_checks(s: dict[str, Any], path: Path, raw_physical: dict[str, Any]) -> None:
    """Rules that relate keys of different sections."""
    fault, sim, camp, act, ph = s["fault"], s["simulation"], s["campaign"], s["actuator"], s["physical"]
    if act.saturate and not math.isfinite(act.u_l_max - act.u_l_min):
        raise ParamsError("actuator.saturate", True, "needs the valves' range [u_l_min, u_l_max]", path)
    if not act.u_l_min < act.u_l_max:
        raise ParamsError("actuator.u_l_min", act.u_l_min, f"must be < actuator.u_l_max = {act.u_l_max!r}", path)
    if not act.u_l_min < ph.u0 < act.u_l_max:
        raise ParamsError("physical.u0", ph.u0, f"the valves' bias must lie inside the range ({act.u_l_min!r}, "
                                                f"{act.u_l_max!r}) of [actuator]", path)
    _contraction_checks(ph, raw_physical, path)
    if fault.rho_min > min(fault.rho_inf, fault.rho_inf + fault.rho_amp):
        raise ParamsError("fault.rho_min", fault.rho_min,
                          "must not exceed inf rho(t) = min(rho_inf, rho_inf + rho_amp)", path)
    if fault.phi_min > fault.phi_max:
        raise ParamsError("fault.phi_min", fault.phi_min, "must be <= fault.phi_max", path)
    for sec, horizon in (("simulation", sim.horizon), ("campaign", camp.horizon if camp else sim.horizon)):
        if horizon < sim.ts:
            raise ParamsError(f"{sec}.horizon", horizon, f"must be >= simulation.ts = {sim.ts!r} (one sample)", path)
        if horizon / sim.ts > SAMPLES_MAX:
            raise ParamsError(f"{sec}.horizon", horizon, f"horizon/ts = {horizon / sim.ts:.3g} samples exceeds "
                                                         f"{SAMPLES_MAX:.0e}", path)
    if camp is None:
        return
    table = camp.scenarios * (math.ceil(camp.horizon / camp.phi_period) + 1)
    if "piecewise" in camp.phi_profiles and table > 25_000_000:
        raise ParamsError("campaign.phi_period", camp.phi_period, f"the 'piecewise' profile needs scenarios x "
                                                                   f"(horizon/phi_period + 1) = {table:.3g} draws (> 2.5e7)", path)
    if camp.horizon / sim.ts * camp.substeps > 10 * SAMPLES_MAX:
        raise ParamsError("campaign.substeps", camp.substeps, "horizon/ts*substeps exceeds 1e8 plant steps", path)


def load_params(path: Path | str = DEFAULT_PARAMS) -> Params:
    """Read and validate a params TOML file; raise ParamsError on the first violation."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ParamsError("file", str(path), f"cannot be read ({exc.strerror})") from None
    if len(data) > 1 << 20:
        raise ParamsError("file", str(path), f"is {len(data)} bytes; a params file is at most 1 MiB")
    try:
        raw = tomllib.loads(data.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParamsError("file", str(path), f"is not valid TOML ({str(exc)[:120]})") from None
    for extra in sorted(set(raw) - set(_SECTIONS)):
        raise ParamsError(f"[{extra}]", "...", f"unknown section (allowed: {', '.join(_SECTIONS)})", path)
    sections = {name: _section(name, raw, path) for name in _SECTIONS}
    _cross_checks(sections, path, raw.get("physical", {}))
    return Params(**sections, path=str(path), sha256=hashlib.sha256(data).hexdigest())
