"""CasADi's numeric core + Jinja2's API -> a C99 tree (c/ double, c_f32/ single), written atomically.

CasADi builds and simplifies the step's expression graph (cse, its SX virtual machine's
instruction list and register allocation). This module prints that instruction list as C in the
chosen precision — literal suffixes and libm names included — instead of patching the text of
CasADi's own generator, whose float mode still computes in double (FIELD-NOTES). Jinja2 renders
the structs, validation and documentation around it from codegen/layout.py.
"""
from __future__ import annotations

import dataclasses
import hashlib
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import jinja2
import numpy as np

from derivation.params import Params

from . import portable_math as pm
from .functions import controller_step
from .layout import GAINS, INPUT, OUTPUT, STATE, STEP_INPUTS, STEP_OUTPUTS

GENERATOR_VERSION = "0.1.0"
TEMPLATES = Path(__file__).resolve().parent / "templates"
BUILDS = {"c": "double", "c_f32": "single"}
_OPS = {getattr(ca, k): k[3:] for k in dir(ca) if k.startswith("OP_")}


@dataclass(frozen=True)
class Precision:
    name: str        # "double" | "single"
    ctype: str       # "double" | "float"
    fsuffix: str     # libm suffix: "" | "f"
    tanh: str        # the tanh the core calls: libm's, or the portable pam_ftc_tanhf

    def literal(self, x: float) -> str:
        """A C literal of this precision: shortest text that rounds back to the same value."""
        if not np.isfinite(x):
            raise ValueError(f"non-finite constant {x} in the numeric core")
        text = repr(float(x)) if self.ctype == "double" else format(float(np.float32(x)), ".9g")
        if not any(c in text for c in ".en"):
            text += ".0"
        return text + ("f" if self.ctype == "float" else "")


PRECISIONS = {"double": Precision("double", "double", "", "tanh"),
              "single": Precision("single", "float", "f", "pam_ftc_tanhf")}

_UNARY = {"NEG": "-{0}", "SQ": "{0}*{0}", "TWICE": "{0} + {0}", "INV": "{one}/{0}",
          "SQRT": "sqrt{f}({0})", "FABS": "fabs{f}({0})", "TANH": "{tanh}({0})", "EXP": "exp{f}({0})",
          "EXPM1": "expm1{f}({0})", "LOG": "log{f}({0})", "SIN": "sin{f}({0})", "COS": "cos{f}({0})",
          "TAN": "tan{f}({0})", "ATAN": "atan{f}({0})", "SINH": "sinh{f}({0})", "COSH": "cosh{f}({0})",
          "NOT": "!{0} ? {one} : {zero}",
          "SIGN": "({0} > {zero}) ? {one} : (({0} < {zero}) ? -{one} : {zero})"}
_BINARY = {"ADD": "{0} + {1}", "SUB": "{0} - {1}", "MUL": "{0}*{1}", "DIV": "{0}/{1}",
           "POW": "pow{f}({0}, {1})", "CONSTPOW": "pow{f}({0}, {1})", "FMIN": "fmin{f}({0}, {1})",
           "FMAX": "fmax{f}({0}, {1})", "LT": "({0} < {1}) ? {one} : {zero}",
           "LE": "({0} <= {1}) ? {one} : {zero}", "EQ": "({0} == {1}) ? {one} : {zero}",
           "NE": "({0} != {1}) ? {one} : {zero}", "AND": "({0} && {1}) ? {one} : {zero}",
           "OR": "({0} || {1}) ? {one} : {zero}", "IF_ELSE_ZERO": "{0} ? {1} : {zero}"}


def _lvalues(members, prefixes) -> list[list[str]]:
    """C expression of each (argument, nonzero) of the step, from the layout."""
    out = []
    for m in members:
        base = f"{prefixes[m.name]}{m.name}"
        out.append([base] if m.size == 1 else [f"{base}[{i}]" for i in range(m.size)])
    return out


_INPUT_PREFIX = {**{m.name: "in->" for m in INPUT}, **{m.name: "st->" for m in STATE},
                 **{m.name: "g->" for m in GAINS}}


def core_statements(f: ca.Function, prec: Precision) -> tuple[list[str], list[str]]:
    """The step's instruction list as C; returns (declared temporaries, statements).

    Inputs read the API structs (in->, st->, g->); outputs write res[k] in layout.STEP_OUTPUTS order.
    """
    offsets = np.cumsum([0] + [m.size for m in STEP_OUTPUTS]).tolist()
    return print_statements(f, prec, _lvalues(STEP_INPUTS, _INPUT_PREFIX),
                            lambda o, nz: f"res[{offsets[o] + nz}]")


