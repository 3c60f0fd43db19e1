"""Fault campaigns: reproducible on 1 or 2 Dask workers, observed within Theorem 1's bound where its
premise (valves that do not limit) holds, the C kernel right, both robust terms compared (chattering,
saturated, valve-limited and contraction samples counted in the kernel)."""
from __future__ import annotations

import csv
import dataclasses
import json
import re
import math

import numpy as np
import pytest

from codegen.emit import render_tree
from conftest import PAPER, mutate_many, mutate_params, run_module
from derivation.params import PHI_PROFILES, RHO_PROFILES, load_params
from derivation.lyapunov import lemma1_kappa
from derivation.plant import damping_rate
from derivation.scenario import phi_value, scenario_values, theorem1_mu, theorem1_p, theorem1_s_bound
from simulation import campaign
from simulation.campaign import COLUMNS, draw, phi_of, rho_of, run_batch, run_campaign, summarize as campaign_summary
from simulation.metrics import chattering, summarize
from simulation.sil import run_sil

N = 50
WIDE_VALVES = [("actuator", "u_l_min", "-1.0e6"), ("actuator", "u_l_max", "1.0e6")]   # they never limit


def same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal arrays, NaN equal to NaN in float columns (a drawn value a profile does not use)."""
    return np.array_equal(a, b, equal_nan=np.issubdtype(np.asarray(a).dtype, np.floating))


@pytest.fixture(scope="module")
def one_and_two():
    return (run_campaign(PAPER, "reference", N, workers=1, progress=False),
            run_campaign(PAPER, "reference", N, workers=2, batch=7, progress=False))


def test_same_results_on_one_and_two_workers(one_and_two):
    a, b = one_and_two
    for k in COLUMNS:
        assert same(a[k], b[k]), k


def test_corrected_regressor_observed_within_theorem1_where_the_valves_do_not_limit(tmp_path, one_and_two):
    """Theorem 1 assumes the plant gets u = rho v + phi: with valves that never limit, every scenario of the
    corrected regressor is observed within its (continuous-time) bound (23). The paper's file's valves,
    [0, 2] V around u0 = 0.5 V, limit every scenario (the reference's feedforward, 0.605 V, is beyond the
    0.5 V both valves give), and the errors grow."""
    path = tmp_path / "wide.toml"
    path.write_text(mutate_many(WIDE_VALVES))
    a = run_batch(str(path), draw(load_params(path), N), "reference")
    assert not a["valve_limited"].any()
    assert not a["diverged"].any()
    assert not a["outside_bound"].any() and np.all(a["limsup_s"] <= a["bound_s"])
    assert np.all(a["max_e1"] < 0.5) and np.all(a["limsup_s"] > 0)
    real, _ = one_and_two
    assert np.array_equal(real["bound_s"], a["bound_s"])         # (23) does not see the valves
    assert np.all(real["valve_limited"] > 0) and real["max_e1"].max() > a["max_e1"].max()


def test_draw_reproducible_and_faults_in_range():
    params = load_params(PAPER)
    a, b = draw(params, 200), draw(params, 200)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert set(a["rho_kind"]) == set(range(len(RHO_PROFILES))) and set(a["phi_kind"]) == set(range(len(PHI_PROFILES)))
    c = params.campaign
    t = np.linspace(0, c.horizon, 401)[:, None]
    rho, phi = rho_of(a, t, c.rho_min, c.horizon), phi_of(a, t, c.phi_max, c.phi_period)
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
              omega=np.array([params.reference.omega]), amplitude=np.array([params.reference.amplitude]))
    paper_like = mutate_params("campaign", "rho_min", "0.6")     # rho = 0.6 + 0.4 exp(-0.5 t), as Section 5
    path = PAPER.parent.parent / "build" / "test_campaign_paper.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(paper_like)
    res = run_batch(str(path), sc, "paper")
    sil = summarize(params, run_sil(params, "double", substeps=1), "paper")
    assert res["max_e1"][0] == pytest.approx(sil["max_e1"], rel=1e-9)
    assert res["limsup_s"][0] == pytest.approx(sil["limsup_s"], rel=1e-9)
    assert res["rms_e1"][0] == pytest.approx(sil["rms_e1"], rel=1e-6)   # window of the same samples
    # the kernel's chattering count is simulation.metrics.chattering of the SIL run (with the valves
    # limited to [0, 2] V the sampled loop no longer chatters: no plant response to v's +-74 V swings)
    assert res["chattering"][0] == sil["chattering"]["alternations"]
    assert res["saturated"][0] == 0 and res["robust"][0] == "paper"
    # the valves and muscles as simulation.metrics counts them along the SIL run, sample for sample
    assert res["valve_limited"][0] == sil["valve"]["limited_samples"] > 0
    assert res["max_u"][0] == pytest.approx(sil["valve"]["max_abs_u"], rel=1e-9)
    assert res["contraction_outside"][0] == sil["contraction"]["outside_samples"] > 0


def test_existing_scheduler_and_cli(tmp_path):
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        res = run_module("simulation.campaign", "--scenarios", "20", "--regressor", "both", "--scheduler",
                         cluster.scheduler_address, "--out", str(tmp_path), "--quiet")
    assert res.returncode == 0, res.stderr
    for reg in ("reference", "paper"):
        for rob in ("paper", "sampled"):      # --robust both (the default): one file per variant
            rows = list(csv.DictReader(open(tmp_path / f"results_{reg}_{rob}.csv")))
            assert len(rows) == 20 and list(rows[0]) == COLUMNS and {r["robust"] for r in rows} == {rob}
    assert not (tmp_path / "results_paper.csv").exists()
    assert (tmp_path / "hist_final_error.png").read_bytes()[:4] == b"\x89PNG"
    md = (tmp_path / "summary.md").read_text()
    assert (tmp_path / "worst_trajectories.png").exists() and "| reference | paper |" in md
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [(r["regressor"], r["robust"]) for r in summary["rows"]] == [
        ("reference", "paper"), ("reference", "sampled"), ("paper", "paper"), ("paper", "sampled")]
    for reg in ("reference", "paper"):
        by = {r["robust"]: r for r in summary["rows"] if r["regressor"] == reg}
        line = (f"- {reg} regressor, sampled: {by['sampled']['chattering_scenarios']} chattering scenarios against "
                f"{by['paper']['chattering_scenarios']} (paper)")
        assert line in md
        for rob, r in by.items():
            rows = list(csv.DictReader(open(tmp_path / f"results_{reg}_{rob}.csv")))
            assert r["chattering_scenarios"] == sum(int(x["chattering"]) >= 1 for x in rows)
            assert r["saturated_scenarios"] == 0 == sum(int(x["saturated"]) for x in rows)   # saturate = false


def test_bad_campaign_params(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(mutate_params("campaign", "rho_profiles", '["exponential", "sudden"]'))
    res = run_module("simulation.campaign", "--params", str(bad), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "campaign.rho_profiles" in res.stderr and not (tmp_path / "o").exists()


def short_file(tmp_path, name="short", horizon="1.0", other=(), **changes) -> str:
    """A copy of the paper's file with a short campaign horizon, [campaign] keys changed (TOML literals),
    and the (section, key, literal) changes of ``other``."""
    text = mutate_params("campaign", "horizon", horizon)
    for key, literal in changes.items():
        text = mutate_params("campaign", key, literal, text)
    text = mutate_many(other, text)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return str(path)


def test_paper_file_draws_the_same_scenarios():
    """Numbers recorded from draw(load_params(), 5) before the ranges moved into the file (amplitude drawn last)."""
    sc = draw(load_params(PAPER), 5)
    assert sc["rho_kind"].tolist() == [0, 1, 3, 2, 0] and sc["phi_kind"].tolist() == [1, 1, 2, 0, 2]
    recorded = {"rho_rate": (0, 1.9284170917440528), "rho_t": (1, 0.6829780705726973),
                "rho_period": (2, 2.7368711544157316), "phi_const": (3, -0.21757839536616574),
                "phi_freq": (4, 0.1706962185477809), "phi_phase": (0, 1.4458509410228697),
                "dist_scale": (1, 1.913502509318083), "x1_0": (4, -0.5446329759028958),
                "x2_0": (2, -0.41795342582885997), "omega": (3, 0.8634311070121309)}
    for key, (i, value) in recorded.items():
        assert sc[key][i] == value, key
    assert sc["phi_table"].shape == (5, 21)
    assert sc["phi_table"][0, :2].tolist() == [0.2273642925306748, -0.4543029234125271]
    assert sc["phi_table"][4, 20] == -0.3647464627713365
    assert sc["amplitude"].tolist() == [1.0] * 5
    res = run_batch(str(PAPER), {k: v[:2] for k, v in draw(load_params(PAPER), 6).items()}, "paper")
    assert res["bound_s"].tolist() == pytest.approx([1.8198639363927183, 1.6999539883238943], rel=1e-12)
    # recorded with the valves limited to [0, 2] V (before them, with the plant getting u unlimited:
    # 0.08517072125771497, 0.09877525074042348)
    assert res["max_e1"].tolist() == pytest.approx([0.09772622159638666, 0.10522267661068085], rel=1e-9)
    assert res["valve_limited"].tolist() == [11948, 8732] and res["contraction_outside"].tolist() == [3955, 3812]


def test_amplitude_follows_the_file(tmp_path):
    runs = {}
    for name, amp in (("a03", "[0.3, 0.3]"), ("a1", "[1.0, 1.0]")):
        out = tmp_path / name
        res = run_module("simulation.campaign", "--params", short_file(tmp_path, name, amplitude=amp), "--scenarios",
                         "8", "--workers", "1", "--regressor", "paper", "--no-plots", "--quiet", "--out", str(out))
        assert res.returncode == 0, res.stderr
        for rob in ("paper", "sampled"):
            runs[name, rob] = list(csv.DictReader(open(out / f"results_paper_{rob}.csv")))
            assert list(runs[name, rob][0]) == COLUMNS and len(runs[name, rob]) == 8
    for rob in ("paper", "sampled"):
        assert all(float(r["amplitude"]) == 0.3 for r in runs["a03", rob])
        assert all(float(r["amplitude"]) == 1.0 for r in runs["a1", rob])
        b03, b1 = (np.array([float(r["bound_s"]) for r in runs[k, rob]]) for k in ("a03", "a1"))
        assert np.all(b03 < b1)       # eq (14): lambda0 grows with A omega^2 for the printed regressor
    path = short_file(tmp_path, "a03", amplitude="[0.3, 0.3]")
    tr = run_batch(path, {k: v[:2] for k, v in draw(load_params(path), 8).items()}, "paper", record=True)["trajectory"]
    assert tr["yd"][0].tolist() == [0.3, 0.3] and np.abs(tr["yd"]).max() <= 0.3


def test_phi_period_sets_the_piecewise_hold(tmp_path):
    params = load_params(short_file(tmp_path, phi_period="0.25", phi_profiles='["piecewise"]'))
    sc = draw(params, 6)
    assert sc["phi_table"].shape == (6, 5)                  # ceil(1.0/0.25) + 1 columns
    t = np.array([0.0, 0.1, 0.26, 0.6, 0.99, 1.0])[:, None]
    phi = phi_of(sc, t, params.campaign.phi_max, params.campaign.phi_period)
    assert np.array_equal(phi, sc["phi_table"][:, [0, 0, 1, 2, 3, 4]].T)
    held = phi_of(sc, t, params.campaign.phi_max, 1.0)       # the same table held 1 s: one value up to t = 1
    assert np.array_equal(held[:5], np.repeat(sc["phi_table"][None, :, 0], 5, axis=0))
    with_table = draw(load_params(short_file(tmp_path, "w", phi_profiles='["constant", "piecewise"]')), 6)
    without = draw(load_params(short_file(tmp_path, "wo", phi_profiles='["constant", "slow"]')), 6)
    assert without["phi_table"].shape == (6, 0)               # not drawn, but the stream is the same after it
    assert np.array_equal(with_table["phi_kind"] == 0, without["phi_kind"] == 0)
    assert all(np.array_equal(with_table[k], without[k])
               for k in ("phi_const", "phi_freq", "x1_0", "omega", "amplitude"))
    res = run_module("simulation.campaign", "--params", short_file(tmp_path, "tiny", phi_period="1e-9"),
                     "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "campaign.phi_period" in res.stderr and not (tmp_path / "o").exists()


@pytest.mark.parametrize("args", [["--batch", "0"], ["--batch", "-5"], ["--scenarios", "0"], ["--workers", "0"],
                                  ["--scenarios", "1000001"], ["--scheduler", "not-an-address"], ["--scenarios", "x"],
                                  ["--out-is-a-file"]])
def test_bad_options_refused(tmp_path, args):
    out = tmp_path / "out"
    if args == ["--out-is-a-file"]:
        out.write_text("keep\n")
        args = []
    res = run_module("simulation.campaign", *args, "--out", str(out), "--quiet")
    assert res.returncode == 2, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "nothing written" in res.stderr and not res.stdout
    assert (out.read_text() == "keep\n") if out.is_file() else not out.exists()
    assert list(tmp_path.iterdir()) == ([out] if out.exists() else [])


def test_help_states_exit_statuses():
    res = run_module("simulation.campaign", "--help")
    assert res.returncode == 0
    text = " ".join(res.stdout.split())
    assert all(s in text for s in ("0 done", "1 failure", "2 bad params file or option", "130 interrupted"))


def test_all_diverging_campaign_completes(tmp_path):
    out = tmp_path / "out"
    # the valves bound the plant's input, so it is the initial speed that carries x1 past 1e3 rad
    res = run_module("simulation.campaign", "--params", short_file(tmp_path, horizon="0.5", x1_0="[900.0, 990.0]",
                                                                   x2_0="[3000.0, 4000.0]"),
                     "--scenarios", "8", "--workers", "2", "--quiet", "--out", str(out))
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["rows"]) == 4
    for s in summary["rows"]:
        assert s["scenarios"] == s["diverged"] == 8 and s["outside_bound"] == 0
        assert s["worst_ratio_limsup_to_bound"] is None and s["max_v_max"] is None
    assert "NaN" not in (out / "summary.json").read_text() and "| n/a |" in (out / "summary.md").read_text()
    assert (out / "worst_trajectories.png").read_bytes()[:4] == b"\x89PNG"


def test_summary_of_no_scenarios_is_json():
    cols = {k: np.zeros(0) for k in COLUMNS}
    cols["diverged"] = cols["outside_bound"] = np.zeros(0, dtype=bool)
    s = campaign_summary(cols, 0.0, "paper", "sampled")
    assert s["scenarios"] == 0 and s["scenarios_per_s"] is None and s["rms_e1_median"] is None
    assert s["chattering_scenarios"] == s["saturated_scenarios"] == 0
    json.dumps(s, allow_nan=False)
    assert "n/a" in campaign.summary_md([s], "empty") and "| paper | sampled |" in campaign.summary_md([s], "empty")


def test_failure_mid_campaign_keeps_the_old_set(tmp_path, monkeypatch):
    """The second variant fails after the first one's CSV streamed into the stage: exit 1, the old set
    untouched, and no staging folder left."""
    from simulation import campaign_cli
    path = short_file(tmp_path, horizon="0.05")
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.md").write_text("old\n")
    calls, real = [], campaign_cli.run_variant

    def failing(client, key, n, reg, *args, **kwargs):
        calls.append(reg)
        if len(calls) > 1:
            raise RuntimeError("worker lost")
        return real(client, key, n, reg, *args, **kwargs)
    monkeypatch.setattr(campaign_cli, "run_variant", failing)
    argv = ["--params", path, "--scenarios", "4", "--workers", "1", "--out", str(out), "--quiet", "--no-plots"]
    assert campaign.run(argv) == 1
    assert calls == ["reference", "paper"]
    assert [p.name for p in out.iterdir()] == ["summary.md"] and (out / "summary.md").read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "short.toml"]


def test_kernel_chattering_is_the_metric_on_recorded_runs(tmp_path):
    """Per scenario, the kernel's count (carried across blocks of BLOCK samples) is simulation.metrics.chattering
    of the v the same kernel recorded one sample per call, also for a run that diverges part way. With
    valves of +-100 V, which the transient's chattering v stays within (the paper's [0, 2] V damp it out)."""
    path = short_file(tmp_path, horizon="0.6", other=[("actuator", "u_l_min", "-100.0"),
                                                      ("actuator", "u_l_max", "100.0")])
    sc = draw(load_params(path), 12)
    sc["x2_0"][3] = 3000.0          # the valves cannot stop this one before |x1| passes 1e3 rad (after 339 samples)
    seen = 0
    for rob in ("paper", "sampled"):
        rec = run_batch(path, sc, "paper", record=True, robust=rob)
        tr = rec["trajectory"]
        assert tr["v"].shape == (len(tr["t"]), 12)
        for i in range(12):
            live = np.isfinite(tr["v"][:, i])
            assert live.all() != bool(rec["diverged"][i])
            assert rec["chattering"][i] == chattering({"t": tr["t"][live], "v": tr["v"][live, i]})["alternations"]
        blocked = run_batch(path, sc, "paper", robust=rob)
        assert np.array_equal(blocked["chattering"], rec["chattering"])
        assert np.array_equal(blocked["max_v"], rec["max_v"])
        seen += int(rec["chattering"].sum())
    assert rec["diverged"][3] and seen > 0                  # the comparison saw chattering


def _robust_runs(path, n=10, regressor="paper"):
    sc = draw(load_params(path), n)
    return {rob: run_batch(path, sc, regressor, robust=rob) for rob in ("paper", "sampled")}


def test_sampled_bound_widens_by_kappa_eps_w(tmp_path):
    """robust 'paper' keeps today's bound (23); 'sampled' has kappa (eps_v + eps_w) in mu2, so its bound is
    larger by exactly 2 eta kappa eps_w / mu1 in the square (mu1 unchanged); eps_w = 0 gives today's."""
    path = short_file(tmp_path, horizon="0.05")
    params = load_params(path)
    c, g = params.campaign, params.gains
    for reg in ("paper", "reference"):
        runs = _robust_runs(path, 10, reg)
        paper, sampled = runs["paper"]["bound_s"], runs["sampled"]["bound_s"]
        sc = draw(params, 10)
        eta = c.rho_min * scenario_values(params).omega2
        d = params.disturbance
        lam = campaign.eq14_lambdas_of(c.phi_max, c.rho_min, d.a_sin * sc["dist_scale"], d.a_sgn * sc["dist_scale"],
                                       eta, sc["amplitude"], sc["omega"], reg, damping_rate(params))
        beta = (1 - c.rho_min) / c.rho_min
        omega1 = scenario_values(params).omega1
        assert np.array_equal(paper, theorem1_s_bound(eta, omega1, g, lam, beta, reg))
        mu1 = theorem1_mu(eta, g, theorem1_p(eta, omega1, g.lambda_s, reg), (*lam, beta), float(lemma1_kappa()))[0]
        assert params.controller.eps_w > 0 and np.all(sampled > paper)
        widening = 2 * eta * float(lemma1_kappa()) * params.controller.eps_w / mu1
        assert sampled**2 - paper**2 == pytest.approx(widening, rel=1e-9)
        for rob in ("paper", "sampled"):
            r = runs[rob]
            assert np.array_equal(r["outside_bound"], ~r["diverged"] & (r["limsup_s"] > r["bound_s"]))
    no_w = short_file(tmp_path, "now", horizon="0.05")
    with open(no_w) as fh:
        text = fh.read()
    with open(no_w, "w") as fh:
        fh.write(re.sub(r"(?m)^eps_w = [0-9.]+", "eps_w = 0.0", text))
    assert load_params(no_w).controller.eps_w == 0
    runs = _robust_runs(no_w, 4)
    assert np.array_equal(runs["sampled"]["bound_s"], runs["paper"]["bound_s"])


