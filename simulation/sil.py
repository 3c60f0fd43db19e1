"""Software-in-the-loop: the generated C controller sampled every ts, the plant integrated between.

``run_sil`` runs any params file with either build (double or single), either plant (linear (7)
or nonlinear (1)-(4)), either regressor and either discretization: a variant that differs from
the committed generated/ tree is generated under build/sil/ first (cached by content), or under
the ``cache`` folder a caller names (the simulation CLI names one inside an explicit --out).
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from codegen.emit import render_tree, tree_digest, write_tree
from codegen.functions import plant_rhs, plant_sample_step, valve_function
from codegen.loader import STATUS, CController
from derivation.params import Params

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build" / "sil"
FOLDER = {"double": "c", "single": "c_f32"}


def variant(params: Params, regressor: str | None = None, discretization: str | None = None) -> Params:
    """The params with the controller variant replaced (None keeps the file's choice)."""
    c = params.controller
    return dataclasses.replace(params, controller=dataclasses.replace(
        c, regressor=regressor or c.regressor, discretization=discretization or c.discretization))


def controller_library(params: Params, precision: str = "double", cflags: tuple[str, ...] = (),
                       extra_sources: tuple[Path, ...] = (), cache: Path | None = None) -> CController:
    """Generate (if needed) and compile the C controller of exactly this params' variant.

    ``cflags`` are added to the loader's compile flags (e.g. sanitizers); sources and the compiled
    library go under ``cache`` (default build/sil), keyed by the generated text's digest."""
    root = cache if cache is not None else BUILD
    files = render_tree(params)
    folder = root / tree_digest(files)[:16]
    if not (folder / FOLDER[precision] / "pam_ftc.c").exists():
        write_tree(files, folder)
    return CController(folder / FOLDER[precision], build_dir=root / "lib", extra_flags=cflags,
                       extra_sources=extra_sources)


def reference(params: Params, t: float) -> tuple[float, float, float]:
    """Section 5's y_d = A cos(omega t) and its first two derivatives."""
    A, w = params.reference.amplitude, params.reference.omega
    return A * math.cos(w * t), -A * w * math.sin(w * t), -A * w * w * math.cos(w * t)


def run_sil(params: Params, precision: str = "double", plant: str = "linear", regressor: str | None = None,
            discretization: str | None = None, horizon: float | None = None, substeps: int = 4,
            cflags: tuple[str, ...] = (), cache: Path | None = None) -> dict:
    """The sampled-data closed loop with the generated C in it.

    At t_k = k*ts: the C step reads x(t_k) and the reference at t_k, returns v_k (recorded with s_k
    and the estimates it used), and v_k is held while `substeps` RK4 steps carry the plant to t_k + ts.

    A loop that diverges is a finding, not an error: when the step refuses a sample (a status other
    than PAM_FTC_OK, e.g. PAM_FTC_ERR_RANGE when v overflows) or the plant state stops being finite,
    the run stops there. The arrays then hold the samples before t_stop, ``x_final`` the state at
    t_stop and ``stopped`` = {"t": t_stop, "reason": ...}; ``stopped`` is None for a complete run.
    ``u``, ``u_l1``, ``u_l2``: what the valves received and gave at each sample (valve_records).
    """
    params = variant(params, regressor, discretization)
    ctl = controller_library(params, precision, cflags, cache=cache)
    ts = params.simulation.ts
    n = round((horizon if horizon is not None else params.simulation.horizon) / ts)
    step_plant = plant_sample_step(plant_rhs(params, plant), ts, substeps)
    gains = ctl.gains_default()
    rc, state = ctl.init(gains)
    if rc != 0:
        raise RuntimeError(f"pam_ftc_init returned {STATUS[rc]}")
    out = {k: np.empty(n) for k in ("t", "x1", "x2", "v", "s")}
    out["p_hat"], out["g_hat"] = np.empty((n, 3)), np.empty((n, 4))
    x = np.array([params.initial.x1, params.initial.x2])
    inp = ctl.Input()
    stopped = None
    for k in range(n):
        t = k * ts
        inp.x1, inp.x2 = x[0], x[1]
        inp.yd, inp.yd_dot, inp.yd_ddot = reference(params, t)
        out["p_hat"][k], out["g_hat"][k] = state.p_hat[:], state.g_hat[:]
        rc, o = ctl.step(state, inp)
        if rc != 0:
            stopped = {"t": t, "reason": f"pam_ftc_step returned {STATUS.get(rc, rc)}"}
            break
        out["t"][k], out["x1"][k], out["x2"][k], out["v"][k], out["s"][k] = t, x[0], x[1], o.v, o.s
        x = np.asarray(step_plant(t, x, o.v), dtype=float).ravel()
        if not (math.isfinite(x[0]) and math.isfinite(x[1])):
            k += 1
            stopped = {"t": k * ts, "reason": "plant state not finite"}
            break
    if stopped is not None:
        out = {key: val[:k] for key, val in out.items()}
    out.update(valve_records(params, out["t"], out["v"]))
    out["x_final"], out["stopped"] = x, stopped
    return out


def valve_records(params: Params, t: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
    """At each sample t_k: the command the valves receive u = rho v + phi (6) and their limited
    voltages u_l1, u_l2 (2)-(3), from the derivation's chain (codegen.functions.valve_function)."""
    if not len(t):
        return {"u": np.empty(0), "u_l1": np.empty(0), "u_l2": np.empty(0)}
    f = valve_function(params).map(len(t))
    u, u1, u2 = (np.asarray(a, dtype=float).ravel() for a in f(np.asarray(t)[None], np.asarray(v)[None]))
    return {"u": u, "u_l1": u1, "u_l2": u2}
