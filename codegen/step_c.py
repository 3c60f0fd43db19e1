"""The generated step's C in parts: what pam_ftc_set_gains precomputes once, and what pam_ftc_step
prints once per sample (CMSIS-DSP's split of arm_pid_init_f32 / arm_pid_f32).

The certified split step (codegen/certify.py) is one CasADi instruction list. An instruction whose
operands are all gains, compile-time macros or literals is *static*: its value changes only when the
gains do. The static values that a per-sample instruction reads are the *coefficients* k[] of the
state (gamma1*ts, 1 - gamma1*ts*h1, lambda_s, ...); pam_ftc_set_gains computes them with the very same
instructions, and pam_ftc_step loads them, so every result has today's bits. Literals and macros stay
inline. The rest is printed once, as declarations first (C99 without -Wdeclaration-after-statement
warnings) and the commits after the test:

- pre: the per-sample instructions that need neither tanh nor sigma;
- bounds: v (with saturation v_raw) at tanh = +1 and -1; sigma_bounds: with saturation, the estimates
  at sigma = 1 and 0;
- terms: what the fast test sums (certify.py's proof) plus tanh's argument, so that a NaN argument
  (only possible with coefficients that set_gains never wrote) takes the slow path;
- tail: tanh and what follows it, one static function called once (the fast path and the slow path,
  which decides a sample whose sum overflowed from v itself, share the call);
- commits: out->v, out->s and the estimates, after the test.
"""
from __future__ import annotations

from dataclasses import dataclass

from .certify import Certificate
from .cprint import INPUT_PREFIX, Precision, lvalues, op_name, print_instruction, reads
from .layout import GAINS, MACROS, STATE, STEP_INPUTS


@dataclass(frozen=True)
class StepC:
    coefficients: list[str]      # k[j]'s expression in the gains' names, j = 0, 1, ...
    set_gains: list[str]         # declarations computing every coefficient from g->
    k_stores: list[str]          # st->k[j] = w...;
    pre: list[str]
    bounds: list[str]
    sigma_bounds: list[str]
    terms: list[str]
    slow_values: list[str]       # what the slow path gets in r[] (r[j] = slow_values[j])
    pre_check: str               # slow path, before tanh: the results before tanh, the explicit inputs and
                                 # tanh's dividend finite, tanh's argument not NaN (in terms of r[])
    tail_params: list[str]       # pam_ftc_tail's parameters: tanh's argument, then the values it reads
    tail_args: list[str]         # the same in the slow path (r[])
    tail: list[str]              # its body: tanh and what follows, into tail[]
    tail_names: list[str]        # what tail[j] holds: v (and v_raw, sigma)
    tail_check: str              # slow path, after tanh: v (v_raw and the chosen estimates) finite
    fast_early: list[str]        # fast path: stores before tanh is called (s, and the estimates unless
    fast_late: list[str]         # saturated), and after it (v, the estimates chosen by sigma)
    slow_commits: list[str]      # the slow path's stores of an accepted sample (from r[] and tail[])
    numerator: str | None        # tanh's dividend s*G_hat^T w: in the test, so its overflow is ERR_RANGE
    n_pre: int                   # per-sample instructions before tanh (literal loads included)
    n_static: int                # instructions moved into pam_ftc_set_gains


def _inputs(cert: Certificate) -> list[list[str | None]]:
    """C expression of each input of the split step: the API structs, the macros, None for held values."""
    f = cert.function
    extra = [[MACROS[f.name_in(i)]] if f.name_in(i) in MACROS else [None] for i in range(len(STEP_INPUTS), f.n_in())]
    return lvalues(STEP_INPUTS, INPUT_PREFIX) + extra


def static_slots(cert: Certificate) -> tuple[set[int], dict[int, int]]:
    """Work slots computed from gains, macros and literals only; and each slot's producing instruction."""
    f = cert.function
    gain_inputs = {i for i, m in enumerate(STEP_INPUTS) if m in GAINS}
    static, producer = set(), {}
    for k in range(f.n_instructions()):
        op = op_name(f, k)
        if op == "OUTPUT":
            continue
        slot = f.instruction_output(k)[0]
        producer[slot] = k
        if op == "INPUT":
            is_static = f.instruction_input(k)[0] in gain_inputs or f.instruction_input(k)[0] in cert.constants
        else:
            is_static = op == "CONST" or all(i in static for i in reads(f, k))
        if is_static:
            static.add(slot)
    return static, producer


