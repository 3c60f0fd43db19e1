"""The generated C controller (generated/c, double; generated/c_f32, single) as a C library.

Compiles it with strict warnings as C99 and as C++, runs the hand-written API test
tests/c/test_api.c against each build (plain and under ASan/UBSan), inspects the object's
symbols (no heap, no stdio, no mutable file-scope state; single precision only float libm),
scans the single-precision source for double-precision leaks, and builds the CMake project.
Every build product goes to tmp_path. A missing tool fails a test; nothing is skipped.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from codegen.layout import FUNCTIONS

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ROOT / "generated"
TEST_API = ROOT / "tests" / "c" / "test_api.c"
BUILDS = ["c", "c_f32"]

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow",
          "-Wdouble-promotion", "-Wfloat-conversion", "-Wmissing-prototypes",
          "-Wstrict-prototypes", "-Wfloat-equal", "-Wdeclaration-after-statement", "-Werror",
          "-ffp-contract=off"]
CXX_STRICT = ["-std=c++11", "-x", "c++", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wold-style-cast",
              "-Wconversion", "-Wfloat-equal", "-Werror", "-ffp-contract=off"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g", "-O1"]

FORBIDDEN_CALLS = {"malloc", "calloc", "realloc", "free", "printf", "fprintf", "puts",
                   "putchar", "sprintf", "snprintf", "fopen", "fwrite"}
# nm types of writable data: initialised (D d), zero-initialised (B b), common (C),
# small initialised/zero data on some targets (G g S s).
DATA_TYPES = set("DdBbCGgSs")
# libm symbols the single build may reference: none. tanh, expm1, sqrt, |x|, min and max are its own
# (pam_ftc_tanhf, ...), so it links without libm under any flags
FLOAT_LIBM: set[str] = set()
VARIANT_FLOAT_LIBM: set[str] = set()
DOUBLE_LIBM = {"tanh", "sqrt", "fabs", "exp", "expm1", "pow", "log", "log1p", "sin", "cos",
               "tan", "atan", "atan2", "cosh", "sinh", "fmod", "floor", "ceil", "hypot",
               "fmax", "fmin", "copysign"}


def run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    """Run cmd; on a non-zero exit fail the test with its full stdout and stderr."""
    cmd = [str(c) for c in cmd]
    try:
        return subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300, **kw)
    except subprocess.CalledProcessError as e:
        err = e
    pytest.fail(f"command failed with exit code {err.returncode}:\n  {' '.join(cmd)}\n"
                f"--- stdout ---\n{err.stdout}\n--- stderr ---\n{err.stderr}", pytrace=False)


def src_dir(build: str) -> Path:
    return GENERATED / build


def compile_object(build: str, out_dir: Path, *extra: str) -> Path:
    obj = out_dir / f"pam_ftc_{build}.o"
    run(["gcc", *STRICT, *extra, "-c", src_dir(build) / "pam_ftc.c", "-o", obj])
    return obj


def nm_symbols(obj: Path) -> list[tuple[str, str]]:
    """(type letter, name) of every symbol in obj, from `nm -P` (POSIX format)."""
    syms = []
    for line in run(["nm", "-P", obj]).stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2:
            syms.append((parts[1], parts[0]))
    return syms


def undefined(obj: Path) -> set[str]:
    # strip a versioned suffix (name@GLIBC_2.2.5) should one appear
    return {name.split("@")[0] for typ, name in nm_symbols(obj) if typ in ("U", "w", "v")}


def strip_comments_and_strings(text: str) -> str:
    """C source with comments replaced by a space and string/char literals emptied."""
    pattern = re.compile(r'//[^\n]*|/\*.*?\*/|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'',
                         re.DOTALL)

    def repl(m: re.Match) -> str:
        s = m.group(0)
        if s.startswith("/"):
            return " "
        return s[0] + s[0]
    return pattern.sub(repl, text)


# A decimal floating constant (with '.' or an exponent) and its suffix; not part of an identifier.
FLOAT_LITERAL = re.compile(
    r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)([fFlL]?)(?![\w.])")


def unsuffixed_float_literals(code: str) -> list[str]:
    return [m.group(0) for m in FLOAT_LITERAL.finditer(code) if m.group(2) not in ("f", "F")]


# --- compiling ------------------------------------------------------------------------------

@pytest.mark.parametrize("build", BUILDS)
def test_strict_c99_compile(build, tmp_path):
    obj = compile_object(build, tmp_path, "-O2")
    assert obj.is_file()


@pytest.mark.parametrize("build", BUILDS)
def test_compiles_as_cxx(build, tmp_path):
    obj = tmp_path / "pam_ftc_cxx.o"
    run(["g++", *CXX_STRICT, "-I", src_dir(build), "-c", src_dir(build) / "pam_ftc.c", "-o", obj])
    assert obj.is_file()


@pytest.mark.parametrize("build", BUILDS)
def test_no_pragma(build):
    for path in (src_dir(build) / "pam_ftc.c", src_dir(build) / "pam_ftc.h"):
        assert "#pragma" not in path.read_text(), f"{path} contains a #pragma"


# --- the API test program -------------------------------------------------------------------

def build_and_run_api_test(build: str, out_dir: Path, *flags: str) -> subprocess.CompletedProcess:
    exe = out_dir / f"test_api_{build}"
    # the test program compares exact values on purpose (-Wno-float-equal); compile_object checks the
    # generated file under -Wfloat-equal
    run(["gcc", *STRICT, "-Wno-float-equal", *flags, "-I", src_dir(build), TEST_API, src_dir(build) / "pam_ftc.c",
         "-o", exe, "-lm"])
    proc = run([exe], cwd=out_dir)
    assert proc.returncode == 0
    return proc


@pytest.mark.parametrize("build", BUILDS)
def test_api_program(build, tmp_path):
    proc = build_and_run_api_test(build, tmp_path, "-O2")
    assert "all checks passed" in proc.stdout


@pytest.mark.parametrize("build", BUILDS)
def test_api_program_sanitized(build, tmp_path):
    # A missing sanitizer runtime makes the link (or the run) fail, and so this test.
    proc = build_and_run_api_test(build, tmp_path, *SANITIZE)
    assert "all checks passed" in proc.stdout


# --- symbols --------------------------------------------------------------------------------

@pytest.mark.parametrize("opt", ["-O0", "-O2"])
@pytest.mark.parametrize("build", BUILDS)
def test_no_heap_no_stdio_no_mutable_state(build, opt, tmp_path):
    obj = compile_object(build, tmp_path, opt)
    syms = nm_symbols(obj)
    names = {name.split("@")[0] for _, name in syms}
    assert set(FUNCTIONS) <= names
    bad_calls = sorted(undefined(obj) & FORBIDDEN_CALLS)
    assert not bad_calls, f"{build} {opt}: references {bad_calls}"
    data = sorted((typ, name) for typ, name in syms if typ in DATA_TYPES)
    assert not data, f"{build} {opt}: writable file-scope data {data}"


@pytest.mark.parametrize("opt", ["-O0", "-O2"])
def test_single_uses_only_float_libm(opt, tmp_path):
    obj = compile_object("c_f32", tmp_path, opt)
    und = undefined(obj)
    assert und <= FLOAT_LIBM, f"unexpected undefined symbols {sorted(und - FLOAT_LIBM)}"
    assert not (und & DOUBLE_LIBM), f"double-precision libm used: {sorted(und & DOUBLE_LIBM)}"


def test_float_literal_scanner():
    """The scanner used below flags what it should and nothing else."""
    code = strip_comments_and_strings(
        'x = 0.1f + 2.0F + 1e3f + .5f + 3 + w16 + a1e5; /* 0.5 */ // 1.0\n s = "2.5";')
    assert unsuffixed_float_literals(code) == []
    code = strip_comments_and_strings("x = 0.1 + 2. + 1e-3 + .5 + 4.0L + 1.5f;")
    assert unsuffixed_float_literals(code) == ["0.1", "2.", "1e-3", ".5", "4.0L"]


def test_single_source_has_no_double():
    files = sorted(src_dir("c_f32").glob("*.c")) + sorted(src_dir("c_f32").glob("*.h"))
    assert files
    for path in files:
        code = strip_comments_and_strings(path.read_text())
        assert not re.search(r"\bdouble\b", code), f"{path}: token 'double' in the code"
        bad = unsuffixed_float_literals(code)
        assert not bad, f"{path}: floating literals without an f suffix: {bad}"


# --- CMake ----------------------------------------------------------------------------------

@pytest.mark.parametrize("build", BUILDS)
def test_cmake_static_library(build, tmp_path):
    bdir = tmp_path / "b"
    run(["cmake", "-S", src_dir(build), "-B", bdir])
    run(["cmake", "--build", bdir])
    lib = bdir / "libpam_ftc.a"
    assert lib.is_file(), f"no libpam_ftc.a in {sorted(p.name for p in bdir.iterdir())}"
    names = {name for _, name in nm_symbols(lib)}
    assert set(FUNCTIONS) <= names
