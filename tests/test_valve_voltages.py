"""pam_ftc_valve_voltages: the two valve voltages of eqs (2)-(3) from the step's differential command.

Muscle 1 (contraction eps1 = eps0 + r*theta/l0, the one that pulls theta positive) gets
u_l1 = u0 + c_u*v and muscle 2 u_l2 = u0 - c_u*v, each limited to the valve's range [u_l_min, u_l_max]
of the params file. The expected values are computed here by hand, in the build's precision, from the
numbers of the params file as tomllib reads them (no project code), for both builds of the committed
generated/ (params/paper.toml) and of params/festo-dmsp20-elbow.toml, generated into a tmp folder.
"""
from __future__ import annotations

import ctypes
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from codegen.loader import CController
from test_codegen_c import BUILDS, GENERATED, STRICT, run

ROOT = Path(__file__).resolve().parent.parent
OK, ERR_ARG, ERR_INPUT = 0, 1, 3
PARAMS = {"paper": ROOT / "params" / "paper.toml", "elbow": ROOT / "params" / "festo-dmsp20-elbow.toml"}
MACROS = {"u0": ("PAM_FTC_U0", "V"), "c_u": ("PAM_FTC_C_U", "V/V"), "u_l_min": ("PAM_FTC_U_L_MIN", "V"),
          "u_l_max": ("PAM_FTC_U_L_MAX", "V")}


def valve_numbers(path: Path) -> dict[str, float]:
    """u0, c_u ([physical]) and u_l_min, u_l_max ([actuator]) as the params file writes them."""
    data = tomllib.loads(path.read_text())
    ph, act = data["physical"], data["actuator"]
    return {"u0": float(ph["u0"]), "c_u": float(ph["c_u"]),
            "u_l_min": float(act["u_l_min"]), "u_l_max": float(act["u_l_max"])}


def by_hand(numbers: dict[str, float], v: float, dtype) -> tuple[float, float]:
    """u0 +- c_u*v in the build's precision (one rounding per operation), then limited to the range."""
    r = {k: dtype(x) for k, x in numbers.items()}
    with np.errstate(over="ignore"):
        c_u_v = r["c_u"] * dtype(v)
        raw = (r["u0"] + c_u_v, r["u0"] - c_u_v)
    return tuple(float(min(max(x, r["u_l_min"]), r["u_l_max"])) for x in raw)


