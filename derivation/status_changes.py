"""Status changes against the previous committed report of params/paper.toml.

derivation/previous_statuses.json is a committed record, made once from the report.json of the
commit it names (id, equation, claim, status of every check), so the table is deterministic and does
not depend on git. ``changes`` lists every check whose status differs from that record: changed,
new (absent from it) and removed (absent now), each with its reason (REASONS, by check id).
"""
from __future__ import annotations

import json
from pathlib import Path

from .checks import Check

RECORD = Path(__file__).with_name("previous_statuses.json")

# Why each check's status differs from the record (by id); every differing check has an entry (tested).
REASONS = {
    "actuator_feasibility:2": "new: the valves' reach (u_l_max - u_l_min)/(2 c_u), necessary for tracking in any loop, "
                              "with its margin; its verdict rests on eps0 and the readings like the linear range's",
    "actuator_feasibility:3": "new: the clamp on v (saturate = true) checked at the worst case over the fault range; "
                              "its corrected form replaces the earlier 'saturate' remedy, which diverges in the loop",
    "actuator_anti_windup:3": "new: what the clamp does to Theorem 1's proof (uncancelled terms and the deficit "
                              "(rho omega2/eta) s (sat v - v)): saturate = true is a heuristic without a guarantee",
    "sampled_input_gain:0": "new: the input gain d(x2')/du of (1)-(4), derived",
    "sampled_input_gain:1": "new: (5)'s rho_bar omega2 understates the input gain of (1)-(4) when c1 > 0; b is now "
                            "the supremum over the operating range",
    "sampled_chattering_thresholds:0": "new: the thresholds k > 1 (a sign flip) and k > 2 (sustained alternation)",
    "eq21_22_leakage_per_sample:0": "new: the leakage factor of (21)-(22) per sample in (0, 1), for every file",
    "sampled_v2_per_sample:0": "new: one sample of (21)-(22) in V2 and why no explicit ts bound follows",
    "sampled_noise_gain:0": "new: the gain from x2 noise to v near s = 0; the paper's width eps_v lets it grow like "
                            "(G_hat^T w)^2/eps_v",
}


def load_record(path: Path = RECORD) -> dict:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def changes(checks: list[Check], record: dict | None = None) -> list[dict]:
    """Rows {id, equation, claim, before, now, reason} for every check whose status differs from the
    record's (before None: new; now None: removed), in the current report's order, removed ones last."""
    record = record or load_record()
    before = {r["id"]: r for r in record["checks"]}
    now = {c.id: c for c in checks}
    rows = [{"id": c.id, "equation": c.equation, "claim": c.claim, "before": before[c.id]["status"] if c.id in before
             else None, "now": c.status, "reason": REASONS.get(c.id, "")}
            for c in checks if c.id not in before or before[c.id]["status"] != c.status]
    rows += [{"id": i, "equation": r["equation"], "claim": r["claim"], "before": r["status"], "now": None,
              "reason": REASONS.get(i, "")} for i, r in before.items() if i not in now]
    return rows


def changes_section(checks: list[Check], reference: bool) -> list[str]:
    """## Status changes: the table for params/paper.toml; for another file, why there is none."""
    lines = ["", "## Status changes since the previous report", ""]
    if not reference:      # the record is of the committed reference file, whose scenario this report must not name
        return lines + [f"The record of previous statuses (derivation/{RECORD.name}) is of the committed reference "
                        "report; this file has none to compare with."]
    rec = load_record()
    rows = changes(checks, rec)
    lines += [f"Against {rec['source']} (recorded in derivation/{RECORD.name}): {len(rows)} check(s) with a "
              "different status (— : absent).", "",
              "| id | eq | claim | before | now | reason |", "|---|---|---|---|---|---|"]
    lines += [f"| `{r['id']}` | {r['equation']} | {_cell(r['claim'])} | {r['before'] or '—'} | {r['now'] or '—'} | "
              f"{_cell(r['reason'])} |" for r in rows]
    return lines


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")
