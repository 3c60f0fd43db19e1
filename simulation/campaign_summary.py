"""The campaign's summary, computed as the results arrive (``Tally``), and its Markdown table.

Counts and maxima are running values, and so is the failure attribution (campaign_attribution).
The median RMS e1 and the 99th percentile of max |e1| are exact, so a Tally keeps those two columns and the divergence flags: 17 bytes per scenario, the only
per-scenario memory of the client (17 MB at the 10^6 cap); the same columns give the histogram of
the final error and the worst scenarios to record for the figures.
"""
from __future__ import annotations

import math

import numpy as np

from derivation.plant import NO_VALVE_RANGE

from .campaign_attribution import MIN_SCENARIOS, Attribution, attribution_md
from .metrics import JUMP

ROBUST = ("paper", "sampled")
BOUND_NOTE = ("Theorem 1's bound (23) is proved for the continuous-time law; the sampled loop run here does not "
              "inherit it as a guarantee. 'Outside (23)' counts the scenarios whose lim sup |s| over [T/2, T] was "
              "observed above it; 0 means lim sup |s| was observed within (23) in these runs, not that (23) holds "
              "for the sampled loop.")
# what each count of a summary row means (summary.json "definitions", and the summary.md text)
DEFINITIONS = {
    "outside_bound": "scenarios not diverged whose lim sup |s| over [T/2, T] is above their Theorem 1 bound (23) "
                     "for the continuous-time law (for robust 'sampled', with kappa (eps_v + eps_w) in mu2 (31)); "
                     "an observation, not a guarantee: " + BOUND_NOTE,
    "chattering_scenarios": "scenarios with at least one chattering sample (v reverses sign on two consecutive "
                            "samples with jumps > jump_v)",
    "saturated_scenarios": "saturating, the controller's own clamp: scenarios with at least one sample where the "
                           "generated step limited v, |v| >= PAM_FTC_V_MAX (only with [actuator] saturate = true)",
    "valve_limited_scenarios": "scenarios with at least one sample where a valve voltage u0 +- c_u u, u = rho v + phi "
                               "at that sample, was at or beyond a limit of [u_l_min, u_l_max] (beyond it, the "
                               "plant gets the limited voltage, not the command asked for)",
    "contraction_outside_scenarios": "scenarios with at least one sample where a contraction ratio eps0 +- r x1/l0 "
                                     "was outside [0, eps_max]: the muscle model was used outside its range",
    "max_u_max": "the largest |u| requested, u = rho v + phi before the valves, over the scenarios not diverged, V",
    "attribution": "per drawn parameter, the failure rate per decile of its drawn range (profile kinds: per "
                   "kind) for each failure kind, and per kind the parameters ranked by the spread of their "
                   "decile rates (simulation/campaign_attribution.py)",
}


def _max(a: float, x: np.ndarray) -> float:
    """Running max that propagates NaN like np.max over the whole column would."""
    return float(np.max(np.append(x, a))) if len(x) else a


def _finite(v):
    return v if v is not None and math.isfinite(v) else None


