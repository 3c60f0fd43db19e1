"""The target matrix of `python -m firmware build`: each configuration (core, precision, -O) built,
measured and run on QEMU. Per row: the controller object's text/data/bss, the library functions the
step reaches, pam_ftc_step's worst-case stack (static and painted), the stack a control task needs
(firmware/stack.py), instructions per step over the params file's closed loop, and the outputs
against the x86-64 build of the same precision.

Every controller is compiled with -std=c99 -ffp-contract=off -ffreestanding (and no
-fno-math-errno): what a firmware project adds to its own flags. The PIL harness and startup code,
the measuring instrument, are built at -O2 for every row; the example firmware (the caller whose
frame a task needs) with the row's flags.
"""
from __future__ import annotations

import os
import statistics
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from . import analysis, inputs, stack
from .build import step_footprint
from .tools import HARNESS_FLAGS, M3, M4F, SRC, Build, Target, ToolError, example_defines, require

STD_FLAGS = ("-std=c99", "-ffp-contract=off")
CONTROLLER_FLAGS = ("-ffreestanding", "-Wall", "-Wextra", "-Werror", "-fstack-usage",
                    "-fcallgraph-info=su")
HARNESS_OPT = ("-O2",) + STD_FLAGS
NOP_TOLERANCE = 40          # 4000 nops must read as 4000 instructions within one tick
WORKERS = 2                 # rows built and run at the same time


@dataclass(frozen=True)
class Config:
    """One row: the core, the build (generated/c_f32 "single" or generated/c "double"), the -O,
    and the timing repetitions (resolution 40/reps instructions; fewer for the slow rows so that
    the whole matrix stays within about a minute)."""
    key: str
    target: Target
    precision: str
    opt: str
    reps: int

    @property
    def label(self) -> str:
        return f"{self.target.name} {self.precision} {self.opt}"


CONFIGS = (
    Config("m4f-single-O2", M4F, "single", "-O2", 50),
    Config("m4f-single-Os", M4F, "single", "-Os", 50),
    Config("m4f-single-O0", M4F, "single", "-O0", 40),
    Config("m3-single-Os", M3, "single", "-Os", 10),
    Config("m4f-double-O2", M4F, "double", "-O2", 8),
    Config("m3-double-Os", M3, "double", "-Os", 8),
)


def controller_flags(cfg: Config) -> tuple[str, ...]:
    """The controller's flags after the core's and the row's -O and STD_FLAGS."""
    return CONTROLLER_FLAGS + (("-Wdouble-promotion",) if cfg.precision == "single" else ())


def x86_reference(folder: Path, source: Path, staged: Path, timeout: float):
    """The harness and the controller built for x86-64 (gcc, NATIVE_FLAGS) and run on the inputs."""
    from .pil import run_native, stage
    exe = Build(folder, source).native_pil("pil_x86")
    stage(folder / "run", staged)
    return run_native(exe, folder / "run", timeout)


