"""Failure attribution: which drawn parameter a campaign's failures follow.

For every drawn parameter (campaign_draw.DRAWN: initial state, reference, disturbance scale, the fault
profiles' own numbers) the range it is drawn from is cut into ten deciles of equal width (the draws
are uniform, so each holds about a tenth of the scenarios that use the parameter), and the profile
kinds are categories; per decile, and per failure kind, the share of scenarios that failed. A
parameter of a profile (rho_rate of 'exponential', ...) counts only the scenarios of that profile.

A parameter's deciles *differ* by their spread: the highest decile rate minus the lowest, over the
deciles with at least MIN_SCENARIOS scenarios (fewer give rates of 0 or 1 by chance). Per kind the
parameters are ranked by spread; the first one named is the one the failures follow most. A ranking
says where the failures were observed, not why: parameters drawn independently do not mask each
other, but a small campaign's spreads carry sampling noise (each rate is a share of about N/10).

Counts stream: ``Attribution.add`` takes the result batches in any order, so attribution costs a
few hundred numbers per variant, whatever the number of scenarios.
"""
from __future__ import annotations

import dataclasses
import io

import numpy as np

from .campaign_draw import DRAWN, drawn_ranges

DECILES = 10
MIN_SCENARIOS = 10     # a decile with fewer scenarios is shown but does not enter the spread
# failure kinds: (key, label), and what makes a scenario count (at least one such sample, or the flag)
KINDS = (("diverged", "diverged"), ("chattering", "chattering"), ("saturating", "saturating (controller clamp)"),
         ("valve_limited", "valve-limited"), ("contraction", "contraction outside [0, eps_max]"),
         ("outside_bound", "outside (23), continuous-time bound"))
KIND_LABEL = dict(KINDS)


def failures(res: dict) -> np.ndarray:
    """The failure flags of result columns, one row per KINDS entry (bool, kinds x scenarios)."""
    flags = {"diverged": res["diverged"], "chattering": res["chattering"] >= 1, "saturating": res["saturated"] >= 1,
             "valve_limited": res["valve_limited"] >= 1, "contraction": res["contraction_outside"] >= 1,
             "outside_bound": res["outside_bound"]}
    return np.stack([np.asarray(flags[k], dtype=bool) for k, _ in KINDS])


@dataclasses.dataclass(frozen=True)
class Factor:
    """A drawn parameter: decile edges of its range (continuous) or its categories (profile kinds)."""
    name: str
    unit: str = ""
    edges: tuple[float, ...] | None = None
    categories: tuple[str, ...] | None = None

    @property
    def bins(self) -> int:
        return len(self.categories) if self.categories is not None else DECILES

    def index(self, x: np.ndarray) -> np.ndarray:
        """Each value's decile (or category) index, -1 where the scenario does not use it (NaN)."""
        if self.categories is not None:
            lookup = {c: i for i, c in enumerate(self.categories)}
            return np.array([lookup.get(str(v), -1) for v in np.asarray(x).tolist()], dtype=np.int64)
        x = np.asarray(x, dtype=float)
        lo, hi = self.edges[0], self.edges[-1]
        with np.errstate(invalid="ignore"):
            i = np.clip(np.floor((x - lo) / (hi - lo) * DECILES), 0, DECILES - 1)
        return np.where(np.isfinite(x), i, -1).astype(np.int64)

    def describe(self, b: int) -> str:
        """Bin b in the parameter's unit: '[lo, hi) unit' (the last decile closed), or '= category'."""
        if self.categories is not None:
            return f"= {self.categories[b]}"
        lo, hi = self.edges[b], self.edges[b + 1]
        return f"in [{lo:.3g}, {hi:.3g}{']' if b == DECILES - 1 else ')'}" + (f" {self.unit}" if self.unit else "")


def factors(params) -> list[Factor]:
    """The campaign's drawn parameters: the profile lists (when more than one kind) and every DRAWN
    column whose range is not a single value, with the decile edges of that range."""
    c = params.campaign
    out = [Factor(name, categories=tuple(kinds)) for name, kinds in
           (("rho_profile", c.rho_profiles), ("phi_profile", c.phi_profiles)) if len(kinds) > 1]
    ranges = drawn_ranges(c)
    for d in DRAWN:
        lo, hi = ranges[d.column]
        if d.profile is not None and d.profile[1] not in (c.rho_profiles if d.profile[0] == "rho" else c.phi_profiles):
            continue
        if hi > lo:
            out.append(Factor(d.column, d.unit, tuple(np.linspace(lo, hi, DECILES + 1).tolist())))
    return out


