"""The campaign's scenarios: drawn from the params file's [campaign] section, seeded, any slice on demand.

One numpy default_rng(seed) stream, drawn in this fixed order (each a vector of N): rho_kind,
phi_kind, rho_rate, rho_step_time, rho_period, phi_const, phi_table (N x columns, row-major; skipped
over when 'piecewise' is not listed), phi_freq, phi_phase, dist_scale, x1_0, x2_0, omega, amplitude.
New draws go last, so a file whose earlier ranges are unchanged keeps its earlier scenarios.

The two profile choices are integers (a variable number of draws each), so they are drawn in full
once (one byte per scenario); everything after them is one 64-bit draw per double, so the values of
scenarios [lo, hi) are drawn directly by advancing a copy of the generator to their place
(``draw_slice``). A campaign of any size thus draws each batch when it is submitted, and
``draw(params, n)`` (the whole set at once) gives the same numbers bit for bit.

``DRAWN`` names the scalar draws as the results and the failure attribution see them, with their
units and the profile each one takes effect in (``drawn_columns``: NaN where it does not).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from derivation.params import PHI_PROFILES, RHO_PROFILES, ParamsError


def require_campaign(params):
    """The params, refused (ParamsError: one line, exit 2, nothing written) when the file has no
    [campaign] section, the only source of the campaign's scenarios; every other tool runs without one."""
    if params.campaign is None:
        raise ParamsError("[campaign]", None, "the campaign draws its scenarios from a [campaign] section; add one "
                                              "(python -m derivation --template shows every key)", params.path)
    return params


@dataclasses.dataclass(frozen=True)
class Drawn:
    """One scalar draw as the results name it: its draw (in _vectors), its unit, and the profile it
    takes effect in (("rho"|"phi", kind), None: every scenario). The results hold NaN where the
    scenario's profile does not use it (the value is drawn anyway: the stream stays the same)."""
    column: str
    draw: str
    unit: str
    profile: tuple[str, str] | None = None


DRAWN = (Drawn("rho_rate", "rho_rate", "1/s", ("rho", "exponential")),
         Drawn("rho_step_time", "rho_t", "s", ("rho", "step")),
         Drawn("rho_period", "rho_period", "s", ("rho", "intermittent")),
         Drawn("phi_const", "phi_const", "V", ("phi", "constant")),
         Drawn("phi_freq", "phi_freq", "Hz", ("phi", "slow")), Drawn("phi_phase", "phi_phase", "rad", ("phi", "slow")),
         Drawn("dist_scale", "dist_scale", ""), Drawn("x1_0", "x1_0", "rad"), Drawn("x2_0", "x2_0", "rad/s"),
         Drawn("omega", "omega", "rad/s"), Drawn("amplitude", "amplitude", "rad"))


def drawn_ranges(c) -> dict[str, tuple[float, float]]:
    """The range each DRAWN column is uniform on, in its unit (omega = omega_over_pi * pi, rad/s)."""
    bounds = {name: b for name, b, _ in _vectors(c, None)}
    bounds["omega"] = (c.omega_over_pi[0] * math.pi, c.omega_over_pi[1] * math.pi)
    return {d.column: tuple(float(x) for x in bounds[d.draw]) for d in DRAWN}


def drawn_columns(sc: dict) -> dict[str, np.ndarray]:
    """The DRAWN values of a scenario dict, NaN where the scenario's profile does not use one."""
    kinds = {"rho": (sc["rho_kind"], RHO_PROFILES), "phi": (sc["phi_kind"], PHI_PROFILES)}
    out = {}
    for d in DRAWN:
        x = np.asarray(sc[d.draw], dtype=float)
        if d.profile is not None:
            kind, names = kinds[d.profile[0]]
            x = np.where(np.asarray(kind) == names.index(d.profile[1]), x, np.nan)
        out[d.column] = x
    return out


def phi_columns(c) -> int:
    """Columns of the 'piecewise' phi table: one draw per phi_period over [0, horizon], plus one."""
    return int(math.ceil(c.horizon / c.phi_period)) + 1


@dataclasses.dataclass(frozen=True)
class Plan:
    """What slicing needs: N, the profile choices (int8) and the stream's state after them."""
    n: int
    rho_kind: np.ndarray
    phi_kind: np.ndarray
    state: dict
    columns: int
    piecewise: bool


def draw_plan(params, n: int | None = None) -> Plan:
    """Draw the profile choices of N scenarios (N: the file's [campaign] scenarios when None)."""
    c = params.campaign
    n = c.scenarios if n is None else n
    rng = np.random.default_rng(c.seed)
    rho = np.array([RHO_PROFILES.index(k) for k in c.rho_profiles], dtype=np.int8)
    phi = np.array([PHI_PROFILES.index(k) for k in c.phi_profiles], dtype=np.int8)
    rho_kind = rho[rng.integers(0, len(c.rho_profiles), n)]
    phi_kind = phi[rng.integers(0, len(c.phi_profiles), n)]
    return Plan(n, rho_kind, phi_kind, rng.bit_generator.state, phi_columns(c), "piecewise" in c.phi_profiles)


