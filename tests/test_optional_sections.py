"""A params file without [actuator] (no valve range) and without [campaign], through every tool.

The file is params/paper.toml's text with both sections deleted and a short horizon. Without
[actuator] the valves limit nothing: the derivation says so instead of checking limits, the generated
valve macros are the precision's largest finite magnitude, and the loops record no valve-limited
sample. Without [campaign] only the campaign refuses (one line, exit 2, nothing written); bench skips
its campaign section and runs the rest.
"""
from __future__ import annotations

import json
import os
import re
import shutil

import numpy as np
import pytest

from conftest import PAPER, ROOT, mutate_params, run_module
from codegen.loader import CController
from derivation.params import load_params

STEM = f"test-optional-sections-{os.getpid()}"   # bench writes build/<stem>/ (one per test worker, removed)
NO_RANGE = "no valve range declared ([actuator] absent)"
BUILDS = {"c": np.float64, "c_f32": np.float32}


def without_sections(text: str, names: set[str]) -> str:
    """The params text with the [name] tables of ``names`` removed (each up to the next table)."""
    out, skip = [], False
    for line in text.splitlines(keepends=True):
        m = re.match(r"^\[([a-z_]+)\]", line)
        if m:
            skip = m.group(1) in names
        if not skip:
            out.append(line)
    return "".join(out)


@pytest.fixture(scope="module")
def params_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("optional") / f"{STEM}.toml"
    path.write_text(without_sections(mutate_params("simulation", "horizon", "0.3"), {"actuator", "campaign"}))
    yield path
    shutil.rmtree(ROOT / "build" / STEM, ignore_errors=True)


def test_loaded_as_no_range_and_no_campaign(params_file):
    p = load_params(params_file)
    assert p.campaign is None and p.actuator.u_l_min == -np.inf and p.actuator.u_l_max == np.inf
    assert not p.actuator.saturate
    assert "[actuator]" not in params_file.read_text() and "[campaign]" not in params_file.read_text()


def test_derivation_says_no_valve_range(params_file, tmp_path):
    res = run_module("derivation", "--quiet", "--params", str(params_file), "--out", str(tmp_path))
    assert res.returncode == 0 and "could not be evaluated" not in res.stderr, res.stderr[-2000:]
    md = (tmp_path / "report.md").read_text()
    doc = json.loads((tmp_path / "report.json").read_text(),
                     parse_constant=lambda c: pytest.fail(f"report.json holds {c}"))
    assert NO_RANGE in md and "so the valve limits are not checked" in md
    for inf in (r"\binf V\b", r"margin inf", r"\[-inf, inf\]", r"\\leq inf", r"= inf\\"):
        assert not re.search(inf, md), f"inf arithmetic in the report: {inf}"
    actuator = {c["id"]: c for c in doc["checks"] if c["equation"] == "Actuator"}
    for i in range(4):       # linear range, start, reach, clamp: none checked, each says what a range must give
        c = actuator[f"actuator_feasibility:{i}"]
        assert c["status"] == "assumption" and NO_RANGE in c["detail"] and c["holds_for"].startswith("a valve range")
    fv = doc["values"]["feasibility"]
    assert fv["u_max"] is None and fv["reach"] is None and set(fv["margins"].values()) == {None}
    assert fv["u_ff_max"] == pytest.approx(0.605, abs=0.001)


@pytest.fixture(scope="module")
def controllers(params_file, tmp_path_factory):
    from codegen.emit import render_tree
    root = tmp_path_factory.mktemp("c")
    for rel, text in render_tree(load_params(params_file)).items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    lib = tmp_path_factory.mktemp("lib")
    return {b: (CController(root / b, build_dir=lib), (root / b / "pam_ftc.h").read_text()) for b in BUILDS}


@pytest.mark.parametrize("build", BUILDS)
def test_valve_macros_are_the_largest_finite(controllers, build):
    _, header = controllers[build]
    big = float(np.finfo(BUILDS[build]).max)
    for macro, sign in (("PAM_FTC_U_L_MIN", -1.0), ("PAM_FTC_U_L_MAX", 1.0)):
        line = next(x for x in header.splitlines() if x.startswith(f"#define {macro} "))
        literal = line.split()[2].strip("()").rstrip("f")
        assert BUILDS[build](literal) == sign * big, line       # the C literal rounds to -MAX / MAX
        assert NO_RANGE in line, line


@pytest.mark.parametrize("build", BUILDS)
def test_valve_voltages_do_not_clip(controllers, build):
    """u0 +- c_u v for large finite v, rounded once per operation in the build's precision: unlimited."""
    ctl, _ = controllers[build]
    dt = BUILDS[build]
    ph = load_params(PAPER).physical
    for v in (1e6, -1e6, 1e30, -1e30, float(np.finfo(dt).max) / 4):
        rc, u_l1, u_l2 = ctl.valve_voltages(v)
        c_u_v = dt(ph.c_u) * dt(v)
        assert rc == 0 and (u_l1, u_l2) == (float(dt(ph.u0) + c_u_v), float(dt(ph.u0) - c_u_v)), v


def test_sil_records_no_valve_limit(params_file, tmp_path, capsys):
    from simulation.__main__ import main
    out = tmp_path / "sim"
    assert main(["--params", str(params_file), "--out", str(out), "--no-sweep"]) == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    valves = [r[k]["valve"] for r in summary["runs"] for k in ("continuous", "sampled")]
    assert valves and all(v["range_v"] is None and v["limited_samples"] == 0 for v in valves)
    assert max(v["max_abs_u"] for v in valves) > 2.0      # far beyond the paper's 0-2 V valves: nothing limited
    assert not summary["non_finite"]
    md = (out / "summary.md").read_text()
    assert f"{NO_RANGE}, so no sample is limited" in md and "samples with a valve at a limit" not in md
    assert "limited to [" not in (out / "figures" / "valves.svg").read_text()


def test_campaign_refuses_in_one_line(params_file, tmp_path, capsys):
    from simulation.campaign_cli import run
    out = tmp_path / "campaign"
    assert run(["--params", str(params_file), "--out", str(out), "--scenarios", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("python -m simulation.campaign: error: "), err
    assert "[campaign] = (missing)" in err[0] and "nothing written" in err[0] and "Traceback" not in err[0]
    assert not out.exists()


def test_bench_skips_only_the_campaign(params_file, tmp_path, capsys):
    from bench.__main__ import cli
    out = tmp_path / "bench.json"
    assert cli(["--params", str(params_file), "--sections", "campaign", "--out", str(out)]) == 0
    said = [x for x in capsys.readouterr().out.splitlines() if "[campaign]" in x]
    assert said == [f"Campaign at scale: skipped: {STEM}.toml has no [campaign] section"], said
    result = json.loads(out.read_text())
    assert result["campaign"] is None and "[campaign]" in result["campaign_skipped"]