class Attribution:
    """Scenario and failure counts per factor bin, fed result batches in any order."""

    def __init__(self, fs: list[Factor]):
        self.factors = fs
        self.n = {f.name: np.zeros(f.bins, dtype=np.int64) for f in fs}
        self.fail = {f.name: np.zeros((len(KINDS), f.bins), dtype=np.int64) for f in fs}
        self.failing = np.zeros(len(KINDS), dtype=np.int64)     # failing scenarios per kind, all of them

    def add(self, res: dict) -> None:
        flags = failures(res)
        self.failing += flags.sum(axis=1)
        for f in self.factors:
            i = f.index(res[f.name])
            used = i >= 0
            self.n[f.name] += np.bincount(i[used], minlength=f.bins)
            for k in range(len(KINDS)):
                self.fail[f.name][k] += np.bincount(i[used & flags[k]], minlength=f.bins)

    def result(self) -> dict:
        """Per factor its bins, scenarios and rates per kind; per kind the ranking by spread (module
        docstring), empty for a kind with no failing scenario. JSON-ready (None for no rate)."""
        out = {"min_scenarios": MIN_SCENARIOS, "failing": {kind: int(m) for (kind, _), m in zip(KINDS, self.failing)},
               "factors": {}, "ranking": {}}
        spreads = {}
        for f in self.factors:
            n = self.n[f.name]
            with np.errstate(divide="ignore", invalid="ignore"):
                rates = self.fail[f.name] / n
            entry = {"unit": f.unit, "bins": [f.describe(b) for b in range(f.bins)], "scenarios": n.tolist(),
                     "rates": {}}
            if f.edges is not None:
                entry["edges"] = list(f.edges)
            for k, (kind, _) in enumerate(KINDS):
                entry["rates"][kind] = [None if m == 0 else float(r) for m, r in zip(n, rates[k])]
                spreads[f.name, kind] = _spread(f, n, rates[k])
            out["factors"][f.name] = entry
        for kind, _ in KINDS:
            failing = out["failing"][kind]
            ranked = [s for f in self.factors if (s := spreads[f.name, kind]) is not None] if failing else []
            out["ranking"][kind] = sorted(ranked, key=lambda s: -s["spread"])      # stable: factor order on ties
        return out


def _spread(f: Factor, n: np.ndarray, rates: np.ndarray) -> dict | None:
    """Highest minus lowest rate over the bins with at least MIN_SCENARIOS scenarios (None: < 2 such)."""
    ok = np.nonzero(n >= MIN_SCENARIOS)[0]
    if len(ok) < 2:
        return None
    lo, hi = ok[np.argmin(rates[ok])], ok[np.argmax(rates[ok])]
    return {"parameter": f.name, "spread": float(rates[hi] - rates[lo]),
            "lowest": {"bin": f.describe(lo), "rate": float(rates[lo]), "scenarios": int(n[lo])},
            "highest": {"bin": f.describe(hi), "rate": float(rates[hi]), "scenarios": int(n[hi])}}


def named_first(attribution: dict, kind: str) -> str | None:
    """The parameter a kind's failures follow most (None: no failing scenario, or no spread > 0)."""
    ranked = attribution["ranking"][kind]
    return ranked[0]["parameter"] if ranked and ranked[0]["spread"] > 0 else None


def worst(attribution: dict, k: int = 2) -> list[tuple[str, float]]:
    """The k distinct parameters with the largest spread over every kind: (name, spread)."""
    best: dict[str, float] = {}
    for ranked in attribution["ranking"].values():
        for s in ranked:
            best[s["parameter"]] = max(best.get(s["parameter"], 0.0), s["spread"])
    return sorted(((p, v) for p, v in best.items() if v > 0), key=lambda pv: -pv[1])[:k]