def test_saturated_samples(tmp_path):
    """saturate = false: no sample counts (the limit is inf); saturate = true: the step's output stops at
    the generated PAM_FTC_V_MAX, and the kernel counts exactly the samples where |v| reaches it."""
    path = short_file(tmp_path, horizon="0.3")
    assert campaign.v_limit(load_params(path)) == math.inf
    for r in _robust_runs(path, 8).values():
        assert not r["saturated"].any() and r["max_v"].max() > 1.0
    sat = tmp_path / "sat.toml"       # a valve range wide enough that only the transient saturates
    with open(path) as fh:
        sat.write_text(mutate_many([("actuator", "saturate", "true"), ("actuator", "u_l_min", "-12.0"),
                                    ("actuator", "u_l_max", "20.5")], fh.read()))
    params = load_params(sat)
    assert params.actuator.saturate
    v_max = campaign.v_limit(params)
    assert v_max == 12.5              # min(0.5 - (-12), 20.5 - 0.5)/1
    header = render_tree(campaign.robust_variant(params, "paper"))["c/pam_ftc.h"]      # the file the kernel links
    assert float(header.split("#define PAM_FTC_V_MAX")[1].split()[0]) == v_max
    sc = draw(params, 8)
    for rob in ("paper", "sampled"):
        rec = run_batch(str(sat), sc, "paper", record=True, robust=rob)
        v = rec["trajectory"]["v"]
        assert np.nanmax(np.abs(v)) == v_max == rec["max_v"].max()
        assert np.array_equal(rec["saturated"], np.sum(np.abs(v) >= v_max, axis=0))
        assert rec["saturated"].max() > 0 and np.all(rec["saturated"] < len(v))


