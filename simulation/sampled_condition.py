"""The derived sample-rate condition evaluated along a recorded run: where it predicts chattering.

Along a run of run_sil (t, x1, x2, p_hat, g_hat per sample), G_hat^T w is recomputed from the
control law's own definitions (derivation.control_law: w of (17) with v_a of (19), lambdified), and
the per-sample loop gain of the linearized sample map (derivation.sampled.loop_gain_numeric) is

    ts * rho(t) * omega2 * (gamma0 + (G_hat^T w)^2 / eps),

eps = eps_v (robust = "paper") or eps_s = eps_v + min(2 ts b (G_hat^T w)^2, eps_w) ("sampled").
Above 1, one sample flips the sign of s: the predicted chattering window is where it exceeds 1.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from derivation import symbols as S
from derivation.control_law import control_law
from derivation.params import Params
from derivation.sampled import input_gain_bound, loop_gain_numeric
from derivation.scenario import scenario_values, section5_signals


@lru_cache(maxsize=4)
def _g_w(regressor: str):
    """G_hat^T w of the control law, as a numpy function of (x1, x2, x1d, x2d, x2d_dot, p_hat, g_hat)."""
    args = (S.x1, S.x2, S.x1d, S.x2d, S.x2d_dot, *S.p_hat, *S.g_hat)
    return sp.lambdify(args, control_law(regressor).g_w, "numpy")


def _of_t(expr: sp.Expr, t: np.ndarray) -> np.ndarray:
    return np.broadcast_to(np.asarray(sp.lambdify(S.t, expr, "numpy")(t), dtype=float), t.shape)


def predicted_chattering(params: Params, run: dict) -> dict:
    """The per-sample loop gain along the run and the window where it exceeds 1.

    Returns from_s, until_s (first and last sample time with gain > 1; None if none), samples (how
    many), max_gain and t_max_gain, max_g_w (max |G_hat^T w|), the width used ("eps_v" or "eps_s"),
    b and omega2. Pure: reads the run's t, x1, x2, p_hat, g_hat and the params file, nothing else.
    """
    c, g, ts = params.controller, params.gains, params.simulation.ts
    omega2 = scenario_values(params).omega2
    b = input_gain_bound(params, omega2)[1]
    out = {"robust": c.robust, "width": "eps_s" if c.robust == "sampled" else "eps_v", "b": b, "omega2": omega2,
           "from_s": None, "until_s": None, "samples": 0, "max_gain": None, "t_max_gain": None, "max_g_w": None}
    t = np.asarray(run["t"], dtype=float)
    if not len(t):
        return out
    sig = section5_signals(params)
    p_hat, g_hat = np.asarray(run["p_hat"], dtype=float), np.asarray(run["g_hat"], dtype=float)
    gw = np.broadcast_to(np.asarray(_g_w(c.regressor)(
        np.asarray(run["x1"], dtype=float), np.asarray(run["x2"], dtype=float), _of_t(sig.yd, t),
        _of_t(sig.yd_dot, t), _of_t(sig.yd_ddot, t), *p_hat.T, *g_hat.T), dtype=float), t.shape)
    gain = np.broadcast_to(loop_gain_numeric(c.robust)(ts, _of_t(sig.rho, t), omega2, g.gamma0, gw, g.eps_v,
                                                       b, c.eps_w), t.shape)
    over = np.nonzero(gain > 1)[0]
    k = int(np.argmax(gain))
    return out | {"from_s": float(t[over[0]]) if len(over) else None,
                  "until_s": float(t[over[-1]]) if len(over) else None, "samples": int(len(over)),
                  "max_gain": float(gain[k]), "t_max_gain": float(t[k]), "max_g_w": float(np.max(np.abs(gw)))}
