"""Every unit the report prints follows from the symbols' units: a small dimensional analysis.

The table below gives each symbol of the derivation its base dimensions (s, V, kg, length L, and the
pressure unit P the paper never names; rad counts as 1, as in SI). `dim` walks a SymPy expression:
a sum must be homogeneous, the argument of tanh, sin, exp must be dimensionless. Each value the
report prints is recomputed from the derivation's own expressions and compared with the unit
string the report prints beside it. A wrong unit, or an inhomogeneous sum, fails.
"""
from __future__ import annotations

import re

import pytest
import sympy as sp

from derivation import report, sampled
from derivation import symbols as S
from derivation.control_law import control_law, x_norm
from derivation.lyapunov import eq13_V1, eq13_p, eq13_uncertain_term, lemma1_kappa, theorem1_bound_printed
from derivation.model import eq5_linearize, eq5_printed, eq6_faulty_input

T, V, M, L, P = sp.symbols("T V M L P", positive=True)   # s, volt, kg, length, pressure (unit not printed)
F = M * L / T**2                                          # force
UNIT_WORDS = {"s": T, "V": V, "kg": M, "m": L, "cm": L, "Pa": P, "rad": sp.Integer(1)}
NORM = sp.Symbol("n", nonnegative=True)                   # ||x||, read in rad (x2 taken per 1 s)
MU1, MU2 = sp.symbols("mu_1 mu_2", positive=True)         # as theorem1_bound_printed names them


class DimensionError(ValueError):
    pass


G_ENTRIES = (V, V, V, sp.Integer(1))     # lambda0 [V], lambda1 [V/rad], lambda2 [V/rad^2] (rad = 1), beta [1]
DIMS = {
    S.J: M * L**2, S.b_v: M * L**2 / T, S.r: L, S.l0: L, S.c0: P / V, S.k0: P / V, S.c_u: 1, S.u0: V,
    S.c1: F / P, S.c2: F / P, S.c3: F / P, S.c4: F, S.eps0: 1, S.theta: 1, S.theta_dot: 1 / T,
    S.theta_ddot: 1 / T**2, S.u: V, S.d: F * L, S.t: T,
    S.omega1: 1 / T**2, S.omega2: 1 / (V * T**2), S.d_s: 1 / T**2, S.rho: 1, S.rho_min: 1, S.phi: V, S.v: V,
    S.x1: 1, S.x2: 1 / T, S.x1d: 1, S.x2d: 1 / T, S.x2d_dot: 1 / T**2, S.e1: 1, S.e2: 1 / T, S.s: 1 / T,
    S.lambda_s: 1 / T, S.eta: 1 / (V * T**2), S.gamma0: V * T, S.eps_v: V / T,
    S.lambda0: V, S.lambda1: V, S.lambda2: V, S.beta: 1, S.v_a: V, S.v_r: V, NORM: 1,
    sampled.TS: T, sampled.B_GAIN: 1 / (V * T**2), sampled.G_W: V, sampled.K_SLOPE: V * T,
    **dict(zip(S.g_hat, G_ENTRIES)),
}


