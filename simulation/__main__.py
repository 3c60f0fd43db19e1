"""`python -m simulation` (= make simulate): the params file's scenario in closed loop, Theorem 1 along it.

Every plant is driven through the derivation's chain (derivation/plant.py): the fault (6), the valves
limited to [actuator]'s range (none without [actuator]), the friction b_v; the summary gives, per run, the
samples with a valve at a limit, the largest |u| requested and the contraction range reached.

Runs the file's scenario for both plants (linear (7), nonlinear (1)-(4)) and both regressors
(paper, reference), each with the continuous-time law integrated with the plant and with the
generated C controller sampled at 1/ts, and the single-precision C against the double one; writes
<out>/figures/ (Figures 2-6, faults, estimates; PNG and SVG), <out>/summary.json and
<out>/summary.md, and prints the table. <out> is build/ for params/paper.toml and build/<stem>/
for any other file. A closed loop that diverges stops there and is reported, never an error.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from derivation.cli import EXIT_OK, UsageError, announce, check_out, default_out, guarded, load_for_run
from derivation.params import DEFAULT_PARAMS, SAMPLES_MAX
from derivation.plant import NO_VALVE_RANGE
from derivation.publish import publishing
from derivation.report import defaults_block, defaults_json

from .continuous import run_continuous
from .figures import section5_figures
from .metrics import BAND_FRACTION, default_band, rate_label, single_vs_double, summarize
from .sil import run_sil
from .sweep import rate_sweep, sweep_markdown, variants_figure, with_variant
from .sampled_condition import condition_markdown, condition_summary

ROOT = Path(__file__).resolve().parent.parent
TOOL = "python -m simulation"
EXIT_FINDING = 3   # --strict: a closed loop stopped early or does not end inside the band
EPILOG = """exit status:
  0    every run completed (findings such as a diverging closed loop included: summary.md/json list them)
  1    an internal failure
  2    a bad params file or option (one line on stderr; nothing written)
  3    with --strict only: some closed loop stopped early (diverged), does not end inside --band, or
       leaves the muscle's contraction range [0, eps_max]
  130  interrupted (the outputs are either the old ones or the new ones)"""
VARIANTS = [(plant, reg) for plant in ("linear", "nonlinear") for reg in ("paper", "reference")]


def _f(x, fmt: str = ".4g") -> str:
    return "n/a" if x is None else "inf" if x == float("inf") else format(x, fmt)


def json_safe(obj, path: str = "", notes: list | None = None):
    """The summary with every non-finite number replaced by null and its path noted in ``notes``."""
    if isinstance(obj, float) and not math.isfinite(obj):
        notes.append(f"{path} = {obj!r}: not a finite number (the run overflowed)")
        return None
    if isinstance(obj, dict):
        return {k: json_safe(v, f"{path}.{k}" if path else k, notes) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v, f"{path}[{i}]", notes) for i, v in enumerate(obj)]
    return obj


def _stops(summary: dict) -> list[str]:
    out = [f"{r['plant']}/{r['regressor']} {kind} stopped at t = {r[kind]['stopped']['t']:.4g} s "
           f"({r[kind]['stopped']['reason']})"
           for r in summary["runs"] for kind in ("continuous", "sampled") if r[kind]["stopped"]]
    single = summary["single_precision"]
    if single["stopped"]:
        out.append(f"single-precision C ({summary['figures_variant']}) stopped at t = {single['stopped']['t']:.4g} s "
                   f"({single['stopped']['reason']})")
    return out


def _single_sentence(summary: dict, chattered: bool) -> str:
    s, tol = summary["single_vs_double"], summary["single_vs_double"]["tolerance"]
    if not s["samples"]:
        return f"Single-precision C vs double C in the loop ({summary['figures_variant']}): no common samples: OUTSIDE."
    plural = "s" if s["samples"] != 1 else ""
    text = (f"Single-precision C vs double C in the loop ({summary['figures_variant']}, "
            f"{s['samples']} sample{plural}): max "
            f"|dx1| over the run {_f(s['x1_run'], '.3g')} rad (tolerance {_f(tol['x1_run'], '.3g')} rad = "
            f"{s['rel_run']:g} of the run's max |x1|); ")
    if s["after"] is None:
        text += (f"the run ends before t = {s['settled_s']:.3g} s, when that difference would have contracted "
                 f"{s['contraction']:g}-fold, so only that bound is checked")
    else:
        text += (f"for t >= {s['settled_s']:.3g} s max |d| "
                 + ", ".join(f"{k} {_f(v, '.2g')} (tolerance {_f(tol['after'][k], '.2g')})"
                             for k, v in s["after"].items())
                 + f", each {s['rel_run'] / s['contraction']:g} of that signal's max over the run")
    if not s["completed"]:
        text += "; a run that stopped early is not within any tolerance"
    text += ": " + ("within" if s["within_tolerance"] else "OUTSIDE") + ". "
    text += (f"{'During the chattering transient' if chattered else 'Over the run'} single and double v differ by up "
             f"to {_f(s['v_run'], '.3g')} V at single samples.")
    return text


def _chattering_sentence(rows: list[dict]) -> str:
    ch = [r["sampled"]["chattering"] for r in rows]
    cont = ", ".join(str(r["continuous"]["chattering"]["alternations"]) for r in rows)
    jump = ch[0]["jump_v"]
    if not any(c["alternations"] for c in ch):
        return (f"No chattering: in no run does v of the sampled loop alternate in sign on consecutive samples with "
                f"jumps > {jump:g} V (the continuous law on the same grid: {cont} such samples).")
    return (f"Chattering of the sampled loop (v alternating in sign on consecutive samples, jumps > {jump:g} V): "
            + "; ".join(f"{r['plant']}/{r['regressor']}: "
                        + (f"{c['alternations']} samples in [{c['from_s']:.3f}, {c['until_s']:.3f}] s"
                           if c["alternations"] else "none") for r, c in zip(rows, ch))
            + f". The continuous law on the same grid: {cont} such samples.")


def _valve_sentence(rows: list[dict]) -> str:
    """Where the valves were at a limit and the contraction left the muscle's range, per run."""
    v0 = rows[0]["sampled"]["valve"]
    parts = [f"{r['plant']}/{r['regressor']} {k}: {r[k]['valve']['limited_samples']} of {r[k]['valve']['samples']} "
             f"(max |u| requested {_f(r[k]['valve']['max_abs_u'], '.3g')} V)"
             for r in rows for k in ("continuous", "sampled")]
    if v0["range_v"] is None:       # a file without [actuator]: nothing limits the valves
        asked = [f"{r['plant']}/{r['regressor']} {k}: {_f(r[k]['valve']['max_abs_u'], '.3g')} V"
                 for r in rows for k in ("continuous", "sampled")]
        text = (f"Valves (u_l = u0 +- c_u u, in every plant): {NO_VALVE_RANGE}, so no sample is limited; max |u| "
                "requested, " + "; ".join(asked) + ".")
    else:
        text = (f"Valves (u_l = u0 +- c_u u limited to [{v0['range_v'][0]:g}, {v0['range_v'][1]:g}] V, in every "
                "plant): samples with a valve at a limit, " + "; ".join(parts) + ".")
    out = [f"{r['plant']}/{r['regressor']} {k} ({r[k]['contraction']['outside_samples']} samples from "
           f"t = {r[k]['contraction']['first_outside_s']:.4g} s, reached [{r[k]['contraction']['reached'][0]:.3g}, "
           f"{r[k]['contraction']['reached'][1]:.3g}])"
           for r in rows for k in ("continuous", "sampled") if r[k]["contraction"]["outside_samples"]]
    if out:
        lo, hi = rows[0]["sampled"]["contraction"]["range"]
        text += (f" Contraction ratios eps0 +- r x1/l0 outside the muscle's [{lo:g}, {hi:g}] (the force model (4) "
                 "does not describe the muscle there): " + "; ".join(out) + ".")
    return text


