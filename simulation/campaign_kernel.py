"""The campaign's closed loops in C: one batch of scenarios per call of ``run_batch`` (a Dask task).

The generated controller, the plant chain printed from the derivation (derivation/plant.py: fault
(6), valves (2)-(3) limited to their range, plant (7) with its friction; plant_function) with what
each sample records of it (limits_function), and the kernel simulation/csrc/pam_ftc_batch.c, which
only integrates and counts, are compiled once per variant (regressor, robust term) and kept by
each worker process. The params travel as their bytes (``ParamsBlob``) and every cache is keyed by
their SHA-256, never by a path: a long-lived worker that gets an edited file reloads it, one that
gets the same bytes again reuses what it built.

On a cluster the bytes reach every worker once, through a worker plugin (``share``: also a worker
that starts or restarts later gets them), and a task names its batch by a few numbers only
(``run_scenarios``: the params' key, N, the scenario range), drawing the scenarios itself. So no
task carries data: Dask keeps some memory per task in proportion to its arguments, for good.
"""
from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import math
import os
import tempfile
from collections import OrderedDict
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp
from distributed import WorkerPlugin

from derivation import symbols as S
from derivation.model import eq2_3_valve_voltages, eq4_contraction_ratios
from derivation.params import PHI_PROFILES, RHO_PROFILES, load_params
from derivation.plant import (contraction_range, damping_rate, faulty_command, plant_x2_dot, valve_range,
                              valve_range_declared)
from derivation.scenario import (eq14_lambdas_of, physical_subs, scenario_values, section5_disturbance,
                                 theorem1_s_bound)

from .campaign_draw import draw_ids, draw_plan, draw_slice, drawn_columns, phi_of, rho_of
from .metrics import JUMP
from .sil import controller_library, variant

ROOT = Path(__file__).resolve().parent.parent
KERNEL_C = Path(__file__).resolve().parent / "csrc" / "pam_ftc_batch.c"
PLANT_SRC = ROOT / "build" / "sil" / "plant"     # the printed plant, by the digest of its text
BLOCK = 250   # samples whose fault values are evaluated in one vectorized call
ACC = 11      # accumulators per scenario of the C kernel (its acc layout)
SETUPS_KEPT = 8


@dataclasses.dataclass(frozen=True)
class ParamsBlob:
    """A params file as sent to the workers: its absolute path, its bytes and their SHA-256, and the
    [campaign] horizon of --horizon (None: the file's)."""
    name: str
    data: bytes
    sha256: str
    horizon: float | None = None

    @property
    def key(self) -> str:
        """The content key of the params as run: the SHA-256 of the bytes and the --horizon."""
        return f"{self.sha256}:{self.horizon!r}"

    @classmethod
    def read(cls, path) -> "ParamsBlob":
        path = Path(path).resolve()      # the generated banner names the file relative to the tree
        data = path.read_bytes()
        return cls(str(path), data, hashlib.sha256(data).hexdigest())

    def load(self):
        """The params of these bytes (loaded through a private temporary copy, named as given)."""
        with tempfile.TemporaryDirectory(prefix="pam-ftc-params-") as tmp:
            copy = Path(tmp) / (Path(self.name).name or "params.toml")
            copy.write_bytes(self.data)
            params = dataclasses.replace(load_params(copy), path=self.name)
        if self.horizon is not None:
            params = dataclasses.replace(params, campaign=dataclasses.replace(params.campaign, horizon=self.horizon))
        return params


def robust_variant(params, regressor: str, robust: str | None = None):
    """The params with the regressor and the robust term of eq (20) replaced (None keeps the file's)."""
    params = variant(params, regressor)
    return dataclasses.replace(params, controller=dataclasses.replace(
        params.controller, robust=robust or params.controller.robust))


def v_limit(params) -> float:
    """The generated file's PAM_FTC_V_MAX, u_max = min(u0 - u_l_min, u_l_max - u0)/c_u (the same float
    arithmetic as the generator), or inf when [actuator] saturate is false (no sample counts)."""
    from derivation.actuator import u_max_value
    return u_max_value(params) if params.actuator.saturate else math.inf


def robust_width(params) -> float:
    """The width in Lemma 1's kappa * width of mu2 (31): eps_v for robust 'paper'; eps_v + eps_w for
    'sampled', whose width eps_s = eps_v + min(2 ts b (G_hat^T w)^2, eps_w) never exceeds it."""
    c, eps_v = params.controller, params.gains.eps_v
    return eps_v + c.eps_w if c.robust == "sampled" else eps_v


