"""`python -m codegen` (= make regenerate): write generated/c and generated/c_f32 from a params file."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from derivation.cli import GENERATED, check_out, default_out, guarded, load_checked
from derivation.params import DEFAULT_PARAMS
from derivation.report import diff_against_disk

from .emit import render_tree, write_tree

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
    ap.add_argument("--out", type=Path, default=None,
                    help="output tree, c/ and c_f32/ are written in it (default: generated/ for "
                         "params/paper.toml, build/<params stem>/ for any other file)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; compare what would be written with --out and print the diff")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    params = load_checked(args.params)
    args.out = check_out(args.out if args.out is not None else default_out(params, DEFAULT_OUT))
    try:
        files = render_tree(params)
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
