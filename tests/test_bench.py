"""Smoke test of the benchmark suite (python -m bench --quick): schema, determinism, agreement.

Nothing here asserts a timing: wall-clock numbers are only checked to be present and positive.
Instruction counts (callgrind) are deterministic and are compared between two runs.
"""
from __future__ import annotations

import json
import shutil

import pytest

from conftest import run_module



@pytest.fixture(autouse=True)
def _tools_present():
    """The benchmark needs gcc and valgrind (make test installs them): a missing one fails, never skips."""
    assert shutil.which("valgrind") and shutil.which("gcc"), "the benchmark needs gcc and valgrind"

STEP_VARIANTS = {"gen_double", "gen_single", "baseline_double", "baseline_double_noval", "baseline_single",
                 "baseline_single_noval", "baseline_single_libm", "casadi_emitted", "sympy_cse"}
LOOP_RUNS = {"sil", "sil_c", "casadi_rk4", "casadi_rk4_eval", "scipy_lsoda", "scipy_rk45"}


def _strict_json(text: str):
    def no_constant(name):
        raise ValueError(f"non-finite number {name} in bench.json")
    return json.loads(text, parse_constant=no_constant)


def _bench(out, *extra):
    p = run_module("bench", "--quick", "--out", str(out), *extra)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return _strict_json(out.read_text()), p.stdout


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bench")
    full, table = _bench(tmp / "bench.json")
    # a second, shorter run of the step section only: its callgrind counts must be identical
    again, _ = _bench(tmp / "again.json", "--sections", "step", "--calls", "2000", "--repeats", "1")
    return full, again, table


def _stats_ok(s):
    assert 0 < s["min"] <= s["median"] <= s["max"]
    assert all(x > 0 for x in s["all"])


def test_schema_top_level(runs):
    full, _, table = runs
    assert full["schema"] == "pam-ftc-bench/1"
    assert full["quick"] is True
    assert {"machine", "inputs", "step", "closed_loop", "tools", "m4", "targets"} <= set(full)
    assert "Controller step" in table and "Closed loop" in table and "Targets" in table


def test_step_variants(runs):
    full, _, _ = runs
    step = full["step"]
    assert step["baseline"] == "baseline_double"
    assert STEP_VARIANTS <= set(step["variants"])
    assert step["records"]["n"] == 1024
    for name, v in step["variants"].items():
        cg = v["callgrind"]
        assert isinstance(cg["ir_total"], int) and cg["ir_total"] > 0, name
        assert isinstance(cg["calls"], int) and cg["calls"] == step["records"]["n"], name
        assert cg["ir_per_call"] == pytest.approx(cg["ir_total"] / cg["calls"])
        assert v["time"]["calls"] > 0 and v["time"]["repeats"] >= 5
        _stats_ok(v["time"]["ns_per_call"])
        assert v["ratio_to_baseline"]["ir"] > 0 and v["ratio_to_baseline"]["ns"] > 0
        assert v["ratio_to_match"]["ir"] > 0 and v["ratio_to_match"]["ns"] > 0
        assert v["precision"] in ("double", "single") and isinstance(v["validates"], bool)
    assert step["variants"]["baseline_double"]["ratio_to_baseline"]["ir"] == 1.0
    assert isinstance(step["harness_overhead"]["callgrind_null_entry"]["ir_total"], int)
    assert "pam_ftc_step" in step["casadi"]["defined_symbols"]


def test_all_variants_agree(runs):
    full, _, _ = runs
    step = full["step"]
    assert step["agreement_all_ok"] is True
    for name, v in step["variants"].items():
        a = v["agreement"]
        assert a["ok"] is True and a["all_status_ok"] is True, (name, a)
        if v["precision"] == "double":
            assert a["criterion"] == "componentwise" and a["max_componentwise_error"] <= 1e-12, name
        if v["validates"] and not name.startswith("gen_"):
            assert a["contract_cases"]["ok"] is True and a["contract_cases"]["n_mismatches"] == 0, name
            codes = a["contract_cases"]["status_codes_of_generated"]
            assert {"0", "1", "2", "3", "4", "5"} <= set(codes), codes   # every error path was exercised
            c = a["contract_cases"]
            assert c["n_runtime_change_cases"] == c["n_fresh_state_cases"] > 250, c
            assert c["n_null_pointer_cases"] == 5, c      # step: st, in, out; set_gains: st, g


