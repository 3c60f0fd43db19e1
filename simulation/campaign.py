"""Fault campaigns: the paper's controller (generated C, compiled once) over many drawn scenarios.

`python -m simulation.campaign` (= make campaign) draws N scenarios from the params file's
[campaign] section (seeded: the same file gives the same scenarios), runs each closed loop —
plant (7) integrated with RK4 between controller samples (ts from the params file), the generated
controller stepping all scenarios of a batch in one C call — on a Dask cluster (a LocalCluster in
this process by default, or --scheduler tcp://HOST:PORT), and reports per scenario lim sup |s|
against that scenario's Theorem 1 bound (23), RMS and max |e1| over [T/2, T], max |v|, divergence,
chattering samples (simulation.metrics.chattering, counted in the C kernel) and saturated samples
(|v| at the generated file's valve limit PAM_FTC_V_MAX). Both robust terms of eq (20) run by default
(--robust): 'paper' against its bound (23), 'sampled' against (23) with kappa (eps_v + eps_w) in
place of kappa eps_v in mu2 (31), the widening's cap. A diverging scenario is a finding in the
results, not a failure of the run.
"""
from __future__ import annotations

import argparse
import csv
import ctypes
import dataclasses
import functools
import hashlib
import io
import json
import math
import os
import re
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp
from tqdm import tqdm

from derivation import cli
from derivation import symbols as S
from derivation.model import eq7_state_space
from derivation.params import DEFAULT_PARAMS, PHI_PROFILES, RHO_PROFILES, SCENARIOS_MAX, ParamsError, load_params
from derivation.report import write_atomic
from derivation.scenario import eq14_lambdas_of, scenario_values, section5_disturbance, theorem1_s_bound

from .metrics import JUMP
from .sil import controller_library, variant

ROOT = Path(__file__).resolve().parent.parent
KERNEL_C = Path(__file__).resolve().parent / "csrc" / "pam_ftc_batch.c"
COLUMNS = ["id", "rho_profile", "phi_profile", "dist_scale", "x1_0", "x2_0", "omega", "amplitude", "limsup_s",
           "bound_s", "outside_bound", "rms_e1", "max_e1", "max_v", "diverged", "robust", "chattering", "saturated"]
ROBUST = ("paper", "sampled")
TABLE_MAX = 25_000_000   # values of the 'piecewise' phi table (N x columns), 200 MB of doubles
WORKERS_MAX = 64
TOOL = "python -m simulation.campaign"


def phi_columns(c) -> int:
    """Columns of the 'piecewise' phi table: one draw per phi_period over [0, horizon], plus one."""
    return int(math.ceil(c.horizon / c.phi_period)) + 1


def check_size(params, n: int) -> None:
    """Refuse a campaign whose 'piecewise' phi table would not fit in memory (before anything runs)."""
    c = params.campaign
    if "piecewise" in c.phi_profiles and n * phi_columns(c) > TABLE_MAX:
        raise ParamsError("campaign.phi_period", c.phi_period,
                          f"the 'piecewise' phi profile needs {n} x {phi_columns(c)} draws (> {TABLE_MAX:.1e}); "
                          "raise phi_period, shorten campaign.horizon or run fewer --scenarios", params.path)


def draw(params, n: int | None = None) -> dict[str, np.ndarray]:
    """N scenarios from [campaign] (uniform on each range, profiles uniform over the lists); seeded.

    One numpy default_rng(seed) stream, drawn in this fixed order (each a vector of N):
    rho_kind, phi_kind, rho_rate, rho_step_time, rho_period, phi_const, phi_table (N x columns,
    row-major; skipped over by advancing the stream when 'piecewise' is not listed), phi_freq,
    phi_phase, dist_scale, x1_0, x2_0, omega, amplitude. New draws go last, so a file whose
    earlier ranges are unchanged keeps its earlier scenarios.
    """
    c = params.campaign
    n = c.scenarios if n is None else n
    rng = np.random.default_rng(c.seed)
    u = lambda lo_hi, size=n: rng.uniform(lo_hi[0], lo_hi[1], size)  # noqa: E731
    rho_kind = np.array([RHO_PROFILES.index(k) for k in c.rho_profiles])[rng.integers(0, len(c.rho_profiles), n)]
    phi_kind = np.array([PHI_PROFILES.index(k) for k in c.phi_profiles])[rng.integers(0, len(c.phi_profiles), n)]
    sc = {"id": np.arange(n), "rho_kind": rho_kind, "phi_kind": phi_kind,
          "rho_rate": u(c.rho_rate),             # exponential: 1/s
          "rho_t": u(c.rho_step_time),           # step: time of the drop to rho_min, s
          "rho_period": u(c.rho_period),         # intermittent: s in each state
          "phi_const": rng.uniform(-c.phi_max, c.phi_max, n)}
    cols = phi_columns(c)
    if "piecewise" in c.phi_profiles:            # piecewise: column floor(t/phi_period) holds over that period
        check_size(params, n)
        sc["phi_table"] = rng.uniform(-c.phi_max, c.phi_max, (n, cols))
    else:   # not used: skip its draws (only doubles follow, which do not see the advance's reset of 32-bit state)
        rng.bit_generator.advance(n * cols)
        sc["phi_table"] = np.zeros((n, 0))
    sc.update(phi_freq=u(c.phi_freq), phi_phase=rng.uniform(0, 2 * math.pi, n),     # slow
              dist_scale=u(c.disturbance_scale), x1_0=u(c.x1_0), x2_0=u(c.x2_0),
              omega=u(c.omega_over_pi) * math.pi, amplitude=u(c.amplitude))
    return sc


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


