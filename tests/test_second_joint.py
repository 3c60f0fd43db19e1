"""A user's own joint, end to end: params/festo-dmsp20-elbow.toml through every target.

Each tool runs as the user runs it (a real process, default output folders), so the outputs land
under build/festo-dmsp20-elbow/ and generated/ is never touched (git status is the same before and
after). Then every text the user sees (report, summaries, figure SVGs, CSV headers, C headers,
firmware reports) is searched for the paper's Section 5 scenario: its rate, reference, start,
fault formula, units and sentences must not appear; this file's must.
"""
from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from conftest import ROOT

JOINT = ROOT / "params" / "festo-dmsp20-elbow.toml"
STEM = "festo-dmsp20-elbow"
OUT = ROOT / "build" / STEM

# The paper's Section 5 scenario as it would show in a text (numbers, labels, sentences).
PAPER_SCENARIO = [
    r"\b1 ?kHz\b", r"\b1000 Hz\b", r"0\.4 ?\\?\*? ?(pi|π)", r"cos\(0\.4", r"0\.6 ?\+ ?0\.4", r"10 Kg",
    r"kg[ *.\\,]*cm", r"paper\.toml", r"x_?1\(0\) = 3\b", r"(?<![\d.])3 rad\b", r"(?<![\d.])20 s\b",
    r"Section 5", r"not printed", r"\b1 ms\b", r"0\.001\b",
]


def _run(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    res = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{' '.join(args)} -> {res.returncode}\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}"
    assert "Traceback" not in res.stderr
    return res


def _git_status() -> str:
    return subprocess.run(["git", "status", "--porcelain", "--untracked-files=all", "--", "generated", "params"],
                          cwd=ROOT, capture_output=True, text=True).stdout


@pytest.fixture(scope="module")
def joint_run():
    """Every target for the joint, once; returns the console output of each."""
    before = _git_status()
    logs = {
        "verify": _run("-m", "derivation", "--params", str(JOINT)),
        "regenerate": _run("-m", "codegen", "--params", str(JOINT)),
        "simulate": _run("-m", "simulation", "--params", str(JOINT)),
        "campaign": _run("-m", "simulation.campaign", "--params", str(JOINT), "--scenarios", "40",
                         "--workers", "2", "--quiet"),
        "firmware": _run("-m", "firmware", "build", "--params", str(JOINT)),
        "pil": _run("-m", "firmware", "pil", "--params", str(JOINT), "--cases", "200", "--seq-len", "3000",
                    "--reps", "5"),
    }
    assert _git_status() == before, "a run for another params file changed generated/ or params/"
    return logs


def _texts() -> dict[str, str]:
    files = [p for p in OUT.rglob("*") if p.is_file() and p.suffix in {".md", ".json", ".svg", ".h", ".c", ".csv",
                                                                        ".txt"}]
    out = {}
    for p in files:
        text = p.read_text(encoding="utf-8", errors="replace")
        out[str(p.relative_to(OUT))] = text if p.suffix != ".csv" else text.splitlines()[0]
    return out


def test_outputs_land_under_build_stem(joint_run):
    for rel in ("derivation/report.md", "derivation/report.json", "c/pam_ftc.h", "c_f32/pam_ftc.c",
                "summary.md", "summary.json", "campaign/summary.json", "firmware/report.json"):
        assert (OUT / rel).is_file(), rel
    assert list((OUT / "figures").glob("*.svg")), "no figures"


def test_no_paper_scenario_in_any_output(joint_run):
    hits = []
    for name, text in _texts().items():
        for pat in PAPER_SCENARIO:
            for m in re.finditer(pat, text):
                hits.append(f"{name}: {pat!r} -> ...{text[max(0, m.start() - 60):m.end() + 40]!r}...")
    hits += [f"console {k}: {pat!r}" for k, r in joint_run.items() for pat in PAPER_SCENARIO
             if re.search(pat, r.stdout)]
    assert not hits, "\n".join(hits[:40])


def test_outputs_speak_of_this_joint(joint_run):
    texts = _texts()
    assert "500 Hz" in texts["summary.md"]
    assert any("500 Hz" in t for n, t in texts.items() if n.startswith("figures/")), "figure titles lack the rate"
    assert "Festo DMSP-20 elbow" in texts["derivation/report.md"]
    units = texts["derivation/report.md"].split("## Units", 1)[1]
    assert "kg m^2" in units and "cm" not in units
    assert "festo-dmsp20-elbow.toml" in texts["c/pam_ftc.h"]
    summary = json.loads(texts["summary.json"])
    assert summary["ts"] == 0.002 and summary["horizon"] == pytest.approx(12.0)


def test_joint_generated_c_carries_its_gains(joint_run):
    src = (OUT / "c_f32" / "pam_ftc.c").read_text()
    assert "g->ts = 0.00200000009f;" in src and "g->gamma1 = 40.0f;" in src


def test_joint_closed_loop_tracks(joint_run):
    """The tuned joint settles: every run completed, final RMS error a few percent of the amplitude."""
    summary = json.loads((OUT / "summary.json").read_text())
    for run in summary["runs"]:
        for kind in ("continuous", "sampled"):
            r = run[kind]
            assert r["rms_e1"] < 0.05 * 0.5, (run["plant"], run["regressor"], kind, r["rms_e1"])


def test_joint_pil_bit_identical(joint_run):
    rep = json.loads((OUT / "firmware" / "report.json").read_text())
    assert rep["pil"]["bit_identical"] and rep["pil"]["complete"]


def test_joint_campaign_counts(joint_run):
    s = json.loads((OUT / "campaign" / "summary.json").read_text())
    assert {(r["regressor"], r["robust"]): r["scenarios"] for r in s["rows"]} == {
        (reg, rob): 40 for reg in ("reference", "paper") for rob in ("paper", "sampled")}
