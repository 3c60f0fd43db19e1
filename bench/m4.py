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


def bench_m4(out: Path, params, trees: Trees, reps: int = 20) -> dict:
    """Instructions per step on the emulated Cortex-M4 (QEMU -icount, firmware/ PIL harness) for the
    generated single build and for the hand-written single baseline (bench/baseline/baseline.c with
    the same portable tanh), both driven by the same closed-loop sequence (the params file's SIL
    run) and cases (its gains)."""
    from firmware import tools as fw_tools
    from firmware.pil import pil
    try:
        fw_tools.require(cross=True, qemu=True, native=True)
    except fw_tools.MissingTool as exc:   # says what to install
        return {"present": False, "note": f"Cortex-M4 tools missing ({exc})"}
    GEN_SINGLE = trees.single   # noqa: N806 (the params file's single tree)

    def shim(name: str, entry: str, source: Path, defines: str = "") -> Path:
        """pam_ftc.c whose pam_ftc_step is `entry` of `source`, beside the generated init/defaults."""
        path = out / f"{name}_src" / "pam_ftc.c"
        path.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(GEN_SINGLE / "pam_ftc.h", path.parent / "pam_ftc.h")
        path.write_text(f"/* {entry} as pam_ftc_step, beside the generated init/defaults (bench only) */\n"
                        "#define pam_ftc_step pam_ftc_step_generated\n"
                        f"#include \"{GEN_SINGLE / 'pam_ftc.c'}\"\n#undef pam_ftc_step\n"
                        f"{defines}#define {entry} pam_ftc_step\n#include \"{source}\"\n")
        return path
    baseline, baseline_c = "#define BL_SINGLE 1\n", ROOT / "bench" / "baseline" / "baseline.c"
    variants = (("generated_single", GEN_SINGLE / "pam_ftc.c"),
                ("baseline_single", shim("baseline_single", "bl_step", baseline_c, baseline)),
                ("generated_single_core", shim("generated_single_core", "bench_gen_core_step", BENCH / "gen_core.c",
                                               "#define BENCH_GEN_CORE_INCLUDED_ALREADY 1\n")),
                ("baseline_single_noval", shim("baseline_single_noval", "bl_step_noval", baseline_c, baseline)))
    res = {"present": True, "reps": reps,
           "variants": {"generated_single": f"{os.path.relpath(GEN_SINGLE, ROOT)} pam_ftc_step (full contract)",
                        "baseline_single": "bench/baseline bl_step (full contract)",
                        "generated_single_core": "generated numeric core alone, no checks (bench/gen_core.c)",
                        "baseline_single_noval": "bench/baseline bl_step_noval, no checks"}}
    for name, src in variants:
        rep = pil(out / name, params, source=src, reps=reps, trace_steps=0)
        ins = rep.get("instructions", {})
        res[name] = {k: ins.get(k) for k in ("median", "max", "min", "mean")}
        res[name]["bit_identical_with_x86"] = rep.get("bit_identical")
    g, b = res["generated_single"]["median"], res["baseline_single"]["median"]
    res["ratio_median"] = g / b if g and b else None
    gc, bc = res["generated_single_core"]["median"], res["baseline_single_noval"]["median"]
    res["ratio_median_core"] = gc / bc if gc and bc else None
    return res


def m4_targets(m4: dict) -> list[dict]:
    if not m4.get("present") or "generated_single" not in m4:
        return []
    g, b = m4["generated_single"]["median"], m4["baseline_single"]["median"]
    return [{"target": "gen_single M4 instructions <= 1.10 x baseline_single (Cortex-M4, QEMU icount)",
             "value": g / b, "goal": 1.10, "met": g / b <= 1.10, "detail": f"median {g:.1f} vs {b:.1f}"},
            {"target": "gen_single <= 150 instructions per step on the M4, tanh included", "value": g,
             "goal": 150.0, "met": g <= 150, "detail": f"median {g:.1f}, max {m4['generated_single']['max']:.1f}"}
            ] + ([{"target": "gen_single_core (no checks) <= 150 instructions per step on the M4, tanh included",
                   "value": m4["generated_single_core"]["median"], "goal": 150.0,
                   "met": m4["generated_single_core"]["median"] <= 150,
                   "detail": f"median {m4['generated_single_core']['median']:.1f} vs baseline_single_noval "
                             f"{m4['baseline_single_noval']['median']:.1f}"}] if "generated_single_core" in m4 else [])
