"""Section 1: the controller step, checked against the oracle, counted by callgrind and timed."""
from __future__ import annotations

import concurrent.futures
import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np

from .base import (BASELINE_LAW, CFLAGS, LAW_KEYS, LDFLAGS, LIBS, OUTPUT_NAMES, TOL, Trees, _stats, law,
                   law_label, log, rate, shown)
from .compile import _cc, build_variant, callgrind, defined_symbols, harness_outputs, time_once
from .records import (_same_bits, compare_cases, componentwise_error, make_cases, make_probes, make_records,
                      normwise_error, oracle_outputs, oracle_variant, write_cases, write_records)
from .variants import DROPPED, emit_casadi, emit_sympy, null_variant, variants


class NothingToTime(Exception):
    """The params file's closed loop gives no record that both generated builds accept."""


def usable_records(exes: dict, gains: np.ndarray, rec: np.ndarray, desc: dict, rec_file: Path,
                   work: Path) -> tuple[np.ndarray, dict]:
    """The records both generated builds step with PAM_FTC_OK (all of them unless the loop
    diverges: then its last samples overflow single, or even double, precision); rec_file rewritten."""
    ok = np.ones(len(rec), bool)
    for name in ("gen_double", "gen_single"):
        ok &= harness_outputs(exes[name], "check", rec_file, work)[:len(rec), 0] == 0
    if ok.all():
        return rec, desc
    if not ok.any():
        raise NothingToTime(f"no record of the SIL run ({desc['source']}) is accepted by both generated "
                            "builds: the loop diverges at once")
    rec = rec[ok]
    write_records(rec_file, gains, rec)
    desc = {**desc, "n": int(len(rec)), "dropped_not_ok": int((~ok).sum()),
            "sha256": hashlib.sha256(gains.tobytes() + rec.tobytes()).hexdigest()}
    log(f"{desc['dropped_not_ok']} records dropped: a generated build refuses them (a diverging loop)")
    return rec, desc