def test_baseline_has_the_generated_bits(runs):
    """The hand-written baseline rounds in the generated code's order: with the same tanh (libm in
    double, the portable tanhf in single) every output of every record is the same bit pattern,
    and so is every row of the contract cases."""
    step = runs[0]["step"]
    for name in ("baseline_double", "baseline_single", "baseline_double_noval", "baseline_single_noval"):
        assert step["variants"][name]["agreement"]["vs_generated"]["bitwise_identical"] is True, name
    for name in ("baseline_double", "baseline_single"):
        assert step["variants"][name]["agreement"]["contract_cases"]["bitwise_identical"] is True, name
    assert step["variants"]["baseline_single_libm"]["agreement"]["vs_generated"]["bitwise_identical"] is False


def test_cost_floor_x86(runs):
    """On x86-64: the generated step costs at most 1.05 x the hand-written baseline
    with the same contract and API, in callgrind instructions (deterministic; ns are reported only)."""
    full = runs[0]
    cf = full["cost_floor"]
    for prec in ("double", "single"):
        x = cf[f"x86_{prec}"]
        assert x["ir_ratio"] == pytest.approx(x["ir_generated"] / x["ir_baseline"])
        assert x["ir_ratio"] <= 1.05, (prec, x)
    met = {t["target"]: t["met"] for t in full["targets"]}
    assert met["gen_single instructions <= 1.05 x baseline_single (x86-64, callgrind Ir)"] is True
    assert "Cost floor (goals: <= 150 M4F instructions per step" in runs[2]


def test_callgrind_is_deterministic(runs):
    full, again, _ = runs
    if (again["inputs"]["generated_sha256"] != full["inputs"]["generated_sha256"]
            or full["inputs"]["generated_changed_during_run"] or again["inputs"]["generated_changed_during_run"]):
        pytest.fail("generated/ was regenerated between or during the two runs: different code, different counts")
    assert again["step"]["records"]["sha256"] == full["step"]["records"]["sha256"]
    assert again["closed_loop"] is None and again["tools"] is None
    for name, v in full["step"]["variants"].items():
        assert again["step"]["variants"][name]["callgrind"]["ir_total"] == v["callgrind"]["ir_total"], name
    assert (again["step"]["harness_overhead"]["ir_per_call_whole_loop"]
            == full["step"]["harness_overhead"]["ir_per_call_whole_loop"])


def test_closed_loop_schema(runs):
    full, _, _ = runs
    loop = full["closed_loop"]
    assert LOOP_RUNS <= set(loop["runs"])
    for name, r in loop["runs"].items():
        assert r["steps"] == round(loop["horizon"] / loop["ts"]), name
        assert r["steps_per_second"] > 0 and r["speedup_vs_scipy_lsoda"] > 0, name
        _stats_ok(r["seconds"])
    assert loop["runs"]["scipy_lsoda"]["speedup_vs_scipy_lsoda"] == 1.0
    acc = loop["accuracy"]
    # the SIL loop in C computes what the Python SIL loop computes
    same = acc["sil_c_vs_sil (same loop in C vs Python)"]
    assert same["x1"] <= 1e-9 and same["x2"] <= 1e-9 and same["v"] <= 1e-6, same
    assert acc["scipy_rk45_vs_scipy_lsoda"]["x1"] < 1e-5


def test_tools_m4_targets(runs):
    full, _, _ = runs
    for name in ("codegen", "derivation"):
        _stats_ok(full["tools"][name]["seconds"])
    m4 = full["m4"]
    assert isinstance(m4["present"], bool)
    assert ("instruction_counts" in m4) if m4["present"] else ("note" in m4)
    assert full["targets"]
    for t in full["targets"]:
        assert {"target", "value", "goal", "met", "detail"} <= set(t) and isinstance(t["met"], bool)


