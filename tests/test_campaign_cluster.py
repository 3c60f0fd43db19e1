"""The campaign on a Dask cluster started by hand (`dask scheduler`, `dask worker`), as operators run it:
results follow an edited params file on a long-lived cluster (worker caches keyed by the file's
SHA-256, not its path), and every way the cluster fails is one message and exit 3, the old results kept:
an unreachable scheduler, a scheduler with no worker, the scheduler killed mid-run, every worker dead.
A single worker killed mid-run (its nanny restarts it) changes nothing."""
from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT, first_line_after_plausibility, mutate_params, without_plausibility
from derivation.params import load_params
from simulation.campaign import COLUMNS, draw, run_batch

DASK = str(Path(sys.executable).parent / "dask")


class Cluster:
    """A scheduler and (optionally) one worker, each a `dask` process in its own process group."""

    def __init__(self, tmp: Path, workers: int = 1):
        self.file = tmp / "scheduler.json"
        self.procs = {"scheduler": self._start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                               "--scheduler-file", str(self.file))}
        self.address = self._address(time.monotonic() + 60)
        for i in range(workers):
            self.procs[f"worker{i}"] = self._start("worker", self.address, "--nthreads", "1", "--no-dashboard")
        if workers:
            from dask.distributed import Client
            with Client(self.address, timeout=30) as c:
                c.wait_for_workers(workers, timeout=60)

    def _address(self, deadline: float) -> str:
        """The scheduler's address, once its file is complete: Dask writes the file in place, so it
        can exist and still be empty or half-written when first seen."""
        while True:
            try:
                return json.loads(self.file.read_text())["address"]
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                assert time.monotonic() < deadline, "dask scheduler did not start"
                time.sleep(0.1)

    @staticmethod
    def _start(*args):
        return subprocess.Popen([DASK, *args], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)

    def kill(self, name: str) -> None:
        p = self.procs[name]
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=30)

    def close(self) -> None:
        for name in self.procs:
            self.kill(name)


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    yield c
    c.close()


def _params(tmp_path, name="p", gamma0="10.0") -> Path:
    text = mutate_params("campaign", "horizon", "0.3")
    path = tmp_path / f"{name}.toml"
    path.write_text(mutate_params("gains", "gamma0", gamma0, text))
    return path


def _campaign(params, out, *extra, env=None, timeout=120):
    args = [sys.executable, "-m", "simulation.campaign", "--params", str(params), "--out", str(out),
            "--regressor", "paper", "--robust", "paper", "--no-plots", "--quiet", *extra]
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, env=env, timeout=timeout)


def _rows(out: Path) -> list[dict]:
    return list(csv.DictReader(open(out / "results_paper.csv")))


def _expected(params: Path, n: int) -> dict:
    """The campaign's results computed here, in this process, from the file's current bytes."""
    return run_batch(str(params), draw(load_params(params), n), "paper", robust="paper")


def _assert_message(res, code: int, *words: str) -> None:
    err = without_plausibility(res.stderr).strip()
    assert res.returncode == code, res.stderr[-2000:]
    assert "Traceback" not in res.stderr and len(err.splitlines()) == 1, err[-2000:]
    for w in words:
        assert w in err, err


def _old_set_kept(out: Path, before: dict) -> None:
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".staging-")]


def test_results_follow_an_edited_file_on_one_cluster(tmp_path, cluster):
    """Two runs on one long-lived cluster, the params file edited between them (gamma0 10 -> 12, the same
    path): the second run's results are the edited file's, not the first run's cached ones; then the
    first bytes again give the first results."""
    params, out, n = _params(tmp_path), tmp_path / "out", 6
    runs = []
    for gamma0 in ("10.0", "12.0", "10.0"):
        params.write_text(_params(tmp_path, "src", gamma0).read_text())
        res = _campaign(params, out, "--scenarios", str(n), "--scheduler", cluster.address)
        assert res.returncode == 0, res.stderr[-2000:]
        rows = _rows(out)
        want = _expected(params, n)
        assert [float(r["max_e1"]) for r in rows] == want["max_e1"].tolist()
        assert [float(r["limsup_s"]) for r in rows] == want["limsup_s"].tolist()
        assert list(rows[0]) == COLUMNS
        runs.append(rows)
    assert runs[0] != runs[1] and runs[0] == runs[2]


