"""make simulate: Section 5 reproduced, Theorem 1 along the trajectories, figures and summary."""
from __future__ import annotations

import json

import matplotlib.image
import numpy as np
import pytest

from conftest import mutate_params, run_module
from simulation.metrics import CONTRACTION, REL_RUN, rate_label, theorem1_along, valve_use

FIGURES = ["fig2_angle", "fig3_velocity", "fig4_angle_error", "fig5_velocity_error", "fig6_control", "valves",
           "faults", "estimates", "robust_variants"]


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    res = run_module("simulation", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert "| linear | paper |" in res.stdout
    return out, json.loads((out / "summary.json").read_text())


def test_four_rows_both_controllers(summary, paper_params):
    _, s = summary
    T, ts = paper_params.simulation.horizon, paper_params.simulation.ts
    assert s["horizon"] == T and s["ts"] == ts and s["scenario"] == paper_params.scenario.name
    assert [(r["plant"], r["regressor"]) for r in s["runs"]] == [
        ("linear", "paper"), ("linear", "reference"), ("nonlinear", "paper"), ("nonlinear", "reference")]
    for r in s["runs"]:
        for ctl in ("continuous", "sampled"):
            m = r[ctl]
            assert m["window_s"] == [pytest.approx(T / 2, abs=ts), pytest.approx(T, abs=2 * ts)]
            assert m["completed"] and m["stopped"] is None and m["ends_in_band"]
            for key in ("rms_e1", "max_e1", "max_v", "t_enter_band", "limsup_s", "theorem1_bound_s"):
                assert np.isfinite(m[key]), key
    assert s["single_precision"] == {"samples": round(T / ts), "completed": True, "stopped": None}
    assert s["non_finite"] == []


def test_tracking_band_and_theorem_bound(summary, paper_params):
    """After the transient |e1| stays within 0.1 rad, and lim sup |s| is inside Theorem 1's bound (23).
    The valves clip in the transient (the start asks for negative voltages), where v winds up; over the
    steady window |v| stays below (reach + max|phi|)/rho_min, the largest v a command inside the valves'
    reach (u_l_max - u_l_min)/(2 c_u) needs under the file's faults."""
    _, s = summary
    a, f = paper_params.actuator, paper_params.fault
    reach = (a.u_l_max - a.u_l_min) / (2 * paper_params.physical.c_u)
    v_steady = (reach + max(abs(f.phi_min), abs(f.phi_max))) / f.rho_min
    for r in s["runs"]:
        for ctl in ("continuous", "sampled"):
            m = r[ctl]
            assert m["max_e1"] <= 0.1 and m["rms_e1"] <= 0.05, (r["plant"], r["regressor"], ctl)
            assert m["t_enter_band"] <= 5.0
            assert m["limsup_s"] <= m["theorem1_bound_s"]
            assert m["max_v_window"] < v_steady
            assert m["valve"]["limited_samples"] > 0 and m["valve"]["first_limited_s"] == 0.0
            assert m["valve"]["max_abs_u"] > reach


def test_theorem1_holds_for_corrected_regressor(summary, paper_params):
    """With the reference regressor p is constant and V2(t) <= e^{-mu1 t}[V2(0) - mu2/mu1] + mu2/mu1 is proved
    for the proof's plant, which gets u = rho v + phi unlimited: it holds along the loop whose valves never
    clip. The file's valves clip in the transient; the summary reports the check there, marked as
    outside the theorem's model."""
    import dataclasses
    from simulation.continuous import run_continuous
    wide = dataclasses.replace(paper_params, actuator=dataclasses.replace(paper_params.actuator, u_l_min=-1e6,
                                                                          u_l_max=1e6))
    run = run_continuous(wide, "linear", "reference")
    assert valve_use(wide, run)["limited_samples"] == 0
    th = theorem1_along(wide, run, "reference")["corrected"]
    assert th["holds"] and th["max_excess"] <= 0 and th["V2_final"] <= th["bound_final"]
    out, s = summary
    paper = next(r for r in s["runs"] if r["plant"] == "linear" and r["regressor"] == "paper")
    assert {"corrected", "as_printed"} <= set(paper["continuous"]["theorem1"])   # reported, not asserted
    assert "valves at a limit: the proof's plant gets u = rho v + phi unlimited" in (out / "summary.md").read_text()


def test_theorem_check_can_fail(paper_params):
    """The check is not vacuous: a trajectory whose V2 does not decay is flagged."""
    t = np.linspace(0, 5, 501)
    run = {"t": t, "s": np.full_like(t, 3.0), "p_hat": np.zeros((501, 3)), "g_hat": np.zeros((501, 4))}
    assert not theorem1_along(paper_params, run, "reference")["corrected"]["holds"]


def test_single_precision_within_tolerance(summary, paper_params):
    """Within the tolerances derived from the run (metrics.single_vs_double), and within the old fixed
    1e-3 rad / 1e-4 too; the tolerances scale with the run: REL_RUN times max|x1|, which is x1(0) here."""
    _, s = summary
    d = s["single_vs_double"]
    assert d["within_tolerance"] and d["completed"] and d["x1_run"] <= 1e-3 and max(d["after"].values()) <= 1e-4
    assert d["tolerance"]["x1_run"] == pytest.approx(REL_RUN * abs(paper_params.initial.x1))
    assert d["tolerance"]["after"]["x1"] == pytest.approx(REL_RUN / CONTRACTION * abs(paper_params.initial.x1))
    assert all(d["after"][k] <= d["tolerance"]["after"][k] for k in d["after"])
    assert "within." in (summary[0] / "summary.md").read_text()


def test_figures_are_valid(summary):
    out, s = summary
    assert sorted(s["figures"]) == sorted(f"figures/{n}.{e}" for n in FIGURES for e in ("png", "svg"))
    for name in FIGURES:
        png = out / "figures" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        img = matplotlib.image.imread(png)
        assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 400
        assert img[..., :3].std() > 0.05          # not a blank canvas
        svg = (out / "figures" / f"{name}.svg").read_text()
        assert "<svg" in svg and "time t [s]" in svg
    md = (out / "summary.md").read_text()
    assert md.count("\n| linear |") == 2 and md.count("\n| nonlinear |") == 2


def test_labels_follow_the_run(summary, paper_params):
    """Titles name the file's scenario and rate; Figure 6 zooms on the chattering window the run found."""
    out, s = summary
    rate = rate_label(paper_params.simulation.ts)
    for name in FIGURES:
        svg = (out / "figures" / f"{name}.svg").read_text()
        assert paper_params.scenario.name in svg and rate in svg, name
    lin = next(r for r in s["runs"] if (r["plant"], r["regressor"]) == ("linear", paper_params.controller.regressor))
    ch = lin["sampled"]["chattering"]
    fig6 = (out / "figures" / "fig6_control.svg").read_text()
    md = (out / "summary.md").read_text()
    assert f"generated C at {rate}" in md
    if ch["alternations"]:
        window = f"[{ch['from_s']:.3g}, {ch['until_s']:.3g}] s"
        assert f"{ch['alternations']} alternating samples in {window}: the {rate} loop" in fig6
        assert f"{ch['alternations']} samples in [{ch['from_s']:.3f}, {ch['until_s']:.3f}] s" in md
    else:
        assert "no chattering found" in fig6 and "No chattering" in md
    valves = (out / "figures" / "valves.svg").read_text()
    lo, hi = paper_params.actuator.u_l_min, paper_params.actuator.u_l_max
    assert f"limited to [{lo:g}, {hi:g}] V" in valves and f"[{lo:g}, {hi:g}] V" in md


def test_chattering_label_of_a_loop_that_chatters(tmp_path, paper_params):
    """The paper's loop without valve limits chatters at the file's rate: Figure 6 zooms on that window."""
    import dataclasses
    from simulation.continuous import run_continuous
    from simulation.figures import section5_figures
    from simulation.metrics import chattering
    from simulation.sil import run_sil
    wide = dataclasses.replace(paper_params, actuator=dataclasses.replace(paper_params.actuator, u_l_min=-1e6,
                                                                          u_l_max=1e6))
    horizon = paper_params.simulation.horizon / 40    # the transient, where that loop chatters
    samp, cont = run_sil(wide, horizon=horizon), run_continuous(wide, horizon=horizon)
    ch = chattering(samp)
    assert ch["alternations"] > 0
    section5_figures(wide, samp, cont, tmp_path, "linear plant, paper regressor", horizon=horizon)
    fig6 = (tmp_path / "fig6_control.svg").read_text()
    assert f"{ch['alternations']} alternating samples in [{ch['from_s']:.3g}, {ch['until_s']:.3g}] s" in fig6


def test_bad_params_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(mutate_params("simulation", "ts", "-1.0"))
    res = run_module("simulation", "--params", str(bad), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "simulation.ts" in res.stderr and not (tmp_path / "o").exists()


def test_sampled_variant_chatters_nowhere(summary):
    """Across ts/4 .. 10 ts the sampled robust term never chatters, tracks as well as the paper's
    (RMS e1 over [T/2, T] within 1 %), and where the paper's term chatters, the condition predicts it."""
    _, s = summary
    rows = {(r["rate_factor"], r["robust"]): r for r in s["rate_sweep"]}
    assert sorted({f for f, _ in rows}) == [0.25, 0.5, 1.0, 10.0]
    for f in (0.25, 0.5, 1.0, 10.0):
        paper, sampled = rows[(f, "paper")], rows[(f, "sampled")]
        assert sampled["chattering"]["alternations"] == 0 and sampled["stopped"] is None
        assert abs(sampled["rms_e1"] - paper["rms_e1"]) <= 0.01 * paper["rms_e1"]
        ch, pred = paper["chattering"], paper["predicted"]
        if ch["alternations"]:
            assert pred["samples"] >= ch["alternations"]
            assert pred["from_s"] <= ch["from_s"] and ch["until_s"] <= pred["until_s"] + 2 * paper["ts"]


def test_sampled_term_ends_the_chattering_of_the_unlimited_loop(paper_params):
    """The paper's loop without valve limits (whose valves never clip): across ts/4 .. 10 ts the paper's
    term chatters in the transient where the condition predicts, the sampled term nowhere."""
    import dataclasses
    from simulation.sweep import rate_sweep
    wide = dataclasses.replace(paper_params, actuator=dataclasses.replace(paper_params.actuator, u_l_min=-1e6,
                                                                          u_l_max=1e6))
    rows, _ = rate_sweep(wide, paper_params.simulation.horizon / 40, log=lambda *a: None)
    chattered = 0
    for r in rows:
        ch, pred = r["chattering"], r["predicted"]
        if r["robust"] == "sampled":
            assert ch["alternations"] == 0 and r["stopped"] is None
        elif ch["alternations"]:
            chattered += 1
            assert pred["samples"] >= ch["alternations"] and pred["from_s"] <= ch["from_s"]
    assert chattered >= 3
