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
   yd_ddot, unused, and eps_v, which reaches only a denominator and tanh). The compile-time
   constants of a variant (b, eps_w, u_max: macros of the generated file) are not run-time inputs;
   check_constants() validates their values at generation.
2. Monotone tail. Cut the step at its one tanh, t = tanh(z): every instruction that depends on t
   and that a result needs must be +, -, *, min or max with exactly one operand depending on t,
   or a negation. Each such rounded operation is monotone in that operand, so v(t) is monotone in
   t, and for t in [-1, 1] it lies between the same instructions evaluated at t = +1 and t = -1
   (exactly, rounding included). If both are finite, so is v(t) -- and tanh of any non-NaN
   argument is in [-1, 1].
3. z is not NaN. On the fast path every input is finite, every gain > 0 and every value whose
   non-finiteness would reach a certified value is finite (rule 1 backwards). A forward pass
   then shows z can be +-inf at most: a product of finite values, or a non-NaN value divided by a
   finite positive gain, is never NaN. With robust = "sampled" the denominator is
   eps_s = eps_v + min(y, eps_w) with y >= 0 or NaN: min(y, eps_w) lies in [0, eps_w]
   (min(NaN, c) = c) and eps_w is a compile-time constant in [0, 2^100], so eps_s is finite and
   >= eps_v > 0.
4. Saturation (saturate = true). The limited command min(max(v, -u_max), u_max) lies between two
   finite constants whatever v is, so it needs no test; but min/max would map a NaN v to -u_max,
   so the contract requires the command before the limit finite: a further result ``v_raw``,
   tested at t = +-1 by rule 2. The anti-windup switch sigma = (|v| <= u_max) is cut out as a
   second held value: the instructions that compute it from t (|.|, <=) feed nothing but sigma,
   whose last operation yields exactly 0 or 1. The estimates depend on sigma only (on no other
   value that depends on t), so they are exactly one of their two evaluations at sigma = 1 and
   sigma = 0, whichever operations they use; the test contains both.

So the test is: min(gains) > 0 and isfinite(sum of the results that depend on neither t nor sigma
(s, and the estimates without saturation), of v (with saturation: v_raw) at t = +-1, of the
estimates at sigma = 1 and 0 (with saturation), and of the uncovered inputs). inf and NaN survive
addition, so the sum is finite only if every term is; finite terms whose sum overflows just take
the ordered slow path, which decides. Passing the test means every check of the contract passes,
and s (and without saturation the estimates) can be committed before tanh is called (nothing
computed before the call has to survive it in a register); with saturation the estimates are
committed once sigma is known. A step whose instruction list breaks a rule raises
CertificationError at generation time; nothing is emitted then.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .layout import GAINS, STEP_INPUTS, STEP_OUTPUTS

_OPS = {getattr(ca, k): k[3:] for k in dir(ca) if k.startswith("OP_")}

PROPAGATE_BOTH = {"ADD", "SUB", "MUL"}          # non-finite operand -> non-finite result, either side
PROPAGATE_FIRST = {"DIV", "NEG", "FABS", "SQRT", "SQ", "TWICE"}   # through the first operand
MONOTONE_TAIL = {"ADD", "SUB", "MUL", "NEG", "FMIN", "FMAX"}   # allowed after tanh (one operand depending on t)
BOOLEAN = {"LT", "LE", "EQ", "NE", "AND", "OR", "NOT"}          # results exactly 0 or 1
BOUND_CAP = 2.0**100     # a "bounded" value lies in [0, BOUND_CAP]: a finite positive + it never overflows
# properties of the compile-time constants (check_constants validates the values)
CONSTANT_KIND = {"input_gain_max": "positive", "eps_w": "bounded", "u_max": "positive"}
HELD = ("tanh_value", "sigma_value")
NOT_CHECKED = ("tanh_arg", "sigma_arg")   # outputs that are arguments of the held values, not results


class CertificationError(ValueError):
    """The step's instruction list does not satisfy the certified fast path's rules."""


