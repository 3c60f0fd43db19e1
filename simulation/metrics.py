"""Tracking metrics of a run and Theorem 1 checked along it."""
from __future__ import annotations

import math

import numpy as np

from derivation.params import Params
from derivation.scenario import scenario_values

from .sil import reference

BAND = 0.1   # rad: the final tracking band whose entry time is reported (about 5.7 degrees)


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


def chattering(run: dict, jump: float = 1.0) -> dict:
    """The sampled loop's chattering: samples where v reverses sign twice in a row (v_k, v_k+1, v_k+2
    alternate) with jumps larger than `jump` V. A single smooth zero crossing does not count."""
    v, t = run["v"], run["t"]
    rev = (np.sign(v[1:]) != np.sign(v[:-1])) & (np.abs(np.diff(v)) > jump)
    alt = np.nonzero(rev[1:] & rev[:-1])[0]
    return {"alternations": int(len(alt)), "from_s": float(t[alt[0]]) if len(alt) else None,
            "until_s": float(t[alt[-1] + 2]) if len(alt) else None}


def single_settled_s(params: Params, run: dict, ratio: float = 10.0) -> float:
    """When a single-vs-double difference from the chattering transient has contracted by `ratio`.

    Inside the transient the 1 kHz loop is chaotic and any rounding difference grows to the size of
    the chattering; after it, e1 obeys s = lambda_s e1 + e2 ~ 0, so a difference decays like
    e^(-lambda_s t). Settled: the transient's last alternation plus ln(ratio)/lambda_s [s].
    """
    end = chattering(run)["until_s"] or 0.0
    return end + math.log(ratio) / params.gains.lambda_s


def summarize(params: Params, run: dict, regressor: str, band: float = BAND) -> dict:
    """RMS and max |e1| over the steady window [T/2, T], max |v|, band entry time, lim sup |s| vs (23)."""
    e1, e2 = errors(params, run)
    t = run["t"]
    window = t >= t[-1] / 2
    outside = np.nonzero(np.abs(e1) > band)[0]
    enter = float(t[outside[-1] + 1]) if len(outside) and outside[-1] + 1 < len(t) else (
        0.0 if not len(outside) else math.inf)
    b = scenario_values(params).bounds[regressor]
    return {
        "window_s": [float(t[window][0]), float(t[-1])],
        "rms_e1": float(np.sqrt(np.mean(e1[window] ** 2))), "max_e1": float(np.max(np.abs(e1[window]))),
        "rms_e2": float(np.sqrt(np.mean(e2[window] ** 2))),
        "max_v": float(np.max(np.abs(run["v"]))), "max_v_window": float(np.max(np.abs(run["v"][window]))),
        "band_rad": band, "t_enter_band": enter,
        "limsup_s": float(np.max(np.abs(run["s"][window]))), "theorem1_bound_s": b.s_bound,
        "theorem1": theorem1_along(params, run, regressor),
        "chattering": chattering(run),
    }
