"""Benchmarks of the generated controller (`python -m bench`, see bench/__main__.py).

Six sections, measured in one run and written to one JSON file:

step         the controller step in C: callgrind instructions per call (deterministic, the
             comparison that matters) and median ns per call (noisy on a shared machine: median of
             repeats, min/max reported) for the generated builds, hand-written baselines
             (bench/baseline/baseline.c), CasADi's own emitted C and SymPy's ccode+cse, all compiled
             with the same flags and driven by the same C harness (bench/harness.c) through the same
             1024 records of the params file's closed loop. Every variant's outputs are checked against
             the independent oracle (tests/oracle.py) before anything is timed, and the validating
             variants' error codes against the generated code's on a set of invalid inputs. The law
             is the file's (regressor, discretization, robust term, saturation; CasADi's and SymPy's
             C with its constants b, eps_w, u_max bound); the hand-written baselines implement
             paper/euler with the paper's robust term and no saturation (for another law: shown,
             not required to agree).
closed_loop  the params file's horizon at its rate 1/ts: the SIL loop (generated C in a Python loop), CasADi's RK4
             loop, SciPy solve_ivp of the oracle's continuous closed loop, the same SIL loop
             entirely in C (bench/sil_loop.c) and the oracle's own sampled loop (the file's robust
             term and saturation), with their agreement.
tools        wall time of `python -m codegen` and `python -m derivation` on the same params file.
m4           instructions per step on the emulated Cortex-M4 (firmware/ PIL harness), or what the
             firmware report of the same params file says (--quick).
cost_floor   the cost-floor goals: the M4F instructions per step against 150, and generated/baseline
             instruction ratios on x86 and the M4F against 1.05.
campaign     the fault campaign at 10^4 and 10^5 scenarios (short horizon, stated): scenarios per second
             per core and peak RSS of client and workers (bench/campaign_scale.py; not with --quick, and
             skipped, with one line saying so, for a file without [campaign]).

The generated C is the tree of the params file (codegen.emit.tree_for: generated/ for
params/paper.toml, build/<stem>/ for any other file); every number of the scenario comes from it.

The generated step and the baselines have the set-gains API: the gains are
validated and their constants precomputed once, by pam_ftc_set_gains / bl_set_gains before the
records are stepped, and the step (what is counted and timed) checks only what changes per sample.
The targets of that item: <= 150 M4F instructions per step (median, full per-sample contract) and
generated / baseline <= 1.05 in callgrind Ir and ns on x86 and in QEMU icount on the M4F.

Wall-clock ratios are against a baseline timed in the same run, interleaved with it, never
absolute thresholds. Nothing here asserts a timing.

Modules: base (paths, flags, names, tolerances), variants (the step variants, the peers' C),
records (records, cases, probes, oracle outputs, agreement), compile (harness builds, callgrind,
timing), step, loop, m4 (the sections); this file: tools, targets, machine and run().
"""
from __future__ import annotations

import contextlib
import datetime
import hashlib
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .base import (BASELINE_LAW, BENCH, CFLAGS, GAIN_NAMES, LAW_KEYS, LDFLAGS, LIBS, N_RECORDS,  # noqa: F401
                   OUTPUT_NAMES, RECORD_NAMES, ROOT, SCHEMA, TOL, Trees, _stats, law, law_label, log, rate, shown)
from .compile import (_run, build_variant, callgrind, compile_exe, defined_symbols,  # noqa: F401
                      harness_outputs, time_once)
from .loop import bench_closed_loop
from .m4 import GOAL_M4_INSTRUCTIONS, GOAL_RATIO, bench_m4, m4_report, m4_section, m4_targets  # noqa: F401
from .records import (compare_cases, componentwise_error, make_cases, make_probes,  # noqa: F401
                      make_records, normwise_error, oracle_outputs, oracle_variant, write_cases, write_records)
from .step import NothingToTime, bench_step, usable_records  # noqa: F401
from .variants import Variant, emit_casadi, emit_sympy, null_variant, peer_constants, variants  # noqa: F401


def bench_tools(params, repeats: int) -> dict:
    out = {}
    for name, args in (("codegen", ["-m", "codegen", "--params", shown(params.path)]),
                       ("derivation", ["-m", "derivation", "--quiet", "--params", shown(params.path)])):
        times = []
        for _ in range(repeats):
            with tempfile.TemporaryDirectory(prefix=f"bench-{name}-") as tmp:
                log(f"wall time: python {' '.join(args)} --out <tmp> ...")
                t0 = time.perf_counter()
                _run([sys.executable, *args, "--out", tmp], cwd=ROOT)
                times.append(time.perf_counter() - t0)
        out[name] = {"command": f"python {' '.join(args)} --out <tmp>", "repeats": repeats, "seconds": _stats(times)}
    return out


