"""Load and validate a params file (params/*.toml) into a frozen dataclass.

This is the one place where a scenario's numbers enter the toolkit. Every rule a value must obey
is checked here, and a violation raises :class:`ParamsError` naming the key, the value and the
rule, so that nothing downstream ever sees a half-valid scenario.
"""
from __future__ import annotations

import difflib
import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .schema import (FLOAT32_MAX, FLOAT32_MIN_NORMAL, LENGTH_UNITS, PHI_PROFILES, REQUIRED, REQUIRED_SECTIONS,  # noqa: F401
                     RHO_PROFILES, SCENARIOS_MAX, SECTIONS, SEED_MAX, Actuator, Campaign, Controller, Derived,
                     Disturbance, Fault, Gains, Initial, Key, NoDefault, Physical, Reference, Rule, Scenario,
                     Simulation, keys_of)

DEFAULT_PARAMS = Path(__file__).resolve().parent.parent / "params" / "paper.toml"


MESSAGE_MAX = 300      # characters of a refusal: the key path, the value as TOML spells it, the rule
MAGNITUDE = 1e12       # |x| of every non-zero number lies in [1/MAGNITUDE, MAGNITUDE]: beyond, derived values overflow
SAMPLES_MAX = 1_000_000      # horizon/ts of one closed loop: the continuous-law run keeps 10 grid points per sample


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


@dataclass(frozen=True)
class Params:
    """A validated scenario; ``sha256`` is the hash of the file's bytes (for generated banners), and
    ``defaults`` lists each key the file left out with the value taken: (key, value, where from)."""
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
    defaults: tuple[tuple[str, Any, str], ...] = ()


def _single(v: float) -> str | None:
    """A value of the C gains or estimates: the single-precision build must hold it exactly enough."""
    if v != 0 and abs(v) < FLOAT32_MIN_NORMAL:
        return "rounds to 0 in the single-precision build (float32 holds |x| >= 1.2e-38)"
    if abs(v) > FLOAT32_MAX:
        return "rounds to inf in the single-precision build (float32 holds |x| <= 3.4e38)"
    return None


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


def _suggest(word: str, allowed: list[str]) -> str:
    """'; did you mean X?' for the allowed name nearest to a misspelt one ('' when none is near)."""
    folded = {a.lower().replace("-", "_"): a for a in allowed}
    match = difflib.get_close_matches(word.lower().replace("-", "_"), list(folded), n=1, cutoff=0.6)
    return f"; did you mean {folded[match[0]]}?" if match else ""


def _elsewhere(name: str, word: str) -> str:
    """'; it belongs in [S]' when a key of another section was written in [name]."""
    homes = [sec for sec, cls in SECTIONS.items() if sec != name and word in keys_of(cls)]
    return f"; it belongs in [{homes[0]}]" if homes else ""


def unit_text(unit: str, length_unit: str = "m") -> str:
    return unit.replace("{L}", length_unit)


def _missing(name: str, fname: str, k: Key, path: Path) -> ParamsError:
    """A required key's refusal: its unit and meaning, and how to find it when that still fits one line
    (a CLI appends "; nothing written")."""
    unit = "" if k.unit == "-" else " (dimensionless)" if k.unit == "1" else f" ({unit_text(k.unit)})"
    alt = f", or {k.alternative.name} ({k.alternative.unit})" if k.alternative else ""
    rule = f"required{unit}{alt}: {k.meaning[0].lower()}{k.meaning[1:].rstrip('.')}"
    full = ParamsError(f"{name}.{fname}", None, f"{rule}. Find it: {k.find.rstrip('.')}", path)
    return full if len(str(full)) <= MESSAGE_MAX - 20 else ParamsError(f"{name}.{fname}", None, rule, path)


def _all_missing(name: str, missing: list[str], fields: dict[str, tuple[Key, str]], path: Path) -> ParamsError:
    """Several required keys of one section missing: all of them in one line, each with its unit."""
    def unit(f: str) -> str:
        u = fields[f][0].unit
        return "" if u == "-" else " (1)" if u == "1" else f" ({unit_text(u)})"
    names = ", ".join(f"{f}{unit(f)}" for f in missing)
    whole = len(missing) == sum(k.default is REQUIRED for k, _ in fields.values())
    what = "required section missing; its required keys" if whole else f"{len(missing)} required keys missing"
    return ParamsError(f"[{name}]", None if whole else {}, f"{what}: {names}; `python -m derivation --template` shows each one's "
                                           "meaning", path)


def _default(k: Key, loaded: dict[str, Any], this: dict[str, Any], path: Path) -> tuple[Any, str]:
    """The value a key takes when the file leaves it out, and where it came from."""
    d = k.default
    if isinstance(d, Derived):
        return d.value({**loaded, "_this": this}, path.stem), d.text
    if isinstance(d, NoDefault):
        return d.value, d.text
    return d, "default"


