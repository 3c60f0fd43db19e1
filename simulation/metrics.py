"""Tracking metrics of a run and Theorem 1 checked along it."""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from derivation.model import eq4_contraction_ratios
from derivation.params import Params
from derivation.plant import contraction_range, valve_range, valve_range_declared
from derivation.scenario import physical_subs, scenario_values

from .sil import reference

BAND_FRACTION = 0.1   # the default final tracking band, relative to the reference amplitude (default_band)
BAND = 0.1   # rad: the band of callers that give none (tests, figures called without one)
JUMP = 1.0   # V: a sign reversal of v counts towards chattering when v jumps by more than this
REL_RUN = 5e-4      # single vs double: |dx1| over the run relative to the run's angle scale (single_vs_double)
CONTRACTION = 10.0  # ... and the factor by which that difference must contract before "after" is checked
SIGNALS = ("x1", "x2", "v", "p_hat", "g_hat")


def rate_label(ts: float) -> str:
    """The sample rate 1/ts as people write it, with 4 significant digits and an SI prefix (Hz, kHz, MHz...)."""
    f = 1.0 / ts
    for scale, unit in ((1e12, "THz"), (1e9, "GHz"), (1e6, "MHz"), (1e3, "kHz")):
        if f >= scale:
            return f"{f / scale:.4g} {unit}"
    return f"{f:.4g} Hz"


def errors(params: Params, run: dict) -> tuple[np.ndarray, np.ndarray]:
    """e1 = x1 - y_d, e2 = x2 - y_d' on the run's time grid (eq 8)."""
    ref = np.array([reference(params, t) for t in run["t"]])
    return run["x1"] - ref[:, 0], run["x2"] - ref[:, 1]


def lyapunov_V2(params: Params, run: dict, p, G) -> np.ndarray:
    """V2 = s^2/(2 eta) + |p - p_hat|^2/(2 gamma1) + |G - G_hat|^2/(2 gamma2) (after (26)); p may vary in t."""
    eta, g = scenario_values(params).eta, params.gains
    p = np.broadcast_to(np.asarray(p, dtype=float), run["p_hat"].shape)
    return (run["s"] ** 2 / (2 * eta) + np.sum((p - run["p_hat"]) ** 2, axis=1) / (2 * g.gamma1)
            + np.sum((np.asarray(G) - run["g_hat"]) ** 2, axis=1) / (2 * g.gamma2))


def theorem1_along(params: Params, run: dict, regressor: str) -> dict:
    """V2(t) against e^{-mu1 t}[V2(0) - mu2/mu1] + mu2/mu1 with the true p, G the derivation derives.

    For the 'reference' regressor p is constant and the proof holds; for 'paper', the corrected
    proof takes p3 = 0 and moves |x2d'|/eta into lambda0 (see the report), and the 'as printed'
    entry uses the printed, time-varying p(t) = [lambda_s, -omega1, -x2d'(t)]/eta with the printed mu2.
    """
    vals = scenario_values(params)
    b = vals.bounds[regressor]
    out = {"corrected": _compare(run, lyapunov_V2(params, run, b.p, b.G), b.mu1, b.mu2)}
    if regressor == "paper":
        g, eta = params.gains, vals.eta
        ref = np.array([reference(params, t) for t in run["t"]])
        p_t = np.stack([np.full(len(ref), g.lambda_s / eta), np.full(len(ref), -vals.omega1 / eta),
                        -ref[:, 2] / eta], axis=1)
        G = vals.bounds["reference"].G
        p_sq = float(np.max(np.sum(p_t**2, axis=1)))
        mu2 = 0.2785 * g.eps_v + g.h1 / 2 * p_sq + g.h2 * float(np.dot(G, G))
        out["as_printed"] = _compare(run, lyapunov_V2(params, run, p_t, G), b.mu1, mu2)
    return out


def _compare(run: dict, V2: np.ndarray, mu1: float, mu2: float) -> dict:
    t = run["t"]
    bound = np.exp(-mu1 * t) * (V2[0] - mu2 / mu1) + mu2 / mu1
    excess = V2 - bound
    worst = int(np.argmax(excess))
    return {"holds": bool(np.all(excess <= 1e-9 * np.maximum(bound, 1.0))), "max_excess": float(excess[worst]),
            "t_max_excess": float(t[worst]), "V2_0": float(V2[0]), "V2_final": float(V2[-1]),
            "bound_final": float(bound[-1]), "mu1": mu1, "mu2": mu2}


