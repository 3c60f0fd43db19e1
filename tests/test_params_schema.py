"""The params schema (derivation/schema.py) as a new user meets it: defaults for every key a joint's
physics, gains, reference and simulation do not need, files of earlier schemas that still load, refusals
that name the unit and meaning or the intended key, a template that round-trips, and a README table
that agrees with the validator key for key."""
from __future__ import annotations

import dataclasses
import math
import re

import pytest

from conftest import PAPER, ROOT, mutate_params
from derivation.params import MESSAGE_MAX, ParamsError, load_params, section_defaults
from derivation.report import default_lines, defaults_section
from derivation.schema import REQUIRED, REQUIRED_SECTIONS, SECTIONS, Derived, NoDefault, keys_of
from derivation.template import keys_table, readme_table, template

FIXTURES = sorted((ROOT / "tests" / "fixtures" / "params").glob("*.toml"))
SHIPPED = [PAPER, ROOT / "params" / "festo-dmsp20-elbow.toml"]
MINIMAL = ROOT / "tests" / "fixtures" / "params" / "2026-12-18-minimal.toml"
SECTION_NAMES = list(SECTIONS)


def _sections(p) -> dict:
    return {n: getattr(p, n) for n in SECTION_NAMES}


def _all_keys() -> list[str]:
    return [f"{s}.{k}" for s, cls in SECTIONS.items() for k in keys_of(cls)]


def test_fixtures_of_every_schema_load():
    assert len(FIXTURES) >= 5
    for f in FIXTURES:
        p = load_params(f)
        assert p.scenario.name, f


def test_oldest_fixture_takes_the_defaults_of_the_sections_added_since():
    p = load_params(FIXTURES[0])
    taken = {k: (v, why) for k, v, why in p.defaults}
    assert taken["scenario.name"][0] == FIXTURES[0].stem
    assert taken["scenario.paper_section5"][0] is False and taken["scenario.length_unit"][0] == "m"
    assert taken["controller.robust"][0] == "paper" and taken["controller.eps_w"][0] == 0.0
    assert taken["actuator.u_l_min"][0] == -math.inf and taken["actuator.u_l_max"][0] == math.inf
    assert taken["campaign.amplitude"] == ((p.reference.amplitude,) * 2, "[reference.amplitude, reference.amplitude]")
    assert taken["campaign.rho_step_time"][0] == (0.0, p.campaign.horizon)
    assert "campaign.seed" not in taken and "controller.regressor" not in taken      # given by the file


def test_minimal_file_defaults_are_the_schema_defaults():
    p = load_params(MINIMAL)
    assert p.campaign is None
    given = {f"{s}.{k}" for s, cls in SECTIONS.items() if s != "campaign" for k, (key, _) in keys_of(cls).items()
             if key.default is REQUIRED}
    taken = {k: (v, why) for k, v, why in p.defaults}
    assert set(taken) | given | {"reference.omega_over_pi"} == {k for k in _all_keys() if not k.startswith("campaign.")}
    for path, (value, why) in taken.items():
        sec, name = path.split(".")
        d = keys_of(SECTIONS[sec])[name][0].default
        assert getattr(getattr(p, sec), name) == value
        if isinstance(d, NoDefault):
            assert value == d.value and why == d.text
        elif isinstance(d, Derived):
            assert why == d.text
        else:
            assert value == d and why == "default", path
    assert p.fault.rho_min == 1.0 and p.scenario.name == MINIMAL.stem
    assert math.isclose(p.reference.omega_over_pi, 2 * 0.25)      # frequency_hz = 0.25 in the file


def test_every_default_is_reported_once():
    p = load_params(MINIMAL)
    lines = defaults_section(p)
    for line in default_lines(p):
        assert lines.count(f"- {line}") == 1
    assert len(default_lines(p)) == len(p.defaults) == len({k for k, _, _ in p.defaults})
    assert "- used default actuator.u_l_max = none (no upper limit)" in lines


def test_campaign_defaults_follow_the_file(tmp_path):
    text = mutate_params("simulation", "horizon", "8.0")
    f = tmp_path / "empty-campaign.toml"
    f.write_text(re.sub(r"\n\[campaign\].*", "\n[campaign]\n", text, flags=re.S))
    c = load_params(f).campaign
    assert c.horizon == 8.0 and c.rho_period == (0.8, 4.0) and c.phi_period == 0.8
    assert c.x1_0 == (3.0, 3.0) and c.rho_min == 0.6 and c.phi_max == 0.5


