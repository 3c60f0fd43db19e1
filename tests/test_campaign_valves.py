"""The campaign kernel's plant is the derived chain (derivation/plant.py): the valves limited to
[u_l_min, u_l_max] and the friction b_v in d_s. Checked against the chain evaluated by hand with
NumPy, along recorded runs of the C kernel, and with the samples it counts."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import PAPER, ROOT, mutate_many
from derivation.params import load_params
from derivation.plant import damping_rate
from derivation.scenario import scenario_values
from simulation.campaign import draw, phi_of, plant_function, rho_of, run_batch

FESTO = ROOT / "params" / "festo-dmsp20-elbow.toml"


def _file(tmp_path, name, changes, base=PAPER) -> str:
    path = tmp_path / f"{name}.toml"
    path.write_text(mutate_many(changes, base.read_text()))
    return str(path)


def by_hand(params, valves=True):
    """x2'(x1, x2, v, rho, phi, a_sin, a_sgn) of the chain in NumPy: u = rho v + phi (6), u_l = clip(u0 +-
    c_u u) (2)-(3), plant (7) driven by (u_l1 - u_l2)/(2 c_u), d_s = Section 5's disturbance - (b_v/J) x2
    (unless includes_damping)."""
    ph, act, vals = params.physical, params.actuator, scenario_values(params)
    lo, hi = (act.u_l_min, act.u_l_max) if valves else (-np.inf, np.inf)
    friction = 0.0 if params.disturbance.includes_damping else ph.b_v / ph.J

    def x2_dot(x1, x2, v, rho, phi, a_sin, a_sgn):
        u = rho * v + phi
        u1, u2 = np.clip(ph.u0 + ph.c_u * u, lo, hi), np.clip(ph.u0 - ph.c_u * u, lo, hi)
        return (vals.omega1 * x1 + vals.omega2 * (u1 - u2) / (2 * ph.c_u) + a_sin * np.sin(x1) * x2
                + a_sgn * np.sign(x1 * x2) - friction * x2)
    return x2_dot


@pytest.mark.parametrize("base", [PAPER, FESTO], ids=["paper", "festo"])
def test_plant_function_is_the_chain(base, tmp_path):
    """The generated plant function equals the chain by hand on random points, most beyond a valve limit."""
    params = load_params(base)
    rng = np.random.default_rng(5)
    pts = [rng.uniform(-3, 3, 400), rng.uniform(-5, 5, 400), rng.uniform(-50, 50, 400), rng.uniform(0.3, 1, 400),
           rng.uniform(-1, 1, 400), rng.uniform(-1, 1, 400), rng.uniform(-1, 1, 400)]
    f = plant_function(params).map(400)
    got = np.asarray(f(*[p[None] for p in pts])).ravel()
    assert got == pytest.approx(by_hand(params)(*pts), rel=1e-12, abs=1e-12)
    assert not np.allclose(got, by_hand(params, valves=False)(*pts))      # the points do reach the limits


def replay(params, sc, i, tr, valves=True):
    """x1 at every sample of scenario i, integrated here with RK4 (the kernel's substeps) from the v the
    kernel recorded, through the chain by hand."""
    c, ts = params.campaign, params.simulation.ts
    h, steps = ts / c.substeps, len(tr["t"])
    a_sin, a_sgn = (params.disturbance.a_sin * sc["dist_scale"][i], params.disturbance.a_sgn * sc["dist_scale"][i])
    one = {k: v[i:i + 1] for k, v in sc.items()}
    x2_dot = by_hand(params, valves)
    stage = (np.arange(steps)[:, None] * ts + np.arange(c.substeps)[None, :] * h)[..., None] + np.array([0, h / 2, h])
    times = stage.reshape(-1, 1)
    rhos = rho_of(one, times, c.rho_min, c.horizon)[:, 0].reshape(stage.shape)
    phis = phi_of(one, times, c.phi_max, c.phi_period)[:, 0].reshape(stage.shape)
    x1, x2, out = sc["x1_0"][i], sc["x2_0"][i], [sc["x1_0"][i]]
    for k in range(steps - 1):
        v = tr["v"][k, i]
        for j in range(c.substeps):
            rho, phi = rhos[k, j], phis[k, j]
            f = lambda a, b, s: x2_dot(a, b, v, rho[s], phi[s], a_sin, a_sgn)  # noqa: E731
            b1 = f(x1, x2, 0)
            b2 = f(x1 + h / 2 * x2, x2 + h / 2 * b1, 1)
            b3 = f(x1 + h / 2 * (x2 + h / 2 * b1), x2 + h / 2 * b2, 1)
            b4 = f(x1 + h * (x2 + h / 2 * b2), x2 + h * b3, 2)
            a1, a2, a3, a4 = x2, x2 + h / 2 * b1, x2 + h / 2 * b2, x2 + h * b3
            x1, x2 = x1 + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4), x2 + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
        out.append(x1)
    return np.array(out)


def test_kernel_clips_at_the_valves(tmp_path):
    """An additive fault of up to 5 V (the valves' [0, 2] V around u0 = 0.5 V give |u| <= 0.5 V on both):
    the kernel counts the samples at a valve limit as the chain by hand does at t_k, the largest |u|
    requested and the contraction samples; and the plant's response is the clipped one, not the
    unclipped one, along the recorded run."""
    path = _file(tmp_path, "phi5", [("campaign", "horizon", "0.3"), ("campaign", "phi_max", "5.0")])
    params = load_params(path)
    c, ts = params.campaign, params.simulation.ts
    sc = draw(params, 6)
    res = run_batch(path, sc, "paper", record=True)
    tr = res["trajectory"]
    assert not res["diverged"].any()
    ph, act = params.physical, params.actuator
    t = np.asarray(tr["t"])[:, None]
    u = rho_of(sc, t, c.rho_min, c.horizon) * tr["v"] + phi_of(sc, t, c.phi_max, c.phi_period)
    volts = (ph.u0 + ph.c_u * u, ph.u0 - ph.c_u * u)
    at = np.any([(x <= act.u_l_min) | (x >= act.u_l_max) for x in volts], axis=0)
    assert np.array_equal(res["valve_limited"], at.sum(axis=0))
    assert res["valve_limited"].min() > 0 and at.mean() > 0.5            # most samples clip
    assert res["max_u"] == pytest.approx(np.abs(u).max(axis=0), rel=1e-12)
    eps = ph.eps0 + np.array([1, -1])[:, None, None] * ph.r * tr["x1"][None] / ph.l0
    outside = ((eps < 0) | (eps > ph.eps_max)).any(axis=0)
    assert np.array_equal(res["contraction_outside"], outside.sum(axis=0))
    for i in range(len(sc["id"])):
        clipped, free = replay(params, sc, i, tr), replay(params, sc, i, tr, valves=False)
        assert np.abs(tr["x1"][:, i] - clipped).max() < 1e-9, i
        assert np.abs(tr["x1"][:, i] - free).max() > 1e-3, i                # the clip changed the response
    wide = _file(tmp_path, "wide", [("campaign", "horizon", "0.3"), ("campaign", "phi_max", "5.0"),
                                    ("actuator", "u_l_min", "-1.0e9"), ("actuator", "u_l_max", "1.0e9")])
    free = run_batch(wide, sc, "paper")
    assert not free["valve_limited"].any() and not np.array_equal(free["max_e1"], res["max_e1"])


def test_tiny_valve_range_limits_every_sample(tmp_path):
    """u_l_max just above u0: a valve is at a limit at every sample of every scenario."""
    path = _file(tmp_path, "tiny", [("campaign", "horizon", "0.1"), ("actuator", "u_l_max", "0.5001")])
    res = run_batch(path, draw(load_params(path), 5), "paper")
    assert np.all(res["valve_limited"] == round(0.1 / load_params(path).simulation.ts))


def test_friction_enters_the_runs_unless_lumped(tmp_path):
    """The Festo file's d_s is external only (includes_damping false): b_v changes the kernel's runs and
    the bound (lambda1 of (14) gains b_v/J). Declared lumped (includes_damping true), b_v changes nothing."""
    text = FESTO.read_text()
    assert "includes_damping" not in text              # the default: false
    runs = {}
    for lumped in ("false", "true"):
        for b_v in ("0.8", "0.0"):
            path = tmp_path / f"f{lumped}{b_v}.toml"
            path.write_text(mutate_many([("campaign", "horizon", "0.5"), ("physical", "b_v", b_v)], text)
                            .replace("[disturbance]\n", f"[disturbance]\nincludes_damping = {lumped}\n"))
            params = load_params(path)
            assert params.disturbance.includes_damping == (lumped == "true")
            runs[lumped, b_v] = run_batch(str(path), draw(params, 6), "reference"), damping_rate(params)
    (with_bv, rate), (without, zero) = runs["false", "0.8"], runs["false", "0.0"]
    assert rate == pytest.approx(0.8 / 0.08) and zero == 0.0
    assert not np.array_equal(with_bv["max_e1"], without["max_e1"])
    assert np.all(with_bv["bound_s"] > without["bound_s"])
    (a, _), (b, _) = runs["true", "0.8"], runs["true", "0.0"]
    for k in ("max_e1", "limsup_s", "bound_s", "max_u", "valve_limited"):
        assert np.array_equal(a[k], b[k]) and np.array_equal(a[k], without[k]), k     # lumped = no friction
