"""The step variants end to end: robust 'paper' | 'sampled' x saturate false | true.

For each variant (a params copy in tmp): the generated C compiles under the strict flags in both
precisions; the double build computes bit for bit what the CasADi step of the same program
computes, the single build stays within codegen.error_bound's running bound; with saturation
|out.v| <= PAM_FTC_V_MAX always and a saturated sample only decays the estimates; with
robust 'sampled' the robust term's slope at s = 0 is g^2/eps_s, capped by eps_w; the C API test
program passes on a sampled + saturated tree; params/paper.toml's tree stays byte-identical.
"""
from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np
import pytest

import oracle
from conftest import ROOT, mutate_params, run_module
from codegen.emit import render_tree, write_tree
from codegen.error_bound import running_error_bound
from codegen.functions import constant_values, controller_step, controller_step_split
from codegen.loader import CController
from derivation.params import load_params
from test_codegen_c import SANITIZE, STRICT, TEST_API, run

N = 2000
# (robust, saturate, regressor, discretization): the four combinations on the paper's law, and
# the other regressor / discretization where they add a code path (exact leakage with the gate)
VARIANTS = [("paper", False, "paper", "euler"), ("sampled", False, "paper", "euler"),
            ("paper", True, "paper", "euler"), ("sampled", True, "paper", "euler"),
            ("sampled", False, "reference", "exact"), ("sampled", True, "reference", "exact"),
            ("paper", True, "paper", "exact")]
IDS = [f"{r}-{'sat' if s else 'nosat'}-{g}-{d}" for r, s, g, d in VARIANTS]


def _params_text(robust: str, saturate: bool, regressor: str, discretization: str) -> str:
    text = mutate_params("controller", "robust", f'"{robust}"')
    text = mutate_params("actuator", "saturate", "true" if saturate else "false", text)
    text = mutate_params("controller", "regressor", f'"{regressor}"', text)
    text = mutate_params("controller", "discretization", f'"{discretization}"', text)
    return mutate_params("scenario", "name", f'"step variant {robust} {saturate}"', text)


@pytest.fixture(scope="module", params=VARIANTS, ids=IDS)
def variant(request, tmp_path_factory):
    robust, saturate, regressor, discretization = request.param
    tmp = tmp_path_factory.mktemp("v11")
    path = tmp / f"v_{robust}_{int(saturate)}_{regressor}_{discretization}.toml"
    path.write_text(_params_text(*request.param))
    params = load_params(path)
    out = tmp / "gen"
    write_tree(render_tree(params), out)
    return {"params": params, "out": out, "tmp": tmp, "robust": robust, "saturate": saturate,
            "f": controller_step(regressor, discretization, robust, saturate),
            "split": controller_step_split(regressor, discretization, robust, saturate),
            "constants": constant_values(params)}


def random_inputs(n: int, seed: int) -> np.ndarray:
    """Layout-order step inputs: half spread over many magnitudes (v mostly beyond any limit), half
    near the reference with small estimates (|v| mostly within 0.5 V), s ~ 0 on a fifth."""
    rng = np.random.default_rng(seed)

    def signed(lo, hi, shape):
        return rng.choice([-1.0, 1.0], shape) * 10.0 ** rng.uniform(lo, hi, shape)

    z = np.empty((n, 20))
    z[:, 0:5] = signed(-8, 3, (n, 5))
    z[:, 5:12] = signed(-8, 2, (n, 7))
    z[:, 12:19] = 10.0 ** rng.uniform(-3, 2, (n, 7))
    z[:, 19] = 10.0 ** rng.uniform(-5, -1, n)
    small = rng.random(n) < 0.5
    k = int(small.sum())
    z[small, 0:2] = rng.uniform(-0.3, 0.3, (k, 2))
    z[small, 2:4] = z[small, 0:2] + rng.uniform(-0.01, 0.01, (k, 2))
    z[small, 4] = rng.uniform(-1, 1, k)
    z[small, 5:12] = rng.uniform(-0.2, 0.2, (k, 7))
    z[small, 12:19] = 10.0 ** rng.uniform(-1, 0.5, (k, 7))
    z[small, 19] = 10.0 ** rng.uniform(-4, -2, k)
    zero = rng.random((n, 7)) < 0.1
    z[:, 5:12][zero] = 0.0
    near = rng.random(n) < 0.2
    z[near, 3] = z[near, 1] + z[near, 12] * (z[near, 0] - z[near, 2]) + signed(-12, -6, near.sum())
    return z


def _call(f: ca.Function, z: np.ndarray, constants: list[float], *held: float) -> np.ndarray:
    args = [*z[:5].tolist(), z[5:8], z[8:12], *z[12:20].tolist(), *constants, *held]
    return np.concatenate([np.ravel(np.array(o, dtype=float)) for o in f.call(args)])


