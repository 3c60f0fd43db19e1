"""Benchmarks of the generated controller (`python -m bench`, see bench/__main__.py).

Four sections, measured in one run and written to one JSON file:

step         the controller step in C: callgrind instructions per call (deterministic, the
             comparison that matters) and median ns per call (noisy on a shared machine: median of
             repeats, min/max reported) for the generated builds, hand-written baselines
             (bench/baseline/baseline.c), CasADi's own emitted C and SymPy's ccode+cse, all compiled
             with the same flags and driven by the same C harness (bench/harness.c) through the same
             1024 records of the params file's closed loop. Every variant's outputs are checked against
             the independent oracle (tests/oracle.py) before anything is timed, and the validating
             variants' error codes against the generated code's on a set of invalid inputs.
closed_loop  the params file's horizon at its rate 1/ts: the SIL loop (generated C in a Python loop), CasADi's RK4
             loop, SciPy solve_ivp of the oracle's continuous closed loop, and the same SIL loop
             entirely in C (bench/sil_loop.c), with their agreement.
tools        wall time of `python -m codegen` and `python -m derivation` on the same params file.
m4           instructions per step on the emulated Cortex-M4 (firmware/ PIL harness), or what the
             firmware report of the same params file says (--quick).

The generated C is the tree of the params file (codegen.emit.tree_for: generated/ for
params/paper.toml, build/<stem>/ for any other file); every number of the scenario comes from it.

Wall-clock ratios are against a baseline timed in the same run, interleaved with it, never
absolute thresholds. Nothing here asserts a timing.
"""
from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import datetime
import hashlib
import json
import math
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BENCH = Path(__file__).resolve().parent

SCHEMA = "pam-ftc-bench/1"
CFLAGS = ("-O2", "-ffp-contract=off", "-std=c99")
# Bind libm at load time: otherwise the first tanh call's lazy PLT resolution (~thousands of
# instructions of ld.so) would be counted inside the step function by callgrind.
LDFLAGS = ("-Wl,-z,now",)
LIBS = ("-lm",)
N_RECORDS = 1024
GAIN_NAMES = ("lambda_s", "gamma0", "gamma1", "gamma2", "h1", "h2", "eps_v", "ts")
RECORD_NAMES = ("x1", "x2", "yd", "yd_dot", "yd_ddot", "p_hat0", "p_hat1", "p_hat2",
                "g_hat0", "g_hat1", "g_hat2", "g_hat3")
OUTPUT_NAMES = ("v", "s", "p_hat_next0", "p_hat_next1", "p_hat_next2",
                "g_hat_next0", "g_hat_next1", "g_hat_next2", "g_hat_next3")
# Agreement criteria. Double: componentwise relative error |a - b|/max(|a|, |b|) <= 1e-12 for every
# output of every record. Single: normwise, max_i |a_i - b_i| / max_i |b_i| per output <= 2e-5
# (componentwise is meaningless in float where v crosses zero: v is a sum of terms of size ~10
# that cancel); single precision is compared with the oracle run on the float-rounded inputs.
TOL = {"double": ("componentwise", 1e-12), "single": ("normwise", 2e-5)}


def log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


@dataclasses.dataclass(frozen=True)
class Trees:
    """The generated double and single C of one params file."""
    double: Path
    single: Path

    @staticmethod
    def of(params) -> "Trees":
        from codegen.emit import tree_for
        root = tree_for(params)
        return Trees(root / "c", root / "c_f32")


def rate(ts: float) -> str:
    """The sample rate 1/ts as a label: '500 Hz', '2.5 kHz'."""
    hz = 1.0 / ts
    return f"{hz / 1000:.4g} kHz" if hz >= 1000 else f"{hz:.4g} Hz"


def law(params) -> tuple[str, str]:
    return params.controller.regressor, params.controller.discretization


BASELINE_LAW = ("paper", "euler")     # what bench/baseline/baseline.c implements


# --------------------------------------------------------------------------------------------
# Variants of the step
# --------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Variant:
    name: str
    kind: str                 # api | casadi | sympy (the harness's calling convention)
    precision: str            # double | single
    validates: bool           # implements the contract's validation and isfinite check
    entry: str                # the function callgrind counts (inclusive of its callees)
    sources: tuple            # C files compiled (each its own translation unit)
    include: tuple            # -I folders
    defines: tuple = ()
    match: str = "baseline_double"   # the baseline doing the same job (same precision and checks)
    description: str = ""
    tanh: str = "libm tanh"
    fixed_law: bool = False   # hand-written for BASELINE_LAW only, whatever the params file's law