def _section(name: str, raw: dict[str, Any], loaded: dict[str, Any], path: Path,
             taken: list[tuple[str, Any, str]]) -> Any:
    """One section: every key checked against its schema entry, absent keys given their defaults."""
    cls = SECTIONS[name]
    table = raw.get(name)
    if table is None and name not in REQUIRED_SECTIONS:
        if name == "campaign":
            return None
        table = {}
    fields = keys_of(cls)
    if table is None:
        raise _all_missing(name, [f for f, (k, _) in fields.items() if k.default is REQUIRED], fields, path)
    if not isinstance(table, dict):
        raise ParamsError(f"[{name}]", table, "must be a table", path)
    spellings = {**{f: f for f in fields}, **{k.alternative.name: f for f, (k, _) in fields.items() if k.alternative}}
    for extra in sorted(set(table) - set(spellings)):
        hint = _elsewhere(name, extra) or _suggest(extra, list(spellings))
        raise ParamsError(f"{name}.{extra}", table[extra], f"unknown key{hint} (allowed: {', '.join(spellings)})", path)
    missing = [f for f, (k, _) in fields.items() if k.default is REQUIRED and f not in table
               and not (k.alternative and k.alternative.name in table)]
    if len(missing) > 1:
        raise _all_missing(name, missing, fields, path)
    values: dict[str, Any] = {}
    for fname, (k, annotation) in fields.items():
        key_path = f"{name}.{fname}"
        given, literal = fname in table, table.get(fname)
        if k.alternative is not None and k.alternative.name in table:
            alt = f"{name}.{k.alternative.name}"
            if given:
                raise ParamsError(key_path, literal, f"give exactly one of {key_path} and {alt}, not both", path)
            literal = table[k.alternative.name]
            v = _coerce(alt, literal, annotation, path, k.single)
            _rule(alt, literal, v, k.rule, path)
            values[fname] = k.alternative.to_key(v)
            continue
        if not given:
            if k.default is REQUIRED:
                raise _missing(name, fname, k, path)
            values[fname], origin = _default(k, loaded, values, path)
            taken.append((key_path, values[fname], origin))
            continue
        v = _coerce(key_path, literal, annotation, path, k.single)
        _rule(key_path, literal, v, k.rule, path)
        values[fname] = v
    return cls(**values)


def _rule(key_path: str, literal: Any, v: Any, rule: Rule | None, path: Path) -> None:
    if rule is not None and (msg := rule.check(v)) is not None:
        raise ParamsError(key_path, literal, msg, path)


def _contraction_checks(ph: Physical, raw: dict[str, Any], path: Path) -> None:
    """eps_max above eps0, and given (at or before the turn) wherever the force fit c1 eps^2 + c2 eps + c3
    turns inside [0, 1): past its vertex the fit rises again, as no muscle does."""
    vertex = -ph.c2 / (2 * ph.c1) if ph.c1 != 0 else None
    if vertex is not None and 0 <= vertex < 1:
        if "eps_max" not in raw.get("physical", {}):
            raise ParamsError("physical.eps_max", None, f"required: the force fit c1*eps^2 + c2*eps + c3 turns at "
                                                         f"eps = {vertex:.4g}, inside [0, 1); give the muscle's maximum "
                                                         f"contraction (<= {vertex:.4g})", path)
        if ph.eps_max > vertex:
            raise ParamsError("physical.eps_max", ph.eps_max, f"lies past the force fit's vertex at eps = {vertex:.4g}, "
                                                              "where the fit rises again (not a muscle's force)", path)
    if not ph.eps0 < ph.eps_max:
        raise ParamsError("physical.eps0", ph.eps0, f"must be < physical.eps_max = {ph.eps_max!r}", path)


def _cross_checks(s: dict[str, Any], path: Path, raw: dict[str, Any]) -> None:
    """Rules that relate keys of different sections."""
    fault, sim, camp, act, ph = s["fault"], s["simulation"], s["campaign"], s["actuator"], s["physical"]
    if math.isinf(act.u_l_min) != math.isinf(act.u_l_max):
        given = "actuator.u_l_min" if math.isfinite(act.u_l_min) else "actuator.u_l_max"
        raise ParamsError(given, act.u_l_min if math.isfinite(act.u_l_min) else act.u_l_max,
                          "the valves' range needs both actuator.u_l_min and actuator.u_l_max (or neither: no range)",
                          path)
    if act.saturate and not math.isfinite(act.u_l_max - act.u_l_min):
        raise ParamsError("actuator.saturate", True, "needs the valves' range [u_l_min, u_l_max]", path)
    if not act.u_l_min < act.u_l_max:
        raise ParamsError("actuator.u_l_min", act.u_l_min, f"must be < actuator.u_l_max = {act.u_l_max!r}", path)
    if not act.u_l_min < ph.u0 < act.u_l_max:
        raise ParamsError("physical.u0", ph.u0, f"the valves' bias must lie inside the range ({act.u_l_min!r}, "
                                                f"{act.u_l_max!r}) of [actuator]", path)
    _contraction_checks(ph, raw, path)
    ctl = s["controller"]
    if ctl.robust == "sampled" and "eps_w" not in raw.get("controller", {}):
        raise ParamsError("controller.eps_w", None, "required with controller.robust = \"sampled\": the cap of the "
                                                    "sampled width's widening, V*rad/s (Theorem 1's mu2 grows by "
                                                    "kappa*eps_w)", path)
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


def section_defaults(params: Params, name: str) -> Any:
    """Section ``name`` as a file that gives it empty would load (every key at its default), beside
    ``params``' other sections: what an absent optional section's keys would be."""
    loaded = {n: getattr(params, n) for n in SECTIONS}
    return _section(name, {name: {}}, loaded, Path(params.path), [])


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
    for extra in sorted(set(raw) - set(SECTIONS)):
        hint = _suggest(extra, list(SECTIONS))
        raise ParamsError(f"[{extra}]", "...", f"unknown section{hint} (allowed: {', '.join(SECTIONS)})", path)
    sections: dict[str, Any] = {}
    taken: list[tuple[str, Any, str]] = []
    for name in SECTIONS:
        sections[name] = _section(name, raw, sections, path, taken)
    _cross_checks(sections, path, raw)
    return Params(**sections, path=str(path), sha256=hashlib.sha256(data).hexdigest(), defaults=tuple(taken))
