"""The params loader: the paper's file loads; every bad value is refused with the key named."""
from __future__ import annotations

import math

import pytest

from conftest import PAPER, mutate_params, run_module
from derivation.params import ParamsError, load_params


def test_paper_values(paper_params):
    p = paper_params
    assert (p.physical.c0, p.physical.c1, p.physical.c2, p.physical.c3) == (0.9, 1.0, 1.5, 4.0)
    assert (p.physical.c_u, p.physical.b_v, p.physical.J, p.physical.r) == (1.0, 2.0, 10.0, 4.0)
    assert (p.physical.u0, p.physical.l0) == (0.5, 20.0)
    g = p.gains
    assert (g.lambda_s, g.gamma0, g.gamma1, g.gamma2, g.h1, g.h2, g.eps_v) == (2, 10, 5, 5, 2, 2, 0.1)
    assert (p.initial.x1, p.initial.x2) == (3.0, 0.0)
    assert math.isclose(p.reference.omega, 0.4 * math.pi)
    assert (p.fault.rho_inf, p.fault.rho_amp, p.fault.rho_rate, p.fault.rho_min) == (0.6, 0.4, 0.5, 0.6)
    assert (p.fault.phi_min, p.fault.phi_max) == (-0.5, 0.5)
    assert (p.disturbance.a_sin, p.disturbance.a_sgn) == (0.5, 0.1)
    assert p.simulation.ts == 0.001
    assert p.controller.regressor == "paper" and p.controller.discretization == "euler"
    assert len(p.sha256) == 64


def test_params_are_frozen(paper_params):
    with pytest.raises(AttributeError):
        paper_params.gains.gamma0 = 1.0  # type: ignore[misc]


BAD = [
    # (section, key, literal or None for missing, text the message must contain)
    ("gains", "gamma0", None, "gains.gamma0"),
    ("physical", "J", '"ten"', "must be a number"),
    ("physical", "J", "true", "must be a number"),
    ("physical", "c1", "nan", "must be finite"),
    ("physical", "c2", "inf", "must be finite"),
    ("physical", "J", "0.0", "physical.J = 0.0: must be > 0"),
    ("physical", "J", "-1.0", "must be > 0"),
    ("fault", "rho_min", "0.0", "0 < rho_min <= 1"),
    ("fault", "rho_min", "-0.2", "0 < rho_min <= 1"),
    ("fault", "rho_min", "1.5", "0 < rho_min <= 1"),
    ("fault", "rho_min", "0.9", "must not exceed inf rho(t)"),
    ("gains", "eps_v", "0.0", "gains.eps_v = 0.0: must be > 0"),
    ("gains", "eps_v", "-0.1", "must be > 0"),
    ("simulation", "ts", "0.0", "simulation.ts = 0.0: must be > 0"),
    ("simulation", "ts", "-0.001", "must be > 0"),
    ("initial", "p_hat", "[0.0, 0.0]", "must be a list of 3 numbers"),
    ("initial", "g_hat", "[0.0, 0.0, 0.0, nan]", "must be finite"),
    ("controller", "regressor", '"magic"', "must be one of 'paper', 'reference'"),
    ("controller", "discretization", '"rk4"', "must be one of 'euler', 'exact'"),
    ("fault", "phi_seed", "1.5", "must be an integer"),
]
BAD += [("gains", k, "0.0", f"gains.{k} = 0.0: must be > 0")
        for k in ("lambda_s", "gamma0", "gamma1", "gamma2", "h1", "h2")]
BAD += [("gains", k, "-2.0", f"gains.{k} = -2.0: must be > 0")
        for k in ("lambda_s", "gamma0", "gamma1", "gamma2", "h1", "h2")]


@pytest.mark.parametrize("section,key,literal,message", BAD)
def test_bad_value_names_key(tmp_path, section, key, literal, message):
    f = tmp_path / "bad.toml"
    f.write_text(mutate_params(section, key, literal))
    with pytest.raises(ParamsError) as err:
        load_params(f)
    assert message in str(err.value)
    assert err.value.key == f"{section}.{key}"


def test_unknown_key_and_section(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(PAPER.read_text() + "\n[gains2]\nx = 1\n")
    with pytest.raises(ParamsError, match=r"\[gains2\].*unknown section"):
        load_params(f)
    f.write_text(mutate_params("gains", "gamma0", "10.0\ngamma9 = 1.0"))
    with pytest.raises(ParamsError, match="gains.gamma9.*unknown key"):
        load_params(f)


def test_not_toml_and_missing_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("this is [not toml")
    with pytest.raises(ParamsError, match="not valid TOML"):
        load_params(f)
    with pytest.raises(ParamsError, match="cannot be read"):
        load_params(tmp_path / "absent.toml")


@pytest.mark.parametrize("section,key,literal,message", BAD[:: 4])
def test_cli_exit_2_nothing_written(tmp_path, section, key, literal, message):
    f = tmp_path / "bad.toml"
    f.write_text(mutate_params(section, key, literal))
    out = tmp_path / "out"
    res = run_module("derivation", "--params", str(f), "--out", str(out))
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and f"{section}.{key}" in res.stderr
    assert not out.exists()


def test_wrong_control_direction_refused(tmp_path):
    """c3 = -10 makes c1 eps0^2 + c2 eps0 + c3 < 0, hence omega2 < 0 and eta < 0: refused, not silent."""
    f = tmp_path / "flip.toml"
    f.write_text(mutate_params("physical", "c3", "-10.0"))
    out = tmp_path / "out"
    res = run_module("derivation", "--params", str(f), "--out", str(out))
    assert res.returncode == 2
    assert "eta = rho_min*omega2" in res.stderr and "is not > 0" in res.stderr
    assert not out.exists()
