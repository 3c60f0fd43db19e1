"""Step inputs: records of the params file's closed loop, invalid cases, probes, oracle outputs, agreement."""
from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np

from .base import GAIN_NAMES, N_RECORDS, _stopped, load_oracle


def make_records(params, n: int = N_RECORDS) -> tuple[np.ndarray, np.ndarray, dict]:
    """``n`` samples of the params file's SIL run (its horizon), evenly spaced, each with the
    estimates in use. A run that stopped early (a diverging loop) gives the samples it has.

    Returns (gains[8], records[n, 12], description)."""
    from simulation.sil import reference, run_sil
    out = run_sil(params, "double")
    m = min(len(out["t"]), len(out["x1"]), len(out["x2"]), len(out["p_hat"]), len(out["g_hat"]))
    if m == 0:
        raise RuntimeError(f"the SIL run of {params.path} stopped before its first sample "
                           f"({out.get('stopped')}): no records to benchmark")
    idx = np.unique(np.round(np.linspace(0, m - 1, n)).astype(int))
    rec = np.empty((len(idx), 12))
    for j, k in enumerate(idx):
        rec[j, :2] = out["x1"][k], out["x2"][k]
        rec[j, 2:5] = reference(params, out["t"][k])
        rec[j, 5:8] = out["p_hat"][k]
        rec[j, 8:12] = out["g_hat"][k]
    g = params.gains
    gains = np.array([g.lambda_s, g.gamma0, g.gamma1, g.gamma2, g.h1, g.h2, g.eps_v, params.simulation.ts])
    every = (m - 1) / (len(idx) - 1) if len(idx) > 1 else 1.0
    desc = {"n": int(len(idx)), "source": f"simulation.sil.run_sil(params, 'double') of {params.path}, "
            f"{m} samples, every ~{every:.1f}th taken",
            "stopped": _stopped(out),
            "t_first": float(out["t"][idx[0]]), "t_last": float(out["t"][idx[-1]]),
            "sha256": hashlib.sha256(gains.tobytes() + rec.tobytes()).hexdigest()}
    return gains, rec, desc


def write_records(path: Path, gains: np.ndarray, rec: np.ndarray) -> None:
    np.concatenate(([float(len(rec))], gains, rec.ravel())).astype("<f8").tofile(path)


