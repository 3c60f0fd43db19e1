"""pam_ftc_sqrtf and pam_ftc_fabsf (codegen/templates/_portable_sqrt.j2), the single build's own sqrt and |x|.

Why they exist: under a firmware project's flags (-ffreestanding, no -fno-math-errno, gnu17) fabsf and
sqrtf are libm calls, and newlib's sqrtf pulls in errno. These tests show that the rendered functions are
correctly rounded for every float (integer fallback: all 2^32 patterns; FPU instruction: a strided
subset), that they compile under the strict C99 and C++11 flags, and that a Cortex-M3/M4 object using
them has no undefined symbol at all, under -O0, -Os and -O2.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from conftest import ROOT

EXHAUSTIVE = ROOT / "tests" / "c" / "sqrtf_exhaustive.c"
STRICT_C = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow", "-Wdouble-promotion",
            "-Wfloat-conversion", "-Wfloat-equal", "-Wdeclaration-after-statement", "-Wmissing-prototypes",
            "-Wstrict-prototypes", "-Werror"]
STRICT_CXX = ["-std=c++11", "-x", "c++", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow",
              "-Wold-style-cast", "-Werror"]
ARM_TARGETS = {"m3-soft": ["-mcpu=cortex-m3", "-mthumb"],
               "m4f-hard": ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"],
               "m4f-softfp": ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=softfp"]}
# a firmware project's flags (FIELD-NOTES): no -std (gnu17), no -fno-math-errno
FIRMWARE = ["-ffreestanding", "-Wall", "-Wextra", "-Wshadow", "-Werror", "-ffunction-sections", "-fdata-sections"]
CALLER = """#include "pam_ftc_sqrt.c"

float pam_ftc_test_sqrt(float x);
float pam_ftc_test_abs(float x);

float pam_ftc_test_sqrt(float x)
{
    return pam_ftc_sqrtf(x);
}

