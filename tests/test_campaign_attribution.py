"""Failure attribution finds a planted cause: synthetic results whose failures follow one drawn
parameter (a decile of x1_0, a profile kind), and a real small campaign of the Festo joint whose start
angle spans from safe to beyond what the joint can reach and the valves can follow."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from conftest import PAPER, ROOT, mutate_many, run_module
from derivation.params import load_params
from derivation.plant import reachable_angle
from simulation.campaign_attribution import KINDS, Attribution, attribution_md, factors, named_first, worst
from simulation.campaign_draw import draw, drawn_columns
from simulation.campaign_summary import summarize, summary_md

FESTO = ROOT / "params" / "festo-dmsp20-elbow.toml"


def synthetic(params, n: int) -> dict:
    """Result columns of n drawn scenarios with planted failures: diverged exactly where x1_0 lies in
    the top decile of its range, chattering exactly for the 'step' rho profile, nothing else."""
    from derivation.params import PHI_PROFILES, RHO_PROFILES
    sc = draw(params, n)
    lo, hi = params.campaign.x1_0
    cols = {"id": sc["id"], "rho_profile": np.array(RHO_PROFILES)[sc["rho_kind"]],
            "phi_profile": np.array(PHI_PROFILES)[sc["phi_kind"]], **drawn_columns(sc)}
    zero = np.zeros(n, dtype=np.int64)
    cols.update(diverged=sc["x1_0"] >= lo + 0.9 * (hi - lo), chattering=(cols["rho_profile"] == "step").astype(int),
                saturated=zero, valve_limited=zero, contraction_outside=zero, outside_bound=np.zeros(n, dtype=bool),
                rms_e1=np.ones(n), max_e1=np.ones(n), max_v=np.ones(n), max_u=np.ones(n), limsup_s=np.ones(n),
                bound_s=np.full(n, 2.0))
    return cols


def test_planted_causes_are_named_first():
    params = load_params(PAPER)
    cols = synthetic(params, 2000)
    fs = factors(params)
    assert "amplitude" not in [f.name for f in fs]                  # drawn from [1, 1]: nothing to attribute
    whole = Attribution(fs)
    whole.add(cols)
    a = whole.result()
    assert named_first(a, "diverged") == "x1_0" and named_first(a, "chattering") == "rho_profile"
    top = a["ranking"]["diverged"][0]
    assert top["spread"] == 1.0 and top["highest"]["rate"] == 1.0 and top["lowest"]["rate"] == 0.0
    assert top["highest"]["bin"] == "in [2.45, 3] rad"              # the top decile of [-2.5, 3.0], its unit
    assert a["factors"]["x1_0"]["rates"]["diverged"] == [0.0] * 9 + [1.0]
    assert a["ranking"]["diverged"][1]["spread"] < 0.5               # nothing else follows it
    assert a["factors"]["rho_profile"]["rates"]["chattering"] == [0.0, 1.0, 0.0, 0.0]
    for kind in ("saturating", "valve_limited", "contraction", "outside_bound"):
        assert a["ranking"][kind] == [] and named_first(a, kind) is None and a["failing"][kind] == 0
    assert [p for p, _ in worst(a)] == ["x1_0", "rho_profile"]
    # a profile's own numbers count only its scenarios (NaN elsewhere)
    assert sum(a["factors"]["rho_rate"]["scenarios"]) == int(np.sum(cols["rho_profile"] == "exponential"))
    # streamed in batches, out of order: the same counts
    parts = Attribution(fs)
    for lo in (1500, 0, 700):
        hi = {0: 700, 700: 1500, 1500: 2000}[lo]
        parts.add({k: v[lo:hi] for k, v in cols.items()})
    assert parts.result() == a
    # the summary row carries it, and the table names it with the decile's range in the unit
    row = summarize(cols, 1.0, "paper", "sampled", fs)
    assert row["attribution"] == a
    md = "\n".join(attribution_md([row]))
    assert f"| paper | sampled | diverged | {int(cols['diverged'].sum())} | x1_0 | 0 % (" in md
    assert "in [2.45, 3] rad) | 1.00 |" in md
    assert "| chattering |" in md and "rho_profile" in md and "= step" in md
    json.dumps(row, allow_nan=False)
    assert "observed within" in summary_md([row], "x") and "holds for the sampled loop" in summary_md([row], "x")


@pytest.fixture(scope="module")
def festo_campaign(tmp_path_factory):
    """The Festo joint with its start angle drawn from [0.2, 2.2] rad (reachable: 1.2 rad), at rest,
    tracking 0.2 rad: one real campaign, figures included."""
    tmp = tmp_path_factory.mktemp("attr")
    path = tmp / "festo-start.toml"
    path.write_text(mutate_many([("campaign", "horizon", "1.0"), ("campaign", "x1_0", "[0.2, 2.2]"),
                                 ("campaign", "x2_0", "[0.0, 0.0]"), ("campaign", "amplitude", "[0.2, 0.2]")],
                                FESTO.read_text()))
    out = tmp / "out"
    res = run_module("simulation.campaign", "--params", str(path), "--scenarios", "100", "--workers", "1",
                     "--regressor", "reference", "--robust", "sampled", "--quiet", "--out", str(out))
    assert res.returncode == 0, res.stderr[-2000:]
    return load_params(path), out


def test_real_campaign_names_the_start_angle(festo_campaign):
    params, out = festo_campaign
    row = json.loads((out / "summary.json").read_text())["rows"][0]
    a = row["attribution"]
    kinds = [k for k, _ in KINDS if a["failing"][k]]
    assert {"saturating", "valve_limited", "contraction"} <= set(kinds)
    for kind in kinds:
        assert named_first(a, kind) == "x1_0", (kind, a["ranking"][kind][:2])
    # the campaign's only failing scenarios have a large start angle: none in x1_0's lowest decile
    rows = list(csv.DictReader(open(out / "results_reference.csv")))
    flags = {"saturating": "saturated", "valve_limited": "valve_limited", "contraction": "contraction_outside",
             "chattering": "chattering"}
    for r in rows:
        if float(r["x1_0"]) < 0.4:
            assert all(int(r[c]) == 0 for c in flags.values()) and r["diverged"] == "0" == r["outside_bound"], r
    assert any(float(r["x1_0"]) < 0.4 for r in rows)
    # contraction outside [0, eps_max] exactly beyond the reachable angle
    for r in rows:
        assert (int(r["contraction_outside"]) > 0) == (float(r["x1_0"]) > reachable_angle(params)), r
    assert a["factors"]["x1_0"]["rates"]["contraction"][0] == 0.0
    md = (out / "summary.md").read_text()
    table = [line for line in md.splitlines() if line.startswith("| reference | sampled | ") and " rad) |" in line]
    assert len(table) == len(kinds) and all("| x1_0 |" in line for line in table)
    assert "observed within (23) in these runs, not that (23) holds" in md
    assert "outside (23), continuous-time bound" in md
    assert (out / "attribution.png").read_bytes()[:4] == b"\x89PNG"
    svg = (out / "attribution.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "x1_0" in svg
    summary = json.loads((out / "summary.json").read_text())
    assert {"attribution.png", "attribution.svg"} <= set(summary["figures"])
    assert "not that (23) holds" in summary["bound"] and "not a guarantee" in summary["definitions"]["outside_bound"]
    from simulation.campaign_cli import check_out_folder
    assert check_out_folder(out) == out          # a campaign's own set, figures included: the next run may replace it