def print_statements(f: ca.Function, prec: Precision, inputs: list[list[str]], output) -> tuple[list[str], list[str]]:
    """Print any SX Function's instruction list as C statements in the given precision.

    ``inputs[i][nz]`` is the C expression of input i's nonzero nz; ``output(o, nz)`` the lvalue of an output.
    """
    one, zero = prec.literal(1.0), prec.literal(0.0)
    lines, used = [], set()
    for k in range(f.n_instructions()):
        op = _OPS[f.instruction_id(k)]
        a, r = f.instruction_input(k), f.instruction_output(k)
        if op == "INPUT":
            used.add(r[0])
            lines.append(f"w{r[0]} = {inputs[a[0]][a[1]]};")
        elif op == "OUTPUT":
            lines.append(f"{output(r[0], r[1])} = w{a[0]};")
        elif op == "CONST":
            used.add(r[0])
            lines.append(f"w{r[0]} = {prec.literal(f.instruction_constant(k))};")
        elif op in _UNARY or op in _BINARY:
            table = _UNARY if op in _UNARY else _BINARY
            args = [f"w{i}" for i in a[: 1 if op in _UNARY else 2]]
            used.add(r[0])
            lines.append(f"w{r[0]} = " + table[op].format(*args, f=prec.fsuffix, one=one, zero=zero,
                                                          tanh=prec.tanh) + ";")
        else:
            raise NotImplementedError(f"CasADi operation OP_{op} has no C printer in codegen/emit.py")
    return [f"w{i}" for i in sorted(used)], lines


def function_source(f: ca.Function, name: str, precision: str = "double") -> str:
    """A standalone C function ``void NAME(const REAL *in, REAL *out)`` of an SX Function, inputs and
    outputs flattened in order (used for the campaign's plant; not part of the firmware API)."""
    prec = PRECISIONS[precision]
    starts = np.cumsum([0] + [f.numel_in(i) for i in range(f.n_in())]).tolist()
    outs = np.cumsum([0] + [f.numel_out(i) for i in range(f.n_out())]).tolist()
    temps, lines = print_statements(f, prec, [[f"in[{starts[i] + j}]" for j in range(f.numel_in(i))]
                                              for i in range(f.n_in())], lambda o, nz: f"out[{outs[o] + nz}]")
    body = "\n".join(f"    {x}" for x in lines)
    return (f"/* generated by codegen.emit.function_source from CasADi Function {f.name()}; do not edit */\n"
            f"#include <math.h>\n\nvoid {name}(const {prec.ctype} *in, {prec.ctype} *out);\n\n"
            f"void {name}(const {prec.ctype} *in, {prec.ctype} *out)\n{{\n    {prec.ctype} {', '.join(temps)};\n"
            f"{body}\n}}\n")


def _env() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), undefined=jinja2.StrictUndefined,
                              trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
                              autoescape=False)


def context(params: Params, precision: str) -> dict:
    """The plain data the templates render: the contract between Python and the C layout."""
    prec = PRECISIONS[precision]
    c = params.controller
    f = controller_step(c.regressor, c.discretization)
    temps, lines = core_statements(f, prec)
    gain_values = {**dataclasses.asdict(params.gains), "ts": params.simulation.ts}
    return {
        "precision": prec.name, "real": prec.ctype, "fsuffix": prec.fsuffix,
        "generator_version": GENERATOR_VERSION, "casadi_version": ca.__version__,
        "params_name": Path(params.path).name, "params_sha256": params.sha256,
        "regressor": c.regressor, "discretization": c.discretization,
        "gains": [{"m": m, "default": prec.literal(gain_values[m.name])} for m in GAINS],
        "state": [{"m": m, "init": [prec.literal(x) for x in getattr(params.initial, m.name)]} for m in STATE],
        "input": INPUT, "output": OUTPUT, "step_outputs": STEP_OUTPUTS,
        "n_res": sum(m.size for m in STEP_OUTPUTS), "temps": temps, "core": lines,
        "n_instructions": f.n_instructions(), "zero": prec.literal(0.0),
        "portable_tanh": prec.tanh == "pam_ftc_tanhf" and any("pam_ftc_tanhf" in x for x in lines),
        "pm": {"small": prec.literal(pm.SMALL), "saturate": prec.literal(pm.SATURATE),
               "poly": [prec.literal(c) for c in pm.TANH_POLY], "inv_ln2": prec.literal(pm.INV_LN2),
               "ln2_hi": prec.literal(pm.LN2_HI), "ln2_lo": prec.literal(pm.LN2_LO),
               "taylor": [prec.literal(c) for c in pm.EXP_TAYLOR], "pow2": [prec.literal(c) for c in pm.POW2],
               "half": prec.literal(0.5), "two": prec.literal(2.0), "max_ulp": f"{pm.TANH_MAX_ULP:g}"},
    }


def render_tree(params: Params) -> dict[str, str]:
    """Every generated file, relative path -> text (c/ and c_f32/ with the same names)."""
    env, files = _env(), {}
    for folder, precision in BUILDS.items():
        ctx = context(params, precision)
        for tmpl, name in (("pam_ftc.h.j2", "pam_ftc.h"), ("pam_ftc.c.j2", "pam_ftc.c"),
                           ("CMakeLists.txt.j2", "CMakeLists.txt"), ("DEVIATIONS.md.j2", "DEVIATIONS.md")):
            files[f"{folder}/{name}"] = env.get_template(tmpl).render(**ctx, template=tmpl, file=name)
    return files


def tree_digest(files: dict[str, str]) -> str:
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    return h.hexdigest()


def write_tree(files: dict[str, str], out: Path) -> None:
    """Render into a temporary directory beside ``out``, then swap each build folder in.

    A failure before the swap leaves ``out`` as it was; the swap itself is one rename per folder.
    """
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".codegen-", dir=out))
    try:
        for rel, text in files.items():
            p = tmp / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(text, encoding="utf-8", newline="\n")
        for folder in sorted({rel.split("/")[0] for rel in files}):
            target, old = out / folder, tmp / f"{folder}.old"
            if target.exists():
                os.replace(target, old)
            os.replace(tmp / folder, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
