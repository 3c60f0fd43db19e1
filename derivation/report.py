"""Write generated/derivation/report.md and report.json: deterministic, atomic, read beside the paper."""
from __future__ import annotations

import difflib
import json
from collections import Counter
from pathlib import Path

from .checks import STATUSES, Check, Context
from .params import Params, unit_text
from .schema import SECTIONS, keys_of
from .sampled import sampled_loop_values
from .scenario import ScenarioValues
from .report_sections import (emulation_section, feasibility_section, feasibility_values, noise_values,
                              plant_section, plant_values, remedy_text)
from .sensitivity import DISTURBANCE_READINGS, sensitivity_values
from .status_changes import changes_section

# What each status means (report.md's header, the README and report.json's schema say the same).
STATUS_DOCS = {
    "verified": "holds as printed, and is what the derivation gives",
    "looser": "an inequality that holds as printed but is not the tight one the derivation gives (`derived`)",
    "erratum": "false as printed; `corrected` is the form the toolkit uses",
    "assumption": "the math cannot decide (a value the paper does not print), with the reason",
}
assert tuple(STATUS_DOCS) == STATUSES

# The units of p's entries: phi = [e2, x1, 1] ('paper') or [e2, x1, x2d'] ('reference'), p^T phi in V.
P_UNITS = {"paper": "V s/rad, V/rad, V", "reference": "V s/rad, V/rad, V s^2/rad"}

# Every entry of report.json's "values", with its meaning and unit (documented in report.md).
# Units: rad is kept where it reads naturally (rad = 1 in the dimensional check, tests/test_units.py);
# ||x|| = sqrt(x1^2 + x2^2) adds rad and rad/s, so it is read in rad with x2 taken per 1 s.
VALUE_DOCS = {
    "omega1": ("\\omega_1", "coefficient of x1 in (7), derived (5)", "1/s^2"),
    "omega2": ("\\omega_2", "input gain of (7), derived (5)", "1/(V s^2)"),
    "omega2_printed": ("\\omega_2^{\\mathrm{printed}}", "as printed in (5), k0 = c0: with u0 (V) where c_u (V/V) "
                       "belongs its unit is 1/s^2, not an input gain's 1/(V s^2)", "1/s^2"),
    "eta": ("\\eta", "rho_min omega2, the control direction (13)", "1/(V s^2)"),
    "kappa": ("\\kappa", "Lemma 1's constant W(1/e), exact value", "1"),
    "kappa_printed": ("0.2785", "Lemma 1's constant as printed", "1"),
    "beta": ("\\beta", "sup (rho - rho_min)/rho_min (16)", "1"),
    "phi": ("\\phi", "the additive fault drawn for this scenario (6)", "V"),
    "regressor": ("", "the params file's regressor, for which the next entries are given", ""),
    "lambda0": ("\\lambda_0", "constant term of the bound (14)", "V"),
    "lambda1": ("\\lambda_1", "||x|| term of the bound (14) (||x|| read in rad, x2 per 1 s)", "V/rad"),
    "lambda2": ("\\lambda_2", "||x||^2 term of the bound (14)", "V/rad^2"),
    "p": ("p", "the true parameter vector of (13), corrected, constant", "per entry"),
    "mu1": ("\\mu_1", "decay rate of (30)-(31)", "1/s"),
    "mu2": ("\\mu_2", "offset of (30)-(31), derived (h2/2)|G|^2, kappa = W(1/e) (unit of V2 = s^2/(2 eta) per s)",
            "V rad^2/s"),
    "mu2_printed": ("\\mu_2^{\\mathrm{printed}}", "offset as printed, h2|G|^2, 0.2785", "V rad^2/s"),
    "s_bound": ("\\sqrt{2\\eta\\mu_2/\\mu_1}", "Theorem 1's bound (23) on lim sup |s|", "rad/s"),
    "s_bound_printed": ("", "the same with the printed mu2", "rad/s"),
    "bounds": ("", "the last eight entries for both regressors, 'reference' and 'paper'", ""),
    "sampled_loop": ("", "the sampled loop's numbers (section below)", ""),
    "sensitivity": ("", "the paper's file only (else null): eps0's admissible range, the valve range and Theorem 1's "
                        "numbers under each reading (section below)", ""),
    "plant": ("", "the plant's d_s reading (includes_damping; damping_rate b_v/J in 1/s), eps_max and the admissible "
                  "eps0 (1), the reachable angle and the operating range of b (rad) (section below)", ""),
    "feasibility": ("", "need, limit and margin of each valve limit, V (section below)", ""),
    "noise": ("", "the gain from x2 noise to v near s = 0, V s/rad, at the g's (V) named (section below)", ""),
}

