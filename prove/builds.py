"""Which build folders to prove, and whether each is what the harness was written for.

A build folder holds pam_ftc.h and pam_ftc.c as python -m codegen writes them. The harness
(prove/harness/contract.c) gives contracts to the static helpers of today's generated step, so a
build whose names differ (another --prefix, a variant with other helpers) is refused with a message
rather than half proven.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from .frama import ToolError

ROOT = Path(__file__).resolve().parent.parent
# the static helpers contract.c names, per precision
HELPERS_ALL = ("pam_ftc_all_finite", "pam_ftc_gains_valid", "pam_ftc_diagnose", "pam_ftc_tail", "pam_ftc_slow")
HELPERS_SINGLE = ("pam_ftc_tanhf", "pam_ftc_fabsf", "pam_ftc_sqrtf")
API = ("pam_ftc_step", "pam_ftc_set_gains", "pam_ftc_init", "pam_ftc_gains_default", "pam_ftc_valve_voltages")


@dataclass(frozen=True)
class Build:
    """One build folder: its name (c, c_f32), path and precision."""
    name: str
    path: Path
    single: bool


def check(name: str, root: Path) -> Build:
    """The build root/name, or a ToolError saying why the harness cannot prove it."""
    path = (root / name).resolve()
    header, source = path / "pam_ftc.h", path / "pam_ftc.c"
    if not header.is_file() or not source.is_file():
        raise ToolError(f"{path}: no pam_ftc.h and pam_ftc.c (generate them with python -m codegen)")
    h = header.read_text(errors="replace")
    if re.search(r"typedef\s+float\s+pam_ftc_real\s*;", h):
        single = True
    elif re.search(r"typedef\s+double\s+pam_ftc_real\s*;", h):
        single = False
    else:
        raise ToolError(f"{header}: no `typedef float|double pam_ftc_real;`")
    c = source.read_text(errors="replace")
    missing = [f for f in API + HELPERS_ALL + (HELPERS_SINGLE if single else ())
               if not re.search(rf"\b{f}\s*\(", c)]
    if missing:
        raise ToolError(f"{source}: no {', '.join(missing)}: prove/harness/contract.c is written for the "
                        "default names and helpers of today's generator (update the harness with it)")
    return Build(name, path, single)


def generated_root(params: Path | None, strict: bool = False) -> Path:
    """generated/ for the reference params (or none given), else the tree codegen renders for them
    (after the file's plausibility warnings; ``strict`` refuses it on any)."""
    if params is None:
        return ROOT / "generated"
    from codegen.emit import tree_for
    from derivation.cli import announce, load_for_run
    loaded = load_for_run(params, strict)
    announce(loaded)
    return tree_for(loaded)