def markdown(summary: dict) -> str:
    rows = summary["runs"]
    stops = _stops(summary)
    where = (f"t in [{summary['horizon'] / 2:g}, {summary['horizon']:g}] s" if not stops
             else "the second half of each run (some stopped early, see below)")
    head = ("| plant | regressor | RMS e1 [rad] | max e1 [rad] | max v [V] | enters band [s] | lim sup s "
            "| bound (23) | Theorem 1's V2 bound (continuous-time law) |\n|---|---|---|---|---|---|---|---|---|")
    lines = [f"{summary['scenario']} ({summary['params']}): ts = {summary['ts']:g} s, "
             f"horizon {summary['horizon']:g} s, "
             f"{summary['substeps']} RK4 sub-steps of the plant per sample.", "",
             f"Each cell: continuous law / generated C at {summary['rate']}. RMS and max over {where}; "
             f"band |e1| <= {summary['band_rad']:g} rad (\"never\": the run ends outside it).", "", head]
    for r in rows:
        c, d = r["continuous"], r["sampled"]
        both = lambda k: f"{_f(c[k])} / {_f(d[k])}"  # noqa: E731
        band = " / ".join(_f(m["t_enter_band"]) if m["ends_in_band"] else "never" for m in (c, d))
        note = "n/a (no samples)"
        if c["theorem1"]:
            th = c["theorem1"]["corrected"]
            note = "within along this run" if th["holds"] else f"violated by {_f(th['max_excess'], '.3g')}"
            if "as_printed" in c["theorem1"]:
                ap = c["theorem1"]["as_printed"]
                note += "; as printed: " + ("within" if ap["holds"] else f"violated by {_f(ap['max_excess'], '.3g')}")
        if r["plant"] == "nonlinear":
            note += " (not covered by the proof)"
        elif c["valve"]["limited_samples"]:
            note += " (valves at a limit: the proof's plant gets u = rho v + phi unlimited)"
        lines.append(f"| {r['plant']} | {r['regressor']} | {both('rms_e1')} | {both('max_e1')} | {both('max_v')} | "
                     f"{band} | {both('limsup_s')} | {_f(c['theorem1_bound_s'])} | {note} |")
    lines += ["", f"Every closed loop ran to the horizon ({summary['horizon']:g} s)." if not stops else
              "Closed loops that diverged and stopped before the horizon: " + "; ".join(stops) + "."]
    outside = [f"{r['plant']}/{r['regressor']} {k}" for r in rows for k in ("continuous", "sampled")
               if not r[k]["ends_in_band"]]
    if outside:
        lines += ["", f"Ending outside the band |e1| <= {summary['band_rad']:g} rad: " + ", ".join(outside) + "."]
    chattered = bool(next(r for r in rows if f"{r['plant']} plant, {r['regressor']} regressor"
                          == summary["figures_variant"])["sampled"]["chattering"]["alternations"])
    lines += ["", _single_sentence(summary, chattered), "", _chattering_sentence(rows), "", _valve_sentence(rows)]
    if summary.get("sampled_condition"):      # both predicted windows beside the observed one, the widened bound
        lines += [""] + condition_markdown(summary["sampled_condition"], summary["figures_variant"])
    if summary.get("rate_sweep"):
        lines += [""] + sweep_markdown(summary["rate_sweep"])
        if summary.get("eps_w") == 0:
            lines += ["", "controller.eps_w = 0 caps the sampled term's widening at nothing, so its rows are the "
                          "paper's term (eps_w is needed only with robust = \"sampled\"; set it to compare the two)."]
    if summary["non_finite"]:
        lines += ["", "Not finite, null in summary.json: " + "; ".join(summary["non_finite"]) + "."]
    lines += defaults_block(summary["defaults_used"])     # the keys the file leaves out, with the values used
    return "\n".join(lines) + "\n"