BLOCK = 250   # samples whose fault values are evaluated in one vectorized call
ACC = 8       # accumulators per scenario of the C kernel (its acc layout)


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


def _slice(sc: dict, idx: slice) -> dict:
    return {k: v[idx] for k, v in sc.items()}


def plant_function(params) -> ca.Function:
    """Plant (7) as an SX Function (x1, x2, u, a_sin, a_sgn) -> x2_dot, from the derivation: eq (7) with
    rho = 1, phi = 0 and v = the applied input u, and Section 5's disturbance with free amplitudes."""
    from codegen.bridge import Translator
    vals = scenario_values(params)
    a_sin, a_sgn = sp.symbols("a_sin a_sgn", real=True)
    expr = eq7_state_space(vals.omega1, vals.omega2, section5_disturbance(a_sin, a_sgn))[1]
    expr = expr.subs({S.rho: 1, S.phi: 0})
    sx = {name: ca.SX.sym(name) for name in ("x1", "x2", "u", "a_sin", "a_sgn")}
    tr = Translator({S.x1: sx["x1"], S.x2: sx["x2"], S.v: sx["u"], a_sin: sx["a_sin"], a_sgn: sx["a_sgn"]})
    return ca.Function("pam_ftc_plant_x2dot", list(sx.values()), [tr(expr)], list(sx), ["x2_dot"])


def campaign_library(params, regressor: str, robust: str | None = None):
    """The generated controller + the generated plant + the C kernel, compiled once per variant
    (regressor, robust term; None keeps the file's robust term)."""
    from codegen.emit import function_source
    src = function_source(plant_function(params), "pam_ftc_plant_x2dot")
    plant_c = ROOT / "build" / "campaign" / "src" / f"plant_{hashlib.sha256(src.encode()).hexdigest()[:16]}.c"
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


def _ptr(a: np.ndarray, kind=ctypes.c_double):
    assert a.flags.c_contiguous
    return a.ctypes.data_as(ctypes.POINTER(kind))


@functools.lru_cache(maxsize=8)
def _setup(params_path: str, regressor: str, robust: str | None):
    """Per process (each Dask worker keeps it across tasks): params, derived values, compiled library."""
    params = robust_variant(load_params(params_path), regressor, robust)
    return (params, scenario_values(params), *campaign_library(params, regressor))


def run_batch(params_path: str, sc: dict, regressor: str, record: bool = False, robust: str | None = None) -> dict:
    """Closed loops of a batch of scenarios; runs in a Dask worker (compiles or reuses the C library).

    robust: the robust term of eq (20), 'paper' or 'sampled' (None: the file's). With record=True the
    loop is advanced one sample per C call and x1, y_d and v (NaN once diverged) are kept (for plots).
    """
    params, vals, ctl, block_fn = _setup(params_path, regressor, robust)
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
    lam = eq14_lambdas_of(c.phi_max, c.rho_min, a_sin, a_sgn, eta, amp, w, regressor)
    # (23) with kappa * width in mu2 (31): the sampled term's width never exceeds robust_width
    widened = dataclasses.replace(g, eps_v=robust_width(params))
    bound = theorem1_s_bound(eta, vals.omega1, widened, lam, (1.0 - c.rho_min) / c.rho_min, regressor)
    ok = alive.astype(bool)
    res = {"id": sc["id"], "rho_profile": np.array(RHO_PROFILES)[sc["rho_kind"]],
           "phi_profile": np.array(PHI_PROFILES)[sc["phi_kind"]], "dist_scale": sc["dist_scale"],
           "x1_0": sc["x1_0"], "x2_0": sc["x2_0"], "omega": w, "amplitude": amp, "limsup_s": acc[:, 2],
           "bound_s": bound, "outside_bound": ok & (acc[:, 2] > bound),
           "rms_e1": np.sqrt(acc[:, 0] / (steps - k_window)), "max_e1": acc[:, 1], "max_v": acc[:, 3], "diverged": ~ok,
           "robust": np.full(n, params.controller.robust), "chattering": acc[:, 4].astype(np.int64),
           "saturated": acc[:, 5].astype(np.int64)}
    if record:
        res["trajectory"] = {k: np.array(v) for k, v in traj.items()}
    return res


