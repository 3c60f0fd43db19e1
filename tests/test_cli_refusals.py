"""Every invalid params file and every unusable --out is refused by every CLI the same way.

The table BAD_FILES is the operator's view: (case, how the reference file is changed, what the
message must name). Each case runs through every tool of TOOLS in-process (the same main() that
`python -m ...` runs, wrapped as __main__ wraps it): exit 2, one line on stderr of at most
MESSAGE_MAX characters after the tool's name, the key and the rule in it, no traceback, and nothing
written. A few cases also run as real processes, for the exit status the shell sees.
"""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import PAPER, ROOT, mutate_params
from derivation.cli import guarded
from derivation.params import MESSAGE_MAX


def _script(path: Path):
    name = path.stem + "_under_test"
    if name not in sys.modules:   # registered before it runs: dataclasses look their module up there
        spec = importlib.util.spec_from_file_location(name, path)
        sys.modules[name] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules[name])
    return sys.modules[name].main


def _mod(name: str):
    return lambda argv: importlib.import_module(name).main(argv)


# tool -> (main, argv for a params file and an output folder that must stay absent)
TOOLS = {
    "derivation": (_mod("derivation.__main__"), lambda f, out: ["--params", f, "--out", out]),
    "codegen": (_mod("codegen.__main__"), lambda f, out: ["--params", f, "--out", out]),
    "simulation": (_mod("simulation.__main__"), lambda f, out: ["--params", f, "--out", out]),
    "campaign": (_mod("simulation.campaign"), lambda f, out: ["--params", f, "--out", out, "--quiet"]),
    "firmware build": (_mod("firmware.__main__"), lambda f, out: ["build", "--params", f, "--out", out]),
    "firmware pil": (_mod("firmware.__main__"), lambda f, out: ["pil", "--params", f, "--out", out]),
    "bench": (_mod("bench.__main__"), lambda f, out: ["--params", f, "--out", str(Path(out) / "bench.json")]),
    "fuzz": (lambda argv: _script(ROOT / "fuzz" / "run.py")(argv), lambda f, out: ["--params", f, "--build-dir", out]),
    "cppcheck": (lambda argv: _script(ROOT / "tools" / "cppcheck_report.py")(argv),
                 lambda f, out: ["--params", f, "--json", str(Path(out) / "x.json")]),
}

BIG_LIST = "[" + ", ".join(["0.0"] * 200_000) + "]"

