"""Section 2: the params file's closed loop, run and timed six ways, with their agreement."""
from __future__ import annotations

import contextlib
import re
import time
from pathlib import Path

import numpy as np

from .base import BENCH, Trees, _stats, _stopped, law, law_label, load_oracle, log, rate
from .compile import _run, compile_exe


def _timed(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, times


def _plant_c(params, folder: Path, substeps: int) -> None:
    """CasADi C of the SIL's plant step (ZOH, `substeps` RK4 steps), as function bench_plant."""
    import casadi as ca
    from codegen.functions import plant_rhs, plant_sample_step
    f = plant_sample_step(plant_rhs(params, "linear"), params.simulation.ts, substeps)
    t, x, v = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("v")
    g = ca.Function("bench_plant", [t, x, v], [f(t, x, v)], ["t", "x", "v"], ["x_next"])
    folder.mkdir(parents=True, exist_ok=True)
    with contextlib.chdir(folder):
        g.generate("bench_plant.c", {"with_header": True})


def _sil_c(params, work: Path, trees: Trees, substeps: int, n: int, repeats: int) -> tuple[np.ndarray, list[float]]:
    folder = work / f"plant{substeps}"
    _plant_c(params, folder, substeps)
    exe = compile_exe(f"sil_loop_{substeps}", [(BENCH / "sil_loop.c", (trees.double, folder), ()),
                                               (folder / "bench_plant.c", (folder,), ()),
                                               (trees.double / "pam_ftc.c", (trees.double,), ())], work)
    traj = work / f"sil_c_{substeps}.out"
    p = _run([exe, n, repr(params.simulation.ts), repr(params.reference.amplitude), repr(params.reference.omega),
              repr(params.initial.x1), repr(params.initial.x2), repeats, traj])
    secs = [float(x) for x in re.search(r"^seconds (.*)$", p.stdout, re.M).group(1).split()]
    return np.fromfile(traj, dtype="<f8").reshape(-1, 3), secs


def bench_closed_loop(params, work: Path, horizon: float, repeats: int, trees: Trees) -> dict:
    """The closed loop of the params file over ``horizon`` at its rate 1/ts, six ways. A loop that
    diverges is a finding: every run is cut to the samples the SIL run completed, and a SciPy run
    that fails is reported as failed."""
    import casadi as ca
    from scipy.integrate import solve_ivp
    from codegen.functions import closed_loop_rhs, rk4_step
    from simulation.continuous import run_continuous
    from simulation.sil import run_sil
    t_start = time.perf_counter()
    ts = params.simulation.ts
    hz = rate(ts)
    planned = round(horizon / ts)
    runs = {}

    log(f"closed loop, {horizon:g} s at {hz}: SIL (generated C, Python loop) ...")
    sil, t_sil = _timed(lambda: run_sil(params, "double", horizon=horizon), repeats)
    n = min(len(sil["x1"]), planned)
    stopped = _stopped(sil)
    if n == 0:
        return {"horizon": horizon, "ts": ts, "rate": hz, "planned_steps": planned, "steps": 0,
                "stopped": stopped, "runs": {}, "accuracy": {}, "repeats": repeats,
                "note": "the SIL run stopped before its first sample: nothing to time",
                "seconds": time.perf_counter() - t_start}
    horizon_run = n * ts
    tgrid = np.arange(n + 1) * ts
    runs["sil"] = {"what": "simulation.sil.run_sil(params, 'double'): generated C step via ctypes + "
                           "CasADi plant Function (4 RK4 substeps, ZOH), Python loop", "steps": n,
                   "seconds": _stats(t_sil)}

    log("SIL loop in C (generated step + CasADi-generated plant C) ...")
    c4, t_c4 = _sil_c(params, work, trees, 4, n, max(repeats, 5))
    c32, _ = _sil_c(params, work, trees, 32, n, 1)
    runs["sil_c"] = {"what": "bench/sil_loop.c: the same sampled loop in C: generated pam_ftc_step + CasADi C "
                             "of the same plant step (4 RK4 substeps), same flags", "steps": n,
                     "seconds": _stats(t_c4)}

    log("CasADi RK4 of the continuous loop (run_continuous, h = ts) ...")
    cont, t_cont = _timed(lambda: run_continuous(params, horizon=horizon_run, h=ts), repeats)
    runs["casadi_rk4"] = {"what": "simulation.continuous.run_continuous(params, h=ts): builds the RK4 step and "
                                  "a mapaccum loop, evaluates it (CasADi VM), then the law on the grid",
                          "steps": n, "seconds": _stats(t_cont), "stopped": _stopped(cont)}
    step = rk4_step(closed_loop_rhs(params, "linear"), ts)
    X, t = ca.SX.sym("X", 9), ca.SX.sym("t")
    loop = ca.Function("acc", [X, t], [step(t, X)]).mapaccum("loop", n)
    X0 = [params.initial.x1, params.initial.x2, *params.initial.p_hat, *params.initial.g_hat]
    _, t_eval = _timed(lambda: loop(X0, tgrid[:-1][None, :]), repeats)
    runs["casadi_rk4_eval"] = {"what": "the same mapaccum RK4 loop, evaluation only (built once, untimed)",
                               "steps": n, "seconds": _stats(t_eval)}

    oracle = load_oracle()
    prm = oracle.load(params.path)
    x0 = np.array(X0, dtype=float)
    scipy_sol, failed = {}, {}
    for method in ("LSODA", "RK45"):
        log(f"SciPy solve_ivp {method} of the oracle's closed loop (rtol 1e-8, atol 1e-10) ...")

        def solve(m=method):
            with np.errstate(all="ignore"):
                return solve_ivp(lambda tt, xx: oracle.closed_loop_rhs(prm, tt, xx), (0.0, horizon_run), x0,
                                 method=m, rtol=1e-8, atol=1e-10, t_eval=tgrid)
        sol, t_sp = _timed(solve, repeats)
        what = (f"scipy.integrate.solve_ivp(method='{method}', rtol=1e-8, atol=1e-10) of "
                f"tests/oracle.py closed_loop_rhs (NumPy), dense output at the {hz} grid")
        if not sol.success or sol.y.shape[1] != len(tgrid):
            failed[method] = str(sol.message)[:300]
            log(f"solve_ivp {method} failed: {failed[method]}")
            continue
        scipy_sol[method] = sol
        runs[f"scipy_{method.lower()}"] = {"what": what, "steps": n, "nfev": int(sol.nfev),
                                           "seconds": _stats(t_sp)}

    # the same sampled loop as the SIL, independently: the oracle's step with the file's law (robust
    # term, saturation) and its own RK4 of the plant; timed once (its speed is not the point)
    robust, saturate = oracle.variant(prm)
    log(f"the oracle's sampled loop (tests/oracle.py simulate_sampled, robust {robust}"
        f"{', saturated' if saturate else ''}) ...")
    oracle_failed = None
    try:
        with np.errstate(all="ignore"):
            osamp, t_os = _timed(lambda: oracle.simulate_sampled(prm, horizon=horizon_run, robust=robust,
                                                                  saturate=saturate), 1)
        runs["oracle_sampled"] = {"what": "tests/oracle.py simulate_sampled (Python): the same sampled loop as the "
                                          f"SIL, robust {robust}, saturate {str(saturate).lower()}, 4 RK4 substeps",
                                  "steps": n, "seconds": _stats(t_os)}
    except (ArithmeticError, ValueError) as exc:      # a diverging loop overflows the Python floats
        osamp, oracle_failed = None, f"{type(exc).__name__}: {exc}"[:300]
        log(f"the oracle's sampled loop failed: {oracle_failed}")

    for r in runs.values():
        med = r["seconds"]["median"]
        r["steps_per_second"] = r["steps"] / med
        for ref in ("scipy_lsoda", "scipy_rk45"):
            r[f"speedup_vs_{ref}"] = runs[ref]["seconds"]["median"] / med if ref in runs else None

    late_from = horizon / 10

    def dmax(a, b):
        m = min(len(a), len(b))
        if m == 0:
            return None
        with np.errstate(invalid="ignore"):
            d = np.abs(a[:m, :2] - b[:m, :2])
        late = tgrid[:m] > late_from
        k = int(np.nanargmax(d[:, 1])) if np.isfinite(d[:, 1]).any() else 0
        return {"x1": float(np.nanmax(d[:, 0])), "x2": float(np.nanmax(d[:, 1])), "t_of_max_x2": float(tgrid[k]),
                "x1_late": float(np.nanmax(d[late, 0])) if late.any() else None,
                "x2_late": float(np.nanmax(d[late, 1])) if late.any() else None, "samples": m}

    sil_x = np.column_stack([sil["x1"][:n], sil["x2"][:n]])
    rk4 = np.column_stack([cont["x1"], cont["x2"]])
    sol = {m: scipy_sol[m].y.T for m in scipy_sol}
    pairs = {"scipy_rk45_vs_scipy_lsoda": ("RK45", "LSODA"), "casadi_rk4_vs_scipy_lsoda": (rk4, "LSODA"),
             "casadi_rk4_vs_scipy_rk45": (rk4, "RK45"), "sil_vs_scipy_lsoda (sampling effect)": (sil_x, "LSODA")}
    continuous_law = (" The continuous runs integrate the continuous law (18)-(22) with eq (20)'s width eps_v "
                      f"and no valve limit; the file's law ({law_label(law(params))}) exists only in the sampled "
                      "loop, so the SIL's difference from them also holds that law's effect; "
                      "sil_vs_oracle_sampled compares the same sampled loop."
                      if law(params)[2:] != ("paper", False) else "")
    accuracy = {
        "note": f"max |difference| over the {hz} grid (rad, rad/s), over the whole run and after t = "
                f"{late_from:g} s (the last nine tenths of the horizon: *_late). The continuous runs solve "
                "the same ODE; the SIL solves the sampled-data loop (controller held over each ts), a "
                "different model, so its difference from the continuous runs is the sampling effect, not an "
                "integration error; its integration error is estimated against the same loop with 32 RK4 "
                f"substeps. The RK4 runs step h = ts = {ts:g} s, the SIL plant ts/4 = {ts / 4:g} s; the "
                "largest differences are where the loop is fastest (t_of_max_x2)." + continuous_law,
        "late_from": late_from,
    }
    for name, (a, b) in pairs.items():
        a = sol.get(a) if isinstance(a, str) else a
        b = sol.get(b)
        if a is not None and b is not None:
            accuracy[name] = dmax(a, b)
    if osamp is not None:
        ox = np.column_stack([osamp["x1"], osamp["x2"]])
        accuracy["sil_vs_oracle_sampled (same sampled loop, independent oracle)"] = {
            **dmax(sil_x, ox), "v": float(np.nanmax(np.abs(osamp["v"][:n] - sil["v"][:n])))}
    accuracy["sil_integration_error (4 vs 32 substeps)"] = dmax(sil_x, c32[:, :2])
    accuracy["sil_c_vs_sil (same loop in C vs Python)"] = {**dmax(c4, sil_x),
                                                         "v": float(np.max(np.abs(c4[:n, 2] - sil["v"][:n])))}
    last = lambda x: [float(v) for v in x[-1, :2]] if len(x) else None  # noqa: E731
    accuracy["x_final"] = {"sil": [float(v) for v in (sil.get("x_final", sil_x[-1]) if n == planned else sil_x[-1])],
                           "casadi_rk4": last(rk4), **{f"scipy_{m.lower()}": last(y) for m, y in sol.items()}}
    return {"horizon": horizon, "ts": ts, "rate": hz, "repeats": repeats, "planned_steps": planned,
            "steps": n, "stopped": stopped, "scipy_failed": failed or None, "oracle_sampled_failed": oracle_failed,
            "steps_definition": f"steps = horizon/ts = controller samples at {hz} (RK4: steps of h = ts); for "
                                "SciPy the same number of grid points (it chooses its own steps: nfev)",
            "reference_for_speedup": "scipy_lsoda", "runs": runs, "accuracy": accuracy,
            "seconds": time.perf_counter() - t_start}
