"""Shared test helpers: the repo root, the paper's params, and a params-file mutator."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "params" / "paper.toml"


def pytest_sessionstart(session):
    """No test hides a missing tool: stop before the first test, listing what to install.

    `make test` installs these itself (tools/system-deps.sh); a bare `pytest` on a machine without
    them stops here with the one apt-get line instead of failing test by test."""
    res = subprocess.run(["bash", str(ROOT / "tools" / "system-deps.sh"), "--list"], capture_output=True, text=True)
    missing = res.stdout.split()
    if res.returncode != 0 or missing:
        pytest.exit(f"the tests need these Debian packages: apt-get install {' '.join(missing)} "
                    "(make test installs them itself, as root)", returncode=3)


def without_plausibility(stderr: str) -> str:
    """stderr without the plausibility block every CLI prints before a run (derivation.cli.announce):
    the lines a test of a tool's own messages looks at."""
    lines, skipping = [], False
    for line in stderr.splitlines(keepends=True):
        if line.startswith("plausibility: "):
            skipping = True
            continue
        if skipping and line.startswith("  - "):
            continue
        skipping = False
        lines.append(line)
    return "".join(lines)


def first_line_after_plausibility(stream) -> str:
    """The first line a running tool writes to ``stream`` after its plausibility block (if any)."""
    line = stream.readline()
    while line.startswith(("plausibility: ", "  - ")):
        line = stream.readline()
    return line


def mutate_params(section: str, key: str, literal: str | None, text: str | None = None) -> str:
    """The paper's params text with [section] key set to a TOML literal (None: the line removed)."""
    lines = (text if text is not None else PAPER.read_text()).splitlines()
    current, out, hit = None, [], False
    for line in lines:
        m = re.match(r"^\[([a-z_]+)\]", line)
        if m:
            current = m.group(1)
        if current == section and re.match(rf"^{re.escape(key)}\s*=", line):
            hit = True
            if literal is None:
                continue
            line = f"{key} = {literal}"
        out.append(line)
    assert hit, f"{section}.{key} not in params file"
    return "\n".join(out) + "\n"


def mutate_many(changes, text: str | None = None) -> str:
    """The paper's params text (or ``text``) with every (section, key, literal) of ``changes`` applied
    in order; a dict {(section, key): literal} works too."""
    items = changes.items() if isinstance(changes, dict) else changes
    for entry in items:
        (section, key), literal = entry if isinstance(changes, dict) else ((entry[0], entry[1]), entry[2])
        text = mutate_params(section, key, literal, text)
    return text if text is not None else PAPER.read_text()


def run_module(module: str, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, capture_output=True,
                          text=True, env=env, timeout=300)


@pytest.fixture(scope="session")
def paper_params():
    from derivation.params import load_params
    return load_params(PAPER)


def run_checks(params):
    """Every check of the derivation for a params file (a path or loaded Params): (context, checks),
    asserting that each one could be evaluated."""
    from derivation.checks import Context, run_all
    from derivation.params import Params, load_params
    from derivation.scenario import scenario_values
    params = params if isinstance(params, Params) else load_params(params)
    ctx = Context(params, scenario_values(params))
    out = run_all(ctx)
    assert not out.failures, out.failures
    return ctx, out.checks


@pytest.fixture(scope="session")
def outcome(paper_params):
    """Every check of the paper, run once per test session."""
    return run_checks(paper_params)