def test_cost_floor_m4(tmp_path, paper_params):
    """On the emulated Cortex-M4F: the generated single build's step, with the gains
    set once and the full per-sample contract, takes at most 150 instructions (QEMU icount, median
    over the closed-loop sequence); the baseline is measured the same way and the ratio reported."""
    from bench import Trees, bench_m4, cost_floor, m4_targets
    m4 = bench_m4(tmp_path / "m4", paper_params, Trees.of(paper_params), reps=40)
    assert m4["present"] is True, m4.get("note")
    for name in ("generated_single", "baseline_single", "baseline_single_noval"):
        assert m4[name]["rc_identical_with_x86"] is True, (name, m4[name])
        assert 0 < m4[name]["min"] <= m4[name]["median"] <= m4[name]["max"], (name, m4[name])
    for name in ("generated_single", "baseline_single"):    # (unchecked NaNs differ in sign: not noval)
        assert m4[name]["bit_identical_with_x86"] is True, (name, m4[name])
    assert m4["baseline_single_noval"]["median"] < m4["baseline_single"]["median"]
    assert m4["generated_single"]["median"] <= 150, m4["generated_single"]
    assert m4["ratio_median"] == pytest.approx(m4["generated_single"]["median"] / m4["baseline_single"]["median"])
    assert cost_floor(None, m4)["m4f_single"]["instructions_generated"] == m4["generated_single"]["median"]
    assert {t["goal"] for t in m4_targets(m4)} == {150.0, 1.05}


def test_m4_section_reads_any_instruction_keys(tmp_path):
    from bench import m4_section
    assert m4_section(tmp_path / "missing.json")["present"] is False
    report = tmp_path / "report.json"
    report.write_text(json.dumps({"pil": {"icount": {"median": 379.5, "n": 3}}, "other": 1}))
    m4 = m4_section(report)
    assert m4["present"] is True
    assert m4["instruction_counts"] == {"pil.icount": {"median": 379.5, "n": 3}}
    assert m4["summary"]["median"] == 379.5


# ---------------------------------------------------------------- another params file ----------

def _scenario_text() -> str:
    from conftest import mutate_many
    return mutate_many((("simulation", "ts", "0.002"), ("simulation", "horizon", "2.0"),
                        ("reference", "amplitude", "0.4"), ("reference", "omega_over_pi", "0.3"),
                        ("initial", "x1", "0.3"), ("scenario", "paper_section5", "false"),
                        ("scenario", "name", '"bench test joint"')))


@pytest.fixture(scope="module")
def scenario_run(tmp_path_factory):
    """python -m bench --quick --params <a /tmp copy at 500 Hz>, default --out: build/<stem>/bench.json."""
    import os
    from conftest import ROOT
    stem = f"bench_scenario_{os.getpid()}"
    path = tmp_path_factory.mktemp("bench_params") / f"{stem}.toml"
    path.write_text(_scenario_text())
    home = ROOT / "build" / stem
    shutil.rmtree(home, ignore_errors=True)
    p = run_module("bench", "--quick", "--params", str(path), "--sections", "step,closed_loop")
    out = home / "bench.json"
    result = _strict_json(out.read_text()) if out.exists() else None
    yield p, path, result
    shutil.rmtree(home, ignore_errors=True)


def test_bench_follows_the_params_file(scenario_run):
    p, path, result = scenario_run
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert result is not None, "bench.json not written under build/<stem>/"
    i = result["inputs"]
    assert i["params"] == str(path) and i["ts"] == 0.002 and i["rate"] == "500 Hz"
    assert i["generated"]["c"].endswith(f"{path.stem}/c") and not i["generated"]["c"].startswith("generated")
    loop = result["closed_loop"]
    assert loop["ts"] == 0.002 and loop["horizon"] == 2.0
    assert all(r["steps"] == 1000 for r in loop["runs"].values())
    assert "500 Hz grid" in loop["accuracy"]["note"] and "1 kHz" not in json.dumps(result)
    assert result["step"]["records"]["n"] == 1000 and str(path) in result["step"]["records"]["source"]
    assert result["step"]["agreement_all_ok"] is True
    # the texts follow the file: its name, rate and horizon, never the paper's
    assert "bench test joint (2 s at 500 Hz)" in p.stdout
    assert "Closed loop, bench test joint: 2 s at 500 Hz" in p.stdout
    assert "Section 5" not in p.stdout and "1 kHz" not in p.stdout
    # the M4 section looks for the same file's firmware report, not build/firmware's
    assert result["m4"]["present"] is False and path.stem in result["m4"]["path"]


