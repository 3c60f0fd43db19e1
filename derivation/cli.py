"""What every command-line tool of the toolkit shares: the params file, the output folder, refusals.

- ``load_checked`` loads a params file and refuses what no target can run: besides the loader's
  rules, a design that does not apply (eta = rho_min*omega2 <= 0) and derived values that overflow.
  ``load_for_run`` adds the plausibility warnings every CLI prints (and --strict refuses, exit 3).
- ``default_out``: the committed reference (params/paper.toml) writes where it always did
  (generated/ or build/); any other file writes under build/<stem>/, never into generated/.
- ``check_out`` refuses an --out that is a file or cannot be written, before anything is computed.
- ``guarded`` wraps a tool's main: an operator mistake is one line and exit 2, an interrupt exit 130,
  and an unexpected failure one line and exit 1 (PAM_FTC_TRACEBACK=1 shows the traceback).
"""
from __future__ import annotations

import math
import os
import sys
import tempfile
import traceback
from pathlib import Path
from typing import Callable

from .params import DEFAULT_PARAMS, MESSAGE_MAX, ParamsError, Params, load_params, toml_literal

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build"
GENERATED = ROOT / "generated"

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_STRICT, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
STRICT_HELP = ("exit 3, with nothing written, when the params file draws plausibility warnings (printed to stderr "
               "either way: an implausible design is studied, not refused, without --strict)")


class UsageError(Exception):
    """An operator mistake (bad option, unusable --out): exit 2 with this one-line message."""


class StrictRefusal(Exception):
    """--strict and a finding it refuses (plausibility warnings): exit 3 with this one-line message."""


def is_reference(params: Params) -> bool:
    """True for the committed reference file params/paper.toml (the only one that writes generated/)."""
    try:
        return Path(params.path).resolve() == DEFAULT_PARAMS.resolve()
    except OSError:
        return False


def stem(params: Params) -> str:
    """The folder name of a params file's outputs under build/: its file name without .toml."""
    name = Path(params.path).stem
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "params"


def default_out(params: Params, reference: Path, sub: str = "") -> Path:
    """``reference`` for params/paper.toml; build/<stem>/<sub> for any other file."""
    if is_reference(params):
        return reference
    return BUILD / stem(params) / sub if sub else BUILD / stem(params)


def check_out(path: Path, option: str = "--out") -> Path:
    """Refuse an output folder that is a file, or whose nearest existing ancestor is not writable."""
    path = Path(path)
    shown = toml_literal(str(path), 80)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} = {shown}: is a file, not a folder")
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise UsageError(f"{option} = {shown}: {toml_literal(str(probe), 80)} is a file, so the folder cannot be "
                         "created")
    try:   # the one reliable test (root ignores permission bits, read-only mounts do not): try it
        fd, tmp = tempfile.mkstemp(dir=probe, prefix=".pam-ftc-probe-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise UsageError(f"{option} = {shown}: cannot be written ({exc.strerror})") from None
    return path


def derived_finite(values) -> None:
    """Refuse a file whose derived scenario values (eq 5, Theorem 1) are not finite numbers."""
    named = {"omega1": values.omega1, "omega2": values.omega2, "eta": values.eta, "beta": values.beta}
    for reg, b in sorted(values.bounds.items()):
        named.update({f"{reg}.mu1": b.mu1, f"{reg}.mu2": b.mu2, f"{reg}.s_bound": b.s_bound,
                      f"{reg}.s_bound_printed": b.s_bound_printed,
                      **{f"{reg}.G[{i}]": g for i, g in enumerate(b.G)},
                      **{f"{reg}.p[{i}]": p for i, p in enumerate(b.p)}})
    for name, x in named.items():
        if not math.isfinite(x):
            raise ParamsError(f"derived {name}", x, "is not finite: the file's numbers overflow the model "
                                                    "(eq 5) or Theorem 1's bound")


def load_checked(path: Path | str = DEFAULT_PARAMS) -> Params:
    """load_params plus the rules that need the derivation: eta > 0 and finite derived values."""
    from .scenario import scenario_values   # SymPy: imported only when a file is loaded
    params = load_params(path)
    try:
        derived_finite(scenario_values(params))
    except ParamsError as exc:
        raise ParamsError(exc.key, exc.value, exc.rule, params.path) from None
    except (OverflowError, ZeroDivisionError) as exc:
        raise ParamsError("derived values", "...", f"cannot be evaluated ({exc})", params.path) from None
    return params


_PENDING: dict[tuple[str, str], list] = {}     # (path, sha256) -> the warnings announce() has still to print


def load_for_run(path: Path | str, strict: bool = False) -> Params:
    """load_checked, then the file's plausibility warnings (derivation/plausibility.py): what is physically
    or numerically implausible about it. --strict refuses the file on any (the block, then one error
    line); otherwise ``announce`` prints them once the tool's own options have passed, so that an
    operator mistake stays one line."""
    from .plausibility import block, plausibility
    params = load_checked(path)
    found = plausibility(params)
    if strict and found:
        print(block(found), file=sys.stderr)
        raise StrictRefusal(f"--strict: {len(found)} plausibility warning(s) ({', '.join(w.name for w in found)})")
    _PENDING[params.path, params.sha256] = found
    return params


def announce(params: Params) -> None:
    """Print the plausibility block of a file load_for_run loaded (stderr, once; nothing when none)."""
    from .plausibility import block
    found = _PENDING.pop((params.path, params.sha256), None)
    if found:
        print(block(found), file=sys.stderr)


def fail(tool: str, message: str) -> None:
    text = f"{tool}: error: {message}"
    if len(text) > MESSAGE_MAX + len(tool) + 10:
        text = text[:MESSAGE_MAX + len(tool) + 7] + "..."
    print(text, file=sys.stderr)


def guarded(tool: str, main: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    """Run a tool's main so that no operator mistake ends in a traceback."""
    try:
        return main(argv)
    except ParamsError as exc:
        fail(tool, f"{exc}; nothing written")
        return EXIT_USAGE
    except UsageError as exc:
        fail(tool, f"{exc}; nothing written")
        return EXIT_USAGE
    except StrictRefusal as exc:
        fail(tool, f"{exc}; nothing written")
        return EXIT_STRICT
    except KeyboardInterrupt:
        print(f"{tool}: interrupted; outputs are either the old ones or the new ones", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_FAILED
    except SystemExit:
        raise
    except Exception as exc:  # an unexpected failure: one line, and the traceback on request
        if os.environ.get("PAM_FTC_TRACEBACK"):
            traceback.print_exc()
        first = str(exc).splitlines()[0] if str(exc) else ""
        fail(tool, f"failed ({type(exc).__name__}: {first[:200]}); set PAM_FTC_TRACEBACK=1 for the traceback")
        return EXIT_FAILED
