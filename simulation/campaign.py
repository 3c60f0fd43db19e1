"""Fault campaigns: the paper's controller (generated C, compiled once) over thousands of scenarios.

`python -m simulation.campaign` (= make campaign) draws N scenarios from the params file's
[campaign] section (seeded: the same file gives the same scenarios), runs each closed loop —
plant (7) integrated with RK4 between 1 kHz samples, the generated controller stepping all
scenarios of a batch in one C call — on a Dask cluster (a LocalCluster in this process by
default, or --scheduler tcp://HOST:PORT), and reports per scenario lim sup |s| against that
scenario's Theorem 1 bound (23), RMS and max |e1| over [T/2, T], max |v| and divergence.
"""
from __future__ import annotations

import argparse
import csv
import ctypes
import functools
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp
from tqdm import tqdm

from derivation import symbols as S
from derivation.model import eq7_state_space
from derivation.params import DEFAULT_PARAMS, PHI_PROFILES, RHO_PROFILES, ParamsError, load_params
from derivation.report import write_atomic
from derivation.scenario import eq14_lambdas_of, scenario_values, section5_disturbance, theorem1_s_bound

from .sil import controller_library, variant

ROOT = Path(__file__).resolve().parent.parent
KERNEL_C = Path(__file__).resolve().parent / "csrc" / "pam_ftc_batch.c"
COLUMNS = ["id", "rho_profile", "phi_profile", "dist_scale", "x1_0", "x2_0", "omega", "limsup_s", "bound_s",
           "outside_bound", "rms_e1", "max_e1", "max_v", "diverged"]


def draw(params, n: int | None = None) -> dict[str, np.ndarray]:
    """N scenarios from [campaign] (uniform on each range, profiles uniform over the lists); seeded."""
    c = params.campaign
    n = n or c.scenarios
    rng = np.random.default_rng(c.seed)
    u = lambda lo_hi, size=n: rng.uniform(lo_hi[0], lo_hi[1], size)  # noqa: E731
    rho_kind = np.array([RHO_PROFILES.index(k) for k in c.rho_profiles])[rng.integers(0, len(c.rho_profiles), n)]
    phi_kind = np.array([PHI_PROFILES.index(k) for k in c.phi_profiles])[rng.integers(0, len(c.phi_profiles), n)]
    return {
        "id": np.arange(n), "rho_kind": rho_kind, "phi_kind": phi_kind,
        "rho_rate": rng.uniform(0.1, 2.0, n),                 # exponential: 1/s
        "rho_t": rng.uniform(0.0, c.horizon, n),              # step: time of the fault, s
        "rho_period": rng.uniform(0.5, 5.0, n),               # intermittent: s
        "phi_const": rng.uniform(-c.phi_max, c.phi_max, n),
        "phi_table": rng.uniform(-c.phi_max, c.phi_max, (n, int(math.ceil(c.horizon)) + 1)),   # piecewise, per s
        "phi_freq": rng.uniform(0.02, 0.2, n), "phi_phase": rng.uniform(0, 2 * math.pi, n),     # slow
        "dist_scale": u(c.disturbance_scale), "x1_0": u(c.x1_0), "x2_0": u(c.x2_0),
        "omega": u(c.omega_over_pi) * math.pi,
    }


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


def phi_of(sc: dict, t: np.ndarray, phi_max: float) -> np.ndarray:
    """Each scenario's additive fault at the times t (shape (T, 1)), |phi| <= phi_max: (T, n)."""
    out = np.empty((t.shape[0], len(sc["phi_kind"])))
    for kind, name in enumerate(PHI_PROFILES):
        i = np.nonzero(sc["phi_kind"] == kind)[0]
        if not len(i):
            continue
        if name == "constant":
            out[:, i] = sc["phi_const"][i]
        elif name == "piecewise":
            cols = np.minimum(t[:, 0].astype(int), sc["phi_table"].shape[1] - 1)
            out[:, i] = sc["phi_table"][i][:, cols].T
        else:  # slow
            out[:, i] = phi_max * np.sin(2 * math.pi * sc["phi_freq"][i] * t + sc["phi_phase"][i])
    return out