def bench_step(params, work: Path, calls: int, repeats: int, trees: Trees) -> dict:
    t_start = time.perf_counter()
    log(f"records: SIL run of {params.scenario.name} ({params.simulation.horizon:g} s at "
        f"{rate(params.simulation.ts)}) ...")
    gains, rec, rec_desc = make_records(params)
    rec_file, cases_file = work / "records.bin", work / "cases.bin"
    write_records(rec_file, gains, rec)
    log("emitting CasADi and SymPy C ...")
    casadi_info = emit_casadi(work / "casadi", params)
    sympy_info = emit_sympy(work / "sympy", params)
    vs, NULL_VARIANT = variants(work, trees), null_variant(trees)   # noqa: N806
    # the hand-written baselines implement BASELINE_LAW only: for another law they are timed, not checked
    baselines_apply = law(params) == BASELINE_LAW
    file_law, base_law = law_label(law(params)), law_label(BASELINE_LAW)
    log(f"compiling {len(vs) + 1} harness executables ({' '.join(CFLAGS)}) ...")
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as ex:
        exes = dict(zip([v.name for v in vs] + [NULL_VARIANT.name],
                        ex.map(lambda v: build_variant(v, work), [*vs, NULL_VARIANT])))
    casadi_info["defined_symbols"] = [s for s in defined_symbols(exes["casadi_emitted"])
                                      if s.startswith(("pam_ftc_step", "casadi_step"))]
    assert "pam_ftc_step" in casadi_info["defined_symbols"], casadi_info["defined_symbols"]
    rec, rec_desc = usable_records(exes, gains, rec, rec_desc, rec_file, work)
    cases = make_cases(gains, rec)
    write_cases(cases_file, cases)

    # --- correctness first: a wrong fast variant is worthless
    o_law, o_const = oracle_variant(params)      # the oracle's own reading of the TOML
    log(f"checking every variant's outputs against the oracle ({law_label(o_law)}) ...")
    f32 = lambda a: np.asarray(a, dtype=np.float32).astype(float)  # noqa: E731
    ref = {"double": oracle_outputs(gains, rec, *o_law, constants=o_const),
           "single": oracle_outputs(f32(gains), f32(rec), *o_law,
                                    constants={k: float(f32(v)) for k, v in o_const.items()})}
    # records on which the command saturates (the oracle's v at the limit): the anti-windup branch
    saturated = int(np.count_nonzero(np.abs(ref["double"][:, 0]) >= o_const["u_max"])) if o_law[3] else None
    outputs, agreement = {}, {}
    for v in vs:
        o = harness_outputs(exes[v.name], "check", rec_file, work)
        outputs[v.name] = o
        ok_rc = bool(np.all(o[:, 0] == 0))
        nw = normwise_error(o[:, 1:], ref[v.precision])
        cw = componentwise_error(o[:, 1:], ref[v.precision])
        crit, tol = TOL[v.precision]
        agreement[v.name] = {
            "reference": f"tests/oracle.py step(), {law_label(o_law)}"
                         + (" on float-rounded inputs" if v.precision == "single" else ""),
            "all_status_ok": ok_rc, "normwise_error": dict(zip(OUTPUT_NAMES, map(float, nw))),
            "max_normwise_error": float(nw.max()), "max_componentwise_error": cw,
            "criterion": crit, "tolerance": tol,
            "applies": baselines_apply or not v.fixed_law,
            "ok": ok_rc and bool((cw if crit == "componentwise" else nw.max()) <= tol)}
        if not agreement[v.name]["applies"]:
            agreement[v.name]["note"] = (f"hand-written for {base_law}; the params file's law is {file_law}: "
                                         "not required to agree")
    for v in vs:                       # also against the generated build of the same precision
        gen = outputs["gen_double" if v.precision == "double" else "gen_single"]
        nw = float(normwise_error(outputs[v.name][:, 1:], gen[:, 1:]).max())
        cw = componentwise_error(outputs[v.name][:, 1:], gen[:, 1:])
        crit, tol = TOL[v.precision]
        agreement[v.name]["vs_generated"] = {"max_normwise_error": nw, "max_componentwise_error": cw,
                                             "bitwise_identical": _same_bits(outputs[v.name], gen),
                                             "criterion": crit, "tolerance": tol}
        agreement[v.name]["ok"] = agreement[v.name]["ok"] and (cw if crit == "componentwise" else nw) <= tol
    case_out = {v.name: harness_outputs(exes[v.name], "cases", cases_file, work) for v in vs if v.validates}
    for v in vs:
        if v.validates and not v.name.startswith("gen_"):
            gen = case_out["gen_double" if v.precision == "double" else "gen_single"]
            c = compare_cases(v.name, case_out[v.name], gen, cases, v.precision)
            agreement[v.name]["contract_cases"] = c
            agreement[v.name]["ok"] = agreement[v.name]["ok"] and c["ok"]
    probes, probe_what = make_probes(gains, rec)
    probes_file = work / "probes.bin"
    write_cases(probes_file, probes)
    probe_rc = {v.name: [int(x) for x in harness_outputs(exes[v.name], "cases", probes_file, work)[:len(probes), 0]]
                for v in vs if v.validates}
    threshold_probes = [{"input": w, **{name: rcs[i] for name, rcs in probe_rc.items()}}
                        for i, w in enumerate(probe_what)]
    all_ok = all(a["ok"] for a in agreement.values() if a["applies"])
    for name, a in agreement.items():
        if not a["ok"] and a["applies"]:
            log(f"DISAGREEMENT: {name}: {json.dumps({k: a[k] for k in a if k != 'normwise_error'})[:800]}")

    # --- callgrind: deterministic instruction counts
    log("callgrind (instructions inside the step function) ...")
    jobs = [(v.name, exes[v.name], v.entry, True) for v in [*vs, NULL_VARIANT]]
    jobs += [("harness_null:0", exes[NULL_VARIANT.name], "", False)]

    def cg(job):
        name, exe, entry, toggle = job
        passes = 0 if name.endswith(":0") else 1
        return name, callgrind(exe, entry, rec_file, work, passes=passes, toggle=toggle)

    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as ex:
        cgres = dict(ex.map(cg, jobs))
    null_all = callgrind(exes[NULL_VARIANT.name], "", rec_file, work, passes=1, toggle=False)
    harness_ir = (null_all["ir_total"] - cgres["harness_null:0"]["ir_total"]) / null_all["calls"]

    # --- wall clock: interleaved repeats, median
    log(f"timing: {repeats} interleaved repeats x {calls} calls per variant ...")
    order = [v.name for v in [*vs, NULL_VARIANT]]
    samples = {n: [] for n in order}
    for r in range(repeats):
        rot = order[r % len(order):] + order[:r % len(order)]
        for n in rot:
            samples[n].append(time_once(exes[n], rec_file, calls))
    timing = {n: {"calls": calls, "repeats": repeats, "ns_per_call": _stats(samples[n])} for n in order}

    base_ir = cgres["baseline_double"]["ir_per_call"]
    base_ns = timing["baseline_double"]["ns_per_call"]["median"]
    res = {}
    for v in vs:
        ir, ns = cgres[v.name]["ir_per_call"], timing[v.name]["ns_per_call"]["median"]
        m_ir, m_ns = cgres[v.match]["ir_per_call"], timing[v.match]["ns_per_call"]["median"]
        res[v.name] = {
            "description": v.description, "kind": v.kind, "precision": v.precision, "validates": v.validates,
            "entry": v.entry, "tanh": v.tanh, "match": v.match,
            "sources": [f"<work>/{Path(s).relative_to(work)}" if Path(s).is_relative_to(work) else shown(s)
                        for s in v.sources],
            "callgrind": cgres[v.name], "time": timing[v.name],
            "ratio_to_baseline": {"ir": ir / base_ir, "ns": ns / base_ns},
            "ratio_to_match": {"ir": ir / m_ir, "ns": ns / m_ns},
            "agreement": agreement[v.name]}
    return {
        "baseline": "baseline_double",
        "law": {"params": dict(zip(LAW_KEYS, law(params))), "baselines": dict(zip(LAW_KEYS, BASELINE_LAW)),
                "params_label": file_law, "baselines_label": base_law, "baselines_apply": baselines_apply,
                "oracle": dict(zip(LAW_KEYS, o_law)),     # u_max is inf without [actuator]: null in the JSON
                "constants": {k: x if math.isfinite(x) else None for k, x in o_const.items()},
                "saturated_records": saturated},
        "records": rec_desc, "n_contract_cases": int(len(case_out["gen_double"])),
        "compiler": {"cc": _cc(), "cflags": list(CFLAGS), "ldflags": list(LDFLAGS), "libs": list(LIBS)},
        "callgrind_method": "valgrind --tool=callgrind --collect-atstart=no --toggle-collect=<entry>: "
                            "instructions inside the entry and its callees (libm tanh, sqrt) over one pass of "
                            "the records; ir_per_call = ir_total / calls",
        "casadi": casadi_info, "sympy": sympy_info,
        "variants": res,
        "dropped_variants": DROPPED,
        "harness_overhead": {"callgrind_null_entry": cgres[NULL_VARIANT.name],
                             "ir_per_call_whole_loop": harness_ir,
                             "time": timing[NULL_VARIANT.name],
                             "note": "ns/call of every variant includes this loop (record copy, call, "
                                     "accumulation); Ir/call counts only the entry function"},
        "agreement_all_ok": all_ok,
        "threshold_probes": {"note": "status codes (0 OK, 5 PAM_FTC_ERR_RANGE, 4 PAM_FTC_ERR_STATE) where an "
                                     "intermediate overflows although the result is finite (p_hat near the "
                                     "largest float): each implementation decides by its own evaluation order; "
                                     "not part of the agreement check",
                             "cases": threshold_probes},
        "seconds": time.perf_counter() - t_start,
    }
