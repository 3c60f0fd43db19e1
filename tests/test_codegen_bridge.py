"""The SymPy -> CasADi translator: supported nodes evaluate as SymPy does; others fail clearly."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from sympy.codegen.cfunctions import expm1

from codegen.bridge import TranslationError, Translator, to_casadi

x, y = sp.symbols("x y", real=True)


def _eval(expr, xv, yv):
    X, Y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("f", [X, Y], [to_casadi(expr, {x: X, y: Y})])
    return float(f(xv, yv))


@pytest.mark.parametrize("expr", [
    x + 2 * y - sp.Rational(3, 7), x * y**2 / (1 + x**2), sp.sqrt(x**2 + y**2), 1 / sp.sqrt(1 + y**2),
    sp.Abs(x - y), sp.sign(x * y), sp.tanh(x / y), sp.exp(-x) + sp.log(1 + y**2), sp.sin(x) * sp.cos(y),
    x**3 - y**5, (1 + x**2) ** sp.Rational(3, 2), sp.pi * x + sp.E, sp.Max(x, y) - sp.Min(x, 0), expm1(x / 10),
    sp.Piecewise((x, x > y), (y**2, sp.And(x <= y, y > 0)), (0, True)),
    sp.Piecewise((1, sp.Or(x < -1, y < -1)), (-1, True)),
    sp.Piecewise((1, sp.Abs(x) <= y), (0, True)) * x, sp.Piecewise((0, x > y), (1, True)) + y,
    sp.Min(sp.Max(x, -sp.Abs(y)), sp.Abs(y)),
])
def test_translates_like_sympy(expr):
    rng = np.random.default_rng(0)
    f = sp.lambdify((x, y), expr.rewrite(sp.exp) if expr.has(expm1) else expr, "numpy")
    for xv, yv in rng.uniform(-3, 3, (50, 2)):
        assert np.isclose(_eval(expr, xv, yv), float(f(xv, yv)), rtol=1e-13, atol=1e-13)


def test_indicator_is_the_comparison_itself():
    """Piecewise((1, c), (0, True)) translates to CasADi's 0/1 comparison, no select around it."""
    X, Y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("f", [X, Y], [to_casadi(sp.Piecewise((1, sp.Abs(x) <= y), (0, True)), {x: X, y: Y})])
    ops = {getattr(ca, k): k[3:] for k in dir(ca) if k.startswith("OP_")}
    names = [ops[f.instruction_id(k)] for k in range(f.n_instructions())]
    assert "LE" in names and "IF_ELSE_ZERO" not in names
    assert [float(f(a, 0.5)) for a in (-0.5, 0.7, float("nan"))] == [1.0, 0.0, 0.0]


def test_matrix_and_shared_subtrees():
    X, Y = ca.SX.sym("x"), ca.SX.sym("y")
    tr = Translator({x: X, y: Y})
    m = tr(sp.Matrix([[x, y], [x * y, sp.tanh(x * y)]]))
    assert m.shape == (2, 2)
    assert tr(x * y) is tr(x * y)   # memoized: one SX node per SymPy subexpression


def test_unknown_symbol_and_function_fail_clearly():
    z = sp.Symbol("z")
    with pytest.raises(TranslationError, match="free symbol z"):
        to_casadi(x + z, {x: ca.SX.sym("x")})
    with pytest.raises(TranslationError, match="cannot translate gamma"):
        to_casadi(sp.gamma(x), {x: ca.SX.sym("x")})
    with pytest.raises(TranslationError, match="final True branch"):
        to_casadi(sp.Piecewise((x, x > 0)), {x: ca.SX.sym("x")})
