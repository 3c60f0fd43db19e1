"""The referee's pass over the text: each finding's verdict and evidence, recomputed here."""
from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from conftest import PAPER, mutate_params, run_module
from derivation.checks import REGISTRY, Context
from derivation.closed_loop import chattering, continuous_run, sampled_run
from derivation.params import load_params
from derivation.scenario import scenario_values
from test_derivation_model import by_claim

import derivation.checks_referee as referee  # noqa: F401  (registers the checks)

FESTO = PAPER.parent / "festo-dmsp20-elbow.toml"


def referee_checks(params):
    ctx = Context(params, scenario_values(params))
    return [c for fn in REGISTRY if fn.__module__ == referee.__name__ for c in fn(ctx)]


@pytest.fixture(scope="module")
def checks(paper_params):
    return referee_checks(paper_params)


@pytest.fixture(scope="module")
def run(paper_params):
    return continuous_run(paper_params)


def _params_with(tmp_path, section, key, literal):
    path = tmp_path / "variant.toml"
    path.write_text(mutate_params(section, key, literal))
    return load_params(path)


# --- Section 5's prose against the toolkit's run -------------------------------------------------

def test_closed_loop_agrees_with_simulation(paper_params, run):
    """The derivation's plain-Python run against the simulation package's CasADi RK4 over the 2 s that
    hold the stiff transient: with h = 1e-5 they agree to 2e-6 rad (make simulate's h = ts/10 = 1e-4
    is itself 6e-5 rad off there, so the finer step is the reference). The derivation's run is the paper's
    model (7), whose input is unlimited: the simulation's loop with its valve limits far away."""
    import dataclasses
    from simulation.continuous import run_continuous
    wide = dataclasses.replace(paper_params, actuator=dataclasses.replace(paper_params.actuator, u_l_min=-1e6,
                                                                          u_l_max=1e6))
    ref = run_continuous(wide, horizon=2.0, h=1e-5)
    t = ref["t"][::10_000]
    x1d = paper_params.reference.amplitude * np.cos(paper_params.reference.omega * t)
    assert np.max(np.abs(np.interp(t, run.t, run.e1) - (ref["x1"][::10_000] - x1d))) < 2e-6
    assert np.max(np.abs(np.interp(t, run.t, run.v) - ref["v"][::10_000])) < 1e-3
    assert run.steps < 60_000         # the adaptive step stays cheap: h = 1e-3 once the transient is over


def test_asymptotic_tracking_is_an_erratum(checks, run, paper_params):
    c = by_claim(checks, "Section 5", "asymptotically track")
    assert c.status == "erratum" and "neighbourhood" in c.corrected
    # the feedforward the reference needs sweeps a range; with v -> 0 the input tends to the constant phi
    v = scenario_values(paper_params)
    ref, dist = paper_params.reference, paper_params.disturbance
    t = np.linspace(0, 5, 50_001)
    xd, xd_dot = np.cos(ref.omega * t), -ref.omega * np.sin(ref.omega * t)
    u_ff = (-ref.omega**2 * xd - v.omega1 * xd - dist.a_sin * np.sin(xd) * xd_dot
            - dist.a_sgn * np.sign(xd * xd_dot)) / v.omega2
    lo, hi = (float(x) for x in re.search(r"sweeps \[(\S+), (\S+)\] V", c.detail).groups())
    assert abs(lo - np.min(u_ff)) < 1e-3 and abs(hi - np.max(u_ff)) < 1e-3 and hi - lo > 1.0
    assert "v = -p_hat_2*x1d - p_hat_3" in c.detail
    # the run's error is periodic, not decaying: the last two reference periods have the same peak
    first, last = run.max_abs("e1", 10, 15), run.max_abs("e1", 15, 20)
    assert 0.05 < first and abs(last / first - 1) < 0.01
    assert f"{first:.4g} rad on [10, 15] s" in c.detail and "not the paper's figure" in c.detail


