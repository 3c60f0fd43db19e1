"""The paper's Figures 2-6, the fault profile and the adaptive estimates, as PNG and SVG.

Every label comes from the params file and the run: the scenario's name, the sample rate 1/ts,
the simulated horizon, where the sampled loop chattered (or that it did not) and where a run
stopped. The CLI publishes them with the summaries as one set (derivation.publish).
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from derivation.params import Params  # noqa: E402
from derivation.plant import NO_VALVE_RANGE, valve_range, valve_range_declared  # noqa: E402
from derivation.scenario import phi_value, rho_of_t  # noqa: E402

from .metrics import BAND, chattering, errors, rate_label  # noqa: E402
from .sil import reference  # noqa: E402

plt.rcParams.update({"svg.hashsalt": "pam-ftc", "figure.dpi": 110, "axes.grid": True, "grid.alpha": 0.3})
_META = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None}}
NAMES = ("fig2_angle", "fig3_velocity", "fig4_angle_error", "fig5_velocity_error", "fig6_control",
         "faults", "estimates", "valves")


def _save(fig, out: Path, name: str) -> list[Path]:
    paths = []
    try:
        for ext in ("png", "svg"):
            p = out / f"{name}.{ext}"
            fig.savefig(p, format=ext, metadata=_META[ext], bbox_inches="tight")
            paths.append(p)
    finally:
        plt.close(fig)
    return paths


def _stop_note(run: dict, what: str) -> str:
    st = run.get("stopped")
    return f"; {what} stopped at t = {st['t']:.4g} s ({st['reason']})" if st else ""


def _band_entry(params: Params, run: dict, band: float) -> float | None:
    """From when on |e1| stays within the band until the run's end (None: it ends outside)."""
    if not len(run["t"]):
        return None
    e1, _ = errors(params, run)
    outside = np.nonzero(~(np.abs(e1) <= band))[0]
    if not len(outside):
        return 0.0
    return float(run["t"][outside[-1] + 1]) if outside[-1] + 1 < len(e1) else None


def control_zoom(params: Params, sampled: dict, horizon: float, band: float = BAND) -> tuple[float, float, str]:
    """Figure 6's lower panel: the chattering window the run found (with a margin), else the initial
    transient (until the band entry, else the first 10 % of the horizon). Returns (t0, t1, title)."""
    ts, rate = params.simulation.ts, rate_label(params.simulation.ts)
    ch = chattering(sampled)
    if ch["alternations"]:
        a, b = ch["from_s"], ch["until_s"]
        margin = max(0.1 * (b - a), 5 * ts)
        return (0.0 if a <= 2 * margin else a - margin, b + margin,
                f"{ch['alternations']} alternating samples in [{a:.3g}, {b:.3g}] s: the {rate} loop chatters\n"
                "(v alternates in sign every sample)")
    entry = _band_entry(params, sampled, band)
    if entry:
        end, what = entry, f"until |e1| stays within {band:g} rad"
    else:
        end, what = 0.1 * horizon, "first 10 % of the horizon"
    end = max(end, 2 * ts)
    return (0.0, end, f"initial transient, t in [0, {end:.3g}] s ({what}): no chattering found\n"
                      f"(v never alternates in sign on consecutive samples by more than {ch['jump_v']:g} V)")


