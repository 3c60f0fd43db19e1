"""make simulate for files other than the paper's: labels, short horizons, divergence, refusals.

Every case runs a variant of params/paper.toml written to a temporary folder, with a short horizon
so that each real process takes a few seconds.
"""
from __future__ import annotations

import json
import math
import re
import shutil

import numpy as np
import pytest

from conftest import ROOT, mutate_many, mutate_params, run_module, without_plausibility
from derivation.params import load_params
from simulation.__main__ import json_safe
from simulation.continuous import run_continuous
from simulation.figures import NAMES as FIG_NAMES, section5_figures
from simulation.sweep import FIGURE as SWEEP_FIGURE

NAMES = (*FIG_NAMES, SWEEP_FIGURE)   # Figures 2-6, faults, estimates, and the robust-term comparison
from simulation.metrics import CONTRACTION, REL_RUN, rate_label, single_vs_double, summarize
from simulation.sil import run_sil

# valves far beyond every voltage of a run: the paper's own model, whose loop can chatter and diverge
WIDE_VALVES = [("actuator", "u_l_min", "-1e12"), ("actuator", "u_l_max", "1e12")]
SECTION5_LABELS = [r"\b1 ?kHz\b", r"\b1000 Hz\b", r"Section 5", r"(?<![\d.])0\.3 s\b", r"(?<![\d.])20 s\b"]


def _file(folder, name: str, changes: list[tuple[str, str, str]]):
    path = folder / f"{name}.toml"
    path.write_text(mutate_many([("scenario", "paper_section5", "false"), *changes]))
    return path


def _texts(out) -> dict[str, str]:
    files = [out / "summary.md", out / "summary.json", *sorted((out / "figures").glob("*.svg"))]
    return {p.name: p.read_text() for p in files}


def _one_line_refusal(res, must: str) -> None:
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "Traceback" not in res.stderr, res.stderr[-800:]
    assert must in lines[0] and len(lines[0]) <= 400, lines[0]


def test_rate_label():
    assert [rate_label(ts) for ts in (0.002, 0.001, 0.0004, 10.0, 0.003, 1e-7)] == [
        "500 Hz", "1 kHz", "2.5 kHz", "0.1 Hz", "333.3 Hz", "10 MHz"]


@pytest.fixture(scope="module")
def calm(tmp_path_factory):
    """A 500 Hz file whose loop starts on the reference (no chattering), run with the default --out."""
    folder = tmp_path_factory.mktemp("calm")
    f = _file(folder, "test-sim-calm500", [("simulation", "ts", "0.002"), ("simulation", "horizon", "1.0"),
                                           ("initial", "x1", "1.0"), ("scenario", "name", '"Calm test joint"')])
    out = ROOT / "build" / "test-sim-calm500"
    shutil.rmtree(out, ignore_errors=True)
    res = run_module("simulation", "--params", str(f))
    yield res, out
    shutil.rmtree(out, ignore_errors=True)


def test_calm_500hz_labels(calm):
    res, out = calm
    assert res.returncode == 0, res.stderr[-2000:]
    texts = _texts(out)
    assert len(texts) == 2 + len(NAMES)
    for name, text in texts.items():
        hits = [pat for pat in SECTION5_LABELS if re.search(pat, text)]
        assert not hits, (name, hits)
        if name.endswith(".svg"):
            assert "500 Hz" in text and "Calm test joint" in text and ", 1 s" in text, name
    md = texts["summary.md"]
    assert "generated C at 500 Hz" in md and "horizon 1 s" in md
    s = json.loads(texts["summary.json"])
    assert s["rate"] == "500 Hz" and s["horizon"] == 1.0 and s["ts"] == 0.002
    assert all(r["sampled"]["chattering"]["alternations"] == 0 for r in s["runs"])
    assert "No chattering:" in md and "Chattering of the sampled loop" not in md and "chattering transient" not in md
    fig6 = texts["fig6_control.svg"]
    assert "no chattering found" in fig6 and "alternating samples in" not in fig6


