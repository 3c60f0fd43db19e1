"""`python -m firmware pil`: processor-in-the-loop on QEMU's Cortex-M4F against the x86 build."""
from __future__ import annotations

import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import analysis, inputs
from .build import build_images, params_summary, read_keyed, summarize_icount
from .tools import M4F, Target, ToolError, qemu, qemu_command, require, run


@dataclass
class PilResult:
    """The outputs of one run of the harness: per step the return code and 9 bit patterns of the
    build's real type (uint32 for float, uint64 for double)."""
    seq: np.ndarray          # (N, 10) uint32 or uint64
    cases: np.ndarray        # (M, 10) uint32 or uint64
    icount: dict | None      # target only
    stack: dict | None       # target only
    seconds: float
    stdout: str


def read_results(path: Path) -> np.ndarray:
    """A results file: uint32 rows for a float build (every word 8 hex digits), uint64 rows for a
    double build (the 9 outputs 16 hex digits each)."""
    lines = [line.split() for line in path.read_text().splitlines() if line]
    if any(len(r) != 10 for r in lines):
        raise ToolError(f"{path}: malformed line (expected 10 hex words)")
    widths = {len(w) for r in lines for w in r[1:]}
    if not widths <= {8} and widths != {16}:
        raise ToolError(f"{path}: outputs of {sorted(widths)} hex digits (8 for float, 16 for double)")
    dtype = np.uint64 if widths == {16} else np.uint32
    return np.array([[int(w, 16) for w in r] for r in lines], dtype=dtype).reshape(-1, 10)


def read_icount(path: Path) -> dict:
    head, ticks, insns = {}, [], []
    for line in path.read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        a, b = line.split()
        if a[0].isdigit():
            ticks.append(int(a))
            insns.append(float(b))
        else:
            head[a] = int(b)
    if len(ticks) != head.get("steps"):
        raise ToolError(f"{path}: {len(ticks)} timed steps, header says {head.get('steps')}")
    return {**head, "ticks": ticks, "instructions": insns}


def stage(folder: Path, src: Path) -> None:
    """Copy the input files of src into folder (each run writes its outputs beside them)."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in (inputs.SEQ_FILE, inputs.CASES_FILE, inputs.CONFIG_FILE):
        shutil.copyfile(src / name, folder / name)
    for name in (inputs.SEQ_OUT, inputs.CASES_OUT, inputs.ICOUNT_OUT, inputs.STACK_OUT):
        (folder / name).unlink(missing_ok=True)


def run_target(elf: Path, folder: Path, timeout: float, target: Target = M4F) -> PilResult:
    """The harness on the emulated core (cwd = folder); ToolError unless it exits 0."""
    t0 = time.monotonic()
    p = qemu(elf, folder, timeout, target=target)
    dt = time.monotonic() - t0
    if p.returncode != 0:
        raise ToolError(f"the PIL run on QEMU failed (exit status {p.returncode}; "
                        f"{' '.join(qemu_command(elf, target=target))}, cwd {folder}):\n{p.stdout}{p.stderr}")
    icount = read_icount(folder / inputs.ICOUNT_OUT) if (folder / inputs.ICOUNT_OUT).exists() else None
    stack = read_keyed(folder / inputs.STACK_OUT) if (folder / inputs.STACK_OUT).exists() else None
    return PilResult(read_results(folder / inputs.SEQ_OUT), read_results(folder / inputs.CASES_OUT),
                     icount, stack, dt, p.stdout)


def run_native(exe: Path, folder: Path, timeout: float) -> PilResult:
    t0 = time.monotonic()
    try:
        p = run([exe], cwd=folder, timeout=timeout)
    except ToolError as e:
        raise ToolError(f"the native (x86-64) PIL run failed: {e}") from None
    return PilResult(read_results(folder / inputs.SEQ_OUT), read_results(folder / inputs.CASES_OUT),
                     None, None, time.monotonic() - t0, p.stdout)


def trace_instructions(elf: Path, folder: Path, seq: np.ndarray, cases: np.ndarray | None = None,
                       timeout: float = 60) -> list[int]:
    """Exact instructions executed inside pam_ftc_step and its callees for each step of seq (from
    pam_ftc_gains_default + init) and then of cases, by QEMU's instruction trace: one instruction per translation
    block (-singlestep), execution logged (-d exec,nochain) only for the addresses of those
    functions (-dfilter). An independent check of the SysTick count, which also includes the call
    site (argument set-up, bl)."""
    funcs, syms = analysis.disassemble(elf), analysis.nm_symbols(elf)
    reach = [f for f in analysis.reachable("pam_ftc_step", funcs) if f in syms]
    caller = syms["run_all"]          # pil_main.c's step loop: a step ends when it returns there
    ranges = ",".join(f"0x{syms[f].addr:x}+0x{syms[f].size:x}" for f in reach + ["run_all"])
    entry = syms["pam_ftc_step"].addr
    if cases is None:
        cases = np.zeros((0, 20), np.float32)
    inputs.write_inputs(folder, seq, cases, time=False, paint=False)
    log = folder / "exec.log"
    log.unlink(missing_ok=True)
    p = qemu(elf, folder, timeout, extra=("-singlestep", "-d", "exec,nochain", "-dfilter", ranges,
                                          "-D", str(log)))
    if p.returncode != 0 or not log.exists():
        raise ToolError(f"the trace run failed (exit {p.returncode}):\n{p.stdout}{p.stderr}")
    counts: list[int] = []
    inside = False
    for line in log.read_text().splitlines():
        f = line.split("[", 1)
        if not line.startswith("Trace") or len(f) < 2:
            continue
        pc = int(f[1].split("/")[1], 16)
        if pc == entry:
            counts.append(0)
            inside = True
        elif caller.addr <= pc < caller.addr + caller.size:
            inside = False
        if inside:
            counts[-1] += 1
    if len(counts) != len(seq) + len(cases):
        raise ToolError(f"the trace shows {len(counts)} calls of pam_ftc_step, expected "
                        f"{len(seq) + len(cases)}")
    return counts


def default_gains(source: Path) -> np.ndarray | None:
    """pam_ftc_gains_default's values, read from the generated C (its literals are exact floats)."""
    text = source.read_text()
    body = re.search(r"void pam_ftc_gains_default\(pam_ftc_gains \*g\)\s*\{(.*?)\n\}", text, re.S)
    if not body:
        return None
    vals = dict(re.findall(r"g->(\w+) = ([-+0-9.eE]+)f;", body.group(1)))
    names = ("lambda_s", "gamma0", "gamma1", "gamma2", "h1", "h2", "eps_v", "ts")
    if set(vals) != set(names):
        return None
    return np.array([float(vals[n]) for n in names], dtype=np.float32)