# Units of the sampled-loop table's entries (its section below), checked like VALUE_DOCS.
SAMPLED_UNITS = {"b": "1/(V s^2)", "ts_b_gamma0": "1", "g_crit": "V", "g_crit_sustained": "V", "g_cap": "V",
                 "g_crit_sampled": "V",
                 "ts_max": "s", "eps_v_min": "V rad/s", "eps_w": "V rad/s", "eps_v": "V rad/s"}


_NESTED = ("bounds", "sampled_loop", "sensitivity", "plant", "feasibility", "noise")   # tables of their own


def value_unit(key: str, regressor: str) -> str:
    """The unit of a values entry as the report prints it (p's depends on the regressor)."""
    return P_UNITS[regressor] if key == "p" else VALUE_DOCS[key][2]

def units(params: Params) -> list[tuple[str, str]]:
    """The unit of every key with one (derivation/schema.py), in the file's length unit. With lengths in cm
    the force fit's and the pressure's units are only those of the file's own set (the paper prints none)."""
    sc = params.scenario
    unset = "unit not printed" if sc.paper_section5 else "in the file's unit set, lengths in cm"
    in_cm = {"c0": f"pressure per volt ({unset})", "c1": f"force per pressure ({unset})",
             "c2": f"force per pressure ({unset})", "c3": f"force per pressure ({unset})", "c4": f"force ({unset})"}
    rows = []
    for name, cls in SECTIONS.items():
        for fname, (k, _) in keys_of(cls).items():
            if k.unit == "-":
                continue
            text = in_cm[fname] if name == "physical" and sc.length_unit != "m" and fname in in_cm \
                else unit_text(k.unit, sc.length_unit)
            if (name, fname) == ("physical", "J") and sc.paper_section5:
                text += " (printed 'Kg.cm')"
            rows.append((f"{name}.{fname}", text))
    return rows


def defaults_section(params: Params) -> list[str]:
    """One line per key the file leaves out: the value this run used, and where it came from."""
    lines = ["", "## Defaults used", ""]
    if not params.defaults:
        return lines + ["The file gives every key; no default was used."]
    lines += [f"The file leaves out {len(params.defaults)} key(s) (`python -m derivation --template --params F` "
              "shows each with its meaning); this run used:", ""]
    return lines + [f"- {line}" for line in default_lines(params)]


def defaults_json(params: Params) -> list[dict]:
    """The keys the file leaves out: {key, value as TOML spells it (null: none), where it came from}."""
    from .template import literal
    return [{"key": k, "value": None if why.startswith("none") else literal(v), "from": why}
            for k, v, why in params.defaults]


def default_line(d: dict) -> str:
    """"used default KEY = VALUE (where from)" for one entry of defaults_json (report, summaries)."""
    if d["value"] is None:
        return f"used default {d['key']} = {d['from']}"
    return f"used default {d['key']} = {d['value']}" + ("" if d["from"] == "default" else f" ({d['from']})")


def default_lines(params: Params) -> list[str]:
    return [default_line(d) for d in defaults_json(params)]


def defaults_block(entries: list[dict]) -> list[str]:
    """The summaries' lines for defaults_json's entries: a heading and one line per key (none: none)."""
    if not entries:
        return []
    return ["", "Defaults used (keys the params file leaves out):", ""] + [f"- {default_line(d)}" for d in entries]


