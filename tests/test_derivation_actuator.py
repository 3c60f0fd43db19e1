"""Valve limits: the admissible command derived from eqs (2)-(3), feasibility, anti-windup (checks_actuator)."""
from __future__ import annotations

import math

import pytest

from conftest import PAPER, ROOT, mutate_params
from derivation.actuator import decay_factors, feasibility, start_command, u_max_value
from derivation.checks import Context, run_all
from derivation.params import load_params
from derivation.scenario import scenario_values

JOINT = ROOT / "params" / "festo-dmsp20-elbow.toml"


def _actuator_checks(path):
    params = load_params(path)
    ctx = Context(params, scenario_values(params))
    out = run_all(ctx)
    assert not out.failures
    return params, ctx, [c for c in out.checks if c.equation == "Actuator"]


def test_paper_is_infeasible_within_its_valves():
    """Section 5 needs |u| up to 0.61 V against u_max = 0.5 V (eps0 = 0.2), and starts far outside."""
    params, ctx, checks = _actuator_checks(PAPER)
    assert u_max_value(params) == pytest.approx(0.5)
    f = feasibility(params, ctx.values.omega1, ctx.values.omega2, start_command(params, ctx.values.phi)[2])
    assert f.u_ff_max == pytest.approx(0.61, abs=0.005) and not f.tracking_ok and not f.start_ok
    status = {c.claim.split(":")[0]: c.status for c in checks}
    # tracking: 0.605 V > 0.5 V at the assumed eps0 = 0.2, but it fits from eps0 = 0.662 on (not printed): undecided
    assert [c.status for c in checks] == ["verified", "assumption", "erratum", "verified", "verified", "verified"], status
    assert "0.605" in checks[1].detail and "eps0 = 0.2" in checks[1].detail and not checks[1].corrected
    assert "[0.6623, 0.8)" in checks[1].holds_for and "SI, d_v as d_s" in checks[1].holds_for
    assert "for every u_l_max >= 1 V" in checks[1].detail
    assert "every phi in [-0.5, 0.5]" in checks[2].holds_for


def test_valve_threshold_per_reading(paper_params):
    """eps0 where max |u_ff| = u0/c_u: 0.662 (d_v = d_s of (7)), 0.494 (d of (1), derived (5)), 0.750 (printed
    (5)); at each threshold the feedforward is exactly at the limit, below it the valves saturate."""
    from derivation.sensitivity import u_ff_max_function, valve_range
    for reading, expected in (("d_s", 0.6623), ("d, derived (5)", 0.4936), ("d, printed (5)", 0.7495)):
        vr = valve_range(paper_params, 0.5, reading, "cm")
        assert len(vr.thresholds) == 1 and vr.thresholds[0] == pytest.approx(expected, abs=5e-5), reading
        uff = u_ff_max_function(paper_params, reading)
        x = vr.thresholds[0]
        assert uff(x)[0] == pytest.approx(0.5, abs=1e-9) and uff(x - 0.01)[0] > 0.5 > uff(x + 0.01)[0]
    si = valve_range(paper_params, 0.5, "d_s", "SI")          # omega2 100 times larger: fits everywhere
    assert si.thresholds == () and si.fails.is_empty and si.u_ff_at_file < 0.05


def test_joint_is_feasible():
    params, ctx, checks = _actuator_checks(JOINT)
    assert u_max_value(params) == pytest.approx(5.0)
    assert all(c.status == "verified" for c in checks), [(c.claim, c.detail) for c in checks]
    # another file's eps0 is its own: the range is reported, the verdict stays the file's
    assert "eps0 = 0.1 (set by this file)" == checks[1].assumption and "[0.04167, 0.3198]" in checks[1].holds_for


def test_u_max_follows_an_asymmetric_range(tmp_path):
    """u0 = 0.5 in [0.2, 2.0]: the lower valve bound is the tighter one, u_max = 0.3/c_u."""
    f = tmp_path / "a.toml"
    f.write_text(mutate_params("actuator", "u_l_min", "0.2", mutate_params("actuator", "u_l_max", "2.0")))
    assert u_max_value(load_params(f)) == pytest.approx(0.3)


def test_decay_per_saturated_sample(tmp_path):
    p = load_params(PAPER)
    d = decay_factors(p)
    assert d["p_hat"] == pytest.approx(1 - 2 * 5 * 0.001) and d["g_hat"] == pytest.approx(1 - 2 * 5 * 0.001)
    f = tmp_path / "exact.toml"
    f.write_text(mutate_params("controller", "discretization", '"exact"'))
    assert decay_factors(load_params(f))["p_hat"] == pytest.approx(math.exp(-10 * 0.001))
    f.write_text(mutate_params("simulation", "ts", "0.2"))      # h gamma ts = 2: Euler's decay is negative
    _, _, checks = _actuator_checks(f)
    assert checks[-1].status == "erratum" and "h gamma ts < 1" in checks[-1].detail
