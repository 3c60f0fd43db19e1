"""The campaign's summary, computed as the results arrive (``Tally``), and its Markdown table.

Counts and maxima are running values. The median RMS e1 and the 99th percentile of max |e1| are
exact, so a Tally keeps those two columns and the divergence flags: 17 bytes per scenario, the only
per-scenario memory of the client (17 MB at the 10^6 cap); the same columns give the histogram of
the final error and the worst scenarios to record for the figures.
"""
from __future__ import annotations

import math

import numpy as np

from .metrics import JUMP

ROBUST = ("paper", "sampled")


def _max(a: float, x: np.ndarray) -> float:
    """Running max that propagates NaN like np.max over the whole column would."""
    return float(np.max(np.append(x, a))) if len(x) else a


def _finite(v):
    return v if v is not None and math.isfinite(v) else None


class Tally:
    """One (regressor, robust) row of the summary, fed batch by batch in any order."""

    def __init__(self, n: int, regressor: str | None = None, robust: str | None = None):
        self.n, self.regressor, self.robust = n, regressor, robust
        self.rms_e1, self.max_e1 = np.full(n, np.nan), np.full(n, np.nan)
        self.diverged = np.ones(n, dtype=bool)
        self.counts = dict.fromkeys(("seen", "chattering", "saturated", "diverged", "outside"), 0)
        self.ratio_max = self.v_max = None       # None until a live scenario gave a value

    def add(self, res: dict) -> None:
        ids = res["id"]
        dead = res["diverged"].astype(bool)
        alive = ~dead
        self.rms_e1[ids], self.max_e1[ids], self.diverged[ids] = res["rms_e1"], res["max_e1"], dead
        c = self.counts
        c["seen"] += len(ids)
        c["chattering"] += int(np.count_nonzero(res["chattering"] >= 1))
        c["saturated"] += int(np.count_nonzero(res["saturated"] >= 1))
        c["diverged"] += int(dead.sum())
        c["outside"] += int(res["outside_bound"].sum())
        if alive.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = res["limsup_s"][alive] / res["bound_s"][alive]
            self.ratio_max = _max(-math.inf if self.ratio_max is None else self.ratio_max, ratio)
            self.v_max = _max(-math.inf if self.v_max is None else self.v_max, res["max_v"][alive])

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
        """The summary row: counts over all scenarios (chattering and saturated: at least one such sample
        before the end or divergence), statistics over the live ones; None where no live scenario
        gives a value (never NaN in JSON)."""
        if self.counts["seen"] != self.n:
            raise RuntimeError(f"summary of {self.counts['seen']} of {self.n} scenarios")
        live = self.live()
        c = self.counts
        return {"regressor": self.regressor, "robust": self.robust,
                "scenarios": self.n, "seconds": seconds, "scenarios_per_s": self.n / seconds if seconds > 0 else None,
                "chattering_scenarios": c["chattering"], "saturated_scenarios": c["saturated"],
                "diverged": c["diverged"], "outside_bound": c["outside"],
                "worst_ratio_limsup_to_bound": _finite(self.ratio_max),
                "rms_e1_median": _finite(float(np.median(self.rms_e1[live], overwrite_input=True)))
                if len(live) else None,          # (the indexing copies: the median may reorder the copy)
                "max_e1_p99": _finite(float(np.percentile(self.max_e1[live], 99, overwrite_input=True)))
                if len(live) else None,
                "max_v_max": _finite(self.v_max)}


def summarize(cols: dict, seconds: float, regressor: str | None = None, robust: str | None = None) -> dict:
    """The summary row of complete result columns (a Tally fed them in one batch)."""
    t = Tally(len(cols["id"]), regressor, robust)
    t.add({**cols, "id": np.arange(len(cols["id"]))})
    return t.row(seconds)


def _fmt(x, spec: str) -> str:
    return "n/a" if x is None else format(x, spec)


def summary_md(rows: list[dict], name: str, v_max: float = math.inf) -> str:
    """The table of the rows (one per regressor and robust term) and, for each regressor run with both
    robust terms, one line comparing them. v_max: the valve limit counted as saturation (inf: none)."""
    sat = (f"|v| >= PAM_FTC_V_MAX = {v_max:.6g} V" if math.isfinite(v_max)
           else "not counted, [actuator] saturate = false")
    lines = [f"Fault campaign of {name}: lim sup |s| against each scenario's Theorem 1 bound (23); for the "
             "'sampled' robust term, (23) with kappa (eps_v + eps_w) in place of kappa eps_v in mu2 (31). "
             f"Chattering: v reverses sign on two consecutive samples with jumps > {JUMP:g} V; saturated: {sat}. "
             "Chattering and saturated scenarios have at least one such sample.", "",
             "| regressor | robust | scenarios | s/run | scenarios/s | chattering | saturated | diverged "
             "| outside (23) | worst lim sup s/bound | median RMS e1 [rad] | p99 max e1 [rad] | max v [V] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in rows:
        lines.append(f"| {s['regressor']} | {s['robust']} | {s['scenarios']} | {_fmt(s['seconds'], '.1f')} "
                     f"| {_fmt(s['scenarios_per_s'], '.0f')} | {s['chattering_scenarios']} "
                     f"| {s['saturated_scenarios']} | {s['diverged']} | {s['outside_bound']} "
                     f"| {_fmt(s['worst_ratio_limsup_to_bound'], '.3g')} "
                     f"| {_fmt(s['rms_e1_median'], '.3g')} | {_fmt(s['max_e1_p99'], '.3g')} "
                     f"| {_fmt(s['max_v_max'], '.3g')} |")
    compared = []
    for reg in dict.fromkeys(s["regressor"] for s in rows):
        by = {s["robust"]: s for s in rows if s["regressor"] == reg}
        if set(ROBUST) <= set(by):
            p, q = by["paper"], by["sampled"]
            compared.append(f"- {reg} regressor, sampled: {q['chattering_scenarios']} chattering scenarios against "
                            f"{p['chattering_scenarios']} (paper), {q['outside_bound']} outside the bound against "
                            f"{p['outside_bound']}, {q['diverged']} diverged against {p['diverged']}.")
    if compared:
        lines += ["", "Both robust terms on the same scenarios:", *compared]
    return "\n".join(lines) + "\n"


def label(key: tuple[str, str]) -> str:
    """A results key (regressor, robust) as the figures write it."""
    return f"{key[0]} regressor, {key[1]} robust term"
