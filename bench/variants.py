"""The variants of the step (generated, hand-written, CasADi as emitted, SymPy cse) and the peers' C."""
from __future__ import annotations

import contextlib
import dataclasses
import os
from pathlib import Path

from .base import BENCH, GAIN_NAMES, RECORD_NAMES, ROOT, Trees, law, law_label


@dataclasses.dataclass(frozen=True)
class Variant:
    name: str
    kind: str                 # api | casadi | sympy (the harness's calling convention)
    precision: str            # double | single
    validates: bool           # implements the contract's validation and isfinite check
    entry: str                # the function callgrind counts (inclusive of its callees)
    sources: tuple            # C files compiled (each its own translation unit)
    include: tuple            # -I folders
    defines: tuple = ()
    match: str = "baseline_double"   # the baseline doing the same job (same precision and checks)
    description: str = ""
    tanh: str = "libm tanh"
    fixed_law: bool = False   # hand-written for BASELINE_LAW only, whatever the params file's law
    set_gains: str = "pam_ftc_set_gains"   # api kind: the call that sets the gains, once, untimed


# Dropped with the set-gains API: the "gen_*_core" variants, which called the
# generated file's static pam_ftc_core (its numeric core without any check). The generated step now
# prints its tanh-free block once, inside pam_ftc_step, and has no separate core to call; what a
# sample validates is down to one ready test and one isfinite of a sum, so "the generated arithmetic
# without checks" would be a copy of the step written by bench, not the generated code.
# baseline_*_noval (the hand-written arithmetic alone) remains the no-checks floor.
DROPPED = {"gen_double_core": "the generated file no longer has a separate numeric core (pam_ftc_core)",
           "gen_single_core": "the generated file no longer has a separate numeric core (pam_ftc_core)"}


def variants(work: Path, trees: Trees) -> list[Variant]:
    """Every variant of the step, in table order. CasADi's and SymPy's C are emitted into ``work``."""
    bl = BENCH / "baseline" / "baseline.c"
    GEN_DOUBLE, GEN_SINGLE = trees.double, trees.single   # noqa: N806 (the params file's trees)
    dbl, sgl = os.path.relpath(GEN_DOUBLE, ROOT), os.path.relpath(GEN_SINGLE, ROOT)
    base = {"fixed_law": True, "set_gains": "bl_set_gains"}
    return [
        Variant("gen_double", "api", "double", True, "pam_ftc_step", (GEN_DOUBLE / "pam_ftc.c",), (GEN_DOUBLE,),
                match="baseline_double", description=f"{dbl} pam_ftc_step (the product)"),
        Variant("baseline_double", "api", "double", True, "bl_step", (bl,), (GEN_DOUBLE,),
                match="baseline_double", description="hand-written, full contract (bench/baseline/baseline.c)",
                **base),
        Variant("baseline_double_noval", "api", "double", False, "bl_step_noval", (bl,), (GEN_DOUBLE,),
                match="baseline_double_noval", description="hand-written, arithmetic only, no checks", **base),
        Variant("casadi_emitted", "casadi", "double", False, "pam_ftc_step", (work / "casadi" / "casadi_step.c",),
                (work / "casadi",), match="baseline_double_noval",
                description="CasADi f.generate() as emitted, pam_ftc_step(arg,res,iw,w,mem)"),
        Variant("sympy_cse", "sympy", "double", False, "sympy_step", (work / "sympy" / "sympy_step.c",), (),
                match="baseline_double_noval", description="sympy.cse + sympy.ccode of the step"),
        Variant("gen_single", "api", "single", True, "pam_ftc_step", (GEN_SINGLE / "pam_ftc.c",), (GEN_SINGLE,),
                match="baseline_single", description=f"{sgl} pam_ftc_step (the product)",
                tanh="pam_ftc_tanhf (portable)"),
        Variant("baseline_single", "api", "single", True, "bl_step", (bl,), (GEN_SINGLE,), ("BL_SINGLE",),
                match="baseline_single", description="hand-written float, full contract, portable tanhf",
                tanh="bl_tanhf: pam_ftc_tanhf's algorithm and constants", **base),
        Variant("baseline_single_noval", "api", "single", False, "bl_step_noval", (bl,), (GEN_SINGLE,),
                ("BL_SINGLE",), match="baseline_single_noval",
                description="hand-written float, no checks, portable tanhf",
                tanh="bl_tanhf: pam_ftc_tanhf's algorithm and constants", **base),
        Variant("baseline_single_libm", "api", "single", True, "bl_step", (bl,), (GEN_SINGLE,),
                ("BL_SINGLE", "BL_LIBM_TANHF"), match="baseline_single",
                description="hand-written float, full contract, glibc tanhf", tanh="glibc tanhf", **base),
    ]