def variants(work: Path, trees: Trees) -> list[Variant]:
    """Every variant of the step, in table order. CasADi's and SymPy's C are emitted into ``work``."""
    bl = BENCH / "baseline" / "baseline.c"
    GEN_DOUBLE, GEN_SINGLE = trees.double, trees.single   # noqa: N806 (the params file's trees)
    dbl, sgl = os.path.relpath(GEN_DOUBLE, ROOT), os.path.relpath(GEN_SINGLE, ROOT)
    return [
        Variant("gen_double", "api", "double", True, "pam_ftc_step", (GEN_DOUBLE / "pam_ftc.c",), (GEN_DOUBLE,),
                match="baseline_double", description=f"{dbl} pam_ftc_step (the product)"),
        Variant("gen_double_core", "api", "double", False, "bench_gen_core_step", (BENCH / "gen_core.c",),
                (GEN_DOUBLE,), match="baseline_double_noval",
                description=f"{dbl} numeric core alone (pam_ftc_core, no checks)"),
        Variant("baseline_double", "api", "double", True, "bl_step", (bl,), (GEN_DOUBLE,),
                match="baseline_double", description="hand-written, full contract (bench/baseline/baseline.c)",
                fixed_law=True),
        Variant("baseline_double_noval", "api", "double", False, "bl_step_noval", (bl,), (GEN_DOUBLE,),
                match="baseline_double_noval", description="hand-written, arithmetic only, no checks",
                fixed_law=True),
        Variant("casadi_emitted", "casadi", "double", False, "pam_ftc_step", (work / "casadi" / "casadi_step.c",),
                (work / "casadi",), match="baseline_double_noval",
                description="CasADi f.generate() as emitted, pam_ftc_step(arg,res,iw,w,mem)"),
        Variant("sympy_cse", "sympy", "double", False, "sympy_step", (work / "sympy" / "sympy_step.c",), (),
                match="baseline_double_noval", description="sympy.cse + sympy.ccode of the step"),
        Variant("gen_single", "api", "single", True, "pam_ftc_step", (GEN_SINGLE / "pam_ftc.c",), (GEN_SINGLE,),
                match="baseline_single", description=f"{sgl} pam_ftc_step (the product)",
                tanh="pam_ftc_tanhf (portable)"),
        Variant("gen_single_core", "api", "single", False, "bench_gen_core_step", (BENCH / "gen_core.c",),
                (GEN_SINGLE,), match="baseline_single_noval",
                description=f"{sgl} numeric core alone (no checks)", tanh="pam_ftc_tanhf (portable)"),
        Variant("baseline_single", "api", "single", True, "bl_step", (bl,), (GEN_SINGLE,), ("BL_SINGLE",),
                match="baseline_single", description="hand-written float, full contract, portable tanhf",
                tanh="bl_tanhf: pam_ftc_tanhf's algorithm and constants", fixed_law=True),
        Variant("baseline_single_noval", "api", "single", False, "bl_step_noval", (bl,), (GEN_SINGLE,),
                ("BL_SINGLE",), match="baseline_single_noval",
                description="hand-written float, no checks, portable tanhf",
                tanh="bl_tanhf: pam_ftc_tanhf's algorithm and constants", fixed_law=True),
        Variant("baseline_single_libm", "api", "single", True, "bl_step", (bl,), (GEN_SINGLE,),
                ("BL_SINGLE", "BL_LIBM_TANHF"), match="baseline_single",
                description="hand-written float, full contract, glibc tanhf", tanh="glibc tanhf",
                fixed_law=True),
    ]


def null_variant(trees: Trees) -> Variant:
    return Variant("harness_null", "api", "double", False, "bench_null_step", (BENCH / "null_step.c",),
                   (trees.double,), description="empty step: the harness's own cost per call")


# --------------------------------------------------------------------------------------------
# Inputs: records of the params file's closed loop, invalid cases
# --------------------------------------------------------------------------------------------

def make_records(params, n: int = N_RECORDS) -> tuple[np.ndarray, np.ndarray, dict]:
    """``n`` samples of the params file's SIL run (its horizon), evenly spaced, each with the
    estimates in use. A run that stopped early (a diverging loop) gives the samples it has.

    Returns (gains[8], records[n, 12], description)."""
    from simulation.sil import reference, run_sil
    out = run_sil(params, "double")
    m = min(len(out["t"]), len(out["x1"]), len(out["x2"]), len(out["p_hat"]), len(out["g_hat"]))
    if m == 0:
        raise RuntimeError(f"the SIL run of {params.path} stopped before its first sample "
                           f"({out.get('stopped')}): no records to benchmark")
    idx = np.unique(np.round(np.linspace(0, m - 1, n)).astype(int))
    rec = np.empty((len(idx), 12))
    for j, k in enumerate(idx):
        rec[j, :2] = out["x1"][k], out["x2"][k]
        rec[j, 2:5] = reference(params, out["t"][k])
        rec[j, 5:8] = out["p_hat"][k]
        rec[j, 8:12] = out["g_hat"][k]
    g = params.gains
    gains = np.array([g.lambda_s, g.gamma0, g.gamma1, g.gamma2, g.h1, g.h2, g.eps_v, params.simulation.ts])
    every = (m - 1) / (len(idx) - 1) if len(idx) > 1 else 1.0
    desc = {"n": int(len(idx)), "source": f"simulation.sil.run_sil(params, 'double') of {params.path}, "
            f"{m} samples, every ~{every:.1f}th taken",
            "stopped": _stopped(out),
            "t_first": float(out["t"][idx[0]]), "t_last": float(out["t"][idx[-1]]),
            "sha256": hashlib.sha256(gains.tobytes() + rec.tobytes()).hexdigest()}
    return gains, rec, desc


def write_records(path: Path, gains: np.ndarray, rec: np.ndarray) -> None:
    np.concatenate(([float(len(rec))], gains, rec.ravel())).astype("<f8").tofile(path)


