"""Valve limits: the admissible command derived from eqs (2)-(3), feasibility, anti-windup (checks_actuator)."""
from __future__ import annotations

import math

import pytest

from conftest import PAPER, ROOT, mutate_params, run_checks
from derivation.actuator import decay_factors, feasibility, start_command, u_max_value
from derivation.params import load_params

JOINT = ROOT / "params" / "festo-dmsp20-elbow.toml"


def _actuator_checks(path):
    ctx, checks = run_checks(path)
    return ctx.params, ctx, [c for c in checks if c.equation == "Actuator"]


def _by_id(checks):
    return {c.id: c for c in checks}


def test_paper_is_infeasible_within_its_valves():
    """Section 5 needs |u| up to 0.61 V: within the valves' reach of 1 V (u_l_max = 2 V, assumed), beyond their
    linear range u_max = 0.5 V (eps0 = 0.2), far beyond what the clamp on v could give under the worst fault
    (1.84 V), and it starts far outside."""
    params, ctx, checks = _actuator_checks(PAPER)
    assert u_max_value(params) == pytest.approx(0.5)
    f = feasibility(params, ctx.values.omega1, ctx.values.omega2, start_command(params, ctx.values.phi)[2])
    assert f.u_ff_max == pytest.approx(0.61, abs=0.005) and not f.tracking_ok and not f.start_ok
    assert f.reach == pytest.approx(1.0) and f.reach_ok and f.clamp_need == pytest.approx(1.84, abs=0.005)
    assert f.clamp_need == pytest.approx((f.u_ff_max + 0.5) / 0.6) and not f.clamp_ok
    assert f.margins["reach"] == pytest.approx(1.0 - f.u_ff_max) and f.margins["clamp"] < 0
    by = _by_id(checks)
    status = {i: c.status for i, c in by.items()}
    # linear range: 0.605 V > 0.5 V at the assumed eps0 = 0.2, but it fits from eps0 = 0.662 on (not printed): undecided
    assert status == {"actuator_admissible_command:0": "verified", "actuator_feasibility:0": "assumption",
                      "actuator_feasibility:1": "erratum", "actuator_feasibility:2": "assumption",
                      "actuator_feasibility:3": "erratum", "actuator_anti_windup:0": "verified",
                      "actuator_anti_windup:1": "verified", "actuator_anti_windup:2": "verified",
                      "actuator_anti_windup:3": "verified"}, status
    lin, start, clamp = by["actuator_feasibility:0"], by["actuator_feasibility:1"], by["actuator_feasibility:3"]
    assert "0.605" in lin.detail and "eps0 = 0.2" in lin.detail and not lin.corrected and lin.remedy is None
    assert "[0.6623, 0.8)" in lin.holds_for and "SI, d_v as d_s" in lin.holds_for
    assert "for every u_l_max >= 1 V" in lin.detail
    assert "every phi in [-0.5, 0.5]" in start.holds_for
    # the start's corrected form is no longer the clamp (it diverges): start on the reference
    assert "saturate" not in start.corrected and start.remedy == {"initial": {"x1": 1.0, "x2": 0.0}}
    # the clamp: infeasible, stating why; its remedy is to do without it (the file already does)
    assert "1.842 V against u_max = 0.5 V" in clamp.detail and "cannot reach it" in clamp.detail
    assert "rho_min u_max - max |phi| = -0.2 V" in clamp.detail
    assert clamp.remedy == {"actuator": {"saturate": False}}


def test_paper_with_the_clamp_is_reported_infeasible(tmp_path):
    """The paper's file with saturate = true: the clamp check is an erratum of this file's own setting, for
    the stated reason (rho_min u_max - max |phi| falls short of the reference's command), its remedy turns
    the clamp off, and the anti-windup check says the proof's cancellations are lost."""
    f = tmp_path / "clamped.toml"
    f.write_text(mutate_params("actuator", "saturate", "true"))
    _, _, checks = _actuator_checks(f)
    by = _by_id(checks)
    clamp = by["actuator_feasibility:3"]
    assert clamp.status == "erratum" and "not this file's setting" not in clamp.claim
    assert "1.842 V against u_max = 0.5 V" in clamp.detail and "rho_min u_max - max |phi| = -0.2 V" in clamp.detail
    assert clamp.remedy == {"actuator": {"saturate": False}}
    assert by["actuator_anti_windup:3"].status != "verified"


