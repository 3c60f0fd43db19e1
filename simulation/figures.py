"""Section 5's Figures 2-6, the fault profile and the adaptive estimates, as PNG and SVG."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from derivation.params import Params  # noqa: E402
from derivation.scenario import phi_value, rho_of_t  # noqa: E402

from .metrics import errors  # noqa: E402
from .sil import reference  # noqa: E402

plt.rcParams.update({"svg.hashsalt": "pam-ftc", "figure.dpi": 110, "axes.grid": True, "grid.alpha": 0.3})
_META = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None}}


def _save(fig, out: Path, name: str) -> list[Path]:
    paths = []
    for ext in ("png", "svg"):
        p = out / f"{name}.{ext}"
        fig.savefig(p, format=ext, metadata=_META[ext], bbox_inches="tight")
        paths.append(p)
    plt.close(fig)
    return paths


def section5_figures(params: Params, sampled: dict, continuous: dict, out: Path, title: str) -> list[Path]:
    """Figures 2-6 of the paper from the 1 kHz generated-C run, with the continuous law dashed."""
    out.mkdir(parents=True, exist_ok=True)
    t, tc = sampled["t"], continuous["t"]
    ref = np.array([reference(params, x) for x in t])
    e1, e2 = errors(params, sampled)
    e1c, e2c = errors(params, continuous)
    panels = [
        ("fig2_angle", "Figure 2. Angle trajectory $x_1$", "angle [rad]",
         [(t, sampled["x1"], "$x_1$ (generated C, 1 kHz)", "-"), (tc, continuous["x1"], "$x_1$ (continuous law)", "--"),
          (t, ref[:, 0], "$y_d$", ":")]),
        ("fig3_velocity", "Figure 3. Angular velocity trajectory $x_2$", "angular velocity [rad/s]",
         [(t, sampled["x2"], "$x_2$ (generated C, 1 kHz)", "-"), (tc, continuous["x2"], "$x_2$ (continuous law)", "--"),
          (t, ref[:, 1], r"$\dot y_d$", ":")]),
        ("fig4_angle_error", "Figure 4. Angle tracking error", "$e_1 = x_1 - y_d$ [rad]",
         [(t, e1, "generated C, 1 kHz", "-"), (tc, e1c, "continuous law", "--")]),
        ("fig5_velocity_error", "Figure 5. Angular velocity tracking error", r"$e_2 = x_2 - \dot y_d$ [rad/s]",
         [(t, e2, "generated C, 1 kHz", "-"), (tc, e2c, "continuous law", "--")]),
        ("fig6_control", "Figure 6. Control input", "$v$ [V]",
         [(t, sampled["v"], "generated C, 1 kHz", "-"), (tc, continuous["v"], "continuous law", "--")]),
    ]
    paths = []
    for name, caption, ylabel, curves in panels[:-1]:
        fig, ax = plt.subplots(figsize=(7, 3.6))
        for x, y, label, style in curves:
            ax.plot(x, y, style, label=label, lw=1.2)
        ax.set(title=f"{caption} — {title}", xlabel="time t [s]", ylabel=ylabel)
        ax.legend(fontsize=8, loc="lower right")
        paths += _save(fig, out, name)
    name, caption, ylabel, curves = panels[-1]
    fig, (top, low) = plt.subplots(2, 1, figsize=(7, 5.4))
    steady = np.abs(sampled["v"][t >= 1.0]).max() * 1.3
    for ax in (top, low):
        for x, y, label, style in curves:
            ax.plot(x, y, style, label=label, lw=1.0 if ax is low else 1.2, drawstyle="steps-post" if "C" in label
                    and ax is low else "default")
    top.set(title=f"{caption} — {title}", ylabel=ylabel, ylim=(-steady, steady))
    top.text(0.01, 0.03, "transient beyond the axis: see below", transform=top.transAxes, fontsize=8)
    low.set(xlim=(0, 0.3), xlabel="time t [s]", ylabel=ylabel,
            title="first 0.3 s: the 1 kHz loop chatters (v alternates in sign every sample)")
    low.title.set_fontsize(9)
    top.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    paths += _save(fig, out, name)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 4.6), sharex=True)
    a1.plot(t, [rho_of_t(params, x) for x in t], label=r"$\rho(t)$")
    a1.axhline(params.fault.rho_min, ls=":", color="k", label=r"$\rho_{\min}$")
    a1.set(ylabel=r"$\rho$ [1]", title=f"Actuator faults (eq. 6) — {title}")
    a1.legend(fontsize=8)
    a2.plot(t, np.full_like(t, phi_value(params)), label=r"$\phi$ (drawn once, seed %d)" % params.fault.phi_seed)
    a2.set(xlabel="time t [s]", ylabel=r"$\phi$ [V]", ylim=(params.fault.phi_min, params.fault.phi_max))
    a2.legend(fontsize=8)
    paths += _save(fig, out, "faults")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for i in range(3):
        a1.plot(t, sampled["p_hat"][:, i], label=rf"$\hat p_{i + 1}$")
    for i in range(4):
        a2.plot(t, sampled["g_hat"][:, i], label=rf"$\hat{{\mathcal{{G}}}}_{i + 1}$")
    a1.set(ylabel=r"$\hat p$ (eq. 21)", title=f"Adaptive estimates, generated C at 1 kHz — {title}")
    a2.set(xlabel="time t [s]", ylabel=r"$\hat{\mathcal{G}}$ (eq. 22)")
    a1.legend(fontsize=8, ncol=3)
    a2.legend(fontsize=8, ncol=4)
    paths += _save(fig, out, "estimates")
    return paths
