"""Params files of earlier schemas run every target unchanged (tests/fixtures/params/): the paper's file
before [scenario], robust/eps_w, [actuator] and the later campaign keys; the SI joint without its
[scenario]; and a file of only the required keys. Each tool runs as a user runs it (a process, with
short options where the tool has them), writes under a temporary --out, and takes its defaults
visibly: every one is listed once in the report and the simulation's summary."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import ROOT
from derivation.params import load_params
from derivation.report import default_lines

FIXTURES = ROOT / "tests" / "fixtures" / "params"
OLD = ["2026-12-12-paper.toml", "2026-12-15-festo-no-scenario.toml", "2026-12-18-minimal.toml"]


def _run(*args: str, ok: bool = True, timeout: float = 600) -> subprocess.CompletedProcess:
    res = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert "Traceback" not in res.stderr, res.stderr[-3000:]
    if ok:
        assert res.returncode == 0, f"{' '.join(args)} -> {res.returncode}\n{res.stdout[-1500:]}\n{res.stderr[-3000:]}"
    return res


@pytest.fixture(scope="module", params=OLD)
def fixture_run(request, tmp_path_factory):
    """Every target on one fixture; returns (file, params, output root, console output per target)."""
    f = FIXTURES / request.param
    out = tmp_path_factory.mktemp(f.stem)
    p = load_params(f)
    gen = out / "gen"
    logs = {
        "verify": _run("-m", "derivation", "--params", str(f), "--out", str(out / "derivation")),
        "regenerate": _run("-m", "codegen", "--params", str(f), "--out", str(gen)),
        "simulate": _run("-m", "simulation", "--params", str(f), "--out", str(out / "sim"),
                         "--horizon", str(min(1.0, p.simulation.horizon)), "--no-sweep"),
        "campaign": _run("-m", "simulation.campaign", "--params", str(f), "--out", str(out / "campaign"),
                         "--scenarios", "4", "--horizon", str(min(0.5, p.simulation.horizon)), "--workers", "1",
                         "--no-plots", "--quiet", ok=p.campaign is not None),
        "firmware": _run("-m", "firmware", "build", "--params", str(f), "--out", str(out / "fw"),
                         "--source", str(gen / "c_f32" / "pam_ftc.c"), "--no-paint", "--no-matrix"),
        "pil": _run("-m", "firmware", "pil", "--params", str(f), "--out", str(out / "pil"), "--cases", "40",
                    "--source", str(gen / "c_f32" / "pam_ftc.c"),
                    "--seq-len", "200", "--reps", "1"),
        "bench": _run("-m", "bench", "--params", str(f), "--quick", "--sections", "step", "--out",
                      str(out / "bench.json")),
        "fuzz": _run("fuzz/run.py", "--params", str(f), "--generated", str(gen), "--runs", "2000",
                     "--build-dir", str(out / "fuzz")),
        "cppcheck": _run("tools/cppcheck_report.py", "--params", str(f), "--generated", str(gen)),
    }
    return f, p, out, logs


def test_every_target_runs(fixture_run):
    f, p, out, logs = fixture_run
    assert (out / "derivation" / "report.md").exists()
    assert (out / "gen" / "c" / "pam_ftc.c").exists() and (out / "gen" / "c_f32" / "pam_ftc.c").exists()
    assert (out / "sim" / "summary.json").exists()
    assert (out / "fw" / "report.json").exists() and (out / "pil" / "report.json").exists()
    assert (out / "bench.json").exists()
    if p.campaign is None:      # only the campaign needs [campaign]: one line naming it, nothing written
        res = logs["campaign"]
        assert res.returncode == 2 and "[campaign]" in res.stderr
        assert len([ln for ln in res.stderr.splitlines() if "error:" in ln]) == 1
        assert not (out / "campaign").exists()
    else:
        assert list((out / "campaign").glob("results_*.csv"))


def test_defaults_listed_once_in_report_and_summary(fixture_run):
    f, p, out, logs = fixture_run
    assert p.defaults, f"{f.name} takes no default: not a fixture of an earlier schema"
    report = (out / "derivation" / "report.md").read_text()
    summary_md = (out / "sim" / "summary.md").read_text()
    summary = json.loads((out / "sim" / "summary.json").read_text())
    for line in default_lines(p):
        assert report.count(line + "\n") == 1, line
        assert summary_md.count(line + "\n") == 1, line
    assert [d["key"] for d in summary["defaults_used"]] == [k for k, _, _ in p.defaults]
    assert [d["key"] for d in json.loads((out / "derivation" / "report.json").read_text())["defaults_used"]] == \
        [k for k, _, _ in p.defaults]