def _v_raw(v, z: np.ndarray) -> float:
    """v before the valve limit, from the split step (tanh and sigma fed as the step computes them)."""
    split, c = v["split"], v["constants"]
    flat = np.cumsum([0] + [split.numel_out(i) for i in range(split.n_out())])
    at = {name: int(flat[i]) for i, name in enumerate(split.name_out())}
    arg = _call(split, z, c, 0.0, 1.0)[at["tanh_arg"]]          # depends on no held value
    t = float(ca.tanh(ca.DM(arg)))
    return float(_call(split, z, c, t, 1.0)[at["v_raw"]])


def test_strict_compile_both_precisions(variant):
    for build in ("c", "c_f32"):
        run(["gcc", *STRICT, "-O2", "-c", variant["out"] / build / "pam_ftc.c", "-o", variant["tmp"] / f"{build}.o"])
        header = (variant["out"] / build / "pam_ftc.h").read_text()
        assert ("#define PAM_FTC_EPS_W" in header) == (variant["robust"] == "sampled")
        assert ("#define PAM_FTC_INPUT_GAIN_MAX" in header) == (variant["robust"] == "sampled")
        assert ("#define PAM_FTC_V_MAX" in header) == variant["saturate"]
        assert ("eps_s = eps_v + min(" in header) == (variant["robust"] == "sampled")
        assert ("out->v = min(max(v, -u_max), u_max)" in header) == variant["saturate"]
        if build == "c_f32":   # the macros are printed in the build's precision
            for value in re.findall(r"#define PAM_FTC_(?:INPUT_GAIN_MAX|EPS_W|V_MAX) (\S+)", header):
                assert value.endswith("f")


def test_macros_are_the_params_values(variant):
    """b = rho_bar * sup of (1)-(4)'s input gain (the oracle's), eps_w, u_max = min(u0 - u_l_min, u_l_max - u0)/c_u, as the double header prints them."""
    p = variant["params"]
    header = (variant["out"] / "c" / "pam_ftc.h").read_text()
    macros = {m: float(x) for m, x in re.findall(r"#define (PAM_FTC_\w+) ([-+0-9.e]+)\n", header)}
    if variant["robust"] == "sampled":
        assert macros["PAM_FTC_INPUT_GAIN_MAX"] == pytest.approx(oracle.variant_constants(oracle.load(p.path))["b"],
                                                                 rel=1e-15)
        assert macros["PAM_FTC_EPS_W"] == p.controller.eps_w
    if variant["saturate"]:
        ph, a = p.physical, p.actuator
        assert macros["PAM_FTC_V_MAX"] == min(ph.u0 - a.u_l_min, a.u_l_max - ph.u0) / ph.c_u == 0.5


def test_double_bit_equal_and_single_within_bound(variant):
    f, c = variant["f"], variant["constants"]
    double = CController(variant["out"] / "c", build_dir=variant["tmp"] / "lib")
    single = CController(variant["out"] / "c_f32", build_dir=variant["tmp"] / "lib")
    z_all = random_inputs(N, 5).astype(np.float32).astype(np.float64)
    cols = [z_all[:, i:i + 1] for i in range(5)] + [z_all[:, 5:8], z_all[:, 8:12]] + \
        [z_all[:, i:i + 1] for i in range(12, 20)] + [np.full((N, 1), x) for x in c]
    values, bounds = running_error_bound(f, cols)
    ratios, checked = [], 0
    for z, val, bound in zip(z_all, values, bounds):
        rc64, y64 = double.step_vector(z)
        assert rc64 == 0
        ref = _call(f, z, c)
        assert np.array_equal(y64, ref), (z, y64, ref)          # the same operations, the same bits
        assert np.allclose(val, y64, rtol=1e-13, atol=0)       # the NumPy walk reproduces the double C
        rc32, y32 = single.step_vector(z)
        if rc32 != 0:
            assert rc32 == 5
            continue
        checked += 1
        assert np.all(np.abs(y32 - y64) <= bound), (z, y32, y64, bound)
        fin = np.isfinite(bound) & (bound > 0)
        ratios.append(float(np.max(np.abs(y32 - y64)[fin] / bound[fin], initial=0.0)))
    assert checked > 0.9 * N
    assert max(ratios) > 0.01    # the bound is not vacuous