BLOCK = 250   # samples whose fault values are evaluated in one vectorized call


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


def campaign_library(params, regressor: str):
    """The generated controller + the generated plant + the C kernel, compiled once per variant."""
    from codegen.emit import function_source
    src = function_source(plant_function(params), "pam_ftc_plant_x2dot")
    plant_c = ROOT / "build" / "campaign" / "src" / f"plant_{hashlib.sha256(src.encode()).hexdigest()[:16]}.c"
    if not plant_c.exists():
        plant_c.parent.mkdir(parents=True, exist_ok=True)
        tmp = plant_c.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(src)
        os.replace(tmp, plant_c)
    ctl = controller_library(variant(params, regressor), "double", extra_sources=(KERNEL_C, plant_c))
    fn = ctl.lib.pam_ftc_sim_block
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    sz = ctypes.c_size_t
    fn.argtypes = [sz, sz, sz, ctypes.c_double, sz, sz, ctypes.POINTER(ctl.Gains), dp, dp, ip, dp, dp, dp, dp, dp]
    fn.restype = ctypes.c_int
    return ctl, fn


def _ptr(a: np.ndarray, kind=ctypes.c_double):
    assert a.flags.c_contiguous
    return a.ctypes.data_as(ctypes.POINTER(kind))


@functools.lru_cache(maxsize=8)
def _setup(params_path: str, regressor: str):
    """Per process (each Dask worker keeps it across tasks): params, derived values, compiled library."""
    params = variant(load_params(params_path), regressor)
    return (params, scenario_values(params), *campaign_library(params, regressor))


def run_batch(params_path: str, sc: dict, regressor: str, record: bool = False) -> dict:
    """Closed loops of a batch of scenarios; runs in a Dask worker (compiles or reuses the C library).

    With record=True the loop is advanced one sample per C call and x1, y_d, v are kept (for plots).
    """
    params, vals, ctl, block_fn = _setup(params_path, regressor)
    c, ts, g = params.campaign, params.simulation.ts, params.gains
    n, steps, h = len(sc["id"]), round(c.horizon / ts), ts / c.substeps
    k_window = int(math.ceil(steps / 2))
    gains = ctl.gains_default()
    state = np.zeros((n, 7))
    state[:, :3], state[:, 3:] = params.initial.p_hat, params.initial.g_hat
    x = np.ascontiguousarray(np.stack([sc["x1_0"], sc["x2_0"]], axis=1), dtype=float)
    alive = np.ones(n, dtype=np.int32)
    acc = np.zeros((n, 4))
    a_sin, a_sgn = params.disturbance.a_sin * sc["dist_scale"], params.disturbance.a_sgn * sc["dist_scale"]
    dist = np.ascontiguousarray(np.stack([a_sin, a_sgn], axis=1))
    w = sc["omega"]
    block = 1 if record else BLOCK
    traj = {"t": [], "x1": [], "yd": []} if record else None
    for k0 in range(0, steps, block):
        kk = np.arange(k0, min(k0 + block, steps))
        t = (kk * ts)[:, None]
        ref = np.ascontiguousarray(np.stack([np.cos(w * t), -w * np.sin(w * t), -w * w * np.cos(w * t)], axis=1))
        stage = ((kk * ts)[:, None] + np.arange(c.substeps)[None, :] * h)[..., None] + np.array([0.0, h / 2, h])
        times = stage.reshape(-1, 1)
        rho = np.ascontiguousarray(rho_of(sc, times, c.rho_min, c.horizon))
        phi = np.ascontiguousarray(phi_of(sc, times, c.phi_max))
        if record:
            traj["t"].append(k0 * ts), traj["x1"].append(x[:, 0].copy()), traj["yd"].append(ref[0, 0].copy())
        block_fn(n, len(kk), c.substeps, ts, k0, k_window, ctypes.byref(gains), _ptr(state), _ptr(x),
                 _ptr(alive, ctypes.c_int), _ptr(acc), _ptr(ref), _ptr(rho), _ptr(phi), _ptr(dist))
    eta = c.rho_min * vals.omega2
    lam = eq14_lambdas_of(c.phi_max, c.rho_min, a_sin, a_sgn, eta, 1.0, w, regressor)
    bound = theorem1_s_bound(eta, vals.omega1, g, lam, (1.0 - c.rho_min) / c.rho_min, regressor)
    ok = alive.astype(bool)
    res = {"id": sc["id"], "rho_profile": np.array(RHO_PROFILES)[sc["rho_kind"]],
           "phi_profile": np.array(PHI_PROFILES)[sc["phi_kind"]], "dist_scale": sc["dist_scale"],
           "x1_0": sc["x1_0"], "x2_0": sc["x2_0"], "omega": w, "limsup_s": acc[:, 2], "bound_s": bound,
           "outside_bound": ok & (acc[:, 2] > bound), "rms_e1": np.sqrt(acc[:, 0] / (steps - k_window)),
           "max_e1": acc[:, 1], "max_v": acc[:, 3], "diverged": ~ok}
    if record:
        res["trajectory"] = {k: np.array(v) for k, v in traj.items()}
    return res


