"""Fault campaigns: reproducible on 1 or 2 Dask workers, Theorem 1 respected, the C kernel right."""
from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from conftest import PAPER, mutate_params, run_module
from derivation.params import PHI_PROFILES, RHO_PROFILES, load_params
from derivation.scenario import phi_value
from simulation.campaign import COLUMNS, draw, phi_of, rho_of, run_batch, run_campaign
from simulation.metrics import summarize
from simulation.sil import run_sil

N = 50


@pytest.fixture(scope="module")
def one_and_two():
    return (run_campaign(PAPER, "reference", N, workers=1, progress=False),
            run_campaign(PAPER, "reference", N, workers=2, batch=7, progress=False))


def test_same_results_on_one_and_two_workers(one_and_two):
    a, b = one_and_two
    for k in COLUMNS:
        assert np.array_equal(a[k], b[k]), k


def test_corrected_regressor_within_theorem1(one_and_two):
    a, _ = one_and_two
    assert not a["diverged"].any()
    assert not a["outside_bound"].any() and np.all(a["limsup_s"] <= a["bound_s"])
    assert np.all(a["max_e1"] < 0.5) and np.all(a["limsup_s"] > 0)


def test_draw_reproducible_and_faults_in_range():
    params = load_params(PAPER)
    a, b = draw(params, 200), draw(params, 200)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert set(a["rho_kind"]) == set(range(len(RHO_PROFILES))) and set(a["phi_kind"]) == set(range(len(PHI_PROFILES)))
    c = params.campaign
    t = np.linspace(0, c.horizon, 401)[:, None]
    rho, phi = rho_of(a, t, c.rho_min, c.horizon), phi_of(a, t, c.phi_max)
    assert rho.min() >= c.rho_min and rho.max() <= 1.0 and np.abs(phi).max() <= c.phi_max
    other = dataclasses.replace(params, campaign=dataclasses.replace(c, seed=c.seed + 1))
    assert not np.array_equal(draw(other, 200)["x1_0"], a["x1_0"])


def test_kernel_matches_sil_on_the_paper_scenario(paper_params):
    """A campaign scenario set up as Section 5 reproduces the SIL run's after-transient metrics."""
    params = paper_params
    sc = {k: v[:1].copy() for k, v in draw(params, 1).items()}
    sc.update(rho_kind=np.array([0]), phi_kind=np.array([0]), rho_rate=np.array([params.fault.rho_rate]),
              phi_const=np.array([phi_value(params)]), dist_scale=np.array([1.0]),
              x1_0=np.array([params.initial.x1]), x2_0=np.array([params.initial.x2]),
              omega=np.array([params.reference.omega]))
    paper_like = mutate_params("campaign", "rho_min", "0.6")     # rho = 0.6 + 0.4 exp(-0.5 t), as Section 5
    path = PAPER.parent.parent / "build" / "test_campaign_paper.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(paper_like)
    res = run_batch(str(path), sc, "paper")
    sil = summarize(params, run_sil(params, "double", substeps=1), "paper")
    assert res["max_e1"][0] == pytest.approx(sil["max_e1"], rel=1e-9)
    assert res["limsup_s"][0] == pytest.approx(sil["limsup_s"], rel=1e-9)
    assert res["rms_e1"][0] == pytest.approx(sil["rms_e1"], rel=1e-6)   # window of the same samples


def test_existing_scheduler_and_cli(tmp_path):
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        res = run_module("simulation.campaign", "--scenarios", "20", "--regressor", "both", "--scheduler",
                         cluster.scheduler_address, "--out", str(tmp_path), "--quiet")
    assert res.returncode == 0, res.stderr
    for reg in ("reference", "paper"):
        rows = list(csv.DictReader(open(tmp_path / f"results_{reg}.csv")))
        assert len(rows) == 20 and list(rows[0]) == COLUMNS
    assert (tmp_path / "hist_final_error.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "worst_trajectories.png").exists() and "| reference |" in (tmp_path / "summary.md").read_text()


def test_bad_campaign_params(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(mutate_params("campaign", "rho_profiles", '["exponential", "sudden"]'))
    res = run_module("simulation.campaign", "--params", str(bad), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "campaign.rho_profiles" in res.stderr and not (tmp_path / "o").exists()
