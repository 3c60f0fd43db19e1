"""The campaign's outputs are all-or-nothing: runs killed (SIGKILL) or interrupted (SIGINT, and a
terminal's Ctrl-C to the whole process group) at each critical instant leave the old set or the new
one in --out, never a mix; the next run removes or completes what a killed one left, and no staging
folder survives it; two runs on one --out both succeed and leave one complete set.

Each run of the chain below has its own scenario count k, so a set names its run: every file of a
complete set agrees on k (CSV rows, the summary's rows). The instants are the test hook's
(simulation.campaign_io.checkpoint: stream, between, written) and derivation.publish's (staged,
marked, published), all reached for sure, not by timing.
"""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import ROOT, first_line_after_plausibility, mutate_params

FILES = ["results_paper.csv", "results_reference.csv", "summary.json", "summary.md"]


@pytest.fixture(scope="module")
def params(tmp_path_factory):
    path = tmp_path_factory.mktemp("atomic") / "short.toml"
    path.write_text(mutate_params("campaign", "horizon", "0.05"))
    return path


def _argv(params, out, k):
    return [sys.executable, "-m", "simulation.campaign", "--params", str(params), "--out", str(out), "--scenarios",
            str(k), "--workers", "1", "--batch", "2", "--regressor", "both", "--robust", "paper", "--no-plots",
            "--quiet"]


def _run(params, out, k, point=None, how="KILL"):
    env = dict(os.environ)
    if point:
        env.update(PAM_FTC_TEST_KILL_AT=point, PAM_FTC_TEST_SIGNAL=how)
    return subprocess.run(_argv(params, out, k), cwd=ROOT, capture_output=True, text=True, env=env, timeout=180)


def set_of(out) -> int:
    """The k of the complete, unmixed set in out (fails on anything else)."""
    assert sorted(p.name for p in out.iterdir()) == FILES
    counts = {len(list(csv.DictReader(open(out / f)))) for f in FILES if f.endswith(".csv")}
    summary = json.loads((out / "summary.json").read_text())
    counts |= {r["scenarios"] for r in summary["rows"]}
    assert len(counts) == 1, counts
    k = counts.pop()
    assert f"| {k} |" in (out / "summary.md").read_text()
    assert all((out / f).stat().st_mode & 0o777 == 0o644 for f in FILES)
    return k


def _staging(out) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(".staging-"))


def test_kills_and_interrupts_leave_old_or_new(params, tmp_path):
    out = tmp_path / "out"
    assert _run(params, out, 3).returncode == 0 and set_of(out) == 3 and not _staging(out)

    # SIGKILL while results stream into the stage, and between the two regressors: the old set stays,
    # the killed run's staging folder is left; the next run removes it and says so
    for k, point in ((4, "stream"), (5, "between")):
        res = _run(params, out, k, point)
        assert res.returncode == -signal.SIGKILL and set_of(out) == 3 and len(_staging(out)) == 1, res.stderr
        assert ("removed the unfinished output" in res.stderr) == (point == "between")

    # SIGINT at the same instants and once every file is staged: exit 130, one line, no traceback,
    # the old set, and the interrupted run's stage removed by the run itself
    for k, point in ((6, "stream"), (7, "between"), (8, "written")):
        res = _run(params, out, k, point, how="INT")
        assert res.returncode == 130 and set_of(out) == 3 and not _staging(out), res.stderr
        assert "Traceback" not in res.stderr and "interrupted" in res.stderr.splitlines()[-1]

    # SIGKILL inside publication: sealed but unmarked (old set stays), marked (old set stays until the
    # next run completes the publication: roll forward to 10), swapped in (the new set 11 is in place)
    res = _run(params, out, 9, "staged")
    assert res.returncode == -signal.SIGKILL and set_of(out) == 3 and len(_staging(out)) == 1
    res = _run(params, out, 10, "marked")
    assert res.returncode == -signal.SIGKILL and set_of(out) == 3 and len(_staging(out)) == 1
    assert "removed the unfinished output" in res.stderr
    res = _run(params, out, 11, "published")
    assert "completed the publication" in res.stderr, res.stderr
    assert res.returncode == -signal.SIGKILL and set_of(out) == 11

    # the next complete run cleans up the rest: its own set, no staging folder
    res = _run(params, out, 12)
    assert res.returncode == 0 and set_of(out) == 12 and not _staging(out), res.stderr


def test_ctrl_c_to_the_process_group(params, tmp_path):
    """A terminal's Ctrl-C reaches the client and its local workers: exit 130, one line, the old set."""
    out = tmp_path / "out"
    assert _run(params, out, 3).returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    env = dict(os.environ, PAM_FTC_TEST_KILL_AT="stream", PAM_FTC_TEST_SIGNAL="PAUSE")
    proc = subprocess.Popen(_argv(params, out, 4), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, start_new_session=True)
    line = first_line_after_plausibility(proc.stderr)
    assert "PAUSE at stream" in line, line + proc.stderr.read()
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    print(f"exit {proc.returncode} {time.monotonic() - t0:.2f} s after Ctrl-C")      # measured, not asserted
    assert proc.returncode == 130 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before and not _staging(out)


def test_two_runs_on_one_out(params, tmp_path):
    """Started together: the second waits for the first (and says so); both exit 0; one complete set."""
    out = tmp_path / "out"
    procs = [subprocess.Popen(_argv(params, out, k), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for k in (5, 6)]
    results = [p.communicate(timeout=180) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [err[-1500:] for _, err in results]
    assert sum("another run is writing" in err for _, err in results) == 1
    assert set_of(out) in (5, 6) and not _staging(out)
