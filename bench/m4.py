"""Section 4: instructions per step on the emulated Cortex-M4, measured or read from the firmware report."""
from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

from .base import BENCH, ROOT, Trees, shown


def _find_sections(obj, pattern=re.compile(r"instr|icount|cycle", re.I), path=""):
    found = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            p = f"{path}.{k}" if path else str(k)
            if pattern.search(str(k)):
                found[p] = v
            else:
                found.update(_find_sections(v, pattern, p))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            found.update(_find_sections(v, pattern, f"{path}[{i}]"))
    return found


def m4_report(params) -> Path:
    """The firmware report of the same params file: build/firmware/report.json for the reference,
    build/<stem>/firmware/report.json otherwise (firmware.tools.out_for)."""
    from derivation.cli import default_out
    return default_out(params, ROOT / "build" / "firmware", "firmware") / "report.json"


def m4_section(report: Path, params=None) -> dict:
    """What the Cortex-M4 PIL run's report (python -m firmware pil, another job) says about
    instructions; with ``params``, only if its sections were computed for that params file."""
    rel = os.path.relpath(report, ROOT)
    if not report.exists():
        how = f" --params {shown(params.path)}" if params is not None else ""
        return {"present": False, "path": rel, "note": f"absent: run python -m firmware pil{how} to produce it"}
    try:
        data = json.loads(report.read_text())
    except (OSError, ValueError) as exc:
        return {"present": False, "path": rel, "note": f"unreadable: {exc}"}
    if params is not None and isinstance(data, dict):
        data = {k: v for k, v in data.items()
                if isinstance(v, dict) and v.get("params", {}).get("sha256") == params.sha256}
        if not data:
            return {"present": False, "path": rel,
                    "note": f"computed for another params file than {shown(params.path)} (or before reports "
                            f"named theirs): run python -m firmware pil --params {shown(params.path)}"}
    sections = _find_sections(data)
    summary = next(({"key": k, **{m: v[m] for m in ("median", "min", "max", "mean", "n") if m in v}}
                    for k, v in sections.items() if isinstance(v, dict) and "median" in v), None)
    return {"present": True, "path": rel, "instruction_counts": sections or None, "summary": summary,
            "top_level_keys": sorted(data) if isinstance(data, dict) else None,
            "note": None if sections else "no key matching instr|icount|cycle found"}


GOAL_M4_INSTRUCTIONS = 150.0   # per step, median, full per-sample contract (CMSIS-DSP's cost with our validation)
GOAL_RATIO = 1.05              # generated / hand-written baseline, x86 and M4: the generator costs at most 5 %


def shim_source(name: str, entry: str, out: Path, generated: Path) -> Path:
    """A pam_ftc.c for the firmware's harnesses whose pam_ftc_set_gains and pam_ftc_step are
    bench/baseline's bl_set_gains and ``entry``, beside the generated file's defaults; its
    pam_ftc_init is the generated init (the params file's p_hat(0), G_hat(0)) followed by
    bl_set_gains (the baseline's constants in k[] and its ready mark)."""
    baseline_c = BENCH / "baseline" / "baseline.c"
    path = out / f"{name}_src" / "pam_ftc.c"
    path.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(generated / "pam_ftc.h", path.parent / "pam_ftc.h")
    renamed = ("pam_ftc_init", "pam_ftc_set_gains", "pam_ftc_step")
    path.write_text(
        f"/* bench/baseline {entry} as pam_ftc_step, bl_set_gains as pam_ftc_set_gains, beside the generated\n"
        " * defaults and init (bench only; python -m bench, bench/m4.py) */\n"
        + "".join(f"#define {f} {f}_generated\n" for f in renamed)
        + f"#include \"{generated / 'pam_ftc.c'}\"\n"
        + "".join(f"#undef {f}\n" for f in renamed)
        + "#define BL_SINGLE 1\n#define bl_set_gains pam_ftc_set_gains\n"
        + f"#define {entry} pam_ftc_step\n#include \"{baseline_c}\"\n\n"
        "int pam_ftc_init(pam_ftc_state *st, const pam_ftc_gains *g)\n{\n"
        "    int rc = pam_ftc_init_generated(st, g);\n"
        "    return (rc == PAM_FTC_OK) ? pam_ftc_set_gains(st, g) : rc;\n}\n")
    return path