# (case id, section, key, TOML literal or None to drop the line, text the message must contain)
BAD_FILES = [
    ("eta<0 c_u", "physical", "c_u", "-1.0", "derived eta = rho_min*omega2"),
    ("eta=0 c0", "physical", "c0", "0.0", "derived eta = rho_min*omega2"),
    ("eta<0 c3", "physical", "c3", "-10.0", "is not > 0"),
    ("J 10^400 int", "physical", "J", "1" + "0" * 400, "overflows a double"),
    ("J 1e308", "physical", "J", "1e308", "physical.J = 1e+308: must be 0 or of magnitude"),
    ("r 1e13", "physical", "r", "1e13", "physical.r"),
    ("gamma0 1e39", "gains", "gamma0", "1e39", "gains.gamma0 = 1e+39: rounds to inf in the single-precision"),
    ("ts 1e308", "simulation", "ts", "1e308", "simulation.ts = 1e+308: rounds to inf"),
    ("eps_v 1e-50", "gains", "eps_v", "1e-50", "gains.eps_v = 1e-50: rounds to 0 in the single-precision"),
    ("lambda_s 1e-45", "gains", "lambda_s", "1e-45", "rounds to 0"),
    ("p_hat 1e39", "initial", "p_hat", "[1e39, 0.0, 0.0]", "initial.p_hat = 1e+39: rounds to inf"),
    ("horizon<ts", "simulation", "horizon", "0.0005", "simulation.horizon = 0.0005: must be >= simulation.ts"),
    ("campaign horizon<ts", "campaign", "horizon", "0.0001", "campaign.horizon = 0.0001: must be >= simulation.ts"),
    ("horizon 1e9", "simulation", "horizon", "1e9", "samples exceeds"),
    ("phi_seed -1", "fault", "phi_seed", "-1", "fault.phi_seed = -1: must be an integer in [0, 2^64 - 1]"),
    ("campaign seed -5", "campaign", "seed", "-5", "campaign.seed = -5"),
    ("phi_seed 1.5", "fault", "phi_seed", "1.5", "must be an integer"),
    ("eps0 -0.1", "physical", "eps0", "-0.1", "physical.eps0 = -0.1: must satisfy 0 <= eps0 < 1"),
    ("eps0 1", "physical", "eps0", "1.0", "must satisfy 0 <= eps0 < 1"),
    ("p_hat 200000", "initial", "p_hat", BIG_LIST, "(200000 entries): must be a list of 3 numbers"),
    ("gamma0 missing", "gains", "gamma0", None, "gains.gamma0 = (missing): required (V s/rad)"),
    ("J string", "physical", "J", '"ten"', 'physical.J = "ten": must be a number'),
    ("J bool", "physical", "J", "true", "physical.J = true: must be a number"),
    ("c1 nan", "physical", "c1", "nan", "physical.c1 = nan: must be finite"),
    ("c2 inf", "physical", "c2", "inf", "physical.c2 = inf: must be finite"),
    ("J 0", "physical", "J", "0.0", "physical.J = 0.0: must be > 0"),
    ("rho_min 0", "fault", "rho_min", "0.0", "0 < rho_min <= 1"),
    ("rho_min 1.5", "fault", "rho_min", "1.5", "0 < rho_min <= 1"),
    ("rho_min > inf rho", "fault", "rho_min", "0.9", "must not exceed inf rho(t)"),
    ("phi_min > phi_max", "fault", "phi_min", "0.6", "fault.phi_min = 0.6: must be <= fault.phi_max"),
    ("eps_v < 0", "gains", "eps_v", "-0.1", "gains.eps_v = -0.1: must be > 0"),
    ("ts 0", "simulation", "ts", "0.0", "simulation.ts = 0.0: must be > 0"),
    ("regressor", "controller", "regressor", '"magic"', "must be one of 'paper', 'reference'"),
    ("discretization", "controller", "discretization", '"rk4"', "must be one of 'euler', 'exact'"),
    ("omega < 0", "reference", "omega_over_pi", "-0.4", "reference.omega_over_pi = -0.4: must be >= 0"),
    ("scenarios 0", "campaign", "scenarios", "0", "campaign.scenarios = 0: must be in [1, 1000000]"),
    ("scenarios 1e9", "campaign", "scenarios", "1000000000", "campaign.scenarios = 1000000000"),
    ("rho profile", "campaign", "rho_profiles", '["sudden"]', "must be a non-empty list of"),
    ("amplitude lo>hi", "campaign", "amplitude", "[1.0, 0.5]", "campaign.amplitude = [1.0, 0.5]: must be [lo, hi]"),
    ("rho_period 0", "campaign", "rho_period", "[0.0, 1.0]", "with lo > 0"),
    ("phi_period 0", "campaign", "phi_period", "0.0", "campaign.phi_period = 0.0: must be > 0"),
    ("x1_0 short", "campaign", "x1_0", "[0.0]", "must be a list of 2 numbers"),
    ("phi table", "campaign", "phi_period", "1e-5", "campaign.phi_period = 1e-05: the 'piecewise' profile needs"),
    ("robust", "controller", "robust", '"smooth"', "controller.robust = \"smooth\": must be one of 'paper', 'sampled'"),
    ("eps_w < 0", "controller", "eps_w", "-1.0", "controller.eps_w = -1.0: must be >= 0"),
    ("valve range", "actuator", "u_l_max", "0.0", "actuator.u_l_min = 0.0: must be < actuator.u_l_max"),
    ("bias outside", "actuator", "u_l_max", "0.4", "physical.u0 = 0.5: the valves' bias must lie inside"),
    ("saturate", "actuator", "saturate", "1", "actuator.saturate = 1: must be true or false"),
    ("length unit", "scenario", "length_unit", '"furlong"', "must be one of 'm', 'cm'"),
    ("paper flag", "scenario", "paper_section5", '"yes"', "must be true or false"),
    ("empty name", "scenario", "name", '""', "must be a printable name"),
]


def _bad_file(tmp: Path, section: str, key: str, literal: str | None) -> Path:
    f = tmp / "bad.toml"
    f.write_text(mutate_params(section, key, literal))
    return f