def _decayed(z: np.ndarray, dtype, euler: bool) -> np.ndarray:
    """The estimates after one sample of leakage only: Euler (1 - (gamma ts) h) x in the generated
    step's order and the build's arithmetic; exact e^{-h gamma ts} x (in double)."""
    x = z[5:12].astype(dtype)
    gamma = np.array([z[14]] * 3 + [z[15]] * 4, dtype)
    h = np.array([z[16]] * 3 + [z[17]] * 4, dtype)
    ts = dtype(z[19])
    if euler:
        return (dtype(1.0) - (gamma * ts) * h) * x
    return x.astype(float) * np.exp(-(h.astype(float) * gamma.astype(float) * float(ts)))


def _near_decay(y: np.ndarray, dec: np.ndarray, z: np.ndarray, dtype) -> bool:
    """Exact leakage x + m x, m = expm1(-h gamma ts): a few rounding units of |x| (m's own error is not
    cancelled by 1 + m), plus expm1's in the single build."""
    eps = float(np.finfo(dtype).eps)
    return bool(np.all(np.abs(y - dec) <= 4 * eps * np.abs(z[5:12]) + 8 * eps * np.abs(dec)))


def test_saturation_limits_v_and_stops_the_adaptation(variant):
    """With saturation: |out.v| <= PAM_FTC_V_MAX in both builds on every sample; on a saturated sample
    out.v = +-u_max and the estimates are exactly the decayed ones; on any other, out.v and the
    estimates are bit for bit those of the same law without saturation. Without: v is not limited."""
    p = variant["params"]
    euler = p.controller.discretization == "euler"
    z_all = random_inputs(N, 9).astype(np.float32).astype(np.float64)
    double = CController(variant["out"] / "c", build_dir=variant["tmp"] / "lib")
    if not variant["saturate"]:
        assert max(abs(double.step_vector(z)[1][0]) for z in z_all[:200]) > 10.0
        return
    u_max = variant["constants"][-1]
    free_f = controller_step(p.controller.regressor, p.controller.discretization, variant["robust"], False)
    free_c = constant_values(p, variant["robust"], False)
    n_sat = n_free = 0
    for z in z_all:
        rc, y = double.step_vector(z)
        assert rc == 0 and abs(y[0]) <= u_max
        v_raw = _v_raw(variant, z)
        if abs(v_raw) > u_max:
            n_sat += 1
            assert y[0] == math.copysign(u_max, v_raw)
            dec = _decayed(z, np.float64, euler)
            assert (np.array_equal(y[2:], dec) if euler else _near_decay(y[2:], dec, z, np.float64)), z
        else:
            n_free += 1
            assert np.array_equal(y, _call(free_f, z, free_c)), z
    assert n_sat > 200 and n_free > 200     # both regimes were exercised
    single, lim = CController(variant["out"] / "c_f32", build_dir=variant["tmp"] / "lib"), float(np.float32(u_max))
    n_sat32 = 0
    for z in z_all:
        rc, y = single.step_vector(z)
        if rc != 0:
            assert rc == 5
            continue
        assert abs(y[0]) <= lim
        if abs(y[0]) == lim and abs(_v_raw(variant, z)) > 1.001 * u_max:   # saturated in both precisions
            n_sat32 += 1
            dec = _decayed(z, np.float32, euler)
            assert (np.array_equal(y[2:].astype(np.float32), dec) if euler
                    else _near_decay(y[2:], dec, z, np.float32)), z
    assert n_sat32 > 200


def test_sampled_width_caps_the_slope(variant):
    """robust 'sampled': with g = G_hat^T w, the robust term's slope at s = 0 measured on the double C
    is g^2/eps_s, eps_s = eps_v + min(2 ts b g^2, eps_w): below 1/(2 ts b) while the widening is not
    capped, g^2/(eps_v + eps_w) beyond; 'paper' keeps g^2/eps_v."""
    lib = CController(variant["out"] / "c", build_dir=variant["tmp"] / "lib")
    g_ = variant["params"].gains
    ts = variant["params"].simulation.ts
    b = constant_values(variant["params"], "sampled", False)[0]
    eps_w = variant["params"].controller.eps_w
    capped = 0
    for g in 10.0 ** np.linspace(-1, 5, 25):
        eps_s = g_.eps_v + min(2 * ts * b * g * g, eps_w) if variant["robust"] == "sampled" else g_.eps_v
        delta = 1e-3 * eps_s / (g * g + g_.gamma0 * eps_s)        # |v| stays tiny: inside any limit
        vs, ss = [], []
        for sgn in (1.0, -1.0):
            x1 = 0.1
            z = np.array([x1, 0.0, x1 - sgn * delta / g_.lambda_s, 0.0, 0.0, 0, 0, 0, g, 0, 0, 0,
                          g_.lambda_s, g_.gamma0, g_.gamma1, g_.gamma2, g_.h1, g_.h2, g_.eps_v, ts])
            rc, y = lib.step_vector(z)
            assert rc == 0 and abs(y[0]) < 0.01
            vs.append(y[0])
            ss.append(y[1])
        slope = -(vs[0] - vs[1]) / (ss[0] - ss[1]) - g_.gamma0     # -dv_r/ds at s = 0
        assert slope == pytest.approx(g * g / eps_s, rel=1e-6)
        if variant["robust"] == "sampled":
            assert slope <= max(1 / (2 * ts * b), g * g / (g_.eps_v + eps_w)) * (1 + 1e-6)
            if 2 * ts * b * g * g <= eps_w:
                assert slope < 1 / (2 * ts * b)
            else:
                capped += 1
                assert slope == pytest.approx(g * g / (g_.eps_v + eps_w), rel=1e-6)
    assert variant["robust"] == "paper" or capped > 3


