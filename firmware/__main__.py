"""CLI: python -m firmware {build,pil,table} [--params F]: the controller generated from a params
file on the Cortex-M4F (and, in build's target matrix, the Cortex-M3 and the double build).

Exit status: 0 success; 1 a step failed (compile error, QEMU crash, outputs not bit-identical);
2 a required tool is missing, or the params file or an option is invalid (nothing written).
"""
from __future__ import annotations

import argparse
import contextlib
import json
import shutil
import sys
from pathlib import Path

from derivation.cli import STRICT_HELP
from derivation.params import DEFAULT_PARAMS

from .tools import MissingTool, ToolError

EPILOG = ("exit status: 0 success; 1 a step failed (compile error, QEMU crash, outputs not "
          "bit-identical); 2 a required tool is missing, or the params file or an option is invalid "
          "(nothing written); 130 interrupted")
RUNS_MAX, TIMEOUT_MAX = 10, 86_400.0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS,
                   help="params TOML file (default: params/paper.toml)")
    p.add_argument("--strict", action="store_true", help=STRICT_HELP)
    p.add_argument("--out", type=Path, default=None,
                   help="build directory; report.json is written there (default: build/firmware for "
                        "params/paper.toml, build/<params stem>/firmware for any other file)")
    p.add_argument("--source", type=Path, default=None,
                   help="the controller's C file, pam_ftc.h beside it (default: c_f32/pam_ftc.c "
                        "generated from --params: generated/ for params/paper.toml, build/<stem>/ "
                        "otherwise)")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m firmware", description=__doc__.splitlines()[0],
                                 epilog=EPILOG)
    sub = ap.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="cross-compile for the Cortex-M4F; sizes and stack figures",
                       epilog=EPILOG,
                       description="Cross-compile the controller for the Cortex-M4F, link the example "
                                   "firmware (its reference, start and sample period from the params "
                                   "file) and the PIL harness, report text/data/bss, the linked "
                                   "step's text including libm, and pam_ftc_step's worst-case stack "
                                   "(.su + call graph, disassembly, painted on QEMU).")
    _common(b)
    b.add_argument("--no-paint", action="store_true", help="skip the stack-painting run on QEMU")
    b.add_argument("--no-run-example", action="store_true", help="do not run the example on QEMU")
    b.add_argument("--no-matrix", action="store_true",
                   help="skip the target matrix (Cortex-M4F -O2/-Os/-O0, Cortex-M3, the double build: "
                        "sizes, stack, instructions per step); an earlier matrix is kept")
    from .inputs import CASES_MAX, SEQ_MAX, fixed_cases
    from .pil import REPS_MAX
    p = sub.add_parser("pil", help="processor-in-the-loop on QEMU vs x86, bit for bit", epilog=EPILOG,
                       description="Run the closed-loop sequence of the params file's SIL run and "
                                   "random single steps through pam_ftc_step on QEMU's Cortex-M4F and "
                                   "natively on x86-64; compare every output bit for bit; count "
                                   "instructions per step on the M4.")
    _common(p)
    p.add_argument("--cases", type=int, default=2000,
                   help=f"random single-step cases (default 2000, at most {CASES_MAX - fixed_cases()}; "
                        f"{fixed_cases()} tanh-range and hand-made cases are added)")
    p.add_argument("--seed", type=int, default=20261201, help="seed of the random cases")
    p.add_argument("--reps", type=int, default=50,
                   help=f"repetitions of each timed step (default 50, at most {REPS_MAX}; "
                        "resolution 40/reps instructions)")
    p.add_argument("--timed", type=int, default=None,
                   help=f"time only the first N steps of the sequence (default: all; at most {SEQ_MAX})")
    p.add_argument("--seq-len", type=int, default=None,
                   help="use only the first N steps of the closed-loop sequence (default: all "
                        f"horizon/ts samples of the SIL run, at most {SEQ_MAX})")
    p.add_argument("--runs", type=int, default=1,
                   help=f"QEMU runs (at most {RUNS_MAX}); with 2 or more the instruction counts are "
                        "checked for determinism")
    p.add_argument("--timeout", type=float, default=300,
                   help="seconds per QEMU run (default 300)")
    p.add_argument("--require-bit-exact", action=argparse.BooleanOptionalAction, default=True,
                   help="exit 1 unless every output is bit-identical to x86 (default: on)")
    p.add_argument("--json", action="store_true", help="print the report section as JSON")
    p.add_argument("--no-contraction", action="store_true",
                   help="skip the informational build with the compiler's default flags (gnu17, "
                        "-ffp-contract=fast: FMAs) and its difference from x86")
    t = sub.add_parser("table", help="the target matrix of report.json as a Markdown table",
                       epilog="exit status: 0 printed; 1 no matrix for this params file in the report "
                              "(run python -m firmware build); 2 an invalid params file or option",
                       description="Print the target matrix that python -m firmware build wrote into "
                                   "<out>/report.json as a Markdown table with its notes.")
    t.add_argument("--params", type=Path, default=DEFAULT_PARAMS,
                   help="params TOML file (default: params/paper.toml)")
    t.add_argument("--out", type=Path, default=None,
                   help="the build directory holding report.json (default as for build)")
    return ap