def make_cases(gains: np.ndarray, rec: np.ndarray) -> np.ndarray:
    """Invalid and edge inputs (20 values: record, then gains) for the validating variants."""
    base = np.concatenate((rec[len(rec) // 2], gains))
    bad = (math.inf, -math.inf, math.nan)
    cases = [base.copy()]

    def with_(**idx_val):
        c = base.copy()
        for i, v in idx_val.items():
            c[int(i[1:])] = v
        return c

    for i in range(12, 20):                              # gains: not > 0, not finite
        for v in (0.0, -0.0, -1.0, *bad):
            cases.append(with_(**{f"i{i}": v}))
    for i in range(12):                                  # inputs, estimates: not finite
        for v in bad:
            cases.append(with_(**{f"i{i}": v}))
    cases += [with_(i13=0.0, i0=math.nan), with_(i1=math.inf, i6=math.nan),   # the contract's order
              with_(i19=-1.0, i11=math.inf), with_(i4=math.nan, i9=-math.inf)]
    # finite inputs whose results overflow: double -> RANGE; float -> inputs already inf (INPUT/STATE)
    cases += [with_(i0=1e160), with_(i1=-1e160), with_(i5=1e308, i1=1e3), with_(i10=1e300, i0=1e10),
              with_(i0=1e20), with_(i1=3e19), with_(i10=1e38, i0=1e5)]
    cases += [with_(i0=1e200), with_(i12=1e200), with_(i5=1e200)]   # large but finite results in double
    cases += [np.concatenate((r, gains)) for r in rec[:: max(1, len(rec) // 16)]]   # ordinary samples
    rng = np.random.default_rng(20260)
    specials = np.array([math.nan, math.inf, -math.inf, 0.0, -1.0])
    for _ in range(200):                                 # random combinations of invalid members
        c = np.concatenate((rec[rng.integers(len(rec))], gains))
        for i in rng.choice(20, size=rng.integers(1, 4), replace=False):
            c[i] = rng.choice(specials[:3] if i < 12 else specials)
        cases.append(c)
    return np.array(cases)


def make_probes(gains: np.ndarray, rec: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Inputs at the overflow threshold, where the status depends on the evaluation order (reported,
    not required to agree): estimates so large that an intermediate product overflows although the
    result (p_hat_next ~ 0.99 p_hat) is finite."""
    base = np.concatenate((rec[len(rec) // 2], gains))
    probes, what = [], []
    for big in (1e308, 3e38, 1e38):
        c = base.copy()
        c[5] = c[6] = big            # p_hat[0], p_hat[1]
        c[0], c[1] = 1e-10, c[3]     # x1 tiny, e2 = 0: every result finite, ~big at most
        probes.append(c)
        what.append(f"p_hat[0] = p_hat[1] = {big:g}, x1 = 1e-10, x2 = yd_dot: p_hat_next ~ 0.99 p_hat (finite)")
    return np.array(probes), what


def write_cases(path: Path, cases: np.ndarray) -> None:
    np.concatenate(([float(len(cases))], cases.ravel())).astype("<f8").tofile(path)


def oracle_outputs(gains: np.ndarray, rec: np.ndarray, regressor: str, discretization: str) -> np.ndarray:
    """The independent oracle's step (tests/oracle.py, NumPy/Python) on every record: [n, 9]."""
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        import oracle
    finally:
        sys.path.pop(0)
    g = dict(zip(GAIN_NAMES, map(float, gains)))
    out = np.empty((len(rec), 9))
    for j, r in enumerate(rec):
        v, s, pn, gn = oracle.step(*map(float, r[:5]), r[5:8], r[8:12], g, regressor, discretization)
        out[j] = [v, s, *pn, *gn]
    return out


# --------------------------------------------------------------------------------------------
# Emitters of the peers: CasADi as emitted, SymPy ccode of cse
# --------------------------------------------------------------------------------------------

def emit_casadi(folder: Path, regressor: str, discretization: str) -> dict:
    """f.generate('casadi_step.c', {'with_header': True}) of codegen's step Function, into ``folder``."""
    from codegen.functions import controller_step
    f = controller_step(regressor, discretization)
    folder.mkdir(parents=True, exist_ok=True)
    with contextlib.chdir(folder):
        f.generate("casadi_step.c", {"with_header": True})
    return {"function": f.name(), "n_instructions": int(f.n_instructions()),
            "signature": str(f).split(":", 1)[1].strip() if ":" in str(f) else str(f),
            "files": ["casadi_step.c", "casadi_step.h"]}


def emit_sympy(folder: Path, regressor: str, discretization: str) -> dict:
    """A C function from sympy.cse of the step's SymPy expressions, printed with sympy.ccode."""
    import sympy as sp
    from sympy.printing.c import C99CodePrinter
    from derivation import symbols as S
    from derivation.control_law import TS, controller_step as sym_step
    st = sym_step(regressor, discretization)
    exprs = [st.law.v, st.law.s, *st.p_hat_next, *st.g_hat_next]
    order = [S.x1, S.x2, S.x1d, S.x2d, S.x2d_dot, *S.p_hat, *S.g_hat, S.lambda_s, S.gamma0, S.gamma1,
             S.gamma2, S.h1, S.h2, S.eps_v, TS]
    cname = dict(zip(order, [*RECORD_NAMES, *GAIN_NAMES]))
    free = set().union(*(e.free_symbols for e in exprs))
    assert free <= set(cname), free - set(cname)

    class Printer(C99CodePrinter):
        def _print_Symbol(self, expr):
            return cname.get(expr) or super()._print_Symbol(expr)

    pr = Printer()
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols("t"))
    lines = ["/* sympy_step.c -- emitted by python -m bench: sympy.cse + sympy.ccode of",
             f" * derivation.control_law.controller_step({regressor!r}, {discretization!r}): v, s, "
             "p_hat_next, g_hat_next. */",
             "#include <math.h>", "",
             "void sympy_step(const double *z, double *r)", "{"]
    for i, sym in enumerate(order):
        if sym in free:
            lines.append(f"    const double {cname[sym]} = z[{i}];")
    for sym, e in repl:
        lines.append(f"    const double {sym} = {pr.doprint(e)};")
    for i, e in enumerate(red):
        lines.append(f"    r[{i}] = {pr.doprint(e)};")
    lines.append("}")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sympy_step.c").write_text("\n".join(lines) + "\n")
    return {"cse_temporaries": len(repl), "sympy": sp.__version__, "file": "sympy_step.c"}


# --------------------------------------------------------------------------------------------
# Build and run
# --------------------------------------------------------------------------------------------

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
    harness_defs = {"api": ("BENCH_KIND_API", f"BENCH_STEP={v.entry}"), "casadi": ("BENCH_KIND_CASADI",),
                    "sympy": ("BENCH_KIND_SYMPY",)}[v.kind]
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


def _stats(xs: list[float]) -> dict:
    med = statistics.median(xs)
    return {"median": med, "min": min(xs), "max": max(xs), "spread": (max(xs) - min(xs)) / med if med else None,
            "all": xs}


def normwise_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per column: max_i |a_i - b_i| / max_i |b_i|."""
    scale = np.max(np.abs(b), axis=0)
    scale[scale == 0] = 1.0
    return np.max(np.abs(a - b), axis=0) / scale


def componentwise_error(a: np.ndarray, b: np.ndarray) -> float:
    den = np.maximum(np.abs(a), np.abs(b))
    den[den == 0] = 1.0
    return float(np.max(np.abs(a - b) / den))


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.astype("<f8").tobytes() == b.astype("<f8").tobytes()


def compare_cases(name: str, got: np.ndarray, ref: np.ndarray, cases: np.ndarray, precision: str) -> dict:
    """A validating variant against the generated code on the invalid cases: same status codes; on an
    error, outputs and state bit for bit (0/0 or untouched); on success, the outputs within tolerance."""
    mism = []
    n = len(cases)
    for i in range(len(ref)):
        rc_g, rc_r = int(got[i, 0]), int(ref[i, 0])
        if rc_g != rc_r:
            mism.append({"case": i, "rc": rc_g, "rc_generated": rc_r})
        elif rc_r != 0 and not _same_bits(got[i], ref[i]):
            mism.append({"case": i, "rc": rc_g, "detail": "outputs or state differ on an error"})
        elif rc_r == 0:
            scale = np.maximum(np.abs(ref[i, 1:]), 1e-300)
            err = float(np.max(np.abs(got[i, 1:] - ref[i, 1:]) / scale))
            if err > (1e-9 if precision == "double" else 1e-3):
                mism.append({"case": i, "rc": 0, "detail": f"relative error {err:.3g}"})
    codes = {}
    for rc in ref[:, 0].astype(int):
        codes[str(rc)] = codes.get(str(rc), 0) + 1
    return {"n_cases": int(len(ref)), "n_null_pointer_cases": int(len(ref)) - n, "status_codes_of_generated": codes,
            "mismatches": mism[:20], "n_mismatches": len(mism), "ok": not mism}


# --------------------------------------------------------------------------------------------
# Section 1: the step
# --------------------------------------------------------------------------------------------

class NothingToTime(Exception):
    """The params file's closed loop gives no record that both generated builds accept."""


def usable_records(exes: dict, gains: np.ndarray, rec: np.ndarray, desc: dict, rec_file: Path,
                   work: Path) -> tuple[np.ndarray, dict]:
    """The records both generated builds step with PAM_FTC_OK (all of them unless the loop
    diverges: then its last samples overflow single, or even double, precision); rec_file rewritten."""
    ok = np.ones(len(rec), bool)
    for name in ("gen_double", "gen_single"):
        ok &= harness_outputs(exes[name], "check", rec_file, work)[:len(rec), 0] == 0
    if ok.all():
        return rec, desc
    if not ok.any():
        raise NothingToTime(f"no record of the SIL run ({desc['source']}) is accepted by both generated "
                            "builds: the loop diverges at once")
    rec = rec[ok]
    write_records(rec_file, gains, rec)
    desc = {**desc, "n": int(len(rec)), "dropped_not_ok": int((~ok).sum()),
            "sha256": hashlib.sha256(gains.tobytes() + rec.tobytes()).hexdigest()}
    log(f"{desc['dropped_not_ok']} records dropped: a generated build refuses them (a diverging loop)")
    return rec, desc


def bench_step(params, work: Path, calls: int, repeats: int, trees: Trees) -> dict:
    t_start = time.perf_counter()
    log(f"records: SIL run of {params.scenario.name} ({params.simulation.horizon:g} s at "
        f"{rate(params.simulation.ts)}) ...")
    gains, rec, rec_desc = make_records(params)
    rec_file, cases_file = work / "records.bin", work / "cases.bin"
    write_records(rec_file, gains, rec)
    log("emitting CasADi and SymPy C ...")
    casadi_info = emit_casadi(work / "casadi", *law(params))
    sympy_info = emit_sympy(work / "sympy", *law(params))
    vs, NULL_VARIANT = variants(work, trees), null_variant(trees)   # noqa: N806
    # the hand-written baselines implement BASELINE_LAW only: for another law they are timed, not checked
    baselines_apply = law(params) == BASELINE_LAW
    log(f"compiling {len(vs) + 1} harness executables ({' '.join(CFLAGS)}) ...")
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as ex:
        exes = dict(zip([v.name for v in vs] + [NULL_VARIANT.name],
                        ex.map(lambda v: build_variant(v, work), [*vs, NULL_VARIANT])))
    casadi_info["defined_symbols"] = [s for s in defined_symbols(exes["casadi_emitted"])
                                      if s.startswith(("pam_ftc_step", "casadi_step"))]
    assert "pam_ftc_step" in casadi_info["defined_symbols"], casadi_info["defined_symbols"]
    rec, rec_desc = usable_records(exes, gains, rec, rec_desc, rec_file, work)
    cases = make_cases(gains, rec)
    write_cases(cases_file, cases)

    # --- correctness first: a wrong fast variant is worthless
    log("checking every variant's outputs against the oracle ...")
    ref = {"double": oracle_outputs(gains, rec, *law(params)),
           "single": oracle_outputs(gains.astype(np.float32).astype(float), rec.astype(np.float32).astype(float),
                                    *law(params))}
    outputs, agreement = {}, {}
    for v in vs:
        o = harness_outputs(exes[v.name], "check", rec_file, work)
        outputs[v.name] = o
        ok_rc = bool(np.all(o[:, 0] == 0))
        nw = normwise_error(o[:, 1:], ref[v.precision])
        cw = componentwise_error(o[:, 1:], ref[v.precision])
        crit, tol = TOL[v.precision]
        agreement[v.name] = {
            "reference": "tests/oracle.py step()" + (" on float-rounded inputs" if v.precision == "single" else ""),
            "all_status_ok": ok_rc, "normwise_error": dict(zip(OUTPUT_NAMES, map(float, nw))),
            "max_normwise_error": float(nw.max()), "max_componentwise_error": cw,
            "criterion": crit, "tolerance": tol,
            "applies": baselines_apply or not v.fixed_law,
            "ok": ok_rc and bool((cw if crit == "componentwise" else nw.max()) <= tol)}
        if not agreement[v.name]["applies"]:
            agreement[v.name]["note"] = (f"hand-written for regressor/discretization {'/'.join(BASELINE_LAW)}; "
                                         f"the params file's law is {'/'.join(law(params))}: not required to agree")
    for v in vs:                       # also against the generated build of the same precision
        gen = outputs["gen_double" if v.precision == "double" else "gen_single"]
        nw = float(normwise_error(outputs[v.name][:, 1:], gen[:, 1:]).max())
        cw = componentwise_error(outputs[v.name][:, 1:], gen[:, 1:])
        crit, tol = TOL[v.precision]
        agreement[v.name]["vs_generated"] = {"max_normwise_error": nw, "max_componentwise_error": cw,
                                             "bitwise_identical": _same_bits(outputs[v.name], gen),
                                             "criterion": crit, "tolerance": tol}
        agreement[v.name]["ok"] = agreement[v.name]["ok"] and (cw if crit == "componentwise" else nw) <= tol
    case_out = {v.name: harness_outputs(exes[v.name], "cases", cases_file, work) for v in vs if v.validates}
    for v in vs:
        if v.validates and not v.name.startswith("gen_"):
            gen = case_out["gen_double" if v.precision == "double" else "gen_single"]
            c = compare_cases(v.name, case_out[v.name], gen, cases, v.precision)
            agreement[v.name]["contract_cases"] = c
            agreement[v.name]["ok"] = agreement[v.name]["ok"] and c["ok"]
    probes, probe_what = make_probes(gains, rec)
    probes_file = work / "probes.bin"
    write_cases(probes_file, probes)
    probe_rc = {v.name: [int(x) for x in harness_outputs(exes[v.name], "cases", probes_file, work)[:len(probes), 0]]
                for v in vs if v.validates}
    threshold_probes = [{"input": w, **{name: rcs[i] for name, rcs in probe_rc.items()}}
                        for i, w in enumerate(probe_what)]
    all_ok = all(a["ok"] for a in agreement.values() if a["applies"])
    for name, a in agreement.items():
        if not a["ok"] and a["applies"]:
            log(f"DISAGREEMENT: {name}: {json.dumps({k: a[k] for k in a if k != 'normwise_error'})[:800]}")

    # --- callgrind: deterministic instruction counts
    log("callgrind (instructions inside the step function) ...")
    jobs = [(v.name, exes[v.name], v.entry, True) for v in [*vs, NULL_VARIANT]]
    jobs += [("harness_null:0", exes[NULL_VARIANT.name], "", False)]

    def cg(job):
        name, exe, entry, toggle = job
        passes = 0 if name.endswith(":0") else 1
        return name, callgrind(exe, entry, rec_file, work, passes=passes, toggle=toggle)

    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as ex:
        cgres = dict(ex.map(cg, jobs))
    null_all = callgrind(exes[NULL_VARIANT.name], "", rec_file, work, passes=1, toggle=False)
    harness_ir = (null_all["ir_total"] - cgres["harness_null:0"]["ir_total"]) / null_all["calls"]

    # --- wall clock: interleaved repeats, median
    log(f"timing: {repeats} interleaved repeats x {calls} calls per variant ...")
    order = [v.name for v in [*vs, NULL_VARIANT]]
    samples = {n: [] for n in order}
    for r in range(repeats):
        rot = order[r % len(order):] + order[:r % len(order)]
        for n in rot:
            samples[n].append(time_once(exes[n], rec_file, calls))
    timing = {n: {"calls": calls, "repeats": repeats, "ns_per_call": _stats(samples[n])} for n in order}

    base_ir = cgres["baseline_double"]["ir_per_call"]
    base_ns = timing["baseline_double"]["ns_per_call"]["median"]
    res = {}
    for v in vs:
        ir, ns = cgres[v.name]["ir_per_call"], timing[v.name]["ns_per_call"]["median"]
        m_ir, m_ns = cgres[v.match]["ir_per_call"], timing[v.match]["ns_per_call"]["median"]
        res[v.name] = {
            "description": v.description, "kind": v.kind, "precision": v.precision, "validates": v.validates,
            "entry": v.entry, "tanh": v.tanh, "match": v.match,
            "sources": [str(Path(s).relative_to(ROOT)) if Path(s).is_relative_to(ROOT) and not
                        Path(s).is_relative_to(work) else f"<work>/{Path(s).relative_to(work)}" for s in v.sources],
            "callgrind": cgres[v.name], "time": timing[v.name],
            "ratio_to_baseline": {"ir": ir / base_ir, "ns": ns / base_ns},
            "ratio_to_match": {"ir": ir / m_ir, "ns": ns / m_ns},
            "agreement": agreement[v.name]}
    return {
        "baseline": "baseline_double",
        "law": {"params": list(law(params)), "baselines": list(BASELINE_LAW), "baselines_apply": baselines_apply},
        "records": rec_desc, "n_contract_cases": int(len(cases)) + 4,
        "compiler": {"cc": _cc(), "cflags": list(CFLAGS), "ldflags": list(LDFLAGS), "libs": list(LIBS)},
        "callgrind_method": "valgrind --tool=callgrind --collect-atstart=no --toggle-collect=<entry>: "
                            "instructions inside the entry and its callees (libm tanh, sqrt) over one pass of "
                            "the records; ir_per_call = ir_total / calls",
        "casadi": casadi_info, "sympy": sympy_info,
        "variants": res,
        "harness_overhead": {"callgrind_null_entry": cgres[NULL_VARIANT.name],
                             "ir_per_call_whole_loop": harness_ir,
                             "time": timing[NULL_VARIANT.name],
                             "note": "ns/call of every variant includes this loop (record copy, call, "
                                     "accumulation); Ir/call counts only the entry function"},
        "agreement_all_ok": all_ok,
        "threshold_probes": {"note": "status codes (0 OK, 5 PAM_FTC_ERR_RANGE, 4 PAM_FTC_ERR_STATE) where an "
                                     "intermediate overflows although the result is finite: the generated code "
                                     "forms p_hat*gamma1*h1 before scaling by ts, so it reports RANGE once "
                                     "|p_hat| > max/(gamma1*h1); not part of the agreement check",
                             "cases": threshold_probes},
        "seconds": time.perf_counter() - t_start,
    }


# --------------------------------------------------------------------------------------------
# Section 2: the closed loop
# --------------------------------------------------------------------------------------------

def _timed(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, times


def _plant_c(params, folder: Path, substeps: int) -> None:
    """CasADi C of the SIL's plant step (ZOH, `substeps` RK4 steps), as function bench_plant."""
    import casadi as ca
    from codegen.functions import plant_rhs, plant_sample_step
    f = plant_sample_step(plant_rhs(params, "linear"), params.simulation.ts, substeps)
    t, x, v = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("v")
    g = ca.Function("bench_plant", [t, x, v], [f(t, x, v)], ["t", "x", "v"], ["x_next"])
    folder.mkdir(parents=True, exist_ok=True)
    with contextlib.chdir(folder):
        g.generate("bench_plant.c", {"with_header": True})


def _sil_c(params, work: Path, trees: Trees, substeps: int, n: int, repeats: int) -> tuple[np.ndarray, list[float]]:
    folder = work / f"plant{substeps}"
    _plant_c(params, folder, substeps)
    exe = compile_exe(f"sil_loop_{substeps}", [(BENCH / "sil_loop.c", (trees.double, folder), ()),
                                               (folder / "bench_plant.c", (folder,), ()),
                                               (trees.double / "pam_ftc.c", (trees.double,), ())], work)
    traj = work / f"sil_c_{substeps}.out"
    p = _run([exe, n, repr(params.simulation.ts), repr(params.reference.amplitude), repr(params.reference.omega),
              repr(params.initial.x1), repr(params.initial.x2), repeats, traj])
    secs = [float(x) for x in re.search(r"^seconds (.*)$", p.stdout, re.M).group(1).split()]
    return np.fromfile(traj, dtype="<f8").reshape(-1, 3), secs


def _stopped(run: dict) -> str | None:
    """A run's ``stopped`` (run_sil, run_continuous: {"t", "reason"} or None) as one sentence."""
    stopped = run.get("stopped")
    if stopped is None:
        return None
    if isinstance(stopped, dict) and "t" in stopped:
        return f"stopped at t = {float(stopped['t']):g} s: {stopped.get('reason', '?')}"[:300]
    return str(stopped)[:300]


def bench_closed_loop(params, work: Path, horizon: float, repeats: int, trees: Trees) -> dict:
    """The closed loop of the params file over ``horizon`` at its rate 1/ts, five ways. A loop that
    diverges is a finding: every run is cut to the samples the SIL run completed, and a SciPy run
    that fails is reported as failed."""
    import casadi as ca
    from scipy.integrate import solve_ivp
    from codegen.functions import closed_loop_rhs, rk4_step
    from simulation.continuous import run_continuous
    from simulation.sil import run_sil
    t_start = time.perf_counter()
    ts = params.simulation.ts
    hz = rate(ts)
    planned = round(horizon / ts)
    runs = {}

    log(f"closed loop, {horizon:g} s at {hz}: SIL (generated C, Python loop) ...")
    sil, t_sil = _timed(lambda: run_sil(params, "double", horizon=horizon), repeats)
    n = min(len(sil["x1"]), planned)
    stopped = _stopped(sil)
    if n == 0:
        return {"horizon": horizon, "ts": ts, "rate": hz, "planned_steps": planned, "steps": 0,
                "stopped": stopped, "runs": {}, "accuracy": {}, "repeats": repeats,
                "note": "the SIL run stopped before its first sample: nothing to time",
                "seconds": time.perf_counter() - t_start}
    horizon_run = n * ts
    tgrid = np.arange(n + 1) * ts
    runs["sil"] = {"what": "simulation.sil.run_sil(params, 'double'): generated C step via ctypes + "
                           "CasADi plant Function (4 RK4 substeps, ZOH), Python loop", "steps": n,
                   "seconds": _stats(t_sil)}

    log("SIL loop in C (generated step + CasADi-generated plant C) ...")
    c4, t_c4 = _sil_c(params, work, trees, 4, n, max(repeats, 5))
    c32, _ = _sil_c(params, work, trees, 32, n, 1)
    runs["sil_c"] = {"what": "bench/sil_loop.c: the same sampled loop in C: generated pam_ftc_step + CasADi C "
                             "of the same plant step (4 RK4 substeps), same flags", "steps": n,
                     "seconds": _stats(t_c4)}

    log("CasADi RK4 of the continuous loop (run_continuous, h = ts) ...")
    cont, t_cont = _timed(lambda: run_continuous(params, horizon=horizon_run, h=ts), repeats)
    runs["casadi_rk4"] = {"what": "simulation.continuous.run_continuous(params, h=ts): builds the RK4 step and "
                                  "a mapaccum loop, evaluates it (CasADi VM), then the law on the grid",
                          "steps": n, "seconds": _stats(t_cont), "stopped": _stopped(cont)}
    step = rk4_step(closed_loop_rhs(params, "linear"), ts)
    X, t = ca.SX.sym("X", 9), ca.SX.sym("t")
    loop = ca.Function("acc", [X, t], [step(t, X)]).mapaccum("loop", n)
    X0 = [params.initial.x1, params.initial.x2, *params.initial.p_hat, *params.initial.g_hat]
    _, t_eval = _timed(lambda: loop(X0, tgrid[:-1][None, :]), repeats)
    runs["casadi_rk4_eval"] = {"what": "the same mapaccum RK4 loop, evaluation only (built once, untimed)",
                               "steps": n, "seconds": _stats(t_eval)}

    sys.path.insert(0, str(ROOT / "tests"))
    try:
        import oracle
    finally:
        sys.path.pop(0)
    prm = oracle.load(params.path)
    x0 = np.array(X0, dtype=float)
    scipy_sol, failed = {}, {}
    for method in ("LSODA", "RK45"):
        log(f"SciPy solve_ivp {method} of the oracle's closed loop (rtol 1e-8, atol 1e-10) ...")

        def solve(m=method):
            with np.errstate(all="ignore"):
                return solve_ivp(lambda tt, xx: oracle.closed_loop_rhs(prm, tt, xx), (0.0, horizon_run), x0,
                                 method=m, rtol=1e-8, atol=1e-10, t_eval=tgrid)
        sol, t_sp = _timed(solve, repeats)
        what = (f"scipy.integrate.solve_ivp(method='{method}', rtol=1e-8, atol=1e-10) of "
                f"tests/oracle.py closed_loop_rhs (NumPy), dense output at the {hz} grid")
        if not sol.success or sol.y.shape[1] != len(tgrid):
            failed[method] = str(sol.message)[:300]
            log(f"solve_ivp {method} failed: {failed[method]}")
            continue
        scipy_sol[method] = sol
        runs[f"scipy_{method.lower()}"] = {"what": what, "steps": n, "nfev": int(sol.nfev),
                                           "seconds": _stats(t_sp)}

    for r in runs.values():
        med = r["seconds"]["median"]
        r["steps_per_second"] = r["steps"] / med
        for ref in ("scipy_lsoda", "scipy_rk45"):
            r[f"speedup_vs_{ref}"] = runs[ref]["seconds"]["median"] / med if ref in runs else None

    late_from = horizon / 10

    def dmax(a, b):
        m = min(len(a), len(b))
        if m == 0:
            return None
        with np.errstate(invalid="ignore"):
            d = np.abs(a[:m, :2] - b[:m, :2])
        late = tgrid[:m] > late_from
        k = int(np.nanargmax(d[:, 1])) if np.isfinite(d[:, 1]).any() else 0
        return {"x1": float(np.nanmax(d[:, 0])), "x2": float(np.nanmax(d[:, 1])), "t_of_max_x2": float(tgrid[k]),
                "x1_late": float(np.nanmax(d[late, 0])) if late.any() else None,
                "x2_late": float(np.nanmax(d[late, 1])) if late.any() else None, "samples": m}

    sil_x = np.column_stack([sil["x1"][:n], sil["x2"][:n]])
    rk4 = np.column_stack([cont["x1"], cont["x2"]])
    sol = {m: scipy_sol[m].y.T for m in scipy_sol}
    pairs = {"scipy_rk45_vs_scipy_lsoda": ("RK45", "LSODA"), "casadi_rk4_vs_scipy_lsoda": (rk4, "LSODA"),
             "casadi_rk4_vs_scipy_rk45": (rk4, "RK45"), "sil_vs_scipy_lsoda (sampling effect)": (sil_x, "LSODA")}
    accuracy = {
        "note": f"max |difference| over the {hz} grid (rad, rad/s), over the whole run and after t = "
                f"{late_from:g} s (the last nine tenths of the horizon: *_late). The continuous runs solve "
                "the same ODE; the SIL solves the sampled-data loop (controller held over each ts), a "
                "different model, so its difference from the continuous runs is the sampling effect, not an "
                "integration error; its integration error is estimated against the same loop with 32 RK4 "
                f"substeps. The RK4 runs step h = ts = {ts:g} s, the SIL plant ts/4 = {ts / 4:g} s; the "
                "largest differences are where the loop is fastest (t_of_max_x2).",
        "late_from": late_from,
    }
    for name, (a, b) in pairs.items():
        a = sol.get(a) if isinstance(a, str) else a
        b = sol.get(b)
        if a is not None and b is not None:
            accuracy[name] = dmax(a, b)
    accuracy["sil_integration_error (4 vs 32 substeps)"] = dmax(sil_x, c32[:, :2])
    accuracy["sil_c_vs_sil (same loop in C vs Python)"] = {**dmax(c4, sil_x),
                                                         "v": float(np.max(np.abs(c4[:n, 2] - sil["v"][:n])))}
    last = lambda x: [float(v) for v in x[-1, :2]] if len(x) else None  # noqa: E731
    accuracy["x_final"] = {"sil": [float(v) for v in (sil.get("x_final", sil_x[-1]) if n == planned else sil_x[-1])],
                           "casadi_rk4": last(rk4), **{f"scipy_{m.lower()}": last(y) for m, y in sol.items()}}
    return {"horizon": horizon, "ts": ts, "rate": hz, "repeats": repeats, "planned_steps": planned,
            "steps": n, "stopped": stopped, "scipy_failed": failed or None,
            "steps_definition": f"steps = horizon/ts = controller samples at {hz} (RK4: steps of h = ts); for "
                                "SciPy the same number of grid points (it chooses its own steps: nfev)",
            "reference_for_speedup": "scipy_lsoda", "runs": runs, "accuracy": accuracy,
            "seconds": time.perf_counter() - t_start}


# --------------------------------------------------------------------------------------------
# Section 3: tools, and the Cortex-M4 placeholder
# --------------------------------------------------------------------------------------------

def shown(path) -> str:
    """A path as the report shows it: relative to the repository when inside it."""
    path = Path(path).resolve()
    return os.path.relpath(path, ROOT) if path.is_relative_to(ROOT) else str(path)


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


# --------------------------------------------------------------------------------------------
# Targets and the whole run
# --------------------------------------------------------------------------------------------

def targets(step: dict | None, loop: dict | None) -> list[dict]:
    t = []
    if step:
        v = step["variants"]
        ir = {k: x["callgrind"]["ir_per_call"] for k, x in v.items()}
        for gen, base in (("gen_double", "baseline_double"), ("gen_single", "baseline_single")):
            r = ir[gen] / ir[base]
            t.append({"target": f"{gen} instructions <= 1.10 x {base} (x86-64)", "value": r, "goal": 1.10,
                      "met": r <= 1.10, "detail": f"{ir[gen]:.1f} vs {ir[base]:.1f} Ir/call"})
        for gen in ("gen_double", "gen_double_core"):
            for peer in ("casadi_emitted", "sympy_cse"):
                r = ir[gen] / ir[peer]
                t.append({"target": f"{gen} fewer instructions than {peer}", "value": r, "goal": 1.0,
                          "met": ir[gen] < ir[peer],
                          "detail": f"{ir[gen]:.1f} vs {ir[peer]:.1f} Ir/call"
                                    + (" (gen_double validates, the peer does not)" if gen == "gen_double" else
                                       " (neither validates)")})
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
        sections: tuple = ("step", "closed_loop", "tools"), keep: Path | None = None) -> dict:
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
                         "controller": {"regressor": params.controller.regressor,
                                        "discretization": params.controller.discretization},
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
    result["machine"]["loadavg_end"] = list(os.getloadavg())
    return result