def test_api_program_on_a_sampled_saturated_tree(tmp_path):
    """tests/c/test_api.c, plain and sanitized, against both builds of a sampled + saturated tree."""
    path = tmp_path / "ss.toml"
    path.write_text(_params_text("sampled", True, "paper", "euler"))
    out = tmp_path / "gen"
    write_tree(render_tree(load_params(path)), out)
    for build in ("c", "c_f32"):
        for flags in (["-O2"], SANITIZE):
            exe = tmp_path / f"api_{build}_{len(flags)}"
            run(["gcc", *STRICT, "-Wno-float-equal", *flags, "-I", out / build, TEST_API, out / build / "pam_ftc.c", "-o", exe, "-lm"])
            proc = run([exe], cwd=tmp_path)
            assert "all checks passed" in proc.stdout and "robust sampled, saturated" in proc.stdout


def test_reference_tree_is_unchanged():
    """params/paper.toml (robust paper, no saturation): the committed tree is what the generator writes."""
    res = run_module("codegen", "--check")
    assert res.returncode == 0, res.stdout[-2000:]
    for build in ("c", "c_f32"):
        text = "".join((ROOT / "generated" / build / name).read_text() for name in ("pam_ftc.h", "pam_ftc.c"))
        assert "PAM_FTC_V_MAX" not in text and "PAM_FTC_EPS_W" not in text and "sigma" not in text


def test_constant_values_follow_the_params(tmp_path):
    """u_max and b move with the params file's actuator range, c_u and fault bound."""
    from derivation.scenario import scenario_values
    text = _params_text("sampled", True, "paper", "euler")
    text = mutate_params("actuator", "u_l_max", "2.0", text)          # u0 - u_l_min = 0.5 is now the smaller
    text = mutate_params("physical", "c_u", "2.0", text)
    text = mutate_params("fault", "rho_amp", "0.9", text)             # rho(0) = 1.5 > 1
    path = tmp_path / "k.toml"
    path.write_text(text)
    params = load_params(path)
    b, eps_w, u_max = constant_values(params)
    assert u_max == 0.25 and eps_w == params.controller.eps_w
    prm = oracle.load(path)
    assert b == pytest.approx(1.5 * max(oracle.input_gain(prm, 0.0), oracle.input_gain(prm, oracle.operating_angle(prm))),
                              rel=1e-15)
    assert b > 1.5 * scenario_values(params).omega2      # c1 > 0: the gain grows away from theta = 0
    assert constant_values(params, "paper", False) == []


def test_generation_refuses_bad_constants():
    """A variant constant outside the proof's assumptions stops generation."""
    from codegen.certify import CertificationError, check_constants
    with pytest.raises(CertificationError, match="eps_w"):
        check_constants({"eps_w": 2.0**101})
    with pytest.raises(CertificationError, match="u_max"):
        check_constants({"u_max": 1e-50})              # rounds to 0 in float
    check_constants({"input_gain_max": 3.0, "eps_w": 0.0, "u_max": 0.5})


def test_header_names_its_variant_and_origin():
    """Macros firmware can log at boot: the variant, the generator version and the params file's SHA-256."""
    from codegen.emit import GENERATOR_VERSION, render_tree
    for robust, saturate in (("paper", False), ("sampled", True)):
        import tempfile
        from pathlib import Path
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "v.toml"
            path.write_text(_params_text(robust, saturate, "paper", "euler"))
            params = load_params(path)
            for folder in ("c", "c_f32"):
                h = render_tree(params)[f"{folder}/pam_ftc.h"]
                assert f'#define PAM_FTC_ROBUST "{robust}"' in h
                assert f"#define PAM_FTC_SATURATE {int(saturate)}" in h
                assert f'#define PAM_FTC_GENERATOR_VERSION "{GENERATOR_VERSION}"' in h
                assert f'#define PAM_FTC_PARAMS_SHA256 "{params.sha256}"' in h
