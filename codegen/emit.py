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
from .certify import Certificate, CertificationError, check_constants, describe, step_certificate
from .layout import CONSTANTS, GAINS, INPUT, MACROS, OUTPUT, STATE, STEP_INPUTS, STEP_OUTPUTS, Member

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
    expm1: str       # the expm1 likewise: libm's, or the portable pam_ftc_expm1f (argument <= 0 only)

    def literal(self, x: float) -> str:
        """A C literal of this precision: shortest text that rounds back to the same value."""
        if not np.isfinite(x):
            raise ValueError(f"non-finite constant {x} in the numeric core")
        text = repr(float(x)) if self.ctype == "double" else format(float(np.float32(x)), ".9g")
        if not any(c in text for c in ".en"):
            text += ".0"
        return text + ("f" if self.ctype == "float" else "")


PRECISIONS = {"double": Precision("double", "double", "", "tanh", "expm1"),
              "single": Precision("single", "float", "f", "pam_ftc_tanhf", "pam_ftc_expm1f")}

_UNARY = {"NEG": "-{0}", "SQ": "{0}*{0}", "TWICE": "{0} + {0}", "INV": "{one}/{0}",
          "SQRT": "sqrt{f}({0})", "FABS": "fabs{f}({0})", "TANH": "{tanh}({0})", "EXP": "exp{f}({0})",
          "EXPM1": "{expm1}({0})", "LOG": "log{f}({0})", "SIN": "sin{f}({0})", "COS": "cos{f}({0})",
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


def core_statements(cert: Certificate, prec: Precision) -> list[str]:
    """The whole numeric core as C (no checks): the instructions before tanh, then tanh and the tail.

    Inputs read the API structs (in->, st->, g->) and the variant's macros; outputs write res[k] in
    layout.STEP_OUTPUTS order (then v_raw with saturation), v after tanh, so that nothing computed
    before the call has to survive it in a register. With saturation, the anti-windup switch goes
    to the local ``sigma`` and the estimates follow it.
    """
    parts = fast_path_statements(cert, prec)
    return parts["pre"] + parts["core_post"] + parts["core_sigma"]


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
    op = _OPS[f.instruction_id(k)]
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
                                     expm1=prec.expm1) + ";", r[0]
    raise NotImplementedError(f"CasADi operation OP_{op} has no C printer in codegen/emit.py")


def res_offsets(cert: Certificate) -> dict[int, int]:
    """res[] index of the first nonzero of each checked output of the split step (output order)."""
    out, k = {}, 0
    for o in cert.checked:
        out[o] = k
        k += cert.function.numel_out(o)
    return out


def _split_inputs(cert: Certificate) -> list[list[str | None]]:
    """C expression of each input of the split step: the API structs, the macros, None for held values."""
    f = cert.function
    extra = [[MACROS[f.name_in(i)]] if f.name_in(i) in MACROS else [None] for i in range(len(STEP_INPUTS), f.n_in())]
    return _lvalues(STEP_INPUTS, _INPUT_PREFIX) + extra


