"""pam_ftc_expm1f, the single build's own expm1 ("exact" discretization only): its error bound holds for
every float of its domain x <= 0 (by exhaustion), it replaces libm's expm1f, and only where it is used."""
from __future__ import annotations

import re
import subprocess

import casadi as ca
import pytest

from conftest import ROOT, mutate_params
from codegen.error_bound import LIBM_UNITS
from codegen.portable_math import EXPM1_MAX_ULP

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow", "-Wdouble-promotion",
          "-Wfloat-conversion", "-Wmissing-prototypes", "-Wstrict-prototypes", "-Werror", "-ffp-contract=off"]


@pytest.fixture(scope="module")
def exact_tree(tmp_path_factory):
    """c/ and c_f32/ generated from the paper's file with discretization = "exact"."""
    from codegen.emit import render_tree, write_tree
    from derivation.params import load_params
    tmp = tmp_path_factory.mktemp("exact")
    text = mutate_params("controller", "discretization", '"exact"')
    (tmp / "exact.toml").write_text(mutate_params("scenario", "paper_section5", "false", text))
    write_tree(render_tree(load_params(tmp / "exact.toml")), tmp / "gen")
    return tmp / "gen"


def test_expm1f_error_bound_exhaustive(exact_tree, tmp_path):
    exe = tmp_path / "expm1f_exhaustive"
    subprocess.run(["gcc", "-O2", "-std=c99", "-ffp-contract=off", "-I", str(exact_tree / "c_f32"),
                    str(ROOT / "tests" / "c" / "expm1f_exhaustive.c"), "-o", str(exe), "-lm"], check=True)
    res = subprocess.run([str(exe), str(EXPM1_MAX_ULP)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    worst = float(re.search(r"max_ulp (\S+)", res.stdout).group(1))
    assert 0.5 < worst < EXPM1_MAX_ULP      # a real approximation (not exact), within the stated bound
    assert 2 * EXPM1_MAX_ULP <= LIBM_UNITS  # the rounding-error bound's assumption (units of u = ulp/2)


@pytest.mark.parametrize("opt", ["-O0", "-O2"])
def test_exact_single_build_uses_portable_expm1(exact_tree, tmp_path, opt):
    text = (exact_tree / "c_f32" / "pam_ftc.c").read_text()
    src = re.sub(r"/\*.*?\*/", " ", text, flags=re.DOTALL)         # code only
    assert "static pam_ftc_real pam_ftc_expm1f(pam_ftc_real x)" in src
    assert src.count("pam_ftc_expm1f(w") == 2              # both leakage factors, once each
    # ... and both in pam_ftc_set_gains: they depend on the gains alone, so the step never calls expm1
    set_gains = src[src.index("int pam_ftc_set_gains("):src.index("int pam_ftc_init(")]
    assert set_gains.count("pam_ftc_expm1f(w") == 2
    assert re.search(r"\bexpm1f?\s*\(", src.replace("pam_ftc_expm1f", "")) is None
    assert "with the file's own tanh, sqrt, |x|, expm1" in (exact_tree / "c_f32" / "pam_ftc.h").read_text()
    assert re.search(r"\bexpm1\(", (exact_tree / "c" / "pam_ftc.c").read_text())   # double keeps libm's
    obj = tmp_path / "exact_f32.o"
    subprocess.run(["gcc", *STRICT, opt, "-c", str(exact_tree / "c_f32" / "pam_ftc.c"), "-o", str(obj)], check=True)
    nm = subprocess.run(["nm", "-P", str(obj)], capture_output=True, text=True, check=True).stdout
    undefined = {p[0] for p in (line.split() for line in nm.splitlines()) if len(p) >= 2 and p[1] == "U"}
    assert undefined == set(), sorted(undefined)


def test_euler_build_has_no_expm1():
    """The paper's file (Euler) has no expm1: the function is not emitted (no unused static function)."""
    assert "expm1" not in (ROOT / "generated" / "c_f32" / "pam_ftc.c").read_text()


def test_domain_check():
    """expm1_args_nonpositive accepts -(product of positive inputs) and nothing else."""
    from codegen.emit import expm1_args_nonpositive
    a, b, c = ca.SX.sym("a"), ca.SX.sym("b"), ca.SX.sym("c")
    f = lambda e: ca.Function("f", [a, b, c], [e], {"live_variables": False})  # noqa: E731
    assert expm1_args_nonpositive(f(ca.expm1(-(a * b * c))), {0, 1, 2})
    assert not expm1_args_nonpositive(f(ca.expm1(-(a * b * c))), {0, 1})
    assert not expm1_args_nonpositive(f(ca.expm1(a * b)), {0, 1, 2})
    assert not expm1_args_nonpositive(f(ca.expm1(-(a - b))), {0, 1, 2})