class Tally:
    """One (regressor, robust) row of the summary, fed batch by batch in any order."""

    def __init__(self, n: int, regressor: str | None = None, robust: str | None = None, factors=None):
        self.n, self.regressor, self.robust = n, regressor, robust
        self.rms_e1, self.max_e1 = np.full(n, np.nan), np.full(n, np.nan)
        self.diverged = np.ones(n, dtype=bool)
        self.counts = dict.fromkeys(("seen", "chattering", "saturated", "valve_limited", "contraction", "diverged",
                                     "outside"), 0)
        self.ratio_max = self.v_max = self.u_max = None       # None until a live scenario gave a value
        self.attribution = Attribution(factors) if factors is not None else None

    def add(self, res: dict) -> None:
        ids = res["id"]
        dead = res["diverged"].astype(bool)
        alive = ~dead
        self.rms_e1[ids], self.max_e1[ids], self.diverged[ids] = res["rms_e1"], res["max_e1"], dead
        c = self.counts
        c["seen"] += len(ids)
        c["chattering"] += int(np.count_nonzero(res["chattering"] >= 1))
        c["saturated"] += int(np.count_nonzero(res["saturated"] >= 1))
        c["valve_limited"] += int(np.count_nonzero(res["valve_limited"] >= 1))
        c["contraction"] += int(np.count_nonzero(res["contraction_outside"] >= 1))
        c["diverged"] += int(dead.sum())
        c["outside"] += int(res["outside_bound"].sum())
        if alive.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = res["limsup_s"][alive] / res["bound_s"][alive]
            self.ratio_max = _max(-math.inf if self.ratio_max is None else self.ratio_max, ratio)
            self.v_max = _max(-math.inf if self.v_max is None else self.v_max, res["max_v"][alive])
            self.u_max = _max(-math.inf if self.u_max is None else self.u_max, res["max_u"][alive])
        if self.attribution is not None:
            self.attribution.add(res)

    def live(self) -> np.ndarray:
        return np.nonzero(~self.diverged)[0]

    def worst(self, k: int = 5) -> tuple[np.ndarray, str]:
        """The k live scenarios with the largest max |e1| (the first ones if all diverge), and a title."""
        live = self.live()
        key = (self.regressor, self.robust)
        if len(live):
            ids = live[np.argsort(self.max_e1[live], kind="stable")[-k:]]
            return ids, f"{len(ids)} worst scenarios by max |e1| ({label(key)})"
        ids = np.arange(min(k, self.n))
        return ids, f"{len(ids)} of {self.n} scenarios, all diverged ({label(key)})"

    def figure_data(self, k: int = 5) -> dict:
        """What the figures need, so that the per-scenario columns can go: the histogram of max |e1|
        over the live scenarios (60 bins, as matplotlib's hist), their count, the worst ids."""
        live = self.live()
        counts, edges = np.histogram(self.max_e1[live], bins=60)
        ids, title = self.worst(k)
        return {"counts": counts, "edges": edges, "live": len(live), "worst": ids, "title": title}

    def release(self) -> None:
        """Drop the per-scenario columns (after row() and figure_data())."""
        self.rms_e1 = self.max_e1 = self.diverged = None

    def row(self, seconds: float) -> dict:
        """The summary row: counts over all scenarios (chattering, saturated, valve-limited, contraction:
        at least one such sample before the end or divergence; DEFINITIONS), statistics over the live
        ones; None where no live scenario gives a value (never NaN in JSON); the attribution when the
        Tally was given the factors."""
        if self.counts["seen"] != self.n:
            raise RuntimeError(f"summary of {self.counts['seen']} of {self.n} scenarios")
        live = self.live()
        c = self.counts
        return {"regressor": self.regressor, "robust": self.robust,
                "scenarios": self.n, "seconds": seconds, "scenarios_per_s": self.n / seconds if seconds > 0 else None,
                "chattering_scenarios": c["chattering"], "saturated_scenarios": c["saturated"],
                "valve_limited_scenarios": c["valve_limited"], "contraction_outside_scenarios": c["contraction"],
                "diverged": c["diverged"], "outside_bound": c["outside"],
                "worst_ratio_limsup_to_bound": _finite(self.ratio_max),
                "rms_e1_median": _finite(float(np.median(self.rms_e1[live], overwrite_input=True)))
                if len(live) else None,          # (the indexing copies: the median may reorder the copy)
                "max_e1_p99": _finite(float(np.percentile(self.max_e1[live], 99, overwrite_input=True)))
                if len(live) else None,
                "max_v_max": _finite(self.v_max), "max_u_max": _finite(self.u_max),
                **({"attribution": self.attribution.result()} if self.attribution is not None else {})}


def summarize(cols: dict, seconds: float, regressor: str | None = None, robust: str | None = None,
              factors=None) -> dict:
    """The summary row of complete result columns (a Tally fed them in one batch); with factors
    (campaign_attribution.factors(params)) the attribution too."""
    t = Tally(len(cols["id"]), regressor, robust, factors)
    t.add({**cols, "id": np.arange(len(cols["id"]))})
    return t.row(seconds)


def _fmt(x, spec: str) -> str:
    return "n/a" if x is None else format(x, spec)


