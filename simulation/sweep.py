"""The sampled loop across sample rates and robust-term variants (a table and a figure).

For rates around the file's own (its ts divided by RATE_FACTORS) and for both robust terms
(`robust = "paper"`: eq (20) with width eps_v; `"sampled"`: the width widened with the loop's gain),
the generated C runs in the loop on the linear plant (7); each row gives the chattering samples and
window the run shows, the window the sampled-loop condition predicts, the steady tracking error and
the largest command. The figure overlays v(t) of both variants over the transient at the file's rate.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from derivation.params import Params

from .metrics import chattering, errors, rate_label
from .sil import run_sil

RATE_FACTORS = (0.25, 0.5, 1.0, 10.0)   # sample rates relative to the file's 1/ts
FIGURE = "robust_variants"
ROBUST = ("paper", "sampled")


def with_variant(params: Params, robust: str, ts: float | None = None) -> Params:
    """The params with the robust term (and optionally the sample period) replaced."""
    p = dataclasses.replace(params, controller=dataclasses.replace(params.controller, robust=robust))
    if ts is not None:
        p = dataclasses.replace(p, simulation=dataclasses.replace(p.simulation, ts=ts))
    return p


def _row(params: Params, run: dict, factor: float) -> dict:
    from .sampled_condition import predicted_chattering
    t = run["t"]
    e1, _ = errors(params, run)
    window = t >= t[-1] / 2 if len(t) else t
    ch = chattering(run)
    pred = predicted_chattering(params, run)
    return {"rate_factor": factor, "ts": params.simulation.ts, "rate": rate_label(params.simulation.ts),
            "robust": params.controller.robust, "samples": int(len(t)), "stopped": run["stopped"],
            "chattering": ch, "predicted": pred,
            "rms_e1": float(np.sqrt(np.mean(e1[window] ** 2))) if len(t) else None,
            "max_v": float(np.max(np.abs(run["v"]))) if len(t) else None}


def rate_sweep(params: Params, horizon: float, substeps: int = 4, cache: Path | None = None,
               log=print) -> tuple[list[dict], dict[str, dict]]:
    """Rows for every (rate, robust) pair, and the two runs at the file's rate (for the figure)."""
    rows, at_file_rate = [], {}
    for factor in RATE_FACTORS:
        if params.simulation.ts / factor > horizon:      # not one sample at this rate within the horizon
            rows += [{"rate_factor": factor, "ts": params.simulation.ts / factor, "robust": robust,
                      "rate": rate_label(params.simulation.ts / factor), "samples": 0, "skipped":
                      "the horizon is shorter than one sample", "stopped": None,
                      "chattering": {"alternations": 0}, "predicted": {"samples": 0}, "rms_e1": None, "max_v": None}
                     for robust in ROBUST]
            continue
        for robust in ROBUST:
            p = with_variant(params, robust, params.simulation.ts / factor)
            run = run_sil(p, "double", "linear", horizon=horizon, substeps=substeps, cache=cache)
            rows.append(_row(p, run, factor))
            if factor == 1.0:
                at_file_rate[robust] = run
        log(f"  sweep {rate_label(params.simulation.ts / factor)}: done")
    return rows, at_file_rate


def _f(x, fmt=".4g") -> str:
    return "n/a" if x is None else format(x, fmt)


def _window(w: dict) -> str:
    n = w.get("alternations", w.get("samples", 0))
    lo, hi = w.get("from_s"), w.get("until_s")
    return f"{n}" + (f" in [{lo:.3f}, {hi:.3f}] s" if n and lo is not None and hi is not None else "")


def _completed(r: dict) -> str:
    if r.get("skipped"):
        return "not run: " + r["skipped"]
    return "yes" if r["stopped"] is None else f"stopped at {r['stopped']['t']:.4g} s"


def sweep_markdown(rows: list[dict]) -> list[str]:
    """The table of summary.md: one line per rate and variant."""
    lines = ["Sampled loop across rates (linear plant, the file's regressor; chattering: v alternates in sign on "
             "consecutive samples with jumps > 1 V; predicted: samples where k = ts rho omega2 a(u) (gamma0 + "
             "(G^T w)^2/eps) along the run exceeds 1 (a sign flip) and 2 (sustained alternation), a(u) the valves' "
             "du_a/du):", "",
             "| rate | robust | chattering samples | predicted k > 1 | predicted k > 2 | RMS e1 over [T/2, T] [rad] | "
             "max v [V] | completed |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        sustained = r["predicted"].get("sustained", {"samples": 0})
        lines.append(f"| {r['rate']} | {r['robust']} | {_window(r['chattering'])} | {_window(r['predicted'])} | "
                     f"{_window(sustained)} | "
                     f"{_f(r['rms_e1'])} | {_f(r['max_v'])} | "
                     f"{_completed(r)} |")
    return lines


def variants_figure(params: Params, runs: dict[str, dict], out: Path, title: str,
                    horizon: float | None = None) -> list[Path]:
    """v(t) of both robust terms over the transient at the file's rate (PNG and SVG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .figures import _save as save
    ends = [chattering(r)["until_s"] for r in runs.values()]
    last = max((float(r["t"][-1]) for r in runs.values() if len(r["t"])), default=0.0)
    horizon = horizon if horizon is not None else last + params.simulation.ts
    t_end = max([e for e in ends if e is not None], default=0.0)
    t_end = min(last, max(2.5 * t_end, horizon / 10)) or params.simulation.ts
    fig, axes = plt.subplots(len(runs), 1, figsize=(7, 2.6 * len(runs)), sharex=True, squeeze=False)
    for ax, (robust, run) in zip(axes[:, 0], runs.items()):
        keep = run["t"] <= t_end
        ch = chattering(run)
        ax.plot(run["t"][keep], run["v"][keep], lw=0.9, drawstyle="steps-post")
        ax.set(ylabel="$v$ [V]", title=f'robust = "{robust}": {ch["alternations"]} chattering samples')
        ax.title.set_fontsize(9)
    axes[-1, 0].set(xlabel="time t [s]", xlim=(0, t_end))
    fig.suptitle(f"Control input of both robust terms at {rate_label(params.simulation.ts)}, {horizon:g} s — {title}",
                 fontsize=10)
    fig.tight_layout()
    return save(fig, out, FIGURE)
