"""The certified fast path of pam_ftc_step: accept a sample on one test computed before tanh.

The C contract (generated pam_ftc.h) accepts a sample only if every gain is finite and > 0, every
input and estimate is finite and every result is finite. Checking each of the 20 inputs and 9
results costs more than the arithmetic of the step. This module proves, for the instruction list
CasADi makes of the step, that a much smaller test implies all of that, and says which terms the
test needs. The proof uses only IEEE-754 facts that hold in either precision (round to nearest, no
-ffast-math):

1. Propagation. If x is infinite or NaN, so are x + y, x - y, y - x, x*y (inf*0 = NaN), x/y,
   -x, |x|, sqrt(x) (sqrt(-inf) = NaN) and x*x, whatever y is. An input *covers* itself in every
   value it reaches through these operations only. (Not through y/x: y/inf = 0, nor tanh, exp,
   expm1, comparisons, min/max: they can map a non-finite argument to a finite value.) So if
   every certified value is finite, every input one of them depends on this way is finite too.
   Inputs covered by no certified value enter the test themselves (for the 'paper' regressor:
   yd_ddot, unused, and eps_v, which reaches only a denominator and tanh).
2. Monotone tail. Cut the step at its one tanh, t = tanh(z): every instruction that depends on t
   must be +, - or * with exactly one operand depending on t, or a negation. Each such rounded
   operation is monotone in that operand, so v(t) is monotone in t, and for t in [-1, 1] it lies
   between the same instructions evaluated at t = +1 and t = -1 (exactly, rounding included). If
   both are finite, so is v(t) -- and tanh of any non-NaN argument is in [-1, 1].
3. z is not NaN. On the fast path every input is finite, every gain > 0 and every value whose
   non-finiteness would reach a certified value is finite (rule 1 backwards). A forward pass
   then shows z can be +-inf at most: a product of finite values, or a non-NaN value divided by a
   finite positive gain, is never NaN.

So the test is: min(gains) > 0 and isfinite(sum of the results s, p_hat_next, g_hat_next, of v at
t = +-1 and of the uncovered inputs). inf and NaN survive addition, so the sum is finite only if
every term is; finite terms whose sum overflows just take the ordered slow path, which decides.
Passing the test means every check of the contract passes, and the estimates and s can be
committed before tanh is called (nothing computed before the call has to survive it in a
register). A step whose instruction list breaks a rule raises CertificationError at generation
time; nothing is emitted then.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .layout import GAINS, STEP_INPUTS, STEP_OUTPUTS

_OPS = {getattr(ca, k): k[3:] for k in dir(ca) if k.startswith("OP_")}

PROPAGATE_BOTH = {"ADD", "SUB", "MUL"}          # non-finite operand -> non-finite result, either side
PROPAGATE_FIRST = {"DIV", "NEG", "FABS", "SQRT", "SQ", "TWICE"}   # through the first operand
MONOTONE_TAIL = {"ADD", "SUB", "MUL", "NEG"}    # allowed after tanh (one operand depending on t)


class CertificationError(ValueError):
    """The step's instruction list does not satisfy the certified fast path's rules."""


@dataclass(frozen=True)
class Certificate:
    """How the generated step accepts a sample before tanh (the module docstring is the proof).

    pre, post: instruction indices of the split Function (codegen.functions.controller_step_split)
    that do not / do depend on tanh's value, each in the original order; explicit: the (input index,
    nonzero) pairs that the test must contain itself, in layout order; covered: the others.
    """
    function: ca.Function
    pre: tuple[int, ...]
    post: tuple[int, ...]
    tanh_input: int
    tanh_arg_output: int
    v_output: int
    explicit: tuple[tuple[int, int], ...]
    covered: tuple[tuple[int, int], ...]


UNARY = {"NEG", "FABS", "SQRT", "SQ", "TWICE", "INV", "TANH", "EXP", "EXPM1", "LOG", "SIN", "COS", "TAN",
         "ATAN", "SINH", "COSH", "NOT", "SIGN"}


def _args(f: ca.Function, k: int, op: str) -> list[int]:
    """The work slots instruction k reads (OUTPUT: the slot it writes out; INPUT, CONST: none)."""
    a = list(f.instruction_input(k))
    if op in ("INPUT", "CONST"):
        return []
    return a[:1] if (op == "OUTPUT" or op in UNARY) else a[:2]


def certify(f: ca.Function) -> Certificate:
    """Check rules 1-3 of the module docstring on the split step ``f``; raise CertificationError if any fails."""
    n_in, n_out = f.n_in(), f.n_out()
    tanh_input, tanh_arg_output, v_output = n_in - 1, n_out - 1, 0
    if f.name_in(tanh_input) != "tanh_value" or f.name_out(tanh_arg_output) != "tanh_arg":
        raise CertificationError("expected the split step of codegen.functions.controller_step_split")
    ops = [_OPS[f.instruction_id(k)] for k in range(f.n_instructions())]
    dep: dict[int, bool] = {}               # work slot -> depends on tanh's value
    prop: dict[int, frozenset] = {}         # work slot -> inputs whose non-finiteness reaches it
    pre, post = [], []
    certified: set = set()                  # inputs covered by a certified value
    writes: set[int] = set()
    for k, op in enumerate(ops):
        a, r = list(f.instruction_input(k)), list(f.instruction_output(k))
        args = _args(f, k, op)
        if op == "OUTPUT":
            o, slot = r[0], a[0]
            if dep[slot] and o != v_output:
                raise CertificationError(f"output {f.name_out(o)} depends on tanh; only v may")
            (post if dep[slot] else pre).append(k)
            if o != tanh_arg_output:
                certified |= prop[slot]
            continue
        if r[0] in writes:
            raise CertificationError("work variables are reused: build the split step with live_variables off")
        writes.add(r[0])
        if op == "INPUT":
            dep[r[0]] = a[0] == tanh_input
            prop[r[0]] = frozenset() if a[0] == tanh_input else frozenset({(a[0], a[1])})
        elif op == "CONST":
            dep[r[0]], prop[r[0]] = False, frozenset()
        else:
            dep[r[0]] = any(dep[i] for i in args)
            if op in PROPAGATE_BOTH:
                prop[r[0]] = prop[args[0]] | prop[args[1]]
            elif op in PROPAGATE_FIRST:
                prop[r[0]] = prop[args[0]]
            else:
                prop[r[0]] = frozenset()
        if dep[r[0]]:
            if op != "INPUT" and (op not in MONOTONE_TAIL or sum(dep[i] for i in args) != 1):
                raise CertificationError(f"instruction {k} (OP_{op}) after tanh is not a monotone step "
                                         "(+, -, * with one operand depending on tanh, or negation)")
            post.append(k)
        else:
            pre.append(k)
    # the post instructions read pre values as certified too (v at t = +-1 is in the test): the
    # tail propagates every pre operand it uses, and t = +-1 itself is finite
    for k in post:
        if ops[k] not in ("INPUT", "OUTPUT"):
            for i in _args(f, k, ops[k]):
                if not dep[i]:
                    certified |= prop[i]
    all_inputs = [(i, nz) for i in range(n_in - 1) for nz in range(f.numel_in(i))]
    explicit = tuple(x for x in all_inputs if x not in certified)
    covered = tuple(x for x in all_inputs if x in certified)
    cert = Certificate(f, tuple(pre), tuple(post), tanh_input, tanh_arg_output, v_output, explicit, covered)
    _check_tanh_arg_not_nan(cert, ops)
    return cert


def _check_tanh_arg_not_nan(cert: Certificate, ops: list[str]) -> None:
    """Rule 3: on the fast path, tanh's argument is finite or +-inf, never NaN."""
    f = cert.function
    gain_inputs = {i for i, m in enumerate(STEP_INPUTS) if m in GAINS}
    # backwards: slots whose non-finiteness would reach a certified value are finite on the fast path
    finite: set[int] = set()
    for k in reversed(range(f.n_instructions())):
        op = ops[k]
        a, r = list(f.instruction_input(k)), list(f.instruction_output(k))
        if op == "OUTPUT":
            if r[0] != cert.tanh_arg_output:
                finite.add(a[0])
            continue
        if r[0] not in finite or op in ("INPUT", "CONST"):
            continue
        if op in PROPAGATE_BOTH:
            finite.update(_args(f, k, op)[:2])
        elif op in PROPAGATE_FIRST:
            finite.add(_args(f, k, op)[0])
    # forwards: finite / not NaN / positive (finite and > 0)
    nonnan: set[int] = set()
    positive: set[int] = set()
    tanh_slot = None
    for k in range(f.n_instructions()):
        op = ops[k]
        a, r = list(f.instruction_input(k)), list(f.instruction_output(k))
        if op == "OUTPUT":
            if r[0] == cert.tanh_arg_output:
                tanh_slot = a[0]
            continue
        x = r[0]
        if op == "INPUT":
            if a[0] == cert.tanh_input:
                nonnan.add(x)                       # tanh of a non-NaN argument (checked below)
                finite.add(x)
                continue
            finite.add(x)                           # every input is finite on the fast path
            if a[0] in gain_inputs:
                positive.add(x)
        elif op == "CONST":
            c = f.instruction_constant(k)
            finite.add(x)
            if c > 0:
                positive.add(x)
        else:
            args = _args(f, k, op)
            fin = [i in finite for i in args]
            nn = [i in nonnan or i in finite for i in args]
            if op in ("ADD", "SUB"):
                ok = (fin[0] and nn[1]) or (nn[0] and fin[1])
            elif op == "MUL":
                ok = all(fin) or (nn[0] and args[1] in positive) or (nn[1] and args[0] in positive)
            elif op == "DIV":
                ok = nn[0] and args[1] in positive
            elif op in ("NEG", "FABS", "SQ", "TANH", "EXP", "EXPM1"):
                ok = nn[0]
            else:
                ok = False
            if ok:
                nonnan.add(x)
            if op in ("TANH",) and nn[0]:
                finite.add(x)
    if tanh_slot is None:
        raise CertificationError("the split step has no tanh_arg output")
    if not (tanh_slot in nonnan or tanh_slot in finite):
        raise CertificationError("cannot show that tanh's argument is never NaN on the fast path")


def step_certificate(regressor: str, discretization: str) -> Certificate:
    """The certificate of the step variant (raises CertificationError if there is none)."""
    from .functions import controller_step_split
    return certify(controller_step_split(regressor, discretization))


def describe(cert: Certificate) -> dict:
    """Names for the templates: explicit and covered inputs as C lvalues of the API structs."""
    def name(i: int, nz: int) -> str:
        m = STEP_INPUTS[i]
        return m.name if m.size == 1 else f"{m.name}[{nz}]"
    return {"explicit": [name(*x) for x in cert.explicit], "covered": [name(*x) for x in cert.covered],
            "n_outputs": len(STEP_OUTPUTS)}