def _bound_dict(b) -> dict:
    return {"lambda0": b.G[0], "lambda1": b.G[1], "lambda2": b.G[2], "p": list(b.p), "mu1": b.mu1,
            "mu2": b.mu2, "mu2_printed": b.mu2_printed, "s_bound": b.s_bound, "s_bound_printed": b.s_bound_printed}


def values_dict(ctx: Context) -> dict:
    """The numeric results, top level for the params file's regressor, 'bounds' for both."""
    v: ScenarioValues = ctx.values
    regressor = ctx.params.controller.regressor
    out = {"omega1": v.omega1, "omega2": v.omega2, "omega2_printed": v.omega2_printed, "eta": v.eta,
           "kappa": v.kappa, "kappa_printed": 0.2785, "beta": v.beta, "phi": v.phi, "regressor": regressor}
    out.update(_bound_dict(v.bounds[regressor]))
    out["bounds"] = {k: _bound_dict(b) for k, b in sorted(v.bounds.items())}
    out["sampled_loop"] = sampled_loop_values(ctx.params, v).as_dict()
    out["sensitivity"] = sensitivity_values(ctx.params)
    out["plant"] = plant_values(ctx)
    out["feasibility"] = feasibility_values(ctx)
    out["noise"] = noise_values(ctx)
    return out


def report_json(ctx: Context, checks: list[Check]) -> str:
    doc = {"checks": [{"id": c.id, "equation": c.equation, "claim": c.claim, "status": c.status, "detail": c.detail,
                       "paper": c.paper, "derived": c.derived, "corrected": c.corrected,
                       "assumption": c.assumption, "holds_for": c.holds_for, "remedy": c.remedy} for c in checks],
           "values": values_dict(ctx), "defaults_used": defaults_json(ctx.params),
           "plausibility": [{"name": w.name, "keys": list(w.keys), "text": w.text} for w in _plausibility(ctx)]}
    return json.dumps(doc, indent=2, ensure_ascii=True) + "\n"


def _plausibility(ctx: Context) -> list:
    from .plausibility import plausibility
    return plausibility(ctx.params, ctx.values)


def plausibility_section(ctx: Context) -> list[str]:
    """The warnings every CLI prints before a run (derivation/plausibility.py), for the report's reader."""
    found = _plausibility(ctx)
    lines = ["", "## Plausibility", ""]
    if not found:
        return lines + ["No plausibility warning: the file's numbers pass every check of derivation/plausibility.py."]
    lines += [f"{len(found)} warning(s), not errors (`--strict` makes every CLI exit 3 on them):", ""]
    return lines + [f"- {w.text}" for w in found]


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.6g}"
    if isinstance(x, list):
        return "[" + ", ".join(_fmt(e) for e in x) + "]"
    return str(x)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _math(latex: str) -> str:
    return f"${latex}$" if latex else ""


