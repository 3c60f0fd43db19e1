"""SymPy -> CasADi SX: the one translator, so the math of derivation/ is never retyped.

A small tree walker (not lambdify): Piecewise becomes if_else (an indicator Piecewise((1, c), (0, True))
the comparison c itself), Min/Max fmin/fmax, sign becomes sign, Abs fabs, and
every node is memoized, so a subexpression SymPy shares becomes one shared SX node. Anything the
walker does not know raises :class:`TranslationError` naming the node.
"""
from __future__ import annotations

from typing import Callable, Mapping

import casadi as ca
import sympy as sp
from sympy.codegen.cfunctions import expm1


class TranslationError(TypeError):
    """A SymPy node with no CasADi counterpart in this translator."""


_FUNCTIONS: dict[type, Callable] = {
    sp.Abs: ca.fabs, sp.sign: ca.sign, sp.tanh: ca.tanh, sp.tan: ca.tan, sp.exp: ca.exp,
    sp.log: ca.log, sp.sin: ca.sin, sp.cos: ca.cos, sp.atan: ca.atan, sp.sinh: ca.sinh,
    sp.cosh: ca.cosh, expm1: ca.expm1,
}
_RELATIONS: dict[type, Callable] = {
    sp.StrictLessThan: lambda a, b: a < b, sp.LessThan: lambda a, b: a <= b,
    sp.StrictGreaterThan: lambda a, b: a > b, sp.GreaterThan: lambda a, b: a >= b,
    sp.Equality: lambda a, b: a == b, sp.Unequality: lambda a, b: a != b,
}


class Translator:
    """Translate SymPy expressions over a fixed symbol -> SX mapping, sharing common subtrees."""

    def __init__(self, symbols: Mapping[sp.Symbol, ca.SX]):
        self.symbols = dict(symbols)
        self._memo: dict[sp.Basic, ca.SX] = {}
        self._held: dict[type, tuple[ca.SX, list[ca.SX]]] = {}

    def hold(self, func: type, value: ca.SX) -> list[ca.SX]:
        """Translate every later call of ``func`` (e.g. sp.tanh) to the symbol ``value`` instead.

        Returns the list that collects the translated arguments, one per distinct call, so that the
        caller can compute the held function itself (codegen/certify.py cuts the step at its tanh).
        """
        args: list[ca.SX] = []
        self._held[func] = (value, args)
        return args

    def __call__(self, expr) -> ca.SX:
        if isinstance(expr, sp.MatrixBase):
            return ca.vertcat(*[ca.horzcat(*[self(e) for e in expr.row(i)]) for i in range(expr.rows)])
        if isinstance(expr, (int, float)):
            return ca.SX(float(expr))
        expr = sp.sympify(expr)
        hit = self._memo.get(expr)
        if hit is None:
            hit = self._memo[expr] = self._node(expr)
        return hit

    def _node(self, e: sp.Basic) -> ca.SX:
        if isinstance(e, sp.Symbol):
            if e not in self.symbols:
                raise TranslationError(f"free symbol {e} has no CasADi counterpart (known: "
                                       f"{', '.join(sorted(map(str, self.symbols)))})")
            return self.symbols[e]
        if e.is_Number or e in (sp.pi, sp.E):
            if not e.is_real:
                raise TranslationError(f"non-real constant {e}")
            return ca.SX(float(e))
        if e in (sp.true, sp.false):
            return ca.SX(1.0 if e == sp.true else 0.0)
        if isinstance(e, sp.Add):
            out = self(e.args[0])
            for a in e.args[1:]:
                out = out + self(a)
            return out
        if isinstance(e, sp.Mul):
            return self._mul(e)
        if isinstance(e, sp.Pow):
            return self._pow(e)
        if type(e) in self._held:
            value, args = self._held[type(e)]
            args.append(self(e.args[0]))
            return value
        if type(e) in _FUNCTIONS:
            return _FUNCTIONS[type(e)](*[self(a) for a in e.args])
        if isinstance(e, (sp.Max, sp.Min)):
            op = ca.fmax if isinstance(e, sp.Max) else ca.fmin
            out = self(e.args[0])
            for a in e.args[1:]:
                out = op(out, self(a))
            return out
        if type(e) in _RELATIONS:
            return _RELATIONS[type(e)](self(e.lhs), self(e.rhs))
        if isinstance(e, sp.And):
            return ca.logic_and(*[self(a) for a in e.args[:2]]) if len(e.args) == 2 else \
                ca.logic_and(self(e.args[0]), self(sp.And(*e.args[1:])))
        if isinstance(e, sp.Or):
            return ca.logic_or(*[self(a) for a in e.args[:2]]) if len(e.args) == 2 else \
                ca.logic_or(self(e.args[0]), self(sp.Or(*e.args[1:])))
        if isinstance(e, sp.Not):
            return ca.logic_not(self(e.args[0]))
        if isinstance(e, sp.Piecewise):
            return self._piecewise(list(e.args))
        raise TranslationError(f"cannot translate {type(e).__name__}: {e}")

    def assign(self, assignments) -> None:
        """Translate a straight-line program (derivation's StepProgram.assignments) in order: each
        named intermediate becomes one SX node that later expressions refer to by its symbol."""
        for sym, expr in assignments:
            if sym in self.symbols:
                raise TranslationError(f"{sym} is assigned twice (or is an input)")
            self.symbols[sym] = self(expr)

    def _mul(self, e: sp.Mul) -> ca.SX:
        """A product as (numerator)/(denominator), one division; a leading -1 becomes a negation.

        SymPy writes a/b as Mul(a, Pow(b, -1)); translating the Pow alone would cost a division for
        1/b and a multiplication, and round twice.
        """
        args = list(e.args)
        negate = args[0] == -1
        if negate:
            args = args[1:]
        num = [a for a in args if not (isinstance(a, sp.Pow) and a.exp == -1)]
        den = [a.base for a in args if isinstance(a, sp.Pow) and a.exp == -1]
        out = self(num[0]) if num else ca.SX(1.0)
        for a in num[1:]:
            out = out * self(a)
        if den:
            d = self(den[0])
            for a in den[1:]:
                d = d * self(a)
            out = out / d
        return -out if negate else out

    def _pow(self, e: sp.Pow) -> ca.SX:
        base, exp = self(e.base), e.exp
        if exp == 2:
            return base * base
        if exp == -1:
            return 1 / base
        if exp == sp.Rational(1, 2):
            return ca.sqrt(base)
        if exp == sp.Rational(-1, 2):
            return 1 / ca.sqrt(base)
        if exp.is_Integer and exp > 0:
            return ca.constpow(base, float(exp))
        if exp.is_Number:
            return ca.constpow(base, float(exp))
        return ca.power(base, self(exp))

    def _piecewise(self, pieces: list) -> ca.SX:
        if len(pieces) == 2 and pieces[1][1] == sp.true and {pieces[0][0], pieces[1][0]} == {0, 1}:
            cond = self(pieces[0][1])          # an indicator: CasADi's comparisons are 0/1 already
            return cond if pieces[0][0] == 1 else ca.logic_not(cond)
        (value, cond), rest = pieces[0], pieces[1:]
        if cond == sp.true or not rest:
            if cond != sp.true:
                raise TranslationError("Piecewise without a final True branch is undefined off its conditions")
            return self(value)
        return ca.if_else(self(cond), self(value), self._piecewise(rest))


def to_casadi(expr, symbols: Mapping[sp.Symbol, ca.SX]) -> ca.SX:
    """Translate one SymPy expression or Matrix to CasADi SX."""
    return Translator(symbols)(expr)
