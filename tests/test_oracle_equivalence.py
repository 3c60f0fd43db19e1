"""Everything the toolkit computes, against the independent NumPy oracle (tests/oracle.py).

Norm for single steps: elementwise |a - b| <= 1e-12 |b| + 2 E, where E is the derived rounding-error
bound of the double-precision step at that input (codegen.error_bound with u = 2^-53): a result that is
not determined to 1e-12 by double arithmetic itself (s cancelling to ~0 ahead of a steep tanh, by
construction in a fifth of the cases) is judged against what double arithmetic can determine. Both
sides' orders of evaluation have first-order bounds of that size, hence the factor 2 (one per side).
"""
from __future__ import annotations

import copy
import dataclasses
import re

import numpy as np
import pytest
import sympy as sp

import oracle
from conftest import PAPER, ROOT, mutate_params
from codegen.error_bound import running_error_bound
from codegen.emit import render_tree, write_tree
from codegen.functions import closed_loop_rhs, constant_values, controller_step
from codegen.loader import CController
from derivation import symbols as S
from derivation.control_law import TS, controller_step as sym_step
from derivation.params import load_params
from simulation.metrics import chattering, single_settled_s
from simulation.sil import run_sil
from test_codegen_equivalence import random_inputs
from test_step_variants import random_inputs as random_inputs_11

PRM = oracle.load(PAPER)
GAIN_NAMES = ("lambda_s", "gamma0", "gamma1", "gamma2", "h1", "h2", "eps_v", "ts")


def oracle_step(z: np.ndarray, regressor="paper", discretization="euler") -> np.ndarray:
    g = dict(zip(GAIN_NAMES, z[12:20]))
    v, s, p, G = oracle.step(*z[:5], z[5:8], z[8:12], g, regressor, discretization)
    return np.array([v, s, *p, *G])


def wide_inputs(n: int, seed: int) -> np.ndarray:
    """random_inputs with |x| up to 1e3 and, for a fifth of them, all estimates exactly zero."""
    z = random_inputs(n, seed)
    z[::5, 5:12] = 0.0
    return z


def rel(a, b, floor):
    return np.abs(a - b) / np.maximum(np.abs(b), floor)


def double_bounds(z_all: np.ndarray, regressor="paper", discretization="euler") -> np.ndarray:
    cols = [z_all[:, i:i + 1] for i in range(5)] + [z_all[:, 5:8], z_all[:, 8:12]] + \
           [z_all[:, i:i + 1] for i in range(12, 20)]
    _, E = running_error_bound(controller_step(regressor, discretization), cols, unit=2.0**-53, eta=2.0**-1075,
                               libm_units=4.0)
    return E


def close(a, b, E, rtol=1e-12) -> bool:
    return bool(np.all(np.abs(a - b) <= rtol * np.abs(b) + 2 * E))


def test_generated_double_vs_oracle():
    lib = CController(ROOT / "generated" / "c")
    z_all = wide_inputs(10_000, 11)
    loose = 0
    for z, E in zip(z_all, double_bounds(z_all)):
        rc, y = lib.step_vector(z)
        ref = oracle_step(z)
        assert rc == 0 and close(y, ref, E), (z, y, ref, E)
        loose += not close(y, ref, 0 * E)
    assert loose < 0.05 * len(z_all)     # the rounding allowance matters only in the ill-conditioned cases


def test_generated_single_vs_oracle():
    """Float C within the derived running-error bound of the oracle's (double) value, +1e-12 relative."""
    lib = CController(ROOT / "generated" / "c_f32")
    z_all = wide_inputs(10_000, 12).astype(np.float32).astype(np.float64)
    f = controller_step("paper", "euler")
    cols = [z_all[:, i:i + 1] for i in range(5)] + [z_all[:, 5:8], z_all[:, 8:12]] + \
           [z_all[:, i:i + 1] for i in range(12, 20)]
    _, bounds = running_error_bound(f, cols)
    checked = 0
    for z, bound in zip(z_all, bounds):
        rc, y = lib.step_vector(z)
        if rc == 5:
            continue
        ref = oracle_step(z)
        assert rc == 0 and np.all(np.abs(y - ref) <= bound + 1e-12 * np.abs(ref)), (z, y, ref, bound)
        checked += 1
    assert checked > 9_500