def test_short_horizon_500hz_chatters(tmp_path):
    """--horizon 0.5 on a 500 Hz file: completes, figures present; the labels take the run's horizon
    (not the file's) and Figure 6 names the chattering window the run found."""
    f = _file(tmp_path, "chatter500", [("simulation", "ts", "0.002"), ("simulation", "horizon", "12.0"),
                                       ("scenario", "name", '"Chattering test joint"'), *WIDE_VALVES])
    out = tmp_path / "out"
    res = run_module("simulation", "--params", str(f), "--out", str(out), "--horizon", "0.5")
    assert res.returncode == 0, res.stderr[-2000:]
    expected = sorted(f"{n}.{e}" for n in NAMES for e in ("png", "svg"))
    assert sorted(p.name for p in (out / "figures").iterdir()) == expected
    # no temp left; sil-cache: the compiled controller, kept inside an explicit --out
    assert sorted(p.name for p in out.iterdir()) == ["figures", "sil-cache", "summary.json", "summary.md"]
    s = json.loads((out / "summary.json").read_text())
    assert s["horizon"] == 0.5 and s["runs"][0]["sampled"]["samples"] == 250
    ch = s["runs"][0]["sampled"]["chattering"]
    assert ch["alternations"] > 0
    fig6 = (out / "figures" / "fig6_control.svg").read_text()
    window = f"[{ch['from_s']:.3g}, {ch['until_s']:.3g}] s"
    assert f"{ch['alternations']} alternating samples in {window}: the 500 Hz loop" in fig6
    assert ", 0.5 s" in fig6 and ", 12 s" not in fig6
    md = (out / "summary.md").read_text()
    assert f"linear/paper: {ch['alternations']} samples in [{ch['from_s']:.3f}" in md and "1 kHz" not in md
    d = s["single_vs_double"]    # the run ends before the difference settles: only the run bound is checked
    assert d["after"] is None and d["settled_s"] > 0.5 and "only that bound is checked" in md


@pytest.fixture(scope="module")
def diverging(tmp_path_factory):
    folder = tmp_path_factory.mktemp("div")
    f = _file(folder, "diverging", [("simulation", "horizon", "0.3"), ("reference", "amplitude", "2.4"),
                                    ("reference", "omega_over_pi", "3.0"), ("scenario", "name", '"Too fast"'),
                                    *WIDE_VALVES])
    return f, folder


def test_divergence_is_a_finding(diverging):
    f, folder = diverging
    out = folder / "out"
    res = run_module("simulation", "--params", str(f), "--out", str(out))
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr[-2000:]
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    s = json.loads(text)
    # the nonlinear plant diverges to overflow; the linear one, behind valves limited to +-1e12 V, runs away
    # to angles far beyond the reference instead
    for r in s["runs"]:
        for k in ("continuous", "sampled"):
            st, m = r[k]["stopped"], r[k]
            if r["plant"] == "nonlinear":
                assert st is not None and 0 < st["t"] < 0.3, (r["plant"], k, st)
            assert st is not None or (not m["ends_in_band"] and m["max_e1"] > 100), (r["plant"], k, m["max_e1"])
    stops = [r[k]["stopped"] for r in s["runs"] for k in ("continuous", "sampled") if r[k]["stopped"]]
    assert {st["reason"] for st in stops} <= {"pam_ftc_step returned PAM_FTC_ERR_RANGE", "plant state not finite",
                                              "closed-loop state not finite (RK4 of the continuous law)",
                                              "control law output v, s not finite (RK4 of the continuous law)"}
    non = next(r for r in s["runs"] if r["plant"] == "nonlinear")["sampled"]
    assert not non["completed"] and non["samples"] == round(non["stopped"]["t"] / 0.001)
    md = (out / "summary.md").read_text()
    assert "Closed loops that diverged and stopped before the horizon" in md
    assert f"nonlinear/paper sampled stopped at t = {non['stopped']['t']:.4g} s ({non['stopped']['reason']})" in md
    assert "Too fast" in (out / "figures" / "fig2_angle.svg").read_text()