TYPOS = [   # (section, written, the key meant)
    ("gains", "lamda_s", "lambda_s"), ("gains", "gama0", "gamma0"), ("gains", "gamma_2", "gamma2"),
    ("gains", "eps-v", "eps_v"), ("gains", "epsv", "eps_v"), ("gains", "Lambda_S", "lambda_s"),
    ("physical", "eps_0", "eps0"), ("physical", "c_0", "c0"), ("physical", "j", "J"),
    ("physical", "epsmax", "eps_max"), ("physical", "b_V", "b_v"),
    ("reference", "frequency", "frequency_hz"), ("reference", "amplitud", "amplitude"),
    ("reference", "omega_over_PI", "omega_over_pi"),
    ("fault", "rho_infinity", "rho_inf"), ("fault", "phi_maximum", "phi_max"), ("fault", "phiseed", "phi_seed"),
    ("simulation", "Ts", "ts"), ("simulation", "horizont", "horizon"),
    ("actuator", "u_lmax", "u_l_max"), ("actuator", "saturation", "saturate"),
    ("controller", "regresor", "regressor"), ("controller", "discretisation", "discretization"),
    ("campaign", "scenario", "scenarios"), ("campaign", "substep", "substeps"),
    ("campaign", "rho_profile", "rho_profiles"),
]


@pytest.mark.parametrize("section,written,meant", TYPOS)
def test_typo_suggests_the_intended_key(tmp_path, section, written, meant):
    f = tmp_path / "typo.toml"
    f.write_text(PAPER.read_text().replace(f"[{section}]\n", f"[{section}]\n{written} = 1.0\n", 1))
    with pytest.raises(ParamsError) as err:
        load_params(f)
    assert f"did you mean {meant}?" in str(err.value), str(err.value)
    assert len(str(err.value)) <= MESSAGE_MAX


@pytest.mark.parametrize("written,meant", [("gain", "gains"), ("actuators", "actuator"), ("Physical", "physical"),
                                           ("campaigns", "campaign"), ("simulations", "simulation")])
def test_section_typo_suggests_the_section(tmp_path, written, meant):
    f = tmp_path / "typo.toml"
    f.write_text(PAPER.read_text() + f"\n[{written}]\nx = 1\n")
    with pytest.raises(ParamsError, match=rf"unknown section; did you mean {meant}\?"):
        load_params(f)


@pytest.mark.parametrize("section,written,home", [("gains", "ts", "simulation"), ("physical", "amplitude", "reference"),
                                                  ("simulation", "gamma0", "gains")])
def test_key_in_the_wrong_section_names_its_home(tmp_path, section, written, home):
    f = tmp_path / "wrong.toml"
    f.write_text(PAPER.read_text().replace(f"[{section}]\n", f"[{section}]\n{written} = 1.0\n", 1))
    with pytest.raises(ParamsError, match=rf"unknown key; it belongs in \[{home}\]"):
        load_params(f)


@pytest.mark.parametrize("section,key,unit,words", [
    ("physical", "eps0", "(dimensionless)", "contraction ratio"), ("gains", "gamma0", "(V s/rad)", "feedback gain"),
    ("simulation", "ts", "(s)", "sample period"), ("physical", "J", "(kg m^2)", "moment of inertia"),
    ("reference", "omega_over_pi", "frequency_hz (Hz)", "angular frequency")])
def test_missing_key_gives_unit_and_meaning(tmp_path, section, key, unit, words):
    f = tmp_path / "missing.toml"
    f.write_text(mutate_params("scenario", "length_unit", '"m"', mutate_params(section, key, None)))
    with pytest.raises(ParamsError) as err:
        load_params(f)
    text = str(err.value)
    assert f"{section}.{key} = (missing): required" in text and unit in text and words in text.lower(), text
    assert len(text) <= MESSAGE_MAX


def test_several_missing_keys_in_one_line(tmp_path):
    f = tmp_path / "few.toml"
    f.write_text("[physical]\nc0 = 1.0\n")
    with pytest.raises(ParamsError) as err:
        load_params(f)
    text = str(err.value)
    assert "[physical]" in text and "9 required keys missing" in text and "eps0 (1)" in text and "J (kg m^2)" in text
    f.write_text(re.sub(r"\n\[gains\][^\[]*", "\n", PAPER.read_text()))
    with pytest.raises(ParamsError, match=r"\[gains\] = \(missing\): required section missing; its required keys: "
                                          r"lambda_s \(1/s\)"):
        load_params(f)


def test_frequency_hz_is_an_alternative(tmp_path):
    f = tmp_path / "hz.toml"
    f.write_text(mutate_params("reference", "omega_over_pi", None).replace("[reference]\n", "[reference]\nfrequency_hz = 0.2\n"))
    assert load_params(f).reference.omega_over_pi == load_params(PAPER).reference.omega_over_pi
    f.write_text(PAPER.read_text().replace("[reference]\n", "[reference]\nfrequency_hz = 0.2\n"))
    with pytest.raises(ParamsError, match=r"exactly one of reference.omega_over_pi and reference.frequency_hz"):
        load_params(f)
    f.write_text(mutate_params("reference", "omega_over_pi", None).replace("[reference]\n", "[reference]\nfrequency_hz = -1.0\n"))
    with pytest.raises(ParamsError, match=r"reference.frequency_hz = -1.0: must be >= 0"):
        load_params(f)


