"""Machine-readable remedies: the params overrides a check's corrected form recommends.

A remedy is {section: {key: value}} over the params file's sections (an empty dict: the file needs no
change, the toolkit already uses the corrected form). ``apply_remedy`` gives the params with the
overrides in place (dataclasses.replace, validated like the loader's values), so a test or a tool can
run the loop with them; tests/test_remedies.py does that for every remedy the shipped files' reports
offer, and a remedy is only offered where that run stays bounded and tracks.

Helpers compute the remedies the checks share from the file's own numbers: ``safe_ts`` (a sample
period that satisfies every per-sample condition of the sampled loop) and ``start_on_reference``.
"""
from __future__ import annotations

import dataclasses
import math

from .params import Params, ParamsError


def apply_remedy(params: Params, remedy: dict) -> Params:
    """params with remedy's {section: {key: value}} overrides; unknown sections or keys are errors."""
    out = params
    for section, keys in remedy.items():
        current = getattr(out, section, None)
        if current is None or not dataclasses.is_dataclass(current):
            raise ParamsError(f"remedy [{section}]", keys, "not a section of the params file")
        fields = {f.name for f in dataclasses.fields(current)}
        unknown = sorted(set(keys) - fields)
        if unknown:
            raise ParamsError(f"remedy {section}.{unknown[0]}", keys[unknown[0]], "not a key of that section")
        values = {k: (tuple(v) if isinstance(v, list) else v) for k, v in keys.items()}
        for k, v in values.items():
            if isinstance(v, float) and not math.isfinite(v):
                raise ParamsError(f"remedy {section}.{k}", v, "must be finite")
        out = dataclasses.replace(out, **{section: dataclasses.replace(current, **values)})
    return out


def safe_ts(params: Params, b: float) -> float:
    """A sample period for which every per-sample condition of the sampled loop holds for the file's
    gains: ts b gamma0 <= 1/2 (the sampled robust term's condition, so also the loop gain's k <= 1 at
    G_hat^T w = 0) and ts h_i gamma_i <= 1/2 (Euler's leakage factor 1 - ts h gamma in [1/2, 1)); never
    longer than the file's own ts."""
    g = params.gains
    return min(params.simulation.ts, 1 / (2 * b * g.gamma0), 1 / (2 * g.h1 * g.gamma1), 1 / (2 * g.h2 * g.gamma2))


def ts_remedy(params: Params, b: float) -> dict:
    """{"simulation": {"ts": safe_ts}}."""
    return {"simulation": {"ts": safe_ts(params, b)}}


def start_on_reference(params: Params) -> dict:
    """{"initial": {"x1": y_d(0), "x2": y_d'(0)}}: the start on the reference (s(0) = e1(0) = 0)."""
    from . import symbols as S
    from .scenario import section5_signals
    sig = section5_signals(params)
    return {"initial": {"x1": float(sig.yd.subs(S.t, 0)), "x2": float(sig.yd_dot.subs(S.t, 0))}}