def run_campaign(params_path: Path, regressor: str, n: int | None = None, workers: int | None = None,
                 scheduler: str | None = None, batch: int | None = None, progress: bool = True,
                 robust: str | None = None) -> dict:
    """Draw, batch, run on Dask, gather; returns the column arrays sorted by scenario id.
    robust: the robust term of eq (20) (None: the file's)."""
    from dask.distributed import Client, LocalCluster, as_completed
    params = load_params(params_path)
    check_size(params, params.campaign.scenarios if n is None else n)
    sc = draw(params, n)
    n = len(sc["id"])
    robust = robust or params.controller.robust
    campaign_library(params, regressor, robust)  # compile once, here, before the workers start
    workers = workers or os.cpu_count() or 1
    batch = batch or max(1, math.ceil(n / (2 * workers)))
    chunks = [_slice(sc, slice(i, i + batch)) for i in range(0, n, batch)]
    cluster = None if scheduler else LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                  dashboard_address=None, host="127.0.0.1")
    try:
        with Client(scheduler or cluster) as client:
            futures = [client.submit(run_batch, str(params_path), ch, regressor, False, robust, pure=False)
                       for ch in chunks]
            parts = []
            with tqdm(total=len(futures), desc=f"campaign ({regressor} regressor, {robust} robust term)", unit="batch",
                      disable=not progress) as bar:
                for fut in as_completed(futures):
                    parts.append(fut.result())
                    bar.update()
    finally:
        if cluster is not None:
            cluster.close()
    merged = {k: np.concatenate([p[k] for p in parts]) for k in COLUMNS}
    order = np.argsort(merged["id"], kind="stable")
    return {k: v[order] for k, v in merged.items()}


def csv_text(cols: dict) -> str:
    fh = io.StringIO(newline="")
    wr = csv.writer(fh)
    wr.writerow(COLUMNS)
    for i in range(len(cols["id"])):
        wr.writerow([_cell(cols[k][i]) for k in COLUMNS])
    return fh.getvalue()