def test_sampled_robust_term_needs_eps_w(tmp_path):
    f = tmp_path / "sampled.toml"
    f.write_text(mutate_params("controller", "eps_w", None, mutate_params("controller", "robust", '"sampled"')))
    with pytest.raises(ParamsError, match=r"controller.eps_w = \(missing\): required with controller.robust"):
        load_params(f)


def test_valve_range_needs_both_limits(tmp_path):
    f = tmp_path / "one-sided.toml"
    f.write_text(mutate_params("actuator", "u_l_min", None))
    with pytest.raises(ParamsError, match=r"actuator.u_l_max = 2.0: the valves' range needs both"):
        load_params(f)


def test_saturate_needs_a_valve_range(tmp_path):
    f = tmp_path / "sat.toml"
    text = mutate_params("actuator", "u_l_max", None, mutate_params("actuator", "u_l_min", None))
    f.write_text(mutate_params("actuator", "saturate", "true", text))
    with pytest.raises(ParamsError, match=r"actuator.saturate = true: needs the valves' range"):
        load_params(f)


@pytest.mark.parametrize("source", SHIPPED + FIXTURES, ids=lambda p: p.stem)
def test_template_round_trips(tmp_path, source):
    """The template of a file loads to the same scenario; with every commented default uncommented too."""
    p = load_params(source)
    text = template(p, source.name)
    out = tmp_path / f"{source.stem}.toml"          # the same stem: scenario.name's default follows it
    out.write_text(text)
    assert _sections(load_params(out)) == _sections(p)
    uncommented = re.sub(r"^# (\[[a-z_]+\]|[a-z_0-9A-Z]+ = .*)$", r"\1", text, flags=re.M)
    out.write_text(uncommented)
    full = load_params(out)
    expect = {n: (v if v is not None else section_defaults(p, n)) for n, v in _sections(p).items()}
    assert _sections(full) == expect
    assert {k for k, _, why in full.defaults if not why.startswith("none") and k != "scenario.name"} == set()


def test_new_user_template_has_only_the_required_keys(tmp_path):
    example = load_params(ROOT / "params" / "festo-dmsp20-elbow.toml")
    out = tmp_path / "my-joint.toml"
    out.write_text(template(example, "the example", only_required=True))
    mine = load_params(out)
    for sec, cls in SECTIONS.items():
        for k, (key, _) in keys_of(cls).items():
            if key.default is REQUIRED:
                assert getattr(getattr(mine, sec), k) == getattr(getattr(example, sec), k), (sec, k)
    assert mine.campaign is None and mine.scenario.name == "my-joint"
    required = {f"{s}.{k}" for s, cls in SECTIONS.items() for k, (key, _) in keys_of(cls).items()
                if key.default is REQUIRED}
    assert {k for k, _, _ in mine.defaults}.isdisjoint(required)


def test_template_readme_and_validator_agree_key_for_key():
    """Every key the loader accepts (and its alternative spellings) has a template entry and a README row."""
    validator = set(_all_keys())
    alternatives = {f"{s}.{key.alternative.name}" for s, cls in SECTIONS.items()
                    for k, (key, _) in keys_of(cls).items() if key.alternative}
    text = template(load_params(PAPER), "paper")
    in_template, section = set(), None
    for line in text.splitlines():
        if m := re.match(r"^#? ?\[([a-z_]+)\]", line):
            section = m.group(1)
        elif section and (m := re.match(r"^# ([a-z_0-9A-Z]+)(?: \(.*?\))?: ", line)):
            in_template.add(f"{section}.{m.group(1)}")
        elif m := re.match(r"^#   or, instead of [a-z_]+: ([a-z_]+) = ", line) or re.match(r"^# or, instead of [a-z_]+: ([a-z_]+) = ", line):
            in_template.add(f"{section}.{m.group(1)}")
    assert in_template == validator | alternatives
    table = readme_table((ROOT / "README.md").read_text())
    assert table == keys_table(), "README's table of keys is stale: replace it with `python -m derivation --keys`"
    rows = set()
    for line in table.splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split(" | ")]
        sec = re.match(r"`\[([a-z_]+)\]`", cells[0]).group(1)
        for k in re.findall(r"`([a-z_0-9A-Z]+)`", cells[1]):
            rows.add(f"{sec}.{k}")
    assert rows == validator | alternatives
    optional = {s for s in SECTIONS if s not in REQUIRED_SECTIONS}
    assert all(("(optional)" in line) == any(f"`[{s}]`" in line for s in optional) for line in table.splitlines()[2:])


def test_every_key_has_unit_meaning_and_find():
    for sec, cls in SECTIONS.items():
        assert dataclasses.is_dataclass(cls)
        for k, (key, _) in keys_of(cls).items():
            assert key.unit and key.meaning.endswith(".") and key.find.endswith((".", "`")), (sec, k)