def test_neighbourhood_is_verified(checks, run, paper_params):
    c = by_claim(checks, "Section 5", "converge to the neighbourhood of zero")
    B = scenario_values(paper_params).bounds["paper"].s_bound
    assert c.status == "verified"
    assert f"{B / 2:.4g}" in c.derived and f"{2 * B:.4g}" in c.derived
    assert run.max_abs("e1", 10, 20) < B / paper_params.gains.lambda_s
    assert run.max_abs("e2", 10, 20) < 2 * B


def test_smooth_input_rests_on_the_tanh_reading(checks, paper_params):
    c = by_claim(checks, "Section 5", "smooth and continuous")
    assert c.status == "assumption" and "tanh" in c.assumption
    assert "not (20) as printed" in c.holds_for and "chatters" in c.holds_for
    n, t0, t1 = chattering(sampled_run(paper_params, 0.5))
    assert 150 < n < 250 and 0.01 < t0 < 0.05 and 0.2 < t1 < 0.3
    assert f"{n} samples in [{t0:.3g}, {t1:.3g}] s" in c.detail


def test_small_neighbourhood_is_a_judgement(checks, paper_params):
    c = by_claim(checks, "Abstract", "small neighbour")
    B = scenario_values(paper_params).bounds["paper"].s_bound
    assert c.status == "assumption" and f"{100 * B / 2:.3g}% of the reference amplitude" in c.detail


# --- the proof -------------------------------------------------------------------------------------

def test_mu1_remark_names_the_binding_rate(checks, tmp_path):
    c = by_claim(checks, "Theorem 1", "proper value of mu1")
    assert c.status == "verified" and "set by h1 gamma1 = h2 gamma2, not by 2 eta gamma0" in c.detail
    b = scenario_values(load_params(PAPER)).bounds["paper"]
    assert f"lowers it to {math.sqrt(b.mu2 / 10.0):.6g}" in c.detail      # mu1 = 2 eta gamma0: sqrt(mu2/gamma0)
    bounded = by_claim(checks, "Theorem 1", "all signals are bounded")
    assert bounded.status == "verified" and "kernel integral 1/lambda_s" in bounded.detail
    p = _params_with(tmp_path, "gains", "gamma1", "20.0")
    other = by_claim(referee_checks(p), "Theorem 1", "proper value of mu1")
    assert "set by h2 gamma2, not by 2 eta gamma0, h1 gamma1" in other.detail


def test_silent_substitutions(checks):
    c16 = by_claim(checks, "16", "Substituting v = v_a + v_r")
    assert c16.status == "verified" and "-gamma0*s**2*(rho - rhomin)/rhomin <= 0" in c16.detail.replace("_", "")
    c24 = by_claim(checks, "24", "defined nowhere")
    assert c24.status == "assumption" and "p~ := p - p_hat" in c24.assumption
    c25 = by_claim(checks, "25", "as printed, with tan")
    assert c25.status == "erratum" and f"{1.6 - 1.6 * math.tan(1.6):.4g} eps_v" in c25.detail
    lemma = by_claim(checks, "25", "By Lemma 1")
    assert lemma.status == "erratum" and "none of references [1]-[9]" in lemma.detail


def test_unstated_assumptions(checks, paper_params):
    wlog = by_claim(checks, "14", "Without loss of generality")
    assert wlog.status == "erratum" and "tends to oo" in wlog.detail and "Assumption" in wlog.corrected
    beta = by_claim(checks, "16", "beta := sup")
    assert beta.status == "assumption" and "rho_bar = 1" in beta.assumption and "0.666667" in beta.holds_for
    assert by_claim(checks, "6", "varies in time").status == "verified"
    norm = by_claim(checks, "14", "never defined")
    assert norm.status == "assumption" and "Euclidean" in norm.assumption
    torque = by_claim(checks, "1", "driving moment T")
    assert torque.status == "assumption" and "d theta''/dT = 1/J" in torque.detail


