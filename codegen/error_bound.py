"""A rigorous running-error bound for the generated step evaluated in single precision.

The generated C performs exactly the operations of the CasADi step's instruction list, in that
order (no reassociation, -ffp-contract=off). This module walks the same list with NumPy, over
many input vectors at once, carrying for every intermediate w_k its value (in double, standing
for the exact value) and a bound E_k on |w_k computed in float - w_k|:

    a +- b:  (E_a + E_b)(1 + u) + u|r| + eta                              (a + a likewise)
    a * b:   (|a| E_b + |b| E_a + E_a E_b)(1 + u) + u|r| + eta           (a*a likewise)
    a / b:   (|a| E_b + |b| E_a) / (|b| (|b| - E_b)) (1 + u) + u|r| + eta,  inf if |b| <= E_b
    sqrt a:  min(E_a / sqrt a, sqrt E_a)(1 + u) + u|r|
    tanh a:  min(2, E_a sech^2(max(|a| - E_a, 0)))(1 + c u) + c u |r|     (Lipschitz on the interval)
    expm1 a, exp a:  e^a (e^{E_a} - 1)(1 + c u) + c u |r|
    -a, |a|: E_a;   input or constant x: u|x| (its rounding to float)
    min(a, b), max(a, b): max(E_a, E_b)  (exact, 1-Lipschitz in each argument)
    a < b, a <= b, ... (0 or 1): 0 if the interval of a - b, +-(E_a + E_b), excludes the boundary
                     (the float comparison then agrees), else 1
    c ? y : 0:       E_y if c's truth is certain (E_c = 0 or |c| > E_c), else |y| + E_y

with r the result, u = 2^-24 the unit roundoff, eta = 2^-150 the underflow granule and c the
assumed accuracy of the libm function in units of u (LIBM_UNITS). Unlike a first-order bound,
this one stays valid where the float error moves an argument across tanh's steep transition.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

UNIT_SINGLE = 2.0**-24
ETA_SINGLE = 2.0**-150
LIBM_UNITS = 8.0   # 4 ulp: covers pam_ftc_tanhf (< 2 ulp) and pam_ftc_expm1f (< 1 ulp on x <= 0), both exhaustive

_OPS = {getattr(ca, k): k[3:] for k in dir(ca) if k.startswith("OP_")}
_COMPARE = {"LT": np.less, "LE": np.less_equal, "EQ": np.equal, "NE": np.not_equal}


def running_error_bound(f: ca.Function, inputs: list[np.ndarray], unit: float = UNIT_SINGLE,
                        eta: float = ETA_SINGLE, libm_units: float = LIBM_UNITS) -> tuple[np.ndarray, np.ndarray]:
    """Values and error bounds of f's outputs for N input vectors.

    ``inputs[i]`` is an (N, numel_i) array for f's input i. Returns (values, bounds), both (N, n_out_total)
    with the outputs flattened in order.
    """
    u, c = unit, libm_units * unit
    n = inputs[0].shape[0]
    val: dict[int, np.ndarray] = {}
    err: dict[int, np.ndarray] = {}
    offsets = np.cumsum([0] + [f.numel_out(i) for i in range(f.n_out())])
    out_v, out_e = np.zeros((n, offsets[-1])), np.zeros((n, offsets[-1]))
    with np.errstate(all="ignore"):
        for k in range(f.n_instructions()):
            op = _OPS[f.instruction_id(k)]
            a, r = f.instruction_input(k), f.instruction_output(k)
            if op == "OUTPUT":
                out_v[:, offsets[r[0]] + r[1]] = val[a[0]]
                out_e[:, offsets[r[0]] + r[1]] = err[a[0]]
                continue
            if op in ("INPUT", "CONST"):
                x = np.asarray(inputs[a[0]][:, a[1]], float) if op == "INPUT" else \
                    np.full(n, f.instruction_constant(k))
                val[r[0]], err[r[0]] = x, u * np.abs(x)
                continue
            x, ex = val[a[0]], err[a[0]]
            if op in ("ADD", "SUB", "MUL", "DIV"):
                y, ey = val[a[1]], err[a[1]]
                res = {"ADD": x + y, "SUB": x - y, "MUL": x * y, "DIV": x / y}[op]
                if op in ("ADD", "SUB"):
                    prop = ex + ey
                elif op == "MUL":
                    prop = np.abs(x) * ey + np.abs(y) * ex + ex * ey
                else:
                    margin = np.abs(y) - ey
                    prop = np.where(margin > 0, (np.abs(x) * ey + np.abs(y) * ex) / (np.abs(y) * margin), np.inf)
                e = prop * (1 + u) + u * np.abs(res) + eta
            elif op == "SQ":
                res = x * x
                e = (2 * np.abs(x) * ex + ex * ex) * (1 + u) + u * res + eta
            elif op == "TWICE":
                res = x + x
                e = 2 * ex * (1 + u) + u * np.abs(res) + eta
            elif op == "NEG":
                res, e = -x, ex
            elif op == "FABS":
                res, e = np.abs(x), ex
            elif op == "SQRT":
                res = np.sqrt(x)
                lip = np.where(x > 0, ex / np.sqrt(np.where(x > 0, x, 1.0)), np.inf)
                e = np.minimum(lip, np.sqrt(ex)) * (1 + u) + u * res
            elif op == "TANH":
                res = np.tanh(x)
                sech2 = 1.0 / np.cosh(np.maximum(np.abs(x) - ex, 0.0)) ** 2
                e = np.minimum(2.0, ex * sech2) * (1 + c) + c * np.abs(res)
            elif op in ("EXPM1", "EXP"):
                res = np.expm1(x) if op == "EXPM1" else np.exp(x)
                e = np.exp(x) * np.expm1(ex) * (1 + c) + c * np.abs(res)
            elif op in ("FMIN", "FMAX"):
                y, ey = val[a[1]], err[a[1]]
                res = np.fmin(x, y) if op == "FMIN" else np.fmax(x, y)
                e = np.maximum(ex, ey)
            elif op in _COMPARE:
                y, ey = val[a[1]], err[a[1]]
                res = _COMPARE[op](x, y).astype(float)
                d, tol = x - y, ex + ey
                certain = {"LT": (d < -tol) | (d >= tol), "LE": (d <= -tol) | (d > tol)}.get(op, ~(np.abs(d) <= tol))
                e = np.where(certain & (tol < np.inf), 0.0, 1.0)
            elif op == "IF_ELSE_ZERO":
                y, ey = val[a[1]], err[a[1]]
                res = np.where(x != 0, y, 0.0)
                certain = (ex == 0) | (np.abs(x) > ex)
                e = np.where(certain, np.where(x != 0, ey, 0.0), np.abs(y) + ey)
            else:
                raise NotImplementedError(f"no error model for CasADi operation OP_{op}")
            val[r[0]], err[r[0]] = res, e
    return out_v, out_e