@dataclass(frozen=True)
class Certificate:
    """How the generated step accepts a sample before tanh (the module docstring is the proof).

    pre, post: instruction indices of the split Function (codegen.functions.controller_step_split)
    that do not / do depend on tanh's value, each in the original order; post_sigma: those that
    depend on the anti-windup switch sigma (empty without saturation); selector: the post
    instructions no tested output needs (left out of the evaluations at t = +-1); explicit: the
    (input index, nonzero) pairs that the test must contain itself, in layout order; covered: the
    others; checked: the outputs the contract requires finite, each in pre, post or post_sigma;
    tested: those of them the test must show finite (the others are finite by construction: the
    limited v = min(max(v_raw, -u_max), u_max) lies between two finite constants).
    """
    function: ca.Function
    pre: tuple[int, ...]
    post: tuple[int, ...]
    tanh_input: int
    tanh_arg_output: int
    v_output: int
    explicit: tuple[tuple[int, int], ...]
    covered: tuple[tuple[int, int], ...]
    post_sigma: tuple[int, ...] = ()
    selector: frozenset = frozenset()
    sigma_input: int | None = None
    sigma_arg_output: int | None = None
    constants: tuple[int, ...] = ()
    checked: tuple[int, ...] = ()
    tested: tuple[int, ...] = ()

    def outputs_of(self, part: tuple[int, ...], tested: bool = False) -> list[int]:
        """The checked (or only the tested) outputs written by the OUTPUT instructions among ``part``,
        in order of first write."""
        f, out, keep = self.function, [], self.tested if tested else self.checked
        for k in part:
            if _OPS[f.instruction_id(k)] == "OUTPUT":
                o = f.instruction_output(k)[0]
                if o in keep and o not in out:
                    out.append(o)
        return out


UNARY = {"NEG", "FABS", "SQRT", "SQ", "TWICE", "INV", "TANH", "EXP", "EXPM1", "LOG", "SIN", "COS", "TAN",
         "ATAN", "SINH", "COSH", "NOT", "SIGN"}


def _args(f: ca.Function, k: int, op: str) -> list[int]:
    """The work slots instruction k reads (OUTPUT: the slot it writes out; INPUT, CONST: none)."""
    a = list(f.instruction_input(k))
    if op in ("INPUT", "CONST"):
        return []
    return a[:1] if (op == "OUTPUT" or op in UNARY) else a[:2]


def _index(names: list[str], name: str) -> int | None:
    return names.index(name) if name in names else None


