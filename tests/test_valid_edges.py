"""Valid params files at the edges run every target to completion, with no traceback.

The shortest horizon (one sample), a short one, a slow rate, and a closed loop that diverges: each is
a valid file, so every tool must finish (exit 0) and say what it found, writing only under --out.
"""
from __future__ import annotations

import json

import pytest

from conftest import mutate_many
from derivation.cli import guarded


def _edge(tmp, changes):
    f = tmp / "edge.toml"
    f.write_text(mutate_many([("scenario", "paper_section5", "false"), ("scenario", "name", '"edge case"'),
                              *changes]))
    return f


EDGES = {
    "one sample": [("simulation", "horizon", "0.001"), ("campaign", "horizon", "0.001")],
    "half a second": [("simulation", "horizon", "0.5"), ("campaign", "horizon", "0.5")],
    "slow 20 Hz": [("simulation", "ts", "0.05"), ("simulation", "horizon", "2.0"), ("campaign", "horizon", "2.0")],
    # a reference far faster than the loop can follow, valves that never limit (the paper's own model):
    # the sampled loop leaves every bound
    "diverging": [("reference", "omega_over_pi", "40.0"), ("reference", "amplitude", "3.0"),
                  ("simulation", "horizon", "2.0"), ("campaign", "horizon", "1.0"), ("gains", "gamma0", "1000.0"),
                  ("actuator", "u_l_min", "-1e12"), ("actuator", "u_l_max", "1e12")],
}


def _tools(f, out):
    import importlib
    mod = lambda name: importlib.import_module(name).main  # noqa: E731
    return [
        ("derivation", mod("derivation.__main__"), ["--params", f, "--out", f"{out}/derivation", "-q"]),
        ("codegen", mod("codegen.__main__"), ["--params", f, "--out", f"{out}/gen"]),
        ("simulation", mod("simulation.__main__"), ["--params", f, "--out", f"{out}/sim"]),
        ("campaign", mod("simulation.campaign"), ["--params", f, "--out", f"{out}/campaign", "--scenarios", "4",
                                                  "--workers", "1", "--quiet"]),
        ("firmware pil", mod("firmware.__main__"), ["pil", "--params", f, "--out", f"{out}/fw", "--cases", "20",
                                                    "--reps", "2"]),
    ]


@pytest.mark.parametrize("edge", sorted(EDGES))
def test_edge_file_runs_every_target(tmp_path, capsys, edge):
    f = _edge(tmp_path, EDGES[edge])
    out = tmp_path / "out"
    for name, main, argv in _tools(str(f), out):
        rc = guarded(name, main, argv)
        err = capsys.readouterr().err
        assert rc == 0, f"{edge}: {name} exit {rc}: {err[-1500:]}"
        assert "Traceback" not in err
    assert (out / "sim" / "sil-cache").is_dir(), "an explicit --out keeps the compiled controller inside it"
    summary = json.loads((out / "sim" / "summary.json").read_text())
    assert summary["ts"] == float(dict((k, v) for _, k, v in EDGES[edge]).get("ts", "0.001"))
    md = (out / "sim" / "summary.md").read_text()
    assert "1 kHz" not in md or "ts" not in dict((k, v) for _, k, v in EDGES[edge])
    if edge == "diverging":
        stops = [r["sampled"].get("stopped") for r in summary["runs"]]
        assert any(stops), "the diverging file's sampled loops all completed"
        assert "stopped" in md or "diverged" in md
    campaign = json.loads((out / "campaign" / "summary.json").read_text())
    assert len(campaign["rows"]) == 4 and all(r["scenarios"] == 4 for r in campaign["rows"])