def summary_md(rows: list[dict], name: str, v_max: float = math.inf, valves: tuple[float, float] | None = None,
               eps_max: float | None = None) -> str:
    """The table of the rows (one per regressor and robust term), for each regressor run with both robust
    terms one line comparing them, and the failure attribution. v_max: the controller's clamp counted as
    saturation (inf: none); valves: [u_l_min, u_l_max] ((-inf, inf): no valve range); eps_max: the muscles'
    contraction limit."""
    no_range = valves is not None and math.isinf(valves[1] - valves[0])
    sat = (f"|v| >= PAM_FTC_V_MAX = {v_max:.6g} V, the generated step's own clamp" if math.isfinite(v_max)
           else f"not counted, {NO_VALVE_RANGE}" if no_range else "not counted, [actuator] saturate = false")
    rng = f"[{valves[0]:g}, {valves[1]:g}] V" if valves is not None else "[u_l_min, u_l_max]"
    limited = (f"valve-limited (never: {NO_VALVE_RANGE})" if no_range
               else f"valve-limited (a valve voltage u0 +- c_u u, u = rho v + phi, at or beyond {rng}: beyond it the "
                    "plant gets the limited voltage, whatever v was)")
    eps = f"[0, {eps_max:g}]" if eps_max is not None else "[0, eps_max]"
    lines = [f"Fault campaign of {name}: lim sup |s| against each scenario's Theorem 1 bound (23) for the "
             "continuous-time law; for the 'sampled' robust term, (23) with kappa (eps_v + eps_w) in place of "
             f"kappa eps_v in mu2 (31). {BOUND_NOTE}", "",
             f"Per scenario, at least one sample of: chattering (v reverses sign on two consecutive samples with "
             f"jumps > {JUMP:g} V); saturating ({sat}); {limited}; contraction "
             f"(eps0 +- r x1/l0 outside {eps}). max |u|: the largest command requested before the valves.", "",
             "| regressor | robust | scenarios | s/run | scenarios/s | chattering | saturating | valve-limited "
             "| contraction | diverged | outside (23), continuous-time bound | worst lim sup s/bound "
             "| median RMS e1 [rad] | p99 max e1 [rad] | max v [V] | max u [V] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in rows:
        lines.append(f"| {s['regressor']} | {s['robust']} | {s['scenarios']} | {_fmt(s['seconds'], '.1f')} "
                     f"| {_fmt(s['scenarios_per_s'], '.0f')} | {s['chattering_scenarios']} "
                     f"| {s['saturated_scenarios']} | {s['valve_limited_scenarios']} "
                     f"| {s['contraction_outside_scenarios']} | {s['diverged']} | {s['outside_bound']} "
                     f"| {_fmt(s['worst_ratio_limsup_to_bound'], '.3g')} "
                     f"| {_fmt(s['rms_e1_median'], '.3g')} | {_fmt(s['max_e1_p99'], '.3g')} "
                     f"| {_fmt(s['max_v_max'], '.3g')} | {_fmt(s['max_u_max'], '.3g')} |")
    compared = []
    for reg in dict.fromkeys(s["regressor"] for s in rows):
        by = {s["robust"]: s for s in rows if s["regressor"] == reg}
        if set(ROBUST) <= set(by):
            p, q = by["paper"], by["sampled"]
            compared.append(f"- {reg} regressor, sampled: {q['chattering_scenarios']} chattering scenarios against "
                            f"{p['chattering_scenarios']} (paper), {q['outside_bound']} observed outside its (23) "
                            f"against {p['outside_bound']}, {q['diverged']} diverged against {p['diverged']}.")
    if compared:
        lines += ["", "Both robust terms on the same scenarios:", *compared]
    if any(s.get("attribution") for s in rows):
        lines += ["", "Failure attribution: per failure kind, the drawn parameter whose deciles (tenths of its drawn "
                  "range; profile kinds for the profiles) differ most in failure rate, with its lowest and highest "
                  "decile (the spread is their difference; deciles of fewer than "
                  f"{MIN_SCENARIOS} scenarios are left out). Where failures were observed, "
                  "not why.", "", *attribution_md(rows)]
    return "\n".join(lines) + "\n"


def label(key: tuple[str, str]) -> str:
    """A results key (regressor, robust) as the figures write it."""
    return f"{key[0]} regressor, {key[1]} robust term"
