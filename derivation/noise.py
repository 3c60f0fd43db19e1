"""Measurement noise on x2: its gain into the command v near s = 0, for both widths of the robust term (20).

Differentiating the law (18)-(20) (control_law, and controller_step's robust = "sampled") in x2 and
putting s = 0 (x2 = x2d - lambda_s e1) gives, derived below,

    dv/dx2 = -(gamma0 + p_hat_1 + (G_hat^T w)^2/width)    [V s/rad],

width = eps_v (the paper's term) or eps_s = eps_v + min(2 ts b (G_hat^T w)^2, eps_w): the terms of
tanh(s G_hat^T w/width) and of the width's own dependence on x2 carry a factor s and vanish. With
eps_s, (G_hat^T w)^2/eps_s < 1/(2 ts b) while the widening is below its cap, so the gain stays below
gamma0 + |p_hat_1| + 1/(2 ts b); with eps_v it grows like (G_hat^T w)^2/eps_v. The file's numbers take
p_hat_1 at its true value p1 = lambda_s/eta and G_hat^T w with the true G along the reference.
"""
from __future__ import annotations

import io
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

from . import symbols as S
from .control_law import TS, control_law, controller_step, eps_sampled
from .params import Params
from .scenario import ScenarioValues, section5_signals

FIGURE = "noise_gain"


@lru_cache(maxsize=8)
def noise_gain_at_s0(regressor: str, robust: str) -> tuple[sp.Expr, sp.Expr]:
    """(derived, noted): dv/dx2 of the law at s = 0, and -(gamma0 + p_hat_1 + g^2/width) with g = G_hat^T w
    there, width eps_v ('paper') or eps_s ('sampled')."""
    law = control_law(regressor) if robust == "paper" else controller_step(regressor, "euler", "sampled").law
    at = {S.x2: S.x2d - S.lambda_s * (S.x1 - S.x1d)}               # s = 0
    derived = sp.diff(law.v, S.x2).subs(at)
    g = law.g_w.subs(at)
    width = S.eps_v if robust == "paper" else eps_sampled(g, TS)
    return derived, -(S.gamma0 + S.p_hat[0] + g**2 / width)


def gain_of_g(g: np.ndarray, gamma0: float, p1: float, eps_v: float, ts: float, b: float, eps_w: float,
              robust: str) -> np.ndarray:
    """|dv/dx2| at s = 0 as a function of g = |G_hat^T w| (the noted form, numbers), V s/rad."""
    width = eps_v if robust == "paper" else eps_v + np.minimum(2 * ts * b * g**2, eps_w)
    return gamma0 + abs(p1) + g**2 / width


@dataclass(frozen=True)
class NoiseNumbers:
    """The file's x2-noise gains near s = 0 (V s/rad) and the g's (V) they are taken at."""
    p1: float              # true p1 = lambda_s/eta, V s/rad
    g_reference: float     # max G^T w along the reference with the true G and p, V
    paper: float           # gamma0 + p1 + g_reference^2/eps_v
    sampled: float         # gamma0 + p1 + g_reference^2/eps_s(g_reference)
    sampled_bound: float   # gamma0 + |p1| + 1/(2 ts b): the sampled width's bound below the cap
    paper_at_cap: float    # gamma0 + |p1| + g_cap^2/eps_v
    g_cap: float


def g_along_reference(params: Params, values: ScenarioValues, n: int = 4001) -> float:
    """max over two reference periods of G^T w(x, v_a) with x on the reference and v_a = -p^T phi (true
    p and G of the file's regressor, e = 0), V."""
    reg = params.controller.regressor
    bd = values.bounds[reg]
    law = control_law(reg)
    sig = section5_signals(params)
    t = np.linspace(0.0, 2.0 / max(params.reference.omega_over_pi, 1e-12), n)
    on_ref = {S.x1: S.x1d, S.x2: S.x2d}
    g = law.g_w.subs(on_ref).subs({**dict(zip(S.p_hat, bd.p)), **dict(zip(S.g_hat, bd.G))})
    f = sp.lambdify((S.x1d, S.x2d, S.x2d_dot), g, "numpy")
    ref = [np.broadcast_to(np.asarray(sp.lambdify(S.t, e, "numpy")(t), dtype=float), t.shape)
           for e in (sig.yd, sig.yd_dot, sig.yd_ddot)]
    return float(np.max(np.abs(np.broadcast_to(f(*ref), t.shape))))


