"""`python -m bench [--params F] [--calls N] [--out FILE] [--quick]`: run the benchmarks of the
controller generated from a params file, write the JSON and print the tables (ratios to baselines
measured in the same run; see bench/__init__.py).

Exit status: 0 success; 1 the variants disagree on the outputs, or a step failed; 2 the params file
or an option is invalid (nothing written); 130 interrupted.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from derivation.cli import STRICT_HELP
from derivation.params import DEFAULT_PARAMS

from . import QUICK_HORIZON, ROOT, rate, run

SECTIONS = ("step", "closed_loop", "tools", "m4", "campaign")   # m4 and campaign are skipped by --quick
CALLS_MAX, REPEATS_MAX = 100_000_000, 1000
EPILOG = ("exit status: 0 success; 1 the variants disagree on the outputs, or a step failed; 2 the "
          "params file or an option is invalid (nothing written); 130 interrupted")


def _f(x, fmt=".1f"):
    return "-" if x is None else format(x, fmt)


def step_table(step: dict, inputs: dict) -> list[str]:
    c = step["compiler"]
    lines = [f"Controller step: {step['records']['n']} records of the SIL run of {inputs['scenario']} "
             f"({inputs['horizon']:g} s at {inputs['rate']}); "
             f"gcc {' '.join(c['cflags'])}; baseline = {step['baseline']}; 'x match' = ratio to the "
             "hand-written baseline doing the same job (same precision, same checks)",
             f"{'variant':24s} {'checks':6s} {'Ir/call':>8s} {'x base':>7s} {'x match':>7s}   "
             f"{'ns/call median [min..max]':>27s} {'x base':>7s} {'x match':>7s}  agree (max rel. err)"]
    for name, v in step["variants"].items():
        t = v["time"]["ns_per_call"]
        a = v["agreement"]
        err = a["max_componentwise_error"] if a["criterion"] == "componentwise" else a["max_normwise_error"]
        cases = a.get("contract_cases")
        agree = ("ok" if a["ok"] else "FAILED" if a.get("applies", True) else "differs, not required"
                 ) + f" ({a['criterion'][:4]} {err:.1e}"
        agree += f"; {cases['n_cases']} contract cases {'ok' if cases['ok'] else 'MISMATCH'})" if cases else ")"
        lines.append(f"{name:24s} {'yes' if v['validates'] else 'no':6s} {v['callgrind']['ir_per_call']:8.1f} "
                     f"{v['ratio_to_baseline']['ir']:7.2f} {v['ratio_to_match']['ir']:7.2f}   "
                     f"{t['median']:8.1f} [{t['min']:6.1f}..{t['max']:6.1f}] {'':>3s}"
                     f"{v['ratio_to_baseline']['ns']:7.2f} {v['ratio_to_match']['ns']:7.2f}  {agree}")
    h = step["harness_overhead"]
    t = h["time"]["ns_per_call"]
    lines.append(f"harness per call (empty step): {h['ir_per_call_whole_loop']:.1f} Ir (whole loop), "
                 f"{t['median']:.1f} ns [{t['min']:.1f}..{t['max']:.1f}], included in every ns/call above")
    reps = next(iter(step["variants"].values()))["time"]
    lines.append(f"timing: {reps['repeats']} interleaved repeats x {reps['calls']} calls; "
                 "Ir: callgrind, deterministic, inside the entry function and its callees")
    lines.append("threshold probes (status codes, not required to agree): " + "; ".join(
        f"{p['input'].split(',')[0]}: " + ", ".join(f"{k}={v}" for k, v in p.items() if k != "input")
        for p in step["threshold_probes"]["cases"]))
    lw = step.get("law", {})
    if lw.get("params_label"):
        lines.append(f"law: {lw['params_label']}" + (
            f"; {lw['saturated_records']} of {step['records']['n']} records saturate (v at +-u_max = "
            f"{lw['constants']['u_max']:g} V, adaptation off)" if lw.get("saturated_records") is not None else ""))
    if not lw.get("baselines_apply", True):
        lines.append(f"the hand-written baselines implement {lw['baselines_label']}; the params file's "
                     f"law is {lw['params_label']}: their agreement is reported, not required")
    return lines


def loop_table(loop: dict, inputs: dict) -> list[str]:
    stop = (f"; the loop ran {loop['steps']} of {loop['planned_steps']} samples ({loop['stopped']})"
            if loop.get("stopped") else "")
    lines = [f"Closed loop, {inputs['scenario']}: {loop['horizon']:g} s at {rate(loop['ts'])} "
             f"({loop['repeats']} repeats, median); speedups relative to the SciPy oracle runs" + stop,
             f"{'run':18s} {'steps':>6s} {'seconds median [min..max]':>28s} {'steps/s':>10s} "
             f"{'x lsoda':>9s} {'x rk45':>9s}"]
    for name, r in loop["runs"].items():
        s = r["seconds"]
        lines.append(f"{name:18s} {r['steps']:6d} {s['median']:10.4f} [{s['min']:.4f}..{s['max']:.4f}] "
                     f"{r['steps_per_second']:10.3g} {_f(r['speedup_vs_scipy_lsoda'], '9.3g'):>9s} "
                     f"{_f(r['speedup_vs_scipy_rk45'], '9.3g'):>9s}"
                     + (f"   nfev {r['nfev']}" if "nfev" in r else ""))
    for method, why in (loop.get("scipy_failed") or {}).items():
        lines.append(f"  solve_ivp {method} failed: {why}")
    if loop.get("oracle_sampled_failed"):
        lines.append(f"  the oracle's sampled loop failed: {loop['oracle_sampled_failed']}")
    late_from = loop["accuracy"].get("late_from")
    for k, v in loop["accuracy"].items():
        if isinstance(v, dict) and "x1" in v:
            late = (f"; after {late_from:g} s: x1 {v['x1_late']:.2e}, x2 {v['x2_late']:.2e}"
                    if v.get("x1_late") is not None else "")
            lines.append(f"  max |dx| {k}: x1 {v['x1']:.2e}, x2 {v['x2']:.2e} (t = {v['t_of_max_x2']:.3f} s)"
                         + late + (f", v {v['v']:.2e}" if "v" in v else ""))
    return lines


def tools_table(tools: dict) -> list[str]:
    return ["Tools (wall time, subprocess)"] + [
        f"  {v['command']:45s} median {v['seconds']['median']:.2f} s [{v['seconds']['min']:.2f}..{v['seconds']['max']:.2f}]"
        f" ({v['repeats']} runs)" for v in tools.values()]


def cost_floor_lines(cf: dict) -> list[str]:
    """The API at the cost floor in a few lines: M4F count and the three ratios."""
    lines = [f"Cost floor (goals: <= {cf['goal_m4_instructions']:.0f} M4F instructions per step, "
             f"generated/baseline <= {cf['goal_ratio']})"]
    m = cf.get("m4f_single")
    if m and m.get("instructions_baseline") is not None:
        lines.append(f"  M4F  single: {m['instructions_generated']:.1f} instructions per step (median), baseline "
                     f"{m['instructions_baseline']:.1f}, ratio {m['ratio']:.3f}; no-checks floor "
                     f"{_f(m['instructions_baseline_noval'])}")
    elif m:
        lines.append(f"  M4F  single: {m['instructions_generated']} instructions per step ({m['source']})")
    else:
        lines.append("  M4F: not measured in this run (--quick reads the firmware report; none there)")
    for prec in ("double", "single"):
        x = cf.get(f"x86_{prec}")
        if x:
            lines.append(f"  x86  {prec}: Ir {x['ir_generated']:.1f} / {x['ir_baseline']:.1f} = {x['ir_ratio']:.3f}; "
                         f"ns {x['ns_generated']:.2f} / {x['ns_baseline']:.2f} = {x['ns_ratio']:.3f} (noisy); "
                         f"outputs bit-identical: {x['bitwise_identical_outputs']}")
    return lines + [""]


def check_args(args, sections: tuple) -> Path:
    """Options and --out checked (UsageError: exit 2) before anything runs; the JSON's path."""
    from derivation.cli import UsageError
    bad = set(sections) - set(SECTIONS)
    if bad or not sections:
        raise UsageError(f"--sections = {','.join(sections) or '(empty)'}: choose from {','.join(SECTIONS)}")
    for name, value, hi in (("--calls", args.calls, CALLS_MAX), ("--repeats", args.repeats, REPEATS_MAX)):
        if value is not None and not 1 <= value <= hi:
            raise UsageError(f"{name} = {value}: must be in 1..{hi}")
    if args.out is not None and args.out.is_dir():
        raise UsageError(f"--out = {args.out}: is a folder; --out names the JSON file")
    return args.out