@pytest.mark.parametrize("regressor,discretization", [("paper", "euler"), ("reference", "exact")])
def test_sympy_law_vs_oracle(regressor, discretization):
    step = sym_step(regressor, discretization)
    syms = [S.x1, S.x2, S.x1d, S.x2d, S.x2d_dot, *S.p_hat, *S.g_hat, S.lambda_s, S.gamma0, S.gamma1, S.gamma2,
            S.h1, S.h2, S.eps_v, TS]
    from sympy.codegen.cfunctions import expm1
    f = sp.lambdify(syms, [step.law.v, step.law.s, *step.p_hat_next, *step.g_hat_next],
                    modules=[{"expm1": np.expm1}, "math"])
    del expm1
    z_all = random_inputs(2_000, 13)
    for z, E in zip(z_all, double_bounds(z_all, regressor, discretization)):
        got = np.array(f(*z))
        assert close(got, oracle_step(z, regressor, discretization), E)


@pytest.mark.parametrize("plant", ["linear", "nonlinear"])
@pytest.mark.parametrize("regressor", ["paper", "reference"])
def test_casadi_closed_loop_rhs_vs_oracle(plant, regressor):
    rhs = closed_loop_rhs(load_params(PAPER), plant, regressor)
    rng = np.random.default_rng(14)
    for _ in range(500):
        t = rng.uniform(0, 20)
        X = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 3), rng.uniform(0, 2, 4)])
        got = np.ravel(np.array(rhs(t, X), dtype=float))
        ref = oracle.closed_loop_rhs(PRM, t, X, plant, regressor)
        assert np.all(rel(got, ref, 1e-6) <= 1e-12), (t, X, got, ref)


IDEAL = 1e6   # V: valve limits far beyond every voltage of the run, so no valve ever clips (the paper's loop)


def ideal_valves(params, prm):
    """The params (both forms) with the valve range widened to +-IDEAL: the loop of the paper's own
    model, where u0 +- c_u u is never limited."""
    params = dataclasses.replace(params, actuator=dataclasses.replace(params.actuator, u_l_min=-IDEAL, u_l_max=IDEAL))
    prm = copy.deepcopy(prm)
    prm["actuator"].update(u_l_min=-IDEAL, u_l_max=IDEAL)
    return params, prm


@pytest.fixture(scope="module")
def paper_runs():
    """The paper's loop without valve limits (it chatters at the file's rate and is chaotic there)."""
    params, prm = ideal_valves(load_params(PAPER), PRM)
    return params, run_sil(params, "double"), oracle.simulate_sampled(prm), prm


def test_sil_double_matches_oracle_with_valves():
    """Section 5 with the file's valves: both clip u0 +- c_u u to [u_l_min, u_l_max] (the start asks for
    negative voltages), which ends the chattering; then the whole run agrees to 1e-9 of each signal's
    scale, and the valves were at a limit on a part of it (else this tests nothing about them)."""
    params = load_params(PAPER)
    sil, ref = run_sil(params, "double"), oracle.simulate_sampled(PRM)
    assert len(sil["t"]) == len(ref["t"]) == round(params.simulation.horizon / params.simulation.ts)
    for k, d in max_diff(sil, ref).items():
        assert d <= 1e-9 * max(1.0, float(np.max(np.abs(ref[k])))), (k, d)
    lo, hi = params.actuator.u_l_min, params.actuator.u_l_max
    assert np.any((sil["u_l1"] == lo) | (sil["u_l2"] == lo)) and np.all((sil["u_l1"] >= lo) & (sil["u_l1"] <= hi))


KEYS = ("x1", "x2", "v", "s", "p_hat", "g_hat")


def max_diff(a: dict, b: dict, mask=slice(None)) -> dict:
    return {k: float(np.max(np.abs(np.asarray(a[k])[mask] - np.asarray(b[k])[mask]))) for k in KEYS}


def test_sil_double_matches_oracle_without_chattering():
    """Section 5 with x1(0) = y_d(0) = 1 rad (the loop never chatters): 1e-9 on every signal over 20 s."""
    params = load_params(PAPER)
    params = dataclasses.replace(params, initial=dataclasses.replace(params.initial, x1=1.0))
    prm = copy.deepcopy(PRM)
    prm["initial"]["x1"] = 1.0
    sil, ref = run_sil(params, "double"), oracle.simulate_sampled(prm)
    assert len(sil["t"]) == len(ref["t"]) == 20_000
    assert all(d <= 1e-9 for d in max_diff(sil, ref).values()), max_diff(sil, ref)