def chattering(run: dict, jump: float = JUMP) -> dict:
    """The sampled loop's chattering: samples where v reverses sign twice in a row (v_k, v_k+1, v_k+2
    alternate) with jumps larger than `jump` V. A single smooth zero crossing does not count."""
    v, t = run["v"], run["t"]
    rev = (np.sign(v[1:]) != np.sign(v[:-1])) & (np.abs(np.diff(v)) > jump)
    alt = np.nonzero(rev[1:] & rev[:-1])[0]
    return {"alternations": int(len(alt)), "jump_v": jump, "from_s": float(t[alt[0]]) if len(alt) else None,
            "until_s": float(t[alt[-1] + 2]) if len(alt) else None}


def single_settled_s(params: Params, run: dict, ratio: float = CONTRACTION) -> float:
    """When a single-vs-double difference from the chattering transient has contracted by `ratio`.

    Inside the transient the sampled loop is chaotic and any rounding difference grows to the size of
    the chattering; after it, e1 obeys s = lambda_s e1 + e2 ~ 0, so a difference decays like
    e^(-lambda_s t). Settled: the transient's last alternation plus ln(ratio)/lambda_s [s].
    """
    end = chattering(run)["until_s"] or 0.0
    return end + math.log(ratio) / params.gains.lambda_s


def _scale(x) -> float:
    a = np.abs(np.asarray(x, dtype=float))
    return float(np.max(a)) if a.size else 0.0


def single_vs_double(params: Params, single: dict, double: dict) -> dict:
    """The single-precision C in the loop against the double C on the same run, with derived tolerances.

    Tolerances are relative to the run's own scales, never fixed numbers:
    - over the whole run, |dx1| <= REL_RUN * max|x1| of the double run (the angle scale: it covers
      x1(0) and the reference's amplitude). REL_RUN = 5e-4 is about 4000 float32 roundings (2^-23)
      of that scale: in a chattering transient the sampled loop is chaotic and amplifies the single
      build's per-sample rounding by orders of magnitude (for params/paper.toml |dx1| reaches about
      1.2e-4 of the scale), so only this loose bound holds there;
    - once that difference has contracted by CONTRACTION (single_settled_s: ln(CONTRACTION)/lambda_s
      after the last alternation), every signal k of x1, x2, v, p_hat, g_hat within
      REL_RUN/CONTRACTION * max|k| of the double run (each signal's own scale, the largest
      component for the estimates). When the run ends before it settles, only the first bound is
      checked ("after" is None).
    Runs that stopped early (diverged) are compared on their common samples and are never within
    tolerance ("completed" False).
    """
    n = min(len(single["t"]), len(double["t"]))
    head = {k: (np.asarray(single[k])[:n], np.asarray(double[k])[:n]) for k in SIGNALS}
    settled = single_settled_s(params, {"t": double["t"][:n], "v": head["v"][1]})
    late = np.asarray(double["t"][:n]) >= settled
    tol = {"x1_run": REL_RUN * _scale(head["x1"][1]),
           "after": {k: REL_RUN / CONTRACTION * _scale(head[k][1]) for k in SIGNALS}}
    dev = {"samples": n, "x1_run": _scale(head["x1"][0] - head["x1"][1]) if n else None,
           "v_run": _scale(head["v"][0] - head["v"][1]) if n else None, "settled_s": settled,
           "after": {k: _scale(a[late] - b[late]) for k, (a, b) in head.items()} if late.any() else None,
           "tolerance": tol, "rel_run": REL_RUN, "contraction": CONTRACTION,
           "completed": single.get("stopped") is None and double.get("stopped") is None}
    dev["within_tolerance"] = bool(dev["completed"] and n and dev["x1_run"] <= tol["x1_run"] and (
        dev["after"] is None or all(dev["after"][k] <= tol["after"][k] for k in SIGNALS)))
    return dev


def default_band(params: Params) -> float:
    """The final tracking band |e1| <= band [rad] whose entry time is reported: BAND_FRACTION of the
    reference amplitude (of |x1(0)| when the reference is 0; a hundredth of a radian when both are)."""
    scale = abs(params.reference.amplitude) or abs(params.initial.x1)
    return BAND_FRACTION * scale if scale > 0 else 0.01