def dim(expr, table=DIMS):
    """The dimensions of expr, a monomial in T, V, M, L, P; DimensionError where it has none."""
    expr = sp.sympify(expr)
    if expr.is_Number or isinstance(expr, sp.NumberSymbol):
        return sp.Integer(1)
    if isinstance(expr, sp.Symbol):
        if expr not in table:
            raise DimensionError(f"no unit for {expr}")
        return sp.sympify(table[expr])
    if isinstance(expr, (sp.Add, sp.Min, sp.Max)):
        dims = {sp.powsimp(dim(a, table), force=True) for a in expr.args}
        if len(dims) != 1:
            raise DimensionError(f"inhomogeneous {type(expr).__name__}: {sorted(map(str, dims))} in {expr}")
        return dims.pop()
    if isinstance(expr, sp.Mul):
        return sp.powsimp(sp.Mul(*(dim(a, table) for a in expr.args)), force=True)
    if isinstance(expr, sp.Pow):
        if dim(expr.exp, table) != 1 or not expr.exp.is_number:
            raise DimensionError(f"exponent with units or not a number in {expr}")
        return sp.powsimp(dim(expr.base, table) ** expr.exp, force=True)
    if isinstance(expr, sp.Abs):
        return dim(expr.args[0], table)
    if isinstance(expr, sp.sign):
        dim(expr.args[0], table)
        return sp.Integer(1)
    if isinstance(expr, sp.Function):                 # tanh, tan, sin, cos, exp, LambertW: dimensionless argument
        for a in expr.args:
            if dim(a, table) != 1:
                raise DimensionError(f"{type(expr).__name__} of a quantity with units: {expr}")
        return sp.Integer(1)
    raise DimensionError(f"cannot take the dimensions of {expr!r}")


def unit(text: str):
    """A printed unit ('1/(V s^2)', 'V rad^2/s') as a monomial in T, V, M, L, P."""
    src = re.sub(r"(?<=[\w)])\s+(?=[\w(])", "*", text.replace("^", "**"))
    return sp.sympify(src, locals={k: v for k, v in UNIT_WORDS.items()})


def same(a, b) -> bool:
    return sp.powsimp(sp.sympify(a) / sp.sympify(b), force=True) == 1


def per_entry_gains(regressor: str) -> tuple[list, list]:
    """Adaptation gains per entry: (21) p_hat_i' = gamma1 s phi_i gives gamma1_i, (22) gives gamma2_i; the
    leakage terms h gamma x_hat, with the unit of x_hat', give h_i = 1/(s gamma_i)."""
    p, _ = eq13_p(regressor)
    law = control_law(regressor)
    phi = [dim(e) for e in law.phi]
    w = [1, dim(NORM), dim(NORM)**2, V]                         # [1, ||x||, ||x||^2, |v_a|]
    g1 = [dim(pi) / (T * dim(S.s) * f) for pi, f in zip(p, phi)]
    g2 = [gi / (T * dim(S.s) * wi) for gi, wi in zip(G_ENTRIES, w)]
    return g1, g2


def derived_units(regressor: str) -> dict:
    """Each entry of report.json's values, from the derivation's expressions."""
    lin, printed = eq5_linearize(), eq5_printed()
    V1 = dim(eq13_V1())
    mu2 = V1 / T
    eta = dim(S.rho_min * lin.omega2)
    gamma1, gamma2 = per_entry_gains(regressor)
    p, _ = eq13_p(regressor)
    # V2 = V1 + sum p~_i^2/(2 gamma1_i) + sum G~_i^2/(2 gamma2_i) is homogeneous with these gains
    assert all(same(dim(pi) ** 2 / g, V1) for pi, g in zip(p, gamma1))
    assert all(same(gi ** 2 / g, V1) for gi, g in zip(G_ENTRIES, gamma2))
    # mu2 = kappa eps_v + (h1/2) p^T p + (h2/2) G^T G, h_i = 1/(T gamma_i): each term has V2's unit per s
    terms = [dim(lemma1_kappa() * S.eps_v)] + [dim(pi) ** 2 / (T * g) for pi, g in zip(p, gamma1)] \
        + [gi ** 2 / (T * g) for gi, g in zip(G_ENTRIES, gamma2)]
    assert all(same(x, mu2) for x in terms), terms
    mu1 = {sp.powsimp(x, force=True) for x in (dim(2 * S.eta * S.gamma0), *(1 / T for _ in gamma1))}
    assert len(mu1) == 1
    bound = dim(theorem1_bound_printed(), {**DIMS, MU1: mu1.copy().pop(), MU2: mu2})
    lam0 = dim(eq13_uncertain_term())
    return {
        "omega1": dim(lin.omega1), "omega2": dim(lin.omega2), "omega2_printed": dim(printed["omega2"]),
        "eta": eta, "kappa": dim(lemma1_kappa()), "kappa_printed": 1,
        "beta": dim((S.rho - S.rho_min) / S.rho_min), "phi": dim(eq6_faulty_input()),   # u = rho v + phi
        "lambda0": lam0, "lambda1": lam0 / dim(NORM), "lambda2": lam0 / dim(NORM) ** 2,
        "p": [dim(x) for x in p], "mu1": mu1.pop(), "mu2": mu2, "mu2_printed": mu2,
        "s_bound": bound, "s_bound_printed": bound,
    }