def section5_figures(params: Params, sampled: dict, continuous: dict, out: Path, title: str,
                     horizon: float | None = None, band: float = BAND) -> list[Path]:
    """Figures 2-6 of the paper from the generated-C run sampled at 1/ts, with the continuous law dashed.

    ``title`` names the variant (plant, regressor); ``horizon`` the run's requested horizon (default:
    the file's). Runs that stopped early, or hold a single sample, are drawn as far as they go."""
    out.mkdir(parents=True, exist_ok=True)
    rate = rate_label(params.simulation.ts)
    horizon = horizon if horizon is not None else params.simulation.horizon
    head = "\n".join(textwrap.wrap(f"{params.scenario.name}: {title}, sampled at {rate}, {horizon:g} s"
                                   + _stop_note(sampled, "generated C") + _stop_note(continuous, "continuous law"),
                                   90))
    t, tc = sampled["t"], continuous["t"]
    ref = np.array([reference(params, x) for x in t]).reshape(-1, 3)
    e1, e2 = errors(params, sampled) if len(t) else (t, t)
    e1c, e2c = errors(params, continuous) if len(tc) else (tc, tc)
    sc = f"generated C, {rate}"
    panels = [
        ("fig2_angle", "Figure 2. Angle trajectory $x_1$", "angle [rad]",
         [(t, sampled["x1"], f"$x_1$ ({sc})", "-"), (tc, continuous["x1"], "$x_1$ (continuous law)", "--"),
          (t, ref[:, 0], "$y_d$", ":")]),
        ("fig3_velocity", "Figure 3. Angular velocity trajectory $x_2$", "angular velocity [rad/s]",
         [(t, sampled["x2"], f"$x_2$ ({sc})", "-"), (tc, continuous["x2"], "$x_2$ (continuous law)", "--"),
          (t, ref[:, 1], r"$\dot y_d$", ":")]),
        ("fig4_angle_error", "Figure 4. Angle tracking error", "$e_1 = x_1 - y_d$ [rad]",
         [(t, e1, sc, "-"), (tc, e1c, "continuous law", "--")]),
        ("fig5_velocity_error", "Figure 5. Angular velocity tracking error", r"$e_2 = x_2 - \dot y_d$ [rad/s]",
         [(t, e2, sc, "-"), (tc, e2c, "continuous law", "--")]),
        ("fig6_control", "Figure 6. Control input", "$v$ [V]",
         [(t, sampled["v"], sc, "-"), (tc, continuous["v"], "continuous law", "--")]),
    ]
    paths = []
    for name, caption, ylabel, curves in panels[:-1]:
        fig, ax = plt.subplots(figsize=(7, 3.9))
        for x, y, label, style in curves:
            ax.plot(x, y, style, label=label, lw=1.2)
        ax.set(title=f"{caption}\n{head}", xlabel="time t [s]", ylabel=ylabel)
        ax.title.set_fontsize(9)
        ax.legend(fontsize=8, loc="lower right")
        paths += _save(fig, out, name)
    paths += _control_figure(params, sampled, panels[-1], head, out, horizon, band)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 4.8), sharex=True)
    a1.plot(t, [rho_of_t(params, x) for x in t], label=r"$\rho(t)$")
    a1.axhline(params.fault.rho_min, ls=":", color="k", label=r"$\rho_{\min}$")
    a1.set(ylabel=r"$\rho$ [1]", title=f"Actuator faults (eq. 6)\n{head}")
    a1.title.set_fontsize(9)
    a1.legend(fontsize=8)
    a2.plot(t, np.full_like(t, phi_value(params)), label=r"$\phi$ (drawn once, seed %d)" % params.fault.phi_seed)
    if params.fault.phi_min < params.fault.phi_max:
        a2.set(ylim=(params.fault.phi_min, params.fault.phi_max))
    a2.set(xlabel="time t [s]", ylabel=r"$\phi$ [V]")
    a2.legend(fontsize=8)
    paths += _save(fig, out, "faults")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True)
    for i in range(3):
        a1.plot(t, sampled["p_hat"][:, i], label=rf"$\hat p_{i + 1}$")
    for i in range(4):
        a2.plot(t, sampled["g_hat"][:, i], label=rf"$\hat{{\mathcal{{G}}}}_{i + 1}$")
    a1.set(ylabel=r"$\hat p$ (eq. 21)", title=f"Adaptive estimates of the generated C\n{head}")
    a1.title.set_fontsize(9)
    a2.set(xlabel="time t [s]", ylabel=r"$\hat{\mathcal{G}}$ (eq. 22)")
    a1.legend(fontsize=8, ncol=3)
    a2.legend(fontsize=8, ncol=4)
    paths += _save(fig, out, "estimates")
    paths += _valves_figure(params, sampled, head, out)
    return paths


