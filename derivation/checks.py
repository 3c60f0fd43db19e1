"""The check framework: one :class:`Check` per claim the paper prints, and the run over all of them.

A check compares the paper's printed form with the derived one (their difference simplified to
zero), proves an inequality symbolically, or samples it densely with a stated tolerance. A claim
that does not hold is an erratum and carries its corrected form; it never aborts the run.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterable

import sympy as sp

from .params import Params
from .scenario import ScenarioValues

STATUSES = ("verified", "erratum", "assumption")


@dataclass(frozen=True)
class Check:
    """One printed claim and what the math says of it. LaTeX in paper/derived/corrected."""
    equation: str          # the paper's number: "5", "27", "Lemma 1", "Section 5", or "Scenario"
    claim: str             # what the paper claims, in a sentence
    status: str            # "verified" | "erratum" | "assumption"
    detail: str            # one line: why, with numbers where they matter
    paper: str = ""        # the printed form
    derived: str = ""      # the derived form
    corrected: str = ""    # errata only: the corrected form the toolkit uses

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status {self.status!r} not in {STATUSES}")
        if self.status == "erratum" and not self.corrected:
            raise ValueError(f"erratum at eq {self.equation} has no corrected form")


@dataclass(frozen=True)
class Context:
    """What every check may use: the params file and its evaluated scenario numbers."""
    params: Params
    values: ScenarioValues


CheckFn = Callable[[Context], Iterable[Check]]
REGISTRY: list[CheckFn] = []


def check(fn: CheckFn) -> CheckFn:
    """Register a check function (in definition order, which is the paper's order)."""
    REGISTRY.append(fn)
    return fn


def scenario_eq(params: Params) -> str:
    """The equation label of the checks about the file's own scenario: "Section 5" for the
    paper's file (scenario.paper_section5), "Scenario" for any other."""
    return "Section 5" if params.scenario.paper_section5 else "Scenario"


def tex(expr) -> str:
    """LaTeX of a SymPy object or an Eq/relational; strings pass through."""
    return expr if isinstance(expr, str) else sp.latex(expr)


def is_zero(expr: sp.Expr) -> bool:
    """True when the expression simplifies to exactly zero (matrices: every entry)."""
    if isinstance(expr, sp.MatrixBase):
        return all(is_zero(e) for e in expr)
    return sp.simplify(sp.expand(expr)) == 0


def compare(equation: str, claim: str, printed, derived, *, lhs: str = "", rel: str = "=",
            ok: str, bad: str, show: tuple[str, str] | None = None) -> Check:
    """Printed vs derived form: 'verified' when their difference simplifies to 0, else an erratum.

    ``show`` replaces the LaTeX of (printed, derived) in the report where the compared expanded
    forms would be unreadable; the comparison itself always uses the expressions.
    """
    p, d = show if show else (tex(printed), tex(derived))
    if lhs:
        p, d = f"{lhs} {rel} {p}", f"{lhs} {rel} {d}"
    if is_zero(sp.Matrix(printed) - sp.Matrix(derived) if isinstance(printed, sp.MatrixBase)
               else printed - derived):
        return Check(equation, claim, "verified", ok, p, d)
    return Check(equation, claim, "erratum", bad, p, d, corrected=d)


@dataclass
class Outcome:
    checks: list[Check] = field(default_factory=list)
    failures: list[tuple[str, str]] = field(default_factory=list)   # (check function, error)


def run_all(ctx: Context) -> Outcome:
    """Run every registered check; a check that raises is a failure to evaluate, not an erratum."""
    from . import checks_model, checks_proof, checks_section5, checks_actuator, checks_sampled  # noqa: F401  (registers the checks)
    out = Outcome()
    for fn in REGISTRY:
        try:
            out.checks.extend(fn(ctx))
        except Exception as exc:  # reported by the CLI, which then exits non-zero
            out.failures.append((fn.__name__, f"{type(exc).__name__}: {exc}"))
    return out