def sampled_loop_section(sl: dict) -> list[str]:
    """## Sampled loop: the sample-rate condition of the firmware step for this file (checks "Sampled loop",
    "Lemma 1 (eps_s)", "Theorem 1 (sampled)"); the same numbers are report.json's values["sampled_loop"]."""
    def num(x) -> str:
        return "undefined" if x is None else _fmt(x)
    u = SAMPLED_UNITS
    lines = [
        "", "## Sampled loop (firmware step at ts)", "",
        f"The step runs every $t_s$ = {num(sl['ts'])} s with $v$ held (zero-order hold). Linearized at $s = 0$, "
        "one sample contracts $s$ without a sign flip, for every $\\rho \\in [\\rho_{\\min}, \\bar\\rho]$, iff "
        "$t_s b(\\gamma_0 + (\\hat{\\mathcal{G}}^Tw)^2/\\varepsilon) \\leq 1$ with $b = \\bar\\rho\\omega_2$ for (7); the "
        "toolkit's $b$ is $\\bar\\rho\\sup\\partial\\dot x_2/\\partial u$ of (1)-(4), which covers both plants; "
        "$\\varepsilon = \\varepsilon_v$ for `robust = \"paper\"`, $\\varepsilon_s = \\varepsilon_v + "
        "\\min(2t_sb(\\hat{\\mathcal{G}}^Tw)^2, \\varepsilon_w)$ for `robust = \"sampled\"` "
        f"(this file: `robust = \"{sl['robust']}\"`, $\\varepsilon_w$ = {num(sl['eps_w'])} {u['eps_w']}). "
        "Numbers in report.json under `sampled_loop`.",
        "", "| key | value | meaning | unit |", "|---|---|---|---|",
        f"| `b` | {num(sl['b'])} | $\\bar\\rho\\sup\\partial\\dot x_2/\\partial u$ of (1)-(4) over the operating range, "
        f"$\\bar\\rho$ = `rho_bar` = {num(sl['rho_bar'])} | {u['b']} |",
        f"| `ts_b_gamma0` | {num(sl['ts_b_gamma0'])} | $t_sb\\gamma_0$, the feedback's share of the loop gain | "
        f"{u['ts_b_gamma0']} |",
        f"| `sampled_condition_holds` | {'yes' if sl['sampled_condition_holds'] else 'no'} | $t_sb\\gamma_0 \\leq 1/2$: "
        "the widening alone keeps the condition up to `g_cap` and on to `g_crit_sampled` | |",
        f"| `g_crit` | {num(sl['g_crit'])} | largest $|\\hat{{\\mathcal{{G}}}}^Tw|$ for `robust = \"paper\"` "
        f"($\\varepsilon_v$ = {num(sl['eps_v'])} {u['eps_v']}) | {u['g_crit']} |",
        f"| `g_crit_sustained` | {num(sl['g_crit_sustained'])} | where the per-sample loop gain k reaches 2 "
        f"(`robust = \"paper\"`): above it the alternation is sustained | {u['g_crit_sustained']} |",
        f"| `g_cap` | {num(sl['g_cap'])} | where $2t_sb(\\hat{{\\mathcal{{G}}}}^Tw)^2$ reaches $\\varepsilon_w$ | {u['g_cap']} |",
        f"| `g_crit_sampled` | {num(sl['g_crit_sampled'])} | largest $|\\hat{{\\mathcal{{G}}}}^Tw|$ for `robust = \"sampled\"` | "
        f"{u['g_crit_sampled']} |",
        "", "Largest $t_s$ and smallest $\\varepsilon_v$ (`robust = \"paper\"`) at $g = |\\hat{\\mathcal{G}}^Tw|$ = "
        "`g_crit` times 1 (the file's own $t_s$, $\\varepsilon_v$) and 10 (`at_g`):",
        "", f"| g / g_crit | g [{u['g_crit']}] | ts_max [{u['ts_max']}] | eps_v_min [{u['eps_v_min']}] |",
        "|---|---|---|---|",
    ]
    lines += [f"| {r['g_over_g_crit']} | {num(r['g'])} | {num(r['ts_max'])} | {num(r['eps_v_min'])} |" for r in sl["at_g"]]
    lines += ["", "Theorem 1 for the continuous-time law with each width (`bounds`): $\\mu_{2,s} = \\mu_2 + "
              "\\kappa\\varepsilon_w$ at the cap's worst case, $\\mu_1$ unchanged; not a guarantee of the sampled loop "
              "(below).",
              "", "| regressor | mu2 (eps_v) | bound (23) (eps_v) | mu2 (eps_s, cap) | bound (23) (eps_s, cap) |",
              "|---|---|---|---|---|"]
    lines += [f"| {reg} | {num(b['mu2'])} | {num(b['s_bound'])} | {num(b['mu2_sampled'])} | {num(b['s_bound_sampled'])} |"
              for reg, b in sl["bounds"].items()]
    if sl["null_reasons"]:
        lines += [""] + [f"- `{k}` is null: {_cell(why)}" for k, why in sl["null_reasons"].items()]
    return lines


