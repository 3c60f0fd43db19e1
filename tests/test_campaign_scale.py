"""Bounded memory: the campaign's peak resident memory does not grow with the number of scenarios.

Two runs differing only in --scenarios (N and 4 N, one worker, a horizon of one full block of
samples so that every batch allocates its full arrays), measured as `make bench` measures them
(bench/campaign_scale.py): at 4 N neither the client nor the worker, nor any process of the run
through its publication, may grow by 20 %. Before the campaign streamed, the default batch was
N/(2 workers), and the worker's arrays grew with it (4x here; its peak went from 176 to 303 MiB)."""
from __future__ import annotations

from bench.campaign_scale import bench_campaign
from conftest import PAPER
from derivation.params import load_params

N = 4000


def test_peak_memory_flat_in_the_scenario_count():
    sec = bench_campaign(load_params(PAPER), (N, 4 * N), workers=1)
    small, big = sec["runs"]
    print({r["scenarios"]: (r["peak_rss_mib"], r["tree_peak_mib"]) for r in sec["runs"]})
    assert (small["scenarios"], big["scenarios"]) == (N, 4 * N) and small["batch"] == big["batch"] == 1000
    for who in ("client", "workers"):
        assert big["peak_rss_mib"][who] < 1.2 * small["peak_rss_mib"][who], (who, small, big)
    assert big["tree_peak_mib"] < 1.2 * small["tree_peak_mib"] and big["tree_peak_mib"] < 1024