def run(params, horizon: float, substeps: int, band: float, log=print,
        cache: Path | None = None) -> tuple[dict, tuple[dict, dict, str]]:
    """Every closed loop of the file; returns the summary (without figures) and what Figures 2-6 draw."""
    runs, first = [], None
    total = len(VARIANTS) + 1
    for i, (plant, reg) in enumerate(VARIANTS, 1):
        t0 = time.perf_counter()
        cont = run_continuous(params, plant, reg, horizon)
        samp = run_sil(params, "double", plant, reg, horizon=horizon, substeps=substeps, cache=cache)
        runs.append({"plant": plant, "regressor": reg, "continuous": summarize(params, cont, reg, band),
                     "sampled": summarize(params, samp, reg, band)})
        log(f"[{i}/{total}] {plant:9s} plant, {reg:9s} regressor: {time.perf_counter() - t0:.1f} s")
        if plant == "linear" and reg == params.controller.regressor:
            first = (cont, samp)
    t0 = time.perf_counter()
    single = run_sil(params, "single", "linear", horizon=horizon, substeps=substeps, cache=cache)
    cont, samp = first
    dev = single_vs_double(params, single, samp)
    log(f"[{total}/{total}] single-precision C in the loop: {time.perf_counter() - t0:.1f} s")
    variant = f"linear plant, {params.controller.regressor} regressor"
    summary = {"params": Path(params.path).name, "params_sha256": params.sha256, "scenario": params.scenario.name,
               "ts": params.simulation.ts, "rate": rate_label(params.simulation.ts), "horizon": horizon,
               "substeps": substeps, "band_rad": band, "runs": runs,
               "single_precision": {"samples": int(len(single["t"])), "completed": single["stopped"] is None,
                                    "stopped": single["stopped"]},
               "single_vs_double": dev, "figures_variant": variant,
               "defaults_used": defaults_json(params), "eps_w": params.controller.eps_w}
    return summary, (samp, cont, variant)


