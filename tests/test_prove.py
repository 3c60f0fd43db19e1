"""python -m prove: Frama-C proofs of both generated builds, and a deliberate contract bug it must catch.

The first test runs the whole proof over generated/ (about 1.5 minutes on this 2-core machine):
every property of prove/plan.py is proven except the ones plan.WHY_NOT documents as beyond the tools
here, the exit status says whether all are proven, and the `N/N properties proven` lines agree with
the JSON. The negative control copies generated/ and makes the single build's slow path write an
estimate before it refuses a sample: the state-unchanged property must then fail.
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:   # prove/ is not (yet) among pyproject's packages
    sys.path.insert(0, str(ROOT))
from prove.plan import PROPS, WHY_NOT  # noqa: E402
GENERATED = ROOT / "generated"
# the contract's items (a)..(e) (prove/plan.py) each have at least one property per build, plus RTE
ITEMS = {"RTE", "(a)", "(b)", "(c)", "(d)", "(e)"}


def run_prove(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "prove", *args], capture_output=True, text=True, cwd=ROOT,
                          env=env, timeout=900)


def test_generated_builds_proven(tmp_path):
    out = tmp_path / "prove.json"
    p = run_prove("--work", str(tmp_path / "work"), "--json", str(out))
    assert p.returncode in (0, 1), p.stdout + p.stderr
    report = json.loads(out.read_text())
    builds = {b["build"]: b for b in report["builds"]}
    assert set(builds) == {"c", "c_f32"}
    for name, b in builds.items():
        ids = [q["id"] for q in b["properties"]]
        assert {q["item"] for q in b["properties"]} >= ITEMS
        assert len(ids) >= 14, ids
        line = f"[{name}] {b['precision']}: {b['proven']}/{b['total']} properties proven"
        assert line in p.stdout, p.stdout
        unproven = {q["id"] for q in b["properties"] if not q["proven"]}
        # only what plan.WHY_NOT explains may be left, each printed with its verdict and its need
        assert unproven <= set(WHY_NOT), (name, unproven, p.stdout)
        for q in unproven:
            assert f"[{name}]   not proven: {q} " in p.stdout
    total = sum(b["total"] for b in builds.values())
    proven = sum(b["proven"] for b in builds.values())
    assert re.search(rf"^{proven}/{total} properties proven \(", p.stdout, re.M), p.stdout
    assert total >= 2 * len([q for q in PROPS if not q.single_only]) + 1
    assert p.returncode == (0 if proven == total else 1)


def test_a_wrong_error_code_is_caught(tmp_path):
    """Negative control: a copy of the single build whose diagnosis answers ERR_RANGE for a corrupted
    estimate must make the error-order property (d) fail, while the unmodified build proves it (the
    full run above). Eva, a few seconds; the WP properties are exercised by the full run."""
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED / "c_f32", gen / "c_f32")
    src = gen / "c_f32" / "pam_ftc.c"
    text = src.read_text()
    line = "        rc = PAM_FTC_ERR_STATE;\n"
    assert text.count(line) == 1, "pam_ftc_diagnose moved: update this negative control"
    src.write_text(text.replace(line, "        rc = PAM_FTC_ERR_RANGE;\n"))
    out = tmp_path / "prove.json"
    p = run_prove("--generated", str(gen), "--builds", "c_f32", "--properties", "d_state",
                  "--work", str(tmp_path / "work"), "--json", str(out))
    assert p.returncode == 1, p.stdout + p.stderr
    props = {q["id"]: q for q in json.loads(out.read_text())["builds"][0]["properties"]}
    assert not props["d_state"]["proven"] and props["d_state"]["verdict"].startswith("Eva")
    assert "[c_f32]   not proven: d_state " in p.stdout


def test_operator_mistakes_are_one_line(tmp_path):
    p = run_prove("--builds", "nosuch", "--work", str(tmp_path))
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "nosuch" in p.stderr, p.stderr
    p = run_prove("--properties", "no_such_property", "--work", str(tmp_path))
    assert p.returncode == 2 and "no_such_property" in p.stderr and p.stderr.count("\n") == 1, p.stderr
    bare = tmp_path / "bin"
    bare.mkdir()
    p = run_prove("--work", str(tmp_path), env={"PATH": str(bare), "HOME": str(tmp_path)})
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and "apt-get install frama-c-base" in p.stderr, p.stderr
    assert "Traceback" not in p.stderr
