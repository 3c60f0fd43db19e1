"""The sampled loop: its checks hold for both shipped params files, the numbers of the
paper's file, and the condition's prediction of the chattering window along a SIL run."""
from __future__ import annotations

import json
import math

import pytest
import sympy as sp

from conftest import PAPER, ROOT, mutate_params, run_checks

FESTO = ROOT / "params" / "festo-dmsp20-elbow.toml"
LABELS = ("Sampled loop", "Lemma 1 (eps_s)", "Theorem 1 (continuous-time law with width eps_s)")
ASSUMPTIONS = 2    # p_hat's e2 feedback and the slope at s = 0 (sech^2 <= 1)
COUNT = 20         # 15 of the sampled step's design, the input gain (2), the thresholds, one sample in V2, the noise gain
# findings about the file's numbers, not about the derivation: (5)'s omega2 understates (1)-(4)'s input gain
# (c1 > 0), and the paper's width eps_v lets the x2-noise gain exceed 1/(2 ts b)
FINDINGS = {"paper": {"sampled_input_gain:1", "sampled_noise_gain:0"}, "festo": {"sampled_input_gain:1"}}


def _run(path):
    ctx, checks = run_checks(path)
    return ctx, [c for c in checks if c.equation in LABELS]


@pytest.fixture(scope="module")
def paper():
    return _run(PAPER)


@pytest.fixture(scope="module")
def festo():
    return _run(FESTO)


def test_checks_exist_and_hold_for_the_paper(paper):
    _, checks = paper
    assert {c.equation for c in checks} == set(LABELS)
    assert len(checks) == COUNT
    assert sum(c.status == "assumption" for c in checks) == ASSUMPTIONS
    assert {c.id for c in checks if c.status == "erratum"} == FINDINGS["paper"]


def test_checks_hold_for_the_festo_file(festo):
    _, checks = festo
    assert len(checks) == COUNT
    # its 500 Hz gains give ts b gamma0 = 0.47 <= 1/2: the sampled variant's condition holds
    assert {c.id for c in checks if c.status == "erratum"} == FINDINGS["festo"]
    assert sum(c.status == "assumption" for c in checks) == ASSUMPTIONS


def test_condition_fails_with_a_too_large_gamma0(tmp_path):
    """gamma0 = 6 at 500 Hz: ts b gamma0 = 0.79 > 1/2, a finding about the file with the largest ts and gamma0."""
    f = tmp_path / "fast.toml"
    f.write_text(FESTO.read_text().replace("gamma0   = 3.5", "gamma0   = 6.0"))
    _, checks = _run(f)
    errata = [c for c in checks if c.status == "erratum" and c.id not in FINDINGS["festo"]]
    assert [c.claim for c in errata] == ["Festo DMSP-20 elbow: the sampled variant's condition ts b gamma0 <= 1/2 holds"]
    assert "0.80474" in errata[0].detail and "0.00124264" in errata[0].corrected


def test_checks_quote_the_files_numbers(paper, festo):
    for (_, checks), needle in ((paper, "g_crit = 5.54164"), (festo, "g_crit = 0.889475")):
        assert any(needle in c.detail for c in checks), needle
    text = " ".join(c.claim + c.detail + c.paper + c.derived + c.corrected for c in festo[1])
    for paper_only in ("Section 5", "not printed", "kg cm", "0.4 pi", "ts = 0.001 s", "5.54164"):
        assert paper_only not in text, paper_only


