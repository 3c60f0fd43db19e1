"""`python -m derivation` (= make verify): run every check of the paper and write the report (report.md,
report.json and the noise-gain figure noise_gain.png/.svg, one all-or-nothing set)."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .checks import Context, run_all
from .cli import GENERATED, ROOT, STRICT_HELP, announce, check_out, default_out, guarded, load_for_run
from .params import DEFAULT_PARAMS, load_params
from .template import SHIPPED_EXAMPLE, keys_table, template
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
                    "report.md, report.json and the figure noise_gain.png/.svg. Plausibility warnings about the params file "
                    "go to stderr first. Exit 0: every check ran (errata included); 1: a check "
                    "could not be evaluated; 2: the params file or an option is invalid, or the design "
                    "does not apply (eta <= 0); 3: --strict and plausibility warnings; 130: interrupted. On a "
                    "non-zero exit nothing is written.")
    ap.add_argument("--params", type=Path, default=None,
                    help=f"params TOML file (default: {os.path.relpath(DEFAULT_PARAMS, ROOT)}; with --template: the "
                         f"keys a new file needs, from {os.path.relpath(SHIPPED_EXAMPLE, ROOT)})")
    ap.add_argument("--out", type=Path, default=None,
                    help="output directory (default: generated/derivation for params/paper.toml, "
                         "build/<params stem>/derivation for any other file)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 with a diff if --out's report differs from a fresh run")
    ap.add_argument("-q", "--quiet", action="store_true", help="print only the summary line")
    ap.add_argument("--strict", action="store_true", help=STRICT_HELP)
    ap.add_argument("--template", action="store_true",
                    help="print a complete, commented params file to stdout and exit: every key with its unit, "
                         "default, rule, meaning and how to find its value. With --params F: F's values, the "
                         "keys F leaves out commented at their defaults (F annotated); without: a new file's "
                         "required keys, from the shipped example joint")
    ap.add_argument("--keys", action="store_true",
                    help="print the table of every key (section, key, unit, default, rule, meaning) as Markdown "
                         "and exit")
    args = ap.parse_args(argv)
    if args.keys:
        sys.stdout.write(keys_table())
        return 0
    if args.template:
        source = args.params if args.params is not None else SHIPPED_EXAMPLE
        shown = os.path.relpath(source) if args.params is not None else os.path.relpath(source, ROOT)
        sys.stdout.write(template(load_params(source), shown, only_required=args.params is None))
        return 0
    params = load_for_run(args.params if args.params is not None else DEFAULT_PARAMS, args.strict)
    args.out = check_out(args.out if args.out is not None else default_out(params, DEFAULT_OUT, "derivation"))
    announce(params)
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