def fast_path_statements(cert: Certificate, prec: Precision) -> dict[str, list[str]]:
    """The certified fast path (codegen/certify.py) as C, in parts:

    pre:  every instruction that depends on neither tanh nor sigma, as const declarations; results
          into res[], tanh's argument into tanh_arg;
    hi, lo: the instructions after tanh that the tested results need, at tanh = +1 and -1, ending
          in v_hi, v_lo (with saturation v_raw_hi, v_raw_lo: the limited v needs no test);
    on, off: with saturation, the estimates' instructions at sigma = 1 and 0, into
          p_hat_next_on[] ... g_hat_next_off[];
    post: tanh(tanh_arg) and the instructions after it, ending in out->v (and sigma);
    core_post, core_sigma: the same for the unchecked core, into res[] (and sigma).
    """
    f = cert.function
    off = res_offsets(cert)
    inputs = _split_inputs(cert)
    decl = "const pam_ftc_real "
    held = {cert.tanh_arg_output: "tanh_arg"}
    if cert.sigma_input is not None:
        held[cert.sigma_arg_output] = "sigma"
    to_res = lambda o, nz: held.get(o) or f"res[{off[o] + nz}]"  # noqa: E731
    pre = [print_instruction(f, k, prec, lambda i: f"w{i}", inputs, to_res, decl)[0] for k in cert.pre]

    def tail(ks, suffix: str, held_input: int, value: str, output) -> list[str]:
        slots = {f.instruction_output(k)[0] for k in ks if _OPS[f.instruction_id(k)] != "OUTPUT"}
        name = lambda i: f"w{i}{suffix}" if i in slots else f"w{i}"  # noqa: E731
        ins = [[value] if i == held_input else x for i, x in enumerate(inputs)]
        lines = []
        for k in ks:
            if _OPS[f.instruction_id(k)] == "OUTPUT" and output(*f.instruction_output(k)[:2]) is None:
                continue
            lines.append(print_instruction(f, k, prec, name, ins, output, decl)[0])
        return lines

    tested = lambda fmt: lambda o, nz: fmt.format(f.name_out(o), nz) if o in cert.tested else None  # noqa: E731
    tanh = f"{prec.tanh}(tanh_arg)"
    bounds = [k for k in cert.post if k not in cert.selector]
    t_in, s_in = cert.tanh_input, cert.sigma_input
    parts = {"pre": pre,
             "hi": tail(bounds, "_hi", t_in, prec.literal(1.0), tested("{0}_hi")),
             "lo": tail(bounds, "_lo", t_in, prec.literal(-1.0), tested("{0}_lo")),
             "post": tail(cert.post, "", t_in, tanh,
                          lambda o, nz: "out->v" if o == cert.v_output else held.get(o)),
             "core_post": tail(cert.post, "", t_in, tanh, to_res),
             "on": [], "off": [], "core_sigma": []}
    if s_in is not None:
        parts.update(on=tail(cert.post_sigma, "_on", s_in, prec.literal(1.0), tested("{0}_on[{1}]")),
                     off=tail(cert.post_sigma, "_off", s_in, prec.literal(0.0), tested("{0}_off[{1}]")),
                     core_sigma=tail(cert.post_sigma, "", s_in, "sigma", to_res))
    return parts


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


def expm1_args_nonpositive(f: ca.Function, positive_inputs: set[int]) -> bool:
    """Whether every expm1 in f takes -(a product of inputs from positive_inputs), i.e. x <= 0 (or -inf)
    whenever those inputs are > 0: pam_ftc_expm1f's domain. For the step, positive_inputs are the
    gains, validated > 0 before any result is committed (fast test and slow path alike)."""
    positive, nonpositive = set(), set()           # work slots
    for k in range(f.n_instructions()):
        op, a, r = _OPS[f.instruction_id(k)], f.instruction_input(k), f.instruction_output(k)
        if op == "OUTPUT":
            continue
        if op == "EXPM1" and a[0] not in nonpositive:
            return False
        positive.discard(r[0])
        nonpositive.discard(r[0])
        if (op == "INPUT" and a[0] in positive_inputs) or (op == "MUL" and {a[0], a[1]} <= positive) \
                or (op == "SQ" and a[0] in positive):
            positive.add(r[0])
        elif op == "NEG" and a[0] in positive:
            nonpositive.add(r[0])
    return True


def _env() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), undefined=jinja2.StrictUndefined,
                              trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
                              autoescape=False)


def output_names(params: Params) -> dict[str, str]:
    """Where this file's outputs live and how to remake them, as the banners say (repo-relative)."""
    from derivation.cli import ROOT, is_reference, stem
    if is_reference(params):
        return {"regenerate": "make regenerate", "report": "generated/derivation/report.md",
                "c_double": "generated/c", "c_single": "generated/c_f32"}
    path = Path(params.path).resolve()
    shown = path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else path.name
    base = f"build/{stem(params)}"
    return {"regenerate": f"make regenerate PARAMS={shown}", "report": f"{base}/derivation/report.md",
            "c_double": f"{base}/c", "c_single": f"{base}/c_f32"}