def test_strict_refuses_an_implausible_file_before_running(diverging):
    """The diverging file's reference is too fast for its gains: --strict stops at the plausibility block."""
    f, folder = diverging
    out = folder / "strict"
    res = run_module("simulation", "--params", str(f), "--out", str(out), "--strict")
    assert res.returncode == 3 and "plausibility warning(s) (" in res.stderr, res.stderr[-1000:]
    assert "reference_bandwidth" in res.stderr and "nothing written" in res.stderr and not out.exists()
    assert len(without_plausibility(res.stderr).strip().splitlines()) == 1


def test_strict_exits_3_on_a_finding(tmp_path):
    """A plausible file (the shipped SI joint) whose run ends outside a tight band: the findings are
    written all the same, then exit 3."""
    out = tmp_path / "strict"
    res = run_module("simulation", "--params", str(ROOT / "params" / "festo-dmsp20-elbow.toml"), "--out", str(out),
                     "--strict", "--horizon", "0.2", "--no-sweep", "--band", "1e-9")
    assert res.returncode == 3 and "--strict" in res.stderr and "outside" in res.stderr, res.stderr[-1000:]
    assert "plausibility" not in res.stderr
    assert (out / "summary.json").is_file()


def test_one_sample_and_truncated_runs(tmp_path, paper_params):
    """A run of a single sample is summarized and drawn; a diverged run is truncated where it stopped."""
    ts = paper_params.simulation.ts
    samp = run_sil(paper_params, "double", horizon=ts)
    cont = run_continuous(paper_params, horizon=ts)
    assert len(samp["t"]) == 1 and samp["stopped"] is None and len(cont["t"]) == 11
    m = summarize(paper_params, samp, "paper")
    assert m["samples"] == 1 and m["window_s"] == [0.0, 0.0] and m["chattering"]["alternations"] == 0
    figs = section5_figures(paper_params, samp, cont, tmp_path / "fig", "one sample", horizon=ts)
    assert sorted(p.name for p in figs) == sorted(f"{n}.{e}" for n in FIG_NAMES for e in ("png", "svg"))
    empty = {k: v[:0] for k, v in samp.items() if k not in ("x_final", "stopped")}
    empty["stopped"] = {"t": 0.0, "reason": "pam_ftc_step returned PAM_FTC_ERR_RANGE"}
    e = summarize(paper_params, empty, "paper")
    assert e["samples"] == 0 and e["rms_e1"] is None and not e["completed"]
    section5_figures(paper_params, empty, cont, tmp_path / "fig0", "no sample", horizon=ts)


def test_run_sil_stops_instead_of_raising(paper_params, diverging):
    params = load_params(diverging[0])
    run = run_sil(params, "double", "nonlinear", horizon=0.3)
    st = run["stopped"]
    assert st is not None and st["reason"].startswith(("pam_ftc_step returned", "plant state not finite"))
    assert len(run["t"]) == round(st["t"] / params.simulation.ts) and np.isfinite(run["x1"]).all()
    cont = run_continuous(params, "nonlinear", horizon=0.3)
    assert cont["stopped"] is not None and np.isfinite(cont["x1"]).all() and cont["t"][-1] < cont["stopped"]["t"]


def _fake(t, x1, **extra):
    n = len(t)
    return {"t": t, "x1": x1, "x2": np.gradient(x1, t), "v": 5 * np.cos(t), "p_hat": np.ones((n, 3)),
            "g_hat": np.ones((n, 4)), "stopped": None, **extra}