def targets(step: dict | None, loop: dict | None) -> list[dict]:
    t = []
    if step:
        v = step["variants"]
        ir = {k: x["callgrind"]["ir_per_call"] for k, x in v.items()}
        ns = {k: x["time"]["ns_per_call"]["median"] for k, x in v.items()}
        lw = step.get("law", {})
        other = ("" if lw.get("baselines_apply", True) else
                 f" (the baseline computes {lw['baselines_label']}; the file's law is {lw['params_label']})")
        for gen, base in (("gen_double", "baseline_double"), ("gen_single", "baseline_single")):
            r = ir[gen] / ir[base]
            t.append({"target": f"{gen} instructions <= {GOAL_RATIO} x {base} (x86-64, callgrind Ir)", "value": r,
                      "goal": GOAL_RATIO, "met": r <= GOAL_RATIO,
                      "detail": f"{ir[gen]:.1f} vs {ir[base]:.1f} Ir/call" + other})
            r = ns[gen] / ns[base]
            t.append({"target": f"{gen} time <= {GOAL_RATIO} x {base} (x86-64, median ns, interleaved runs)",
                      "value": r, "goal": GOAL_RATIO, "met": r <= GOAL_RATIO,
                      "detail": f"{ns[gen]:.2f} vs {ns[base]:.2f} ns/call, harness loop included; wall clock on a "
                                "shared machine: noisy" + other})
        for peer in ("casadi_emitted", "sympy_cse"):
            r = ir["gen_double"] / ir[peer]
            t.append({"target": f"gen_double fewer instructions than {peer}", "value": r, "goal": 1.0,
                      "met": ir["gen_double"] < ir[peer],
                      "detail": f"{ir['gen_double']:.1f} vs {ir[peer]:.1f} Ir/call (gen_double validates and takes "
                                "its gains' constants from the state; the peer validates nothing and takes the "
                                "gains every call)"})
    if loop:
        r = loop["runs"]
        for ref in ("scipy_lsoda", "scipy_rk45"):
            for run in ("sil", "sil_c"):
                s = r.get(run, {}).get(f"speedup_vs_{ref}")
                if s is None:         # the run or its reference failed (a diverging loop)
                    continue
                t.append({"target": f"{run} >= 1000 x faster than {ref}", "value": s, "goal": 1000.0,
                          "met": s >= 1000.0, "detail": f"{s:.3g}x; missing factor {1000.0 / s:.3g}"
                          if s < 1000 else f"{s:.3g}x"})
    return t


def cost_floor(step: dict | None, m4: dict) -> dict:
    """The cost floor in one place: the M4F instructions per step of the generated single build
    against 150, and generated / baseline on x86 (Ir, ns) and on the M4F (icount) against 1.05."""
    out = {"goal_m4_instructions": GOAL_M4_INSTRUCTIONS, "goal_ratio": GOAL_RATIO}
    if step:
        v = step["variants"]
        for prec in ("double", "single"):
            g, b = v[f"gen_{prec}"], v[f"baseline_{prec}"]
            out[f"x86_{prec}"] = {
                "ir_generated": g["callgrind"]["ir_per_call"], "ir_baseline": b["callgrind"]["ir_per_call"],
                "ir_ratio": g["callgrind"]["ir_per_call"] / b["callgrind"]["ir_per_call"],
                "ns_generated": g["time"]["ns_per_call"]["median"], "ns_baseline": b["time"]["ns_per_call"]["median"],
                "ns_ratio": g["time"]["ns_per_call"]["median"] / b["time"]["ns_per_call"]["median"],
                "bitwise_identical_outputs": b["agreement"].get("vs_generated", {}).get("bitwise_identical")}
    if m4.get("present") and "generated_single" in m4:
        out["m4f_single"] = {"instructions_generated": m4["generated_single"]["median"],
                             "instructions_baseline": m4["baseline_single"]["median"],
                             "instructions_baseline_noval": m4.get("baseline_single_noval", {}).get("median"),
                             "ratio": m4["ratio_median"], "source": "measured in this run (QEMU icount)"}
    elif m4.get("present") and m4.get("summary"):
        out["m4f_single"] = {"instructions_generated": m4["summary"].get("median"),
                             "source": f"{m4['path']} {m4['summary']['key']} (no baseline there: ratio not known)"}
    return out