def _valves_figure(params: Params, sampled: dict, head: str, out: Path) -> list[Path]:
    """The two valve voltages the plant got (2)-(3), their limits, and the command u = rho v + phi (6)."""
    t = sampled["t"]
    lo, hi = valve_range(params)
    declared = valve_range_declared(params)      # without [actuator]: no limit lines, nothing is limited
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True)
    a1.plot(t, sampled["u_l1"], lw=1.0, drawstyle="steps-post", label=r"$u_{l1} = u_0 + c_u u$ (muscle 1, pulls $\theta$ +)")
    a1.plot(t, sampled["u_l2"], lw=1.0, drawstyle="steps-post", label=r"$u_{l2} = u_0 - c_u u$ (muscle 2)")
    if declared:
        for lim in (lo, hi):
            a1.axhline(lim, ls=":", color="k")
        a1.set(ylim=(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)),
               title=f"Valves: voltages limited to [{lo:g}, {hi:g}] V (dotted)\n{head}")
    else:
        a1.set(title=f"Valves: voltages u0 +- c_u u, {NO_VALVE_RANGE}\n{head}")
    a1.set(ylabel="valve voltage [V]")
    a1.title.set_fontsize(9)
    a1.legend(fontsize=8, loc="upper right")
    u = np.asarray(sampled["u"])
    a2.plot(t, u, lw=1.0, drawstyle="steps-post", label=r"$u = \rho v + \phi$ requested")
    reach = (hi - lo) / (2 * params.physical.c_u) if declared else 0.0
    for lim in ((-reach, reach) if declared else ()):
        a2.axhline(lim, ls=":", color="k")
    finite = u[np.isfinite(u)]
    late = np.abs(finite[len(finite) // 10:]) if finite.size else finite
    if late.size and 0 < 3 * late.max() < np.abs(finite).max():
        a2.set(ylim=(-3 * max(late.max(), reach), 3 * max(late.max(), reach)))
        a2.text(0.01, 0.03, "early transient beyond the axis", transform=a2.transAxes, fontsize=8)
    a2.set(xlabel="time t [s]", ylabel="$u$ [V]")
    a2.legend(fontsize=8, title=f"dotted: the valves' reach ±{reach:.3g} V" if declared else "no valve reach: "
              "the plant gets u as requested", title_fontsize=8, loc="upper right")
    return _save(fig, out, "valves")


def _control_figure(params: Params, sampled: dict, panel, head: str, out: Path, horizon: float,
                    band: float) -> list[Path]:
    """Figure 6: v over the run (the axis clipped to v after the zoomed window) and the zoom below."""
    name, caption, ylabel, curves = panel
    t, v = sampled["t"], np.asarray(sampled["v"])
    t0, t1, zoom_title = control_zoom(params, sampled, horizon, band)
    fig, (top, low) = plt.subplots(2, 1, figsize=(7, 5.8))
    for ax in (top, low):
        for x, y, label, style in curves:
            ax.plot(x, y, style, label=label, lw=1.0 if ax is low else 1.2,
                    drawstyle="steps-post" if "C" in label and ax is low else "default")
    top.set(title=f"{caption}\n{head}", ylabel=ylabel)
    top.title.set_fontsize(9)
    rest = np.abs(v[t > t1])
    steady = 1.3 * float(rest.max()) if rest.size else 0.0
    if 0 < steady < np.abs(v).max() and np.isfinite(steady):
        top.set(ylim=(-steady, steady))
        top.text(0.01, 0.03, "transient beyond the axis: see below", transform=top.transAxes, fontsize=8)
    low.set(xlim=(t0, t1), xlabel="time t [s]", ylabel=ylabel, title=zoom_title)
    inside = v[(t >= t0) & (t <= t1)]
    if inside.size and np.isfinite(inside).all() and np.ptp(inside) > 0:
        pad = 0.05 * np.ptp(inside)
        low.set(ylim=(inside.min() - pad, inside.max() + pad))
    low.title.set_fontsize(8)
    top.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return _save(fig, out, name)
