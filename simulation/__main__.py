"""`python -m simulation` (= make simulate): Section 5 reproduced, Theorem 1 checked along the runs.

Runs the paper's scenario for both plants (linear (7), nonlinear (1)-(4)) and both regressors
(paper, reference), each with the continuous-time law integrated with the plant and with the
generated C controller sampled at 1/ts; writes build/figures/ (Figures 2-6, faults, estimates;
PNG and SVG), build/summary.json and build/summary.md, and prints the table.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from derivation.params import DEFAULT_PARAMS, ParamsError, load_params
from derivation.report import write_atomic
from derivation.scenario import ControlDirectionError

from .continuous import run_continuous
from .figures import section5_figures
from .metrics import BAND, single_settled_s, summarize
from .sil import run_sil

ROOT = Path(__file__).resolve().parent.parent
# Float C vs double C in the loop: x1 within 1e-3 rad over the whole run; every signal within 1e-4
# (rad, rad/s, V) once a difference of the run's tolerance from the 1 kHz loop's chaotic chattering
# transient has contracted to the late one (metrics.single_settled_s: ln(10)/lambda_s after it).
SINGLE_TOLERANCE = {"x1_run": 1e-3, "after": 1e-4}


def _f(x: float, fmt: str = ".4g") -> str:
    return "inf" if x == float("inf") else format(x, fmt)


def markdown(summary: dict) -> str:
    rows = summary["runs"]
    head = ("| plant | regressor | RMS e1 [rad] | max e1 [rad] | max v [V] | enters band [s] | lim sup s "
            "| bound (23) | Theorem 1 (continuous) |\n|---|---|---|---|---|---|---|---|---|")
    lines = [f"Each cell: continuous law / generated C at {1 / summary['ts']:.0f} Hz. RMS and max over "
             f"t in [{rows[0]['continuous']['window_s'][0]:g}, {rows[0]['continuous']['window_s'][1]:g}] s; "
             f"band |e1| <= {summary['band_rad']:g} rad.", "", head]
    for r in rows:
        c, d = r["continuous"], r["sampled"]
        both = lambda k: f"{_f(c[k])} / {_f(d[k])}"  # noqa: E731
        th = c["theorem1"]["corrected"]
        note = "holds" if th["holds"] else f"violated by {th['max_excess']:.3g}"
        if "as_printed" in c["theorem1"]:
            ap = c["theorem1"]["as_printed"]
            note += "; as printed: " + ("holds" if ap["holds"] else f"violated by {ap['max_excess']:.3g}")
        if r["plant"] == "nonlinear":
            note += " (not covered by the proof)"
        lines.append(f"| {r['plant']} | {r['regressor']} | {both('rms_e1')} | {both('max_e1')} | {both('max_v')} | "
                     f"{both('t_enter_band')} | {both('limsup_s')} | {_f(c['theorem1_bound_s'])} | {note} |")
    s = summary["single_vs_double"]
    after = ", ".join(f"{k} {v:.2g}" for k, v in s["after"].items())
    lines += ["", f"Single-precision C vs double C in the loop ({summary['figures_variant']}): max |dx1| over the "
              f"run {s['x1_run']:.3g} rad (tolerance {SINGLE_TOLERANCE['x1_run']:g}); for t >= {s['settled_s']:.3g} s "
              f"max |d| {after} (tolerance {SINGLE_TOLERANCE['after']:g}): "
              + ("within" if s["within_tolerance"] else "OUTSIDE") + f". During the chattering transient single "
              f"and double v differ by up to {s['v_run']:.3g} V at single samples."]
    ch = [r["sampled"]["chattering"] for r in rows]
    lines += ["", "Chattering of the sampled loop (v alternating in sign on consecutive samples, jumps > 1 V): "
              + "; ".join(f"{r['plant']}/{r['regressor']}: {c['alternations']} samples"
                          + (f" in [{c['from_s']:.3f}, {c['until_s']:.3f}] s" if c["alternations"] else "")
                          for r, c in zip(rows, ch))
              + ". The continuous law on the same grid: "
              + ", ".join(str(r["continuous"]["chattering"]["alternations"]) for r in rows) + " such samples."]
    return "\n".join(lines) + "\n"


def run(params, horizon: float | None, substeps: int, band: float, out: Path, log=print) -> dict:
    runs, first = [], None
    variants = [(plant, reg) for plant in ("linear", "nonlinear") for reg in ("paper", "reference")]
    for i, (plant, reg) in enumerate(variants, 1):
        t0 = time.perf_counter()
        cont = run_continuous(params, plant, reg, horizon)
        samp = run_sil(params, "double", plant, reg, horizon=horizon, substeps=substeps)
        runs.append({"plant": plant, "regressor": reg, "continuous": summarize(params, cont, reg, band),
                     "sampled": summarize(params, samp, reg, band)})
        log(f"[{i}/{len(variants) + 1}] {plant:9s} plant, {reg:9s} regressor: {time.perf_counter() - t0:.1f} s")
        if plant == "linear" and reg == params.controller.regressor:
            first = (cont, samp)
    t0 = time.perf_counter()
    single = run_sil(params, "single", "linear", horizon=horizon, substeps=substeps)
    cont, samp = first
    settled = single_settled_s(params, samp, SINGLE_TOLERANCE["x1_run"] / SINGLE_TOLERANCE["after"])
    late = samp["t"] >= settled
    dev = {"x1_run": float(np.max(np.abs(single["x1"] - samp["x1"]))),
           "after": {k: float(np.max(np.abs(np.asarray(single[k])[late] - np.asarray(samp[k])[late])))
                     for k in ("x1", "x2", "v", "p_hat", "g_hat")},
           "v_run": float(np.max(np.abs(single["v"] - samp["v"]))), "settled_s": settled}
    dev["within_tolerance"] = (dev["x1_run"] <= SINGLE_TOLERANCE["x1_run"]
                               and all(d <= SINGLE_TOLERANCE["after"] for d in dev["after"].values()))
    log(f"[{len(variants) + 1}/{len(variants) + 1}] single-precision C in the loop: {time.perf_counter() - t0:.1f} s")
    variant = f"linear plant, {params.controller.regressor} regressor"
    figs = section5_figures(params, samp, cont, out / "figures", variant)
    return {"params": Path(params.path).name, "params_sha256": params.sha256, "ts": params.simulation.ts,
            "horizon": float(samp["t"][-1] + params.simulation.ts), "substeps": substeps, "band_rad": band,
            "runs": runs, "single_vs_double": dev, "single_tolerance": SINGLE_TOLERANCE,
            "figures_variant": variant, "figures": sorted(str(p.relative_to(out)) for p in figs)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m simulation", description=__doc__.split("\n\n")[0] + ".")
    ap.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params TOML file (default: %(default)s)")
    ap.add_argument("--out", type=Path, default=ROOT / "build", help="output folder (default: %(default)s)")
    ap.add_argument("--horizon", type=float, default=None, help="simulated time in s (default: the params file's)")
    ap.add_argument("--substeps", type=int, default=4, help="RK4 sub-steps of the plant per sample (default: 4)")
    ap.add_argument("--band", type=float, default=BAND, help="final tracking band in rad (default: %(default)s)")
    args = ap.parse_args(argv)
    if args.horizon is not None and not args.horizon > 0 or args.substeps < 1 or not args.band > 0:
        ap.error("--horizon and --band must be > 0 and --substeps >= 1")
    try:
        params = load_params(args.params)
    except (ParamsError, ControlDirectionError) as exc:
        print(f"error: {exc}; nothing written", file=sys.stderr)
        return 2
    summary = run(params, args.horizon, args.substeps, args.band, args.out)
    md = markdown(summary)
    write_atomic({args.out / "summary.json": json.dumps(summary, indent=2) + "\n", args.out / "summary.md": md})
    print(md)
    print(f"wrote {args.out}/summary.json, summary.md and {len(summary['figures'])} figure files in {args.out}/figures")
    return 0


if __name__ == "__main__":
    sys.exit(main())