def _plant_symbols():
    """SymPy symbols of the kernel's per-scenario inputs besides the state: the fault (6) and Section 5's
    disturbance amplitudes, drawn per scenario (rho, phi at every RK4 stage time)."""
    return sp.symbols("rho_k phi_k a_sin a_sgn", real=True)


def plant_function(params) -> ca.Function:
    """The plant chain as an SX Function (x1, x2, v, rho, phi, a_sin, a_sgn) -> x2_dot, from the derivation:
    the fault u = rho v + phi (6), the valves limited to [u_l_min, u_l_max] (2)-(3), plant (7) with the
    friction of derivation.plant (b_v/J x2 in d_s unless the file's d_s lumps it) and Section 5's
    disturbance with free amplitudes."""
    from codegen.bridge import Translator
    vals = scenario_values(params)
    rho, phi, a_sin, a_sgn = _plant_symbols()
    u = faulty_command(S.v, rho, phi)
    expr = plant_x2_dot(params, "linear", u, section5_disturbance(a_sin, a_sgn), vals.omega1, vals.omega2)
    names = ("x1", "x2", "v", "rho", "phi", "a_sin", "a_sgn")
    sx = {name: ca.SX.sym(name) for name in names}
    tr = Translator(dict(zip((S.x1, S.x2, S.v, rho, phi, a_sin, a_sgn), sx.values())))
    return ca.Function("pam_ftc_plant_x2dot", list(sx.values()), [tr(expr)], list(sx), ["x2_dot"])


def limits_function(params) -> ca.Function:
    """What the kernel records at each sample instant t_k, as an SX Function (x1, v, rho, phi) ->
    (u, valve_limited, contraction_outside), from the derivation: the command u = rho v + phi the valves
    receive (6); 1 when a valve voltage u0 +- c_u u (2)-(3) is at or beyond a limit of [u_l_min, u_l_max]
    (the limited voltage is its bound, as simulation.metrics.valve_use counts), else 0 (always 0 without
    [actuator]); 1 when a contraction ratio eps0 +- r x1/l0 (4) lies outside [0, eps_max]
    (derivation.plant.contraction_range)."""
    from codegen.bridge import Translator
    rho, phi = _plant_symbols()[:2]
    sub = physical_subs(params)
    u = faulty_command(S.v, rho, phi)
    lo, hi = valve_range(params)
    volts = [x.subs(sub) for x in eq2_3_valve_voltages(u)]
    # a file without [actuator] has no valve limit: no relation, so valve_limited is the constant 0
    at_limit = sp.Or(*[rel for x in volts for rel in (x <= lo, x >= hi)]) if valve_range_declared(params) else sp.false
    e_lo, e_hi = contraction_range(params)
    eps = [e.subs(sub) for e in eq4_contraction_ratios(S.x1)]
    outside = sp.Or(*[rel for e in eps for rel in (e < e_lo, e > e_hi)])
    names = ("x1", "v", "rho", "phi")
    sx = {name: ca.SX.sym(name) for name in names}
    tr = Translator(dict(zip((S.x1, S.v, rho, phi), sx.values())))
    outs = [tr(u), tr(sp.Piecewise((1, at_limit), (0, True))), tr(sp.Piecewise((1, outside), (0, True)))]
    return ca.Function("pam_ftc_plant_limits", list(sx.values()), outs, list(sx),
                       ["u", "valve_limited", "contraction_outside"])


def plant_source(params) -> str:
    """The C of the kernel's two derived functions (plant_function, limits_function), one file."""
    from codegen.emit import function_source
    return (function_source(plant_function(params), "pam_ftc_plant_x2dot") + "\n"
            + function_source(limits_function(params), "pam_ftc_plant_limits"))


def campaign_library(params, regressor: str, robust: str | None = None):
    """The generated controller + the generated plant + the C kernel, compiled once per variant
    (regressor, robust term; None keeps the file's robust term)."""
    src = plant_source(params)
    plant_c = PLANT_SRC / f"plant_{hashlib.sha256(src.encode()).hexdigest()[:16]}.c"
    if not plant_c.exists():
        plant_c.parent.mkdir(parents=True, exist_ok=True)
        tmp = plant_c.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(src)
        os.replace(tmp, plant_c)
    ctl = controller_library(robust_variant(params, regressor, robust), "double", extra_sources=(KERNEL_C, plant_c))
    fn = ctl.lib.pam_ftc_sim_block
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    sz = ctypes.c_size_t
    fn.argtypes = [sz, sz, sz, ctypes.c_double, sz, sz, ctypes.c_double, ctypes.c_double, ctypes.POINTER(ctl.Gains),
                   dp, dp, ip, dp, dp, dp, dp, dp]
    fn.restype = ctypes.c_int
    return ctl, fn


