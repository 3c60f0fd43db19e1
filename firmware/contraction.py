"""`make pil`'s informational run: the single build compiled with the compiler's defaults, as a
firmware project that copies pam_ftc.c into its tree without the README's flags gets it: -O2 and
the core's flags only, so no -std (GCC: gnu17, whose default is -ffp-contract=fast: a*b + c fused
into one FMA on the M4F) and no -ffp-contract=off. The harness runs the same closed loop and
single-step cases, and the outputs are compared with the x86 reference (built with
-ffp-contract=off). It reports; it does not fail pil.
"""
from __future__ import annotations

from pathlib import Path

from . import analysis
from .tools import HARNESS_FLAGS, SRC, Build

# Only what a firmware project without our flags would certainly pass: the core, -O2, warnings.
DEFAULT_FLAGS = ("-O2",)
FMA_MNEMONICS = ("vfma", "vfms", "vfnma", "vfnms")
GROUPS = {"v": ("v",), "s": ("s",), "p_hat": ("p_hat0", "p_hat1", "p_hat2"),
          "g_hat": ("g_hat0", "g_hat1", "g_hat2", "g_hat3")}


def fma_count(elf: Path) -> dict[str, int]:
    """Fused multiply-adds (vfma/vfms/vfnma/vfnms) per pam_ftc_* function of the ELF."""
    funcs = analysis.disassemble(elf)
    return {name: n for name, f in funcs.items() if name.startswith("pam_ftc_")
            and (n := sum(1 for _, m, _ in f.insns if m.split(".")[0] in FMA_MNEMONICS))}


def summary(c: dict) -> dict:
    """compare()'s result in the terms of the README: differing outputs and steps, max ulp of v,
    s and the estimates."""
    if not c.get("same_shape"):
        return {"same_shape": False}
    per = c["per_output"]
    return {"same_shape": True, "steps": c["rows"], "outputs": c["outputs"],
            "differing_outputs": c["differing_outputs"], "differing_steps": c["differing_rows"],
            "rc_mismatches": c["rc_mismatches"],
            "max_ulp": {g: max(per[o]["max_ulp"] for o in outs) for g, outs in GROUPS.items()},
            "nan_mismatches": sum(v["nan_mismatches"] for v in per.values()),
            "per_output": per, "first_rows": c["first_rows"][:5]}


def contraction(out: Path, source: Path, staged: Path, x86, timeout: float) -> dict:
    """Build the host-default image, run it on the staged inputs, compare with x86's results."""
    from .pil import compare, icount_summary, run_target, stage
    b = Build(out, source)
    ctl = b.cc(source, ("-Wall", "-Wextra"), "pam_ftc", opt=DEFAULT_FLAGS)
    elf = b.link("pil_contract", [b.startup(), b.cc(SRC / "pil_main.c", HARNESS_FLAGS), ctl])
    run = out / "run"
    stage(run, staged)
    m4 = run_target(elf, run, timeout)
    fmas = fma_count(elf)
    rep = {"flags": [*b.target.cpu_flags, *DEFAULT_FLAGS, "-Wall", "-Wextra"],
           "compile_command": b.commands["pam_ftc"], "elf": str(elf), "results": str(run),
           "fma_instructions": sum(fmas.values()), "fma_by_function": fmas,
           "sequence": summary(compare(m4.seq, x86.seq)), "cases": summary(compare(m4.cases, x86.cases)),
           "note": "informational: the controller built with the compiler's defaults (no -std, so gnu17 "
                   "and -ffp-contract=fast; no -ffp-contract=off); the closed loop carries its own "
                   "state, so its differences accumulate; each single step starts from the same state"}
    if m4.icount:
        rep["instructions"] = {k: v for k, v in icount_summary(m4.icount).items()
                               if k in ("median", "max", "min", "mean", "n", "reps")}
    return rep


def print_contraction(c: dict) -> None:
    print(f"  host-default build of the controller ({' '.join(c['flags'])}): "
          f"{c['fma_instructions']} FMAs in pam_ftc_*; against x86 (informational):")
    for part, what in (("sequence", "closed loop"), ("cases", "single steps")):
        s = c[part]
        if not s.get("same_shape"):
            print(f"    {what}: row counts differ")
            continue
        ulp = ", ".join(f"{g} {u}" for g, u in s["max_ulp"].items())
        print(f"    {what}: {s['differing_outputs']} of {s['outputs']} outputs differ (in "
              f"{s['differing_steps']} of {s['steps']} steps), max ulp {ulp}; return-code "
              f"mismatches {s['rc_mismatches']}")
    if "instructions" in c:
        print(f"    instructions per step: median {c['instructions']['median']:.1f}, "
              f"max {c['instructions']['max']:.1f}")
