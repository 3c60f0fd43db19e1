"""The derived sample-rate condition evaluated along a recorded run: where it predicts chattering, and the
widened Theorem 1 bound with the widening the run actually used.

Along a run of run_sil (t, x1, x2, p_hat, g_hat, u per sample), G_hat^T w is recomputed from the
control law's own definitions (derivation.control_law: w of (17) with v_a of (19), lambdified), and
the per-sample loop gain of the frozen scalar map s+ = (1 - k) s (derivation.sampled.loop_gain_numeric,
derivation.checks_emulation) is

    k = ts * rho(t) * omega2 * a(u) * (gamma0 + (G_hat^T w)^2 / eps),

eps = eps_v (robust = "paper") or eps_s = eps_v + min(2 ts b (G_hat^T w)^2, eps_w) ("sampled"), and
a(u) = du_a/du of the plant chain (derivation.plant: the limited valves' differential command), 1
while both valves are inside their range, 1/2 with one at a limit, 0 with both: a limited valve
passes no change of v to the plant, so it cannot flip s. Two thresholds: k > 1, one sample flips
the sign of s; k > 2, the alternation is sustained (it grows). Their windows are the predictions.

The widened bound: lim sup V2 <= (mu2 + kappa L)/mu1 with L = lim sup(eps_s - eps_v), here the
largest eps_s - eps_v = min(2 ts b (G_hat^T w)^2, eps_w) over the run's second half, beside the
cap's worst case L = eps_w and L = 0 (the paper's width).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from derivation import symbols as S
from derivation.control_law import control_law
from derivation.params import Params
from derivation.plant import eq2_3_limited_voltages, eq7_differential_input, valve_range
from derivation.sampled import input_gain_bound, loop_gain_numeric, theorem1_sampled_tight
from derivation.scenario import physical_subs, scenario_values, section5_signals

THRESHOLDS = (1.0, 2.0)   # k > 1: a sign flip; k > 2: sustained alternation (derivation.checks_emulation)


@lru_cache(maxsize=4)
def _g_w(regressor: str):
    """G_hat^T w of the control law, as a numpy function of (x1, x2, x1d, x2d, x2d_dot, p_hat, g_hat)."""
    args = (S.x1, S.x2, S.x1d, S.x2d, S.x2d_dot, *S.p_hat, *S.g_hat)
    return sp.lambdify(args, control_law(regressor).g_w, "numpy")


def valve_gain(params: Params):
    """a(u) = du_a/du of the limited valves (derivation.plant), as a numpy function of u."""
    lo, hi = valve_range(params)
    u_a = eq7_differential_input(*eq2_3_limited_voltages(S.u, lo, hi)).subs(physical_subs(params))
    return sp.lambdify(S.u, sp.diff(u_a, S.u), "numpy")


def _of_t(expr: sp.Expr, t: np.ndarray) -> np.ndarray:
    return np.broadcast_to(np.asarray(sp.lambdify(S.t, expr, "numpy")(t), dtype=float), t.shape)


def g_w_along(params: Params, run: dict) -> np.ndarray:
    """G_hat^T w at each sample of the run."""
    t = np.asarray(run["t"], dtype=float)
    sig = section5_signals(params)
    p_hat, g_hat = np.asarray(run["p_hat"], dtype=float), np.asarray(run["g_hat"], dtype=float)
    return np.broadcast_to(np.asarray(_g_w(params.controller.regressor)(
        np.asarray(run["x1"], dtype=float), np.asarray(run["x2"], dtype=float), _of_t(sig.yd, t),
        _of_t(sig.yd_dot, t), _of_t(sig.yd_ddot, t), *p_hat.T, *g_hat.T), dtype=float), t.shape)


def _window(t: np.ndarray, over: np.ndarray) -> dict:
    idx = np.nonzero(over)[0]
    return {"from_s": float(t[idx[0]]) if len(idx) else None, "until_s": float(t[idx[-1]]) if len(idx) else None,
            "samples": int(len(idx))}


def predicted_chattering(params: Params, run: dict) -> dict:
    """The per-sample loop gain along the run and the windows where it exceeds 1 and 2.

    Returns from_s, until_s, samples (the k > 1 window; None if none), "sustained" (the same for k > 2),
    max_gain and t_max_gain, max_g_w (max |G_hat^T w|), the width used ("eps_v" or "eps_s"), b, omega2 and
    "valves" (whether the valves' a(u) entered: the run records u). Pure: reads the run and the params file.
    """
    c, g, ts = params.controller, params.gains, params.simulation.ts
    omega2 = scenario_values(params).omega2
    b = input_gain_bound(params)[1]
    out = {"robust": c.robust, "width": "eps_s" if c.robust == "sampled" else "eps_v", "b": b, "omega2": omega2,
           "from_s": None, "until_s": None, "samples": 0, "max_gain": None, "t_max_gain": None, "max_g_w": None,
           "sustained": {"from_s": None, "until_s": None, "samples": 0}, "valves": "u" in run}
    t = np.asarray(run["t"], dtype=float)
    if not len(t):
        return out
    sig = section5_signals(params)
    gw = g_w_along(params, run)
    gain = np.broadcast_to(loop_gain_numeric(c.robust)(ts, _of_t(sig.rho, t), omega2, g.gamma0, gw, g.eps_v,
                                                       b, c.eps_w), t.shape)
    if "u" in run:
        gain = gain * np.broadcast_to(np.asarray(valve_gain(params)(np.asarray(run["u"], dtype=float)), dtype=float),
                                      t.shape)
    k = int(np.argmax(gain))
    return out | _window(t, gain > THRESHOLDS[0]) | {
        "sustained": _window(t, gain > THRESHOLDS[1]), "max_gain": float(gain[k]), "t_max_gain": float(t[k]),
        "max_g_w": float(np.max(np.abs(gw)))}


def window_distance(predicted: dict, observed: dict) -> float | None:
    """|from_pred - from_obs| + |until_pred - until_obs| (s): how tightly a predicted window matches the
    observed one; None when either is empty."""
    if predicted.get("from_s") is None or observed.get("from_s") is None:
        return None
    return abs(predicted["from_s"] - observed["from_s"]) + abs(predicted["until_s"] - observed["until_s"])


def widened_bound(params: Params, run: dict) -> dict:
    """The tight widened bound of a robust = "sampled" run: L = max(eps_s - eps_v) over the run's second half,
    sqrt(2 eta (mu2 + kappa L)/mu1) for the file's regressor, beside L = 0 and the cap's L = eps_w."""
    c, ts = params.controller, params.simulation.ts
    t = np.asarray(run["t"], dtype=float)
    if c.robust != "sampled" or not len(t):
        return {"available": False, "reason": "the run's robust term is not eps_s" if len(t) else "no samples"}
    values = scenario_values(params)
    b = input_gain_bound(params)[1]
    widening = np.minimum(2 * ts * b * g_w_along(params, run) ** 2, c.eps_w)
    late = t >= t[-1] / 2
    L = float(np.max(widening[late]))
    bound = lambda x: theorem1_sampled_tight(values, params, c.regressor, x)[1]  # noqa: E731
    return {"available": True, "regressor": c.regressor, "window_s": [float(t[late][0]), float(t[-1])],
            "limsup_widening": L, "max_widening": float(np.max(widening)), "eps_w": c.eps_w,
            "bound_observed": bound(L), "bound_cap": bound(c.eps_w), "bound_eps_v": bound(0.0)}


def condition_summary(params: Params, run: dict, observed: dict, sampled_run: dict | None = None,
                      sampled_params: Params | None = None) -> dict:
    """What summary.json holds: both predicted windows of ``run`` beside its observed chattering, and the
    widened bound along ``sampled_run`` (a robust = "sampled" run of ``sampled_params``; the run itself
    when the file selects that term)."""
    pred = predicted_chattering(params, run)
    if sampled_run is None and params.controller.robust == "sampled":
        sampled_run, sampled_params = run, params
    wb = widened_bound(sampled_params, sampled_run) if sampled_run is not None else \
        {"available": False, "reason": "no robust = \"sampled\" run at the file's rate"}
    flip = {k: pred[k] for k in ("from_s", "until_s", "samples")}
    return {"observed": observed, "k_over_1": flip, "k_over_2": pred["sustained"], "max_gain": pred["max_gain"],
            "width": pred["width"], "valves": pred["valves"], "distance_k1": window_distance(flip, observed),
            "distance_k2": window_distance(pred["sustained"], observed), "widened_bound": wb}


def _win(w: dict, n_key: str = "samples") -> str:
    n = w.get(n_key, 0)
    return f"{n} samples in [{w['from_s']:.3f}, {w['until_s']:.3f}] s" if n else "none"


def condition_markdown(cs: dict, label: str) -> list[str]:
    """Two lines for summary.md: the predicted windows beside the observed chattering, and the widened bound."""
    lines = [f"Sampled-loop condition along the {label} run (k = ts rho omega2 a(u) (gamma0 + (G_hat^T w)^2/{cs['width']}), "
             "a(u) the valves' du_a/du): predicted k > 1 (a sample flips s) "
             f"{_win(cs['k_over_1'])}; k > 2 (sustained alternation) {_win(cs['k_over_2'])}; observed chattering "
             f"{_win(cs['observed'], 'alternations')}" + (f"; max k = {cs['max_gain']:.4g}" if cs["max_gain"] else "") + "."]
    wb = cs["widened_bound"]
    if wb["available"]:
        lines.append(f"Widened bound (continuous-time law with width eps_s; observed, not a guarantee of the sampled "
                     f"loop): lim sup |s| <= sqrt(2 eta (mu2 + kappa L)/mu1) with L = lim sup(eps_s - eps_v) = "
                     f"{wb['limsup_widening']:.4g} V rad/s along the run (t in [{wb['window_s'][0]:g}, "
                     f"{wb['window_s'][1]:g}] s): {wb['bound_observed']:.4g}; the cap's worst case L = eps_w = "
                     f"{wb['eps_w']:g}: {wb['bound_cap']:.4g}; width eps_v (L = 0): {wb['bound_eps_v']:.4g} "
                     f"({wb['regressor']} regressor).")
    else:
        lines.append(f"Widened bound along a run: not available ({wb['reason']}).")
    return lines
