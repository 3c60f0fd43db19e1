"""The campaign's files: result CSVs written batch by batch in scenario order, the figures, and the
test hook that stops a run at a named instant.

``CsvStream`` takes batches in any order and writes each as soon as every batch before it is
written, so the client holds at most the batches still out of order (bounded by the batches in
flight) and the file is the same bytes as one written at the end.

``checkpoint(name)`` is where the tests kill or interrupt a run: with PAM_FTC_TEST_KILL_AT=name in
the environment the run sends itself PAM_FTC_TEST_SIGNAL (KILL, the default, or INT) at that
instant, or with PAUSE says so on stderr and waits (for a signal from outside) until the file
PAM_FTC_TEST_RESUME names exists, or two minutes. The instants:
``stream`` (the first batch of a result file written), ``between`` (a variant's file complete, the
next variant not started), ``written`` (every file in the staging folder, publication not begun).
The same variable names derivation.publish's own instants inside publication (staged, marked,
swapped-1, published), where it SIGKILLs.
"""
from __future__ import annotations

import csv
import io
import os
import signal
import sys
import time

import numpy as np

from .campaign_summary import label

# The drawn values (campaign_draw.DRAWN: NaN where the scenario's profile does not use one), then the results
COLUMNS = ["id", "rho_profile", "rho_rate", "rho_step_time", "rho_period", "phi_profile", "phi_const", "phi_freq",
           "phi_phase", "dist_scale", "x1_0", "x2_0", "omega", "amplitude", "limsup_s", "bound_s", "outside_bound",
           "rms_e1", "max_e1", "max_v", "diverged", "robust", "chattering", "saturated", "valve_limited", "max_u",
           "contraction_outside"]
KILL_ENV, SIGNAL_ENV, RESUME_ENV = "PAM_FTC_TEST_KILL_AT", "PAM_FTC_TEST_SIGNAL", "PAM_FTC_TEST_RESUME"
POINTS = ("stream", "between", "written")


def checkpoint(name: str) -> None:
    """The test hook (module docstring); does nothing unless PAM_FTC_TEST_KILL_AT names this instant."""
    if os.environ.get(KILL_ENV) != name:
        return
    how = os.environ.get(SIGNAL_ENV, "KILL")
    print(f"pam-ftc test hook: {how} at {name}", file=sys.stderr, flush=True)
    if how == "PAUSE":
        resume, until = os.environ.get(RESUME_ENV), time.monotonic() + 120
        while time.monotonic() < until and not (resume and os.path.exists(resume)):
            time.sleep(0.05)
    else:
        os.kill(os.getpid(), signal.SIGINT if how == "INT" else signal.SIGKILL)
        time.sleep(5)          # SIGINT is raised as KeyboardInterrupt at the next bytecode


def _column(x: np.ndarray) -> list[str]:
    """One result column as CSV cells: bools as 0/1, floats as repr (round-trips), the rest as str."""
    if x.dtype == np.bool_:
        return ["1" if v else "0" for v in x.tolist()]
    if np.issubdtype(x.dtype, np.floating):
        return [repr(v) for v in x.astype(float).tolist()]
    return [str(v) for v in x.tolist()]


def csv_rows(cols: dict) -> str:
    """The rows of result columns as CSV text (no header)."""
    fh = io.StringIO(newline="")
    csv.writer(fh).writerows(zip(*(_column(np.asarray(cols[k])) for k in COLUMNS)))
    return fh.getvalue()


def csv_text(cols: dict) -> str:
    """Header and rows of complete result columns."""
    fh = io.StringIO(newline="")
    csv.writer(fh).writerow(COLUMNS)
    return fh.getvalue() + csv_rows(cols)


class CsvStream:
    """A result file filled with batches that arrive in any order (they start at known scenario ids)."""

    def __init__(self, path, starts: list[int]):
        self.fh = open(path, "w", encoding="utf-8", newline="")
        csv.writer(self.fh).writerow(COLUMNS)
        self.starts, self.next, self.waiting = starts, 0, {}

    def add(self, res: dict) -> int:
        """Take one batch; write every batch now in order. Returns how many batches this wrote."""
        self.waiting[int(res["id"][0])] = res
        wrote = 0
        while self.next < len(self.starts) and self.starts[self.next] in self.waiting:
            self.fh.write(csv_rows(self.waiting.pop(self.starts[self.next])))
            self.next += 1
            wrote += 1
        if wrote:
            self.fh.flush()
        return wrote

    def close(self) -> None:
        self.fh.close()
        if self.next != len(self.starts):
            raise RuntimeError(f"result file closed after {self.next} of {len(self.starts)} batches")


def _png(fig) -> bytes:
    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def plots(figdata: dict, traj: dict, name: str, rows: list[dict] | None = None) -> dict[str, bytes]:
    """The figures as bytes by file name: the final error's histogram (each variant's Tally.figure_data,
    the same bars as matplotlib's hist of the values), the worst trajectories, and (given the summary
    rows) the failure attribution, PNG and SVG (campaign_attribution.attribution_figures)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figs = {}
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for key, d in figdata.items():
        ax.hist(d["edges"][:-1], bins=d["edges"], weights=d["counts"], alpha=0.5,
                label=f"{label(key)} ({d['live']} not diverged)")
    ax.set(xlabel="max |e1| over [T/2, T] [rad]", ylabel="scenarios", title=f"Final tracking error, campaign of {name}")
    ax.legend(fontsize=8)
    figs["hist_final_error.png"] = _png(fig)
    fig, axes = plt.subplots(len(traj), 1, figsize=(7, 3.2 * len(traj)), squeeze=False)
    for ax, (title, ids, tr) in zip(axes[:, 0], traj.values()):
        for i, sid in enumerate(ids):
            ax.plot(tr["t"], tr["x1"][:, i] - tr["yd"][:, i], lw=0.8, label=f"scenario {int(sid)}")
        ax.set(xlabel="time t [s]", ylabel="e1 [rad]", title=title)
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    figs["worst_trajectories.png"] = _png(fig)
    if rows is not None:
        from .campaign_attribution import attribution_figures
        figs.update(attribution_figures(rows, name))
    return figs