def certify(f: ca.Function) -> Certificate:
    """Check rules 1-4 of the module docstring on the split step ``f``; raise CertificationError if any fails."""
    in_names, out_names = f.name_in(), f.name_out()
    tanh_input, tanh_arg_output, v_output = _index(in_names, "tanh_value"), _index(out_names, "tanh_arg"), 0
    if tanh_input is None or tanh_arg_output is None:
        raise CertificationError("expected the split step of codegen.functions.controller_step_split")
    sigma_input, sigma_arg_output = _index(in_names, "sigma_value"), _index(out_names, "sigma_arg")
    if (sigma_input is None) != (sigma_arg_output is None):
        raise CertificationError("sigma_value and sigma_arg come together")
    cuts = {tanh_input: "t", **({sigma_input: "sigma"} if sigma_input is not None else {})}
    constants = tuple(i for i, n in enumerate(in_names) if n in CONSTANT_KIND)
    checked = tuple(o for o, n in enumerate(out_names) if n not in NOT_CHECKED)
    bounded_outputs = _finite_by_construction(f, constants)
    tested = tuple(o for o in checked if o not in bounded_outputs)
    t_outputs_allowed = {o for o, n in enumerate(out_names) if n in ("v", "v_raw")}
    ops = [_OPS[f.instruction_id(k)] for k in range(f.n_instructions())]
    n = f.n_instructions()
    # feeds: work slot -> outputs it reaches (backwards; slots are never reused, see below)
    feeds: dict[int, set] = {}
    for k in reversed(range(n)):
        op, a, r = ops[k], list(f.instruction_input(k)), list(f.instruction_output(k))
        if op == "OUTPUT":
            feeds.setdefault(a[0], set()).add(r[0])
            continue
        for i in _args(f, k, op):
            feeds.setdefault(i, set()).update(feeds.get(r[0], set()))
    dep: dict[int, frozenset] = {}          # work slot -> the held values (t, sigma) it depends on
    prop: dict[int, frozenset] = {}         # work slot -> inputs whose non-finiteness reaches it
    pre, post, post_sigma, selector = [], [], [], set()
    certified: set = set()                  # inputs covered by a checked value
    writes: set[int] = set()
    for k, op in enumerate(ops):
        a, r = list(f.instruction_input(k)), list(f.instruction_output(k))
        args = _args(f, k, op)
        if op == "OUTPUT":
            o, slot = r[0], a[0]
            d = dep[slot]
            if o == tanh_arg_output and d:
                raise CertificationError("tanh's argument depends on a held value")
            if o == sigma_arg_output and "sigma" in d:
                raise CertificationError("sigma_arg depends on sigma")
            if o in checked and "t" in d and o not in t_outputs_allowed:
                raise CertificationError(f"output {out_names[o]} depends on tanh; only v may")
            if o in checked and "sigma" in d and o in t_outputs_allowed:
                raise CertificationError(f"output {out_names[o]} depends on sigma; only the estimates may")
            if "sigma" in d:
                post_sigma.append(k)
            elif "t" in d:
                post.append(k)
            else:
                pre.append(k)
            if o in tested:
                certified |= prop[slot]
            continue
        if r[0] in writes:
            raise CertificationError("work variables are reused: build the split step with live_variables off")
        writes.add(r[0])
        if op == "INPUT":
            dep[r[0]] = frozenset({cuts[a[0]]}) if a[0] in cuts else frozenset()
            prop[r[0]] = frozenset() if (a[0] in cuts or a[0] in constants) else frozenset({(a[0], a[1])})
        elif op == "CONST":
            dep[r[0]], prop[r[0]] = frozenset(), frozenset()
        else:
            dep[r[0]] = frozenset().union(*(dep[i] for i in args))
            if op in PROPAGATE_BOTH:
                prop[r[0]] = prop[args[0]] | prop[args[1]]
            elif op in PROPAGATE_FIRST:
                prop[r[0]] = prop[args[0]]
            else:
                prop[r[0]] = frozenset()
        d = dep[r[0]]
        if len(d) > 1:
            raise CertificationError(f"instruction {k} (OP_{op}) depends on both tanh and sigma")
        if "t" in d:
            reach = feeds.get(r[0], set())
            if not reach & set(tested):
                selector.add(k)
            only_sigma = sigma_arg_output is not None and reach <= {sigma_arg_output}
            if not only_sigma and op != "INPUT" and (op not in MONOTONE_TAIL or sum(bool(dep[i]) for i in args) != 1):
                raise CertificationError(f"instruction {k} (OP_{op}) after tanh is not a monotone step "
                                         "(+, -, *, min, max with one operand depending on tanh, or negation)")
            post.append(k)
        elif "sigma" in d:
            post_sigma.append(k)
        else:
            pre.append(k)
    if sigma_arg_output is not None:
        _check_boolean(f, ops, sigma_arg_output)
    runtime = [i for i in range(f.n_in()) if i not in cuts and i not in constants]
    all_inputs = [(i, nz) for i in runtime for nz in range(f.numel_in(i))]
    explicit = tuple(x for x in all_inputs if x not in certified)
    covered = tuple(x for x in all_inputs if x in certified)
    cert = Certificate(f, tuple(pre), tuple(post), tanh_input, tanh_arg_output, v_output, explicit, covered,
                       tuple(post_sigma), frozenset(selector), sigma_input, sigma_arg_output, constants, checked,
                       tested)
    _check_tanh_arg_not_nan(cert, ops)
    return cert