def make_cases(gains: np.ndarray, rec: np.ndarray) -> np.ndarray:
    """Invalid and edge inputs (20 values: record, then gains) for the validating variants."""
    base = np.concatenate((rec[len(rec) // 2], gains))
    bad = (math.inf, -math.inf, math.nan)
    cases = [base.copy()]

    def with_(**idx_val):
        c = base.copy()
        for i, v in idx_val.items():
            c[int(i[1:])] = v
        return c

    for i in range(12, 20):                              # gains: not > 0, not finite
        for v in (0.0, -0.0, -1.0, *bad):
            cases.append(with_(**{f"i{i}": v}))
    for i in range(12):                                  # inputs, estimates: not finite
        for v in bad:
            cases.append(with_(**{f"i{i}": v}))
    cases += [with_(i13=0.0, i0=math.nan), with_(i1=math.inf, i6=math.nan),   # the contract's order
              with_(i19=-1.0, i11=math.inf), with_(i4=math.nan, i9=-math.inf)]
    # finite inputs whose results overflow: double -> RANGE; float -> inputs already inf (INPUT/STATE)
    cases += [with_(i0=1e160), with_(i1=-1e160), with_(i5=1e308, i1=1e3), with_(i10=1e300, i0=1e10),
              with_(i0=1e20), with_(i1=3e19), with_(i10=1e38, i0=1e5)]
    cases += [with_(i0=1e200), with_(i12=1e200), with_(i5=1e200)]   # large but finite results in double
    # valid gains whose products (the constants set_gains precomputes: gamma1*ts, gamma2*ts*h2) overflow
    cases += [with_(i14=1e200, i19=1e200), with_(i15=1e30, i19=1e30), with_(i15=1e20, i17=1e20, i19=1e10)]
    cases += [np.concatenate((r, gains)) for r in rec[:: max(1, len(rec) // 16)]]   # ordinary samples
    rng = np.random.default_rng(20260)
    specials = np.array([math.nan, math.inf, -math.inf, 0.0, -1.0])
    for _ in range(200):                                 # random combinations of invalid members
        c = np.concatenate((rec[rng.integers(len(rec))], gains))
        for i in rng.choice(20, size=rng.integers(1, 4), replace=False):
            c[i] = rng.choice(specials[:3] if i < 12 else specials)
        cases.append(c)
    return np.array(cases)


def make_probes(gains: np.ndarray, rec: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Inputs at the overflow threshold, where the status depends on the evaluation order (reported,
    not required to agree): estimates so large that an intermediate product overflows although the
    result (p_hat_next ~ 0.99 p_hat) is finite."""
    base = np.concatenate((rec[len(rec) // 2], gains))
    probes, what = [], []
    for big in (1e308, 3e38, 1e38):
        c = base.copy()
        c[5] = c[6] = big            # p_hat[0], p_hat[1]
        c[0], c[1] = 1e-10, c[3]     # x1 tiny, e2 = 0: every result finite, ~big at most
        probes.append(c)
        what.append(f"p_hat[0] = p_hat[1] = {big:g}, x1 = 1e-10, x2 = yd_dot: p_hat_next ~ 0.99 p_hat (finite)")
    return np.array(probes), what


def write_cases(path: Path, cases: np.ndarray) -> None:
    np.concatenate(([float(len(cases))], cases.ravel())).astype("<f8").tofile(path)


def oracle_variant(params) -> tuple[tuple, dict]:
    """The params file's step as the oracle reads the raw TOML (tests/oracle.py variant,
    variant_constants): ((regressor, discretization, robust, saturate), {b, eps_w, u_max})."""
    oracle = load_oracle()
    prm = oracle.load(params.path)
    c = prm["controller"]
    return (c["regressor"], c["discretization"], *oracle.variant(prm)), dict(oracle.variant_constants(prm))


def oracle_outputs(gains: np.ndarray, rec: np.ndarray, regressor: str, discretization: str, robust: str = "paper",
                   saturate: bool = False, constants: dict | None = None) -> np.ndarray:
    """The independent oracle's step (tests/oracle.py, NumPy/Python) on every record: [n, 9].

    constants: b, eps_w, u_max (oracle.variant_constants), read by the robust 'sampled' and
    saturated variants only."""
    oracle = load_oracle()
    g = dict(zip(GAIN_NAMES, map(float, gains)))
    g.update({k: float(v) for k, v in (constants or {}).items()})
    out = np.empty((len(rec), 9))
    for j, r in enumerate(rec):
        v, s, pn, gn = oracle.step(*map(float, r[:5]), r[5:8], r[8:12], g, regressor, discretization, robust,
                                   saturate)
        out[j] = [v, s, *pn, *gn]
    return out


def normwise_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per column: max_i |a_i - b_i| / max_i |b_i|."""
    scale = np.max(np.abs(b), axis=0)
    scale[scale == 0] = 1.0
    return np.max(np.abs(a - b), axis=0) / scale


def componentwise_error(a: np.ndarray, b: np.ndarray) -> float:
    den = np.maximum(np.abs(a), np.abs(b))
    den[den == 0] = 1.0
    return float(np.max(np.abs(a - b) / den))


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.astype("<f8").tobytes() == b.astype("<f8").tobytes()


def compare_cases(name: str, got: np.ndarray, ref: np.ndarray, cases: np.ndarray, precision: str) -> dict:
    """A validating variant against the generated code on the invalid cases (bench/harness.c cases:
    each case from a fresh state, then each after a runtime change of gains, then the NULL-pointer
    calls): same status codes; on an error, outputs and state bit for bit (0/0 or untouched); on
    success, the outputs within tolerance."""
    mism = []
    n = len(cases)
    for i in range(len(ref)):
        rc_g, rc_r = int(got[i, 0]), int(ref[i, 0])
        if rc_g != rc_r:
            mism.append({"case": i, "rc": rc_g, "rc_generated": rc_r})
        elif rc_r != 0 and not _same_bits(got[i], ref[i]):
            mism.append({"case": i, "rc": rc_g, "detail": "outputs or state differ on an error"})
        elif rc_r == 0:
            scale = np.maximum(np.abs(ref[i, 1:]), 1e-300)
            err = float(np.max(np.abs(got[i, 1:] - ref[i, 1:]) / scale))
            if err > (1e-9 if precision == "double" else 1e-3):
                mism.append({"case": i, "rc": 0, "detail": f"relative error {err:.3g}"})
    codes = {}
    for rc in ref[:, 0].astype(int):
        codes[str(rc)] = codes.get(str(rc), 0) + 1
    return {"n_cases": int(len(ref)), "n_fresh_state_cases": n, "n_runtime_change_cases": n,
            "n_null_pointer_cases": int(len(ref)) - 2 * n, "status_codes_of_generated": codes,
            "bitwise_identical": _same_bits(got, ref),
            "mismatches": mism[:20], "n_mismatches": len(mism), "ok": not mism}