def null_variant(trees: Trees) -> Variant:
    return Variant("harness_null", "api", "double", False, "bench_null_step", (BENCH / "null_step.c",),
                   (trees.double,), description="empty step: the harness's own cost per call",
                   set_gains="bench_null_set_gains")


def peer_constants(params) -> dict[str, float]:
    """The compile-time constants of the params file's step (codegen.layout.step_constants order:
    input_gain_max = b, eps_w for robust 'sampled'; u_max with saturation), as the generator
    computes them (codegen.functions.constant_values): what the peers bind, like the generated C's
    macros PAM_FTC_INPUT_GAIN_MAX, PAM_FTC_EPS_W, PAM_FTC_V_MAX."""
    from codegen.functions import constant_values
    from codegen.layout import step_constants
    _, _, robust, saturate = law(params)
    return dict(zip([m.name for m in step_constants(robust, saturate)], constant_values(params, robust, saturate)))


def emit_casadi(folder: Path, params) -> dict:
    """f.generate('casadi_step.c', {'with_header': True}) of codegen's step Function for the params
    file's law (regressor, discretization, robust, saturate), into ``folder``. The variant's constant
    inputs are bound to the file's values (SX evaluation: folded into the expression graph), so the
    emitted pam_ftc_step has the contract's 15 inputs like every other variant."""
    import casadi as ca
    from codegen.functions import controller_step
    lw, consts = law(params), peer_constants(params)
    f = controller_step(*lw)
    n = f.n_in() - len(consts)
    if consts:
        sx = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(n)]
        outs = f.call([*sx, *(ca.SX(v) for v in consts.values())])
        f = ca.Function(f.name(), sx, ca.cse(outs), [f.name_in(i) for i in range(n)],
                        [f.name_out(i) for i in range(f.n_out())])
    folder.mkdir(parents=True, exist_ok=True)
    with contextlib.chdir(folder):
        f.generate("casadi_step.c", {"with_header": True})
    return {"function": f.name(), "n_instructions": int(f.n_instructions()), "law": law_label(lw),
            "constants_bound": consts,
            "signature": str(f).split(":", 1)[1].strip() if ":" in str(f) else str(f),
            "files": ["casadi_step.c", "casadi_step.h"]}


def emit_sympy(folder: Path, params) -> dict:
    """A C function from sympy.cse of the step's SymPy expressions (derivation.control_law.controller_step
    of the params file's law; v is the command as sent, limited with saturation), printed with
    sympy.ccode; the variant's constants are const doubles of the file's values (repr: exact)."""
    import sympy as sp
    from sympy.printing.c import C99CodePrinter
    from derivation import symbols as S
    from derivation.control_law import TS, controller_step as sym_step
    lw, consts = law(params), peer_constants(params)
    regressor, discretization, robust, saturate = lw
    st = sym_step(*lw)
    exprs = [st.v, st.law.s, *st.p_hat_next, *st.g_hat_next]
    order = [S.x1, S.x2, S.x1d, S.x2d, S.x2d_dot, *S.p_hat, *S.g_hat, S.lambda_s, S.gamma0, S.gamma1,
             S.gamma2, S.h1, S.h2, S.eps_v, TS]
    const_sym = {"input_gain_max": S.input_gain_max, "eps_w": S.eps_w, "u_max": S.u_max}
    cname = dict(zip(order, [*RECORD_NAMES, *GAIN_NAMES]))
    cname.update({const_sym[k]: k for k in consts})
    free = set().union(*(e.free_symbols for e in exprs))
    assert free <= set(cname), free - set(cname)

    class Printer(C99CodePrinter):
        def _print_Symbol(self, expr):
            return cname.get(expr) or super()._print_Symbol(expr)

    pr = Printer()
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols("t"))
    lines = ["/* sympy_step.c -- emitted by python -m bench: sympy.cse + sympy.ccode of",
             f" * derivation.control_law.controller_step({regressor!r}, {discretization!r}, {robust!r}, "
             f"{saturate!r}): v, s, p_hat_next, g_hat_next. */",
             "#include <math.h>", "",
             "void sympy_step(const double *z, double *r)", "{"]
    for name, value in consts.items():
        lines.append(f"    const double {name} = {float(value)!r};   /* the params file's, bound */")
    for i, sym in enumerate(order):
        if sym in free:
            lines.append(f"    const double {cname[sym]} = z[{i}];")
    for sym, e in repl:
        lines.append(f"    const double {sym} = {pr.doprint(e)};")
    for i, e in enumerate(red):
        lines.append(f"    r[{i}] = {pr.doprint(e)};")
    lines.append("}")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sympy_step.c").write_text("\n".join(lines) + "\n")
    return {"cse_temporaries": len(repl), "sympy": sp.__version__, "file": "sympy_step.c", "law": law_label(lw),
            "constants_bound": consts}