def test_bench_refuses_bad_input(tmp_path):
    from conftest import ROOT, mutate_params
    bad = tmp_path / "bench_bad_params.toml"
    bad.write_text(mutate_params("simulation", "ts", "0.0"))
    for args in (("--params", str(bad)), ("--out", str(tmp_path)), ("--calls", "0"),
                 ("--repeats", "-3"), ("--sections", "nothing")):
        p = run_module("bench", "--quick", *args)
        assert p.returncode == 2, (args, p.stdout, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr, p.stderr
    assert not (ROOT / "build" / "bench_bad_params").exists()
    assert list(tmp_path.iterdir()) == [bad]


# ---------------------------------------------------------------- the issue-11 variants ----------

GENERATED = {"gen_double", "gen_single", "casadi_emitted", "sympy_cse"}


@pytest.fixture(scope="module")
def variant_run(tmp_path_factory):
    """python -m bench --quick on a copy of the paper's file with robust = "sampled", saturate = true."""
    import os
    from conftest import ROOT, mutate_many
    text = mutate_many((("controller", "robust", '"sampled"'), ("actuator", "saturate", "true"),
                        ("scenario", "paper_section5", "false")))
    stem = f"bench_variant_{os.getpid()}"
    tmp = tmp_path_factory.mktemp("bench_variant")
    path, out = tmp / f"{stem}.toml", tmp / "bench.json"
    path.write_text(text)
    p = run_module("bench", "--quick", "--params", str(path), "--sections", "step,closed_loop", "--out", str(out))
    result = _strict_json(out.read_text()) if out.exists() else None
    yield p, result
    shutil.rmtree(ROOT / "build" / stem, ignore_errors=True)


def test_bench_follows_the_variant(variant_run):
    p, result = variant_run
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    law = {"regressor": "paper", "discretization": "euler", "robust": "sampled", "saturate": True}
    assert result["inputs"]["controller"] == law
    step = result["step"]
    assert step["law"]["params"] == law and step["law"]["oracle"] == law and step["law"]["baselines_apply"] is False
    assert step["agreement_all_ok"] is True
    for name in GENERATED:            # the generated C and both peers: the oracle's step of this law
        a = step["variants"][name]["agreement"]
        assert a["applies"] is True and a["ok"] is True and a["all_status_ok"] is True, (name, a)
        assert "robust sampled, saturated" in a["reference"], a["reference"]
        if step["variants"][name]["precision"] == "double":
            assert a["max_componentwise_error"] <= 1e-12, (name, a)
    for peer in ("casadi", "sympy"):   # b, eps_w, u_max bound to the file's values
        assert set(step[peer]["constants_bound"]) == {"input_gain_max", "eps_w", "u_max"}, step[peer]
        assert step[peer]["constants_bound"]["u_max"] == pytest.approx(step["law"]["constants"]["u_max"])
    # the records reach the anti-windup branch, and the paper's law would not pass: the check can fail
    assert step["law"]["saturated_records"] >= 1
    base = step["variants"]["baseline_double"]["agreement"]
    assert base["applies"] is False and base["ok"] is False and base["max_componentwise_error"] > 1e-6
    assert "paper/euler, robust paper, unsaturated" in base["note"] and "robust sampled, saturated" in base["note"]
    assert ("the hand-written baselines implement paper/euler, robust paper, unsaturated; the params file's law "
            "is paper/euler, robust sampled, saturated") in p.stdout
    # the closed loop: the oracle's sampled loop of the same law is the SIL's loop
    loop = result["closed_loop"]
    assert loop["runs"]["oracle_sampled"]["steps"] == loop["steps"] == round(loop["horizon"] / loop["ts"])
    same = loop["accuracy"]["sil_vs_oracle_sampled (same sampled loop, independent oracle)"]
    assert same["x1"] <= 1e-9 and same["x2"] <= 1e-9 and same["v"] <= 1e-9, same
    assert "robust sampled, saturated" in loop["accuracy"]["note"]
