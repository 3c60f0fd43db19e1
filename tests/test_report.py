"""make verify's report: schema, coverage of the paper, determinism, and the committed copy."""
from __future__ import annotations

import json
import os
import re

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


OUTPUTS = ("report.md", "report.json", "noise_gain.png", "noise_gain.svg")


def test_deterministic(two_runs):
    a, b = two_runs
    assert sorted(p.name for p in a.iterdir()) == sorted(OUTPUTS)
    for name in OUTPUTS:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_committed_report_is_current(two_runs):
    for name in OUTPUTS:
        assert (COMMITTED / name).read_bytes() == (two_runs[0] / name).read_bytes(), (
            f"generated/derivation/{name} is stale: run `make verify` and commit")


STATUSES = ("verified", "looser", "erratum", "assumption")
TEXT = ("id", "equation", "claim", "status", "detail", "paper", "derived", "corrected", "assumption", "holds_for")


def test_schema_and_coverage(two_runs):
    from derivation.checks import STATUSES as CODE
    assert CODE == STATUSES
    doc = json.loads((two_runs[0] / "report.json").read_text())
    assert set(doc) == {"checks", "values", "defaults_used", "plausibility"}
    ids = [c["id"] for c in doc["checks"]]
    assert len(set(ids)) == len(ids)
    for c in doc["checks"]:
        assert set(c) == set(TEXT) | {"remedy"}
        assert c["status"] in STATUSES
        assert all(isinstance(c[k], str) for k in TEXT)
        assert c["remedy"] is None or (isinstance(c["remedy"], dict) and c["corrected"]), c   # a remedy implements
        for section, keys in (c["remedy"] or {}).items():                                   # a corrected form
            assert isinstance(section, str) and isinstance(keys, dict) and keys, c
        assert c["claim"] and c["detail"]
        if c["status"] == "erratum":
            assert c["corrected"], c
        if c["status"] == "looser":                        # holds as printed: the tight form, nothing to correct
            assert c["derived"] and c["paper"] and not c["corrected"], c
        if c["holds_for"]:
            assert c["assumption"], c
    statuses = {c["status"] for c in doc["checks"]}
    assert statuses == set(STATUSES)                       # the paper's file has each status
    covered = {c["equation"] for c in doc["checks"]}
    assert set(CLAIMING) <= covered, set(CLAIMING) - covered
    v = doc["values"]
    for key in ("omega1", "omega2", "eta", "mu1", "mu2", "s_bound", "kappa"):
        assert isinstance(v[key], float) and v[key] > 0, key
    assert set(v["bounds"]) == {"paper", "reference"}


def _table(md: str, heading: str) -> list[str]:
    """The data rows of the first table under a '## ' heading."""
    lines = md.split(f"## {heading}\n")[1].split("\n## ")[0].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return lines[start + 2:end]                            # after the header and its |---| line


def test_markdown_has_errata_and_values(two_runs):
    md = (two_runs[0] / "report.md").read_text()
    assert "## Errata" in md and "## Values for this params file" in md
    doc = json.loads((two_runs[0] / "report.json").read_text())
    by = {s: [c for c in doc["checks"] if c["status"] == s] for s in STATUSES}
    assert len(_table(md, "Errata")) == len(by["erratum"])          # only claims false as printed
    assert len(_table(md, "Looser than derived")) == len(by["looser"])
    assert len(_table(md, "Verdicts that rest on an assumption")) == sum(bool(c["holds_for"]) for c in doc["checks"])
    n = len(doc["checks"])
    assert (f"**{n} checks: {len(by['verified'])} verified, {len(by['looser'])} looser, {len(by['erratum'])} errata, "
            f"{len(by['assumption'])} assumptions.**") in md
    for key in doc["values"]:
        assert f"`{key}`" in md, key


def test_theorem1_table_side_by_side(two_runs):
    """The printed and the tight bound of (23) for both regressors, from report.json's bounds."""
    md = (two_runs[0] / "report.md").read_text()
    doc = json.loads((two_runs[0] / "report.json").read_text())
    rows = _table(md, "Theorem 1: printed and tight bound")
    assert len(rows) == 2
    for row in rows:
        cells = [x.strip() for x in row.strip("|").split("|")]
        b = doc["values"]["bounds"][cells[0]]
        assert cells[5] == f"{b['s_bound_printed']:.6g}" and cells[6] == f"{b['s_bound']:.6g}"
        assert b["s_bound_printed"] > b["s_bound"] and b["mu2_printed"] > b["mu2"]


def test_sensitivity_table(two_runs):
    """The paper's file: cm and SI readings (SI omega1 = 13.68, omega2 = 312.48 at the file's eps0), the
    admissible eps0 range and the valve thresholds of the three readings of d_v."""
    doc = json.loads((two_runs[0] / "report.json").read_text())
    sv = doc["values"]["sensitivity"]
    assert sv["eps0_admissible"] == "[0.2, 0.8)"
    at_file = {r["units"]: r for r in sv["theorem1"] if r["eps0"] == sv["eps0"]}
    assert abs(at_file["SI"]["omega1"] - 13.68) < 1e-9 and abs(at_file["SI"]["omega2"] - 312.48) < 1e-9
    assert abs(at_file["cm"]["s_bound"] - doc["values"]["s_bound"]) < 1e-12
    th = {(r["units"], r["disturbance"]): r["thresholds"] for r in sv["valve"]}
    assert [round(x, 3) for x in th[("cm", "d_s")] + th[("cm", "d, derived (5)")] + th[("cm", "d, printed (5)")]] == \
        [0.662, 0.494, 0.749]
    md = (two_runs[0] / "report.md").read_text()
    assert len(_table(md, "What the verdicts rest on: eps0, d_v and the units")) == len(sv["valve"])


