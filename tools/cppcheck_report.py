#!/usr/bin/env python3
"""cppcheck + its MISRA C:2012 addon over the generated C; findings grouped by rule.

For every build folder under --generated (default: each generated/*/ holding pam_ftc.c, i.e.
generated/c and generated/c_f32) runs, on the pair pam_ftc.c + pam_ftc.h,

    cppcheck --enable=all --addon=misra --inline-suppr --std=c99 --error-exitcode=42
             --template=<machine-readable> --suppress=missingIncludeSystem
             --cppcheck-build-dir=<temp dir> -I <folder> <folder>/pam_ftc.c <folder>/pam_ftc.h

and prints every finding grouped by rule (MISRA rules with their MISRA category), then a
summary by severity.

Why --suppress=missingIncludeSystem: cppcheck does not read system headers on purpose (its
std.cfg models <math.h> and <stddef.h>), and without the suppression it reports that as an
`information` finding on every run. Pointing it at /usr/include instead would make the MISRA
addon check glibc's headers. Pass --no-suppress to see it.

Why --cppcheck-build-dir: the MISRA addon works on a .dump file that cppcheck otherwise writes
next to the source, i.e. into generated/ (which `make check-generated` compares).

--error-exitcode: cppcheck returns it for a finding of *any* severity, so this tool decides the
exit status itself from the parsed severities:
    0  no finding of a --fail-on severity (default: error)
    1  at least one such finding
    2  cppcheck could not run or its output could not be understood
Without the (paid) MISRA rule texts the addon prints "misra violation"; the category of each
rule (Mandatory / Required / Advisory, MISRA C:2012 Appendix A with Amendments 1 and 2) comes
from the table below.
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
from collections import defaultdict
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FINDINGS_EXIT = 42
SEP = "|~|"
TEMPLATE = SEP.join(["{file}", "{line}", "{column}", "{severity}", "{id}", "{message}"])
SEVERITY_ORDER = ["error", "warning", "style", "performance", "portability", "information"]

# MISRA C:2012 category of every rule (M = Mandatory, R = Required, A = Advisory).
_A = "2.3 2.4 2.5 2.6 2.7 4.2 5.9 8.7 8.9 8.11 8.13 10.5 11.4 11.5 12.1 12.3 12.4 13.3 13.4 15.1 " \
     "15.4 15.5 17.5 17.8 18.4 18.5 19.2 20.1 20.5 20.10 21.12 1.2"
_M = "9.1 12.5 13.6 17.3 17.4 17.6 19.1 21.13 21.17 21.18 21.19 21.20 22.2 22.4 22.5 22.6"
MISRA_CATEGORY = {r: "Advisory" for r in _A.split()} | {r: "Mandatory" for r in _M.split()}
_RULE_COUNTS = {1: 4, 2: 7, 3: 2, 4: 2, 5: 9, 6: 2, 7: 4, 8: 14, 9: 5, 10: 8, 11: 9, 12: 5, 13: 6,
                14: 4, 15: 7, 16: 7, 17: 8, 18: 8, 19: 2, 20: 14, 21: 21, 22: 10}
for _s, _n in _RULE_COUNTS.items():
    for _k in range(1, _n + 1):
        MISRA_CATEGORY.setdefault(f"{_s}.{_k}", "Required")


# One-line paraphrases (not the MISRA text) of the rules the addon can print, for the report.
MISRA_SUMMARY = {
    "2.5": "a macro is defined but not used in this translation unit",
    "2.7": "a function parameter is not used",
    "8.4": "an external definition without a visible compatible declaration",
    "8.7": "an external object/function referenced in one translation unit only",
    "8.9": "an object used in one function only should be defined at block scope",
    "8.13": "a pointer parameter should point to const when nothing is written through it",
    "10.1": "an operand of inappropriate essential type (e.g. int operand of !, &&, ||)",
    "10.3": "assignment to a narrower or different essential type category",
    "10.4": "operands of an arithmetic operator of different essential type categories",
    "10.8": "a composite expression cast to a different essential type category or wider type",
    "12.1": "operator precedence not made explicit with parentheses",
    "12.3": "the comma operator (cppcheck also counts declarator lists `T a, b;`)",
    "13.4": "the result of an assignment used as a value",
    "14.4": "a controlling expression that is not essentially Boolean",
    "15.5": "a function with more than one exit point (early return)",
    "15.6": "a loop or if body that is not a compound statement",
    "15.7": "an if ... else if chain without a final else",
    "17.7": "a non-void function's return value ignored",
    "17.8": "a function parameter modified",
    "18.4": "pointer arithmetic with + - += -=",
    "21.1": "#define/#undef of a reserved identifier",
    "21.3": "use of <stdlib.h> memory allocation",
}


@dataclass(frozen=True)
class Finding:
    build: str
    file: str
    line: int
    column: int
    severity: str
    id: str
    message: str

    @property
    def rule(self) -> str:
        """'MISRA 12.1 (Advisory)' for an addon finding, else 'cppcheck <id>'."""
        m = re.fullmatch(r"misra-c2012-(\d+\.\d+)", self.id)
        if m:
            return f"MISRA C:2012 Rule {m.group(1)} ({MISRA_CATEGORY.get(m.group(1), 'category unknown')})"
        return f"cppcheck {self.id}"

    @property
    def rule_key(self) -> tuple:
        m = re.fullmatch(r"misra-c2012-(\d+)\.(\d+)", self.id)
        return (0, int(m.group(1)), int(m.group(2)), "") if m else (1, 0, 0, self.id)


class ToolError(Exception):
    """cppcheck could not run, or printed something this tool does not understand (exit 2)."""


def builds_under(generated: Path) -> list[str]:
    return sorted(p.parent.name for p in generated.glob("*/pam_ftc.c"))


def display(path: str) -> str:
    p = Path(path)
    try:
        return str(p.resolve().relative_to(ROOT))
    except ValueError:
        return path


def run_cppcheck(cppcheck: str, folder: Path, build: str, suppress: bool) -> list[Finding]:
    files = [folder / "pam_ftc.c", folder / "pam_ftc.h"]
    for f in files:
        if not f.exists():
            raise ToolError(f"{f} does not exist")
    with tempfile.TemporaryDirectory(prefix="cppcheck-") as tmp:
        cmd = [cppcheck, "--enable=all", "--addon=misra", "--inline-suppr", "--std=c99",
               f"--error-exitcode={FINDINGS_EXIT}", f"--template={TEMPLATE}", "--quiet",
               f"--cppcheck-build-dir={tmp}",
               *(["--suppress=missingIncludeSystem"] if suppress else []),
               "-I", str(folder), *map(str, files)]
        p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode not in (0, FINDINGS_EXIT):
        raise ToolError(f"cppcheck exited with {p.returncode}:\n  {' '.join(cmd)}\n{p.stdout}{p.stderr}")
    findings, unknown = [], []
    for line in (p.stdout + p.stderr).splitlines():
        if not line.strip():
            continue
        parts = line.split(SEP)
        if len(parts) != 6:
            unknown.append(line)
            continue
        file, ln, col, severity, fid, message = parts
        findings.append(Finding(build, display(file) if file else "nofile", int(ln or 0), int(col or 0),
                                severity, fid, message))
    if unknown:
        raise ToolError("unexpected cppcheck output (addon failure?):\n" + "\n".join(unknown))
    if p.returncode == FINDINGS_EXIT and not findings:
        raise ToolError("cppcheck reported findings but none could be parsed")
    return findings


def report(findings: list[Finding], out=sys.stdout) -> None:
    groups: dict[str, list[Finding]] = defaultdict(list)
    for f in findings:
        groups[f.rule].append(f)
    for rule in sorted(groups, key=lambda r: groups[r][0].rule_key):
        items = sorted(groups[rule], key=lambda f: (f.build, f.file, f.line, f.column))
        sev = sorted({f.severity for f in items}, key=SEVERITY_ORDER.index)
        num = items[0].id.removeprefix("misra-c2012-")
        what = MISRA_SUMMARY.get(num, "") if num != items[0].id else ""
        same = len({f.message for f in items}) == 1 and not items[0].message.startswith("misra violation")
        print(f"{rule}  [{'/'.join(sev)}]  {len(items)} finding(s)" + (f": {what}" if what else ""), file=out)
        if same:
            print(f"    {items[0].message}", file=out)
        for f in items:
            msg = "" if same or f.message.startswith("misra violation") else f"  {f.message}"
            print(f"    {f.file}:{f.line}:{f.column}{msg}", file=out)
    by_sev: dict[str, int] = defaultdict(int)
    for f in findings:
        by_sev[f.severity] += 1
    summary = ", ".join(f"{by_sev[s]} {s}" for s in SEVERITY_ORDER if by_sev.get(s)) or "none"
    print(f"total: {len(findings)} finding(s) in {len(groups)} rule(s): {summary}", file=out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", type=Path, default=None,
                    help="check the C generated from this params file (generated/ for params/paper.toml, "
                         "build/<stem>/ for another)")
    ap.add_argument("--strict", action="store_true", help="with --params: exit 3 when the file draws plausibility warnings (nothing run)")
    ap.add_argument("--generated", type=Path, default=None,
                    help="root holding the build folders (default generated/, or --params's)")
    ap.add_argument("--builds", nargs="+", metavar="FOLDER",
                    help="folders under --generated (default: every one with a pam_ftc.c)")
    ap.add_argument("--cppcheck", default=os.environ.get("CPPCHECK", "cppcheck"))
    ap.add_argument("--fail-on", choices=["error", "warning", "any"], default="error",
                    help="severity that makes the exit status 1: error (default), warning or worse, any finding")
    ap.add_argument("--no-suppress", action="store_true", help="do not pass --suppress=missingIncludeSystem")
    ap.add_argument("--json", type=Path, help="also write the findings to this JSON file")
    args = ap.parse_args(argv)
    if args.params is not None and args.generated is None:
        sys.path.insert(0, str(ROOT))
        from codegen.emit import tree_for
        from derivation.cli import announce, load_for_run
        params = load_for_run(args.params, args.strict)
        announce(params)
        args.generated = tree_for(params)
    args.generated = args.generated or ROOT / "generated"
    if args.json is not None:
        sys.path.insert(0, str(ROOT))
        from derivation.cli import check_out
        check_out(args.json.parent, "--json's folder")
        if args.json.is_dir():
            ap.error(f"--json {args.json} is a folder")

    if shutil.which(args.cppcheck) is None:
        print(f"error: {args.cppcheck} not found (apt-get install cppcheck)", file=sys.stderr)
        return 2
    builds = args.builds or builds_under(args.generated)
    if not builds:
        print(f"error: no */pam_ftc.c under {args.generated}", file=sys.stderr)
        return 2
    findings: list[Finding] = []
    try:
        version = subprocess.run([args.cppcheck, "--version"], capture_output=True, text=True).stdout.strip()
        for b in builds:
            findings += run_cppcheck(args.cppcheck, args.generated / b, b, not args.no_suppress)
    except ToolError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{version} with the MISRA C:2012 addon over {', '.join(display(str(args.generated / b)) for b in builds)}")
    report(findings)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"cppcheck": version, "builds": builds,
                                         "findings": [asdict(f) | {"rule": f.rule} for f in findings]},
                                        indent=2) + "\n")
    fail = {"error": {"error"}, "warning": {"error", "warning"}, "any": set(SEVERITY_ORDER)}[args.fail_on]
    bad = [f for f in findings if f.severity in fail]
    if bad:
        print(f"FAIL: {len(bad)} finding(s) of severity {'/'.join(sorted(fail))}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    from derivation.cli import guarded
    sys.exit(guarded("tools/cppcheck_report.py", main))
