"""The Cortex-M4F target (firmware/): cross build, sizes and stack, processor-in-the-loop on QEMU's
mps2-an386 against the same harness built for x86-64, the target matrix (M4F, M3, both builds) and
the informational host-default (FMA) build of make pil.

Needs gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm and gcc (`make test` installs them
with apt); every test fails, with the install command, if one is missing. About 55 s (the target
matrix of build, twice, is about half of it).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, mutate_many, mutate_params

if str(ROOT) not in sys.path:      # firmware/ is not (yet) in pyproject's package list
    sys.path.insert(0, str(ROOT))

from firmware import MissingTool  # noqa: E402
from firmware.tools import SRC, Build, DEFAULT_SOURCE, ToolError, qemu, require  # noqa: E402

try:
    require(cross=True, qemu=True, native=True)
    MISSING = None
except MissingTool as e:
    MISSING = str(e)


@pytest.fixture(autouse=True)
def _tools_present():
    """A missing tool fails loudly (make test installs them): never a silent skip."""
    assert MISSING is None, f"firmware tools: {MISSING}"


def firmware_cli(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "firmware", *args], cwd=ROOT, capture_output=True,
                          text=True, env=env, timeout=600)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("fw_build")
    p = firmware_cli("build", "--out", str(out))
    report = json.loads((out / "report.json").read_text()) if (out / "report.json").exists() else None
    return p, out, report


@pytest.fixture(scope="module")
def pil_run(tmp_path_factory):
    """The full PIL run (20,000 closed-loop steps + the single-step cases), QEMU twice."""
    out = tmp_path_factory.mktemp("fw_pil")
    p = firmware_cli("pil", "--out", str(out), "--runs", "2")
    report = json.loads((out / "report.json").read_text()) if (out / "report.json").exists() else None
    return p, out, report


# ---------------------------------------------------------------- build ----------

def test_build_succeeds_with_sizes_and_stack(built):
    p, out, report = built
    assert p.returncode == 0, p.stdout + p.stderr
    b = report["build"]
    obj = b["controller_object"]
    assert obj["text"] > 0 and obj["data"] >= 0 and obj["bss"] >= 0
    # no mutable state in the controller (README: no file-scope mutable state)
    assert obj["data"] == 0 and obj["bss"] == 0
    step = {r["symbol"]: r for r in b["linked_step"]["symbols"]}
    assert step["pam_ftc_step"]["bytes"] > 0
    assert b["linked_step"]["text_bytes"]["total"] >= step["pam_ftc_step"]["bytes"]
    st = b["stack"]
    assert st["su_callgraph"]["functions"]["pam_ftc_step"]["qualifier"] == "static"
    assert st["su_callgraph"]["bytes"] > 0
    painted = st["painted"]["bytes"]
    assert 0 < painted <= st["disassembly"]["bytes"], st
    assert painted < st["painted"]["painted_region_bytes"]
    assert "bytes" in p.stdout and "painted" in p.stdout


def test_build_controller_is_single_precision_on_the_m4(built):
    """No double-precision helper (soft-float __aeabi_d*) and no libm call for sqrtf/fabsf."""
    _, _, report = built
    names = [r["symbol"] for r in report["build"]["linked_step"]["symbols"] if r["called_by_step"]]
    assert not [n for n in names if n.startswith("__aeabi_d") or n in ("sqrt", "tanh", "fabs")], names
    assert "sqrtf" not in names and "fabsf" not in names, "the single build has its own sqrt (vsqrt.f32) and |x|"


def test_example_firmware_builds_and_runs(built):
    p, out, report = built
    assert (out / "example.elf").exists()
    assert report["build"]["example_run"]["exit_status"] == 0
    assert "500 samples, 0 controller errors" in report["build"]["example_run"]["stdout"]


def test_cmake_toolchain_builds_the_example(tmp_path):
    """The example needs its scenario as -D macros (here the reference's, through CFLAGS, which
    CMake puts before the toolchain file's flags)."""
    from derivation.params import load_params
    from firmware.tools import example_defines
    env = dict(os.environ, CFLAGS=" ".join(example_defines(load_params())))
    cfg = subprocess.run(["cmake", "-S", str(SRC), "-B", str(tmp_path), "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON",
                          f"-DCMAKE_TOOLCHAIN_FILE={SRC / 'toolchain-arm-none-eabi.cmake'}"],
                         capture_output=True, text=True, timeout=120, env=env)
    assert cfg.returncode == 0, cfg.stdout + cfg.stderr
    # the toolchain gives the README's flags: -O2 (no CMake Release -O3), -ffp-contract=off, nothing else
    # the controller needs (no -fno-math-errno: the single build has no libm call to spare it), and no
    # specs imposed on the user's executables (the AN386 images add theirs)
    commands = json.loads((tmp_path / "compile_commands.json").read_text())
    ctl = [c["command"] for c in commands if c["file"].endswith("pam_ftc.c")]
    assert ctl and all("-O2" in c and "-O3" not in c and "-fno-math-errno" not in c and "-ffp-contract=off" in c
                       for c in ctl), ctl
    cache = (tmp_path / "CMakeCache.txt").read_text()
    linker = [line for line in cache.splitlines() if line.startswith("CMAKE_EXE_LINKER_FLAGS:")]
    assert linker and "specs" not in linker[0], linker
    bld = subprocess.run(["cmake", "--build", str(tmp_path), "--target", "example"],
                         capture_output=True, text=True, timeout=300)
    assert bld.returncode == 0, bld.stdout + bld.stderr
    r = qemu(tmp_path / "example.elf", tmp_path, timeout=60, icount=False)
    assert r.returncode == 0, r.stdout + r.stderr


# ---------------------------------------------------------------- target matrix ----------

def matrix_rows(report) -> dict:
    return {r["config"]: r for r in report["matrix"]}


def test_matrix_has_a_row_per_configuration(built):
    """`make firmware` measures every configuration of the target matrix and prints the table."""
    from firmware.matrix import CONFIGS
    p, out, report = built
    assert p.returncode == 0, p.stdout + p.stderr
    rows = report["matrix"]
    assert [r["config"] for r in rows] == [c.key for c in CONFIGS]
    assert {(r["core"], r["precision"], r["opt"]) for r in rows} == {
        ("Cortex-M4F", "single", "-O2"), ("Cortex-M4F", "single", "-Os"), ("Cortex-M4F", "single", "-O0"),
        ("Cortex-M3", "single", "-Os"), ("Cortex-M4F", "double", "-O2"), ("Cortex-M3", "double", "-Os")}
    for r in rows:
        assert r["params_sha256"] == report["build"]["params"]["sha256"]
        assert r["source"].endswith(("c_f32/pam_ftc.c" if r["precision"] == "single" else "c/pam_ftc.c"))
        flags = r["controller_flags"]
        assert {"-std=c99", "-ffp-contract=off", "-ffreestanding", r["opt"]} <= set(flags), flags
        assert "-fno-math-errno" not in flags
        assert r["label"] in p.stdout        # the console table
    assert "target matrix" in p.stdout and "insn median" in p.stdout


def test_matrix_sizes_are_the_objects(built):
    """text/data/bss are arm-none-eabi-size of each row's controller object, > 0 text, no mutable
    state; the single build reaches no libm on either core (the M3 only libgcc's soft float), the
    double build newlib's tanh and sqrt."""
    from firmware import analysis
    _, out, report = built
    for key, r in matrix_rows(report).items():
        assert r["text_bytes"] > 0 and r["data_bytes"] == 0 and r["bss_bytes"] == 0, key
        assert analysis.object_size(out / "matrix" / key / "obj" / "pam_ftc.o") == {
            "text": r["text_bytes"], "data": r["data_bytes"], "bss": r["bss_bytes"]}
        libs = {f["library"] for f in r["library_functions"]}
        names = {f["symbol"] for f in r["library_functions"]}
        assert r["library_text_bytes"] == sum(x["bytes"] for x in r["library_text_sections"])
        if r["precision"] == "single":
            assert libs <= ({"libgcc"} if r["core"] == "Cortex-M3" else set()), (key, names)
        else:
            assert {"tanh", "sqrt"} <= names and r["library_text_bytes"] > 1000, (key, names)
            # newlib's sqrt sets errno: __errno and its reent block come along (.data)
            assert "__errno" in names and r["library_data_bytes"] > 0, key
    rows = matrix_rows(report)
    text = {k: r["text_bytes"] for k, r in rows.items()}
    assert text["m4f-single-Os"] < text["m4f-single-O2"] < text["m4f-single-O0"]


def test_matrix_stack_figures_add_up(built):
    """The task's stack is the step's worst case + the caller's frame + the exception frame
    (32 B or, with the FPU, 104 B, + 4 B alignment); the static step figure bounds the painted one."""
    _, out, report = built
    for key, r in matrix_rows(report).items():
        step, caller, exc = r["stack_step_bytes"], r["stack_caller_bytes"], r["stack_exception_frame_bytes"]
        assert step > 0 and caller > 0
        assert exc == (108 if r["core"] == "Cortex-M4F" else 36), key
        assert r["stack_task_bytes"] == step + caller + exc >= step
        rtos = 100 if r["core"] == "Cortex-M4F" else 32        # r4-r11 (+ r14, s16-s31 on the M4F)
        assert r["stack_task_freertos_bytes"] == r["stack_task_bytes"] + rtos
        assert 0 < r["stack_step_painted_bytes"] <= step, key
        assert r["stack_step_su_only_bytes"] <= step and r["stack_step_path"][0] == "pam_ftc_step"
        # the caller's frame is main_example.c's main, as its .su says
        su = (out / "matrix" / key / "obj" / "main_example.su").read_text()
        assert any(line.split("\t")[0].endswith(":main") and line.split("\t")[1] == str(caller)
                   for line in su.splitlines()), su
    rows = matrix_rows(report)
    assert rows["m4f-single-O0"]["stack_step_bytes"] > rows["m4f-single-O2"]["stack_step_bytes"]
    # the double build's worst path runs through newlib's tanh
    assert "tanh" in rows["m4f-double-O2"]["stack_step_path"]


def test_matrix_instruction_counts_ordered_and_outputs_checked(built):
    """Instructions per step over the closed loop: the M4F's FPU at -O2 is the cheapest of the
    -O2/-O0 pair and of the cores; soft float on the M3 costs an order of magnitude more; the double
    build (software double on both cores, libm's tanh) more again. The single rows are bit for bit
    the x86 build; every row ran every step of the closed loop."""
    _, out, report = built
    rows = matrix_rows(report)
    med = {k: r["instructions_per_step_median"] for k, r in rows.items()}
    for k, r in rows.items():
        assert 0 < r["instructions_per_step_min"] <= med[k] <= r["instructions_per_step_max"], k
        pm = report["build"]["params"]
        assert r["instructions_steps"] == round(pm["horizon"] / pm["ts"])
        assert r["instructions_resolution"] == 40 / r["reps"]
        if r["precision"] == "single":
            assert r["x86_differing_outputs"] == 0 and r["x86_rc_mismatches"] == 0, k
    assert med["m4f-single-O2"] < med["m4f-single-O0"]
    assert med["m3-single-Os"] > 5 * max(med["m4f-single-O2"], med["m4f-single-Os"])
    assert med["m4f-double-O2"] > med["m3-single-Os"] and med["m3-double-Os"] > med["m3-single-Os"]


def test_matrix_instruction_counts_repeat_exactly(built, tmp_path):
    """QEMU -icount makes the counts deterministic: the M4F -O2 row's image run again on its
    inputs writes the same per-step counts and the same outputs."""
    from firmware.pil import run_target, stage
    _, out, report = built
    row = out / "matrix" / "m4f-single-O2"
    stage(tmp_path, row / "run")
    run_target(row / "pil.elf", tmp_path, 120)
    for name in ("pil_icount.txt", "pil_seq_out.txt", "pil_cases_out.txt"):
        assert (tmp_path / name).read_text() == (row / "run" / name).read_text(), name


def test_table_is_the_reports_matrix(built):
    """python -m firmware table: the Markdown table of report.json's matrix, one line per row."""
    _, out, report = built
    p = firmware_cli("table", "--out", str(out))
    assert p.returncode == 0, p.stderr
    lines = [line for line in p.stdout.splitlines() if line.startswith("| Cortex")]
    assert len(lines) == len(report["matrix"])
    for line, r in zip(lines, report["matrix"]):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[0] == r["label"] and cells[1] == f"{r['text_bytes']:,}"
        assert cells[9] == f"{r['stack_task_bytes']:,}"
    assert "task stack B" in p.stdout and "instructions/step median" in p.stdout


def test_table_without_a_matrix_exits_1(tmp_path):
    p = firmware_cli("table", "--out", str(tmp_path))
    assert p.returncode == 1 and "python -m firmware build" in p.stderr and "Traceback" not in p.stderr


def test_matrix_row_failure_is_a_clear_error(tmp_path):
    """A configuration that does not build (here: an #error at -Os on the M4F only) stops build with
    exit 1 and a message naming the row; the run publishes nothing (all-or-nothing: the old folder,
    here none, stays), and leaves no staging folder."""
    import shutil as sh
    tree = tmp_path / "tree"
    for sub in ("c_f32", "c"):
        sh.copytree(DEFAULT_SOURCE.parent.parent / sub, tree / sub)
    src = tree / "c_f32" / "pam_ftc.c"
    src.write_text(src.read_text() + "\n#if defined(__ARM_ARCH_7EM__) && defined(__OPTIMIZE_SIZE__)\n"
                                     "#error no -Os today\n#endif\n")
    out = tmp_path / "out"
    p = firmware_cli("build", "--source", str(src), "--out", str(out), "--no-paint", "--no-run-example")
    assert p.returncode == 1, p.stdout + p.stderr
    assert "matrix row m4f-single-Os (Cortex-M4F single -Os) failed" in p.stderr, p.stderr
    assert "no -Os today" in p.stderr and "Traceback" not in p.stderr
    assert not out.exists() and sorted(x.name for x in tmp_path.iterdir()) == ["tree"]


# ---------------------------------------------------------------- faults ----------

FAULTS = {
    "bad_read": ("return (int)*(volatile unsigned *)0x60000000u;", 133, "BusFault"),
    "undefined": ('__asm__ volatile("udf #0"); return 0;', 134, "UsageFault"),
    "div_zero": ("volatile int z = 0; return 10 / z;", 134, "UsageFault"),
    "exit_7": ("return 7;", 7, None),
    # the stack pointer outside RAM: the fault handler cannot even stack its frame; QEMU reports
    # a lockup and aborts (SIGABRT), still not 0
    "lockup": ('__asm__ volatile("ldr r0, =0x30000000\\n\\tmov sp, r0\\n\\tudf #0" ::: "r0"); return 0;',
               None, None),
}


@pytest.mark.parametrize("name", FAULTS)
def test_fault_makes_qemu_exit_nonzero(tmp_path, name):
    body, status, fault = FAULTS[name]
    src = tmp_path / f"{name}.c"
    src.write_text(f"int main(void);\nint main(void)\n{{\n    {body}\n}}\n")
    b = Build(tmp_path, DEFAULT_SOURCE)
    elf = b.link(name, [b.startup(), b.cc(src, ("-Wall",))])
    r = qemu(elf, tmp_path, timeout=30)
    if status is None:
        assert r.returncode != 0, r.stdout + r.stderr
    else:
        assert r.returncode == status, r.stdout + r.stderr
    if fault:
        assert f"FAULT: {fault}" in r.stdout + r.stderr


# ---------------------------------------------------------------- PIL ----------

def test_pil_completes_every_step_with_the_x86_return_codes(pil_run):
    p, out, report = pil_run
    assert report is not None, p.stdout + p.stderr
    r = report["pil"]
    st = r["steps"]
    assert st["sequence"] == 20000 and st["total"] >= 22000
    assert r["complete"], st
    assert st["m4_sequence_outputs"] == st["x86_sequence_outputs"] == st["sequence"]
    assert st["m4_case_outputs"] == st["x86_case_outputs"] == st["cases"]
    assert r["sequence"]["rc_mismatches"] == 0 and r["cases"]["rc_mismatches"] == 0
    assert r["rc_identical"]
    # the hand-made cases reach every error code but ERR_ARG (the harness passes no NULL)
    assert set(r["cases"]["rc_histogram"]) == {"0", "2", "3", "4", "5"}


def test_pil_outputs_bit_identical_to_x86(pil_run):
    """Fails while the generated float code calls libm's tanhf (newlib's and glibc's differ by a
    few ulp on rare arguments); the portable tanhf makes every output identical."""
    p, out, report = pil_run
    r = report["pil"]
    detail = {part: {k: r[part][k] for k in ("differing_outputs", "max_ulp", "first_rows")}
              for part in ("sequence", "cases")}
    assert r["bit_identical"], json.dumps(detail, indent=1)
    assert p.returncode == 0, p.stdout + p.stderr


def test_pil_instruction_counts_deterministic_and_plausible(pil_run):
    p, out, report = pil_run
    runs = []
    for d in ("m4", "m4_run2"):
        lines = (out / "pil" / d / "pil_icount.txt").read_text().splitlines()
        runs.append([line for line in lines if line[:1].isdigit()])
    assert len(runs[0]) == 20000
    assert runs[0] == runs[1], "two QEMU runs gave different SysTick counts"
    i = report["pil"]["instructions"]
    assert i["deterministic"] is True
    counts = np.array([float(line.split()[1]) for line in runs[0]])
    assert np.all((counts >= 20) & (counts <= 5000)), (counts.min(), counts.max())
    # the tick is 40 instructions: 4000 nops read as 100 ticks (+-1 for the phase)
    assert abs(i["nop4000_instructions"] - 4000) <= 40
    # SysTick agrees with the exact instruction trace of the first steps, up to the call site
    # (argument set-up and bl, a few instructions) and the resolution 40/reps
    t = i["trace_check"]
    assert all(0 <= d <= 10 for d in t["systick_minus_trace"]), t
    # and a step executes about as many instructions as its disassembly holds (straight-line
    # code with a few short loops over the 3 + 4 + 9 values it checks)
    static = i["static_instructions"]
    assert 0.3 * static <= i["median"] <= 3 * static, (i["median"], static)


def test_pil_painted_stack_matches_build(built, pil_run):
    _, _, b = built
    _, _, p = pil_run
    assert p["pil"]["stack_painted_bytes"] > 0
    assert p["pil"]["stack_painted_bytes"] <= b["build"]["stack"]["disassembly"]["bytes"]


# ---------------------------------------------------------------- contraction (FMA) -------------

def test_pil_reports_the_host_default_builds_difference(pil_run):
    """make pil also builds the controller with the compiler's defaults (gnu17: -ffp-contract=fast)
    and reports its difference from x86; the numbers are those of the run: the FMAs are in the
    image's disassembly, the differences recomputed from the result files. pil still passes."""
    from firmware.contraction import GROUPS, fma_count, summary
    from firmware.pil import compare, read_results
    p, out, report = pil_run
    assert p.returncode == 0, p.stdout + p.stderr
    c = report["pil"]["contraction"]
    assert "-ffp-contract=off" not in c["flags"] and not any(f.startswith("-std") for f in c["flags"])
    assert "-ffp-contract=off" not in c["compile_command"]
    assert c["fma_instructions"] > 0
    assert fma_count(out / "contract" / "pil_contract.elf") == c["fma_by_function"]
    assert sum(c["fma_by_function"].values()) == c["fma_instructions"]
    for part, name in (("sequence", "seq"), ("cases", "cases")):
        mine = read_results(out / "contract" / "run" / f"pil_{name}_out.txt")
        x86 = read_results(out / "pil" / "x86" / f"pil_{name}_out.txt")
        again = summary(compare(mine, x86))
        assert again == c[part], part
        assert set(c[part]["max_ulp"]) == set(GROUPS)
    # FMAs change the closed loop's estimates (the differences accumulate in the carried state)
    assert c["sequence"]["differing_outputs"] > 0 and c["sequence"]["max_ulp"]["p_hat"] > 0
    assert "FMAs in pam_ftc_*" in p.stdout and "host-default build" in p.stdout


def test_compare_reads_double_results(tmp_path):
    """The double build's results (16 hex digits per output): read as uint64, ulps of doubles."""
    from firmware.pil import compare, read_results
    one = np.float64(1.0).view(np.uint64)
    line = "00000000 " + " ".join([f"{int(one):016x}"] * 9)
    up = np.nextafter(1.0, 2.0).view(np.uint64)
    (tmp_path / "a.txt").write_text(line + "\n" + line + "\n")
    other = "00000000 " + " ".join([f"{int(up):016x}"] + [f"{int(one):016x}"] * 8)
    (tmp_path / "b.txt").write_text(line + "\n" + other + "\n")
    a, b = read_results(tmp_path / "a.txt"), read_results(tmp_path / "b.txt")
    assert a.dtype == np.uint64 and a.shape == (2, 10)
    c = compare(a, b)
    assert c["differing_outputs"] == 1 and c["per_output"]["v"]["max_ulp"] == 1
    neg, pos = np.float64(-1e-300).view(np.uint64), np.float64(1e-300).view(np.uint64)
    from firmware.pil import ulp_distance
    assert int(ulp_distance(np.array([neg]), np.array([pos]))[0]) == 2 * int(pos)


# ---------------------------------------------------------------- CLI and comparison ----------

def test_cli_help():
    for cmd in ("build", "pil", "table"):
        p = firmware_cli(cmd, "--help")
        assert p.returncode == 0 and "--out" in p.stdout
    assert "--require-bit-exact" in firmware_cli("pil", "--help").stdout
    assert "--no-contraction" in firmware_cli("pil", "--help").stdout
    assert "--no-matrix" in firmware_cli("build", "--help").stdout


def test_missing_tool_exits_2_with_the_apt_command(tmp_path):
    env = dict(os.environ, PATH=str(tmp_path))
    p = firmware_cli("build", "--out", str(tmp_path / "out"), env=env)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "apt-get install -y" in p.stderr and "gcc-arm-none-eabi" in p.stderr


def test_compare_counts_ulps():
    from firmware.pil import compare

    def row(rc, *vals):
        return [rc] + [int(np.float32(v).view(np.uint32)) for v in vals] + [0] * (9 - len(vals))

    one = np.float32(1.0)
    up3 = np.nextafter(np.nextafter(np.nextafter(one, np.float32(2)), np.float32(2)), np.float32(2))
    a = np.array([row(0, 1.0, -2.0), row(0, 0.0), row(0, np.nan), row(3)], dtype=np.uint32)
    b = np.array([row(0, up3, -2.0), row(0, -0.0), row(0, 1.0), row(4)], dtype=np.uint32)
    c = compare(a, b)
    assert c["per_output"]["v"] == {"differing": 3, "max_ulp": 3, "nan_mismatches": 1}
    assert c["rc_mismatches"] == 1 and not c["bit_identical"]
    assert c["first_differing_row"] == 0 and c["differing_rows"] == 4
    assert compare(a, a)["bit_identical"]


# ---------------------------------------------------------------- another params file ----------

# A scenario unlike the paper's Section 5 in every number the firmware uses.
SCENARIO = {("simulation", "ts"): "0.002", ("simulation", "horizon"): "2.0",
            ("reference", "amplitude"): "0.4", ("reference", "omega_over_pi"): "0.3",
            ("initial", "x1"): "0.3", ("scenario", "paper_section5"): "false",
            ("scenario", "name"): '"firmware test joint"'}
SMALL_PIL = ("--cases", "200", "--seq-len", "2000", "--reps", "5")


def scenario_text() -> str:
    return mutate_many(SCENARIO)


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    """build and pil (small) of a /tmp params file with the default --out: build/<stem>/firmware."""
    stem = f"fw_scenario_{os.getpid()}"
    path = tmp_path_factory.mktemp("fw_params") / f"{stem}.toml"
    path.write_text(scenario_text())
    home = ROOT / "build" / stem
    shutil.rmtree(home, ignore_errors=True)
    b = firmware_cli("build", "--params", str(path))
    p = firmware_cli("pil", "--params", str(path), *SMALL_PIL)
    out = home / "firmware"
    report = json.loads((out / "report.json").read_text()) if (out / "report.json").exists() else None
    yield path, out, b, p, report
    shutil.rmtree(home, ignore_errors=True)


def test_scenario_reports_under_build_stem(scenario):
    path, out, b, p, report = scenario
    assert b.returncode == 0, b.stdout + b.stderr
    assert p.returncode == 0, p.stdout + p.stderr
    assert report is not None and {"build", "pil"} <= set(report), report and list(report)
    for part in ("build", "pil"):
        pm = report[part]["params"]
        assert pm["path"] == str(path) and pm["ts"] == 0.002 and pm["scenario"] == "firmware test joint"
        # the controller generated from that file, not generated/c_f32
        assert report[part]["source"] == str(out.parent / "c_f32" / "pam_ftc.c")
    assert "firmware test joint" in b.stdout and "ts 0.002 s" in b.stdout


def test_scenario_pil_runs_the_files_loop_bit_identically(scenario):
    _, out, _, p, report = scenario
    r = report["pil"]
    assert r["bit_identical"] and r["rc_identical"] and r["complete"], r["steps"]
    # horizon/ts = 1000 samples of the file's SIL run (fewer than --seq-len), 200 random cases
    assert r["steps"]["sequence"] == 1000 and r["sequence_origin"]["samples"] == 1000
    from firmware.inputs import fixed_cases
    assert r["steps"]["cases"] == 200 + fixed_cases()
    assert r["instructions"]["reps"] == 5
    seq = np.fromfile(out / "pil" / "inputs" / "pil_seq.bin", dtype="<f4").reshape(-1, 5)
    w = 0.3 * math.pi
    np.testing.assert_array_equal(seq[0], np.float32([0.3, 0.0, 0.4, 0.0, -0.4 * w * w]))
    cases = np.fromfile(out / "pil" / "inputs" / "pil_cases.bin", dtype="<f4").reshape(-1, 20)
    # the first hand-made case carries the file's gains and ts (after 200 random + 4000 tanh-range)
    np.testing.assert_array_equal(cases[4200, 12:], np.float32([2, 10, 5, 5, 2, 2, 0.1, 0.002]))


def test_scenario_matrix_uses_the_files_builds_and_loop(scenario):
    """The matrix of another params file: both of its generated builds (build/<stem>/c_f32 and c),
    its closed loop (horizon/ts = 1000 steps), its SHA-256 on every row."""
    path, out, b, _, report = scenario
    from derivation.params import load_params
    sha = load_params(path).sha256
    rows = report["matrix"]
    assert len(rows) == 6 and all(r["params_sha256"] == sha for r in rows)
    for r in rows:
        sub = "c_f32" if r["precision"] == "single" else "c"
        assert r["source"] == str(out.parent / sub / "pam_ftc.c")
        assert r["instructions_steps"] == 1000
    assert "target matrix" in b.stdout


def test_scenario_example_gets_the_files_numbers(scenario):
    _, _, _, _, report = scenario
    b = report["build"]
    cmd = b["example_compile_command"]
    for macro in ("-DPAM_EXAMPLE_YD_AMPLITUDE=0.4f", f"-DPAM_EXAMPLE_YD_OMEGA={0.3 * math.pi!r}f",
                  "-DPAM_EXAMPLE_X1_0=0.3f", "-DPAM_EXAMPLE_X2_0=0.0f", "-DPAM_EXAMPLE_TS=0.002f"):
        assert macro in cmd, cmd
    assert b["example_run"]["exit_status"] == 0
    assert "500 samples, 0 controller errors" in b["example_run"]["stdout"]
    assert 0 < b["stack"]["painted"]["bytes"] <= b["stack"]["disassembly"]["bytes"]


def test_example_refuses_to_build_without_the_scenario(tmp_path):
    from firmware.tools import HARNESS_FLAGS
    b = Build(tmp_path, DEFAULT_SOURCE)
    with pytest.raises(ToolError, match="PAM_EXAMPLE_YD_AMPLITUDE"):
        b.cc(SRC / "main_example.c", HARNESS_FLAGS)


def test_example_exits_1_when_ts_is_not_the_controllers(tmp_path):
    """The -D sample period of another file than the controller's: the example stops at once."""
    from derivation.params import load_params
    from firmware.tools import HARNESS_FLAGS, example_defines
    defs = tuple(d if not d.startswith("-DPAM_EXAMPLE_TS=") else "-DPAM_EXAMPLE_TS=0.004f"
                 for d in example_defines(load_params()))
    b = Build(tmp_path, DEFAULT_SOURCE)
    elf = b.link("example", [b.startup(), b.cc(SRC / "main_example.c", HARNESS_FLAGS + defs), b.controller()])
    r = qemu(elf, tmp_path, timeout=60, icount=False)
    assert r.returncode == 1 and "not the same params file" in r.stdout, r.stdout + r.stderr


def test_stack_probe_and_cases_follow_the_file(tmp_path):
    from derivation.params import load_params
    from firmware import inputs
    path = tmp_path / "probe.toml"
    path.write_text(scenario_text())
    params, paper = load_params(path), load_params()
    seq = inputs.synthetic_sequence(params)
    w = 0.3 * math.pi
    np.testing.assert_allclose(seq[0], [0.3, 0.0, 0.4, 0.0, -0.4 * w * w], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(seq[1, 2], 0.4 * math.cos(w * 0.002), rtol=1e-6)   # sampled every ts
    assert not np.array_equal(seq, inputs.synthetic_sequence(paper))
    hand = inputs.special_cases(inputs.file_gains(params))
    assert np.all(hand[0, 12:] == np.float32(inputs.file_gains(params)))
    assert len(inputs.pil_cases(params, 10)) == 10 + inputs.fixed_cases()


def test_out_option_is_honoured(scenario, tmp_path):
    path = scenario[0]
    out = tmp_path / "fw"
    p = firmware_cli("build", "--params", str(path), "--out", str(out), "--no-paint", "--no-run-example",
                     "--no-matrix")
    assert p.returncode == 0, p.stdout + p.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["build"]["params"]["ts"] == 0.002 and "matrix" not in report


def test_bad_params_exit_2_and_nothing_written(tmp_path):
    stem = f"fw_bad_{os.getpid()}"
    bad = tmp_path / f"{stem}.toml"
    bad.write_text(mutate_params("simulation", "ts", "-0.001"))
    for cmd in ("build", "pil"):
        p = firmware_cli(cmd, "--params", str(bad))
        assert p.returncode == 2, p.stdout + p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and "simulation.ts" in lines[0] and len(lines[0]) <= 300, p.stderr
        assert "Traceback" not in p.stderr
    assert not (ROOT / "build" / stem).exists()
    p = firmware_cli("build", "--params", str(bad), "--out", str(tmp_path / "out"))
    assert p.returncode == 2 and not (tmp_path / "out").exists()


def test_out_naming_a_file_exits_2(tmp_path):
    f = tmp_path / "report.json"
    f.write_text("{}")
    for cmd in ("build", "pil"):
        p = firmware_cli(cmd, "--out", str(f))
        assert p.returncode == 2 and "is a file" in p.stderr, p.stdout + p.stderr
    assert f.read_text() == "{}"


@pytest.mark.parametrize("option", [("--cases", "0"), ("--cases", "5000"), ("--seq-len", "40000"),
                                    ("--seq-len", "0"), ("--reps", "0"), ("--reps", "1000000"),
                                    ("--timed", "0"), ("--runs", "0"), ("--timeout", "0"),
                                    ("--timeout", "nan"), ("--seed", "-1")])
def test_pil_option_out_of_range_exits_2(tmp_path, option):
    p = firmware_cli("pil", *option, "--out", str(tmp_path / "out"))
    assert p.returncode == 2, p.stdout + p.stderr
    assert option[0] in p.stderr and "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_help_documents_params_and_exit_codes():
    for cmd in ("build", "pil", "table"):
        p = firmware_cli(cmd, "--help")
        assert p.returncode == 0 and "--params" in p.stdout and "exit status" in p.stdout


# ---------------------------------------------------------------- a step variant -----------

def test_pil_sampled_saturated_bit_identical(tmp_path):
    """robust "sampled" + saturate = true on the paper's file: the variant's float C on the M4 is bit
    for bit the x86 build (300 random cases + the fixed ones, 2000 closed-loop steps); the step
    reaches newlib's fminf/fmaxf (exact IEEE operations, as glibc's); both regimes of the valve
    limit (|v| = PAM_FTC_V_MAX and below) and of the widening (capped by eps_w and not) ran; the
    step calls no library function (its min/max are the generated file's own)."""
    import oracle
    from codegen.emit import render_tree, write_tree
    from derivation.params import load_params
    from firmware import analysis, inputs
    from firmware.pil import read_results
    path = tmp_path / "pil_sampled_sat.toml"
    path.write_text(mutate_params("actuator", "saturate", "true", mutate_params("controller", "robust", '"sampled"')))
    gen = tmp_path / "gen"
    write_tree(render_tree(load_params(path)), gen)
    source, out = gen / "c_f32" / "pam_ftc.c", tmp_path / "fw"
    p = firmware_cli("pil", "--params", str(path), "--source", str(source), "--out", str(out),
                     "--cases", "300", "--seq-len", "2000", "--reps", "5")
    assert p.returncode == 0, p.stdout + p.stderr
    r = json.loads((out / "report.json").read_text())["pil"]
    assert r["source"] == str(source) and r["params"]["path"] == str(path)
    assert r["bit_identical"] and r["rc_identical"] and r["complete"], r["steps"]
    assert r["steps"]["sequence"] == 2000 and r["steps"]["cases"] == 300 + inputs.fixed_cases()
    reach = analysis.reachable("pam_ftc_step", analysis.disassemble(out / "pil.elf"))
    assert all(f.startswith("pam_ftc_") for f in reach), reach

    prm = oracle.load(path)
    k = oracle.variant_constants(prm)
    lim = np.float32(k["u_max"])
    cases = np.fromfile(out / "pil" / "inputs" / inputs.CASES_FILE, dtype="<f4").reshape(-1, 20).astype(float)
    res = {part: read_results(out / "pil" / "m4" / f"pil_{part}_out.txt") for part in ("seq", "cases")}
    for part, rows in res.items():
        v = rows[rows[:, 0] == 0, 1].view(np.float32)
        assert np.all(np.abs(v) <= lim), part
    v = res["cases"][res["cases"][:, 0] == 0, 1].view(np.float32)
    assert np.sum(np.abs(v) == lim) > 300 and np.sum(np.abs(v) < lim) > 300
    capped = 0
    for z in cases[res["cases"][:, 0] == 0]:
        g = {**dict(zip(inputs.GAIN_NAMES, z[12:20])), **k}
        w = oracle.signals(*z[:5], z[5:8], z[8:12], g, "paper", "sampled")[3]
        gw = float(np.dot(z[8:12], w))
        capped += 2 * g["ts"] * g["b"] * gw * gw > g["eps_w"]
    assert 30 < capped < len(v) - 1000, (capped, len(v))   # capped: the random cases (huge G^T w)
