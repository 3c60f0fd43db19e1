"""The plant chain of derivation/plant.py in every loop: valves clipped to their range, friction b_v in
the plant's d_s, contractions against eps_max, and the params keys that select them."""
from __future__ import annotations

import ctypes
import dataclasses
import subprocess

import numpy as np
import pytest

from codegen.functions import closed_loop_rhs, plant_rhs, plant_sample_step, valve_function
from derivation.params import ParamsError, load_params
from derivation.plant import reachable_angle
from derivation.scenario import phi_value, rho_of_t, scenario_values
from simulation.continuous import run_continuous
from simulation.metrics import contraction_use, summarize, valve_use
from simulation.sil import run_sil

from conftest import PAPER, ROOT, mutate_params

FESTO = ROOT / "params" / "festo-dmsp20-elbow.toml"
PLANTS = ("linear", "nonlinear")


def hand_x2_dot(params, plant, t, x1, x2, v):
    """x2' written out by hand from (1)-(7) with the valves clipped (independent of derivation/plant.py)."""
    ph, a = params.physical, params.actuator
    u = rho_of_t(params, t) * v + phi_value(params)
    ul1 = min(max(ph.u0 + ph.c_u * u, a.u_l_min), a.u_l_max)
    ul2 = min(max(ph.u0 - ph.c_u * u, a.u_l_min), a.u_l_max)
    d = params.disturbance
    ext = d.a_sin * np.sin(x1) * x2 + d.a_sgn * np.sign(x1 * x2)
    fric = 0.0 if d.includes_damping else -ph.b_v / ph.J * x2
    if plant == "linear":
        vals = scenario_values(params)
        return vals.omega1 * x1 + vals.omega2 * (ul1 - ul2) / (2 * ph.c_u) + ext + fric
    e1, e2 = ph.eps0 + ph.r * x1 / ph.l0, ph.eps0 - ph.r * x1 / ph.l0
    F1 = ph.c0 * ul1 * (ph.c1 * e1**2 + ph.c2 * e1 + ph.c3) + ph.c4
    F2 = ph.c0 * ul2 * (ph.c1 * e2**2 + ph.c2 * e2 + ph.c3) + ph.c4
    return (F1 - F2) * ph.r / ph.J + ext + fric


@pytest.mark.parametrize("path", [PAPER, FESTO], ids=["paper", "festo"])
@pytest.mark.parametrize("plant", PLANTS)
def test_sil_plant_clips_at_both_valve_limits(path, plant):
    """The SIL plant (and through it PIL's sequence) past either limit: x2' no longer depends on v, and
    equals the hand computation with one valve at u_l_max and the other at u_l_min."""
    params = load_params(path)
    f = plant_rhs(params, plant)
    x = [0.1, -0.2]
    for v in (1e3, -1e3, 0.05, -0.05):
        got = float(f(0.3, x, v)[1])
        assert got == pytest.approx(hand_x2_dot(params, plant, 0.3, *x, v), rel=1e-12, abs=1e-12)
    assert float(f(0.3, x, 1e3)[1]) == float(f(0.3, x, 1e6)[1])
    assert float(f(0.3, x, -1e3)[1]) == float(f(0.3, x, -1e6)[1])
    assert float(f(0.3, x, 1e3)[1]) != float(f(0.3, x, 0.05)[1])


@pytest.mark.parametrize("plant", PLANTS)
def test_continuous_law_plant_clips(plant):
    """The continuous-law loop's right-hand side: a state far from the reference asks for |v| far beyond
    the valves; x2' is then the clipped one."""
    params = load_params(FESTO)
    rhs = closed_loop_rhs(params, plant)
    X = [2.0, 5.0, 0, 0, 0, 0, 0, 0, 0]
    from codegen.functions import controller_law
    from simulation.sil import reference
    g = params.gains
    v = float(controller_law(params.controller.regressor)(2.0, 5.0, *reference(params, 0.0), [0] * 3, [0] * 4,
                                                          g.lambda_s, g.gamma0, g.gamma1, g.gamma2, g.h1, g.h2,
                                                          g.eps_v)[0])
    ph = params.physical
    assert abs(ph.u0 + ph.c_u * v) > 2 * params.actuator.u_l_max      # far beyond a limit
    assert float(rhs(0.0, X)[1]) == pytest.approx(hand_x2_dot(params, plant, 0.0, 2.0, 5.0, v), rel=1e-12)


def test_valve_records_and_counts():
    """The valves' records (u, u_l1, u_l2) of a run are the chain's, and the summary counts the samples at a limit."""
    params = load_params(PAPER)
    f = valve_function(params)
    u, a, b = (float(x) for x in f(0.2, -3.0))
    ph, act = params.physical, params.actuator
    assert u == pytest.approx(rho_of_t(params, 0.2) * -3.0 + phi_value(params), rel=1e-15)
    assert (a, b) == (act.u_l_min, act.u_l_max)
    run = {"t": np.arange(4.0), "u": np.array([0.0, 10.0, -10.0, 0.1]), "x1": np.zeros(4)}
    run["u_l1"] = np.clip(ph.u0 + ph.c_u * run["u"], act.u_l_min, act.u_l_max)
    run["u_l2"] = np.clip(ph.u0 - ph.c_u * run["u"], act.u_l_min, act.u_l_max)
    use = valve_use(params, run)
    assert use["limited_samples"] == 2 and use["max_abs_u"] == 10.0 and use["first_limited_s"] == 1.0