def check_options(args) -> None:
    """Refuse a count or a time outside what the harness holds, as a UsageError (exit 2)."""
    import math

    from derivation.cli import UsageError

    from .inputs import CASES_MAX, SEQ_MAX, fixed_cases
    from .pil import REPS_MAX
    if args.command != "pil":
        return
    limits = {"--cases": (args.cases, CASES_MAX - fixed_cases()), "--reps": (args.reps, REPS_MAX),
              "--timed": (args.timed, SEQ_MAX), "--seq-len": (args.seq_len, SEQ_MAX),
              "--runs": (args.runs, RUNS_MAX)}
    for name, (value, hi) in limits.items():
        if value is not None and not 1 <= value <= hi:
            why = (f" (the harness holds {CASES_MAX} cases, {fixed_cases()} of them fixed)"
                   if name == "--cases" else "")
            raise UsageError(f"{name} = {value}: must be in 1..{hi}{why}")
    if not 0 <= args.seed < 2**63:
        raise UsageError(f"--seed = {args.seed}: must be in 0..2**63-1")
    if not (math.isfinite(args.timeout) and 1 <= args.timeout <= TIMEOUT_MAX):
        raise UsageError(f"--timeout = {args.timeout:g}: must be in 1..{TIMEOUT_MAX:g} seconds")


def prepare(args):
    """Options, params file, --out and --source checked before anything is written."""
    from derivation.cli import UsageError, announce, check_out, load_checked, load_for_run

    from .tools import out_for, source_for
    check_options(args)
    params = load_for_run(args.params, args.strict) if args.command != "table" else load_checked(args.params)
    out = check_out(args.out if args.out is not None else out_for(params))
    announce(params)
    if args.command == "table":
        return params, out, None
    if args.source is not None:
        if not args.source.is_file() or not (args.source.parent / "pam_ftc.h").is_file():
            raise UsageError(f"--source = {args.source}: not a C file with pam_ftc.h beside it")
        source = args.source
    else:
        source = source_for(params)
    return params, out, source


def table(out: Path, params) -> int:
    """python -m firmware table: the report's matrix as Markdown on stdout."""
    from .build import report_sha
    from .table import markdown
    path = out / "report.json"
    try:
        rows = json.loads(path.read_text()).get("matrix") if path.exists() else None
    except (OSError, ValueError) as e:
        rows = None
        print(f"python -m firmware table: {path} is unreadable ({e})", file=sys.stderr)
    if not rows or report_sha(rows) != params.sha256:
        print(f"python -m firmware table: no target matrix for {params.path} in {path}: run "
              f"python -m firmware build --params {params.path}", file=sys.stderr)
        return 1
    print(markdown(rows), end="")
    return 0


