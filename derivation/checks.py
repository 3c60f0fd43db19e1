"""The check framework: one :class:`Check` per claim the paper prints, and the run over all of them.

A check compares the paper's printed form with the derived one (their difference simplified to
zero), proves an inequality symbolically, or samples it densely with a stated tolerance. Statuses:

- ``verified``: the claim holds as printed, and is what the derivation gives;
- ``looser``: an inequality that holds as printed but is not the tight one the derivation gives
  (``derived`` holds the tight form; nothing needs correcting);
- ``erratum``: false as printed; ``corrected`` holds the form the toolkit uses;
- ``assumption``: the math cannot decide (a value the paper does not print), with the reason.

A verdict that rests on an unprinted value or a units reading names it (``assumption``) and the
range of it over which the verdict holds (``holds_for``), both computed from the params file.
A corrected form that recommends a setting of the params file carries it as ``remedy`` (section ->
key -> value, applied by derivation.remedy.apply_remedy; {} when the file needs no change because the
toolkit already uses the corrected form); tests/test_remedies.py runs every remedy in the loop.
``id`` names the check across runs and files: its check function and its position among that
function's checks (assigned by run_all). A failing claim never aborts the run.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable, Iterable

import sympy as sp

from .params import Params
from .scenario import ScenarioValues

STATUSES = ("verified", "looser", "erratum", "assumption")


@dataclass(frozen=True)
class Check:
    """One printed claim and what the math says of it. LaTeX in paper/derived/corrected."""
    equation: str          # the paper's number: "5", "27", "Lemma 1", "Section 5", or "Scenario"
    claim: str             # what the paper claims, in a sentence
    status: str            # one of STATUSES
    detail: str            # one line: why, with numbers where they matter
    paper: str = ""        # the printed form
    derived: str = ""      # the derived form (for "looser": the tight one)
    corrected: str = ""    # errata only: the corrected form the toolkit uses
    assumption: str = ""   # the unprinted value or units reading the verdict rests on, with the file's value
    holds_for: str = ""    # the range of that assumption over which the verdict holds (computed)
    remedy: dict | None = field(default=None, compare=False)   # params overrides the corrected form recommends
    id: str = ""           # "<check function>:<ordinal>", assigned by run_all

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status {self.status!r} not in {STATUSES}")
        if self.status == "erratum" and not self.corrected:
            raise ValueError(f"erratum at eq {self.equation} has no corrected form")
        if self.status == "looser" and (not self.derived or self.corrected):
            raise ValueError(f"looser claim at eq {self.equation} needs its tight form and no correction")
        if self.holds_for and not self.assumption:
            raise ValueError(f"check at eq {self.equation} gives a range but not the assumption it ranges over")
        if self.remedy is not None and not self.corrected:
            raise ValueError(f"check at eq {self.equation} has a remedy but no corrected form it implements")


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


def nonnegative(expr: sp.Expr) -> bool:
    """True when SymPy proves expr >= 0: directly, or as a polynomial whose every term has a
    coefficient >= 0 and only even powers of symbols not known to be >= 0 (a sufficient test)."""
    expr = sp.expand(expr)
    if expr.is_nonnegative:
        return True
    syms = sorted(expr.free_symbols, key=str)
    if not syms:
        return False
    try:
        poly = sp.Poly(expr, *syms)
    except sp.PolynomialError:
        return False
    for monom, coeff in poly.terms():
        if not coeff.is_nonnegative:
            return False
        if any(k % 2 and not x.is_nonnegative for x, k in zip(syms, monom)):
            return False
    return True


_PLAIN = ((r"\hat{\mathcal{G}}", "G_hat"), (r"\mathcal{G}", "G"), (r"\hat{p}", "p_hat"), (r"\varepsilon", "eps"),
          (r"\dot{x}_{2d}", "x2d'"), ("\\", ""))


def plain(expr) -> str:
    """A SymPy expression as one line of plain text for a detail: W(1/e) named kappa, terms collected
    in the gains, LaTeX symbol names spelled as in the claims (eps_v, G_1, p_hat_1)."""
    expr = sp.expand(sp.sympify(expr)).subs(sp.LambertW(sp.exp(-1)), sp.Symbol("kappa"))
    expr = expr.xreplace({sp.Rational(2785, 10000): sp.Symbol("0.2785")})   # Lemma 1's printed constant
    gains = sorted((x for x in expr.free_symbols if x.name in (r"\varepsilon_v", "h_1", "h_2")), key=str)
    text = sp.sstr(sp.collect(expr, gains) if gains else expr)
    for old, new in _PLAIN:
        text = text.replace(old, new)
    return text


def compare_bound(equation: str, claim: str, printed, derived, *, show: tuple[str, str], ok: str,
                  looser: str, bad: str) -> Check:
    """An upper bound as printed against the tight one derived: 'verified' when they are equal,
    'looser' when printed - derived is proved >= 0 (the printed line holds, less tightly), else
    an erratum. ``looser`` and ``bad`` may use {gap}, the simplified difference."""
    gap = sp.simplify(sp.expand(printed - derived))
    p, d = show
    if gap == 0:
        return Check(equation, claim, "verified", ok, p, d)
    if nonnegative(gap):
        return Check(equation, claim, "looser", looser.format(gap=plain(gap)), p, d)
    return Check(equation, claim, "erratum", bad.format(gap=plain(gap)), p, d, corrected=d)


@dataclass
class Outcome:
    checks: list[Check] = field(default_factory=list)
    failures: list[tuple[str, str]] = field(default_factory=list)   # (check function, error)


def run_all(ctx: Context) -> Outcome:
    """Run every registered check; a check that raises is a failure to evaluate, not an erratum."""
    from . import (checks_model, checks_proof, checks_section5, checks_actuator, checks_sampled,  # noqa: F401
                   checks_input_gain, checks_emulation, checks_noise, checks_referee)   # (registers the checks)
    out = Outcome()
    for fn in REGISTRY:
        try:
            out.checks.extend(dataclasses.replace(c, id=f"{fn.__name__}:{i}") for i, c in enumerate(fn(ctx)))
        except Exception as exc:  # reported by the CLI, which then exits non-zero
            out.failures.append((fn.__name__, f"{type(exc).__name__}: {exc}"))
    return out