def test_bench_plant_c_clips(tmp_path):
    """bench's C closed loop compiles the same chain (CasADi C of plant_sample_step): past a limit its
    one-sample step is v-independent and equals the CasADi Function's."""
    from bench.loop import _plant_c
    params = load_params(FESTO)
    _plant_c(params, tmp_path, 2)
    lib = tmp_path / "libplant.so"
    subprocess.run(["cc", "-O1", "-shared", "-fPIC", "-ffp-contract=off", "-o", str(lib), str(tmp_path / "bench_plant.c")],
                   check=True)
    so = ctypes.CDLL(str(lib))
    D = ctypes.c_double

    def step(v):
        t, x, out = D(0.1), (D * 2)(0.05, 0.1), (D * 2)()
        vv = D(v)
        arg = (ctypes.POINTER(D) * 3)(ctypes.pointer(t), ctypes.cast(x, ctypes.POINTER(D)), ctypes.pointer(vv))
        res = (ctypes.POINTER(D) * 1)(ctypes.cast(out, ctypes.POINTER(D)))
        iw, w = (ctypes.c_longlong * 64)(), (D * 4096)()
        assert so.bench_plant(arg, res, iw, w, 0) == 0
        return list(out)
    ref = plant_sample_step(plant_rhs(params, "linear"), params.simulation.ts, 2)
    assert step(1e4) == step(1e7)
    assert step(1e4) == pytest.approx([float(z) for z in np.asarray(ref(0.1, [0.05, 0.1], 1e4)).ravel()], rel=1e-13)
    assert step(1e4) != step(0.01)


def test_bv_changes_the_nonlinear_run_unless_lumped():
    """b_v is physics: changing it changes the nonlinear plant's run (and the linear one's); a file whose
    d_s lumps the friction (includes_damping) is unchanged by it, as the paper's reading requires."""
    params = load_params(FESTO)
    assert not params.disturbance.includes_damping

    def with_bv(p, bv, lumped=None):
        d = p.disturbance if lumped is None else dataclasses.replace(p.disturbance, includes_damping=lumped)
        return dataclasses.replace(p, physical=dataclasses.replace(p.physical, b_v=bv), disturbance=d)
    runs = [run_sil(with_bv(params, bv), plant="nonlinear", horizon=2.0)["x1"] for bv in (0.8, 8.0)]
    assert np.max(np.abs(runs[0] - runs[1])) > 1e-3
    lumped = [run_sil(with_bv(params, bv, True), plant="nonlinear", horizon=2.0)["x1"] for bv in (0.8, 8.0)]
    assert np.array_equal(lumped[0], lumped[1])
    # the bound (14) carries it: lambda1 grows by (b_v/J)/eta
    lam = [scenario_values(with_bv(params, bv)).bounds["reference"].G[1] for bv in (0.8, 8.0)]
    eta = scenario_values(params).eta
    assert lam[1] - lam[0] == pytest.approx((8.0 - 0.8) / params.physical.J / eta, rel=1e-12)


def test_contraction_past_eps_max_is_reported():
    """A joint whose muscle contracts at most a little beyond eps0: the run's contraction leaves
    [0, eps_max], and the summary says where; the file's own eps_max (1) is left only by the paper's start."""
    params = load_params(FESTO)
    small = dataclasses.replace(params, physical=dataclasses.replace(params.physical, eps_max=params.physical.eps0 + 0.01))
    assert reachable_angle(small) < params.reference.amplitude
    run = run_continuous(small, horizon=2.0)
    use = contraction_use(small, run)
    assert use["outside_samples"] > 0 and use["reached"][1] > small.physical.eps_max
    s = summarize(small, run, small.controller.regressor)
    assert s["contraction"]["outside_samples"] == use["outside_samples"]
    from simulation.__main__ import findings
    fake = {"runs": [{"plant": "linear", "regressor": "reference", "continuous": s, "sampled": s}], "single_precision":
            {"stopped": None}, "figures_variant": "x"}
    assert any("contraction range" in f for f in findings(fake))
    assert contraction_use(params, run_continuous(params, horizon=2.0))["outside_samples"] == 0


def _write(tmp_path, text):
    p = tmp_path / "joint.toml"
    p.write_text(text)
    return p


def test_eps_max_required_where_the_force_fit_turns(tmp_path):
    """c1 eps^2 + c2 eps + c3 with its vertex at eps = 0.5: eps_max is required, and may not lie past it."""
    text = mutate_params("physical", "c2", "-1.0")        # c1 = 1: vertex at 0.5
    with pytest.raises(ParamsError, match=r"physical.eps_max = \(missing\): required.*0\.5"):
        load_params(_write(tmp_path, text))
    text = text.replace("eps0 = 0.2", "eps0 = 0.2\neps_max = 0.6")
    with pytest.raises(ParamsError, match="past the force fit's vertex"):
        load_params(_write(tmp_path, text))
    assert load_params(_write(tmp_path, text.replace("eps_max = 0.6", "eps_max = 0.45"))).physical.eps_max == 0.45
    with pytest.raises(ParamsError, match="physical.eps0 = 0.2: must be < physical.eps_max"):
        load_params(_write(tmp_path, text.replace("eps_max = 0.6", "eps_max = 0.15")))


def test_includes_damping_key(tmp_path):
    """Optional, boolean; the paper's file declares its d_s lumped."""
    assert load_params(PAPER).disturbance.includes_damping is True
    with pytest.raises(ParamsError, match="disturbance.includes_damping = 1: must be true or false"):
        load_params(_write(tmp_path, mutate_params("disturbance", "includes_damping", "1")))
    assert load_params(_write(tmp_path, mutate_params("disturbance", "includes_damping", None))).disturbance.includes_damping is False
