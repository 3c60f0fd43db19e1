"""Shared pieces of the benchmarks: paths, flags, names, tolerances, the params file's trees, labels."""
from __future__ import annotations

import dataclasses
import os
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BENCH = Path(__file__).resolve().parent

SCHEMA = "pam-ftc-bench/1"
CFLAGS = ("-O2", "-ffp-contract=off", "-std=c99")
# Bind libm at load time: otherwise the first tanh call's lazy PLT resolution (~thousands of
# instructions of ld.so) would be counted inside the step function by callgrind.
LDFLAGS = ("-Wl,-z,now",)
LIBS = ("-lm",)
N_RECORDS = 1024
GAIN_NAMES = ("lambda_s", "gamma0", "gamma1", "gamma2", "h1", "h2", "eps_v", "ts")
RECORD_NAMES = ("x1", "x2", "yd", "yd_dot", "yd_ddot", "p_hat0", "p_hat1", "p_hat2",
                "g_hat0", "g_hat1", "g_hat2", "g_hat3")
OUTPUT_NAMES = ("v", "s", "p_hat_next0", "p_hat_next1", "p_hat_next2",
                "g_hat_next0", "g_hat_next1", "g_hat_next2", "g_hat_next3")
# Agreement criteria. Double: componentwise relative error |a - b|/max(|a|, |b|) <= 1e-12 for every
# output of every record. Single: normwise, max_i |a_i - b_i| / max_i |b_i| per output <= 2e-5
# (componentwise is meaningless in float where v crosses zero: v is a sum of terms of size ~10
# that cancel); single precision is compared with the oracle run on the float-rounded inputs.
TOL = {"double": ("componentwise", 1e-12), "single": ("normwise", 2e-5)}


def log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


@dataclasses.dataclass(frozen=True)
class Trees:
    """The generated double and single C of one params file."""
    double: Path
    single: Path

    @staticmethod
    def of(params) -> "Trees":
        from codegen.emit import tree_for
        root = tree_for(params)
        return Trees(root / "c", root / "c_f32")


def rate(ts: float) -> str:
    """The sample rate 1/ts as a label: '500 Hz', '2.5 kHz'."""
    hz = 1.0 / ts
    return f"{hz / 1000:.4g} kHz" if hz >= 1000 else f"{hz:.4g} Hz"


def law(params) -> tuple[str, str, str, bool]:
    """The params file's step: (regressor, discretization, robust, saturate)."""
    c = params.controller
    return c.regressor, c.discretization, c.robust, bool(params.actuator.saturate)


BASELINE_LAW = ("paper", "euler", "paper", False)     # what bench/baseline/baseline.c implements
LAW_KEYS = ("regressor", "discretization", "robust", "saturate")


def law_label(lw) -> str:
    """A law as the report names it: 'paper/euler, robust paper, unsaturated'."""
    regressor, discretization, robust, saturate = lw
    return f"{regressor}/{discretization}, robust {robust}, {'saturated' if saturate else 'unsaturated'}"


def shown(path) -> str:
    """A path as the report shows it: relative to the repository when inside it."""
    path = Path(path).resolve()
    return os.path.relpath(path, ROOT) if path.is_relative_to(ROOT) else str(path)


def _stats(xs: list[float]) -> dict:
    med = statistics.median(xs)
    return {"median": med, "min": min(xs), "max": max(xs), "spread": (max(xs) - min(xs)) / med if med else None,
            "all": xs}


def _stopped(run: dict) -> str | None:
    """A run's ``stopped`` (run_sil, run_continuous: {"t", "reason"} or None) as one sentence."""
    stopped = run.get("stopped")
    if stopped is None:
        return None
    if isinstance(stopped, dict) and "t" in stopped:
        return f"stopped at t = {float(stopped['t']):g} s: {stopped.get('reason', '?')}"[:300]
    return str(stopped)[:300]


def load_oracle():
    """The independent oracle, tests/oracle.py (NumPy/Python), imported from tests/."""
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        import oracle
    finally:
        sys.path.pop(0)
    return oracle