def check_values_table(units_of) -> None:
    """Compare each printed unit (units_of(key, regressor)) with the derived one, for both regressors."""
    for regressor in ("paper", "reference"):
        for key, want in derived_units(regressor).items():
            text = units_of(key, regressor)
            if key == "p":
                got = [unit(x) for x in text.split(", ")]
                assert len(got) == len(want) and all(same(a, b) for a, b in zip(got, want)), (key, regressor, text)
            else:
                assert same(unit(text), want), (key, regressor, text, want)


def test_values_table_units():
    keys = {k for k, (_, _, u) in report.VALUE_DOCS.items() if u}
    assert keys == set(derived_units("paper"))          # every unit printed in the table is checked
    check_values_table(report.value_unit)


def test_a_wrong_unit_fails():
    """The check is not vacuous: mu2 in 1/s (the old table), eps_v in V^2, the printed omega2 as an input gain."""
    wrong = {"mu2": "1/s", "omega2_printed": "1/(V s^2)", "s_bound": "1/(V s^2)", "p": "V, V, V"}
    for key, text in wrong.items():
        with pytest.raises(AssertionError):
            check_values_table(lambda k, reg: text if k == key else report.value_unit(k, reg))
    assert not same(unit("V^2"), dim(S.s * sampled.G_W))            # eps_v scales s G_hat^T w
    with pytest.raises(DimensionError):
        dim(x_norm())                                               # ||x|| adds rad and rad/s
    with pytest.raises(DimensionError):
        dim(sp.tanh(S.s * sampled.G_W / sp.Symbol("e")), {**DIMS, sp.Symbol("e"): V**2})


def test_control_law_is_homogeneous():
    """(18)-(20): v = -gamma0 s + v_a + v_r is in V, tanh's argument s G_hat^T w/eps_v is a number, with ||x||
    read in rad; p_hat takes p's units entry by entry."""
    for regressor in ("paper", "reference"):
        law = control_law(regressor)
        p, _ = eq13_p(regressor)
        table = {**DIMS, **{ph: dim(x) for ph, x in zip(S.p_hat, p)}}
        v = law.v.xreplace({x_norm(): NORM, S.x1**2 + S.x2**2: NORM**2})
        assert same(dim(v, table), V), regressor


def test_sampled_table_units():
    """The sampled loop's table: each key's unit from sampled.py's expressions; eps_w from the homogeneity of
    eps_s = eps_v + min(2 ts b g^2, eps_w), not from a table."""
    u = {k: unit(x) for k, x in report.SAMPLED_UNITS.items()}
    eps_w = dim(2 * sampled.TS * sampled.B_GAIN * sampled.G_W**2)
    table = {**DIMS, sampled.EPS_W: eps_w}
    assert same(dim(sampled.eps_s(), table), dim(S.eps_v)) and same(u["eps_w"], eps_w) and same(u["eps_v"], dim(S.eps_v))
    assert same(dim(sampled.sample_condition_lhs(), table), 1) and same(u["ts_b_gamma0"], dim(sampled.TS * S.gamma0 * sampled.B_GAIN))
    assert same(u["b"], dim(S.rho * S.omega2))
    for key, fn in (("g_crit", sampled.g_crit), ("g_cap", sampled.g_cap), ("ts_max", sampled.ts_max),
                    ("eps_v_min", sampled.eps_v_min), ("g_crit_sustained", sampled.g_crit_sustained)):
        assert same(dim(fn(), table), u[key]), key
    for branch in sampled.g_crit_sampled():
        assert same(dim(branch, table), u["g_crit_sampled"])


