"""make verify's report: schema, coverage of the paper, determinism, and the committed copy."""
from __future__ import annotations

import json
import os

import pytest

from conftest import ROOT, run_module

COMMITTED = ROOT / "generated" / "derivation"
# Every equation of the paper that makes a claim, plus Lemma 1, Theorem 1 and Section 5.
CLAIMING = ["1", "2-3", "4", "5", "6", "7", "8", "9", "13", "14", "15", "16", "17", "18-22", "20", "22",
            "23", "24", "25", "26", "27", "28", "29", "30", "31", "Lemma 1", "Theorem 1", "Section 5"]


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    outs = []
    for seed in ("0", "12345"):
        out = tmp_path_factory.mktemp(f"run{seed}")
        res = run_module("derivation", "--quiet", "--out", str(out), env={**os.environ, "PYTHONHASHSEED": seed})
        assert res.returncode == 0, res.stderr
        outs.append(out)
    return outs


def test_deterministic(two_runs):
    a, b = two_runs
    for name in ("report.md", "report.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_committed_report_is_current(two_runs):
    for name in ("report.md", "report.json"):
        assert (COMMITTED / name).read_bytes() == (two_runs[0] / name).read_bytes(), (
            f"generated/derivation/{name} is stale: run `make verify` and commit")


def test_schema_and_coverage(two_runs):
    doc = json.loads((two_runs[0] / "report.json").read_text())
    assert set(doc) == {"checks", "values"}
    for c in doc["checks"]:
        assert {"equation", "claim", "status", "detail", "paper", "derived"} <= set(c)
        assert c["status"] in ("verified", "erratum", "assumption")
        assert all(isinstance(c[k], str) for k in ("equation", "claim", "detail", "paper", "derived"))
        assert c["claim"] and c["detail"]
        if c["status"] == "erratum":
            assert c["corrected"], c
    covered = {c["equation"] for c in doc["checks"]}
    assert set(CLAIMING) <= covered, set(CLAIMING) - covered
    v = doc["values"]
    for key in ("omega1", "omega2", "eta", "mu1", "mu2", "s_bound", "kappa"):
        assert isinstance(v[key], float) and v[key] > 0, key
    assert set(v["bounds"]) == {"paper", "reference"}


def test_markdown_has_errata_and_values(two_runs):
    md = (two_runs[0] / "report.md").read_text()
    assert "## Errata" in md and "## Values for this params file" in md
    doc = json.loads((two_runs[0] / "report.json").read_text())
    errata = [c for c in doc["checks"] if c["status"] == "erratum"]
    table = md.split("## Errata")[1].split("## Every check")[0]
    assert table.count("\n| ") - 1 == len(errata)     # one row per erratum, after the header
    for key in doc["values"]:
        assert f"`{key}`" in md, key


def test_failed_check_writes_nothing(tmp_path, monkeypatch):
    """A check that cannot be evaluated makes the run exit 1 and leaves the output untouched."""
    from derivation import __main__ as cli
    from derivation import checks
    from derivation import checks_model, checks_proof, checks_section5  # noqa: F401  (registered before the patch)

    def broken(ctx):
        raise RuntimeError("cannot evaluate")
        yield  # pragma: no cover

    monkeypatch.setattr(checks, "REGISTRY", [*checks.REGISTRY, broken])
    out = tmp_path / "out"
    assert cli.main(["--quiet", "--out", str(out)]) == 1
    assert not out.exists()