def count_line(checks: list[Check]) -> str:
    """'N checks: a verified, b looser, c errata, d assumptions' (the console's and the report's summary)."""
    n = Counter(c.status for c in checks)
    return (f"{len(checks)} checks: {n['verified']} verified, {n['looser']} looser, {n['erratum']} errata, "
            f"{n['assumption']} assumptions")


def theorem1_section(vals: dict, checks: list[Check]) -> list[str]:
    """## Theorem 1: the bound (23) with the printed (30)-(31) beside the tight form the derivation gives."""
    u = VALUE_DOCS
    looser = ", ".join(dict.fromkeys(c.equation if not c.equation[0].isdigit() else f"({c.equation})"
                                     for c in checks if c.status == "looser"))
    lines = ["", "## Theorem 1: printed and tight bound", "",
             "The printed (30)-(31) use Lemma 1's 0.2785 and $h_2\\|\\mathcal{G}\\|^2$; the derivation gives "
             "$\\kappa = W(1/e)$ and $(h_2/2)\\|\\mathcal{G}\\|^2$: the tight form of the same steps, with the "
             f"bound (14) as the paper chooses it. Both bounds hold (status `looser` at {looser}); the tight one is "
             "smaller. For the paper's regressor $p_3 := 0$ and "
             "$|\\dot x_{2,d}|/\\eta$ is in $\\lambda_0$ (erratum at (27)).", "",
             f"| regressor | `lambda0` [{u['lambda0'][2]}] | `mu1` [{u['mu1'][2]}] | `mu2_printed` [{u['mu2'][2]}] | "
             f"`mu2` (tight) [{u['mu2'][2]}] | `s_bound_printed` [{u['s_bound'][2]}] | `s_bound` (tight) "
             f"[{u['s_bound'][2]}] |", "|---|---|---|---|---|---|---|"]
    for reg, b in vals["bounds"].items():
        lines.append(f"| {reg} | " + " | ".join(_fmt(b[k]) for k in ("lambda0", "mu1", "mu2_printed", "mu2",
                                                                     "s_bound_printed", "s_bound")) + " |")
    return lines