_SETUPS: OrderedDict = OrderedDict()
_BLOBS: dict[str, ParamsBlob] = {}
_PLANS: OrderedDict = OrderedDict()


class ParamsPlugin(WorkerPlugin):
    """Hands a params file's bytes to every worker, also one that starts or restarts later."""

    def __init__(self, blob: ParamsBlob):
        self.blob = blob

    def setup(self, worker) -> None:
        known(self.blob)


def known(blob: ParamsBlob) -> str:
    """Register the params in this process (by key); returns the key."""
    _BLOBS[blob.key] = blob
    return blob.key


def share(client, blob: ParamsBlob) -> str:
    """Give the params to every worker of the client's cluster, now and later; returns their key."""
    client.register_plugin(ParamsPlugin(blob), name=f"pam-ftc-params-{blob.key}")
    return known(blob)


def plan_of(blob: ParamsBlob, params, n: int):
    """The draw plan of N scenarios of these params (the last two kept per process)."""
    key = (blob.key, n)
    if key not in _PLANS:
        _PLANS[key] = draw_plan(params, n)
        while len(_PLANS) > 2:
            _PLANS.popitem(last=False)
    return _PLANS[key]


def _blob(key: str) -> ParamsBlob:
    blob = _BLOBS.get(key)
    if blob is None:
        raise RuntimeError(f"this worker never received the params {key[:16]}... (its plugin did not run)")
    return blob


def prepare(key: str, regressor: str, robust: str | None = None) -> bool:
    """Load (compile if needed) a variant in this worker, before the campaign's clock starts."""
    setup(_blob(key), regressor, robust)
    return True


def run_scenarios(key: str, n: int, lo: int, hi: int, regressor: str, robust: str | None = None,
                  ids: list[int] | None = None) -> dict:
    """The task of a campaign batch: scenarios lo..hi-1 of N (or, recorded for the figures, the scenarios
    ids) of the params registered under key, drawn here and run by run_batch."""
    blob = _blob(key)
    params = setup(blob, regressor, robust)[0]
    plan = plan_of(blob, params, n)
    sc = draw_slice(params, plan, lo, hi) if ids is None else draw_ids(params, plan, ids)
    return run_batch(blob, sc, regressor, ids is not None, robust)


def setup(blob: ParamsBlob, regressor: str, robust: str | None):
    """Per process (each Dask worker keeps it across tasks), keyed by the params' SHA-256: params,
    derived values, compiled library. The last SETUPS_KEPT variants are kept."""
    key = (blob.sha256, blob.horizon, regressor, robust)
    if key in _SETUPS:
        _SETUPS.move_to_end(key)
        return _SETUPS[key]
    params = robust_variant(blob.load(), regressor, robust)
    _SETUPS[key] = (params, scenario_values(params), *campaign_library(params, regressor))
    while len(_SETUPS) > SETUPS_KEPT:
        _SETUPS.popitem(last=False)
    return _SETUPS[key]


def _ptr(a: np.ndarray, kind=ctypes.c_double):
    assert a.flags.c_contiguous
    return a.ctypes.data_as(ctypes.POINTER(kind))