def _describe(cert: Certificate, producer: dict[int, int], slot: int) -> str:
    """A coefficient as an expression of the gains (for the header), e.g. '1 - gamma1*ts*h1'."""
    f = cert.function
    k = producer[slot]
    op = op_name(f, k)
    if op == "INPUT":
        name = f.name_in(f.instruction_input(k)[0])
        return MACROS.get(name, name)
    if op == "CONST":
        return format(f.instruction_constant(k), "g")
    args = [_describe(cert, producer, i) for i in reads(f, k)]
    wrap = [f"({a})" if (" " in a or (op == "DIV" and j == 1 and any(c in a for c in "*/"))) else a
            for j, a in enumerate(args)]
    forms = {"ADD": "{0} + {1}", "SUB": "{0} - {1}", "MUL": "{0}*{1}", "DIV": "{0}/{1}", "NEG": "-{0}",
             "SQ": "{0}^2", "TWICE": "2*{0}"}
    return forms[op].format(*wrap) if op in forms else f"{op.lower()}({', '.join(args)})"


def step_c(cert: Certificate, prec: Precision) -> StepC:
    """The step's C in the parts of the module docstring."""
    f = cert.function
    n = f.n_instructions()
    ops = [op_name(f, k) for k in range(n)]
    inputs = _inputs(cert)
    decl = "const pam_ftc_real "
    static, producer = static_slots(cert)
    boundary = set()
    for k in range(n):
        if ops[k] == "OUTPUT" or f.instruction_output(k)[0] not in static:
            boundary.update(i for i in reads(f, k) if i in static)
    gain_free = set()          # static slots of literals and macros alone: folded by the C compiler
    for k in range(n):
        if ops[k] != "OUTPUT" and f.instruction_output(k)[0] in static:
            slot = f.instruction_output(k)[0]
            if ops[k] == "CONST" or (ops[k] == "INPUT" and f.instruction_input(k)[0] in cert.constants) \
                    or (ops[k] not in ("INPUT", "CONST") and all(i in gain_free for i in reads(f, k))):
                gain_free.add(slot)
    inline = boundary & gain_free
    for k in reversed(range(n)):
        if ops[k] != "OUTPUT" and f.instruction_output(k)[0] in inline:
            inline.update(reads(f, k))
    coeff = sorted(boundary - inline, key=producer.__getitem__)
    index = {s: j for j, s in enumerate(coeff)}
    need = set(coeff)
    for k in reversed(range(n)):
        if ops[k] != "OUTPUT" and f.instruction_output(k)[0] in need:
            need.update(reads(f, k))
    wname = lambda i: f"w{i}"  # noqa: E731
    set_gains = [print_instruction(f, k, prec, wname, inputs, None, decl)[0]
                 for k in range(n) if ops[k] != "OUTPUT" and f.instruction_output(k)[0] in need]

    pre, pre_out = [], {}
    for k in cert.pre:
        a, r = f.instruction_input(k), f.instruction_output(k)
        if ops[k] == "OUTPUT":
            pre_out[(r[0], r[1])] = f"w{a[0]}"
        elif r[0] in index:
            pre.append(f"{decl}w{r[0]} = st->k[{index[r[0]]}];")
        elif r[0] not in static or r[0] in inline:
            pre.append(print_instruction(f, k, prec, wname, inputs, None, decl)[0])

    def evaluate(ks, suffix: str, held: int, value: str, keep) -> tuple[list[str], dict]:
        slots = {f.instruction_output(k)[0] for k in ks if ops[k] != "OUTPUT"}
        name = lambda i: f"w{i}{suffix}" if i in slots else f"w{i}"  # noqa: E731
        ins = [[value] if i == held else x for i, x in enumerate(inputs)]
        lines, outs = [], {}
        for k in ks:
            a, r = f.instruction_input(k), f.instruction_output(k)
            if ops[k] == "OUTPUT":
                if keep(r[0]):
                    outs[(r[0], r[1])] = name(a[0])
            else:
                lines.append(print_instruction(f, k, prec, name, ins, None, decl)[0])
        return lines, outs

    tested = lambda o: o in cert.tested  # noqa: E731
    tanh_arg = pre_out[(cert.tanh_arg_output, 0)]
    numerator = _numerator(f, producer, int(tanh_arg[1:]))
    bounds_ks = [k for k in cert.post if k not in cert.selector]
    hi, hi_out = evaluate(bounds_ks, "_hi", cert.tanh_input, prec.literal(1.0), tested)
    lo, lo_out = evaluate(bounds_ks, "_lo", cert.tanh_input, prec.literal(-1.0), tested)
    outs = {f.name_out(o): o for o in range(f.n_out())}
    tail_names = ["v", "v_raw", "sigma_arg"] if cert.sigma_input is not None else ["v"]
    post, post_out = evaluate(cert.post, "", cert.tanh_input, f"{prec.tanh}({tanh_arg})",
                              lambda o: f.name_out(o) in tail_names)
    written = {f.instruction_output(k)[0] for k in cert.post if ops[k] != "OUTPUT"}
    params = [tanh_arg]
    for k in cert.post:
        params += [f"w{i}" for i in reads(f, k) if i not in written and f"w{i}" not in params]
    tail = {name: f"tail[PAM_FTC_TAIL_{name.upper()}]" for name in tail_names}
    post += [f"{tail[name]} = {post_out[(outs[name], 0)]};" for name in tail_names]
    sigma_bounds, on_out, off_out = [], {}, {}
    if cert.sigma_input is not None:
        on, on_out = evaluate(cert.post_sigma, "_on", cert.sigma_input, prec.literal(1.0), tested)
        off, off_out = evaluate(cert.post_sigma, "_off", cert.sigma_input, prec.literal(0.0), tested)
        sigma_bounds = on + off

    def ordered(d: dict) -> list[str]:
        return [d[key] for key in sorted(d)]
    explicit = [inputs[i][nz] for i, nz in cert.explicit if STEP_INPUTS[i] not in GAINS]
    results = [v for (o, nz), v in sorted(pre_out.items()) if o in cert.tested]
    guard = [numerator] if numerator else []
    terms = results + ordered(hi_out) + ordered(lo_out) + ordered(on_out) + ordered(off_out) + explicit + guard \
        + [tanh_arg]
    # the slow path gets every value it needs in one array r[] (nothing recomputed, nothing printed twice)
    slow = list(dict.fromkeys(results + ordered(on_out) + ordered(off_out) + guard + params))
    r = {name: f"r[{j}]" for j, name in enumerate(slow)}
    sub = lambda name: r.get(name, name)  # noqa: E731
    finite = lambda xs: " && ".join(f"isfinite({x})" for x in xs)  # noqa: E731
    zero = prec.literal(0.0)
    if cert.sigma_input is None:
        tail_check = f"isfinite({tail['v']}) != 0"
    else:
        tail_check = (f"isfinite({tail['v_raw']}) && (({tail['sigma_arg']} > {zero}) ? "
                      f"({finite([sub(x) for x in ordered(on_out)])}) : ({finite([sub(x) for x in ordered(off_out)])}))")

    def commits(val) -> tuple[list[str], list[str]]:
        """Stores of one accepted sample: (before tanh, after it); val maps a value's name to its C."""
        early, late = [f"out->s = {val(pre_out[(outs['s'], 0)])};"], [f"out->v = {tail['v']};"]
        for m in STATE:
            o = outs[m.name + "_next"]
            for i in range(m.size):
                target = f"st->{m.name}[{i}]"
                if cert.sigma_input is None:
                    early.append(f"{target} = {val(pre_out[(o, i)])};")
                else:
                    late.append(f"{target} = ({tail['sigma_arg']} > {zero}) ? {val(on_out[(o, i)])} : "
                                f"{val(off_out[(o, i)])};")
        return early, late
    fast_early, fast_late = commits(lambda x: x)
    slow_early, slow_late = commits(sub)
    return StepC(coefficients=[_describe(cert, producer, s) for s in coeff], set_gains=set_gains,
                 k_stores=[f"st->k[{j}] = w{s};" for j, s in enumerate(coeff)], pre=pre, bounds=hi + lo,
                 sigma_bounds=sigma_bounds, terms=terms, slow_values=slow,
                 pre_check=" && ".join([f"isfinite({sub(x)})" for x in results + explicit + guard]
                                       + [f"!isnan({sub(tanh_arg)})"]),
                 tail_params=params, tail_args=[sub(x) for x in params], tail=post, tail_names=tail_names,
                 tail_check=tail_check, fast_early=fast_early, fast_late=fast_late, slow_commits=slow_early + slow_late,
                 numerator=numerator, n_pre=len(pre), n_static=len(set_gains))


def _numerator(f, producer: dict[int, int], slot: int) -> str | None:
    """The dividend of the division that yields tanh's argument (s*G_hat^T w), or None."""
    k = producer.get(slot)
    if k is None or op_name(f, k) != "DIV":
        return None
    return f"w{reads(f, k)[0]}"