def bench_m4(out: Path, params, trees: Trees, reps: int = 40) -> dict:
    """Instructions per step on the emulated Cortex-M4F (QEMU -icount, firmware/ PIL harness: the
    median over the params file's SIL sequence, each step timed ``reps`` times) for the generated
    single build and for the hand-written single baseline (bench/baseline/baseline.c with the same
    portable tanh; its arithmetic alone, bl_step_noval, as the no-checks floor), all with the gains
    set once by the set-gains call and the step doing the full per-sample contract."""
    from firmware import tools as fw_tools
    from firmware.pil import pil
    try:
        fw_tools.require(cross=True, qemu=True, native=True)
    except fw_tools.MissingTool as exc:   # says what to install
        return {"present": False, "note": f"Cortex-M4 tools missing ({exc})"}
    GEN_SINGLE = trees.single   # noqa: N806 (the params file's single tree)
    variants = (("generated_single", GEN_SINGLE / "pam_ftc.c"),
                ("baseline_single", shim_source("baseline_single", "bl_step", out, GEN_SINGLE)),
                ("baseline_single_noval", shim_source("baseline_single_noval", "bl_step_noval", out, GEN_SINGLE)))
    res = {"present": True, "reps": reps,
           "method": "firmware.pil: SysTick under QEMU -icount shift=0 (1 tick = 40 instructions), each step of "
                     "the sequence repeated reps times from the same state, loop overhead subtracted; "
                     "median over the sequence",
           "variants": {"generated_single": f"{os.path.relpath(GEN_SINGLE, ROOT)} pam_ftc_step (full contract)",
                        "baseline_single": "bench/baseline bl_step (full contract)",
                        "baseline_single_noval": "bench/baseline bl_step_noval, no checks (the floor)"},
           "dropped": {"generated_single_core": "the generated file no longer has a separate numeric core "
                                                "(pam_ftc_core): see bench/variants.py DROPPED"}}
    for name, src in variants:
        rep = pil(out / name, params, source=src, reps=reps, trace_steps=0)
        ins = rep.get("instructions", {})
        res[name] = {k: ins.get(k) for k in ("median", "max", "min", "mean")}
        res[name]["bit_identical_with_x86"] = rep.get("bit_identical")
        res[name]["rc_identical_with_x86"] = rep.get("rc_identical")
    g, b = res["generated_single"]["median"], res["baseline_single"]["median"]
    res["ratio_median"] = g / b if g and b else None
    return res


def m4_targets(m4: dict) -> list[dict]:
    if not m4.get("present") or "generated_single" not in m4:
        return []
    g, b = m4["generated_single"]["median"], m4["baseline_single"]["median"]
    return [{"target": f"gen_single <= {GOAL_M4_INSTRUCTIONS:.0f} instructions per step on the M4F (QEMU icount, "
                       "median, full per-sample contract, tanh included)", "value": g,
             "goal": GOAL_M4_INSTRUCTIONS, "met": g <= GOAL_M4_INSTRUCTIONS,
             "detail": f"median {g:.1f}, max {m4['generated_single']['max']:.1f}; baseline_single_noval (no checks) "
                       f"{m4['baseline_single_noval']['median']:.1f}"},
            {"target": f"gen_single M4F instructions <= {GOAL_RATIO} x baseline_single (QEMU icount, median)",
             "value": g / b, "goal": GOAL_RATIO, "met": g / b <= GOAL_RATIO,
             "detail": f"median {g:.1f} vs {b:.1f}"}]