def run_batch(params, sc: dict, regressor: str, record: bool = False, robust: str | None = None) -> dict:
    """Closed loops of a batch of scenarios; runs in a Dask worker (compiles or reuses the C library).

    params: a ParamsBlob, or a params file's path (its bytes are read now). robust: the robust term
    of eq (20), 'paper' or 'sampled' (None: the file's). With record=True the loop is advanced one
    sample per C call and x1, y_d and v (NaN once diverged) are kept (for plots).

    Per scenario, counted at the sample instants t_k while the loop is live: 'saturated' samples
    (|v| >= PAM_FTC_V_MAX: the generated step's own clamp, only with [actuator] saturate), 'valve_limited'
    samples (a valve voltage u0 +- c_u u at or beyond a limit of [u_l_min, u_l_max], u = rho v + phi at
    t_k; beyond it the plant gets the limited voltage, not what was asked), 'max_u' (largest |u| requested)
    and 'contraction_outside' samples (eps0 +- r x1/l0 outside [0, eps_max]: the muscle model is
    outside its range). 'bound_s' is Theorem 1's bound (23) for the continuous-time law (widened for
    robust 'sampled'), friction included in lambda1 of (14): a reference, not a guarantee for the
    sampled loop.
    """
    blob = params if isinstance(params, ParamsBlob) else ParamsBlob.read(params)
    params, vals, ctl, block_fn = setup(blob, regressor, robust)
    c, ts, g = params.campaign, params.simulation.ts, params.gains
    n, steps, h = len(sc["id"]), round(c.horizon / ts), ts / c.substeps
    k_window = min(int(math.ceil(steps / 2)), steps - 1)     # [T/2, T]: at least the last sample
    gains = ctl.gains_default()
    state = np.zeros((n, 7))
    state[:, :3], state[:, 3:] = params.initial.p_hat, params.initial.g_hat
    x = np.ascontiguousarray(np.stack([sc["x1_0"], sc["x2_0"]], axis=1), dtype=float)
    alive = np.ones(n, dtype=np.int32)
    acc = np.zeros((n, ACC))
    v_max = v_limit(params)
    a_sin, a_sgn = params.disturbance.a_sin * sc["dist_scale"], params.disturbance.a_sgn * sc["dist_scale"]
    dist = np.ascontiguousarray(np.stack([a_sin, a_sgn], axis=1))
    w, amp = sc["omega"], sc["amplitude"]
    block = 1 if record else BLOCK
    traj = {"t": [], "x1": [], "yd": [], "v": []} if record else None
    for k0 in range(0, steps, block):
        kk = np.arange(k0, min(k0 + block, steps))
        t = (kk * ts)[:, None]
        ref = np.ascontiguousarray(np.stack([amp * np.cos(w * t), -amp * w * np.sin(w * t),
                                             -amp * w * w * np.cos(w * t)], axis=1))     # y_d = A cos(omega t)
        stage = ((kk * ts)[:, None] + np.arange(c.substeps)[None, :] * h)[..., None] + np.array([0.0, h / 2, h])
        times = stage.reshape(-1, 1)
        rho = np.ascontiguousarray(rho_of(sc, times, c.rho_min, c.horizon))
        phi = np.ascontiguousarray(phi_of(sc, times, c.phi_max, c.phi_period))
        if record:
            traj["t"].append(k0 * ts), traj["yd"].append(ref[0, 0].copy())
            traj["x1"].append(np.where(alive.astype(bool), x[:, 0], np.nan))     # a diverged loop ends its line
        if block_fn(n, len(kk), c.substeps, ts, k0, k_window, v_max, JUMP, ctypes.byref(gains), _ptr(state), _ptr(x),
                    _ptr(alive, ctypes.c_int), _ptr(acc), _ptr(ref), _ptr(rho), _ptr(phi), _ptr(dist)) < 0:
            raise RuntimeError("pam_ftc_set_gains refused the params file's gains")
        if record:   # acc[:, 6] holds the v this sample gave every scenario still alive
            traj["v"].append(np.where(alive.astype(bool), acc[:, 6], np.nan))
    eta = c.rho_min * vals.omega2
    lam = eq14_lambdas_of(c.phi_max, c.rho_min, a_sin, a_sgn, eta, amp, w, regressor, damping_rate(params))
    # (23) with kappa * width in mu2 (31): the sampled term's width never exceeds robust_width
    widened = dataclasses.replace(g, eps_v=robust_width(params))
    bound = theorem1_s_bound(eta, vals.omega1, widened, lam, (1.0 - c.rho_min) / c.rho_min, regressor)
    ok = alive.astype(bool)
    res = {"id": sc["id"], "rho_profile": np.array(RHO_PROFILES)[sc["rho_kind"]],
           "phi_profile": np.array(PHI_PROFILES)[sc["phi_kind"]], **drawn_columns(sc),
           "limsup_s": acc[:, 2], "bound_s": bound, "outside_bound": ok & (acc[:, 2] > bound),
           "rms_e1": np.sqrt(acc[:, 0] / (steps - k_window)), "max_e1": acc[:, 1], "max_v": acc[:, 3], "diverged": ~ok,
           "robust": np.full(n, params.controller.robust), "chattering": acc[:, 4].astype(np.int64),
           "saturated": acc[:, 5].astype(np.int64), "valve_limited": acc[:, 8].astype(np.int64),
           "max_u": acc[:, 9], "contraction_outside": acc[:, 10].astype(np.int64)}
    if record:
        res["trajectory"] = {k: np.array(v) for k, v in traj.items()}
    return res

