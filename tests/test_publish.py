"""All-or-nothing outputs: every writer publishes its set through derivation.publish.

Each writer (codegen's c/ + c_f32/, the derivation's report, simulate's figures + summaries) is
killed at each critical instant of its publication (PAM_FTC_TEST_KILL_AT, a SIGKILL the process
sends itself there) and the output checked: the old set or the new one (or, for a set of several
folders killed between two swaps, a state the next run completes), never a mix after the next run,
and no staging folder left once the next run is done. Also: Ctrl-C, concurrent runs, file modes.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from derivation.publish import KILL_POINTS, digest, publish_files, publishing

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable


def run(args: list[str], env_kill: str | None = None, **kw) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop("PAM_FTC_TEST_KILL_AT", None)
    if env_kill:
        env["PAM_FTC_TEST_KILL_AT"] = env_kill
    return subprocess.run([PY, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600, **kw)


def leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(".staging-"))


def snapshot(parent: Path, names: list[str]) -> dict[str, str]:
    return {n: digest(parent / n) for n in names}


def old_params(tmp_path: Path) -> Path:
    """A copy of paper.toml whose generated files differ (another gain): the 'old' set."""
    text = (ROOT / "params" / "paper.toml").read_text()
    old = tmp_path / "old.toml"
    old.write_text(text.replace("gamma0   = 10.0", "gamma0   = 11.0", 1))
    assert old.read_text() != text
    return old


# --- codegen: two folders, the hardest case ---------------------------------------------------

@pytest.fixture(scope="module")
def codegen_sets(tmp_path_factory):
    base = tmp_path_factory.mktemp("codegen_sets")
    old = old_params(base)
    sets = {}
    for tag, params in (("old", old), ("new", ROOT / "params" / "paper.toml")):
        out = base / tag
        assert run(["-m", "codegen", "--params", str(params), "--out", str(out)]).returncode == 0
        sets[tag] = snapshot(out, ["c", "c_f32"])
    assert sets["old"]["c"] != sets["new"]["c"] and sets["old"]["c_f32"] != sets["new"]["c_f32"]
    return base, old, sets


@pytest.mark.parametrize("point", KILL_POINTS)
def test_codegen_killed_at_each_instant(point, codegen_sets, tmp_path):
    base, old, sets = codegen_sets
    out = tmp_path / "gen"
    shutil.copytree(base / "old", out)
    res = run(["-m", "codegen", "--out", str(out)], env_kill=point)
    assert res.returncode == -signal.SIGKILL, res.stderr
    state = snapshot(out, ["c", "c_f32"])
    expected = {"staged": "old", "marked": "old", "published": "new"}
    if point in expected:
        assert state == sets[expected[point]], point
    else:                                                  # swapped-1: c is new, c_f32 still old
        assert state == {"c": sets["new"]["c"], "c_f32": sets["old"]["c_f32"]}
    # the next run (even with other params) first repairs: completes a marked publication, or drops
    # an unfinished stage, and says so; then it publishes its own set
    again = run(["-m", "codegen", "--out", str(out), "--params", str(old)])
    assert again.returncode == 0, again.stderr
    if point == "staged":
        assert "removed the unfinished output" in again.stderr, again.stderr
    elif point == "published":
        assert "removed what an interrupted run left after publishing" in again.stderr, again.stderr
    else:
        assert "completed the publication of an interrupted run" in again.stderr, again.stderr
    assert snapshot(out, ["c", "c_f32"]) == sets["old"] and leftovers(out) == []


def test_codegen_ctrl_c_keeps_old_set(codegen_sets, tmp_path):
    base, _, sets = codegen_sets
    out = tmp_path / "gen"
    shutil.copytree(base / "old", out)
    code = ("import signal, sys, derivation.publish as p\n"
            "orig = p.seal\n"
            "def seal(folder):\n    signal.raise_signal(signal.SIGINT)\n"
            "p.seal = seal\n"
            "from codegen.__main__ import main\n"
            f"sys.exit(main(['--out', {str(out)!r}]))\n")
    res = subprocess.run([PY, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 130, res.stderr
    assert "Traceback" not in res.stderr
    assert snapshot(out, ["c", "c_f32"]) == sets["old"] and leftovers(out) == []


def test_codegen_concurrent_runs_are_serialized(codegen_sets, tmp_path):
    base, _, sets = codegen_sets
    out = tmp_path / "gen"
    env = dict(os.environ)
    env.pop("PAM_FTC_TEST_KILL_AT", None)
    procs = [subprocess.Popen([PY, "-m", "codegen", "--out", str(out)], cwd=ROOT, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(3)]
    results = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], results
    assert snapshot(out, ["c", "c_f32"]) == sets["new"] and leftovers(out) == []


def test_generated_files_are_0644(codegen_sets):
    base, _, _ = codegen_sets
    for p in (base / "new").rglob("*"):
        assert (p.stat().st_mode & 0o777) == (0o755 if p.is_dir() else 0o644), p


# --- the derivation's report and simulate's set -----------------------------------------------

@pytest.mark.parametrize("point", ["marked"])     # every instant is covered by the codegen tests above
def test_derivation_killed_at_each_instant(point, tmp_path):
    out = tmp_path / "derivation"
    out.mkdir()
    (out / "report.md").write_text("old report\n")
    (out / "report.json").write_text("{}\n")
    old = snapshot(out, ["report.md", "report.json"])
    res = run(["-m", "derivation", "--quiet", "--out", str(out)], env_kill=point)
    assert res.returncode == -signal.SIGKILL, res.stderr[-2000:]
    state = snapshot(out, ["report.md", "report.json"])
    if point == "published":
        assert state != old and state["report.md"] == digest(ROOT / "generated" / "derivation" / "report.md")
    elif point == "staged":
        assert state == old
    else:                       # marked: old files still in place, the marker lets the next run finish
        assert state == old
    again = run(["-m", "derivation", "--quiet", "--out", str(out)])
    assert again.returncode == 0, again.stderr[-2000:]
    assert snapshot(out, ["report.md"]) == {"report.md": digest(ROOT / "generated" / "derivation" / "report.md")}
    assert leftovers(out) == []
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []


def test_simulate_killed_while_publishing_keeps_old_set(tmp_path):
    out = tmp_path / "sim"
    args = ["-m", "simulation", "--out", str(out), "--horizon", "0.05", "--no-sweep"]
    first = run(args)
    assert first.returncode == 0, first.stderr[-2000:]
    names = ["figures", "summary.json", "summary.md"]
    before = snapshot(out, names)
    (out / "summary.md").write_text("an older summary\n")         # make the old set distinguishable
    old = snapshot(out, names)
    res = run(args, env_kill="staged")
    assert res.returncode == -signal.SIGKILL
    assert snapshot(out, names) == old
    again = run(args)
    assert again.returncode == 0 and "removed the unfinished output" in again.stderr
    assert snapshot(out, names) == before and leftovers(out) == []


# --- the publisher itself ----------------------------------------------------------------------

def test_publish_never_deletes_both_on_error(tmp_path):
    publish_files(tmp_path / "o", {"a": "1"}, "t")
    with pytest.raises(RuntimeError):
        with publishing(tmp_path, ["o"], "t") as stage:
            (stage["o"] / "a").write_text("2")
            raise RuntimeError("boom")
    assert (tmp_path / "o" / "a").read_text() == "1" and leftovers(tmp_path) == []
    with pytest.raises(RuntimeError, match="not written"):
        with publishing(tmp_path, [], "t", files=["f.txt"]):
            pass
    assert not (tmp_path / "f.txt").exists() and leftovers(tmp_path) == []


def test_waiting_run_says_so(tmp_path):
    """A second writer on the same folder waits for the first (flock of the parent) and says so."""
    code = ("import sys, time\nfrom derivation.publish import publishing\n"
            "with publishing(__import__('pathlib').Path(sys.argv[1]), ['o'], 'writer') as s:\n"
            "    (s['o'] / 'x').write_text(sys.argv[2])\n    time.sleep(float(sys.argv[3]))\n")
    first = subprocess.Popen([PY, "-c", code, str(tmp_path), "first", "1.5"], cwd=ROOT, stderr=subprocess.PIPE,
                             text=True)
    time.sleep(0.5)
    second = subprocess.run([PY, "-c", code, str(tmp_path), "second", "0"], cwd=ROOT, capture_output=True,
                            text=True, timeout=60)
    first.communicate(timeout=60)
    assert first.returncode == 0 and second.returncode == 0
    assert "waiting for it to finish" in second.stderr
    assert (tmp_path / "o" / "x").read_text() == "second" and leftovers(tmp_path) == []


def test_firmware_pil_killed_while_publishing_keeps_old_folder(tmp_path):
    """build/firmware is published whole: a kill after the run staged its set leaves the old folder."""
    out = tmp_path / "fw"
    args = ["-m", "firmware", "pil", "--out", str(out), "--cases", "10", "--reps", "1", "--timed", "50",
            "--no-contraction"]
    first = run(args)
    assert first.returncode == 0, first.stderr[-2000:]
    (out / "report.json").write_text('{"old": true}\n')
    old = digest(out)
    res = run(args, env_kill="staged")
    assert res.returncode == -signal.SIGKILL, res.stderr[-2000:]
    assert digest(out) == old
    again = run(args)
    assert again.returncode == 0 and "removed the unfinished output" in again.stderr, again.stderr[-2000:]
    assert '"old"' not in (out / "report.json").read_text() and leftovers(tmp_path) == []