@pytest.fixture(scope="module")
def trees(tmp_path_factory):
    """file name -> the root holding its c/ and c_f32/: the committed tree, the elbow's generated anew."""
    out = tmp_path_factory.mktemp("elbow")
    res = subprocess.run([sys.executable, "-m", "codegen", "--params", str(PARAMS["elbow"]), "--out", str(out)],
                         cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return {"paper": GENERATED, "elbow": out}


@pytest.fixture(scope="module")
def controllers(trees, tmp_path_factory):
    lib = tmp_path_factory.mktemp("lib")
    return {(name, b): CController(root / b, build_dir=lib) for name, root in trees.items() for b in BUILDS}


CASES = [(name, b) for name in PARAMS for b in BUILDS]


def commands(n: dict[str, float], dtype) -> list[float]:
    """v = 0, inside the range, at each bound exactly, beyond both bounds, and the largest finite v."""
    to_max, to_min = (n["u_l_max"] - n["u0"]) / n["c_u"], (n["u0"] - n["u_l_min"]) / n["c_u"]
    big = float(np.finfo(dtype).max)
    return [0.0, -0.0, 0.25 * min(to_max, to_min), -0.25 * min(to_max, to_min), to_max, -to_max, to_min, -to_min,
            2.0 * to_max, -2.0 * to_max, 3.0 * to_min, -3.0 * to_min, 1e6, -1e6, big, -big]


@pytest.mark.parametrize("name, build", CASES)
def test_against_hand_computation(controllers, name, build):
    ctl = controllers[(name, build)]
    n = valve_numbers(PARAMS[name])
    for v in commands(n, ctl.dtype):
        rc, u_l1, u_l2 = ctl.valve_voltages(v)
        assert rc == OK, v
        assert (u_l1, u_l2) == by_hand(n, v, ctl.dtype), v


@pytest.mark.parametrize("name, build", CASES)
def test_limits_are_exact_and_muscle_1_pulls_positive(controllers, name, build):
    ctl = controllers[(name, build)]
    n = valve_numbers(PARAMS[name])
    lo, hi, u0 = (float(ctl.dtype(n[k])) for k in ("u_l_min", "u_l_max", "u0"))
    to_max, to_min = (n["u_l_max"] - n["u0"]) / n["c_u"], (n["u0"] - n["u_l_min"]) / n["c_u"]
    # v = 0 (what a refused step writes): both valves at u0
    assert ctl.valve_voltages(0.0) == (OK, u0, u0)
    # at the bounds exactly (both files' numbers are exact in binary)
    assert ctl.valve_voltages(to_max)[1] == hi and ctl.valve_voltages(-to_max)[2] == hi
    assert ctl.valve_voltages(-to_min)[1] == lo and ctl.valve_voltages(to_min)[2] == lo
    # beyond both: exactly the bound, muscle 1 at the top for v > 0
    for scale in (1.5, 10.0, 1e6):
        v = scale * max(to_max, to_min)
        assert ctl.valve_voltages(v) == (OK, hi, lo)
        assert ctl.valve_voltages(-v) == (OK, lo, hi)
    # inside: a positive command raises muscle 1's valve above u0 and lowers muscle 2's, symmetrically
    v = 0.5 * min(to_max, to_min)
    rc, u_l1, u_l2 = ctl.valve_voltages(v)
    assert rc == OK and lo < u_l2 < u0 < u_l1 < hi
    assert u_l1 - u0 == pytest.approx(n["c_u"] * v) and u0 - u_l2 == pytest.approx(n["c_u"] * v)


@pytest.mark.parametrize("name, build", CASES)
def test_errors_write_nothing(controllers, name, build):
    ctl = controllers[(name, build)]
    fn = ctl.lib.pam_ftc_valve_voltages
    sentinel = -12345.5
    for v in (float("nan"), float("inf"), float("-inf")):
        assert ctl.valve_voltages(v)[0] == ERR_INPUT
        out, a, b = ctl.Output(v=v), ctl.real(sentinel), ctl.real(sentinel)
        assert fn(ctypes.byref(out), ctypes.byref(a), ctypes.byref(b)) == ERR_INPUT
        assert a.value == sentinel and b.value == sentinel
    out, a, b = ctl.Output(v=0.25), ctl.real(sentinel), ctl.real(sentinel)
    for args in ((None, ctypes.byref(a), ctypes.byref(b)), (ctypes.byref(out), None, ctypes.byref(b)),
                 (ctypes.byref(out), ctypes.byref(a), None), (None, None, None)):
        assert fn(*args) == ERR_ARG
        assert a.value == sentinel and b.value == sentinel


def header_macros(header: str) -> dict[str, str]:
    """The valve macros' literal text (parentheses around a negative value removed)."""
    got = {}
    for key, (macro, unit) in MACROS.items():
        m = re.search(rf"^#define {macro} (\S+)  /\* \[{re.escape(unit)}\] eqs \(2\)-\(3\): ", header, re.M)
        assert m, f"{macro} is not defined with its unit [{unit}] and equations (2)-(3)"
        got[key] = m.group(1).removeprefix("(").removesuffix(")")
    return got


@pytest.mark.parametrize("name, build", CASES)
def test_header_macros_are_the_params_files(trees, name, build):
    header = (trees[name] / build / "pam_ftc.h").read_text()
    n = valve_numbers(PARAMS[name])
    for key, text in header_macros(header).items():
        if build == "c_f32":
            assert text.endswith("f") and np.float32(text[:-1]) == np.float32(n[key]), (key, text)
        else:
            assert not text.endswith("f") and float(text) == n[key], (key, text)


@pytest.mark.parametrize("build", BUILDS)
def test_header_says_which_muscle_pulls_theta_positive(build):
    header = (GENERATED / build / "pam_ftc.h").read_text()
    doc = header[header.rindex("/**", 0, header.index("int pam_ftc_valve_voltages(")):]
    assert re.search(r"\*u_l1 = PAM_FTC_U0 \+ PAM_FTC_C_U\*u +muscle 1: contraction eps1 = eps0 \+ r\*theta/l0, "
                     r"it pulls theta positive", doc), doc
    assert re.search(r"\*u_l2 = PAM_FTC_U0 - PAM_FTC_C_U\*u +muscle 2: contraction eps2 = eps0 - r\*theta/l0, "
                     r"it pulls theta negative", doc), doc
    assert "physical range" in doc and "rho*v + phi" in doc and "differential command u of eqs (2)-(3)" in doc
    member = re.search(r"^    pam_ftc_real v;  /\*(.*)\*/$", header, re.M).group(1)
    assert "differential command u of eqs (2)-(3), V" in member
    assert "valve command" not in header


def test_prefixed_builds_link_together(tmp_path):
    """--prefix knee: knee_valve_voltages and knee_f32_valve_voltages, with their own macros, in one program."""
    out = tmp_path / "knee"
    res = subprocess.run([sys.executable, "-m", "codegen", "--params", str(PARAMS["paper"]), "--prefix", "knee",
                          "--out", str(out)], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    main = tmp_path / "main.c"
    body = ""
    for n in ("knee", "knee_f32"):
        N = n.upper()
        body += (f"    {{\n        {n}_output out;\n        {n}_real a = ({n}_real)-1;\n        {n}_real b = ({n}_real)-1;\n"
                 f"        out.s = ({n}_real)0;\n        out.v = ({n}_real)1e6;\n"
                 f"        if ({n}_valve_voltages(&out, &a, &b) != {N}_OK || a != {N}_U_L_MAX || b != {N}_U_L_MIN) return 1;\n"
                 f"        out.v = ({n}_real)0;\n"
                 f"        if ({n}_valve_voltages(&out, &a, &b) != {N}_OK || a != {N}_U0 || b != {N}_U0) return 2;\n"
                 f"        if ({n}_valve_voltages(NULL, &a, &b) != {N}_ERR_ARG) return 3;\n    }}\n")
    main.write_text('#include <stddef.h>\n#include "knee.h"\n#include "knee_f32.h"\nint main(void);\nint main(void)\n{\n'
                    + body + "    return 0;\n}\n")
    exe = tmp_path / "both"
    run(["gcc", *STRICT, "-Wno-float-equal", "-I", out / "c", "-I", out / "c_f32", main, out / "c" / "knee.c",
         out / "c_f32" / "knee_f32.c", "-o", exe, "-lm"])
    assert subprocess.run([str(exe)]).returncode == 0
