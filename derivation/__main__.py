"""`python -m derivation` (= make verify): run every check of the paper and write the report (report.md,
report.json and the noise-gain figure noise_gain.png/.svg, one all-or-nothing set)."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .checks import Context, run_all
from .cli import GENERATED, check_out, default_out, guarded, load_checked
from .params import DEFAULT_PARAMS
from .report import count_line, diff_against_disk, report_json, report_md, write_atomic
from .noise import noise_figure
from .scenario import scenario_values

DEFAULT_OUT = GENERATED / "derivation"
TOOL = "python -m derivation"


def main(argv: list[str] | None = None) -> int:
    return guarded(TOOL, _main, argv)


def _main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog=TOOL,
        description="Derive the paper's model and proof with SymPy, check every printed claim, and write "
                    "report.md, report.json and the figure noise_gain.png/.svg. Exit 0: every check ran (errata included); 1: a check "
                    "could not be evaluated; 2: the params file or an option is invalid, or the design "
                    "does not apply (eta <= 0); 130: interrupted. On a non-zero exit nothing is written.")
    ap.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params TOML file (default: %(default)s)")
    ap.add_argument("--out", type=Path, default=None,
                    help="output directory (default: generated/derivation for params/paper.toml, "
                         "build/<params stem>/derivation for any other file)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 with a diff if --out's report differs from a fresh run")
    ap.add_argument("-q", "--quiet", action="store_true", help="print only the summary line")
    args = ap.parse_args(argv)
    params = load_checked(args.params)
    args.out = check_out(args.out if args.out is not None else default_out(params, DEFAULT_OUT, "derivation"))
    ctx = Context(params, scenario_values(params))
    outcome = run_all(ctx)
    if not args.quiet:
        print(f"{'equation':<11} {'status':<10} claim")
        for c in outcome.checks:
            claim = c.claim if len(c.claim) <= 90 else c.claim[:87] + "..."
            print(f"{c.equation:<11} {c.status:<10} {claim}")
    if outcome.failures:
        for name, err in outcome.failures:
            print(f"error: check {name} could not be evaluated: {err}", file=sys.stderr)
        print("error: report not written", file=sys.stderr)
        return 1
    files = {args.out / "report.md": report_md(ctx, outcome.checks),
             args.out / "report.json": report_json(ctx, outcome.checks),
             **{args.out / name: data for name, data in noise_figure(ctx.params, ctx.values).items()}}
    if args.check:
        return _check(files)
    write_atomic(files)
    print(f"{count_line(outcome.checks)} -> {os.path.relpath(args.out)}/report.md, report.json, noise_gain.png/svg")
    return 0


def _check(files: dict[Path, str]) -> int:
    diff = diff_against_disk(files)
    sys.stdout.writelines(diff)
    if diff:
        print("error: the derivation report differs from a fresh run; update it with `make verify`"
              " (or `make verify PARAMS=<file>`)", file=sys.stderr)
        return 1
    print("derivation report is current")
    return 0


if __name__ == "__main__":
    sys.exit(main())