def findings(summary: dict) -> list[str]:
    """What --strict refuses: closed loops that stopped early, end outside the band or leave [0, eps_max]."""
    out = _stops(summary)
    out += [f"{r['plant']}/{r['regressor']} {k} ends outside the band" for r in summary["runs"]
            for k in ("continuous", "sampled") if not r[k]["ends_in_band"]]
    out += [f"{r['plant']}/{r['regressor']} {k} leaves the muscle's contraction range" for r in summary["runs"]
            for k in ("continuous", "sampled") if r[k]["contraction"]["outside_samples"]]
    return out


def _options(args, params) -> float:
    """Refuse options no run can use (exit 2); returns the horizon in s."""
    ts = params.simulation.ts
    horizon = params.simulation.horizon if args.horizon is None else args.horizon
    if not math.isfinite(horizon) or horizon < ts:
        raise UsageError(f"--horizon = {horizon!r}: must be a number >= simulation.ts = {ts!r} s (one sample)")
    if horizon / ts > SAMPLES_MAX:
        raise UsageError(f"--horizon = {horizon!r}: horizon/ts = {horizon / ts:.3g} samples exceeds {SAMPLES_MAX:.0e}")
    return horizon


def _main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=TOOL, description=__doc__.split("\n\n")[0].rstrip(".") + ".",
                                 epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params TOML file (default: %(default)s)")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default: build/ for params/paper.toml, build/<stem>/ for any other file)")
    ap.add_argument("--horizon", type=float, default=None,
                    help=f"simulated time in s, >= ts and <= {SAMPLES_MAX:.0e} samples (default: the params file's)")
    ap.add_argument("--substeps", type=int, default=4, help="RK4 sub-steps of the plant per sample, 1..1000 "
                                                           "(default: %(default)s)")
    ap.add_argument("--band", type=float, default=None,
                    help=f"final tracking band in rad, > 0 (default: {BAND_FRACTION:g} x the reference amplitude, "
                         "or x |x1(0)| when the amplitude is 0)")
    ap.add_argument("--no-sweep", action="store_true",
                    help="skip the table across sample rates (ts/4 .. 10 ts, both robust terms) and its figure")
    ap.add_argument("--strict", action="store_true",
                    help=f"exit {EXIT_FINDING} when any closed loop stopped early, does not end inside --band, or "
                         "leaves the muscle's contraction range [0, eps_max]")
    args = ap.parse_args(argv)
    if not 1 <= args.substeps <= 1000:
        raise UsageError(f"--substeps = {args.substeps}: must be an integer in [1, 1000]")
    if args.band is not None and not (math.isfinite(args.band) and args.band > 0):
        raise UsageError(f"--band = {args.band!r}: must be a finite number > 0 (rad)")
    params = load_for_run(args.params, args.strict)
    args.band = args.band if args.band is not None else default_band(params)
    horizon = _options(args, params)
    out = check_out(args.out if args.out is not None else default_out(params, ROOT / "build"))
    announce(params)
    # an explicit --out keeps every build product inside it; the default outputs share build/sil
    cache = out / "sil-cache" if args.out is not None else None
    summary, (samp, cont, variant) = run(params, horizon, args.substeps, args.band, cache=cache)
    sweep_runs = {}
    if not args.no_sweep:
        summary["rate_sweep"], sweep_runs = rate_sweep(params, horizon, args.substeps, cache=cache)
    summary["sampled_condition"] = condition_summary(      # along the figures' run; widened bound along eps_s's
        params, samp, next(r for r in summary["runs"] if r["plant"] == "linear" and r["regressor"]
                           == params.controller.regressor)["sampled"]["chattering"],
        sweep_runs.get("sampled"), with_variant(params, "sampled") if "sampled" in sweep_runs else None)
    # one all-or-nothing set: figures/, summary.json and summary.md (derivation.publish)
    with publishing(out, ["figures"], TOOL, files=["summary.json", "summary.md"]) as stage:
        tmp = stage["figures"]
        figs = section5_figures(params, samp, cont, tmp, variant, horizon=horizon, band=args.band)
        if sweep_runs:
            figs += variants_figure(params, sweep_runs, tmp, f"{params.scenario.name}, linear plant", horizon)
        summary["figures"] = sorted(f"figures/{p.name}" for p in figs)
        notes: list[str] = []
        summary = json_safe(summary, notes=notes)
        summary["non_finite"] = notes
        md = markdown(summary)
        stage["summary.json"].write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        stage["summary.md"].write_text(md, encoding="utf-8")
    print(md)
    print(f"wrote {out}/summary.json, summary.md and {len(summary['figures'])} figure files in {out}/figures")
    found = findings(summary)
    if args.strict and found:
        print(f"{TOOL}: --strict: {len(found)} finding(s): " + "; ".join(found)[:250], file=sys.stderr)
        return EXIT_FINDING
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    return guarded(TOOL, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
