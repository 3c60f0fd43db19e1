"""pam_ftc_tanhf, the single build's own tanh: its error bound holds for every float (by exhaustion)."""
from __future__ import annotations

import re
import subprocess

from conftest import ROOT
from codegen.portable_math import TANH_MAX_ULP


def test_tanhf_error_bound_exhaustive(tmp_path):
    exe = tmp_path / "tanhf_exhaustive"
    subprocess.run(["gcc", "-O2", "-std=c99", "-ffp-contract=off", "-I", str(ROOT / "generated" / "c_f32"),
                    str(ROOT / "tests" / "c" / "tanhf_exhaustive.c"), "-o", str(exe), "-lm"], check=True)
    res = subprocess.run([str(exe), "0", "7f800000", str(TANH_MAX_ULP)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    worst = float(re.search(r"max_ulp (\S+)", res.stdout).group(1))
    assert 0.5 < worst < TANH_MAX_ULP      # a real approximation (not exact), within the stated bound


def test_single_build_uses_portable_tanh():
    src = (ROOT / "generated" / "c_f32" / "pam_ftc.c").read_text()
    assert "static pam_ftc_real pam_ftc_tanhf(pam_ftc_real x)" in src
    assert re.search(r"\btanhf\s*\(", src.replace("pam_ftc_tanhf", "")) is None
    assert "tanh(" in (ROOT / "generated" / "c" / "pam_ftc.c").read_text()   # double keeps libm's
