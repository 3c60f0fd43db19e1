"""The report follows the params file: the paper's Section 5 errata only for the paper's file,
every scenario check and the units table from the file's own numbers."""
from __future__ import annotations

import json

import pytest

from conftest import mutate_many, run_checks, run_module
from test_derivation_model import own  # noqa: F401  (a fixture)

# A joint that is not the paper's: SI units, another reference, fault, disturbance and start.
OTHER = {
    ("scenario", "name"): '"Test joint"', ("scenario", "paper_section5"): "false",
    ("scenario", "length_unit"): '"m"',
    ("physical", "r"): "0.04", ("physical", "l0"): "0.2", ("physical", "J"): "0.001",
    ("physical", "b_v"): "0.0002",
    ("reference", "amplitude"): "0.3", ("reference", "omega_over_pi"): "0.25",
    ("initial", "x1"): "0.2",
    ("fault", "rho_inf"): "0.7", ("fault", "rho_amp"): "0.3", ("fault", "rho_rate"): "0.8",
    ("fault", "rho_min"): "0.7", ("fault", "phi_min"): "-0.2", ("fault", "phi_max"): "0.2",
    ("disturbance", "a_sin"): "0.3", ("disturbance", "a_sgn"): "0.05",
    ("simulation", "ts"): "0.002", ("simulation", "horizon"): "12.0",
}
# Text that belongs to the paper's Section 5 and must not appear in another file's report.
PAPER_ONLY = ("0.4 pi", "0.4\\pi", "10 Kg", "kg cm", "not printed", "Section 5", "0.6 + 0.4")


def _text(changes: dict) -> str:
    return mutate_many(changes)


@pytest.fixture(scope="module")
def other_report(tmp_path_factory):
    d = tmp_path_factory.mktemp("other")
    params = d / "test-joint.toml"
    params.write_text(_text(OTHER))
    out = d / "out"
    res = run_module("derivation", "--quiet", "--params", str(params), "--out", str(out))
    assert res.returncode == 0, res.stderr
    return (out / "report.md").read_text(), json.loads((out / "report.json").read_text())


def test_other_file_has_no_paper_section5_text(other_report):
    md, doc = other_report
    raw = json.dumps(doc)
    for needle in PAPER_ONLY:
        assert needle not in md, needle
        assert needle not in raw and needle.replace("\\", "\\\\") not in raw, needle
    assert "Scenario: Test joint" in md
    assert {c["equation"] for c in doc["checks"]} >= {"Scenario", "14", "Lemma 1"}
    # the readings of the paper's units and of its 'd_v' are the paper's questions, not this file's
    assert doc["values"]["sensitivity"] is None and "units reading:" not in md and "d_v read as" not in raw
    assert "What the verdicts rest on" not in md


def test_other_file_units_table(other_report):
    md, _ = other_report
    units = md.split("## Units")[1]
    assert "| physical.J | kg m^2 |" in units and "| physical.r | m |" in units and "| physical.l0 | m |" in units
    assert "| physical.c0 | Pa/V" in units and "| physical.b_v | N m s/rad |" in units
    assert "cm" not in units


def test_other_file_scenario_checks_quote_its_numbers(other_report):
    _, doc = other_report
    scen = [c for c in doc["checks"] if c["equation"] == "Scenario"]
    assert len(scen) == 12                                  # rho, 7 file choices, 4 plausibility
    rho = [c for c in scen if "rho >= rho_min" in c["claim"]]
    assert [c["claim"] for c in rho] == ["rho = 0.7 + 0.3 e^{-0.8 t} satisfies rho >= rho_min > 0"]
    assert rho[0]["status"] == "verified" and "rho_min = 0.7" in rho[0]["detail"]
    claims = " ".join(c["claim"] for c in scen)
    assert "y_d = 0.3 cos(0.25 pi t)" in claims and "x1(0) = 0.2 rad" in claims
    assert sum(c["claim"].endswith("(set by this file)") for c in scen) == 7
    t0 = next(c for c in scen if "at t = 0" in c["claim"])
    # s(0) = lambda_s (0.2 - 0.3) = -0.2, v(0) = 2 V > u0/c_u = 0.5 V: u_r < 0, and the check says so
    assert t0["status"] == "erratum" and "this scenario is a simulation of the linear model (7)" in t0["detail"]


