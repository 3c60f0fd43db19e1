"""CLI: python -m firmware {build,pil}. Exit 0 success, 1 failure, 2 a tool is missing."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .tools import DEFAULT_OUT, DEFAULT_SOURCE, MissingTool, ToolError


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=DEFAULT_OUT,
                   help="build directory; report.json is written there (default: build/firmware)")
    p.add_argument("--source", type=Path, default=DEFAULT_SOURCE,
                   help="the controller's C file, pam_ftc.h beside it (default: generated/c_f32/pam_ftc.c)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m firmware", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="cross-compile for the Cortex-M4F; sizes and stack figures",
                       description="Cross-compile the controller for the Cortex-M4F, link the example "
                                   "firmware and the PIL harness, report text/data/bss, the linked "
                                   "step's text including libm, and pam_ftc_step's worst-case stack "
                                   "(.su + call graph, disassembly, painted on QEMU).")
    _common(b)
    b.add_argument("--no-paint", action="store_true", help="skip the stack-painting run on QEMU")
    b.add_argument("--no-run-example", action="store_true", help="do not run the example on QEMU")
    p = sub.add_parser("pil", help="processor-in-the-loop on QEMU vs x86, bit for bit",
                       description="Run the closed-loop sequence of the SIL run and random single "
                                   "steps through pam_ftc_step on QEMU's Cortex-M4F and natively on "
                                   "x86-64; compare every output bit for bit; count instructions "
                                   "per step on the M4.")
    _common(p)
    p.add_argument("--cases", type=int, default=2000, help="random single-step cases (default 2000; "
                   "about 150 hand-made cases are added)")
    p.add_argument("--seed", type=int, default=20261201, help="seed of the random cases")
    p.add_argument("--reps", type=int, default=50,
                   help="repetitions of each timed step (default 50; resolution 40/reps instructions)")
    p.add_argument("--timed", type=int, default=None,
                   help="time only the first N steps of the sequence (default: all)")
    p.add_argument("--seq-len", type=int, default=None,
                   help="use only the first N steps of the closed-loop sequence (default: all 20,000)")
    p.add_argument("--runs", type=int, default=1,
                   help="QEMU runs; with 2 or more the instruction counts are checked for determinism")
    p.add_argument("--timeout", type=float, default=300, help="seconds per QEMU run (default 300)")
    p.add_argument("--require-bit-exact", action=argparse.BooleanOptionalAction, default=True,
                   help="exit 1 unless every output is bit-identical to x86 (default: on)")
    p.add_argument("--json", action="store_true", help="print the report section as JSON")
    args = ap.parse_args(argv)

    from .build import build, merge_report, print_build
    try:
        if args.command == "build":
            rep = build(args.out, args.source, paint=not args.no_paint, example=not args.no_run_example)
            path = merge_report(args.out, "build", rep)
            print_build(rep)
            print(f"wrote {path}")
            return 0
        from .pil import pil, print_pil
        rep = pil(args.out, source=args.source, n_cases=args.cases, seed=args.seed, reps=args.reps,
                  timed=args.timed, seq_len=args.seq_len, runs=args.runs, timeout=args.timeout)
        path = merge_report(args.out, "pil", rep)
        if args.json:
            print(json.dumps(rep, indent=2))
        print_pil(rep)
        print(f"wrote {path}")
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


if __name__ == "__main__":
    sys.exit(main())