def test_unreachable_scheduler(tmp_path):
    with socket.socket() as s:          # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "out"
    res = _campaign(_params(tmp_path), out, "--scenarios", "4", "--scheduler", f"tcp://127.0.0.1:{port}",
                    "--timeout", "2")
    _assert_message(res, 3, "cannot reach the Dask scheduler", "within 2 s", "dask scheduler")
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".staging-")]


def test_scheduler_without_workers(tmp_path):
    c = Cluster(tmp_path, workers=0)
    try:
        res = _campaign(_params(tmp_path), tmp_path / "out", "--scenarios", "4", "--scheduler", c.address,
                        "--timeout", "2")
    finally:
        c.close()
    _assert_message(res, 3, "has no live worker", "dask worker")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("victim", ["scheduler", "worker0"])
def test_cluster_lost_mid_run(tmp_path, cluster, victim):
    """The campaign paused after its first batch is written; the scheduler (or the only worker, nanny
    and all) is SIGKILLed; the run resumes: one message, exit 3, the old results untouched."""
    params, out = _params(tmp_path), tmp_path / "out"
    assert _campaign(params, out, "--scenarios", "3", "--scheduler", cluster.address).returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    resume = tmp_path / "resume"
    env = dict(os.environ, PAM_FTC_TEST_KILL_AT="stream", PAM_FTC_TEST_SIGNAL="PAUSE",
               PAM_FTC_TEST_RESUME=str(resume))
    proc = subprocess.Popen([sys.executable, "-m", "simulation.campaign", "--params", str(params), "--out", str(out),
                             "--regressor", "paper", "--robust", "paper", "--no-plots", "--quiet", "--scenarios",
                             "40", "--batch", "2", "--scheduler", cluster.address, "--timeout", "2"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    first = first_line_after_plausibility(proc.stderr)
    assert "test hook: PAUSE at stream" in first, first + proc.stderr.read()
    cluster.kill(victim)
    resume.touch()
    stdout, stderr = proc.communicate(timeout=120)
    res = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)
    _assert_message(res, 3, "lost the Dask scheduler" if victim == "scheduler" else "every worker",
                    "old results", str(out))
    _old_set_kept(out, before)


def _local_workers(pid: int) -> list[int]:
    """The worker processes of a campaign's LocalCluster (its children running multiprocessing's spawn)."""
    kids = []
    for f in Path(f"/proc/{pid}/task").glob("*/children"):
        kids += [int(x) for x in f.read_text().split()]
    return [k for k in kids if b"spawn_main" in Path(f"/proc/{k}/cmdline").read_bytes()]


def test_a_killed_worker_changes_nothing(tmp_path):
    """A LocalCluster worker SIGKILLed after the first batch is written: its nanny restarts it (the
    params reach it again through the plugin), its batches run again, and the CSV is the same bytes."""
    params = _params(tmp_path)
    clean, out = tmp_path / "clean", tmp_path / "out"
    assert _campaign(params, clean, "--scenarios", "24", "--batch", "2", "--workers", "2").returncode == 0
    resume = tmp_path / "resume"
    env = dict(os.environ, PAM_FTC_TEST_KILL_AT="stream", PAM_FTC_TEST_SIGNAL="PAUSE",
               PAM_FTC_TEST_RESUME=str(resume))
    proc = subprocess.Popen([sys.executable, "-m", "simulation.campaign", "--params", str(params), "--out", str(out),
                             "--regressor", "paper", "--robust", "paper", "--no-plots", "--quiet", "--scenarios", "24",
                             "--batch", "2", "--workers", "2"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    assert "PAUSE at stream" in first_line_after_plausibility(proc.stderr)
    workers = _local_workers(proc.pid)
    assert len(workers) == 2
    os.kill(workers[0], signal.SIGKILL)
    resume.touch()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0 and "Traceback" not in err, err[-2000:]
    assert (out / "results_paper.csv").read_bytes() == (clean / "results_paper.csv").read_bytes()
