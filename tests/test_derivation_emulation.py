"""The report's checks of what the sampled loop inherits (checks_emulation, checks_input_gain, checks_noise):
each verdict, and a negative control that flips it (a params variant; for the two purely symbolic checks,
the verdict function given a wrong form, since no params file can change an identity)."""
from __future__ import annotations

import pytest
import sympy as sp

from conftest import PAPER, ROOT, mutate_params, run_checks

FESTO = ROOT / "params" / "festo-dmsp20-elbow.toml"


def _checks(path):
    return {c.id: c for c in run_checks(path)[1]}


@pytest.fixture(scope="module")
def paper():
    return _checks(PAPER)


@pytest.fixture(scope="module")
def festo():
    return _checks(FESTO)


def _variant(tmp_path, name, text):
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    return _checks(f)


def test_input_gain_form(paper):
    """d(x2')/du of (1)-(4) = omega2 + 2 r c0 c_u c1 delta^2/J (derived); a wrong form (4 c1) is refused."""
    from derivation import symbols as S
    from derivation.checks_input_gain import gain_form_holds
    from derivation.input_gain import DELTA, input_gain_noted
    assert paper["sampled_input_gain:0"].status == "verified"
    assert gain_form_holds(input_gain_noted())
    assert not gain_form_holds(input_gain_noted() + 2 * S.r * S.c0 * S.c_u * S.c1 * DELTA**2 / S.J)


def test_linearized_gain_understates_negative_control(paper, tmp_path):
    """c1 > 0 (the paper): (5)'s rho_bar omega2 is below the gain of (1)-(4) at |theta| = 1 rad; c1 = 0 (a
    linear force fit): the gain is omega2 everywhere and (5)'s bound holds."""
    c = paper["sampled_input_gain:1"]
    assert c.status == "erratum" and c.remedy == {} and "3.1536" in c.derived and "0.922%" in c.detail
    flat = _variant(tmp_path, "c1", mutate_params("physical", "c1", "0.0"))["sampled_input_gain:1"]
    assert flat.status == "verified" and flat.remedy is None


def test_chattering_thresholds_negative_control(paper, tmp_path):
    """k > 1 and k > 2 from the fast eigenvalue; gamma0 = 400 at 1 kHz puts the feedback alone above k = 1."""
    from derivation.checks_emulation import scalar_map_thresholds
    flip, grow = scalar_map_thresholds()
    assert flip == sp.Interval.open(1, sp.oo) and grow == sp.Interval.open(2, sp.oo)
    c = paper["sampled_chattering_thresholds:0"]
    assert c.status == "verified" and "k = 2 at 7.90061 V" in c.detail
    bad = _variant(tmp_path, "gamma0", mutate_params("gains", "gamma0", "400.0"))["sampled_chattering_thresholds:0"]
    assert bad.status == "erratum" and bad.remedy["simulation"]["ts"] < 0.001


def test_euler_leakage_negative_control(paper, festo, tmp_path):
    """0 < 1 - ts h gamma < 1 for every file (the joint's exact discretization: e^(-ts h gamma)); ts = 0.2 s
    gives 1 - 2 = -1 with Euler."""
    assert paper["eq21_22_leakage_per_sample:0"].status == "verified" and "0.99" in paper["eq21_22_leakage_per_sample:0"].detail
    assert festo["eq21_22_leakage_per_sample:0"].status == "verified" and "exp(" in festo["eq21_22_leakage_per_sample:0"].detail
    bad = _variant(tmp_path, "ts", mutate_params("simulation", "ts", "0.2"))["eq21_22_leakage_per_sample:0"]
    assert bad.status == "erratum" and "-1" in bad.detail and bad.remedy["simulation"]["ts"] <= 0.05


def test_per_sample_excess_and_no_ts_bound(paper, festo):
    """Euler and exact: one sample adds delta^2 gamma ||f||^2/2 beyond delta times V2'; ||w||^2 of degree 4 makes
    the excess unbounded relative to V2. Negative controls: a wrong excess, and a bounded ||w||^2."""
    from derivation.checks_emulation import excess_unbounded_in_v2, per_sample_excess
    for checks in (paper, festo):
        assert checks["sampled_v2_per_sample:0"].status == "verified"
    for method in ("euler", "exact"):
        delta, derived, noted = per_sample_excess(method)
        assert sp.simplify(derived - noted) == 0 and sp.simplify(derived - noted / 2) != 0
    n = sp.Symbol("xnorm", positive=True)
    assert excess_unbounded_in_v2(1 + n**2 + n**4) and not excess_unbounded_in_v2(1 + 0 * n)


def test_noise_gain_negative_control(paper, festo, tmp_path):
    """The paper's width eps_v lets the x2-noise gain reach far beyond 1/(2 ts b) below the cap (erratum, remedy
    robust = "sampled"); the joint's eps_s keeps it (verified); the paper's file with robust = "sampled" too."""
    c = paper["sampled_noise_gain:0"]
    assert c.status == "erratum" and c.remedy == {"controller": {"robust": "sampled"}} and "V s/rad" in c.detail
    assert festo["sampled_noise_gain:0"].status == "verified"
    ok = _variant(tmp_path, "robust", mutate_params("controller", "robust", '"sampled"'))["sampled_noise_gain:0"]
    assert ok.status == "verified" and ok.remedy is None


def test_noise_gain_derived_and_numbers(paper_params):
    """dv/dx2 at s = 0 = -(gamma0 + p_hat_1 + g^2/width) for both widths; the file's numbers."""
    from derivation.noise import noise_gain_at_s0, noise_numbers
    from derivation.scenario import scenario_values
    for reg in ("paper", "reference"):
        for robust in ("paper", "sampled"):
            d, n = noise_gain_at_s0(reg, robust)
            assert sp.simplify(d - n) == 0, (reg, robust)
    nn = noise_numbers(paper_params, scenario_values(paper_params))
    g = paper_params.gains
    assert nn.paper == pytest.approx(g.gamma0 + nn.p1 + nn.g_reference**2 / g.eps_v)
    assert nn.sampled < nn.sampled_bound < nn.paper_at_cap and nn.sampled < nn.paper


def test_noise_figure_is_deterministic(paper_params):
    from derivation.noise import noise_figure
    from derivation.scenario import scenario_values
    vals = scenario_values(paper_params)
    a, b = noise_figure(paper_params, vals), noise_figure(paper_params, vals)
    assert set(a) == {"noise_gain.png", "noise_gain.svg"} and a == b
    assert a["noise_gain.png"][:8] == b"\x89PNG\r\n\x1a\n" and b"<svg" in a["noise_gain.svg"][:400]
