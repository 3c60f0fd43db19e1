"""The gain from x2 measurement noise to v near s = 0 (derivation.noise), for the file's robust term."""
from __future__ import annotations

import sympy as sp

from .checks import Check, Context, check, tex
from .noise import noise_gain_at_s0, noise_numbers

EQ = "Sampled loop"


@check
def sampled_noise_gain(ctx: Context):
    """dv/dx2 at s = 0 for both widths (derived); whether the file's term keeps it within 1/(2 ts b) + ..."""
    p = ctx.params
    reg, robust = p.controller.regressor, p.controller.robust
    # sp.simplify of the difference directly: is_zero's expand first multiplies out tanh's argument (10 s)
    same = all(sp.simplify(d - n) == 0 for d, n in (noise_gain_at_s0(reg, r) for r in ("paper", "sampled")))
    nn = noise_numbers(p, ctx.values)
    mine = nn.sampled_bound if robust == "sampled" else nn.paper_at_cap
    ok = same and mine <= nn.sampled_bound * (1 + 1e-12)
    derived, noted = noise_gain_at_s0(reg, robust)
    yield Check(EQ, f"(toolkit) this file's robust term (robust = \"{robust}\") keeps the gain from x2 measurement noise "
                "to v at s = 0 within gamma0 + |p_hat_1| + 1/(2 ts b) for every |G_hat^T w| <= g_cap",
                "verified" if ok else "erratum",
                "dv/dx2 at s = 0 is -(gamma0 + p_hat_1 + (G_hat^T w)^2/width) for both widths (SymPy, from (18)-(20) "
                f"with x2 = x2d - lambda_s e1: {'difference 0' if same else 'differs'}); (G_hat^T w)^2/eps_s < 1/(2 ts b) "
                f"below the cap. This file (p_hat_1 at p1 = {nn.p1:.6g} V s/rad): along the reference G^T w = "
                f"{nn.g_reference:.6g} V gives {nn.paper:.6g} V s/rad with eps_v and {nn.sampled:.6g} V s/rad with eps_s; the "
                f"bound is {nn.sampled_bound:.6g} V s/rad; with eps_v the gain reaches {nn.paper_at_cap:.6g} V s/rad at "
                f"g_cap = {nn.g_cap:.6g} V (figure noise_gain.png beside the report)",
                r"|\partial v/\partial x_2|_{s=0} \leq \gamma_0 + |\hat p_1| + 1/(2t_sb)",
                r"\partial v/\partial x_2|_{s=0} = " + tex(noted),
                corrected="" if ok else r"\text{robust = sampled: } (\hat{\mathcal{G}}^Tw)^2/\varepsilon_s < 1/(2t_sb)",
                remedy=None if ok else {"controller": {"robust": "sampled"}})