float pam_ftc_test_abs(float x)
{
    return pam_ftc_fabsf(x);
}
"""


def run(cmd: list, **kw) -> subprocess.CompletedProcess:
    """Run cmd; on a non-zero exit fail the test with its output."""
    cmd = [str(c) for c in cmd]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)
    if res.returncode != 0:
        pytest.fail(f"exit {res.returncode}: {' '.join(cmd)}\n{res.stdout}\n{res.stderr}", pytrace=False)
    return res


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> Path:
    """A directory with pam_ftc_sqrt.c (the template rendered after `typedef float pam_ftc_real;`) and caller.c."""
    from codegen.emit import _env
    out = tmp_path_factory.mktemp("sqrt")
    text = _env().get_template("_portable_sqrt.j2").render()
    (out / "pam_ftc_sqrt.c").write_text("typedef float pam_ftc_real;\n\n" + text)
    (out / "caller.c").write_text(CALLER)
    return out


def test_rendered_text(rendered):
    text = (rendered / "pam_ftc_sqrt.c").read_text()
    code = re.sub(r"/\*.*?\*/", " ", text, flags=re.DOTALL)
    assert "static pam_ftc_real pam_ftc_fabsf(pam_ftc_real x)" in code
    assert "static pam_ftc_real pam_ftc_sqrtf(pam_ftc_real x)" in code
    assert re.search(r"(?<!pam_ftc_)\b(sqrtf?|fabsf?|isnan)\s*\(", code) is None       # no libm call
    assert re.search(r"\b(\w+)\s*!=\s*\1\b", code) is None                             # no x != x


def test_sqrtf_portable_exhaustive(rendered, tmp_path):
    """The integer fallback against the hardware sqrt for all 2^32 patterns, in two interleaved halves."""
    exe = tmp_path / "sqrtf_portable"
    run(["gcc", "-O2", "-std=c99", "-ffp-contract=off", "-DPAM_FTC_PORTABLE_MATH", "-I", rendered,
         "-I", EXHAUSTIVE.parent, EXHAUSTIVE, "-o", exe, "-lm"])
    procs = [subprocess.Popen([str(exe), start, "100000000", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for start in ("0", "1")]
    for p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, out + err
        assert out.startswith("portable: 2147483648 patterns"), out


def test_sqrtf_fpu_path_strided(rendered, tmp_path):
    """Without PAM_FTC_PORTABLE_MATH the host (x86-64) takes sqrtss: the same check on every 61st pattern."""
    exe = tmp_path / "sqrtf_fpu"
    run(["gcc", "-O2", "-std=c99", "-ffp-contract=off", "-I", rendered, "-I", EXHAUSTIVE.parent, EXHAUSTIVE,
         "-o", exe, "-lm"])
    out = run([exe, "0", "100000000", "61"]).stdout
    assert out.startswith(f"sqrtss: {(2**32 + 60) // 61} patterns"), out


def test_exhaustive_usage(rendered, tmp_path):
    exe = tmp_path / "sqrtf_usage"
    run(["gcc", "-O2", "-std=c99", "-I", rendered, "-I", EXHAUSTIVE.parent, EXHAUSTIVE, "-o", exe, "-lm"])
    for args in ([], ["0"], ["x", "10"], ["10", "0"], ["0", "100000001"], ["0", "10", "0"]):
        res = subprocess.run([str(exe), *args], capture_output=True, text=True)
        assert res.returncode == 2 and len(res.stderr.splitlines()) == 1, (args, res.stderr)


@pytest.mark.parametrize("portable", [False, True], ids=["native", "portable"])
@pytest.mark.parametrize("cc", ["gcc", "clang", "g++", "clang++"])
def test_strict_compile(rendered, tmp_path, cc, portable):
    flags = STRICT_CXX if cc.endswith("++") else STRICT_C
    run([cc, *flags, *(["-DPAM_FTC_PORTABLE_MATH"] if portable else []), "-O2", "-I", rendered, "-c",
         rendered / "caller.c", "-o", tmp_path / "caller.o"])


def undefined_symbols(nm: str, obj: Path) -> list[str]:
    return run([nm, "-u", obj]).stdout.split()


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_host_freestanding_no_undefined(rendered, tmp_path, cc):
    """x86-64 under -ffreestanding -O0: neither sqrtss nor __builtin_fabsf becomes a call."""
    obj = tmp_path / "caller.o"
    run([cc, *FIRMWARE, "-O0", "-I", rendered, "-c", rendered / "caller.c", "-o", obj])
    assert undefined_symbols("nm", obj) == []


def function_disassembly(obj: Path, name: str) -> str:
    """The objdump -d text of one function of obj ('' if it has none: inlined)."""
    text = run(["arm-none-eabi-objdump", "-d", obj]).stdout
    m = re.search(rf"^[0-9a-f]+ <{re.escape(name)}>:\n(.*?)(?=^[0-9a-f]+ <|\Z)", text, flags=re.DOTALL | re.MULTILINE)
    return m.group(1) if m else ""


@pytest.mark.parametrize("opt", ["-O0", "-Os", "-O2"])
@pytest.mark.parametrize("target", list(ARM_TARGETS))
def test_arm_object_has_no_undefined_symbols(rendered, tmp_path, target, opt):
    obj = tmp_path / "caller.o"
    run(["arm-none-eabi-gcc", *ARM_TARGETS[target], *FIRMWARE, opt, "-I", rendered, "-c", rendered / "caller.c",
         "-o", obj])
    assert undefined_symbols("arm-none-eabi-nm", obj) == []
    if target == "m3-soft":                                  # the integer fallback (UMULL: inline 32x32->64)
        text = run(["arm-none-eabi-objdump", "-d", obj]).stdout
        assert "vsqrt" not in text and "umull" in text
    else:                                                    # the function itself, or its caller where inlined
        sqrt_code = function_disassembly(obj, "pam_ftc_sqrtf") or function_disassembly(obj, "pam_ftc_test_sqrt")
        assert "vsqrt.f32" in sqrt_code