def test_every_erratum_is_false_as_printed(outcome):
    """No erratum is a claim that holds as printed: each one's printed form differs from its correction,
    and where the check carries numbers or expressions the falsity is recomputed from them."""
    import re
    _, checks = outcome
    errata = [c for c in checks if c.status == "erratum"]
    for c in errata:
        assert c.paper and c.corrected and c.paper != c.corrected, c
        assert not c.detail.startswith("(toolkit)"), c
    by = {(c.equation, c.claim): c for c in errata}

    def one(eq, fragment):
        hits = [c for (e, claim), c in by.items() if e == eq and fragment in claim]
        assert len(hits) == 1, (eq, fragment)
        return hits[0]
    # (5) omega2: the printed/derived ratio u0/c_u is not 1
    assert "u_0/c_u = 0.5" in one("5", "omega2 = 2 k0").detail
    # (13): the printed p leaves a non-zero residual in V1'
    assert "-2*omega_1*s*x_1/eta" in one("13", "p = [").detail
    # (27) first line: the printed right side falls below the derived one
    assert "< 0 at p_hat = p/2" in one("27", "h1 gamma1 p_hat) +").detail
    # Section 5 and Actuator: the numbers the checks print are outside the stated ranges
    lo, hi = map(float, re.search(r"eps in \[([-\d.]+), ([-\d.]+)\]", one("Section 5", "at x1(0)").detail).groups())
    assert lo < 0 or hi >= 1
    u_l = float(re.search(r"u_l = ([-\d.]+) V", one("Section 5", "at t = 0").detail).group(1))
    assert u_l < 0
    u0 = float(re.search(r"u\(0\) = rho\(0\) v\(0\) \+ phi = ([-\d.]+) V against u_max = ([\d.]+)",
                         one("Actuator", "starts within").detail).group(1))
    assert abs(u0) > 0.5
    # no verdict contradicts its own detail: a looser or verified check never says "does not follow" or "false"
    for c in checks:
        if c.status in ("verified", "looser"):
            assert "false as printed" not in c.detail and "does not follow" not in c.detail, c


def test_console_summary_counts_looser(tmp_path):
    res = run_module("derivation", "--quiet", "--out", str(tmp_path / "out"))
    assert res.returncode == 0, res.stderr
    line = res.stdout.strip().splitlines()[-1]
    doc = json.loads((tmp_path / "out" / "report.json").read_text())
    n = {s: sum(c["status"] == s for c in doc["checks"]) for s in STATUSES}
    assert line.startswith(f"{len(doc['checks'])} checks: {n['verified']} verified, {n['looser']} looser, "
                           f"{n['erratum']} errata, {n['assumption']} assumptions -> "), line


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


def test_status_changes_table(two_runs):
    """The table lists exactly the checks whose status differs from the committed record of the previous report
    (derivation/previous_statuses.json; new and removed checks differ from absent), each with its reason."""
    from derivation.status_changes import REASONS, load_record
    md = (two_runs[0] / "report.md").read_text()
    doc = json.loads((two_runs[0] / "report.json").read_text())
    before = {r["id"]: r["status"] for r in load_record()["checks"]}
    now = {c["id"]: c["status"] for c in doc["checks"]}
    differ = {i for i in before.keys() | now.keys() if before.get(i) != now.get(i)}
    rows = _table(md, "Status changes since the previous report")
    split = lambda row: [x.strip() for x in re.split(r"(?<!\\)\|", row.strip().strip("|"))]  # noqa: E731  (\| is a cell's |)
    listed = {split(row)[0].strip("`") for row in rows}
    assert listed == differ and len(rows) == len(differ)
    for row in rows:
        cells = split(row)
        i = cells[0].strip("`")
        assert cells[3] == (before.get(i) or "—") and cells[4] == (now.get(i) or "—")
        assert REASONS.get(i) and cells[-1], i                         # every change says why


def test_status_changes_negative_control():
    """A record whose status of one check differs makes that check (and only it, among the common ones) a row."""
    from derivation.checks import Check
    from derivation.status_changes import changes
    a = Check("1", "a claim", "verified", "why", id="f:0")
    b = Check("2", "another", "erratum", "why", corrected="x", id="g:0")
    record = {"checks": [{"id": "f:0", "equation": "1", "claim": "a claim", "status": "verified"},
                         {"id": "g:0", "equation": "2", "claim": "another", "status": "verified"},
                         {"id": "h:0", "equation": "3", "claim": "gone", "status": "looser"}]}
    rows = changes([a, b], record)
    assert [(r["id"], r["before"], r["now"]) for r in rows] == [("g:0", "verified", "erratum"), ("h:0", "looser", None)]
