"""Hardening of the generated C: libFuzzer smoke runs, cppcheck/MISRA, and the SIL loop under ASan+UBSan.

(a) fuzz/run.py builds fuzz/pam_ftc_fuzz.c against generated/c and generated/c_f32 with
    -fsanitize=fuzzer,address,undefined and runs each for a short smoke run (the full 10^6-run
    campaign is `fuzz/run.py`'s default, not part of the suite); a negative control checks that
    a contract violation is reported as a finding.
(b) tools/cppcheck_report.py over generated/ reports no error-severity finding; a negative
    control checks that an error-severity finding makes it fail.
(c) simulation.sil.run_sil with the C compiled under -fsanitize=address,undefined runs in a
    subprocess with the ASan runtime preloaded; it must exit 0 with no sanitizer report.
Every build product goes to tmp_path. A missing tool fails a test; nothing is skipped.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ROOT / "generated"
FUZZ_RUN = ROOT / "fuzz" / "run.py"
CPPCHECK_REPORT = ROOT / "tools" / "cppcheck_report.py"
BUILDS = ["c", "c_f32"]
SMOKE_RUNS = 20_000
SANITIZER_MARKERS = ("runtime error", "ERROR: AddressSanitizer", "ERROR: LeakSanitizer",
                     "SUMMARY: UndefinedBehaviorSanitizer", "SUMMARY: AddressSanitizer")


def run(cmd: list, timeout: int = 240, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout,
                          cwd=ROOT, **kw)


def show(p: subprocess.CompletedProcess) -> str:
    return f"exit {p.returncode}\n--- stdout ---\n{p.stdout[-6000:]}\n--- stderr ---\n{p.stderr[-6000:]}"


def require(tool: str) -> None:
    assert shutil.which(tool), f"{tool} not on PATH (needed by this test)"


# ---------------------------------------------------------------------------------------------
# (a) libFuzzer smoke runs
# ---------------------------------------------------------------------------------------------

def fuzz(tmp_path: Path, generated: Path, runs: int, builds=BUILDS) -> tuple[subprocess.CompletedProcess, dict]:
    require("clang")
    out = tmp_path / "fuzz"
    p = run([sys.executable, FUZZ_RUN, "--runs", runs, "--max-total-time", 120, "--generated", generated,
             "--build-dir", out, "--builds", *builds])
    summary = out / "summary.json"
    return p, (json.loads(summary.read_text()) if summary.exists() else {})


def corpus_snapshot() -> dict[str, bytes]:
    return {str(f.relative_to(ROOT)): f.read_bytes() for f in sorted((ROOT / "fuzz" / "corpus").rglob("*"))
            if f.is_file()}


def test_fuzz_smoke_both_builds(tmp_path):
    seeds = corpus_snapshot()
    assert any("double" in k for k in seeds) and any("single" in k for k in seeds), sorted(seeds)
    p, summary = fuzz(tmp_path, GENERATED, SMOKE_RUNS)
    assert p.returncode == 0, show(p)
    results = {r["build"]: r for r in summary["results"]}
    assert sorted(results) == sorted(BUILDS), summary
    for b, r in results.items():
        assert r["ok"] and not r["findings"], r
        assert r["executions"] >= SMOKE_RUNS, r
        assert r["corpus_after"] >= r["seeds"] > 0, r
    assert {results["c"]["precision"], results["c_f32"]["precision"]} == {"double", "single"}
    # libFuzzer wrote its new inputs to the scratch copy, never to the committed seed corpus
    assert corpus_snapshot() == seeds


def test_fuzz_reports_a_contract_violation(tmp_path):
    """Negative control: a copy of the double build whose pam_ftc_step writes the state on
    PAM_FTC_ERR_STATE (the contract says errors leave it untouched) must be a finding."""
    bad = tmp_path / "generated" / "c"
    bad.mkdir(parents=True)
    shutil.copy(GENERATED / "c" / "pam_ftc.h", bad)
    original = (GENERATED / "c" / "pam_ftc.c").read_text()
    (bad / "pam_ftc.c").write_text("#define pam_ftc_step pam_ftc_step_orig\n" + original + textwrap.dedent("""
        #undef pam_ftc_step
        int pam_ftc_step(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
        {
            int rc = pam_ftc_step_orig(st, in, out);
            if (rc == PAM_FTC_ERR_STATE) {
                st->p_hat[0] = 1.0;  /* the deliberate bug */
            }
            return rc;
        }
        """))
    p, summary = fuzz(tmp_path, tmp_path / "generated", 50_000, builds=["c"])
    assert p.returncode == 1, show(p)
    (r,) = summary["results"]
    assert not r["ok"] and r["findings"], r
    assert all(Path(f).is_relative_to(tmp_path) for f in r["findings"]), r


# Deliberate violations of the set_gains / ready contract, each a wrapper around
# the real function renamed NAME_orig: the fuzzer must report every one.
API_BUGS = {
    "set_gains_resets_estimates": ("pam_ftc_set_gains", """
        int pam_ftc_set_gains(pam_ftc_state *st, const pam_ftc_gains *g)
        {
            int rc = pam_ftc_set_gains_orig(st, g);
            if (rc == PAM_FTC_OK) {
                st->g_hat[3] = 0.0;  /* the deliberate bug: the estimates are not kept */
            }
            return rc;
        }
        """),
    "set_gains_refusal_writes_state": ("pam_ftc_set_gains", """
        int pam_ftc_set_gains(pam_ftc_state *st, const pam_ftc_gains *g)
        {
            int rc = pam_ftc_set_gains_orig(st, g);
            if (rc == PAM_FTC_ERR_GAINS) {
                st->ready = 0u;  /* the deliberate bug: a refusal stops a running controller */
            }
            return rc;
        }
        """),
    "step_ignores_ready": ("pam_ftc_step", """
        int pam_ftc_step(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
        {
            int rc;
            if (st != NULL && st->ready != PAM_FTC_READY) {
                uint32_t ready = st->ready;
                st->ready = PAM_FTC_READY;  /* the deliberate bug: k[] used without valid gains */
                rc = pam_ftc_step_orig(st, in, out);
                st->ready = ready;
            } else {
                rc = pam_ftc_step_orig(st, in, out);
            }
            return rc;
        }
        """),
}


@pytest.mark.parametrize("bug", sorted(API_BUGS))
def test_fuzz_reports_a_set_gains_contract_violation(tmp_path, bug):
    """Negative controls for the new API: set_gains that does not keep the estimates, a refused
    set_gains that writes the state, a step that computes on a state never given valid gains."""
    name, wrapper = API_BUGS[bug]
    bad = tmp_path / "generated" / "c_f32"
    bad.mkdir(parents=True)
    shutil.copy(GENERATED / "c_f32" / "pam_ftc.h", bad)
    original = (GENERATED / "c_f32" / "pam_ftc.c").read_text()
    (bad / "pam_ftc.c").write_text(f"#define {name} {name}_orig\n" + original
                                   + f"\n#undef {name}\n" + textwrap.dedent(wrapper))
    p, summary = fuzz(tmp_path, tmp_path / "generated", 50_000, builds=["c_f32"])
    assert p.returncode == 1, show(p)
    (r,) = summary["results"]
    assert not r["ok"] and r["findings"], r
    assert all(Path(f).is_relative_to(tmp_path) for f in r["findings"]), r


# ---------------------------------------------------------------------------------------------
# (b) cppcheck with the MISRA addon
# ---------------------------------------------------------------------------------------------

def cppcheck_report(tmp_path: Path, generated: Path) -> tuple[subprocess.CompletedProcess, list[dict]]:
    require("cppcheck")
    out = tmp_path / "cppcheck.json"
    p = run([sys.executable, CPPCHECK_REPORT, "--generated", generated, "--json", out])
    return p, (json.loads(out.read_text())["findings"] if out.exists() else [])


def test_cppcheck_no_error_findings(tmp_path):
    p, findings = cppcheck_report(tmp_path, GENERATED)
    errors = [f for f in findings if f["severity"] == "error"]
    assert p.returncode == 0 and not errors, show(p)
    json_builds = {f["build"] for f in findings}
    assert json_builds <= set(BUILDS)
    # the MISRA addon really ran (the generated C has documented advisory deviations, e.g. 2.5)
    assert any(f["id"].startswith("misra-c2012-") for f in findings), show(p)


# Every finding that remains must be a deviation documented in the generated DEVIATIONS.md.
DOCUMENTED = {"misra-c2012-2.5": "2.5 (Advisory)", "misra-c2012-8.7": "8.7 (Advisory)",
              "misra-c2012-20.7": "20.7 (Required)", "unusedFunction": "unusedFunction"}
DOCUMENTED_SINGLE = {"misra-c2012-19.2": "19.2 (Advisory)", "misra-c2012-2.3": "2.3 (Advisory)"}


def test_cppcheck_findings_are_documented_deviations(tmp_path):
    _, findings = cppcheck_report(tmp_path, GENERATED)
    for build in BUILDS:
        allowed = {**DOCUMENTED, **(DOCUMENTED_SINGLE if build == "c_f32" else {})}
        found = {f["id"] for f in findings if f["build"] == build}
        assert found <= set(allowed), (build, found - set(allowed))
        text = (GENERATED / build / "DEVIATIONS.md").read_text()
        for rule_text in allowed.values():
            assert rule_text in text, (build, rule_text)


def test_cppcheck_report_fails_on_an_error_finding(tmp_path):
    """Negative control: an out-of-bounds read appended to a copy is an error-severity finding."""
    bad = tmp_path / "generated" / "c"
    bad.mkdir(parents=True)
    shutil.copy(GENERATED / "c" / "pam_ftc.h", bad)
    (bad / "pam_ftc.c").write_text((GENERATED / "c" / "pam_ftc.c").read_text() + textwrap.dedent("""
        int pam_ftc_bad(const pam_ftc_state *st);
        int pam_ftc_bad(const pam_ftc_state *st)
        {
            return st->g_hat[PAM_FTC_N_G_HAT] > 0.0;
        }
        """))
    p, findings = cppcheck_report(tmp_path, tmp_path / "generated")
    assert p.returncode == 1, show(p)
    assert any(f["severity"] == "error" and f["id"] == "arrayIndexOutOfBounds" for f in findings), show(p)


# ---------------------------------------------------------------------------------------------
# (c) the software-in-the-loop closed loop under ASan + UBSan
# ---------------------------------------------------------------------------------------------

SIL_SCRIPT = """
import sys
from pathlib import Path
import simulation.sil as sil
from derivation.params import load_params
sil.BUILD = Path(sys.argv[2])  # generated variants and libraries under tmp_path, not build/sil
r = sil.run_sil(load_params(), sys.argv[1], horizon=2.0,
                cflags=("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"))
print("samples", len(r["t"]), "x_final", *r["x_final"])
"""


def asan_runtime() -> str:
    require("gcc")
    lib = run(["gcc", "-print-file-name=libasan.so"]).stdout.strip()
    assert lib and Path(lib).is_absolute() and Path(lib).exists(), \
        f"gcc has no ASan runtime (gcc -print-file-name=libasan.so gave {lib!r})"
    return lib


@pytest.mark.parametrize("precision", ["double", "single"])
def test_sil_under_asan_ubsan(tmp_path, precision):
    env = dict(os.environ)
    env["LD_PRELOAD"] = asan_runtime()
    env["ASAN_OPTIONS"] = "detect_leaks=0"  # the interpreter's own allocations are not leaks of the C
    env["UBSAN_OPTIONS"] = "halt_on_error=1:print_stacktrace=1"
    # the package may be installed without `simulation`; run from the repo root like the suite does
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    p = run([sys.executable, "-c", SIL_SCRIPT, precision, tmp_path / "sil"], timeout=300, env=env)
    text = p.stdout + p.stderr
    assert p.returncode == 0, show(p)
    for marker in SANITIZER_MARKERS:
        assert marker not in text, show(p)
    assert "samples 2000" in p.stdout, show(p)
    # the library that ran really is instrumented (guards against cflags being dropped)
    libs = list((tmp_path / "sil" / "lib").glob("*.so"))
    assert len(libs) == 1, libs
    undefined = run(["nm", "-D", "--undefined-only", libs[0]]).stdout
    assert "__asan_" in undefined and "__ubsan_handle_" in undefined, undefined


# ---------------------------------------------------------------------------------------------
# (a') the fuzzer over a robust "sampled" + saturated tree
# ---------------------------------------------------------------------------------------------

def sampled_saturated_tree(tmp_path: Path) -> Path:
    """A params copy with robust "sampled" and saturate = true, its C generated into tmp_path."""
    from conftest import mutate_params
    from codegen.emit import render_tree, write_tree
    from derivation.params import load_params
    text = mutate_params("controller", "robust", '"sampled"')
    path = tmp_path / "fuzz_sampled_sat.toml"
    path.write_text(mutate_params("actuator", "saturate", "true", text))
    out = tmp_path / "generated"
    write_tree(render_tree(load_params(path)), out)
    return out


def test_fuzz_smoke_sampled_saturated(tmp_path):
    """Both builds of a sampled + saturated tree, the smoke size: no finding under the harness's
    contract (state unchanged on error, finite outputs on OK, |v| <= PAM_FTC_V_MAX on OK)."""
    gen = sampled_saturated_tree(tmp_path)
    for build in BUILDS:
        header = (gen / build / "pam_ftc.h").read_text()
        assert "#define PAM_FTC_V_MAX" in header and "#define PAM_FTC_EPS_W" in header
    p, summary = fuzz(tmp_path, gen, SMOKE_RUNS)
    assert p.returncode == 0, show(p)
    results = {r["build"]: r for r in summary["results"]}
    assert sorted(results) == sorted(BUILDS), summary
    for r in results.values():
        assert r["ok"] and not r["findings"] and r["executions"] >= SMOKE_RUNS, r
        assert r["variant"] == {"robust": "sampled", "saturate": True}, r
    assert "robust sampled, saturated" in p.stdout


def test_fuzz_reports_a_command_beyond_the_valve_limit(tmp_path):
    """Negative control: a copy of the sampled + saturated float build whose step returns OK with
    v one float step beyond PAM_FTC_V_MAX when it saturates must be a finding, trapped by the
    harness's valve-limit check (compiled in for saturated builds) and by no other."""
    gen = sampled_saturated_tree(tmp_path)
    src = gen / "c_f32"
    original = (src / "pam_ftc.c").read_text()
    (src / "pam_ftc.c").write_text("#define pam_ftc_step pam_ftc_step_orig\n" + original + textwrap.dedent("""
        #undef pam_ftc_step
        int pam_ftc_step(pam_ftc_state *st, const pam_ftc_input *in, pam_ftc_output *out)
        {
            int rc = pam_ftc_step_orig(st, in, out);
            if (rc == PAM_FTC_OK && out->v == PAM_FTC_V_MAX) {
                out->v = nextafterf(out->v, 1.0f);  /* the deliberate bug */
            }
            return rc;
        }
        """))
    p, summary = fuzz(tmp_path, gen, 50_000, builds=["c_f32"])
    assert p.returncode == 1, show(p)
    (r,) = summary["results"]
    assert not r["ok"] and r["findings"], r
    assert all(Path(f).is_relative_to(tmp_path) for f in r["findings"]), r
    harness = (ROOT / "fuzz" / "pam_ftc_fuzz.c").read_text().splitlines()
    line = next(i for i, s in enumerate(harness, 1) if "REQUIRE(v_within_limit(out));" in s)
    assert f"pam_ftc_fuzz.c:{line}:" in Path(r["log"]).read_text(), r["log"]


@pytest.mark.parametrize("robust,saturate", [("sampled", False), ("paper", True), ("sampled", True)])
def test_variant_single_build_symbols(robust, saturate, tmp_path):
    """The float build of each issue-11 variant, -O0 and -O2 under the strict flags: no heap, no
    stdio, no writable file-scope data, and no libm beyond test_codegen_c's FLOAT_LIBM and
    VARIANT_FLOAT_LIBM (both empty: min and max are the file's own pam_ftc_fminf
    for the sampled width or the limit, pam_ftc_fmaxf for the limit)."""
    from conftest import mutate_params
    from codegen.emit import render_tree, write_tree
    from derivation.params import load_params
    from test_codegen_c import (DATA_TYPES, DOUBLE_LIBM, FLOAT_LIBM, FORBIDDEN_CALLS, STRICT,
                                VARIANT_FLOAT_LIBM, nm_symbols, undefined)
    require("gcc")
    path = tmp_path / "sym.toml"
    path.write_text(mutate_params("actuator", "saturate", "true" if saturate else "false",
                                  mutate_params("controller", "robust", f'"{robust}"')))
    write_tree(render_tree(load_params(path)), tmp_path / "gen")
    for opt in ("-O0", "-O2"):
        obj = tmp_path / f"step{opt}.o"
        p = run(["gcc", *STRICT, opt, "-c", tmp_path / "gen" / "c_f32" / "pam_ftc.c", "-o", obj])
        assert p.returncode == 0, show(p)
        und = undefined(obj)
        assert und <= FLOAT_LIBM | VARIANT_FLOAT_LIBM, sorted(und - FLOAT_LIBM - VARIANT_FLOAT_LIBM)
        assert not und & (DOUBLE_LIBM | FORBIDDEN_CALLS), sorted(und & (DOUBLE_LIBM | FORBIDDEN_CALLS))
        assert not [s for s in nm_symbols(obj) if s[0] in DATA_TYPES]
        if opt == "-O0":            # the variant's operations are really the file's own functions here
            local = {name for typ, name in nm_symbols(obj) if typ == "t"}
            assert ("pam_ftc_fmaxf" in local) == saturate and "pam_ftc_fminf" in local, sorted(local)
