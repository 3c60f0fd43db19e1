"""Every operator mistake of a campaign is one paragraph on stderr and a documented exit code,
never a traceback, and nothing is written. Each case is a real process (the exit status the shell
sees); they run side by side. The cluster's failures are in test_campaign_cluster.py."""
from __future__ import annotations

import json
import subprocess
import sys

from conftest import ROOT, mutate_params, without_plausibility
from simulation.campaign_cli import EPILOG

N = 4


def _file(tmp_path, name, section=None, key=None, literal=None):
    text = mutate_params("campaign", "horizon", "0.05")
    if section:
        text = mutate_params(section, key, literal, text)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return str(path)


def _cases(tmp_path):
    """case -> (argv after the module, exit code, words the message must hold)."""
    ok = _file(tmp_path, "ok")
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine\n")
    return {
        "scheduler not an address": (["--scheduler", "not-an-address"], 2, ["--scheduler", "not an address"]),
        "batch -5": (["--batch", "-5"], 2, ["--batch = -5: must be >= 1"]),
        "batch 0": (["--batch", "0"], 2, ["--batch = 0: must be >= 1"]),
        "scenarios 1e9": (["--scenarios", "1000000000"], 2, ["--scenarios = 1000000000", "GiB", "available"]),
        "batch over memory": (["--scenarios", "1000000", "--batch", "1000000"], 2,
                              ["would need", "GiB", "more than the", "lower --batch"]),
        "seed -1": (["--params", _file(tmp_path, "seed", "campaign", "seed", "-1")], 2, ["campaign.seed = -1"]),
        "horizon below ts": (["--params", _file(tmp_path, "hz", "campaign", "horizon", "0.0001")], 2,
                             ["campaign.horizon = 0.0001: must be >= simulation.ts"]),
        "--horizon below ts": (["--params", ok, "--horizon", "0.0001"], 2, ["--horizon = 0.0001: must be >="]),
        "timeout 0": (["--timeout", "0"], 2, ["--timeout = 0.0"]),
        "unwritable out": (["--params", ok, "--out", "/proc/pam-ftc-test/out"], 2, ["cannot be written"]),
        "out holds other files": (["--params", ok, "--out", str(foreign)], 2, ["not a campaign's", "notes.txt"]),
    }


def test_every_mistake_is_a_message(tmp_path):
    cases = _cases(tmp_path)
    procs = {}
    for case, (argv, _, _) in cases.items():
        out = [] if "--out" in argv else ["--out", str(tmp_path / "out" / case.replace(" ", "_"))]
        procs[case] = subprocess.Popen([sys.executable, "-m", "simulation.campaign", *argv, *out, "--quiet"],
                                       cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for case, p in procs.items():
        stdout, stderr = p.communicate(timeout=120)
        stderr = without_plausibility(stderr)
        _, code, words = cases[case]
        assert p.returncode == code, (case, stderr[-1500:])
        assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1 and not stdout, (case, stderr)
        assert stderr.startswith("python -m simulation.campaign: error: ") and "nothing written" in stderr, stderr
        for w in words:
            assert w in stderr, (case, w, stderr)
    assert not (tmp_path / "out").exists()                       # nothing written, not even a folder
    assert [p.name for p in (tmp_path / "foreign").iterdir()] == ["notes.txt"]
    assert not [p for p in tmp_path.rglob(".staging-*")]


def test_exit_codes_documented():
    res = subprocess.run([sys.executable, "-m", "simulation.campaign", "--help"], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    text = " ".join(res.stdout.split())
    assert res.returncode == 0 and " ".join(EPILOG.split()) in text
    for code in ("0 done", "1 failure", "2 bad params file or option", "3 the Dask cluster failed", "130 interrupted"):
        assert code in text, code


def test_all_diverging_is_a_finding_not_an_error(tmp_path):
    """Every initial state diverges: exit 0, no traceback, the summary counts them all. (The valves bound
    the plant's input: the initial speed carries x1 past 1e3 rad within the 0.05 s horizon.)"""
    path = _file(tmp_path, "div", "campaign", "x1_0", "[900.0, 990.0]")
    with open(path) as fh:
        text = mutate_params("campaign", "x2_0", "[3000.0, 4000.0]", fh.read())
    with open(path, "w") as fh:
        fh.write(text)
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-m", "simulation.campaign", "--params", path, "--scenarios", str(N),
                          "--workers", "1", "--regressor", "paper", "--robust", "paper", "--no-plots", "--quiet",
                          "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr[-2000:]
    row = json.loads((out / "summary.json").read_text())["rows"][0]
    assert row["scenarios"] == row["diverged"] == N and row["max_v_max"] is None
