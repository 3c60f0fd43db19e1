#!/usr/bin/env python3
"""Write the committed libFuzzer seed corpus fuzz/corpus/{double,single}/ (run by hand, rarely).

Each seed is one record of the harness fuzz/pam_ftc_fuzz.c: the pam_ftc_real values of
pam_ftc_gains | the estimates p_hat, g_hat | pam_ftc_input in codegen/layout.py's order (GAINS,
STATE, INPUT; the C state's k[] and ready are not in the record: the harness gets them from
pam_ftc_set_gains), native byte order (8 bytes each for the double build, 4 for the single build). The seeds are the paper's
operating point (t = 0 and two points along the software-in-the-loop run, with non-zero
estimates), all zeros, a truncated record (zero-filled by the harness), values that overflow
(ERR_RANGE), one non-finite member per group (ERR_GAINS / ERR_INPUT / ERR_STATE), gains that
are <= 0 (ts = 0, lambda_s = -0.0, h2 < 0) and tiny (subnormal) gains.

    .venv/bin/python fuzz/make_seeds.py            # rewrite fuzz/corpus/ from params/paper.toml
    .venv/bin/python fuzz/make_seeds.py --no-sil   # without the SIL run (t = 0 seeds only)
"""
from __future__ import annotations

import argparse
import math
import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from codegen.layout import GAINS, INPUT, STATE  # noqa: E402
from derivation.params import DEFAULT_PARAMS, load_params  # noqa: E402

FORMAT = {"double": "d", "single": "f"}
HUGE = {"double": 1e300, "single": 1e38}     # squares overflow in that precision
TINY = {"double": 5e-324, "single": 1e-45}   # smallest subnormal


def names(members) -> list[str]:
    out = []
    for m in members:
        out += [m.name] if m.size == 1 else [f"{m.name}[{i}]" for i in range(m.size)]
    return out


FIELDS = names(GAINS) + names(STATE) + names(INPUT)


def record(values: dict[str, float], precision: str, truncate: int | None = None) -> bytes:
    unknown = set(values) - set(FIELDS)
    assert not unknown, unknown
    data = struct.pack("=" + FORMAT[precision] * len(FIELDS), *(values.get(f, 0.0) for f in FIELDS))
    return data if truncate is None else data[:truncate * struct.calcsize(FORMAT[precision])]


def operating_points(params, use_sil: bool) -> dict[str, dict[str, float]]:
    """The paper's gains with the initial state/input, and (use_sil) two points along the run."""
    from simulation.sil import reference, run_sil
    g = params.gains
    gains = {"lambda_s": g.lambda_s, "gamma0": g.gamma0, "gamma1": g.gamma1, "gamma2": g.gamma2,
             "h1": g.h1, "h2": g.h2, "eps_v": g.eps_v, "ts": params.simulation.ts}
    gains = {k: v for k, v in gains.items() if k in FIELDS}

    def point(x1, x2, t, p_hat, g_hat):
        yd, yd_dot, yd_ddot = reference(params, t)
        v = dict(gains, x1=x1, x2=x2, yd=yd, yd_dot=yd_dot, yd_ddot=yd_ddot)
        v.update({f"p_hat[{i}]": float(x) for i, x in enumerate(p_hat)})
        v.update({f"g_hat[{i}]": float(x) for i, x in enumerate(g_hat)})
        return v

    pts = {"paper_t0": point(params.initial.x1, params.initial.x2, 0.0,
                             params.initial.p_hat, params.initial.g_hat)}
    if use_sil:
        run = run_sil(params, "double", horizon=2.0)
        for t in (0.5, 1.9):
            k = int(round(t / params.simulation.ts))
            pts[f"paper_sil_t{t:g}"] = point(run["x1"][k], run["x2"][k], run["t"][k],
                                            run["p_hat"][k], run["g_hat"][k])
    return pts


def seeds(params, precision: str, use_sil: bool) -> dict[str, bytes]:
    pts = operating_points(params, use_sil)
    base = pts["paper_t0"]
    big, tiny = HUGE[precision], TINY[precision]
    out = {name: record(v, precision) for name, v in pts.items()}
    out["zeros"] = record({}, precision)
    out["gains_only"] = record({k: base[k] for k in names(GAINS)}, precision, truncate=len(names(GAINS)))
    out["huge_x"] = record(dict(base, x1=big, x2=-big), precision)                  # ||x||^2 overflows
    out["huge_state"] = record(dict(base, **{f"g_hat[{i}]": big for i in range(4)},
                                    **{f"p_hat[{i}]": -big for i in range(3)}), precision)
    out["huge_gains"] = record(dict(base, **{k: big for k in names(GAINS)}), precision)
    out["tiny_gains"] = record(dict(base, **{k: tiny for k in names(GAINS)}), precision)
    out["tiny_eps_v"] = record(dict(base, eps_v=tiny, **{"g_hat[0]": 1.0}), precision)  # tanh(+-inf)
    out["nan_input"] = record(dict(base, yd_dot=math.nan), precision)
    out["inf_state"] = record(dict(base, **{"g_hat[3]": math.inf}), precision)
    out["negative_gain"] = record(dict(base, h2=-1.0), precision)
    out["zero_ts"] = record(dict(base, ts=0.0), precision)           # last gain checked: not > 0
    out["minus_zero_gain"] = record(dict(base, lambda_s=-0.0), precision)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params TOML file (default: %(default)s)")
    ap.add_argument("--out", type=Path, default=ROOT / "fuzz" / "corpus", help="corpus root (default fuzz/corpus)")
    ap.add_argument("--no-sil", action="store_true", help="skip the SIL run (only the t = 0 operating point)")
    args = ap.parse_args(argv)
    params = load_params(args.params)
    for precision in FORMAT:
        folder = args.out / precision
        folder.mkdir(parents=True, exist_ok=True)
        for old in folder.glob("*.bin"):
            old.unlink()
        for name, data in seeds(params, precision, not args.no_sil).items():
            (folder / f"{name}.bin").write_bytes(data)
        print(f"{folder}: {len(list(folder.glob('*.bin')))} seeds")
    return 0


if __name__ == "__main__":
    sys.exit(main())