def test_noise_gain_unit():
    """The x2-noise gain dv/dx2 near s = 0 is in V s/rad, as report.json's values["noise"] says: gamma0's unit,
    and the widths' terms g^2/eps_v and 1/(2 ts b) have it too."""
    from derivation.noise import noise_gain_at_s0
    assert "V s/rad" in report.VALUE_DOCS["noise"][1]
    want = dim(S.v / S.x2)
    for term in (S.gamma0, sampled.G_W**2 / S.eps_v, 1 / (2 * sampled.TS * sampled.B_GAIN)):
        assert same(dim(term), want), term
    assert same(want, unit("V s/rad"))
    assert noise_gain_at_s0("paper", "paper")[1].has(S.gamma0)


def test_parameter_units_table(paper_params):
    """The report's Units table: the parameters whose unit does not depend on the file's length unit."""
    rows = dict(report.units(paper_params))
    for name, sym in (("physical.c_u", S.c_u), ("physical.u0", S.u0), ("physical.eps0", S.eps0),
                      ("gains.lambda_s", S.lambda_s), ("gains.gamma0", S.gamma0), ("gains.eps_v", S.eps_v),
                      ("fault.phi_min", S.phi), ("fault.phi_max", S.phi)):
        printed = rows[name].split(" (")[0].replace("V/V", "1")
        assert same(unit(printed), DIMS[sym]), (name, rows[name])
    assert same(unit("V s/rad"), dim(S.v / S.s))                    # gamma0 from v = -gamma0 s


def test_p3_dot_unit_in_the_report(outcome):
    """(27): the unit printed after |p3'|'s value is the unit of d/dt (-x2d'/eta)."""
    _, checks = outcome
    c = next(c for c in checks if c.equation == "27" and "whose p must be constant" in c.claim)
    printed = re.search(r"\|p3'\| reaches [\d.e+-]+ (\S+),", c.detail).group(1)
    assert same(unit(printed), dim(-S.x2d_dot / S.eta) / T), printed



def test_every_schema_unit_has_the_model_dimension():
    """Each params key's unit in derivation/schema.py (SI lengths) is the dimension the model gives its symbol."""
    from conftest import ROOT
    from derivation.params import load_params
    rows = dict(report.units(load_params(ROOT / "params" / "festo-dmsp20-elbow.toml")))
    words = {**UNIT_WORDS, "N": F, "Pa": F / L**2}      # SI: a pascal is a newton per square metre
    symbols = {f"{sec}.{k}": getattr(S, k) for sec in ("physical", "gains", "initial", "fault")
               for k in ("c0", "c1", "c2", "c3", "c4", "c_u", "b_v", "J", "r", "u0", "l0", "eps0", "lambda_s",
                         "gamma0", "eps_v", "x1", "x2", "phi_min", "phi_max", "rho_min")
               if f"{sec}.{k}" in rows and isinstance(getattr(S, k, None), sp.Symbol)}
    symbols.update({"fault.phi_min": S.phi, "fault.phi_max": S.phi, "fault.rho_min": S.rho_min,
                    "simulation.ts": sampled.TS, "simulation.horizon": S.t, "reference.amplitude": S.x1})
    checked = 0
    for key, sym in symbols.items():
        if sym in DIMS:
            printed = rows[key].replace("V/V", "1").replace("dimensionless", "1")
            src = re.sub(r"(?<=[\w)])\s+(?=[\w(])", "*", printed.replace("^", "**"))
            assert same(sp.sympify(src, locals=words), sp.sympify(DIMS[sym]).subs(P, F / L**2)), (key, rows[key])
            checked += 1
    assert checked >= 20
