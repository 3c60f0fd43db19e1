"""The Cortex-M4F target (firmware/): cross build, sizes and stack, and processor-in-the-loop on
QEMU's mps2-an386 against the same harness built for x86-64.

Needs gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm and gcc (CI installs them with
apt); skipped with the install command if they are missing. About 25 s.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT

if str(ROOT) not in sys.path:      # firmware/ is not (yet) in pyproject's package list
    sys.path.insert(0, str(ROOT))

from firmware import MissingTool  # noqa: E402
from firmware.tools import SRC, Build, DEFAULT_SOURCE, qemu, require  # noqa: E402

try:
    require(cross=True, qemu=True, native=True)
    MISSING = None
except MissingTool as e:
    MISSING = str(e)

pytestmark = pytest.mark.skipif(MISSING is not None, reason=f"firmware tools: {MISSING}")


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
    assert "sqrtf" not in names, "sqrtf should be one vsqrt.f32 under -fno-math-errno"


def test_example_firmware_builds_and_runs(built):
    p, out, report = built
    assert (out / "example.elf").exists()
    assert report["build"]["example_run"]["exit_status"] == 0
    assert "500 samples, 0 controller errors" in report["build"]["example_run"]["stdout"]


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_cmake_toolchain_builds_the_example(tmp_path):
    cfg = subprocess.run(["cmake", "-S", str(SRC), "-B", str(tmp_path),
                          f"-DCMAKE_TOOLCHAIN_FILE={SRC / 'toolchain-arm-none-eabi.cmake'}"],
                         capture_output=True, text=True, timeout=120)
    assert cfg.returncode == 0, cfg.stdout + cfg.stderr
    bld = subprocess.run(["cmake", "--build", str(tmp_path), "--target", "example"],
                         capture_output=True, text=True, timeout=300)
    assert bld.returncode == 0, bld.stdout + bld.stderr
    r = qemu(tmp_path / "example.elf", tmp_path, timeout=60, icount=False)
    assert r.returncode == 0, r.stdout + r.stderr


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


# ---------------------------------------------------------------- CLI and comparison ----------

def test_cli_help():
    for cmd in ("build", "pil"):
        p = firmware_cli(cmd, "--help")
        assert p.returncode == 0 and "--out" in p.stdout
    assert "--require-bit-exact" in firmware_cli("pil", "--help").stdout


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