def run_campaign(params_path: Path, regressor: str, n: int | None = None, workers: int | None = None,
                 scheduler: str | None = None, batch: int | None = None, progress: bool = True) -> dict:
    """Draw, batch, run on Dask, gather; returns the column arrays sorted by scenario id."""
    from dask.distributed import Client, LocalCluster, as_completed
    params = load_params(params_path)
    sc = draw(params, n)
    n = len(sc["id"])
    campaign_library(params, regressor)          # compile once, here, before the workers start
    workers = workers or os.cpu_count() or 1
    batch = batch or max(1, math.ceil(n / (2 * workers)))
    chunks = [_slice(sc, slice(i, i + batch)) for i in range(0, n, batch)]
    cluster = None if scheduler else LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                  dashboard_address=None, host="127.0.0.1")
    with Client(scheduler or cluster) as client:
        futures = [client.submit(run_batch, str(params_path), ch, regressor, pure=False) for ch in chunks]
        parts = []
        with tqdm(total=len(futures), desc=f"campaign ({regressor} regressor)", unit="batch",
                  disable=not progress) as bar:
            for fut in as_completed(futures):
                parts.append(fut.result())
                bar.update()
    if cluster is not None:
        cluster.close()
    merged = {k: np.concatenate([p[k] for p in parts]) for k in COLUMNS}
    order = np.argsort(merged["id"], kind="stable")
    return {k: v[order] for k, v in merged.items()}