def _finite_by_construction(f: ca.Function, constants: tuple[int, ...]) -> set[int]:
    """Outputs that are finite whatever the inputs: min/max chains that clamp to finite constants.

    lo (hi): never NaN and never -inf (+inf). Constants have both; -x swaps them; max(a, b) has lo if
    a or b has (max(NaN, c) = c, max(x, c) >= c) and hi if both have; min likewise with lo/hi swapped.
    """
    ops = [_OPS[f.instruction_id(k)] for k in range(f.n_instructions())]
    lo: set[int] = set()
    hi: set[int] = set()
    out: set[int] = set()
    for k, op in enumerate(ops):
        a, r = list(f.instruction_input(k)), list(f.instruction_output(k))
        if op == "OUTPUT":
            if a[0] in lo and a[0] in hi:
                out.add(r[0])
            continue
        x = r[0]
        if (op == "INPUT" and a[0] in constants) or (op == "CONST" and abs(f.instruction_constant(k)) < float("inf")):
            lo.add(x)
            hi.add(x)
        elif op == "NEG":
            if a[0] in lo:
                hi.add(x)
            if a[0] in hi:
                lo.add(x)
        elif op in ("FMIN", "FMAX"):
            one, both = (hi, lo) if op == "FMIN" else (lo, hi)
            if a[0] in one or a[1] in one:
                one.add(x)
            if a[0] in both and a[1] in both:
                both.add(x)
    return out


def _check_boolean(f: ca.Function, ops: list[str], o: int) -> None:
    """Rule 4: the value written to output o is exactly 0 or 1 (a comparison, or c ? 1 : 0)."""
    producer: dict[int, int] = {}
    slot = None
    for k, op in enumerate(ops):
        if op == "OUTPUT":
            if f.instruction_output(k)[0] == o:
                slot = f.instruction_input(k)[0]
            continue
        producer[f.instruction_output(k)[0]] = k
    k = producer.get(slot)
    if k is not None and ops[k] in BOOLEAN:
        return
    if k is not None and ops[k] == "IF_ELSE_ZERO":
        c = producer.get(f.instruction_input(k)[1])
        if c is not None and ops[c] == "CONST" and f.instruction_constant(c) in (0.0, 1.0):
            return
    raise CertificationError("sigma_arg is not a 0/1 value (a comparison, or a condition selecting 1 or 0)")


def check_constants(values: dict[str, float]) -> None:
    """The compile-time constants satisfy the properties the proof assumes (CONSTANT_KIND), in both
    precisions: b and u_max finite and > 0, eps_w in [0, BOUND_CAP]."""
    import numpy as np
    for name, x in values.items():
        kind = CONSTANT_KIND[name]
        x32 = float(np.float32(x))
        ok = np.isfinite(x) and np.isfinite(x32) and (
            (x > 0 and x32 > 0) if kind == "positive" else (0 <= x <= BOUND_CAP))
        if not ok:
            need = "finite and > 0 in both precisions" if kind == "positive" else f"in [0, {BOUND_CAP:g}]"
            raise CertificationError(f"compile-time constant {name} = {x!r} must be {need}")


