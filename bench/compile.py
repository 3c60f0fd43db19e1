"""Compiling and running the C harness: executables, outputs, callgrind counts, wall-clock timing."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from .base import BENCH, CFLAGS, LDFLAGS, LIBS
from .variants import Variant


def _cc() -> str:
    cc = shutil.which("gcc")
    if cc is None:
        raise RuntimeError("gcc not found on PATH")
    return cc


def _run(cmd: list, **kw) -> subprocess.CompletedProcess:
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if p.returncode != 0:
        raise RuntimeError(f"command failed ({p.returncode}): {' '.join(map(str, cmd))}\n{p.stdout}\n{p.stderr}")
    return p


def compile_exe(name: str, units: list[tuple[Path, tuple, tuple]], work: Path) -> Path:
    """Compile each (source, includes, defines) to its own object with CFLAGS and link them."""
    cc, objs = _cc(), []
    (work / "obj").mkdir(parents=True, exist_ok=True)
    for k, (src, inc, defs) in enumerate(units):
        obj = work / "obj" / f"{name}_{k}_{Path(src).stem}.o"
        _run([cc, *CFLAGS, *(f"-I{i}" for i in inc), *(f"-D{d}" for d in defs), "-c", src, "-o", obj])
        objs.append(obj)
    exe = work / "bin" / name
    exe.parent.mkdir(parents=True, exist_ok=True)
    _run([cc, *CFLAGS, *LDFLAGS, *objs, "-o", exe, *LIBS])
    return exe


def build_variant(v: Variant, work: Path) -> Path:
    harness_defs = {"api": ("BENCH_KIND_API", f"BENCH_STEP={v.entry}", f"BENCH_SET_GAINS={v.set_gains}"),
                    "casadi": ("BENCH_KIND_CASADI",), "sympy": ("BENCH_KIND_SYMPY",)}[v.kind]
    units = [(BENCH / "harness.c", v.include, harness_defs)]
    units += [(src, v.include, v.defines) for src in v.sources]
    return compile_exe(v.name, units, work)


def defined_symbols(exe: Path) -> list[str]:
    nm = shutil.which("nm")
    if nm is None:
        return []
    p = subprocess.run([nm, "--defined-only", str(exe)], capture_output=True, text=True)
    return sorted({ln.split()[-1] for ln in p.stdout.splitlines() if re.match(r"^\S+ [Tt] ", ln)})


def harness_outputs(exe: Path, mode: str, infile: Path, work: Path) -> np.ndarray:
    out = work / f"{exe.name}.{mode}.out"
    _run([exe, mode, infile, out])
    return np.fromfile(out, dtype="<f8").reshape(-1, 10)


def callgrind(exe: Path, entry: str, records: Path, work: Path, passes: int = 1, toggle: bool = True) -> dict:
    """Instructions (Ir) executed inside ``entry`` and its callees, over ``passes`` x n calls."""
    vg = shutil.which("valgrind")
    if vg is None:
        raise RuntimeError("valgrind not found on PATH (apt-get install valgrind)")
    outf = work / f"callgrind.{exe.name}.{passes}.{'t' if toggle else 'a'}.out"
    cmd = [vg, "--tool=callgrind", f"--callgrind-out-file={outf}", "--dump-instr=no", "--dump-line=no",
           "--compress-strings=no", "--compress-pos=no"]
    if toggle:
        cmd += ["--collect-atstart=no", f"--toggle-collect={entry}"]
    p = _run([*cmd, exe, "count", records, passes])
    calls = int(re.search(r"^calls (\d+)", p.stdout, re.M).group(1))
    text = outf.read_text()
    m = re.search(r"^totals:\s+(\d+)", text, re.M) or re.search(r"^summary:\s+(\d+)", text, re.M)
    ir = int(m.group(1))
    return {"ir_total": ir, "calls": calls, "ir_per_call": ir / calls if calls else None}


def time_once(exe: Path, records: Path, calls: int) -> float:
    p = _run([exe, "time", records, calls])
    return float(re.search(r"^ns_per_call (\S+)", p.stdout, re.M).group(1))