def context(params: Params, precision: str) -> dict:
    """The plain data the templates render: the contract between Python and the C layout."""
    prec = PRECISIONS[precision]
    c = params.controller
    robust, saturate = c.robust, params.actuator.saturate
    cert = step_certificate(c.regressor, c.discretization, robust, saturate)
    constants = variant_constants(params)
    lines = core_statements(cert, prec)
    portable_expm1 = prec.expm1 == "pam_ftc_expm1f" and any("pam_ftc_expm1f" in x for x in lines)
    if portable_expm1 and not expm1_args_nonpositive(cert.function, {i for i, m in enumerate(STEP_INPUTS)
                                                                     if m in GAINS}):
        raise CertificationError("an expm1 of the step is not -(product of gains): outside pam_ftc_expm1f's "
                                 "domain x <= 0")
    fast = fast_path_statements(cert, prec)
    names = describe(cert)
    f = cert.function
    if saturate and {f.name_out(o) for o in cert.outputs_of(cert.post_sigma)} != {m.name + "_next" for m in STATE}:
        raise CertificationError("with saturation every estimate must follow sigma (the template commits them so)")
    res_members = [*STEP_OUTPUTS, *([Member("v_raw", 1, "V", "18", "v before the valve limit")] if saturate else [])]
    n_res = sum(m.size for m in res_members)
    lvalues = _lvalues(STEP_INPUTS, _INPUT_PREFIX)
    off = res_offsets(cert)
    t_outs, s_outs = cert.outputs_of(cert.post, tested=True), cert.outputs_of(cert.post_sigma, tested=True)
    if saturate and set(s_outs) != set(cert.outputs_of(cert.post_sigma)):
        raise CertificationError("with saturation every estimate must be tested at sigma = 1 and 0")
    pre_res = [f"res[{off[o] + nz}]" for o in cert.outputs_of(cert.pre, tested=True) for nz in range(f.numel_out(o))]
    corners = [f"{f.name_out(o)}_{c}" for c in ("hi", "lo") for o in t_outs] + \
        [f"{f.name_out(o)}_{c}[{nz}]" for c in ("on", "off") for o in s_outs for nz in range(f.numel_out(o))]
    sum_terms = pre_res + corners + [lvalues[i][nz] for i, nz in cert.explicit]
    fast.update(explicit=names["explicit"], n_covered=len(names["covered"]), sum=_tree(sum_terms, "{0} + {1}", True),
                gain_min=_tree([f"g->{m.name}" for m in GAINS], "pam_ftc_min({0}, {1})", False),
                t_tested=[f.name_out(o) for o in t_outs],
                sigma_outputs=[{"name": f.name_out(o), "state": f.name_out(o)[:-len("_next")], "size": f.numel_out(o)}
                               for o in s_outs])
    gain_values = {**dataclasses.asdict(params.gains), "ts": params.simulation.ts}
    return {
        "precision": prec.name, "real": prec.ctype, "fsuffix": prec.fsuffix,
        "generator_version": GENERATOR_VERSION, "casadi_version": ca.__version__,
        "params_name": Path(params.path).name, "params_sha256": params.sha256, "outputs": output_names(params),
        "regressor": c.regressor, "discretization": c.discretization, "robust": robust, "saturate": saturate,
        "constants": [{"m": m, "macro": MACROS[m.name], "value": prec.literal(constants[m.name]),
                       "exact": constants[m.name]} for m in CONSTANTS if m.name in constants],
        "res_members": res_members,
        "constant_value": {name: prec.literal(x) for name, x in constants.items()},
        **_constant_derivation(params, constants),
        "gains": [{"m": m, "default": prec.literal(gain_values[m.name])} for m in GAINS],
        "state": [{"m": m, "init": [prec.literal(x) for x in getattr(params.initial, m.name)]} for m in STATE],
        "input": INPUT, "output": OUTPUT, "step_outputs": STEP_OUTPUTS,
        "n_res": n_res, "core": lines, "fast": fast,
        "n_instructions": cert.function.n_instructions(), "zero": prec.literal(0.0),
        "portable_tanh": prec.tanh == "pam_ftc_tanhf" and any("pam_ftc_tanhf" in x for x in lines),
        "portable_expm1": portable_expm1, "minmax": any(f"fmin{prec.fsuffix}(" in x for x in lines),
        "pm": {"small": prec.literal(pm.SMALL), "saturate": prec.literal(pm.SATURATE),
               "poly": [prec.literal(c) for c in pm.TANH_POLY], "inv_ln2": prec.literal(pm.INV_LN2),
               "ln2_hi": prec.literal(pm.LN2_HI), "ln2_lo": prec.literal(pm.LN2_LO),
               "taylor": [prec.literal(c) for c in pm.EXP_TAYLOR], "pow2": [prec.literal(c) for c in pm.POW2],
               "half": prec.literal(0.5), "two": prec.literal(2.0), "max_ulp": f"{pm.TANH_MAX_ULP:g}",
               "expm1_small": prec.literal(pm.EXPM1_SMALL), "expm1_tiny": prec.literal(pm.EXPM1_TINY),
               "expm1_saturate": prec.literal(pm.EXPM1_SATURATE),
               "expm1_pow2": [prec.literal(c) for c in pm.EXPM1_POW2], "minus_one": prec.literal(-1.0),
               "expm1_max_ulp": f"{pm.EXPM1_MAX_ULP:g}"},
    }