def test_paper_numbers(paper):
    from derivation.sampled import sampled_loop_values, ts_max_of
    ctx, _ = paper
    sl = sampled_loop_values(ctx.params, ctx.values)
    ph = ctx.params.physical
    # b = rho_bar (omega2 + 2 r c0 c_u c1 delta^2/J) at the reachable angle min(eps0, 1 - eps0) l0/r = 1 rad
    delta = ph.r * min(ph.eps0, 1 - ph.eps0) * ph.l0 / ph.r / ph.l0
    b = ctx.values.omega2 + 2 * ph.r * ph.c0 * ph.c_u * ph.c1 * delta**2 / ph.J
    assert sl.rho_bar == 1.0 and sl.b == pytest.approx(b, rel=1e-12) and sl.b == pytest.approx(3.1536, rel=1e-12)
    assert sl.b > ctx.values.omega2
    expected = math.sqrt(0.1 * (1 / (0.001 * b) - 10))
    assert sl.g_crit == pytest.approx(expected, rel=1e-12) and sl.g_crit == pytest.approx(5.54, abs=0.005)
    assert sl.g_crit_sustained == pytest.approx(math.sqrt(0.1 * (2 / (0.001 * b) - 10)), rel=1e-12)
    assert sl.ts_b_gamma0 == pytest.approx(0.031536) and sl.sampled_condition_holds
    assert ts_max_of(sl.b, 10.0, 0.1, sl.g_crit) == pytest.approx(0.001, rel=1e-12)
    assert sl.g_cap < sl.g_crit_sampled   # the cap is reached before the sampled variant's limit
    for reg, b in sl.bounds.items():
        assert b["mu2_sampled"] - b["mu2"] == pytest.approx(float(sp.LambertW(sp.exp(-1))) * ctx.params.controller.eps_w, rel=1e-12), reg
        assert b["s_bound_sampled"] > b["s_bound"]


def test_derived_forms():
    from derivation import symbols as S
    from derivation.control_law import TS
    from derivation.sampled import (B_GAIN, G_W, K_SLOPE, eq8_9_error_dynamics, g_crit,
                                    leading_fast_eigenvalue, robust_slope)
    dyn = eq8_9_error_dynamics()
    assert dyn.A == sp.Matrix([[-S.lambda_s, 1], [S.omega1 - S.lambda_s**2, S.lambda_s]])
    assert dyn.B == sp.Matrix([0, S.rho * S.omega2])
    assert sp.simplify(leading_fast_eigenvalue() - (1 - TS * S.rho * S.omega2 * K_SLOPE)) == 0
    assert sp.simplify(robust_slope() - (S.gamma0 + G_W**2 / S.eps_v)) == 0
    assert sp.simplify(g_crit()**2 - S.eps_v * (1 / (TS * B_GAIN) - S.gamma0)) == 0


def test_a_file_beyond_the_condition_reports_nulls(tmp_path):
    """ts b gamma0 > 1: no g satisfies the condition; the check says so and report.json holds nulls."""
    from derivation.report import values_dict
    path = tmp_path / "fast-gain.toml"
    path.write_text(mutate_params("gains", "gamma0", "400.0"))
    ctx, checks = _run(path)
    row = next(c for c in checks if "keeps one sample contractive" in c.claim)
    assert row.status == "erratum" and "> 1" in row.detail
    sl = values_dict(ctx)["sampled_loop"]
    assert sl["g_crit"] is None and sl["g_crit_sampled"] is None and sl["at_g"] == []
    assert "g_crit" in sl["null_reasons"]
    json.dumps(sl, allow_nan=False)


def test_report_json_holds_the_sampled_loop(paper):
    from derivation.report import report_md, values_dict
    ctx, _ = paper
    sl = values_dict(ctx)["sampled_loop"]
    json.dumps(sl, allow_nan=False)
    assert set(sl["bounds"]) == {"paper", "reference"} and [r["g_over_g_crit"] for r in sl["at_g"]] == [1, 10]
    md = report_md(ctx, [])
    assert "## Sampled loop (firmware step at ts)" in md and "`sampled_loop`" in md and "| `g_crit` | 5.54164 |" in md


def _wide(params):
    """The paper's loop with its valve limits far away (the paper's model (7)): it chatters at 1 kHz."""
    import dataclasses
    return dataclasses.replace(params, actuator=dataclasses.replace(params.actuator, u_l_min=-1e6, u_l_max=1e6))


@pytest.fixture(scope="module")
def paper_run():
    from derivation.params import load_params
    from simulation.sil import run_sil
    params = load_params(PAPER)
    return params, run_sil(params, "double", "linear", horizon=1.0)


@pytest.fixture(scope="module")
def wide_run():
    from derivation.params import load_params
    from simulation.sil import run_sil
    params = _wide(load_params(PAPER))
    return params, run_sil(params, "double", "linear", horizon=1.0)