def sensitivity_section(sv: dict | None) -> list[str]:
    """## What the verdicts rest on (the paper's file): eps0, the reading of d_v, the units reading."""
    if sv is None:
        return []
    u = VALUE_DOCS
    lines = ["", "## What the verdicts rest on: eps0, d_v and the units", "",
             f"The paper prints neither eps0 (this file assumes {_fmt(sv['eps0'])}) nor what its disturbance "
             "'d_v' is, and it prints J as '10 Kg.cm'. Admissible eps0: "
             f"{sv['eps0_admissible']} (both contraction ratios in [0, 1) along the reference). "
             "Numbers in report.json under `sensitivity`.", "",
             "Readings of d_v: " + "; ".join(f"`{k}`: {v}" for k, v in DISTURBANCE_READINGS.items()) + ".", "",
             "The valves along the reference: max $|u_{ff}|$ at the file's eps0 against $u_{max}$, and the admissible "
             "eps0 for which the feedforward fits:", "",
             "| units | d_v read as | max abs(u_ff) [V] | u_max [V] | threshold eps0 | fits for eps0 in | saturates for |",
             "|---|---|---|---|---|---|---|"]
    for r in sv["valve"]:
        th = ", ".join(f"{x:.4g}" for x in r["thresholds"]) or "none"
        lines.append(f"| {r['units']} | `{r['disturbance']}` | {_fmt(r['u_ff_max'])} | {_fmt(r['u_max'])} | {th} | "
                     f"{r['fits']} | {r['fails']} |")
    lines += ["", f"Theorem 1 ({sv['regressor']} regressor) under each units reading ('cm': lengths in cm, J in kg cm^2, "
              "as the file; 'SI': the same printed numbers with lengths in m, J in kg m^2) at the ends of the admissible "
              "eps0, the file's value and the valve threshold:", "",
              f"| units | eps0 | at | `omega1` [{u['omega1'][2]}] | `omega2` [{u['omega2'][2]}] | `eta` [{u['eta'][2]}] | "
              f"`mu2` [{u['mu2'][2]}] | `s_bound` [{u['s_bound'][2]}] | `s_bound_printed` [{u['s_bound'][2]}] |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in sv["theorem1"]:
        lines.append(f"| {r['units']} | {r['eps0']:.4g} | {r['label']} | " + " | ".join(
            _fmt(r[k]) for k in ("omega1", "omega2", "eta", "mu2", "s_bound", "s_bound_printed")) + " |")
    return lines


def report_md(ctx: Context, checks: list[Check]) -> str:
    name = Path(ctx.params.path).name
    vals = values_dict(ctx)
    regressor = ctx.params.controller.regressor
    lines = [
        "<!-- generated by `python -m derivation` (make verify); do not edit -->",
        "# Derivation report",
        "",
        f"Paper: Ma, Yan, Zhao, Ji, *Robust adaptive control approach for pneumatic artificial muscle "
        f"system with actuator faults*. Scenario: {ctx.params.scenario.name}. Params: `{name}` "
        f"(SHA-256 `{ctx.params.sha256}`).",
        "",
        f"**{count_line(checks)}.** Each printed claim is compared with what SymPy derives "
        "from the physical model (1)-(4): an equality is verified when the difference simplifies to 0; "
        "an inequality is proved symbolically or sampled densely (seeded, tolerance stated in the check).",
        "",
        "Statuses: " + "; ".join(f"**{k}**: {v}" for k, v in STATUS_DOCS.items()) + ". A verdict that rests on "
        "a value the paper does not print, or on a units reading, names it (`assumption` in report.json) and "
        "the range of it over which the verdict holds (`holds_for`), computed from the params file.",
        "",
        "## What the toolkit uses",
        "",
        "- Plant: eq (7) with the derived $\\omega_1, \\omega_2$ (erratum at (5)); the nonlinear plant is "
        "(1)-(4) with $J\\ddot\\theta + b_v\\dot\\theta + d = (F_1 - F_2)r$ (erratum at (1)).",
        "- Robust term (20) with $\\tanh$, in every variant (the printed $\\tan$ breaks Lemma 1).",
        "- Regressor: the paper's $\\varphi = [e_2, x_1, 1]^T$ by default (`regressor = \"paper\"`); "
        "the corrected $\\varphi = [e_2, x_1, \\dot x_{2,d}]^T$, for which $p$ is constant and Theorem 1 "
        "holds as proved, with `regressor = \"reference\"` (erratum at (27)).",
        "- Theorem 1's numbers: derived $\\mu_2$ with $(h_2/2)\\|\\mathcal{G}\\|^2$ and $\\kappa = W(1/e)$; "
        "for the paper's regressor, $p_3 := 0$ and $|\\dot x_{2,d}|/\\eta$ moves into $\\lambda_0$.",
        "",
        "## Values for this params file",
        "",
        "| key in report.json | symbol | value | meaning | unit |",
        "|---|---|---|---|---|",
    ]
    for key, (sym, meaning, _) in VALUE_DOCS.items():
        shown = "see report.json" if key in _NESTED else _fmt(vals[key])
        lines.append(f"| `{key}` | {_math(sym)} | {shown} | {_cell(meaning)} | {value_unit(key, regressor)} |")
    lines += theorem1_section(vals, checks)
    lines += sampled_loop_section(vals["sampled_loop"])
    lines += emulation_section(vals["sampled_loop"], vals["noise"], ctx)
    lines += plant_section(vals["plant"])
    lines += feasibility_section(vals["feasibility"])
    lines += sensitivity_section(vals["sensitivity"])
    from .cli import is_reference
    lines += changes_section(checks, is_reference(ctx.params))
    lines += ["", "## Errata", "", "Claims false as printed. A remedy is the params setting the corrected form "
              "recommends (report.json `remedy`), run in the loop by tests/test_remedies.py.", "",
              "| eq | printed | corrected | remedy | explanation |", "|---|---|---|---|---|"]
    lines += [f"| {c.equation} | {_cell(_math(c.paper))} | {_cell(_math(c.corrected))} | {_cell(remedy_text(c))} | "
              f"{_cell(c.detail)} |" for c in checks if c.status == "erratum"]
    lines += ["", "## Looser than derived", "", "True as printed, but not the tight form the derivation gives.", "",
              "| eq | printed | tight (derived) | explanation |", "|---|---|---|---|"]
    lines += [f"| {c.equation} | {_cell(_math(c.paper))} | {_cell(_math(c.derived))} | {_cell(c.detail)} |"
              for c in checks if c.status == "looser"]
    lines += ["", "## Verdicts that rest on an assumption", "",
              "| eq | status | claim | rests on | holds for |", "|---|---|---|---|---|"]
    lines += [f"| {c.equation} | {c.status} | {_cell(c.claim)} | {_cell(c.assumption)} | {_cell(c.holds_for)} |"
              for c in checks if c.holds_for]
    lines += ["", "## Every check, in the paper's order", ""]
    first: dict[str, int] = {}
    for c in checks:                        # one heading per equation: later modules' checks join it
        first.setdefault(c.equation, len(first))
    current = None
    for c in sorted(checks, key=lambda c: first[c.equation]):
        if c.equation != current:
            current = c.equation
            title = f"Eq. ({current})" if current[0].isdigit() else current
            if current == "Scenario":
                title = f"Scenario: {ctx.params.scenario.name}"
            lines += [f"### {title}", ""]
        lines.append(f"- **{c.status}** — {c.claim} (`{c.id}`)")
        if c.paper:
            lines.append(f"  - printed: {_math(c.paper)}")
        if c.derived:
            lines.append(f"  - {'tight (derived)' if c.status == 'looser' else 'derived'}: {_math(c.derived)}")
        lines.append(f"  - {c.detail}")
        if c.assumption:
            lines.append(f"  - rests on: {c.assumption}" + (f"; holds for: {c.holds_for}" if c.holds_for else ""))
        if c.remedy is not None:
            lines.append(f"  - remedy: {remedy_text(c)}")
    lines += plausibility_section(ctx) + defaults_section(ctx.params)
    lines += ["", "## Units", "", "| parameter | unit |", "|---|---|"]
    lines += [f"| {k} | {_cell(u)} |" for k, u in units(ctx.params)]
    return "\n".join(lines) + "\n"


def diff_against_disk(files: dict[Path, str | bytes], label=lambda p: p.name) -> list[str]:
    """Unified diff of each rendered text against the file on disk (a missing file diffs as empty); a
    file given as bytes (a figure) is compared byte for byte and reported in one line."""
    lines: list[str] = []
    for path, text in files.items():
        if isinstance(text, bytes):
            if not path.exists() or path.read_bytes() != text:
                lines.append(f"Binary files committed/{label(path)} and regenerated/{label(path)} differ\n")
            continue
        old = path.read_text(encoding="utf-8") if path.exists() else ""
        if old != text:
            lines += difflib.unified_diff(old.splitlines(keepends=True), text.splitlines(keepends=True),
                                          f"committed/{label(path)}", f"regenerated/{label(path)}")
    return lines


def write_atomic(files: dict[Path, str | bytes], tool: str = "pam-ftc") -> None:
    """Publish files (text, or bytes such as a PNG) that share one folder as one all-or-nothing set:
    staged, 0644, fsynced, then renamed in under the folder's lock (derivation.publish)."""
    from .publish import publishing, put
    parents = {Path(path).parent for path in files}
    if len(parents) != 1:
        raise ValueError(f"write_atomic: the files of one set share one folder, got {sorted(map(str, parents))}")
    parent = parents.pop()
    with publishing(parent, [], tool, files=[Path(path).name for path in files]) as stage:
        for path, data in files.items():
            put(stage[Path(path).name], data)
