"""`python -m codegen` (= make regenerate): write generated/c and generated/c_f32 from a params file."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from derivation.cli import (BUILD, GENERATED, STRICT_HELP, UsageError, announce, check_out, default_out, guarded, load_for_run,
                            stem)
from derivation.params import DEFAULT_PARAMS
from derivation.report import diff_against_disk

from .emit import PREFIX_RULE, check_prefix, render_tree, write_tree

DEFAULT_OUT = GENERATED
TOOL = "python -m codegen"


def diff_tree(files: dict[str, str], out: Path) -> list[str]:
    """Unified diff of the rendered files against those under ``out`` (missing files included)."""
    lines = diff_against_disk({out / rel: files[rel] for rel in sorted(files)},
                              label=lambda p: p.relative_to(out).as_posix())
    folders = {rel.split("/")[0] for rel in files}
    for folder in sorted(folders):
        for path in sorted((out / folder).glob("*")) if (out / folder).is_dir() else []:
            rel = f"{folder}/{path.name}"
            if rel not in files:
                lines.append(f"only in committed tree: {rel}\n")
    return lines


def main(argv: list[str] | None = None) -> int:
    return guarded(TOOL, _main, argv)


def _main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog=TOOL,
        description="Generate the controller's firmware C (c/ double, c_f32/ single precision) from a params "
                    "file: CasADi's numeric core inside a Jinja2-rendered API. Writes atomically: on any error "
                    "the output tree is left as it was. Exit 0 ok; 1 --check found a difference, or generation "
                    "failed; 2 the params file or an option is invalid, or the design does not apply "
                    "(eta <= 0); 130 interrupted.")
    ap.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params TOML file (default: %(default)s)")
    ap.add_argument("--strict", action="store_true", help=STRICT_HELP)
    ap.add_argument("--out", type=Path, default=None,
                    help="output tree, c/ and c_f32/ are written in it (default: generated/ for "
                         "params/paper.toml, build/<params stem>/ for any other file)")
    ap.add_argument("--prefix", metavar="NAME", default=None,
                    help="rename every function, type, macro, the header guard, the files and the CMake target: "
                         "NAME_step, NAME.h, target NAME for the double build, NAME_f32_step, NAME_f32.h for the "
                         "single one, so that several controllers and both precisions link into one image "
                         f"(default: pam_ftc for both, interchangeable). NAME: {PREFIX_RULE}. Written to "
                         "build/<params stem>/NAME/ unless --out says otherwise; never into generated/")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; compare what would be written with --out and print the diff")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.prefix is not None:
        try:
            check_prefix(args.prefix)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    params = load_for_run(args.params, args.strict)
    if args.out is None:
        args.out = default_out(params, DEFAULT_OUT) if args.prefix is None else BUILD / stem(params) / args.prefix
    args.out = check_out(args.out)
    if args.prefix is not None and args.out.resolve() == GENERATED.resolve():
        raise UsageError("--prefix: generated/ holds the unprefixed reference build; choose another --out")
    announce(params)
    try:
        files = render_tree(params, args.prefix)
    except Exception as exc:  # a generator bug or an untranslatable expression: say what, write nothing
        print(f"{TOOL}: error: generation failed ({type(exc).__name__}: {str(exc)[:200]}); {args.out} left as it "
              "was", file=sys.stderr)
        return 1
    if args.check:
        diff = diff_tree(files, args.out)
        if diff:
            sys.stdout.writelines(diff)
            print(f"\nerror: {args.out} differs from what the generator writes; update it with `make regenerate`",
                  file=sys.stderr)
            return 1
        print(f"generated C is current ({len(files)} files)")
        return 0
    write_tree(files, args.out)
    print(f"wrote {len(files)} files under {args.out} in {time.perf_counter() - t0:.1f} s "
          f"(regressor {params.controller.regressor}, discretization {params.controller.discretization}, "
          f"robust {params.controller.robust}, saturate {str(params.actuator.saturate).lower()})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