def _constant_derivation(params: Params, constants: dict[str, float]) -> dict[str, str]:
    """The numbers the header shows beside the macros, so each macro's value can be re-derived."""
    out = {}
    if "input_gain_max" in constants:
        from derivation.sampled import input_gain_bound
        from derivation.scenario import scenario_values
        omega2 = scenario_values(params).omega2
        out.update(rho_bar=repr(float(input_gain_bound(params, omega2)[0])), omega2=repr(float(omega2)))
    if "u_max" in constants:
        a, ph = params.actuator, params.physical
        out.update(u0=repr(float(ph.u0)), u_l_min=repr(float(a.u_l_min)), u_l_max=repr(float(a.u_l_max)),
                   c_u=repr(float(ph.c_u)))
    return out


def variant_constants(params: Params) -> dict[str, float]:
    """The compile-time constants of the params file's step variant (name -> value), validated."""
    from .functions import constant_values
    from .layout import step_constants
    c = params.controller
    members = step_constants(c.robust, params.actuator.saturate)
    values = dict(zip((m.name for m in members), constant_values(params)))
    check_constants(values)
    return values


def _tree(terms: list[str], fmt: str, wrap: bool) -> str:
    """terms combined pairwise as a balanced tree (a short dependency chain): ((a + b) + (c + d)) + e.

    wrap: parenthesise inner combinations (for an infix operator; not for a function call).
    """
    level = list(terms)
    while len(level) > 1:
        pairs = [fmt.format(level[i], level[i + 1]) for i in range(0, len(level) - 1, 2)]
        if wrap and len(level) > 2:
            pairs = [f"({p})" for p in pairs]
        level = pairs + level[len(level) - len(level) % 2:]
    return level[0]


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


def tree_for(params: Params) -> Path:
    """The folder holding c/ and c_f32/ generated from exactly this params file.

    The committed reference (params/paper.toml) uses generated/ when it is current; any other
    file (or a stale generated/) is rendered into build/<stem>/, written only if it differs."""
    from derivation.cli import BUILD, GENERATED, is_reference, stem
    files = render_tree(params)
    current = lambda root: all((root / rel).is_file() and (root / rel).read_text(encoding="utf-8") == text  # noqa: E731
                               for rel, text in files.items())
    if is_reference(params) and current(GENERATED):
        return GENERATED
    out = BUILD / stem(params)
    if not current(out):
        write_tree(files, out)
    return out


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