@contextlib.contextmanager
def staged_out(out: Path):
    """Run in a staging folder beside ``out`` and publish it as ``out`` all-or-nothing
    (derivation.publish): a kill or an error leaves the old build folder. What the old folder holds
    and this run does not rebuild (the other command's products) moves over; report.json starts
    from the old one, so that build and pil sections merge."""
    from derivation.publish import publishing
    old = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    with publishing(out.parent, [out.name], "python -m firmware", keep=old) as stage:
        work = stage[out.name]
        if (out / "report.json").is_file():
            shutil.copy2(out / "report.json", work / "report.json")
        yield work


def relocate(work: Path, out: Path) -> None:
    """The staging folder's paths in report.json, as they will be once published (``out``)."""
    path = work / "report.json"
    if path.is_file():
        text = path.read_text()
        path.write_text(text.replace(json.dumps(str(work))[1:-1], json.dumps(str(out))[1:-1]))


def run_build(args, out: Path, source: Path, params, final: Path | None = None) -> int:
    """python -m firmware build: the reference configuration in detail, then the target matrix
    (built in ``out``, published as ``final``)."""
    from .build import build, merge_report, print_build
    from .matrix import double_source, matrix
    from .table import console, notes
    rep = build(out, source, params, paint=not args.no_paint, example=not args.no_run_example)
    # a matrix of an earlier run would not describe these sources: dropped until this one is done
    merge_report(out, "build", rep, drop=() if args.no_matrix else ("matrix",))
    print_build(rep)
    if not args.no_matrix:
        rows = matrix(out, params, source, double_source(source))
        merge_report(out, "matrix", rows)
        print("\ntarget matrix (sizes and stack in bytes; instructions per step on QEMU):")
        print(console(rows))
        for n in notes(rows):
            print(f"  {n}")
    if final is not None:
        relocate(out, final)
    print(f"wrote {(final or out) / 'report.json'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    params, out, source = prepare(args)
    if args.command == "table":
        return table(out, params)

    from .build import merge_report
    try:
        with staged_out(out) as work:
            if args.command == "build":
                return run_build(args, work, source, params, out)
            from .pil import pil, print_pil
            rep = pil(work, params, source=source, n_cases=args.cases, seed=args.seed, reps=args.reps,
                      timed=args.timed, seq_len=args.seq_len, runs=args.runs, timeout=args.timeout,
                      contraction=not args.no_contraction)
            merge_report(work, "pil", rep)
            relocate(work, out)
            rep = json.loads(json.dumps(rep).replace(json.dumps(str(work))[1:-1], json.dumps(str(out))[1:-1]))
        if args.json:
            print(json.dumps(rep, indent=2))
        print_pil(rep)
        print(f"wrote {out / 'report.json'}")
    except MissingTool as e:
        print(f"python -m firmware {args.command}: a required tool is missing: {', '.join(e.missing)}\n"
              f"install it with:\n    {e.command}", file=sys.stderr)
        return 2
    except (ToolError, ValueError) as e:
        print(f"python -m firmware {args.command}: FAILED\n{e}", file=sys.stderr)
        return 1

    problems = []
    if not rep["complete"]:
        problems.append("the harness did not produce an output for every step")
    elif not rep["rc_identical"]:
        problems.append("return codes differ between the M4 and x86")
    if rep.get("instructions", {}).get("deterministic") is False:
        problems.append("instruction counts differ between QEMU runs")
    if args.require_bit_exact and not rep["bit_identical"]:
        n = rep["sequence"].get("differing_outputs", 0) + rep["cases"].get("differing_outputs", 0)
        problems.append(f"{n} outputs are not bit-identical between the M4 and x86 (max "
                        f"{max(rep['sequence'].get('max_ulp', 0), rep['cases'].get('max_ulp', 0))} ulp); "
                        f"--no-require-bit-exact accepts that")
    if problems:
        print("python -m firmware pil: FAILED: " + "; ".join(problems), file=sys.stderr)
        return 1
    print("python -m firmware pil: OK")
    return 0


def cli(argv: list[str] | None = None) -> int:
    from derivation.cli import guarded
    return guarded("python -m firmware", main, argv)


if __name__ == "__main__":
    sys.exit(cli())