def _cell(x):
    if isinstance(x, (bool, np.bool_)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return repr(float(x))
    return x.item() if hasattr(x, "item") else x


def _stat(fn, x: np.ndarray):
    """fn(x) as a float, or None when x is empty or the value is not finite (never NaN in JSON)."""
    if not len(x):
        return None
    v = float(fn(x))
    return v if math.isfinite(v) else None


def summarize(cols: dict, seconds: float, regressor: str | None = None, robust: str | None = None) -> dict:
    """One row of the summary (a regressor and a robust term): counts over all scenarios (chattering and
    saturated: at least one such sample before the end or divergence), statistics over the live ones;
    None where no live scenario gives a value."""
    n, alive = int(len(cols["id"])), ~cols["diverged"].astype(bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = cols["limsup_s"][alive] / cols["bound_s"][alive]
    return {"regressor": regressor, "robust": robust,
            "scenarios": n, "seconds": seconds, "scenarios_per_s": n / seconds if seconds > 0 else None,
            "chattering_scenarios": int(np.count_nonzero(cols["chattering"] >= 1)),
            "saturated_scenarios": int(np.count_nonzero(cols["saturated"] >= 1)),
            "diverged": int(cols["diverged"].sum()), "outside_bound": int(cols["outside_bound"].sum()),
            "worst_ratio_limsup_to_bound": _stat(np.max, ratio),
            "rms_e1_median": _stat(np.median, cols["rms_e1"][alive]),
            "max_e1_p99": _stat(lambda x: np.percentile(x, 99), cols["max_e1"][alive]),
            "max_v_max": _stat(np.max, cols["max_v"][alive])}


def _fmt(x, spec: str) -> str:
    return "n/a" if x is None else format(x, spec)


def summary_md(rows: list[dict], name: str, v_max: float = math.inf) -> str:
    """The table of the rows (one per regressor and robust term) and, for each regressor run with both
    robust terms, one line comparing them. v_max: the valve limit counted as saturation (inf: none)."""
    sat = (f"|v| >= PAM_FTC_V_MAX = {v_max:.6g} V" if math.isfinite(v_max)
           else "not counted, [actuator] saturate = false")
    lines = [f"Fault campaign of {name}: lim sup |s| against each scenario's Theorem 1 bound (23); for the "
             "'sampled' robust term, (23) with kappa (eps_v + eps_w) in place of kappa eps_v in mu2 (31). "
             f"Chattering: v reverses sign on two consecutive samples with jumps > {JUMP:g} V; saturated: {sat}. "
             "Chattering and saturated scenarios have at least one such sample.", "",
             "| regressor | robust | scenarios | s/run | scenarios/s | chattering | saturated | diverged "
             "| outside (23) | worst lim sup s/bound | median RMS e1 [rad] | p99 max e1 [rad] | max v [V] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in rows:
        lines.append(f"| {s['regressor']} | {s['robust']} | {s['scenarios']} | {_fmt(s['seconds'], '.1f')} "
                     f"| {_fmt(s['scenarios_per_s'], '.0f')} | {s['chattering_scenarios']} "
                     f"| {s['saturated_scenarios']} | {s['diverged']} | {s['outside_bound']} "
                     f"| {_fmt(s['worst_ratio_limsup_to_bound'], '.3g')} "
                     f"| {_fmt(s['rms_e1_median'], '.3g')} | {_fmt(s['max_e1_p99'], '.3g')} "
                     f"| {_fmt(s['max_v_max'], '.3g')} |")
    compared = []
    for reg in dict.fromkeys(s["regressor"] for s in rows):
        by = {s["robust"]: s for s in rows if s["regressor"] == reg}
        if set(ROBUST) <= set(by):
            p, q = by["paper"], by["sampled"]
            compared.append(f"- {reg} regressor, sampled: {q['chattering_scenarios']} chattering scenarios against "
                            f"{p['chattering_scenarios']} (paper), {q['outside_bound']} outside the bound against "
                            f"{p['outside_bound']}, {q['diverged']} diverged against {p['diverged']}.")
    if compared:
        lines += ["", "Both robust terms on the same scenarios:", *compared]
    return "\n".join(lines) + "\n"


def label(key: tuple[str, str]) -> str:
    """A results key (regressor, robust) as the figures write it."""
    return f"{key[0]} regressor, {key[1]} robust term"


def trajectories(params_path: Path, results: dict, worst_k: int = 5) -> dict:
    """The worst_k live scenarios by max |e1| of each (regressor, robust) key of results (the first ones
    if all diverge), recorded: {key: (title, ids, trajectory)}."""
    params, out = load_params(params_path), {}
    for key, cols in results.items():
        live = np.nonzero(~cols["diverged"])[0]
        if len(live):
            worst = live[np.argsort(cols["max_e1"][live], kind="stable")[-worst_k:]]
            title = f"{len(worst)} worst scenarios by max |e1| ({label(key)})"
        else:
            worst = np.arange(min(worst_k, len(cols["id"])))
            title = f"{len(worst)} of {len(cols['id'])} scenarios, all diverged ({label(key)})"
        sc = _slice(draw(params, len(cols["id"])), worst)
        tr = run_batch(str(params_path), sc, key[0], record=True, robust=key[1])["trajectory"]
        out[key] = (title, cols["id"][worst], tr)
    return out


def _png(fig) -> bytes:
    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def plots(results: dict, traj: dict, name: str) -> dict[str, bytes]:
    """The figures as PNG bytes by file name (rendered in memory; write_all puts them in place)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figs = {}
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for key, cols in results.items():
        ok = ~cols["diverged"]
        ax.hist(cols["max_e1"][ok], bins=60, alpha=0.5, label=f"{label(key)} ({int(ok.sum())} not diverged)")
    ax.set(xlabel="max |e1| over [T/2, T] [rad]", ylabel="scenarios", title=f"Final tracking error, campaign of {name}")
    ax.legend(fontsize=8)
    figs["hist_final_error.png"] = _png(fig)
    fig, axes = plt.subplots(len(traj), 1, figsize=(7, 3.2 * len(traj)), squeeze=False)
    for ax, (title, ids, tr) in zip(axes[:, 0], traj.values()):
        for i, sid in enumerate(ids):
            ax.plot(tr["t"], tr["x1"][:, i] - tr["yd"][:, i], lw=0.8, label=f"scenario {int(sid)}")
        ax.set(xlabel="time t [s]", ylabel="e1 [rad]", title=title)
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    figs["worst_trajectories.png"] = _png(fig)
    return figs


def write_all(out: Path, texts: dict[str, str], figures: dict[str, bytes]) -> None:
    """Every output in one step, after everything is computed (write_atomic: all staged, then renamed)."""
    write_atomic({out / name: data for name, data in {**figures, **texts}.items()})


class _Parser(argparse.ArgumentParser):
    def error(self, message):   # one line and exit 2 (through cli.guarded), not usage + message
        raise cli.UsageError(message)


SCHEDULER = re.compile(r"(?:tcp://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?):([0-9]{1,5})")


def check_options(args) -> None:
    """Refuse out-of-range numbers and a malformed scheduler address (syntax only)."""
    for opt, v, lo, hi in (("--scenarios", args.scenarios, 1, SCENARIOS_MAX),
                           ("--workers", args.workers, 1, WORKERS_MAX), ("--batch", args.batch, 1, None)):
        if v is not None and (v < lo or hi is not None and v > hi):
            raise cli.UsageError(f"{opt} = {v}: must be >= {lo}" + (f" and <= {hi}" if hi is not None else ""))
    if args.scheduler is not None:
        m = SCHEDULER.fullmatch(args.scheduler)
        if not m or not 1 <= int(m.group(2)) <= 65535:
            raise cli.UsageError(f"--scheduler = {args.scheduler[:80]!r}: not an address tcp://HOST:PORT or HOST:PORT")


EPILOG = ("exit status: 0 done (diverging scenarios and scenarios outside the bound are findings in the results); "
          "1 failure; 2 bad params file or option (nothing written); 130 interrupted.")


def main(argv: list[str] | None = None) -> int:
    ap = _Parser(prog=TOOL, description=__doc__.split("\n\n")[0], epilog=EPILOG)
    ap.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params TOML file (default: %(default)s)")
    ap.add_argument("--scenarios", type=int, default=None, help="number of scenarios (default: [campaign] scenarios)")
    ap.add_argument("--regressor", choices=["paper", "reference", "both"], default="both")
    ap.add_argument("--robust", choices=[*ROBUST, "both"], default="both",
                    help="robust term of eq (20): the paper's, the sampled-safe widening, or both (default)")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: CPU count)")
    ap.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler, tcp://HOST:PORT")
    ap.add_argument("--batch", type=int, default=None, help="scenarios per task (default: N/(2 workers))")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default: build/campaign for params/paper.toml, "
                         "build/<stem>/campaign for any other file)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    check_options(args)
    params = cli.load_checked(args.params)
    out = cli.check_out(args.out if args.out is not None else cli.default_out(params, ROOT / "build" / "campaign",
                                                                              "campaign"))
    n = params.campaign.scenarios if args.scenarios is None else args.scenarios
    check_size(params, n)
    regs = ["reference", "paper"] if args.regressor == "both" else [args.regressor]
    robs = list(ROBUST) if args.robust == "both" else [args.robust]
    results, timed = {}, {}
    for rob in robs:
        for reg in regs:
            t0 = time.perf_counter()
            results[reg, rob] = run_campaign(args.params, reg, n, args.workers, args.scheduler, args.batch,
                                             not args.quiet, rob)
            timed[reg, rob] = time.perf_counter() - t0
    rows = [summarize(results[reg, rob], timed[reg, rob], reg, rob) for reg in regs for rob in robs]
    results = {(reg, rob): results[reg, rob] for reg in regs for rob in robs}
    traj = None if args.no_plots else trajectories(args.params, results)
    v_max = v_limit(params)
    md = summary_md(rows, params.scenario.name, v_max)
    figs = {} if traj is None else plots(results, traj, params.scenario.name)
    name = (lambda reg, rob: f"results_{reg}_{rob}.csv") if len(robs) > 1 else (lambda reg, rob: f"results_{reg}.csv")
    texts = {name(*key): csv_text(cols) for key, cols in results.items()}
    texts["summary.json"] = json.dumps({"params": Path(params.path).name, "scenario": params.scenario.name,
                                        "jump_v": JUMP, "v_max": v_max if math.isfinite(v_max) else None,
                                        "rows": rows, "figures": list(figs)}, indent=2, allow_nan=False) + "\n"
    texts["summary.md"] = md
    write_all(out, texts, figs)
    print(md)
    print(f"wrote {out}/results_*.csv, summary.json, summary.md" + (" and figures" if figs else ""))
    return 0


def run(argv: list[str] | None = None) -> int:
    return cli.guarded(TOOL, main, argv)


if __name__ == "__main__":
    # run from the importable module, so that Dask pickles simulation.campaign.run_batch, not __main__'s
    from simulation.campaign import run as _run
    sys.exit(_run())