def _assert_refused(rc: int, err: str, tool: str, must: str, out: Path) -> None:
    lines = [x for x in err.splitlines() if x.strip()]
    assert rc == 2, f"{tool}: exit {rc}, stderr: {err[:500]}"
    assert "Traceback" not in err
    assert len(lines) == 1, f"{tool}: expected one line, got {len(lines)}: {err[:500]}"
    assert "error:" in lines[0]
    message = lines[0].split("error: ", 1)[1]
    assert len(message) <= MESSAGE_MAX + len("; nothing written"), (len(message), message[:400])
    assert must in lines[0], f"{tool}: {must!r} not in {lines[0]!r}"
    assert not out.exists(), f"{tool} wrote {out}"


@pytest.mark.parametrize("tool", sorted(TOOLS))
@pytest.mark.parametrize("case,section,key,literal,must", BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_bad_params_refused_by_every_tool(tmp_path, capsys, tool, case, section, key, literal, must):
    f = _bad_file(tmp_path, section, key, literal)
    main, argv = TOOLS[tool]
    out = tmp_path / "out"
    rc = guarded(tool, main, argv(str(f), str(out)))
    captured = capsys.readouterr()
    _assert_refused(rc, captured.err, tool, must, out)


OTHER_BAD_FILES = [
    ("unknown section", PAPER.read_text() + "\n[gains2]\nx = 1\n", "[gains2] = \"...\": unknown section"),
    ("unknown key", mutate_params("gains", "gamma0", "10.0\ngamma9 = 1.0"), "gains.gamma9 = 1.0: unknown key"),
    ("not toml", "this is [not toml", "is not valid TOML"),
    ("not utf-8", b"\xff\xfe[physical]".decode("latin-1"), "is not valid TOML"),
]


@pytest.mark.parametrize("tool", sorted(TOOLS))
@pytest.mark.parametrize("case,text,must", OTHER_BAD_FILES, ids=[c[0] for c in OTHER_BAD_FILES])
def test_broken_files_refused_by_every_tool(tmp_path, capsys, tool, case, text, must):
    f = tmp_path / "bad.toml"
    f.write_bytes(text.encode("latin-1") if case == "not utf-8" else text.encode())
    main, argv = TOOLS[tool]
    out = tmp_path / "out"
    rc = guarded(tool, main, argv(str(f), str(out)))
    _assert_refused(rc, capsys.readouterr().err, tool, must, out)


@pytest.mark.parametrize("tool", sorted(TOOLS))
def test_missing_file_refused(tmp_path, capsys, tool):
    main, argv = TOOLS[tool]
    out = tmp_path / "out"
    rc = guarded(tool, main, argv(str(tmp_path / "absent.toml"), str(out)))
    _assert_refused(rc, capsys.readouterr().err, tool, "cannot be read (No such file or directory)", out)


# Tools whose --out is a folder (bench writes one JSON file: its --out is that file's path).
FOLDER_OUT = ["derivation", "codegen", "simulation", "campaign", "firmware build", "firmware pil", "fuzz"]


@pytest.mark.parametrize("tool", FOLDER_OUT)
@pytest.mark.parametrize("where", ["a file", "below a file", "unwritable"])
def test_unusable_out_refused(tmp_path, capsys, tool, where):
    main, argv = TOOLS[tool]
    afile = tmp_path / "taken"
    afile.write_text("keep me\n")
    out = {"a file": afile, "below a file": afile / "sub", "unwritable": Path("/proc/pam-ftc-test/out")}[where]
    rc = guarded(tool, main, argv(str(PAPER), str(out)))
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err[:500]
    assert ("is a file" if where != "unwritable" else "cannot be written") in err
    assert afile.read_text() == "keep me\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


@pytest.mark.parametrize("module", ["derivation", "codegen", "simulation", "simulation.campaign", "firmware", "bench"])
def test_real_process_exit_status(tmp_path, module):
    """The shell sees exit 2 and one line, for a file whose refusal needs the derivation (eta <= 0)."""
    f = _bad_file(tmp_path, "physical", "c_u", "-1.0")
    out = tmp_path / "out"
    args = ["build"] if module == "firmware" else []
    args += ["--params", str(f), "--out", str(out / "bench.json") if module == "bench" else str(out)]
    res = subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, capture_output=True, text=True, timeout=300)
    _assert_refused(res.returncode, res.stderr, module, "derived eta = rho_min*omega2", out)


def test_table_is_large_enough():
    assert len(BAD_FILES) + len(OTHER_BAD_FILES) + 1 >= 40