def test_eq5_as_exact_and_its_gain_change(checks, tmp_path):
    c = by_claim(checks, "5", "an equality")
    assert c.status == "erratum"
    ph = load_params(PAPER).physical
    g0 = ph.c1 * ph.eps0**2 + ph.c2 * ph.eps0 + ph.c3
    for theta in (1.0, 3.0):
        assert f"+{100 * ph.c1 * ph.r**2 * theta**2 / (ph.l0**2 * g0):.3g}%" in c.detail
    # the verdict is about the printed (symbolic) equation; with c1 = 0 only the file's numbers vanish
    flat = by_claim(referee_checks(_params_with(tmp_path, "physical", "c1", "0.0")), "5", "an equality")
    assert flat.status == "erratum" and "+0% at |theta| = 1 rad" in flat.detail


# --- Section 5's parameters -------------------------------------------------------------------------

def test_printed_but_unused_parameters(checks, paper_params):
    v = scenario_values(paper_params)
    b_v = by_claim(checks, "Section 5", "b_v = 2")
    assert b_v.status == "assumption" and "1.33377" in b_v.holds_for and "1.32414" in b_v.holds_for
    c_u = by_claim(checks, "Section 5", "c_u = 1")
    assert c_u.status == "assumption" and "c_u" not in c_u.detail.split("use ")[1].split(" (SymPy")[0]
    # the printed omega2 halves eta: the bound recomputed by hand
    g, f = paper_params.gains, paper_params.fault
    eta = f.rho_min * v.omega2_printed
    p = (g.lambda_s / eta, v.omega1 / eta, 0.0)
    G = (0.5 / 0.6 + 0.1 / eta + (0.4 * math.pi) ** 2 / eta, 0.5 / eta, 0.0, (1 - 0.6) / 0.6)
    mu2 = v.kappa * g.eps_v + g.h1 / 2 * sum(x * x for x in p) + g.h2 / 2 * sum(x * x for x in G)
    mu1 = min(2 * eta * g.gamma0, g.h1 * g.gamma1, g.h2 * g.gamma2)
    assert f"{math.sqrt(2 * eta * mu2 / mu1):.6g} (printed omega2)" in c_u.holds_for


def test_rho_min_range(checks):
    c = by_claim(checks, "Section 5", "rho_min, which")
    assert c.status == "assumption" and "rho_min in (0, 0.6]" in c.holds_for
    assert "falls as rho_min grows" in c.detail and "1.32414 at 0.6" in c.detail


# --- the references ---------------------------------------------------------------------------------

def test_references(checks):
    assert by_claim(checks, "References", "order of first citation").status == "verified"
    pages = by_claim(checks, "References", "3901-83906")
    assert pages.status == "erratum" and f"{83906 - 3901 + 1} pages" in pages.detail
    said = by_claim(checks, "References", "attributes to")
    assert said.status == "assumption" and said.derived == "[5], [7], [8], [9]"
    assert by_claim(checks, "References", "Jie, C.").status == "assumption"


# --- other params files -----------------------------------------------------------------------------

def test_paper_only_checks_skip_other_files():
    claims = [c.claim for c in referee_checks(load_params(FESTO))]
    assert not any("Figures 2 and 3" in c or "b_v = " in c or "rho_min, which" in c for c in claims)
    assert any("Without loss of generality" in c for c in claims)
    assert any("toolkit's improvement" in c for c in claims)


def test_festo_still_runs_the_derivation(tmp_path):
    res = run_module("derivation", "--params", str(FESTO), "--out", str(tmp_path), "-q")
    assert res.returncode == 0, res.stderr
    doc = json.loads((tmp_path / "report.json").read_text())
    claims = [c["claim"] for c in doc["checks"]]
    assert any("toolkit's improvement" in c for c in claims)
    assert not any("asymptotically track" in c for c in claims)