def trace_check(elf: Path, folder: Path, source: Path, seq: np.ndarray, x86_seq: np.ndarray,
                systick: list[float], first: int = 4, timeout: float = 60) -> dict:
    """The SysTick counts against the exact trace, at the first steps and at the steps with the
    smallest, median and largest count. A later step k is replayed as a single-step case from the
    state after step k-1 (the x86 run's output, bit for bit the M4's when they agree)."""
    order = np.argsort(np.asarray(systick), kind="stable")
    picks = sorted(set(range(min(first, len(systick))))
                   | {int(order[0]), int(order[len(order) // 2]), int(order[-1])})
    gains = default_gains(source)
    later = [k for k in picks if k >= first]
    if gains is None:
        later = []
    rows = []
    for k in later:
        state = x86_seq[k - 1, 3:10].view(np.float32)
        rows.append(np.concatenate([seq[k], state, gains]))
    exact = trace_instructions(elf, folder, seq[:first],
                               np.array(rows, np.float32).reshape(-1, 20), timeout)
    steps = [k for k in picks if k < first] + later
    st = [systick[k] for k in steps]
    return {"steps": steps, "trace_instructions": exact, "systick_instructions": st,
            "systick_minus_trace": [round(a - b, 2) for a, b in zip(st, exact)],
            "note": "trace: instructions executed inside pam_ftc_step and its callees (QEMU "
                    "-singlestep -d exec -dfilter); SysTick also counts the call site (argument "
                    "set-up, bl) and is quantized to 40/reps"}


# ---------------------------------------------------------------- comparison ----------

def _layout(bits: np.ndarray) -> tuple[int, int, int]:
    """(sign bit, exponent mask, mantissa mask) of float (uint32) or double (uint64) patterns."""
    if bits.dtype == np.uint64:
        return 1 << 63, 0x7FF0000000000000, 0x000FFFFFFFFFFFFF
    return 1 << 31, 0x7F800000, 0x007FFFFF


def ulp_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance in ulps between two arrays of bit patterns of one type, as uint64 (+0 and -0 are
    0 apart; across zero the magnitudes add)."""
    sign, _, _ = _layout(a)
    a64, b64 = a.astype(np.uint64), b.astype(np.uint64)
    sign, mag = np.uint64(sign), np.uint64(sign - 1)
    ma, mb = a64 & mag, b64 & mag
    same = (a64 & sign) == (b64 & sign)
    return np.where(same, np.maximum(ma, mb) - np.minimum(ma, mb), ma + mb)


def is_nan(bits: np.ndarray) -> np.ndarray:
    _, exp, man = _layout(bits)
    return ((bits & exp) == exp) & ((bits & man) != 0)


def compare(m4: np.ndarray, x86: np.ndarray, *, first_rows: int = 10) -> dict:
    """Line by line: return codes, and for each of the 9 outputs the number of differing bit
    patterns and the largest distance in ulps (None if a NaN differs)."""
    if m4.shape != x86.shape:
        return {"same_shape": False, "m4_rows": int(m4.shape[0]), "x86_rows": int(x86.shape[0])}
    rc_diff = np.nonzero(m4[:, 0] != x86[:, 0])[0]
    a, b = m4[:, 1:], x86[:, 1:]
    diff = a != b
    nan = is_nan(a) | is_nan(b)
    ulp = ulp_distance(a, b)
    per_output = {}
    for j, name in enumerate(inputs.OUTPUTS):
        d = diff[:, j]
        u = ulp[d & ~nan[:, j], j]
        per_output[name] = {"differing": int(d.sum()),
                            "max_ulp": int(u.max()) if u.size else 0,
                            "nan_mismatches": int((d & nan[:, j]).sum())}
    rows = np.nonzero(diff.any(axis=1) | (m4[:, 0] != x86[:, 0]))[0]
    where = []
    for k in rows[:first_rows]:
        cols = [inputs.OUTPUTS[j] for j in np.nonzero(diff[k])[0]]
        where.append({"index": int(k), "rc_m4": int(m4[k, 0]), "rc_x86": int(x86[k, 0]),
                      "outputs": cols,
                      "ulp": {inputs.OUTPUTS[j]: (None if nan[k, j] else int(ulp[k, j]))
                              for j in np.nonzero(diff[k])[0]},
                      "m4": [f"{w:08x}" for w in m4[k]], "x86": [f"{w:08x}" for w in x86[k]]})
    n_out = int(diff.sum())
    return {"same_shape": True, "rows": int(m4.shape[0]), "outputs": int(diff.size),
            "rc_mismatches": int(rc_diff.size), "differing_outputs": n_out,
            "differing_rows": int(rows.size), "first_differing_row": int(rows[0]) if rows.size else None,
            "max_ulp": max((v["max_ulp"] for v in per_output.values()), default=0),
            "bit_identical": n_out == 0 and rc_diff.size == 0,
            "per_output": per_output, "first_rows": where,
            "rc_histogram": {str(int(c)): int(n) for c, n in zip(*np.unique(m4[:, 0], return_counts=True))}}


def icount_summary(ic: dict) -> dict:
    """Instructions per pam_ftc_step from the target's file, plus the calibration checks."""
    s = summarize_icount(ic["instructions"])
    return {**s, "reps": ic["reps"], "timed_steps": ic["steps"],
            "overhead_instructions_per_rep": ic["overhead_ticks_sum"] * ic["insn_per_tick"]
            / (ic["overhead_runs"] * ic["reps"]),
            "nop4000_ticks": ic["nop4000_ticks"],
            "nop4000_instructions": ic["nop4000_ticks"] * ic["insn_per_tick"],
            "resolution_instructions": ic["insn_per_tick"] / ic["reps"],
            "argmax": int(np.argmax(ic["instructions"])), "argmin": int(np.argmin(ic["instructions"]))}


def tanh_arguments(cases: np.ndarray) -> np.ndarray:
    """tanh's argument s*G^T w/eps_v of each case, in float32 as the C computes it (for reporting
    where differences occur)."""
    c = cases.astype(np.float32)
    with np.errstate(all="ignore"):
        x1, x2, yd, yd_dot = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        p, g = c[:, 5:8], c[:, 8:12]
        lam, eps = c[:, 12], c[:, 18]
        n2 = x1 * x1 + x2 * x2
        e2 = x2 - yd_dot
        va = np.abs((p[:, 2] + p[:, 0] * e2) + p[:, 1] * x1)
        gw = ((g[:, 0] + g[:, 1] * np.sqrt(n2)) + g[:, 2] * n2) + g[:, 3] * va
        s = e2 + lam * (x1 - yd)
        return (s / eps) * gw


# ---------------------------------------------------------------- the command ----------

REPS_MAX = 100_000     # SysTick's 24 bits hold 671 M instructions


def make_inputs(folder: Path, params, *, n_cases: int = 2000, seed: int = 20261201, reps: int = 50,
                timed: int | None = None,
                seq_len: int | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """The harness's inputs: the params file's SIL closed loop (its first seq_len steps, at most
    the harness's SEQ_MAX) and the single-step cases with its gains."""
    seq, origin = inputs.sil_sequence(params)
    keep = min(len(seq), inputs.SEQ_MAX, seq_len if seq_len is not None else len(seq))
    origin["used"] = int(keep)
    if keep < len(seq) and seq_len is None:
        origin["note"] = f"the first {keep} of {len(seq)} samples: the harness holds {inputs.SEQ_MAX}"
    seq = seq[:keep]
    cases = inputs.pil_cases(params, n_cases, seed)
    inputs.write_inputs(folder, seq, cases, reps=reps, timed=timed)
    return seq, cases, origin


def pil(out: Path, params, *, source: Path, n_cases: int = 2000, seed: int = 20261201,
        reps: int = 50, timed: int | None = None, seq_len: int | None = None, runs: int = 1,
        timeout: float = 300, trace_steps: int = 4, contraction: bool = False) -> dict:
    """Build both harnesses, run them on the same inputs, compare; the "pil" report section. With
    contraction, also the informational build with the compiler's default flags (FMAs), compared
    with the same x86 results (firmware/contraction.py)."""
    if not 1 <= reps <= REPS_MAX:
        raise ValueError(f"reps must be in 1..{REPS_MAX} (SysTick's 24 bits hold 671 M instructions)")
    require(cross=True, qemu=True, native=True)
    img = build_images(out, source, params)
    exe = img["build"].native_pil()
    folder = out / "pil"
    seq, cases, origin = make_inputs(folder / "inputs", params, n_cases=n_cases, seed=seed,
                                     reps=reps, timed=timed, seq_len=seq_len)

    m4_runs = []
    for i in range(runs):
        d = folder / ("m4" if i == 0 else f"m4_run{i + 1}")
        stage(d, folder / "inputs")
        m4_runs.append(run_target(img["pil"], d, timeout))
    stage(folder / "x86", folder / "inputs")
    x86 = run_native(exe, folder / "x86", timeout)
    m4 = m4_runs[0]

    complete = len(m4.seq) == len(seq) and len(m4.cases) == len(cases)
    rep = {
        "params": params_summary(params),
        "source": str(source),
        "sequence_origin": origin,
        "steps": {"sequence": len(seq), "cases": len(cases), "total": len(seq) + len(cases),
                  "m4_sequence_outputs": int(len(m4.seq)), "m4_case_outputs": int(len(m4.cases)),
                  "x86_sequence_outputs": int(len(x86.seq)), "x86_case_outputs": int(len(x86.cases))},
        "complete": complete,
        "qemu_command": " ".join(qemu_command(img["pil"])),
        "seconds": {"qemu": [round(r.seconds, 3) for r in m4_runs], "x86": round(x86.seconds, 3)},
        "sequence": compare(m4.seq, x86.seq),
        "cases": compare(m4.cases, x86.cases),
        "stack_painted_bytes": m4.stack["stack_bytes"] if m4.stack else None,
    }
    if rep["cases"].get("same_shape"):
        args = tanh_arguments(cases)
        for row in rep["cases"]["first_rows"]:
            row["tanh_argument"] = float(args[row["index"]])
    gains = default_gains(source)
    if rep["sequence"].get("same_shape") and gains is not None:
        for row in rep["sequence"]["first_rows"]:       # the step replayed from the state before it
            k = row["index"]
            state = x86.seq[k - 1, 3:10].view(np.float32) if k > 0 else np.zeros(7, np.float32)
            row["tanh_argument"] = float(tanh_arguments(np.concatenate([seq[k], state, gains])[None])[0])
            row["t"] = round(k * float(gains[7]), 6)
    rep["bit_identical"] = bool(rep["sequence"].get("bit_identical") and rep["cases"].get("bit_identical"))
    rep["rc_identical"] = bool(complete and rep["sequence"].get("rc_mismatches") == 0
                               and rep["cases"].get("rc_mismatches") == 0)
    if m4.icount:
        rep["instructions"] = icount_summary(m4.icount)
        counts = [r.icount["instructions"] for r in m4_runs if r.icount]
        rep["instructions"]["runs"] = len(counts)
        rep["instructions"]["deterministic"] = all(c == counts[0] for c in counts) if len(counts) > 1 else None
        rep["instructions"]["per_step_file"] = str(folder / "m4" / inputs.ICOUNT_OUT)
        funcs = analysis.disassemble(img["pil"])
        reach = analysis.reachable("pam_ftc_step", funcs)
        rep["instructions"]["static_instructions"] = sum(funcs[f].n_insns for f in reach)
        rep["instructions"]["static_functions"] = reach
        if trace_steps > 0 and m4.icount["instructions"]:
            rep["instructions"]["trace_check"] = trace_check(
                img["pil"], folder / "trace", source, seq, x86.seq, m4.icount["instructions"],
                first=trace_steps, timeout=timeout)
    if contraction:
        from .contraction import contraction as host_defaults
        rep["contraction"] = host_defaults(out / "contract", source, folder / "inputs", x86, timeout)
    return rep


def print_pil(rep: dict) -> None:
    st, pm, o = rep["steps"], rep["params"], rep["sequence_origin"]
    print(f"{pm['scenario']} ({pm['path']}): SIL run of {pm['horizon']:g} s at ts {pm['ts']:g} s, "
          f"{o['samples']} of {o['planned']} samples" + (f" ({o['stopped']})" if o["stopped"] else "")
          + f", {o['used']} used")
    print(f"PIL: {st['sequence']} closed-loop steps + {st['cases']} single-step cases; outputs: "
          f"M4 {st['m4_sequence_outputs']}+{st['m4_case_outputs']}, "
          f"x86 {st['x86_sequence_outputs']}+{st['x86_case_outputs']}")
    print(f"  QEMU {', '.join(f'{s:.1f} s' for s in rep['seconds']['qemu'])}, x86 {rep['seconds']['x86']:.2f} s")
    for part in ("sequence", "cases"):
        c = rep[part]
        if not c.get("same_shape"):
            print(f"  {part}: row counts differ")
            continue
        print(f"  {part}: {c['differing_outputs']} of {c['outputs']} outputs differ "
              f"(in {c['differing_rows']} of {c['rows']} steps), max {c['max_ulp']} ulp, "
              f"return-code mismatches {c['rc_mismatches']}, codes {c['rc_histogram']}")
        print(f"    {'output':<10}{'differing':>10}{'max ulp':>10}")
        for name, v in c["per_output"].items():
            nan = f"  ({v['nan_mismatches']} NaN)" if v["nan_mismatches"] else ""
            print(f"    {name:<10}{v['differing']:>10}{v['max_ulp']:>10}{nan}")
        if c["first_rows"]:
            def where(r):
                what = ", ".join(f"{k} {v} ulp" for k, v in r["ulp"].items()) or "return code"
                arg = f", tanh argument {r['tanh_argument']:.4g}" if "tanh_argument" in r else ""
                return f"#{r['index']} ({what}{arg})"
            print("    differing steps: " + "; ".join(where(r) for r in c["first_rows"][:5])
                  + (" ..." if c["differing_rows"] > 5 else ""))
    if "instructions" in rep:
        i = rep["instructions"]
        det = {True: "yes", False: "NO", None: "not checked (one run)"}[i["deterministic"]]
        print(f"  instructions per pam_ftc_step on the M4 ({i['timed_steps']} steps x {i['reps']} "
              f"repetitions, resolution {i['resolution_instructions']:.2f}):")
        print(f"    median {i['median']:.1f}, max {i['max']:.1f} (step {i['argmax']}), "
              f"min {i['min']:.1f} (step {i['argmin']}), mean {i['mean']:.1f} instructions")
        print(f"    disassembly of pam_ftc_step and callees ({', '.join(i['static_functions'])}): "
              f"{i['static_instructions']} instructions")
        print(f"    loop overhead {i['overhead_instructions_per_rep']:.2f} instructions/rep subtracted; "
              f"4000 nops measured as {i['nop4000_instructions']} instructions; deterministic: {det}")
        if "trace_check" in i:
            t = i["trace_check"]
            print(f"    exact by QEMU trace (inside the step) at steps {t['steps']}: "
                  f"{t['trace_instructions']}; SysTick minus trace: {t['systick_minus_trace']}")
    if rep.get("stack_painted_bytes") is not None:
        print(f"  painted stack of pam_ftc_step over all steps: {rep['stack_painted_bytes']} bytes")
    if "contraction" in rep:
        from .contraction import print_contraction
        print_contraction(rep["contraction"])