def test_with_its_valves_the_paper_loop_neither_chatters_nor_is_predicted_to(paper_run):
    """The file's valves clip in the transient (a(u) = 0: v does not reach the plant), so no sample flips s:
    no chattering is observed and neither threshold's window opens."""
    from simulation.metrics import chattering
    from simulation.sampled_condition import predicted_chattering
    params, run = paper_run
    pred, seen = predicted_chattering(params, run), chattering(run)
    assert seen["alternations"] == 0 and pred["valves"]
    assert pred["samples"] == 0 and pred["sustained"]["samples"] == 0


def test_sustained_threshold_predicts_the_chattering_more_tightly(wide_run):
    """On the paper's 1 kHz loop without valve limits: both windows overlap the observed chattering, and the
    k > 2 window predicts it more tightly than the k > 1 window. Metric: both contain the observed window, or
    the k > 2 window's endpoint distance |from_pred - from_obs| + |until_pred - until_obs| is smaller.
    Measured: observed 0.024-0.24 s, k > 1 0.004-0.269 s, k > 2 0.005-0.239 s."""
    from simulation.metrics import chattering
    from simulation.sampled_condition import predicted_chattering, window_distance
    params, run = wide_run
    pred, seen = predicted_chattering(params, run), chattering(run)
    flip, sustained = pred, pred["sustained"]
    assert seen["alternations"] > 0 and flip["samples"] > sustained["samples"] > 0
    for w in (flip, sustained):
        assert w["from_s"] <= seen["until_s"] and seen["from_s"] <= w["until_s"]
    contains = all(w["from_s"] <= seen["from_s"] and seen["until_s"] <= w["until_s"] for w in (flip, sustained))
    d1, d2 = window_distance(flip, seen), window_distance(sustained, seen)
    assert contains or d2 < d1, (d1, d2)
    assert d2 < d1
    assert pred["max_gain"] > 100 and pred["width"] == "eps_v"


def test_sampled_width_caps_the_gain_along_the_same_trajectory(wide_run):
    """With eps_s the formula gives ts rho omega2 (gamma0 + g^2/eps_s) < ts b gamma0 + 1/2 below the cap."""
    import dataclasses
    from derivation.sampled import sampled_loop_values
    from derivation.scenario import scenario_values
    from simulation.sampled_condition import predicted_chattering
    params, run = wide_run
    sampled = dataclasses.replace(params, controller=dataclasses.replace(params.controller, robust="sampled"))
    pred = predicted_chattering(sampled, run)
    sl = sampled_loop_values(params, scenario_values(params))
    assert pred["width"] == "eps_s" and pred["max_g_w"] < sl.g_cap
    assert pred["samples"] == 0 and pred["max_gain"] < sl.ts_b_gamma0 + 0.5


def test_widened_bound_along_a_sampled_run(paper_run):
    """The tight widened bound with L = lim sup(eps_s - eps_v) along a robust = "sampled" run lies between the
    eps_v bound and the cap's worst case, and equals derivation.sampled.theorem1_sampled_tight at that L."""
    import dataclasses
    from derivation.sampled import theorem1_sampled_tight
    from derivation.scenario import scenario_values
    from simulation.sampled_condition import condition_summary, widened_bound
    from simulation.sil import run_sil
    params, run = paper_run
    sampled = dataclasses.replace(params, controller=dataclasses.replace(params.controller, robust="sampled"))
    srun = run_sil(sampled, "double", "linear", horizon=1.0)
    wb = widened_bound(sampled, srun)
    assert wb["available"] and 0 <= wb["limsup_widening"] <= wb["max_widening"] <= params.controller.eps_w
    assert wb["bound_eps_v"] <= wb["bound_observed"] <= wb["bound_cap"]
    vals = scenario_values(params)
    assert wb["bound_observed"] == theorem1_sampled_tight(vals, params, "paper", wb["limsup_widening"])[1]
    assert not widened_bound(params, run)["available"]          # robust = "paper": no eps_s along it
    cs = condition_summary(params, run, {"alternations": 0, "from_s": None, "until_s": None}, srun, sampled)
    assert cs["widened_bound"] == wb and cs["k_over_2"]["samples"] == 0