def measure(cfg: Config, source: Path, folder: Path, params, seq, cases, x86, timeout: float) -> dict:
    """Build, analyse and run one configuration; its row of the matrix."""
    from .pil import compare, run_target
    b = Build(folder, source, target=cfg.target, opt=(cfg.opt, *STD_FLAGS))
    ctl = b.cc(source, controller_flags(cfg), "pam_ftc")
    start = b.cc(SRC / "startup.c", ("-Wall", "-Wextra", "-Werror"), "startup", opt=HARNESS_OPT)
    harness = b.cc(SRC / "pil_main.c", HARNESS_FLAGS, opt=HARNESS_OPT)
    example = b.cc(SRC / "main_example.c", HARNESS_FLAGS + example_defines(params) + ("-fstack-usage",))
    pil_elf = b.link("pil", [start, harness, ctl])
    b.link("example", [start, example, ctl])

    fp = step_footprint(pil_elf, b.obj / "pam_ftc.su", b.obj / "pam_ftc.ci")
    caller = analysis.read_su(b.obj / "main_example.su").get("main")
    if caller is None or caller["qualifier"] != "static":
        raise ToolError(f"main_example.c's main has no static frame in its .su: {caller}")
    size = analysis.object_size(ctl)

    run = folder / "run"
    inputs.write_inputs(run, seq, cases, reps=cfg.reps)
    m = run_target(pil_elf, run, timeout, cfg.target)
    if m.icount is None or m.stack is None:
        raise ToolError(f"the harness wrote no instruction counts or stack figure in {run}")
    ic = m.icount
    nops = ic["nop4000_ticks"] * ic["insn_per_tick"]
    if abs(nops - 4000) > NOP_TOLERANCE:
        raise ToolError(f"4000 nops read as {nops} instructions on {cfg.target.machine}: SysTick is "
                        "not counting instructions (QEMU -icount)")
    same = {part: compare(getattr(m, part), getattr(x86, part)) for part in ("seq", "cases")}
    if not all(c.get("same_shape") for c in same.values()):
        raise ToolError(f"the target and x86 harnesses wrote different numbers of results in {run}")
    libs = [r for r in fp["symbols"] if r["called_by_step"] and r["library"] != "project"]
    dis = fp["stack_disassembly"]
    counts = ic["instructions"]
    return {
        "params_sha256": params.sha256, "params_path": str(params.path),
        "config": cfg.key, "label": cfg.label, "core": cfg.target.name, "precision": cfg.precision,
        "opt": cfg.opt, "source": str(source), "qemu_machine": cfg.target.machine,
        "controller_flags": [*cfg.target.cpu_flags, cfg.opt, *STD_FLAGS, *controller_flags(cfg)],
        "text_bytes": size["text"], "data_bytes": size["data"], "bss_bytes": size["bss"],
        "library_text_bytes": sum(x["bytes"] for x in fp["library_sections"]),
        "library_data_bytes": sum(x["bytes"] for x in fp["library_data_sections"]),
        "library_text_sections": fp["library_sections"],
        "library_data_sections": fp["library_data_sections"],
        "library_functions": [{"symbol": r["symbol"], "library": r["library"], "origin": r["origin"],
                               "bytes": r["bytes"]} for r in libs],
        **stack.task_stack(dis["bytes"], caller["bytes"], cfg.target.fpu),
        "stack_step_path": dis["path"],
        "stack_step_su_only_bytes": fp["stack_su"]["bytes"],
        "stack_step_painted_bytes": m.stack["stack_bytes"],
        "instructions_per_step_median": statistics.median(counts),
        "instructions_per_step_max": max(counts),
        "instructions_per_step_min": min(counts),
        "instructions_resolution": ic["insn_per_tick"] / ic["reps"],
        "instructions_steps": len(counts), "reps": ic["reps"],
        "x86_differing_outputs": sum(c["differing_outputs"] for c in same.values()),
        "x86_rc_mismatches": sum(c["rc_mismatches"] for c in same.values()),
        "x86_max_ulp": max(c["max_ulp"] for c in same.values()),
    }


def double_source(single: Path) -> Path:
    """The double build beside a single one: <tree>/c/pam_ftc.c for <tree>/c_f32/pam_ftc.c."""
    return single.parent.parent / "c" / "pam_ftc.c"


def matrix(out: Path, params, single: Path, double: Path, timeout: float = 120) -> list[dict]:
    """Every configuration of CONFIGS for the params file; ToolError naming the row that failed."""
    require(cross=True, qemu=True, native=True)
    if not double.is_file() or not (double.parent / "pam_ftc.h").is_file():
        raise ToolError(f"the double build {double} (with pam_ftc.h) is missing: the matrix's double "
                        "rows need it (python -m codegen writes it beside c_f32)")
    seq, _ = inputs.sil_sequence(params)
    seq = seq[:inputs.SEQ_MAX]
    cases = inputs.pil_cases(params)
    root = out / "matrix"
    inputs.write_inputs(root / "inputs", seq, cases)
    sources = {"single": single, "double": double}
    x86 = {}
    for prec, src in sources.items():
        try:
            x86[prec] = x86_reference(root / f"x86-{prec}", src, root / "inputs", timeout)
        except ToolError as e:
            raise ToolError(f"matrix: the x86-64 reference of the {prec} build failed:\n{e}") from None
    def row(cfg: Config) -> dict:
        try:
            return measure(cfg, sources[cfg.precision], root / cfg.key, params, seq, cases,
                           x86[cfg.precision], timeout)
        except (ToolError, ValueError) as e:
            raise ToolError(f"matrix row {cfg.key} ({cfg.label}) failed:\n{e}") from None
    # every step of a row is a compiler or QEMU process: two rows at a time keep two cores busy
    pool = ThreadPoolExecutor(max_workers=max(1, min(WORKERS, os.cpu_count() or 1)))
    futures = [pool.submit(row, cfg) for cfg in CONFIGS]
    try:
        return [f.result() for f in futures]
    finally:                  # after a failure, the rows not yet started are not started
        pool.shutdown(wait=True, cancel_futures=True)