def machine() -> dict:
    model = ""
    with contextlib.suppress(OSError):
        m = re.search(r"^model name\s*:\s*(.*)$", Path("/proc/cpuinfo").read_text(), re.M)
        model = m.group(1) if m else ""

    def version(cmd):
        with contextlib.suppress(Exception):
            return subprocess.run(cmd, capture_output=True, text=True).stdout.splitlines()[0]
        return None
    import casadi
    import scipy
    import sympy
    return {"platform": platform.platform(), "machine": platform.machine(), "cpu": model,
            "cpus": os.cpu_count(), "loadavg_start": list(os.getloadavg()), "python": platform.python_version(),
            "gcc": version(["gcc", "--version"]), "valgrind": version(["valgrind", "--version"]),
            "casadi": casadi.__version__, "sympy": sympy.__version__, "scipy": scipy.__version__,
            "numpy": np.__version__}


def _digest(paths) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(Path(p).read_bytes())
    return h.hexdigest()


QUICK_HORIZON = 2.0     # s: --quick runs at most this much of the closed loop


def run(params, quick: bool = False, calls: int | None = None, repeats: int | None = None,
        sections: tuple = ("step", "closed_loop", "tools"), keep: Path | None = None,
        campaign_scales: tuple | None = None) -> dict:
    """Every requested section for one params file (derivation.cli.load_checked)."""
    trees = Trees.of(params)
    calls = calls or (20_000 if quick else 1_000_000)
    repeats = repeats or (5 if quick else 7)

    def digest() -> dict:
        return {"c": _digest([trees.double / "pam_ftc.c", trees.double / "pam_ftc.h"]),
                "c_f32": _digest([trees.single / "pam_ftc.c", trees.single / "pam_ftc.h"])}
    result = {"schema": SCHEMA, "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "quick": quick, "machine": machine(),
              "inputs": {"params": shown(params.path), "params_sha256": params.sha256,
                         "scenario": params.scenario.name, "ts": params.simulation.ts,
                         "rate": rate(params.simulation.ts), "horizon": params.simulation.horizon,
                         "controller": dict(zip(LAW_KEYS, law(params))),
                         "generated": {"c": shown(trees.double), "c_f32": shown(trees.single)},
                         "generated_sha256": digest()},
              "sections": list(sections)}
    from derivation.cli import BUILD, is_reference, stem
    build = BUILD / "bench" if is_reference(params) else BUILD / stem(params) / "bench"
    build.mkdir(parents=True, exist_ok=True)
    work = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="run-", dir=build))
    work.mkdir(parents=True, exist_ok=True)
    try:
        try:
            result["step"] = bench_step(params, work, calls, repeats, trees) if "step" in sections else None
        except NothingToTime as exc:
            log(f"step section skipped: {exc}")
            result["step"], result["step_skipped"] = None, str(exc)
        horizon = min(QUICK_HORIZON, params.simulation.horizon) if quick else params.simulation.horizon
        result["closed_loop"] = (bench_closed_loop(params, work, horizon, 2 if quick else 3, trees)
                                 if "closed_loop" in sections else None)
        result["tools"] = bench_tools(params, 1 if quick else 3) if "tools" in sections else None
        from .campaign_scale import SCALES, bench_campaign       # the campaign at scale; skipped by --quick
        at_scale = "campaign" in sections and not quick
        if at_scale and params.campaign is None:                 # the campaign needs [campaign]; the rest runs
            at_scale, result["campaign_skipped"] = False, f"{Path(params.path).name} has no [campaign] section"
        result["campaign"] = bench_campaign(params, campaign_scales or SCALES) if at_scale else None
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)
    end = digest()
    result["inputs"]["generated_changed_during_run"] = end != result["inputs"]["generated_sha256"]
    if result["inputs"]["generated_changed_during_run"]:
        log("warning: the generated C changed while the benchmark ran; the numbers mix two versions")
    result["m4"] = (bench_m4(build / "m4", params, trees) if ("m4" in sections and not quick)
                    else m4_section(m4_report(params), params))
    result["targets"] = targets(result["step"], result["closed_loop"]) + m4_targets(result["m4"])
    result["cost_floor"] = cost_floor(result["step"], result["m4"])
    result["machine"]["loadavg_end"] = list(os.getloadavg())
    return result
