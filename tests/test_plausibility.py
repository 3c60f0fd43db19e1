"""derivation.plausibility: each of the six warnings fires on a params file made to trigger it and stays
silent on one that does not; the N/bar-vs-Pa/V unit slip triggers several; texts are one line of at most
300 characters naming their keys; block()'s format; a check that cannot be evaluated says so."""
from __future__ import annotations

import dataclasses
import math
import time

import pytest

from conftest import PAPER, mutate_many

from derivation.cli import load_checked
from derivation.plausibility import NAMES, TEXT_MAX, Implausible, block, plausibility
from derivation.scenario import scenario_values

FESTO = PAPER.parent / "festo-dmsp20-elbow.toml"
FESTO_TEXT = FESTO.read_text()
PAPER_TEXT = PAPER.read_text()


def _festo(*changes) -> str:
    return mutate_many(list(changes), FESTO_TEXT)


def _paper(*changes) -> str:
    return mutate_many(list(changes), PAPER_TEXT)


def _without_actuator(text: str) -> str:
    """The file without its [actuator] section: no valve range (u_l in (-inf, inf))."""
    out, skip = [], False
    for line in text.splitlines():
        if line.startswith("["):
            skip = line.startswith("[actuator]")
        if not skip:
            out.append(line)
    return "\n".join(out) + "\n"


def _nbar() -> str:
    """The Festo joint with c1..c3 in N/bar while c0 stays in Pa/V: c1, c2, c3 1e5 times too large."""
    return _festo(*((("physical", k, repr(float(v) * 1e5)) for k, v in
                     (("c1", "0.00433437"), ("c2", "-0.00866874"), ("c3", "0.00257542")))))


# name -> (a file that triggers it, a file that does not)
CASES = {
    "nyquist": (_festo(("simulation", "ts", "0.05")), FESTO_TEXT),
    "feedforward_range": (PAPER_TEXT, FESTO_TEXT),
    "sampled_gain": (_festo(("gains", "gamma0", "4.0")), FESTO_TEXT),
    "theorem1_bound": (_festo(("reference", "amplitude", "0.3")), FESTO_TEXT),
    "force_range": (_festo(("physical", "c4", "-1000.0")), FESTO_TEXT),
    "reference_bandwidth": (_paper(("reference", "omega_over_pi", "1.0")), PAPER_TEXT),
}
EXTRA = {   # further triggering variants: each finding of a warning, by the name it must carry
    "reach": ("feedforward_range", _paper(("actuator", "u_l_max", "1.0"))),
    "clamp": ("feedforward_range", _festo(("fault", "phi_max", "4.0"))),
    "negative_pressure": ("force_range", _paper(("actuator", "u_l_min", "-1.0"))),
    "no_valves_negative_pressure": ("force_range", _without_actuator(PAPER_TEXT)),
    "nbar_force": ("force_range", _nbar()),
}


@pytest.fixture(scope="module")
def warnings_of(tmp_path_factory):
    """text -> (params, values, warnings), each file loaded once per module."""
    folder, cache = tmp_path_factory.mktemp("plausibility"), {}

    def get(text: str):
        if text not in cache:
            path = folder / f"f{len(cache)}.toml"
            path.write_text(text)
            params = load_checked(path)
            values = scenario_values(params)
            cache[text] = (params, values, plausibility(params, values))
        return cache[text]
    return get


def _names(warnings: list[Implausible]) -> set[str]:
    return {w.name for w in warnings}


@pytest.mark.parametrize("name", NAMES)
def test_each_warning_triggers_and_not(name, warnings_of):
    hit, miss = CASES[name]
    assert name in _names(warnings_of(hit)[2])
    assert name not in _names(warnings_of(miss)[2])


@pytest.mark.parametrize("case", sorted(EXTRA))
def test_each_finding_triggers(case, warnings_of):
    name, text = EXTRA[case]
    assert name in _names(warnings_of(text)[2])


def test_shipped_files(warnings_of):
    """The SI joint triggers none; the paper's file only the (true) feedforward beyond u_max."""
    assert warnings_of(FESTO_TEXT)[2] == []
    paper = warnings_of(PAPER_TEXT)[2]
    assert _names(paper) == {"feedforward_range"}
    assert "0.6053 V" in paper[0].text and "u_max = 0.5 V" in paper[0].text


def test_nbar_unit_slip(warnings_of):
    """c1..c3 in N/bar against c0 in Pa/V: the slip is flagged from several sides."""
    names = _names(warnings_of(_nbar())[2])
    assert {"nyquist", "sampled_gain", "force_range"} <= names
    assert "theorem1_bound" in names


def test_no_valve_range_skips_feedforward(warnings_of):
    params, _, found = warnings_of(_without_actuator(PAPER_TEXT))
    assert math.isinf(params.actuator.u_l_max)
    assert "feedforward_range" not in _names(found)


def test_texts_are_one_line_and_name_their_keys(warnings_of):
    texts = [t for pair in CASES.values() for t in pair] + [t for _, t in EXTRA.values()]
    seen = set()
    for text in texts:
        for w in warnings_of(text)[2]:
            seen.add(w.name)
            assert w.name in NAMES
            assert "\n" not in w.text and len(w.text) <= TEXT_MAX, w.text
            assert w.text.startswith(f"{w.name}: ")
            assert w.keys and all(k in w.text for k in w.keys), (w.keys, w.text)
            assert all("." in k for k in w.keys)
    assert seen == set(NAMES)


def test_block_format():
    assert block([]) == ""
    ws = [Implausible("nyquist", ("simulation.ts",), "nyquist: a simulation.ts"),
          Implausible("sampled_gain", ("gains.gamma0",), "sampled_gain: b gains.gamma0")]
    assert block(ws).splitlines() == ["plausibility: 2 warning(s) (not errors; --strict exits 3 on them)",
                                      "  - nyquist: a simulation.ts", "  - sampled_gain: b gains.gamma0"]
    assert not block(ws).endswith("\n")


def test_not_evaluable_is_reported_not_raised(warnings_of):
    params, values, _ = warnings_of(FESTO_TEXT)
    bad = dataclasses.replace(values, omega1=math.nan, omega2=math.inf)
    found = {w.name: w for w in plausibility(params, bad)}
    assert "not evaluated" in found["nyquist"].text and "nyquist" in found
    for w in found.values():
        assert len(w.text) <= TEXT_MAX and "\n" not in w.text


def test_values_computed_when_none(warnings_of):
    params, _, found = warnings_of(PAPER_TEXT)
    assert plausibility(params) == found


def test_cost(warnings_of):
    """Well under 0.5 s beyond loading the file."""
    params, values, _ = warnings_of(_nbar())
    start = time.perf_counter()
    plausibility(params, values)
    assert time.perf_counter() - start < 0.25


def test_edge_references(warnings_of):
    """A constant reference (omega = 0) and a zero amplitude: no division by zero, no force warning from a
    zero need, and no Theorem 1 comparison without an amplitude."""
    constant = _names(warnings_of(_paper(("reference", "omega_over_pi", "0.0")))[2])
    still = _names(warnings_of(_festo(("reference", "amplitude", "0.0")))[2])
    assert "force_range" not in constant | still
    assert "theorem1_bound" not in still