def _check_tanh_arg_not_nan(cert: Certificate, ops: list[str]) -> None:
    """Rule 3: on the fast path, tanh's argument is finite or +-inf, never NaN."""
    f = cert.function
    names = f.name_in()
    gain_inputs = {i for i, m in enumerate(STEP_INPUTS) if m in GAINS and i < f.n_in() and names[i] == m.name}
    # backwards: slots whose non-finiteness would reach a checked value are finite on the fast path
    finite: set[int] = set()
    for k in reversed(range(f.n_instructions())):
        op = ops[k]
        a, r = list(f.instruction_input(k)), list(f.instruction_output(k))
        if op == "OUTPUT":
            if r[0] in cert.tested:
                finite.add(a[0])
            continue
        if r[0] not in finite or op in ("INPUT", "CONST"):
            continue
        if op in PROPAGATE_BOTH:
            finite.update(_args(f, k, op)[:2])
        elif op in PROPAGATE_FIRST:
            finite.add(_args(f, k, op)[0])
    # forwards: not NaN; positive (finite and > 0); nnn (>= 0 or NaN); bounded (finite, in [0, BOUND_CAP])
    nonnan: set[int] = set()
    positive: set[int] = set()
    nnn: set[int] = set()
    bounded: set[int] = set()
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
            finite.add(x)                           # every input is finite on the fast path
            if a[0] == cert.tanh_input:
                nonnan.add(x)                       # tanh of a non-NaN argument (checked below)
            elif a[0] == cert.sigma_input:
                nnn.add(x)                          # exactly 0 or 1
                bounded.add(x)
            elif a[0] in gain_inputs:
                positive.add(x)
                nnn.add(x)
            elif a[0] in cert.constants:
                kind = CONSTANT_KIND[names[a[0]]]
                (positive if kind == "positive" else bounded).add(x)
                nnn.add(x)
        elif op == "CONST":
            c = f.instruction_constant(k)
            finite.add(x)
            if c > 0:
                positive.add(x)
            if c >= 0:
                nnn.add(x)
            if 0 <= c <= BOUND_CAP:
                bounded.add(x)
        else:
            args = _args(f, k, op)
            fin = [i in finite for i in args]
            nn = [i in nonnan or i in finite for i in args]
            nonneg = [i in nnn or i in positive or i in bounded for i in args]
            if op in ("ADD", "SUB"):
                ok = (fin[0] and nn[1]) or (nn[0] and fin[1])
                if op == "ADD" and ((args[0] in positive and args[1] in bounded)
                                    or (args[1] in positive and args[0] in bounded)):
                    positive.add(x)
                if op == "ADD" and all(nonneg):
                    nnn.add(x)
            elif op == "MUL":
                ok = all(fin) or (nn[0] and args[1] in positive) or (nn[1] and args[0] in positive)
                if all(nonneg):
                    nnn.add(x)
            elif op == "DIV":
                ok = nn[0] and args[1] in positive
                if all(nonneg):
                    nnn.add(x)
            elif op in ("NEG", "FABS", "SQ", "TWICE", "TANH", "EXP", "EXPM1"):
                ok = nn[0]
                if op in ("FABS", "SQ", "EXP") or (op == "TWICE" and nonneg[0]):
                    nnn.add(x)
            elif op == "SQRT":
                ok = False
                nnn.add(x)
            elif op in ("FMIN", "FMAX"):
                ok = nn[0] or nn[1]                 # fmin(NaN, y) = y
                if all(fin):
                    finite.add(x)
                if op == "FMIN" and ((args[0] in bounded and nonneg[1]) or (args[1] in bounded and nonneg[0])):
                    bounded.add(x)
                if all(nonneg) or (op == "FMAX" and any(nonneg)):
                    nnn.add(x)
            elif op in BOOLEAN:
                ok = True
                finite.add(x)
                nnn.add(x)
                bounded.add(x)
            elif op == "IF_ELSE_ZERO":
                ok = nn[1]
                if fin[1]:
                    finite.add(x)
            else:
                ok = False
            if ok:
                nonnan.add(x)
            if op in ("TANH",) and nn[0]:
                finite.add(x)
        if x in positive or x in bounded:
            finite.add(x)
    if tanh_slot is None:
        raise CertificationError("the split step has no tanh_arg output")
    if not (tanh_slot in nonnan or tanh_slot in finite):
        raise CertificationError("cannot show that tanh's argument is never NaN on the fast path")


def step_certificate(regressor: str, discretization: str, robust: str = "paper", saturate: bool = False) -> Certificate:
    """The certificate of the step variant (raises CertificationError if there is none)."""
    from .functions import controller_step_split
    return certify(controller_step_split(regressor, discretization, robust, saturate))


def describe(cert: Certificate) -> dict:
    """Names for the templates: explicit and covered inputs as C lvalues of the API structs."""
    def name(i: int, nz: int) -> str:
        m = STEP_INPUTS[i]
        return m.name if m.size == 1 else f"{m.name}[{nz}]"
    return {"explicit": [name(*x) for x in cert.explicit], "covered": [name(*x) for x in cert.covered],
            "n_outputs": len(STEP_OUTPUTS)}