def noise_numbers(params: Params, values: ScenarioValues) -> NoiseNumbers:
    from .sampled import input_gain_bound
    g, ts, c = params.gains, params.simulation.ts, params.controller
    b = input_gain_bound(params)[1]
    p1 = values.bounds[c.regressor].p[0]
    gr = g_along_reference(params, values)
    g_cap = float(np.sqrt(c.eps_w / (2 * ts * b)))
    args = (g.gamma0, p1, g.eps_v, ts, b, c.eps_w)
    return NoiseNumbers(p1, gr, float(gain_of_g(np.array(gr), *args, "paper")),
                        float(gain_of_g(np.array(gr), *args, "sampled")), g.gamma0 + abs(p1) + 1 / (2 * ts * b),
                        float(gain_of_g(np.array(g_cap), *args, "paper")), g_cap)


def noise_figure(params: Params, values: ScenarioValues) -> dict[str, bytes]:
    """|dv/dx2| at s = 0 against |G_hat^T w| for both widths, the file's numbers marked: PNG and SVG bytes,
    deterministic (no dates, fixed SVG ids)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .sampled import input_gain_bound, sampled_loop_values
    nn = noise_numbers(params, values)
    g, ts, c = params.gains, params.simulation.ts, params.controller
    b = input_gain_bound(params)[1]
    loop = sampled_loop_values(params, values)
    marks = [x for x in (nn.g_reference, loop.g_crit, nn.g_cap) if x]
    lo, hi = min(marks + [1.0]) / 100, max(marks + [1.0]) * 100
    grid = np.geomspace(lo, hi, 400)
    args = (g.gamma0, nn.p1, g.eps_v, ts, b, c.eps_w)
    out = {}
    with plt.rc_context({"svg.hashsalt": "pam-ftc", "axes.grid": True, "grid.alpha": 0.3, "figure.dpi": 110}):
        fig, ax = plt.subplots(figsize=(7, 4.2))
        ax.loglog(grid, gain_of_g(grid, *args, "paper"), label=r"width $\varepsilon_v$ (robust = paper)")
        ax.loglog(grid, gain_of_g(grid, *args, "sampled"), label=r"width $\varepsilon_s$ (robust = sampled)")
        ax.axhline(nn.sampled_bound, ls=":", color="k", label=r"$\gamma_0 + |p_1| + 1/(2t_sb)$")
        for x, name in ((nn.g_reference, "on the reference"), (loop.g_crit, r"$g_{crit}$"), (nn.g_cap, r"$g_{cap}$")):
            if x:
                ax.axvline(x, ls="--", lw=0.8, color="grey")
                ax.text(x, ax.get_ylim()[0], " " + name, rotation=90, va="bottom", fontsize=7)
        ax.set(xlabel=r"$|\hat{\mathcal{G}}^Tw|$ [V]", ylabel=r"$|\partial v/\partial x_2|$ at $s = 0$ [V s/rad]",
               title=f"Gain from x2 measurement noise to v, {params.scenario.name}\n"
                     f"ts = {ts:g} s, b = {b:.4g} 1/(V s^2), eps_v = {g.eps_v:g}, eps_w = {c.eps_w:g} V rad/s")
        ax.title.set_fontsize(9)
        ax.legend(fontsize=8)
        try:
            for ext, meta in (("png", {"Software": None}), ("svg", {"Date": None, "Creator": None})):
                buf = io.BytesIO()
                fig.savefig(buf, format=ext, metadata=meta, bbox_inches="tight")
                out[f"{FIGURE}.{ext}"] = buf.getvalue()
        finally:
            plt.close(fig)
    return out
