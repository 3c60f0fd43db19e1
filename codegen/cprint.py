"""Print a CasADi SX instruction list as C statements in one precision (double or single).

CasADi's own generator computes in double even in its float mode (FIELD-NOTES), so the project
prints the instruction list itself: literal suffixes, and the math functions each precision calls.
The single build calls only functions the generated file defines (pam_ftc_tanhf, pam_ftc_expm1f,
pam_ftc_sqrtf, pam_ftc_fabsf, pam_ftc_fminf, pam_ftc_fmaxf): it needs no libm under any compiler flags.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .layout import GAINS, INPUT, STATE

_OPS = {getattr(ca, k): k[3:] for k in dir(ca) if k.startswith("OP_")}


@dataclass(frozen=True)
class Precision:
    name: str        # "double" | "single"
    ctype: str       # "double" | "float"
    fsuffix: str     # libm suffix: "" | "f"
    tanh: str        # the tanh the core calls: libm's, or the portable pam_ftc_tanhf
    expm1: str       # the expm1 likewise: libm's, or the portable pam_ftc_expm1f (argument <= 0 only)
    sqrt: str        # libm's sqrt, or pam_ftc_sqrtf (the FPU instruction, or a correctly rounded fallback)
    fabs: str        # libm's fabs, or pam_ftc_fabsf
    fmin: str        # libm's fmin, or pam_ftc_fminf (min with fmin's NaN rule: a NaN operand loses)
    fmax: str        # libm's fmax, or pam_ftc_fmaxf

    def literal(self, x: float) -> str:
        """A C literal of this precision: shortest text that rounds back to the same value."""
        if not np.isfinite(x):
            raise ValueError(f"non-finite constant {x} in the numeric core")
        text = repr(float(x)) if self.ctype == "double" else format(float(np.float32(x)), ".9g")
        if not any(c in text for c in ".en"):
            text += ".0"
        return text + ("f" if self.ctype == "float" else "")


PRECISIONS = {"double": Precision("double", "double", "", "tanh", "expm1", "sqrt", "fabs", "fmin", "fmax"),
              "single": Precision("single", "float", "f", "pam_ftc_tanhf", "pam_ftc_expm1f",
                                  "pam_ftc_sqrtf", "pam_ftc_fabsf", "pam_ftc_fminf", "pam_ftc_fmaxf")}

_UNARY = {"NEG": "-{0}", "SQ": "{0}*{0}", "TWICE": "{0} + {0}", "INV": "{one}/{0}",
          "SQRT": "{sqrt}({0})", "FABS": "{fabs}({0})", "TANH": "{tanh}({0})", "EXP": "exp{f}({0})",
          "EXPM1": "{expm1}({0})", "LOG": "log{f}({0})", "SIN": "sin{f}({0})", "COS": "cos{f}({0})",
          "TAN": "tan{f}({0})", "ATAN": "atan{f}({0})", "SINH": "sinh{f}({0})", "COSH": "cosh{f}({0})",
          "NOT": "!{0} ? {one} : {zero}",
          "SIGN": "({0} > {zero}) ? {one} : (({0} < {zero}) ? -{one} : {zero})"}
_BINARY = {"ADD": "{0} + {1}", "SUB": "{0} - {1}", "MUL": "{0}*{1}", "DIV": "{0}/{1}",
           "POW": "pow{f}({0}, {1})", "CONSTPOW": "pow{f}({0}, {1})", "FMIN": "{fmin}({0}, {1})",
           "FMAX": "{fmax}({0}, {1})", "LT": "({0} < {1}) ? {one} : {zero}",
           "LE": "({0} <= {1}) ? {one} : {zero}", "EQ": "({0} == {1}) ? {one} : {zero}",
           "NE": "({0} != {1}) ? {one} : {zero}", "AND": "({0} && {1}) ? {one} : {zero}",
           "OR": "({0} || {1}) ? {one} : {zero}", "IF_ELSE_ZERO": "{0} ? {1} : {zero}"}
UNARY_OPS = frozenset(_UNARY)

# How the step's inputs are read: the API structs (the gains only inside pam_ftc_set_gains).
INPUT_PREFIX = {**{m.name: "in->" for m in INPUT}, **{m.name: "st->" for m in STATE},
                **{m.name: "g->" for m in GAINS}}


def op_name(f: ca.Function, k: int) -> str:
    """CasADi's operation of instruction k without the OP_ prefix (ADD, MUL, INPUT, OUTPUT, ...)."""
    return _OPS[f.instruction_id(k)]


def lvalues(members, prefixes) -> list[list[str]]:
    """C expression of each (argument, nonzero) of the step, from the layout."""
    out = []
    for m in members:
        base = f"{prefixes[m.name]}{m.name}"
        out.append([base] if m.size == 1 else [f"{base}[{i}]" for i in range(m.size)])
    return out


def print_statements(f: ca.Function, prec: Precision, inputs: list[list[str]], output) -> tuple[list[str], list[str]]:
    """Print any SX Function's instruction list as C statements in the given precision.

    ``inputs[i][nz]`` is the C expression of input i's nonzero nz; ``output(o, nz)`` the lvalue of an output.
    """
    lines, used = [], set()
    for k in range(f.n_instructions()):
        line, slot = print_instruction(f, k, prec, lambda i: f"w{i}", inputs, output)
        if slot is not None:
            used.add(slot)
        lines.append(line)
    return [f"w{i}" for i in sorted(used)], lines


def print_instruction(f: ca.Function, k: int, prec: Precision, name, inputs, output,
                      declare: str = "") -> tuple[str, int | None]:
    """Instruction k of ``f`` as one C statement; returns it and the work slot it writes (None for OUTPUT).

    ``name(slot)`` is the C name of a work slot; ``declare``, if given (e.g. "const double "), makes
    the statement a declaration (for instruction lists without reused slots).
    """
    one, zero = prec.literal(1.0), prec.literal(0.0)
    op = op_name(f, k)
    a, r = f.instruction_input(k), f.instruction_output(k)
    if op == "OUTPUT":
        return f"{output(r[0], r[1])} = {name(a[0])};", None
    lhs = f"{declare}{name(r[0])} = "
    if op == "INPUT":
        return lhs + f"{inputs[a[0]][a[1]]};", r[0]
    if op == "CONST":
        return lhs + f"{prec.literal(f.instruction_constant(k))};", r[0]
    if op in _UNARY or op in _BINARY:
        table = _UNARY if op in _UNARY else _BINARY
        args = [name(i) for i in a[: 1 if op in _UNARY else 2]]
        return lhs + table[op].format(*args, f=prec.fsuffix, one=one, zero=zero, tanh=prec.tanh,
                                     expm1=prec.expm1, sqrt=prec.sqrt, fabs=prec.fabs,
                                     fmin=prec.fmin, fmax=prec.fmax) + ";", r[0]
    raise NotImplementedError(f"CasADi operation OP_{op} has no C printer in codegen/cprint.py")


def reads(f: ca.Function, k: int) -> list[int]:
    """The work slots instruction k reads (OUTPUT: the slot it writes out; INPUT, CONST: none)."""
    op, a = op_name(f, k), list(f.instruction_input(k))
    if op in ("INPUT", "CONST"):
        return []
    return a[:1] if (op == "OUTPUT" or op in _UNARY) else a[:2]
