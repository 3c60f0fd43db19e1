#!/usr/bin/env python3
"""Build and run the libFuzzer harness fuzz/pam_ftc_fuzz.c against each generated C build.

For each build folder (generated/c = double, generated/c_f32 = single) this
  1. compiles  clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
     harness + generated pam_ftc.c into <build-dir>/pam_ftc_fuzz_<build>;
  2. copies the committed seeds fuzz/corpus/<precision>/ into a scratch corpus
     <build-dir>/corpus/<build>/ (libFuzzer adds its new inputs there, never to fuzz/corpus/);
  3. runs  -runs=N  capped by  -max_total_time, with -print_final_stats=1, crash artifacts to
     <build-dir>/artifacts/<build>/;
  4. reports executions, exec/s and wall time from libFuzzer's final stats.

Exit status: 0 when every build ran >= N executions with no finding; 1 on any finding (a crash,
sanitizer report, timeout or OOM: the artifact path is printed; rerun it with
`<binary> <artifact>`), or when fewer than N executions ran (the time cap hit first);
2 when a build or the run itself could not be done. A JSON summary goes to
<build-dir>/summary.json. Only the standard library is needed.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HARNESS = ROOT / "fuzz" / "pam_ftc_fuzz.c"
SANITIZE = ["-g", "-O1", "-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all"]
FINDING_PREFIXES = ("crash-", "leak-", "timeout-", "oom-")
STAT = re.compile(r"^stat::(\w+):\s+(\d+)", re.M)
DONE = re.compile(r"^Done (\d+) runs in (\d+) second", re.M)

PROBE = r"""
#include <stdio.h>
#include "pam_ftc.h"
int main(void)
{
    /* the harness's record: gains | estimates | input (pam_ftc_state also holds k[] and ready) */
    printf("%d %d\n", (int)sizeof(pam_ftc_real),
           (int)(sizeof(pam_ftc_gains) + (PAM_FTC_N_P_HAT + PAM_FTC_N_G_HAT) * sizeof(pam_ftc_real)
                 + sizeof(pam_ftc_input)));
    return 0;
}
"""


class RunError(Exception):
    """A build or run step that could not be done (exit status 2)."""


def precision_of(src: Path) -> str:
    header = (src / "pam_ftc.h").read_text()
    if re.search(r"typedef\s+float\s+pam_ftc_real\s*;", header):
        return "single"
    if re.search(r"typedef\s+double\s+pam_ftc_real\s*;", header):
        return "double"
    raise RunError(f"{src / 'pam_ftc.h'}: no `typedef float|double pam_ftc_real;`")


def variant_of(src: Path) -> dict:
    """The build's step variant, from its header's macros: robust "sampled" defines PAM_FTC_EPS_W,
    a saturated build PAM_FTC_V_MAX (the harness then also checks |out->v| <= PAM_FTC_V_MAX)."""
    header = (src / "pam_ftc.h").read_text()
    return {"robust": "sampled" if re.search(r"^#define PAM_FTC_EPS_W\b", header, re.M) else "paper",
            "saturate": bool(re.search(r"^#define PAM_FTC_V_MAX\b", header, re.M))}


def run_checked(cmd: list[str], what: str) -> subprocess.CompletedProcess:
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if p.returncode != 0:
        raise RunError(f"{what} failed ({p.returncode}):\n  {' '.join(map(str, cmd))}\n{p.stdout}{p.stderr}")
    return p


def record_size(cc: str, src: Path, out_dir: Path) -> int:
    """Bytes of one fuzz record (gains + estimates + input) of this build, asked from the compiler."""
    with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
        c, exe = Path(tmp) / "probe.c", Path(tmp) / "probe"
        c.write_text(PROBE)
        run_checked([cc, "-I", src, c, "-o", exe], "record-size probe build")
        return int(run_checked([exe], "record-size probe").stdout.split()[1])


def build(cc: str, src: Path, out: Path, extra_cflags: list[str]) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    run_checked([cc, *SANITIZE, *extra_cflags, "-I", src, HARNESS, src / "pam_ftc.c", "-lm", "-o", out],
                f"fuzzer build of {src}")


def prepare_corpus(seeds: Path, scratch: Path, keep: bool, size: int) -> int:
    if scratch.exists() and not keep:
        shutil.rmtree(scratch)
    scratch.mkdir(parents=True, exist_ok=True)
    n = 0
    for f in sorted(seeds.glob("*")) if seeds.is_dir() else []:
        if f.is_file():
            if f.stat().st_size > size:
                print(f"  warning: seed {f.name} is {f.stat().st_size} bytes > record size {size} "
                      f"(stale? rerun fuzz/make_seeds.py)", file=sys.stderr)
            shutil.copy2(f, scratch / f.name)
            n += 1
    return n


def fuzz_one(args, build_name: str) -> dict:
    src = (args.generated / build_name).resolve()
    if not (src / "pam_ftc.c").exists():
        raise RunError(f"{src}/pam_ftc.c does not exist")
    precision = precision_of(src)
    if not re.search(r"\bint\s+pam_ftc_set_gains\s*\(", (src / "pam_ftc.h").read_text()):
        raise RunError(f"{src / 'pam_ftc.h'} has no pam_ftc_set_gains: it predates the API the harness "
                       f"calls (set_gains, validated once); regenerate it")
    variant = variant_of(src)
    bdir = args.build_dir.resolve()
    bdir.mkdir(parents=True, exist_ok=True)
    exe = bdir / f"pam_ftc_fuzz_{build_name}"
    size = record_size(args.cc, src, bdir)
    t0 = time.monotonic()
    build(args.cc, src, exe, args.cflags)
    t_build = time.monotonic() - t0
    scratch = bdir / "corpus" / build_name
    n_seeds = prepare_corpus(args.corpus / precision, scratch, args.keep_corpus, size)
    artifacts = bdir / "artifacts" / build_name
    if artifacts.exists():
        shutil.rmtree(artifacts)
    artifacts.mkdir(parents=True)
    log = bdir / f"fuzz_{build_name}.log"
    cmd = [str(exe), str(scratch), f"-runs={args.runs}", f"-max_total_time={args.max_total_time}",
           f"-max_len={size}", f"-seed={args.seed}", f"-timeout={args.timeout}", "-print_final_stats=1",
           f"-artifact_prefix={artifacts}/", *args.libfuzzer_arg]
    env = dict(os.environ)
    env.setdefault("UBSAN_OPTIONS", "halt_on_error=1:print_stacktrace=1")
    env.setdefault("ASAN_OPTIONS", "abort_on_error=0")
    print(f"[{build_name}] {precision}, robust {variant['robust']}{', saturated' if variant['saturate'] else ''}: "
          f"{n_seeds} seeds, record {size} bytes, built in {t_build:.1f} s; "
          f"fuzzing -runs={args.runs} (cap {args.max_total_time} s)", flush=True)
    t0 = time.monotonic()
    with open(log, "w") as fh:
        p = subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env)
    wall = time.monotonic() - t0
    text = log.read_text(errors="replace")
    stats = {k: int(v) for k, v in STAT.findall(text)}
    done = DONE.search(text)
    execs = stats.get("number_of_executed_units", int(done.group(1)) if done else 0)
    findings = sorted(str(f) for f in artifacts.iterdir() if f.name.startswith(FINDING_PREFIXES))
    sanitizer = [line for line in text.splitlines()
                 if "runtime error" in line or "ERROR: AddressSanitizer" in line
                 or "ERROR: libFuzzer" in line or "SUMMARY: " in line]
    problems = []
    if p.returncode != 0:
        problems.append(f"libFuzzer exited with {p.returncode}")
    if findings:
        problems.append(f"{len(findings)} finding(s): " + ", ".join(findings))
    if sanitizer:
        problems.append("sanitizer/libFuzzer report: " + sanitizer[0].strip())
    if not stats:
        problems.append("no final stats in the libFuzzer log")
    if execs < args.runs:
        problems.append(f"only {execs} executions < required {args.runs} (time cap {args.max_total_time} s hit?)")
    res = {"build": build_name, "precision": precision, "variant": variant, "binary": str(exe), "log": str(log),
           "returncode": p.returncode, "executions": execs,
           # libFuzzer divides by whole seconds: 0 for a run shorter than one second
           "exec_per_sec_libfuzzer": stats.get("average_exec_per_sec") or None,
           "exec_per_sec_wall": round(execs / wall, 1) if wall > 0 else None,
           "wall_seconds": round(wall, 2), "build_seconds": round(t_build, 2),
           "new_units": stats.get("new_units_added"), "peak_rss_mb": stats.get("peak_rss_mb"),
           "seeds": n_seeds, "corpus_after": len(list(scratch.iterdir())), "findings": findings,
           "problems": problems, "ok": not problems}
    status = "ok" if res["ok"] else "FAIL"
    print(f"[{build_name}] {status}: {execs} executions in {wall:.1f} s wall "
          f"({res['exec_per_sec_wall']} exec/s wall, libFuzzer avg {res['exec_per_sec_libfuzzer']} exec/s), "
          f"{res['new_units']} new units, corpus {n_seeds} -> {res['corpus_after']}, "
          f"peak RSS {res['peak_rss_mb']} MB; log {log}", flush=True)
    for msg in problems:
        print(f"[{build_name}]   {msg}", flush=True)
    if findings or sanitizer:
        tail = "\n".join(text.splitlines()[-40:])
        print(f"--- last lines of {log} ---\n{tail}\n--- reproduce: {exe} <artifact> ---", flush=True)
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=1_000_000,
                    help="libFuzzer -runs per build; fewer executions is a failure (default 1000000)")
    ap.add_argument("--max-total-time", type=int, default=900,
                    help="libFuzzer -max_total_time cap per build, seconds (default 900)")
    ap.add_argument("--builds", nargs="+", default=["c", "c_f32"], metavar="FOLDER",
                    help="folders under --generated to fuzz (default: c c_f32)")
    ap.add_argument("--params", type=Path, default=None,
                    help="fuzz the C generated from this params file (generated/ for params/paper.toml, "
                         "build/<stem>/ for another; its outputs then go to build/<stem>/fuzz)")
    ap.add_argument("--strict", action="store_true", help="with --params: exit 3 when the file draws plausibility warnings (nothing run)")
    ap.add_argument("--generated", type=Path, default=None,
                    help="root of the generated C folders (default generated/, or --params's)")
    ap.add_argument("--build-dir", type=Path, default=None,
                    help="binaries, scratch corpora, logs, artifacts (default build/fuzz)")
    ap.add_argument("--corpus", type=Path, default=ROOT / "fuzz" / "corpus",
                    help="committed seed corpus root with double/ and single/ (default fuzz/corpus; read only)")
    ap.add_argument("--keep-corpus", action="store_true",
                    help="keep the scratch corpus of a previous run instead of starting from the seeds")
    ap.add_argument("--seed", type=int, default=1,
                    help="libFuzzer -seed (default 1; libFuzzer's timers still make runs differ slightly; 0 = random)")
    ap.add_argument("--timeout", type=int, default=10, help="libFuzzer per-input -timeout, seconds (default 10)")
    ap.add_argument("--parallel", action="store_true", help="fuzz the builds concurrently (one process each)")
    ap.add_argument("--cc", default=os.environ.get("FUZZ_CC", "clang"), help="clang with libFuzzer (default clang)")
    ap.add_argument("--cflags", nargs="*", default=[], help="extra compiler flags for the fuzz builds")
    ap.add_argument("--libfuzzer-arg", action="append", default=[], metavar="ARG",
                    help="extra libFuzzer flag, e.g. --libfuzzer-arg=-use_value_profile=1 (repeatable)")
    args = ap.parse_args(argv)
    if args.runs < 1 or args.max_total_time < 1 or args.timeout < 1:
        ap.error("--runs, --max-total-time and --timeout must be >= 1")
    if args.params is not None:
        sys.path.insert(0, str(ROOT))
        from codegen.emit import tree_for
        from derivation.cli import announce, check_out, default_out, load_for_run
        params = load_for_run(args.params, args.strict)
        args.generated = args.generated or tree_for(params)
        args.build_dir = check_out(args.build_dir or default_out(params, ROOT / "build" / "fuzz", "fuzz"),
                                   "--build-dir")
        announce(params)
    args.generated = args.generated or ROOT / "generated"
    args.build_dir = args.build_dir or ROOT / "build" / "fuzz"
    if shutil.which(args.cc) is None:
        print(f"error: {args.cc} not found (clang with libclang-rt-dev provides libFuzzer)", file=sys.stderr)
        return 2

    results, errors = [], []
    if args.parallel and len(args.builds) > 1:
        from concurrent.futures import ThreadPoolExecutor
        with ThreadPoolExecutor(len(args.builds)) as pool:
            futures = {b: pool.submit(fuzz_one, args, b) for b in args.builds}
        for b, f in futures.items():
            try:
                results.append(f.result())
            except RunError as e:
                errors.append(f"[{b}] {e}")
    else:
        for b in args.builds:
            try:
                results.append(fuzz_one(args, b))
            except RunError as e:
                errors.append(f"[{b}] {e}")
    args.build_dir.mkdir(parents=True, exist_ok=True)
    (args.build_dir / "summary.json").write_text(
        json.dumps({"runs": args.runs, "results": results, "errors": errors}, indent=2) + "\n")
    for e in errors:
        print(f"error: {e}", file=sys.stderr)
    if errors:
        return 2
    bad = [r["build"] for r in results if not r["ok"]]
    print(f"fuzz: {'FAILED: ' + ', '.join(bad) if bad else 'all builds ok'} "
          f"(summary {args.build_dir / 'summary.json'})")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    from derivation.cli import guarded
    sys.exit(guarded("fuzz/run.py", main))