def _scales(text: str | None) -> tuple | None:
    """--campaign-scales as a tuple of scenario counts (UsageError: exit 2)."""
    from derivation.cli import UsageError
    from derivation.params import SCENARIOS_MAX
    if text is None:
        return None
    try:
        scales = tuple(int(x) for x in text.split(","))
    except ValueError:
        scales = ()
    if not scales or not all(1 <= n <= SCENARIOS_MAX for n in scales):
        raise UsageError(f"--campaign-scales = {text[:80]}: comma-separated scenario counts in 1..{SCENARIOS_MAX}")
    return scales


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__.split("\n")[0], epilog=EPILOG)
    ap.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params TOML file (default: params/paper.toml)")
    ap.add_argument("--strict", action="store_true", help=STRICT_HELP)
    ap.add_argument("--calls", type=int, default=None,
                    help=f"timed calls per repeat of each step variant (default 1000000; --quick 20000; at most {CALLS_MAX})")
    ap.add_argument("--repeats", type=int, default=None,
                    help=f"timing repeats (default 7; --quick 5; at most {REPEATS_MAX})")
    ap.add_argument("--out", type=Path, default=None,
                    help="JSON output file (default: build/bench.json for params/paper.toml, "
                         "build/<params stem>/bench.json for any other file)")
    ap.add_argument("--quick", action="store_true",
                    help=f"smoke test: few calls, at most {QUICK_HORIZON:g} s of the closed loop, one run of each tool (callgrind "
                         "counts are the same as in a full run); the M4 section is read from the firmware report")
    ap.add_argument("--sections", default=",".join(SECTIONS),
                    help=f"comma-separated subset of {','.join(SECTIONS)} (default: all)")
    ap.add_argument("--campaign-scales", default=None, metavar="N,N,...",
                    help="scenario counts of the campaign section (default 10000,100000; add 1000000 for 10^6)")
    ap.add_argument("--keep-build", type=Path, default=None, metavar="DIR",
                    help="build in DIR and keep it (default: a temporary folder under build/bench/, or "
                         "build/<params stem>/bench/ for another file than params/paper.toml, removed)")
    args = ap.parse_args(argv)
    sections = tuple(s.strip() for s in args.sections.split(",") if s.strip())
    from derivation.cli import announce, check_out, default_out, load_for_run
    from derivation.report import write_atomic
    out = check_args(args, sections)
    scales = _scales(args.campaign_scales)
    if args.keep_build is not None:
        check_out(args.keep_build, "--keep-build")
    params = load_for_run(args.params, args.strict)
    if out is None:
        out = default_out(params, ROOT / "build" / "bench.json", "bench.json")
    check_out(out.parent, "--out's folder")
    announce(params)
    result = run(params, quick=args.quick, calls=args.calls, repeats=args.repeats, sections=sections,
                 keep=args.keep_build, campaign_scales=scales)
    write_atomic({out: json.dumps(result, indent=1, allow_nan=False) + "\n"})
    m = result["machine"]
    lines = [f"pam-ftc bench{' (quick)' if result['quick'] else ''}: {m['cpu']} ({m['cpus']} CPUs), load "
             f"{m['loadavg_start'][0]:.2f} -> {m['loadavg_end'][0]:.2f}; wall-clock numbers are noisy, "
             "instruction counts are not", ""]
    if result.get("step"):
        lines += step_table(result["step"], result["inputs"]) + [""]
    elif result.get("step_skipped"):
        lines += [f"Controller step: skipped: {result['step_skipped']}", ""]
    if result.get("closed_loop"):
        lines += loop_table(result["closed_loop"], result["inputs"]) + [""]
    if result.get("tools"):
        lines += tools_table(result["tools"]) + [""]
    if result.get("campaign"):
        from .campaign_scale import campaign_table
        lines += campaign_table(result["campaign"]) + [""]
    elif result.get("campaign_skipped"):
        lines += [f"Campaign at scale: skipped: {result['campaign_skipped']}", ""]
    lines += cost_floor_lines(result["cost_floor"])
    if result["targets"]:
        lines.append("Targets (goals, not assertions)")
        lines += [f"  [{'met' if t['met'] else 'NOT MET'}] {t['target']}: {t['detail']}" for t in result["targets"]]
        lines.append("")
    m4 = result["m4"]
    if m4.get("present") and "generated_single" in m4:        # measured in this run
        lines.append(f"Cortex-M4F (QEMU icount, {m4['reps']} repetitions per step), instructions per step, "
                     "median [min..max]:")
        for name in ("generated_single", "baseline_single", "baseline_single_noval"):
            if name in m4:
                x = m4[name]
                lines.append(f"  {name:22s} {x['median']:6.1f} [{x['min']:.1f}..{x['max']:.1f}]   "
                             f"{m4['variants'][name]}")
        lines.append(f"  ratio generated_single / baseline_single: {_f(m4['ratio_median'], '.3f')}")
    elif m4.get("present"):                                    # read from the same file's firmware report
        sm = m4.get("summary")
        x86 = (result.get("step") or {}).get("variants", {}).get("gen_single")
        text = (f"{sm['key']}: median {sm['median']} [{sm.get('min')}..{sm.get('max')}] instructions per step"
                if sm else "keys " + ", ".join(m4.get("instruction_counts") or ["none"]))
        if sm and x86:
            text += f" (x86-64 gen_single: {x86['callgrind']['ir_per_call']:.1f} Ir/call)"
        lines.append(f"Cortex-M4 ({m4['path']}): {text}")
    else:
        lines.append(f"Cortex-M4: {m4.get('note')}")
    lines.append(f"wrote {out}")
    print("\n".join(lines))
    ok = not result.get("step") or result["step"]["agreement_all_ok"]
    if not ok:
        print("error: the variants disagree on the outputs (see agreement in the JSON)", file=sys.stderr)
    return 0 if ok else 1


def cli(argv: list[str] | None = None) -> int:
    from derivation.cli import guarded
    return guarded("python -m bench", main, argv)


if __name__ == "__main__":
    sys.exit(cli())