def test_reach_negative_control(tmp_path):
    """The joint's reference is well within its valves' reach; ten times faster, it needs more than the
    valves can apply: the reach check says plainly that it cannot be tracked, and recommends no setting."""
    _, _, checks = _actuator_checks(JOINT)
    assert _by_id(checks)["actuator_feasibility:2"].status == "verified"
    f = tmp_path / "fast.toml"
    f.write_text(JOINT.read_text().replace("omega_over_pi = 0.25", "omega_over_pi = 10.0"))
    _, _, checks = _actuator_checks(f)
    reach = _by_id(checks)["actuator_feasibility:2"]
    assert reach.status == "erratum" and "cannot be tracked within its valves" in reach.detail
    assert reach.remedy is None and "necessary, not sufficient" in reach.corrected


def test_clamp_negative_control(tmp_path):
    """The joint's clamp covers its faults; with rho_min = 0.2 and |phi| <= 1 V it cannot, and the remedy is
    saturate = false (its valves' reach covers the reference)."""
    _, _, checks = _actuator_checks(JOINT)
    assert _by_id(checks)["actuator_feasibility:3"].status == "verified"
    f = tmp_path / "weak.toml"
    text = JOINT.read_text().replace("rho_min  = 0.75", "rho_min  = 0.2")
    f.write_text(text.replace("phi_min  = -0.3", "phi_min  = -1.0").replace("phi_max  = 0.3 ", "phi_max  = 1.0 "))
    _, _, checks = _actuator_checks(f)
    clamp = _by_id(checks)["actuator_feasibility:3"]
    assert clamp.status == "erratum" and clamp.remedy == {"actuator": {"saturate": False}}


def test_clamp_voids_the_proof_negative_control(tmp_path):
    """saturate = false keeps the proof's cancellations (verified); with the clamp the loop rests on a heuristic
    (assumption), and the SymPy difference of V2' is s p~^T phi + |s| G~^T w + (rho omega2/eta) s (sat v - v)."""
    import sympy as sp
    from derivation.checks_actuator import saturated_v2_dot_excess
    _, _, checks = _actuator_checks(PAPER)
    assert _by_id(checks)["actuator_anti_windup:3"].status == "verified"
    f = tmp_path / "clamp.toml"
    f.write_text(mutate_params("actuator", "saturate", "true"))
    _, _, checks = _actuator_checks(f)
    c = _by_id(checks)["actuator_anti_windup:3"]
    assert c.status == "assumption" and "no closed-loop stability guarantee" in c.detail and c.remedy is None
    derived, noted = saturated_v2_dot_excess()
    assert sp.simplify(derived - noted) == 0 and sp.simplify(derived + noted) != 0     # the sign matters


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
    # every limit fits; the clamp (saturate = true) leaves the loop on a heuristic: an assumption, not a finding
    assert all(c.status == "verified" for c in checks if c.id != "actuator_anti_windup:3"), \
        [(c.claim, c.detail) for c in checks]
    assert _by_id(checks)["actuator_anti_windup:3"].status == "assumption"
    # another file's eps0 is its own: the range is reported, the verdict stays the file's
    assert "eps0 = 0.1 (set by this file)" == checks[1].assumption and "[0.04167, 0.2083]" in checks[1].holds_for  # both ratios within [0, eps_max]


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
    decay = _by_id(checks)["actuator_anti_windup:2"]
    assert decay.status == "erratum" and "h gamma ts < 1" in decay.detail
    assert decay.remedy["simulation"]["ts"] < 0.1          # the safe ts, also 1/(2 h gamma) = 0.05 and below