def _vectors(c, plan: Plan | None):
    """(name, (lo, hi) or None, values per scenario) in stream order, after the profile choices
    (without a plan: the ranges only, the phi table's as if drawn)."""
    u2pi = (0.0, 2 * math.pi)
    pm = (-c.phi_max, c.phi_max)
    table = (pm if plan.piecewise else None, plan.columns) if plan is not None else (pm, 0)
    return [("rho_rate", c.rho_rate, 1), ("rho_t", c.rho_step_time, 1), ("rho_period", c.rho_period, 1),
            ("phi_const", pm, 1), ("phi_table", *table),
            ("phi_freq", c.phi_freq, 1), ("phi_phase", u2pi, 1), ("dist_scale", c.disturbance_scale, 1),
            ("x1_0", c.x1_0, 1), ("x2_0", c.x2_0, 1), ("omega", c.omega_over_pi, 1), ("amplitude", c.amplitude, 1)]


def draw_slice(params, plan: Plan, lo: int, hi: int) -> dict[str, np.ndarray]:
    """Scenarios lo..hi-1 of the plan's N: the same values draw(params, N)[lo:hi] holds."""
    c = params.campaign
    m = hi - lo
    sc = {"id": np.arange(lo, hi), "rho_kind": plan.rho_kind[lo:hi].astype(np.int64),
          "phi_kind": plan.phi_kind[lo:hi].astype(np.int64)}
    offset = 0
    for name, bounds, width in _vectors(c, plan):
        if bounds is None:          # not used: its draws are skipped, the stream after it is the same
            sc[name] = np.zeros((m, 0))
        else:
            bits = np.random.PCG64()
            bits.state = plan.state
            bits.advance(offset + lo * width)
            x = np.random.Generator(bits).uniform(bounds[0], bounds[1], m * width)
            sc[name] = x.reshape(m, width) if name == "phi_table" else x
        offset += plan.n * width
    sc["omega"] = sc["omega"] * math.pi
    return sc


def draw(params, n: int | None = None) -> dict[str, np.ndarray]:
    """N scenarios from [campaign] (uniform on each range, profiles uniform over the lists); seeded."""
    plan = draw_plan(params, n)
    return draw_slice(params, plan, 0, plan.n)


def draw_ids(params, plan: Plan, ids) -> dict[str, np.ndarray]:
    """The scenarios of the given ids (in that order), drawn one by one."""
    parts = [draw_slice(params, plan, int(i), int(i) + 1) for i in ids]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def take(sc: dict, idx) -> dict:
    """The scenarios idx (a slice or an index array) of a scenario dict."""
    return {k: v[idx] for k, v in sc.items()}


def rho_of(sc: dict, t: np.ndarray, rho_min: float, horizon: float) -> np.ndarray:
    """Each scenario's multiplicative fault at the times t (shape (T, 1)), in [rho_min, 1]: (T, n)."""
    out = np.empty((t.shape[0], len(sc["rho_kind"])))
    for kind, name in enumerate(RHO_PROFILES):
        i = np.nonzero(sc["rho_kind"] == kind)[0]
        if not len(i):
            continue
        if name == "exponential":
            out[:, i] = rho_min + (1 - rho_min) * np.exp(-sc["rho_rate"][i] * t)
        elif name == "step":
            out[:, i] = np.where(t < sc["rho_t"][i], 1.0, rho_min)
        elif name == "intermittent":
            out[:, i] = np.where(np.floor(t / sc["rho_period"][i]) % 2 == 0, 1.0, rho_min)
        else:  # drift
            out[:, i] = 1.0 - (1 - rho_min) * np.minimum(t / horizon, 1.0)
    return out


def phi_of(sc: dict, t: np.ndarray, phi_max: float, phi_period: float) -> np.ndarray:
    """Each scenario's additive fault at the times t (shape (T, 1)), |phi| <= phi_max: (T, n)."""
    out = np.empty((t.shape[0], len(sc["phi_kind"])))
    for kind, name in enumerate(PHI_PROFILES):
        i = np.nonzero(sc["phi_kind"] == kind)[0]
        if not len(i):
            continue
        if name == "constant":
            out[:, i] = sc["phi_const"][i]
        elif name == "piecewise":
            cols = np.clip(np.floor(t[:, 0] / phi_period).astype(np.int64), 0, sc["phi_table"].shape[1] - 1)
            out[:, i] = sc["phi_table"][i][:, cols].T
        else:  # slow
            out[:, i] = phi_max * np.sin(2 * math.pi * sc["phi_freq"][i] * t + sc["phi_phase"][i])
    return out