def valve_use(params: Params, run: dict) -> dict:
    """The valves along a run: samples with a valve voltage at a limit of [u_l_min, u_l_max] (a limited
    voltage is exactly its bound), the largest |u| requested (u = rho v + phi before the valves), V.
    Without [actuator] there is no limit: range_v is None and no sample is limited."""
    lo, hi = valve_range(params)
    u1, u2 = np.asarray(run["u_l1"]), np.asarray(run["u_l2"])
    declared = valve_range_declared(params)
    at = ((u1 <= lo) | (u1 >= hi) | (u2 <= lo) | (u2 >= hi)) if declared else np.zeros(u1.shape, dtype=bool)
    n = int(len(u1))
    return {"range_v": [lo, hi] if declared else None, "limited_samples": int(np.count_nonzero(at)), "samples": n,
            "limited_fraction": float(np.count_nonzero(at) / n) if n else 0.0,
            "first_limited_s": float(np.asarray(run["t"])[at][0]) if at.any() else None,
            "max_abs_u": float(np.max(np.abs(run["u"]))) if n else None}


def contraction_use(params: Params, run: dict) -> dict:
    """The contraction ratios eps0 +- r x1/l0 (4) along a run against the muscle's [0, eps_max]: the
    range reached and the samples outside it (the force fit is not a muscle's force there)."""
    lo, hi = contraction_range(params)
    x1 = np.asarray(run["x1"], dtype=float)
    eps = np.array([np.broadcast_to(e, x1.shape) for e in _contraction(params)(x1)])   # (2, samples)
    outside = ((eps < lo) | (eps > hi)).any(axis=0)
    return {"range": [lo, hi], "reached": [float(eps.min()), float(eps.max())] if x1.size else None,
            "outside_samples": int(np.count_nonzero(outside)),
            "first_outside_s": float(np.asarray(run["t"])[outside][0]) if outside.any() else None}


def _contraction(params: Params):
    """eps1, eps2 of (4) as a NumPy function of x1 with the file's eps0, r, l0."""
    theta = sp.Symbol("theta_", real=True)
    eps = [e.subs(physical_subs(params)) for e in eq4_contraction_ratios(theta)]
    return sp.lambdify(theta, eps, "numpy")


def summarize(params: Params, run: dict, regressor: str, band: float = BAND) -> dict:
    """RMS and max |e1| over the steady window [T/2, T], max |v|, band entry time, lim sup |s| vs (23).

    T is the run's last sample (its stop time when it diverged). ``t_enter_band``: from when on |e1|
    stays within the band until T (None when it ends outside: ``ends_in_band`` False)."""
    t = run["t"]
    b = scenario_values(params).bounds[regressor]
    stopped = run.get("stopped")
    head = {"samples": int(len(t)), "t_end": float(t[-1]) if len(t) else None,
            "completed": stopped is None, "stopped": stopped, "band_rad": band, "theorem1_bound_s": b.s_bound}
    head["valve"], head["contraction"] = valve_use(params, run), contraction_use(params, run)
    if not len(t):
        return {**head, "window_s": None, "ends_in_band": False, "t_enter_band": None, "theorem1": None,
                "chattering": chattering(run),
                **dict.fromkeys(("rms_e1", "max_e1", "rms_e2", "max_v", "max_v_window", "limsup_s"))}
    e1, e2 = errors(params, run)
    window = t >= t[-1] / 2
    outside = np.nonzero(~(np.abs(e1) <= band))[0]
    ends_in = not len(outside) or outside[-1] + 1 < len(t)
    enter = (float(t[outside[-1] + 1]) if len(outside) else 0.0) if ends_in else None
    return {
        **head, "window_s": [float(t[window][0]), float(t[-1])],
        "rms_e1": float(np.sqrt(np.mean(e1[window] ** 2))), "max_e1": float(np.max(np.abs(e1[window]))),
        "rms_e2": float(np.sqrt(np.mean(e2[window] ** 2))),
        "max_v": float(np.max(np.abs(run["v"]))), "max_v_window": float(np.max(np.abs(run["v"][window]))),
        "ends_in_band": bool(ends_in), "t_enter_band": enter,
        "limsup_s": float(np.max(np.abs(run["s"][window]))),
        "theorem1": theorem1_along(params, run, regressor),
        "chattering": chattering(run),
    }
