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


class ParamsError(ValueError):
    """A params file that cannot be used: names the key, the offending value and the rule."""

    def __init__(self, key: str, value: Any, rule: str, path: Path | str | None = None):
        self.key, self.value, self.rule = key, value, rule
        where = f"{path}: " if path is not None else ""
        super().__init__(f"{where}{key} = {value!r}: {rule}")


@dataclass(frozen=True)
class Physical:
    """Physical model constants of eqs (1)-(4); units in params/paper.toml."""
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
    """Section 5: d_s = a_sin*sin(x1)*x2 + a_sgn*sgn(x1*x2)."""
    a_sin: float
    a_sgn: float


@dataclass(frozen=True)
class Simulation:
    """Sample period of the firmware step and the simulated horizon, s."""
    ts: float
    horizon: float


@dataclass(frozen=True)
class Controller:
    """Variant of the law: regressor 'paper' | 'reference', discretization 'euler' | 'exact'."""
    regressor: str
    discretization: str


RHO_PROFILES = ("exponential", "step", "intermittent", "drift")
PHI_PROFILES = ("constant", "piecewise", "slow")


@dataclass(frozen=True)
class Campaign:
    """Fault campaigns: N scenarios drawn from these distributions (uniform on each [lo, hi]).

    rho profiles, each within [rho_min, 1]: 'exponential' rho_min + (1 - rho_min) e^(-r t);
    'step' 1 until a random time, then rho_min; 'intermittent' alternating 1 / rho_min with a random
    period; 'drift' linear from 1 to rho_min over the horizon. phi profiles, |phi| <= phi_max:
    'constant'; 'piecewise' redrawn every second; 'slow' phi_max sin(2 pi f t + c), f in [0.02, 0.2] Hz.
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
    omega_over_pi: tuple[float, float]


@dataclass(frozen=True)
class Params:
    """A validated scenario; ``sha256`` is the hash of the file's bytes (for generated banners)."""
    physical: Physical
    gains: Gains
    initial: Initial
    reference: Reference
    fault: Fault
    disturbance: Disturbance
    simulation: Simulation
    controller: Controller
    campaign: Campaign
    path: str
    sha256: str


def _positive(v: float) -> str | None:
    return None if v > 0 else "must be > 0"


def _nonnegative(v: float) -> str | None:
    return None if v >= 0 else "must be >= 0"


def _subset(values: tuple[str, ...], allowed: tuple[str, ...]) -> str | None:
    bad = [v for v in values if v not in allowed]
    return None if values and not bad else f"must be a non-empty list of {', '.join(map(repr, allowed))}"


def _one_of(*choices: str) -> Callable[[str], str | None]:
    return lambda v: None if v in choices else f"must be one of {', '.join(map(repr, choices))}"


# Per-key rules beyond type and finiteness: (section, key) -> rule returning a message or None.
_RULES: dict[tuple[str, str], Callable[[Any], str | None]] = {
    ("physical", "J"): _positive,
    ("physical", "r"): _positive,
    ("physical", "l0"): _positive,
    **{("gains", k): _positive for k in ("lambda_s", "gamma0", "gamma1", "gamma2", "h1", "h2", "eps_v")},
    ("reference", "omega_over_pi"): _nonnegative,
    ("fault", "rho_inf"): _positive,
    ("fault", "rho_amp"): _nonnegative,
    ("fault", "rho_rate"): _nonnegative,
    ("fault", "rho_min"): lambda v: None if 0 < v <= 1 else "must satisfy 0 < rho_min <= 1",
    ("fault", "phi_mode"): _one_of("constant"),
    ("simulation", "ts"): _positive,
    ("simulation", "horizon"): _positive,
    ("controller", "regressor"): _one_of("paper", "reference"),
    ("controller", "discretization"): _one_of("euler", "exact"),
    ("campaign", "scenarios"): lambda v: None if v >= 1 else "must be >= 1",
    ("campaign", "substeps"): lambda v: None if v >= 1 else "must be >= 1",
    ("campaign", "horizon"): _positive,
    ("campaign", "rho_min"): lambda v: None if 0 < v <= 1 else "must satisfy 0 < rho_min <= 1",
    ("campaign", "phi_max"): _nonnegative,
    ("campaign", "rho_profiles"): lambda v: _subset(v, RHO_PROFILES),
    ("campaign", "phi_profiles"): lambda v: _subset(v, PHI_PROFILES),
    **{("campaign", k): (lambda v: None if v[0] <= v[1] else "must be [lo, hi] with lo <= hi")
       for k in ("disturbance_scale", "x1_0", "x2_0", "omega_over_pi")},
}

_SECTIONS = {
    "physical": Physical, "gains": Gains, "initial": Initial, "reference": Reference,
    "fault": Fault, "disturbance": Disturbance, "simulation": Simulation, "controller": Controller,
    "campaign": Campaign,
}


def _coerce(key: str, value: Any, annotation: str, path: Path) -> Any:
    """Check one value against its field type; numbers must be finite (bool is not a number)."""
    def number(v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParamsError(key, v, "must be a number", path)
        if not math.isfinite(v):
            raise ParamsError(key, v, "must be finite", path)
        return float(v)

    if annotation == "float":
        return number(value)
    if annotation == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamsError(key, value, "must be an integer", path)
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
    if not isinstance(table, dict):
        raise ParamsError(f"[{name}]", table, "section missing or not a table", path)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for extra in sorted(set(table) - set(fields)):
        raise ParamsError(f"{name}.{extra}", table[extra], f"unknown key (allowed: {', '.join(fields)})", path)
    values = {}
    for fname, f in fields.items():
        key = f"{name}.{fname}"
        if fname not in table:
            raise ParamsError(key, None, "missing", path)
        v = _coerce(key, table[fname], str(f.type), path)
        rule = _RULES.get((name, fname))
        if rule is not None and (msg := rule(v)) is not None:
            raise ParamsError(key, v, msg, path)
        values[fname] = v
    return cls(**values)


def load_params(path: Path | str = DEFAULT_PARAMS) -> Params:
    """Read and validate a params TOML file; raise ParamsError on the first violation."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ParamsError("file", str(path), f"cannot be read ({exc.strerror})") from None
    try:
        raw = tomllib.loads(data.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParamsError("file", str(path), f"is not valid TOML ({exc})") from None
    for extra in sorted(set(raw) - set(_SECTIONS)):
        raise ParamsError(f"[{extra}]", "...", f"unknown section (allowed: {', '.join(_SECTIONS)})", path)
    sections = {name: _section(name, raw, path) for name in _SECTIONS}
    fault = sections["fault"]
    if fault.rho_min > min(fault.rho_inf, fault.rho_inf + fault.rho_amp):
        raise ParamsError("fault.rho_min", fault.rho_min,
                          "must not exceed inf rho(t) = min(rho_inf, rho_inf + rho_amp)", path)
    if fault.phi_min > fault.phi_max:
        raise ParamsError("fault.phi_min", fault.phi_min, "must be <= fault.phi_max", path)
    return Params(**sections, path=str(path), sha256=hashlib.sha256(data).hexdigest())