def attribution_md(rows: list[dict]) -> list[str]:
    """The summary's table: per variant and failure kind, the parameter named first, its lowest and
    highest decile rate with the decile's range, and the next parameter's spread."""
    lines = ["| regressor | robust | kind | failing | parameter | lowest decile rate | highest decile rate "
             "| spread | next (spread) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        a = r.get("attribution")
        if not a:
            continue
        for kind, label in KINDS:
            ranked = a["ranking"][kind]
            if not ranked or ranked[0]["spread"] <= 0:
                continue
            top, nxt = ranked[0], (ranked[1] if len(ranked) > 1 else None)
            lines.append(f"| {r['regressor']} | {r['robust']} | {label} | {a['failing'][kind]} | {top['parameter']} "
                         f"| {_rate(top['lowest'])} | {_rate(top['highest'])} | {top['spread']:.2f} "
                         f"| {nxt['parameter'] + ' (' + format(nxt['spread'], '.2f') + ')' if nxt else 'n/a'} |")
    if len(lines) > 2:
        return lines
    if not any(sum(r["attribution"]["failing"].values()) for r in rows if r.get("attribution")):
        return ["No failing scenario of any kind: nothing to attribute."]
    return [f"No failure rate differs between the deciles of a drawn parameter (deciles need at least {MIN_SCENARIOS} "
            "scenarios each to count)."]


def _rate(b: dict) -> str:
    return f"{100 * b['rate']:.0f} % ({b['scenarios']} scenarios {b['bin']})"


def attribution_figures(rows: list[dict], name: str) -> dict[str, bytes]:
    """attribution.png and .svg: the decile failure rates of the two parameters with the largest spread
    over every variant, one panel each, for the variant where the spread is largest, every kind with
    failures (a figure that says so when no kind's rates differ)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    picks: dict[str, tuple[float, dict]] = {}
    for r in rows:
        a = r.get("attribution")
        for p, spread in (worst(a) if a else []):
            if spread > picks.get(p, (0.0, None))[0]:
                picks[p] = (spread, r)
    chosen = sorted(picks.items(), key=lambda kv: -kv[1][0])[:2]
    with plt.rc_context({"svg.hashsalt": "pam-ftc", "axes.grid": True, "grid.alpha": 0.3}):
        fig, axes = plt.subplots(max(len(chosen), 1), 1, figsize=(7, 3.4 * max(len(chosen), 1)), squeeze=False)
        if not chosen:          # the same files in every set: say so instead
            axes[0, 0].axis("off")
            axes[0, 0].text(0.5, 0.5, "No failure rate differs between the deciles of any drawn parameter",
                            ha="center", va="center")
        for ax, (param, (_, r)) in zip(axes[:, 0], chosen):
            f = r["attribution"]["factors"][param]
            x = np.arange(len(f["bins"]))
            for k, (kind, label) in enumerate(KINDS):      # one colour per kind in every panel
                if r["attribution"]["failing"][kind]:
                    ax.plot(x, [np.nan if v is None else 100 * v for v in f["rates"][kind]], marker="o", color=f"C{k}",
                            label=label)
            if "edges" in f:
                ax.set_xticks(x, [f"{(a + b) / 2:.3g}" for a, b in zip(f["edges"][:-1], f["edges"][1:])], fontsize=8)
                xlabel = f"{param}, decile centre" + (f" [{f['unit']}]" if f["unit"] else "")
            else:
                ax.set_xticks(x, [b.removeprefix("= ") for b in f["bins"]], fontsize=8)
                xlabel = param
            ax.set(xlabel=xlabel, ylabel="failing scenarios [%]", ylim=(-3, 103),
                   title=f"{param}: failure rate per decile ({r['regressor']} regressor, {r['robust']} robust term)")
            ax.legend(fontsize=7)
        fig.suptitle(f"Failure attribution, campaign of {name}", fontsize=10)
        fig.tight_layout()
        out = {}
        for ext, meta in (("png", {"Software": None}), ("svg", {"Date": None, "Creator": None})):
            buf = io.BytesIO()
            fig.savefig(buf, format=ext, bbox_inches="tight", metadata=meta)
            out[f"attribution.{ext}"] = buf.getvalue()
        plt.close(fig)
    return out