def test_single_tolerance_follows_the_run_scale(paper_params):
    """Scaling the run scales the tolerances; a difference beyond them is flagged."""
    t = np.arange(0, 5, paper_params.simulation.ts)
    for scale in (0.1, 1.0, 7.0):
        double = _fake(t, scale * np.cos(t))
        single = _fake(t, scale * np.cos(t) + 0.5 * REL_RUN * scale)
        d = single_vs_double(paper_params, single, double)
        assert d["tolerance"]["x1_run"] == pytest.approx(REL_RUN * scale)
        assert d["tolerance"]["after"]["v"] == pytest.approx(REL_RUN / CONTRACTION * 5)
        assert d["x1_run"] == pytest.approx(0.5 * REL_RUN * scale)
        assert not d["within_tolerance"]                        # within the run bound, not the "after" one
        single["x1"] = double["x1"] + 0.05 * REL_RUN / CONTRACTION * scale
        assert single_vs_double(paper_params, single, double)["within_tolerance"]


def test_json_safe_replaces_non_finite():
    notes: list[str] = []
    out = json_safe({"a": [1.0, math.inf], "b": {"c": math.nan}, "d": None}, notes=notes)
    assert out == {"a": [1.0, None], "b": {"c": None}, "d": None} and len(notes) == 2
    json.dumps(out, allow_nan=False)


def test_publishing_keeps_old_figures_on_failure(tmp_path):
    """simulate's set (figures/, summary.json, summary.md) is published all-or-nothing."""
    from derivation.publish import publishing
    dest = tmp_path / "figures"
    dest.mkdir()
    (dest / "old.png").write_text("old")
    with pytest.raises(RuntimeError):
        with publishing(tmp_path, ["figures"], "t", files=["summary.md"]) as stage:
            (stage["figures"] / "new.png").write_text("new")
            stage["summary.md"].write_text("new")
            raise RuntimeError("figure failed")
    assert [p.name for p in dest.iterdir()] == ["old.png"] and sorted(p.name for p in tmp_path.iterdir()) == ["figures"]
    with publishing(tmp_path, ["figures"], "t", files=["summary.md"]) as stage:
        (stage["figures"] / "new.png").write_text("new")
        stage["summary.md"].write_text("new")
    assert [p.name for p in dest.iterdir()] == ["new.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figures", "summary.md"]


def test_out_is_a_file(tmp_path):
    taken = tmp_path / "taken"
    taken.write_text("keep me\n")
    res = run_module("simulation", "--out", str(taken), "--horizon", "0.01")
    _one_line_refusal(res, "is a file")
    assert taken.read_text() == "keep me\n" and [p.name for p in tmp_path.iterdir()] == ["taken"]


def test_invalid_file_default_out_nothing_written(tmp_path):
    f = tmp_path / "test-sim-invalid.toml"
    f.write_text(mutate_params("gains", "gamma0", "-1.0"))
    res = run_module("simulation", "--params", str(f))
    _one_line_refusal(res, "gains.gamma0")
    assert not (ROOT / "build" / "test-sim-invalid").exists()


@pytest.mark.parametrize("args,must", [
    (["--horizon", "0.0001"], "--horizon = 0.0001: must be a number >= simulation.ts"),
    (["--horizon", "nan"], "--horizon = nan"),
    (["--horizon", "1e9"], "samples exceeds"),
    (["--substeps", "0"], "--substeps = 0: must be an integer in [1, 1000]"),
    (["--substeps", "1001"], "--substeps = 1001"),
    (["--band", "0"], "--band = 0.0: must be a finite number > 0"),
    (["--band", "inf"], "--band = inf"),
])
def test_bad_options_exit_2(tmp_path, capsys, args, must):
    from simulation.__main__ import main
    out = tmp_path / "o"
    assert main(["--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and must in err[0], err
    assert not out.exists()


def test_help_documents_exit_statuses():
    res = run_module("simulation", "--help")
    assert res.returncode == 0
    for text in ("exit status", "130", "--strict", "  3 ", "  2 ", "  1 ", "  0 "):
        assert text in res.stdout, text
