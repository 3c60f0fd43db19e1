"""The campaign at scale: scenarios per second per core and peak memory against
the number of scenarios, from real `python -m simulation.campaign` runs.

Each scale is one run, in a subprocess, of one variant (paper regressor, the paper's robust term,
no figures) on a LocalCluster of one single-threaded worker per core, with --horizon shortened to
one block of BLOCK samples (BLOCK*ts of the params file): every batch still allocates its full
arrays, so the memory is that of a full-horizon run, while the time per scenario is horizon/(BLOCK*ts)
times shorter (the kernel's time is linear in the samples; ``full_horizon_scenarios_per_s`` scales
the measured rate back to the file's [campaign] horizon). The run's own summary.json gives its
streaming time and the peak RSS (getrusage maxrss) of the client and of the largest worker while
it computes; ``tree_peak_mib`` is the largest RSS of any of its processes over the whole run, the
publication of the output folder included (measured by a parent that waits for the run).

Default scales 10^4 and 10^5 (about half a minute here); ``--campaign-scales 10000,100000,1000000``
adds 10^6 (a few minutes). Linear time and flat memory show as ratios to the smallest scale.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCALES = (10_000, 100_000)
# runs the command and prints the largest maxrss (KiB) of its waited-for process tree, last
_TREE = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
         "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(r.returncode)")
VARIANT = ("paper", "paper")          # regressor, robust term


def horizon_of(params) -> float:
    """One block of samples (simulation.campaign_kernel.BLOCK), or the file's horizon if shorter."""
    from simulation.campaign_kernel import BLOCK
    return min(BLOCK * params.simulation.ts, params.campaign.horizon)


def measure(params, n: int, horizon: float, workers: int, folder: Path) -> dict:
    """One campaign run of n scenarios: times, rates and peak memory."""
    out = folder / f"n{n}"
    cmd = [sys.executable, "-m", "simulation.campaign", "--params", str(params.path), "--scenarios", str(n),
           "--horizon", repr(horizon), "--workers", str(workers), "--regressor", VARIANT[0], "--robust", VARIANT[1],
           "--no-plots", "--quiet", "--out", str(out)]
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", _TREE, *cmd], cwd=Path(__file__).resolve().parent.parent,
                         capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"campaign of {n} scenarios failed (exit {res.returncode}): {res.stderr.strip()[-300:]}")
    summary = json.loads((out / "summary.json").read_text())
    seconds = summary["rows"][0]["seconds"]
    samples = round(horizon / params.simulation.ts)
    rate = n / seconds
    return {"scenarios": n, "batch": summary["batch"], "seconds": seconds, "wall_seconds": wall,
            "scenarios_per_s": rate, "scenarios_per_s_per_core": rate / workers,
            "closed_loop_samples_per_s": rate * samples,
            "full_horizon_scenarios_per_s": rate * horizon / params.campaign.horizon,
            "peak_rss_mib": summary["peak_rss_mib"], "tree_peak_mib": round(int(res.stdout.split()[-1]) / 1024, 1)}


def bench_campaign(params, scales=SCALES, workers: int | None = None) -> dict:
    """Every scale, smallest first; ratios to the smallest run (time per scenario, peak RSS)."""
    workers = workers or os.cpu_count() or 1
    horizon = horizon_of(params)
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        runs = [measure(params, n, horizon, workers, Path(tmp)) for n in sorted(scales)]
    base = runs[0]
    for r in runs:
        r["time_per_scenario_vs_smallest"] = (r["seconds"] / r["scenarios"]) / (base["seconds"] / base["scenarios"])
        r["peak_rss_vs_smallest"] = {k: (r["peak_rss_mib"][k] / base["peak_rss_mib"][k]
                                         if r["peak_rss_mib"][k] and base["peak_rss_mib"][k] else None)
                                     for k in ("client", "workers")}
    return {"variant": {"regressor": VARIANT[0], "robust": VARIANT[1]}, "workers": workers,
            "horizon": horizon, "file_horizon": params.campaign.horizon,
            "samples_per_scenario": round(horizon / params.simulation.ts), "runs": runs}


def campaign_table(sec: dict) -> list[str]:
    """The section as printed by python -m bench."""
    lines = [f"Campaign at scale ({sec['variant']['regressor']} regressor, {sec['variant']['robust']} robust term, "
             f"{sec['workers']} workers, --horizon {sec['horizon']:g} s = {sec['samples_per_scenario']} samples "
             f"instead of {sec['file_horizon']:g} s; memory as at full horizon, time per scenario scaled)",
             f"{'scenarios':>10s} {'batch':>6s} {'s':>8s} {'scen/s':>9s} {'scen/s/core':>11s} "
             f"{'at full T':>10s} {'t/scen x':>8s} {'client MiB':>10s} {'worker MiB':>10s} {'RSS x':>11s} "
             f"{'run peak':>8s}"]
    for r in sec["runs"]:
        m, x = r["peak_rss_mib"], r["peak_rss_vs_smallest"]
        ratio = "/".join("-" if x[k] is None else f"{x[k]:.2f}" for k in ("client", "workers"))
        lines.append(f"{r['scenarios']:10d} {r['batch']:6d} {r['seconds']:8.1f} {r['scenarios_per_s']:9.0f} "
                     f"{r['scenarios_per_s_per_core']:11.0f} {r['full_horizon_scenarios_per_s']:10.1f} "
                     f"{r['time_per_scenario_vs_smallest']:8.2f} {m['client'] or 0:10.0f} {m['workers'] or 0:10.0f} "
                     f"{ratio:>11s} {r['tree_peak_mib']:8.0f}")
    lines.append("client/worker MiB: peak RSS while computing; run peak: the largest process over the whole run, "
                 "publication included")
    return lines