def write_csv(path: Path, cols: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(COLUMNS)
        for i in range(len(cols["id"])):
            wr.writerow([_cell(cols[k][i]) for k in COLUMNS])


def _cell(x):
    if isinstance(x, (bool, np.bool_)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return repr(float(x))
    return x.item() if hasattr(x, "item") else x


def summarize(cols: dict, seconds: float) -> dict:
    alive = ~cols["diverged"]
    return {"scenarios": int(len(cols["id"])), "seconds": seconds, "scenarios_per_s": len(cols["id"]) / seconds,
            "diverged": int(cols["diverged"].sum()), "outside_bound": int(cols["outside_bound"].sum()),
            "worst_ratio_limsup_to_bound": float(np.max(cols["limsup_s"][alive] / cols["bound_s"][alive]))
            if alive.any() else None,
            "rms_e1_median": float(np.median(cols["rms_e1"][alive])) if alive.any() else None,
            "max_e1_p99": float(np.percentile(cols["max_e1"][alive], 99)) if alive.any() else None,
            "max_v_max": float(np.max(cols["max_v"][alive])) if alive.any() else None}


def plots(out: Path, results: dict, params_path: Path, worst_k: int = 5) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    paths = []
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for reg, cols in results.items():
        ok = ~cols["diverged"]
        ax.hist(cols["max_e1"][ok], bins=60, alpha=0.6, label=f"{reg} regressor")
    ax.set(xlabel="max |e1| over [T/2, T] [rad]", ylabel="scenarios", title="Final tracking error across the campaign")
    ax.legend(fontsize=8)
    p = out / "hist_final_error.png"
    fig.savefig(p, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    paths.append(p)
    fig, axes = plt.subplots(len(results), 1, figsize=(7, 3.2 * len(results)), squeeze=False)
    for ax, (reg, cols) in zip(axes[:, 0], results.items()):
        worst = np.argsort(cols["max_e1"])[-worst_k:]
        params = load_params(params_path)
        sc = _slice(draw(params, len(cols["id"])), worst)
        tr = run_batch(str(params_path), sc, reg, record=True)["trajectory"]
        for i in range(len(worst)):
            ax.plot(tr["t"], tr["x1"][:, i] - tr["yd"][:, i], lw=0.8, label=f"scenario {int(cols['id'][worst[i]])}")
        ax.set(xlabel="time t [s]", ylabel="e1 [rad]", title=f"{worst_k} worst scenarios by max |e1| ({reg} regressor)")
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    p = out / "worst_trajectories.png"
    fig.savefig(p, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    paths.append(p)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m simulation.campaign", description=__doc__.split("\n\n")[0])
    ap.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params TOML file (default: %(default)s)")
    ap.add_argument("--scenarios", type=int, default=None, help="number of scenarios (default: [campaign] scenarios)")
    ap.add_argument("--regressor", choices=["paper", "reference", "both"], default="both")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: CPU count)")
    ap.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler, tcp://HOST:PORT")
    ap.add_argument("--batch", type=int, default=None, help="scenarios per task (default: N/(2 workers))")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "campaign", help="output folder (default: %(default)s)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    if args.scenarios is not None and args.scenarios < 1 or args.workers is not None and args.workers < 1:
        ap.error("--scenarios and --workers must be >= 1")
    try:
        load_params(args.params)
    except ParamsError as exc:
        print(f"error: {exc}; nothing written", file=sys.stderr)
        return 2
    regs = ["reference", "paper"] if args.regressor == "both" else [args.regressor]
    results, summary = {}, {}
    for reg in regs:
        t0 = time.perf_counter()
        results[reg] = run_campaign(args.params, reg, args.scenarios, args.workers, args.scheduler, args.batch,
                                    not args.quiet)
        summary[reg] = summarize(results[reg], time.perf_counter() - t0)
        write_csv(args.out / f"results_{reg}.csv", results[reg])
    lines = ["| regressor | scenarios | s/run | scenarios/s | diverged | outside (23) | worst lim sup s/bound "
             "| median RMS e1 [rad] | p99 max e1 [rad] | max v [V] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for reg, s in summary.items():
        lines.append(f"| {reg} | {s['scenarios']} | {s['seconds']:.1f} | {s['scenarios_per_s']:.0f} | {s['diverged']} | "
                     f"{s['outside_bound']} | {s['worst_ratio_limsup_to_bound']:.3g} | {s['rms_e1_median']:.3g} | "
                     f"{s['max_e1_p99']:.3g} | {s['max_v_max']:.3g} |")
    md = "\n".join(lines) + "\n"
    figs = [] if args.no_plots else plots(args.out, results, args.params)
    write_atomic({args.out / "summary.json": json.dumps({"regressors": summary, "figures": [p.name for p in figs]},
                                                       indent=2) + "\n", args.out / "summary.md": md})
    print(md)
    print(f"wrote {args.out}/results_*.csv, summary.json, summary.md" + (" and figures" if figs else ""))
    return 0


if __name__ == "__main__":
    # run from the importable module, so that Dask pickles simulation.campaign.run_batch, not __main__'s
    from simulation.campaign import main as _main
    sys.exit(_main())
