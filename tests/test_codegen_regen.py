"""make regenerate: deterministic, atomic, refuses bad params, and the committed tree is current."""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess

import numpy as np
import pytest

from conftest import PAPER, ROOT, mutate_params, run_module

GENERATED = ROOT / "generated"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow", "-Wdouble-promotion",
          "-Wfloat-conversion", "-Wmissing-prototypes", "-Wstrict-prototypes", "-Werror", "-ffp-contract=off"]


def tree_hash(root):
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


def test_deterministic_and_current(tmp_path):
    outs = []
    for seed in ("0", "4242"):
        out = tmp_path / f"seed{seed}"
        res = run_module("codegen", "--out", str(out), env={**os.environ, "PYTHONHASHSEED": seed})
        assert res.returncode == 0, res.stderr
        outs.append(out)
    assert tree_hash(outs[0]) == tree_hash(outs[1])
    for build in ("c", "c_f32"):
        for name in ("pam_ftc.h", "pam_ftc.c", "CMakeLists.txt"):
            assert (outs[0] / build / name).read_bytes() == (GENERATED / build / name).read_bytes(), (
                f"generated/{build}/{name} is stale: run `make regenerate`")


def test_banner(tmp_path):
    sha = hashlib.sha256(PAPER.read_bytes()).hexdigest()
    for build in ("c", "c_f32"):
        for name in ("pam_ftc.h", "pam_ftc.c", "CMakeLists.txt"):
            head = "\n".join((GENERATED / build / name).read_text().splitlines()[:12])
            assert "DO NOT EDIT" in head and sha in head and "CasADi 3.8.2" in head
            assert 'regressor "paper"' in head and 'discretization "euler"' in head


@pytest.mark.parametrize("section,key,literal", [("gains", "eps_v", "0.0"), ("physical", "J", "nan"),
                                                 ("controller", "regressor", '"nope"')])
def test_bad_params_leave_generated_untouched(tmp_path, section, key, literal):
    bad = tmp_path / "bad.toml"
    bad.write_text(mutate_params(section, key, literal))
    before = tree_hash(GENERATED)
    res = run_module("codegen", "--params", str(bad))          # the real generated/ as target
    assert res.returncode == 2 and f"{section}.{key}" in res.stderr and "nothing written" in res.stderr
    assert tree_hash(GENERATED) == before


def test_failure_during_generation_leaves_tree(tmp_path, monkeypatch):
    from codegen import __main__ as cli
    from codegen import emit
    out = tmp_path / "gen"
    shutil.copytree(GENERATED, out)
    before = tree_hash(out)

    def boom(*a, **k):
        raise NotImplementedError("CasADi operation OP_FOO has no C printer")

    monkeypatch.setattr(emit, "step_c", boom)
    assert cli.main(["--out", str(out)]) == 1
    assert tree_hash(out) == before
    assert not [p for p in out.iterdir() if p.name.startswith(".codegen-")]


def test_check_reports_drift(tmp_path):
    out = tmp_path / "gen"
    shutil.copytree(GENERATED, out)
    with open(out / "c" / "pam_ftc.c", "a") as fh:
        fh.write("/* hand edit */\n")
    res = run_module("codegen", "--check", "--out", str(out))
    assert res.returncode == 1
    assert "regenerated/c/pam_ftc.c" in res.stdout and "+/* hand edit */" not in res.stdout
    assert "-/* hand edit */" in res.stdout and "make regenerate" in res.stderr
    assert run_module("codegen", "--check").returncode == 0


@pytest.mark.parametrize("regressor,discretization", [("reference", "exact"), ("paper", "exact"),
                                                      ("reference", "euler")])
def test_variants_compile_and_match(tmp_path, regressor, discretization):
    """Every params variant generates strict-clean C that computes what its CasADi step computes."""
    from codegen.functions import controller_step
    from codegen.loader import CController
    text = mutate_params("controller", "regressor", f'"{regressor}"')
    text = mutate_params("controller", "discretization", f'"{discretization}"', text)
    params = tmp_path / "variant.toml"
    params.write_text(text)
    out = tmp_path / "gen"
    assert run_module("codegen", "--params", str(params), "--out", str(out)).returncode == 0
    for build in ("c", "c_f32"):
        subprocess.run(["gcc", *STRICT, "-O2", "-c", str(out / build / "pam_ftc.c"), "-o", str(tmp_path / f"{build}.o")],
                       check=True)
        assert f'regressor "{regressor}", discretization "{discretization}"' in (out / build / "pam_ftc.h").read_text()
    lib = CController(out / "c", build_dir=tmp_path / "lib")
    f = controller_step(regressor, discretization)
    rng = np.random.default_rng(3)
    for _ in range(500):
        z = np.concatenate([rng.uniform(-3, 3, 12), rng.uniform(0.1, 10, 7), [1e-3]])
        rc, y = lib.step_vector(z)
        ref = np.concatenate([np.ravel(np.array(v, dtype=float))
                              for v in f.call([*z[:5], z[5:8], z[8:12], *z[12:20]])])
        assert rc == 0 and np.allclose(y, ref, rtol=1e-14, atol=0)