def test_realizable_sentence_only_on_failure(tmp_path):
    """A start the valves can realize: the t = 0 check is verified and carries no verdict sentence."""
    params = tmp_path / "ok.toml"
    params.write_text(_text({**OTHER, ("physical", "u0"): "5.0", ("actuator", "u_l_max"): "10.0"}))
    _, checks = run_checks(params)
    t0 = next(c for c in checks if c.equation == "Scenario" and "at t = 0" in c.claim)
    assert t0.status == "verified", t0.detail
    assert "realizable" not in t0.detail and "simulation" not in t0.detail


def test_paper_keeps_its_printed_errata(own):
    ctx, checks = own
    # the paper's 66 printed claims, 9 valve-limit checks (the valves' reach, the clamp over the fault range and
    # what the clamp does to the proof added) and 15 of the sampled loop
    assert len(checks) == 90
    assert sum(c.equation == "Actuator" for c in checks) == 9
    s5 = {c.claim: c for c in checks if c.equation == "Section 5"}
    assert len(s5) == 16 and not any(c.equation == "Scenario" for c in checks)   # two x2d checks share a claim
    assert s5["x_{2,d}(0) = -0.4 pi sin(0.4 pi t)"].corrected == r"x_{2,d}(t) = -0.4\pi\sin(0.4\pi t)"
    assert s5["the disturbance is 'd_v = 0.5 sin(x1) x2 + 0.1 sgn(x1 x2)'"].status == "erratum"
    assert s5["J = 10 Kg.cm"].corrected == r"J = 10\ \mathrm{kg\,cm^2}"
    assert s5["'the control algorithm (17)-(19) is adopted'"].status == "erratum"
    assert s5["rho = 0.6 + 0.4 e^{-0.5 t} satisfies rho >= rho_min > 0"].status == "verified"
    assert "the paper's Section 5 is a simulation" in next(c.detail for c in s5.values() if "at t = 0" in c.claim)
    assert sum(c.claim.endswith("(not printed)") for c in s5.values()) == 6
    assert "horizon (not in the supplied text)" in s5     # the figures are missing from the text, not the paper
    from derivation.report import report_md
    units = report_md(ctx, checks).split("## Units")[1]
    assert "| physical.J | kg cm^2 (printed 'Kg.cm') |" in units and "| physical.r | cm |" in units


def test_paper_section5_claims_follow_the_file(tmp_path):
    """paper_section5 with other numbers: the printed claims are formatted from them, none typed in code."""
    params = tmp_path / "p.toml"
    params.write_text(_text({("reference", "amplitude"): "0.5", ("reference", "omega_over_pi"): "0.25",
                             ("physical", "J"): "12.0", ("disturbance", "a_sin"): "0.3"}))
    _, checks = run_checks(params)
    claims = [c.claim for c in checks if c.equation == "Section 5"]
    assert "x_{2,d}(0) = -0.125 pi sin(0.25 pi t)" in claims
    assert "J = 12 Kg.cm" in claims
    assert "the disturbance is 'd_v = 0.3 sin(x1) x2 + 0.1 sgn(x1 x2)'" in claims
    assert not any("0.4 pi" in c for c in claims)


def test_header_units_line_names_the_file(tmp_path):
    from codegen.emit import render_tree
    from derivation.params import load_params
    params = tmp_path / "test-joint.toml"
    params.write_text(_text(OTHER))
    header = render_tree(load_params(params))["c/pam_ftc.h"]
    line = next(x for x in header.splitlines() if "Units:" in x)
    assert "test-joint.toml" in line and "paper.toml" not in header