def test_sil_double_matches_oracle_paper_scenario(paper_runs):
    """Section 5's loop as the paper models it (no valve limit). The loop at the file's rate chatters in its
    transient and is chaotic there: the oracle run against itself with x1(0) moved by one ulp, or with every result
    rounded one ulp off at random (an equally correct implementation), differs by ~1e-4 rad. So: 1e-9
    before the chattering and after the loop has contracted again (t >= 8 s), the final state to
    1e-12, and in between no more than twice the largest of those own sensitivities (the generated C
    and the oracle differ by rounding at every sample, not by one ulp once)."""
    _, sil, ref, prm0 = paper_runs
    t = ref["t"]
    assert all(d <= 1e-9 for d in max_diff(sil, ref, t < 0.05).values())
    assert all(d <= 1e-9 for d in max_diff(sil, ref, t >= 8.0).values()), max_diff(sil, ref, t >= 8.0)
    assert np.max(np.abs(sil["x_final"] - ref["x_final"])) <= 1e-12
    prm = copy.deepcopy(prm0)
    prm["initial"]["x1"] = float(np.nextafter(prm0["initial"]["x1"], np.inf))
    runs = [oracle.simulate_sampled(prm, horizon=1.0)] + [oracle.simulate_sampled(prm0, horizon=1.0, rounding_seed=k)
                                                          for k in (1, 2)]
    n = len(runs[0]["t"])
    head = {k: np.asarray(ref[k])[:n] for k in KEYS}
    owns = [max_diff(r, head) for r in runs]
    own = {k: max(o[k] for o in owns) for k in KEYS}
    gap = max_diff({k: np.asarray(sil[k])[:n] for k in KEYS}, head)
    assert min(o["x1"] for o in owns) > 1e-6        # the sensitivity is real, not an artefact
    assert all(gap[k] <= 2 * own[k] for k in ("x1", "x2", "p_hat", "g_hat")), (gap, owns)


@pytest.mark.parametrize("plant,regressor,discretization", [("nonlinear", "reference", "exact"),
                                                            ("linear", "reference", "euler")])
def test_sil_variants_match_oracle(plant, regressor, discretization):
    """The harness runs any variant (generated on demand); started on the reference, 5 s, 1e-9."""
    params = load_params(PAPER)
    params = dataclasses.replace(params, initial=dataclasses.replace(params.initial, x1=1.0))
    prm = copy.deepcopy(PRM)
    prm["initial"]["x1"] = 1.0
    sil = run_sil(params, "double", plant, regressor, discretization, horizon=5.0)
    ref = oracle.simulate_sampled(prm, plant, regressor, discretization, horizon=5.0)
    for key in ("x1", "x2", "v", "p_hat", "g_hat"):
        assert np.max(np.abs(np.asarray(sil[key]) - np.asarray(ref[key]))) <= 1e-9, key


def test_sil_single_within_tolerance(paper_runs):
    """Float C in the loop vs double C: the states within 1e-3 over the run, everything within 1e-4
    once a 1e-3 difference from the chaotic chattering transient (t < 0.25 s at 1 kHz) has had the
    time to contract tenfold at the sliding-surface rate lambda_s (metrics.single_settled_s)."""
    params, sil, _, _ = paper_runs
    single = run_sil(params, "single")
    assert np.max(np.abs(single["x1"] - sil["x1"])) <= 1e-3
    settled = single_settled_s(params, sil, 10.0)
    assert 0.25 < settled < 2.0
    late = sil["t"] >= settled
    for key in ("x1", "x2", "v", "p_hat", "g_hat"):
        assert np.max(np.abs(np.asarray(single[key])[late] - np.asarray(sil[key])[late])) <= 1e-4, key


# ---- step variants: robust 'paper' | 'sampled' x saturate false | true------------------------------

VARIANTS_11 = [("paper", False), ("sampled", False), ("paper", True), ("sampled", True)]


def variant_text(robust: str, saturate: bool) -> str:
    text = mutate_params("controller", "robust", f'"{robust}"')
    text = mutate_params("actuator", "saturate", "true" if saturate else "false", text)
    return mutate_params("scenario", "name", f'"oracle variant {robust} {saturate}"', text)


@pytest.fixture(scope="module", params=VARIANTS_11, ids=[f"{r}-{'sat' if s else 'nosat'}" for r, s in VARIANTS_11])
def variant_tree(request, tmp_path_factory):
    """A params copy selecting the variant, its generated tree (double and single) and the oracle's view."""
    robust, saturate = request.param
    tmp = tmp_path_factory.mktemp("oracle11")
    path = tmp / f"o11_{robust}_{int(saturate)}.toml"
    path.write_text(variant_text(robust, saturate))
    params = load_params(path)
    write_tree(render_tree(params), tmp / "gen")
    prm = oracle.load(path)
    assert oracle.variant(prm) == (robust, saturate)
    return {"robust": robust, "saturate": saturate, "params": params, "prm": prm, "gen": tmp / "gen",
            "lib": tmp / "lib", "constants": constant_values(params)}


