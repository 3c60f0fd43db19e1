"""Every remedy a report offers is safe in the toolkit's own loop.

A check's ``remedy`` (derivation.remedy) is the params setting its corrected form recommends. The remedy is
applied (dataclasses.replace) and the generated C runs in the sampled loop (run_sil: linear plant, the
file's horizon, double precision). It must run to the horizon and keep |e1| over the second half below
the file's reference amplitude |A| (tracking within the amplitude: a loop that lost the reference, or
diverged, exceeds it).

- params/paper.toml and params/festo-dmsp20-elbow.toml: each remedy on its own.
- The negative-control variants that make an actuator or sampled-loop check fail and offer a remedy: that
  check's remedy on its own, and all the remedies the variant's report offers together (a file with several
  defects, e.g. the infeasible clamp, is only repaired by the remedy of each: the others alone cannot save it).
"""
from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from conftest import PAPER, ROOT, run_checks

FESTO = ROOT / "params" / "festo-dmsp20-elbow.toml"


def _replace(params, section: str, **keys):
    return dataclasses.replace(params, **{section: dataclasses.replace(getattr(params, section), **keys)})


def _variants():
    """(name, params, ids of the checks expected to carry a remedy, ids whose remedy must work alone)."""
    from derivation.params import load_params
    paper, festo = load_params(PAPER), load_params(FESTO)
    in_paper = {"actuator_feasibility:1", "actuator_feasibility:3", "section5_plausibility:3", "sampled_input_gain:1",
                "sampled_noise_gain:0"}
    per_sample = {"sampled_file_condition:0", "sampled_file_condition:1", "sampled_chattering_thresholds:0"}
    return [
        ("paper", paper, in_paper, in_paper),
        ("festo", festo, {"sampled_input_gain:1"}, {"sampled_input_gain:1"}),
        # the clamp the earlier report recommended: infeasible, its remedy is to drop it
        ("paper, saturate = true", _replace(paper, "actuator", saturate=True), in_paper, {"actuator_feasibility:3"}),
        # gamma0 = 400 at 1 kHz: ts b gamma0 > 1, every per-sample condition fails; remedy: a shorter ts
        ("paper, gamma0 = 400", _replace(paper, "gains", gamma0=400.0), in_paper | per_sample, per_sample),
        # gamma0 = 6 at 500 Hz: ts b gamma0 > 1/2, the sampled width's condition fails
        ("festo, gamma0 = 6", _replace(festo, "gains", gamma0=6.0), {"sampled_input_gain:1", "sampled_file_condition:1"},
         {"sampled_file_condition:1"}),
        # ts = 0.2 s: Euler's leakage factor 1 - ts h gamma = -1
        ("paper, ts = 0.2 s", _replace(paper, "simulation", ts=0.2),
         in_paper | per_sample | {"eq21_22_leakage_per_sample:0", "actuator_anti_windup:2"},
         {"eq21_22_leakage_per_sample:0", "actuator_anti_windup:2"}),
        # a fault range the clamp cannot cover at the file's setting saturate = true
        ("festo, rho_min = 0.2, |phi| <= 1 V", _replace(festo, "fault", rho_min=0.2, phi_min=-1.0, phi_max=1.0),
         {"sampled_input_gain:1", "actuator_feasibility:3"}, {"actuator_feasibility:3"}),
    ]


def _merge(remedies) -> dict:
    out: dict = {}
    for r in remedies:
        for section, keys in r.items():
            out.setdefault(section, {}).update(keys)
    return out


VARIANTS = {name: (params, expected, alone) for name, params, expected, alone in _variants()}


@functools.lru_cache(maxsize=None)
def _remedies(name: str) -> tuple:
    """(remedy, the ids it comes from) for one variant: each remedy that must work alone, and all of its
    remedies together. Computed when a test asks (not at collection: every pytest worker collects)."""
    params, expected, alone = VARIANTS[name]
    offered = {c.id: c.remedy for c in run_checks(params)[1] if c.remedy is not None}
    assert set(offered) == expected, (name, sorted(offered))
    out = [(remedy, tuple(sorted(i for i in alone if offered[i] == remedy)))
           for remedy in {repr(offered[i]): offered[i] for i in sorted(alone)}.values()]   # each distinct one once
    if len({repr(r) for r in offered.values()}) > 1:
        out.append((_merge(offered[i] for i in sorted(offered)), tuple(sorted(offered))))
    return tuple(out)


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_remedy_keeps_the_loop_bounded_and_tracking(name):
    """Each remedy of the variant alone (and all together) runs to the horizon and tracks within |A|."""
    from derivation.remedy import apply_remedy
    from derivation.scenario import scenario_values
    from simulation.metrics import errors
    from simulation.sil import run_sil
    params = VARIANTS[name][0]
    for remedy, ids in _remedies(name):
        fixed = apply_remedy(params, remedy)
        scenario_values(fixed)                                  # still a design that applies (eta > 0)
        run = run_sil(fixed, "double", "linear", horizon=fixed.simulation.horizon)
        assert run["stopped"] is None, (name, remedy, ids, run["stopped"])
        e1, _ = errors(fixed, run)
        late = run["t"] >= fixed.simulation.horizon / 2
        tol = abs(fixed.reference.amplitude) or abs(fixed.initial.x1)
        worst = float(np.max(np.abs(e1[late])))
        assert worst < tol, (name, remedy, ids, worst, tol)


def test_remedies_are_json_and_apply(tmp_path):
    """Every remedy is plain JSON of {section: {key: value}} and names only keys of the params file."""
    import json
    from derivation.params import ParamsError
    from derivation.remedy import apply_remedy
    for name, (params, _, _) in VARIANTS.items():
        for remedy, _ in _remedies(name):
            assert json.loads(json.dumps(remedy)) == remedy
            apply_remedy(params, remedy)
    with pytest.raises(ParamsError):
        apply_remedy(VARIANTS["paper"][0], {"actuator": {"no_such_key": 1}})


def test_no_remedy_recommends_the_diverging_clamp():
    """The earlier report's corrected form for the paper's start, 'saturate |v| <= u_max', diverges in the loop
    (e1 of thousands of rad): no check of the paper's file recommends saturate = true any more."""
    for name in VARIANTS:
        for remedy, _ in _remedies(name):
            assert remedy.get("actuator", {}).get("saturate") is not True, name