def test_one_robust_term_keeps_one_file_per_regressor(tmp_path):
    out = tmp_path / "out"
    res = run_module("simulation.campaign", "--params", short_file(tmp_path, horizon="0.2"), "--scenarios", "8",
                     "--workers", "1", "--regressor", "reference", "--robust", "sampled", "--no-plots", "--quiet",
                     "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in out.iterdir()) == ["results_reference.csv", "summary.json", "summary.md"]
    rows = list(csv.DictReader(open(out / "results_reference.csv")))
    assert list(rows[0]) == COLUMNS and {r["robust"] for r in rows} == {"sampled"}
    summary = json.loads((out / "summary.json").read_text())
    assert [(r["regressor"], r["robust"]) for r in summary["rows"]] == [("reference", "sampled")]
    assert "Both robust terms" not in (out / "summary.md").read_text()
    bad = run_module("simulation.campaign", "--robust", "widened", "--out", str(tmp_path / "o"))
    assert bad.returncode == 2 and "--robust" in bad.stderr and not (tmp_path / "o").exists()


def test_streamed_draws_and_csv_are_the_whole_set(tmp_path):
    """What streaming relies on: any slice drawn alone is the same numbers as that slice of the whole
    draw (with and without the piecewise table), and a CSV fed batches out of order is the same bytes
    as the whole set written at once."""
    from simulation.campaign_draw import draw_ids, draw_plan, draw_slice
    from simulation.campaign_io import CsvStream, csv_text
    for phi in ('["constant", "piecewise", "slow"]', '["slow", "constant"]'):
        params = load_params(short_file(tmp_path, "p", phi_profiles=phi))
        whole, plan = draw(params, 1000), draw_plan(params, 1000)
        for lo, hi in ((0, 1), (1, 2), (333, 999), (999, 1000)):
            part = draw_slice(params, plan, lo, hi)
            assert all(np.array_equal(whole[k][lo:hi], part[k]) for k in whole)
        picked = draw_ids(params, plan, [998, 3, 500])
        assert all(np.array_equal(whole[k][[998, 3, 500]], picked[k]) for k in whole)
    path = short_file(tmp_path, horizon="0.02")
    res = run_batch(path, draw(load_params(path), 7), "paper")
    batches = [{k: res[k][i:i + 3] for k in COLUMNS} for i in (0, 3, 6)]
    out = CsvStream(tmp_path / "r.csv", [0, 3, 6])
    assert [out.add(batches[i]) for i in (2, 0, 1)] == [0, 1, 2]
    out.close()
    assert (tmp_path / "r.csv").read_bytes() == csv_text(res).encode()