def variant_inputs(n: int, seed: int) -> np.ndarray:
    """Half wide_inputs (|v| mostly far beyond any valve limit), half near the reference with small
    estimates (test_step_variants.random_inputs: |v| mostly within 0.5 V, widening capped or not)."""
    return np.concatenate([wide_inputs(n // 2, seed), random_inputs_11(n - n // 2, seed + 1)])


def variant_bounds(vt: dict, z_all: np.ndarray, unit: float, eta: float, libm_units: float | None = None):
    """codegen.error_bound's running bound of the variant's step (its constants as further inputs)."""
    c = vt["params"].controller
    f = controller_step(c.regressor, c.discretization, vt["robust"], vt["saturate"])
    cols = [z_all[:, i:i + 1] for i in range(5)] + [z_all[:, 5:8], z_all[:, 8:12]] + \
        [z_all[:, i:i + 1] for i in range(12, 20)] + [np.full((len(z_all), 1), x) for x in vt["constants"]]
    kw = {} if libm_units is None else {"libm_units": libm_units}
    return running_error_bound(f, cols, unit=unit, eta=eta, **kw)[1]


def oracle_variant_step(vt: dict, z: np.ndarray, robust=None, saturate=None) -> np.ndarray:
    """oracle.step at a layout-order input with the oracle's own constants b, eps_w, u_max of the file."""
    g = {**dict(zip(GAIN_NAMES, z[12:20])), **oracle.variant_constants(vt["prm"])}
    c = vt["prm"]["controller"]
    robust = vt["robust"] if robust is None else robust
    saturate = vt["saturate"] if saturate is None else saturate
    v, s, p, G = oracle.step(*z[:5], z[5:8], z[8:12], g, c["regressor"], c["discretization"], robust, saturate)
    return np.array([v, s, *p, *G])


def regimes(vt: dict, z: np.ndarray) -> tuple[bool, bool]:
    """(saturated, widening capped) at z, from the oracle: |v| of the law > u_max, 2 ts b (G^T w)^2 > eps_w."""
    g = {**dict(zip(GAIN_NAMES, z[12:20])), **oracle.variant_constants(vt["prm"])}
    v, _, _, w = oracle.signals(*z[:5], z[5:8], z[8:12], g, vt["prm"]["controller"]["regressor"], vt["robust"])
    gw = float(np.dot(z[8:12], w))
    return abs(v) > g["u_max"], 2 * g["ts"] * g["b"] * gw * gw > g["eps_w"]


def test_oracle_variant_constants_are_the_headers(variant_tree):
    """b, eps_w, u_max computed by the oracle from the file equal the generated header's macros."""
    header = (variant_tree["gen"] / "c" / "pam_ftc.h").read_text()
    macros = {m: float(x) for m, x in re.findall(r"#define PAM_FTC_(\w+) ([-+0-9.e]+)\n", header)}
    k = oracle.variant_constants(variant_tree["prm"])
    assert ("INPUT_GAIN_MAX" in macros) == ("EPS_W" in macros) == (variant_tree["robust"] == "sampled")
    assert ("V_MAX" in macros) == variant_tree["saturate"]
    if variant_tree["robust"] == "sampled":
        assert macros["INPUT_GAIN_MAX"] == pytest.approx(k["b"], rel=1e-15)
        assert macros["EPS_W"] == k["eps_w"]
    if variant_tree["saturate"]:
        assert macros["V_MAX"] == k["u_max"]


def test_generated_double_variant_vs_oracle(variant_tree):
    """The double C of each variant against oracle.step, 6000 steps, the norm of this module."""
    vt = variant_tree
    lib = CController(vt["gen"] / "c", build_dir=vt["lib"])
    z_all = variant_inputs(6_000, 31)
    E_all = variant_bounds(vt, z_all, 2.0**-53, 2.0**-1075, 4.0)
    loose = sat = capped = moved = 0
    for z, E in zip(z_all, E_all):
        rc, y = lib.step_vector(z)
        ref = oracle_variant_step(vt, z)
        assert rc == 0 and close(y, ref, E), (z, y, ref, E)
        loose += not close(y, ref, 0 * E)
        s_, c_ = regimes(vt, z)
        sat, capped = sat + s_, capped + c_
        moved += not close(ref, oracle_variant_step(vt, z, "paper", False), E)
    n = len(z_all)
    assert loose < 0.05 * n
    if vt["saturate"]:
        assert 0.2 * n < sat < 0.8 * n          # both regimes of the valve limit were exercised
    if vt["robust"] == "sampled":
        assert 0.1 * n < capped < 0.9 * n       # the widening both capped by eps_w and not
    if vt["robust"] == "sampled" or vt["saturate"]:
        assert moved > 0.2 * n                  # the variant computes something else than the paper's step
    else:
        assert moved == 0


def test_generated_single_variant_vs_oracle(variant_tree):
    """The float C of each variant within the running-error bound of the oracle's double value, +1e-12
    relative (the rule of test_generated_single_vs_oracle)."""
    vt = variant_tree
    lib = CController(vt["gen"] / "c_f32", build_dir=vt["lib"])
    z_all = variant_inputs(4_000, 32).astype(np.float32).astype(np.float64)
    bounds = variant_bounds(vt, z_all, 2.0**-24, 2.0**-150)
    checked = 0
    for z, bound in zip(z_all, bounds):
        rc, y = lib.step_vector(z)
        if rc == 5:
            continue
        ref = oracle_variant_step(vt, z)
        assert rc == 0 and np.all(np.abs(y - ref) <= bound + 1e-12 * np.abs(ref)), (z, y, ref, bound)
        if vt["saturate"]:
            assert abs(y[0]) <= np.float32(oracle.variant_constants(vt["prm"])["u_max"])
        checked += 1
    assert checked > 0.9 * len(z_all)


@pytest.mark.parametrize("saturate", [False, True], ids=["nosat", "sat"])
def test_sil_sampled_matches_oracle_whole_run(saturate, tmp_path):
    """Section 5 as printed (x1(0) = 3 rad) with robust 'sampled': the loop does not chatter (0
    alternations, simulation.metrics.chattering, where the paper's term has its chaotic window), so
    the bound the paper variant meets only outside that window holds over the WHOLE run: 1e-9 on every
    signal, the final state to 1e-12. With saturation (the paper's scenario is infeasible within
    0.5 V: the joint drifts away, to |x1| ~ 3e3 rad) the same, but the final state to 1e-12 relative
    to its size (measured: 8 ulp of 3343 rad); |v| <= u_max, and on every saturated sample the
    estimates only leak (anti-windup)."""
    path = tmp_path / "sampled.toml"
    path.write_text(variant_text("sampled", saturate))
    params, prm = load_params(path), oracle.load(path)
    sil = run_sil(params, "double", cache=tmp_path / "sil")
    ref = oracle.simulate_sampled(prm)
    assert sil["stopped"] is None and len(sil["t"]) == len(ref["t"]) == round(params.simulation.horizon /
                                                                             params.simulation.ts)
    assert chattering(ref)["alternations"] == 0 == chattering(sil)["alternations"]
    assert all(d <= 1e-9 for d in max_diff(sil, ref).values()), max_diff(sil, ref)
    scale = max(1.0, float(np.max(np.abs(ref["x_final"])))) if saturate else 1.0
    assert np.max(np.abs(sil["x_final"] - ref["x_final"])) <= 1e-12 * scale
    if saturate:
        u_max = oracle.variant_constants(prm)["u_max"]
        v = np.abs(sil["v"])
        assert np.max(v) <= u_max and np.mean(v == u_max) > 0.5
        on = v[:-1] == u_max                # a saturated sample k: k -> k+1 only leaks
        for key in ("p_hat", "g_hat"):
            est = np.abs(sil[key])
            assert np.all(est[1:][on] <= est[:-1][on]), key


def test_sil_shipped_joint_matches_oracle_whole_run(tmp_path):
    """The second shipped joint (params/festo-dmsp20-elbow.toml: SI, 500 Hz, robust 'sampled' with
    saturation) as it stands: no chattering, 1e-9 on every signal over the whole run, the final state
    to 1e-12, and the command within its valve limit."""
    path = ROOT / "params" / "festo-dmsp20-elbow.toml"
    params, prm = load_params(path), oracle.load(path)
    assert oracle.variant(prm) == ("sampled", True)
    sil = run_sil(params, "double", cache=tmp_path / "sil")
    ref = oracle.simulate_sampled(prm)
    assert sil["stopped"] is None and len(sil["t"]) == len(ref["t"])
    assert chattering(ref)["alternations"] == 0 == chattering(sil)["alternations"]
    assert all(d <= 1e-9 for d in max_diff(sil, ref).values()), max_diff(sil, ref)
    assert np.max(np.abs(sil["x_final"] - ref["x_final"])) <= 1e-12
    assert np.max(np.abs(sil["v"])) <= oracle.variant_constants(prm)["u_max"]
