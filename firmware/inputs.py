"""Input files of the PIL harness (pil_main.c): the closed-loop sequence and the single-step cases.

    pil_seq.bin    N x 5 float32, little endian: x1, x2, yd, yd_dot, yd_ddot
    pil_cases.bin  M x 20 float32: x1, x2, yd, yd_dot, yd_ddot, p_hat[3], g_hat[4],
                   lambda_s, gamma0, gamma1, gamma2, h1, h2, eps_v, ts
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

SEQ_FILE, CASES_FILE, CONFIG_FILE = "pil_seq.bin", "pil_cases.bin", "pil_config.txt"
SEQ_OUT, CASES_OUT, ICOUNT_OUT, STACK_OUT = ("pil_seq_out.txt", "pil_cases_out.txt",
                                             "pil_icount.txt", "pil_stack.txt")
SEQ_MAX, CASES_MAX = 32768, 8192          # as in pil_main.c
CASE_FIELDS = ("x1", "x2", "yd", "yd_dot", "yd_ddot", "p_hat0", "p_hat1", "p_hat2",
               "g_hat0", "g_hat1", "g_hat2", "g_hat3", "lambda_s", "gamma0", "gamma1", "gamma2",
               "h1", "h2", "eps_v", "ts")
OUTPUTS = ("v", "s", "p_hat0", "p_hat1", "p_hat2", "g_hat0", "g_hat1", "g_hat2", "g_hat3")
GAIN_NAMES = ("lambda_s", "gamma0", "gamma1", "gamma2", "h1", "h2", "eps_v", "ts")
N_TANH = 4000                             # tanh-range cases of every PIL run


def file_gains(params) -> tuple[float, ...]:
    """The params file's gains (eqs 9, 18-22) and its sample period, in pam_ftc_gains order."""
    g = params.gains
    return (g.lambda_s, g.gamma0, g.gamma1, g.gamma2, g.h1, g.h2, g.eps_v, params.simulation.ts)


def sil_sequence(params) -> tuple[np.ndarray, dict]:
    """The closed loop of the params file's software-in-the-loop run (single precision): the
    measured (x1, x2) at every sample and the reference at that sample's t. A run that stopped
    early (a diverging loop) gives the samples it has; the dict says how many and why."""
    from simulation.sil import reference, run_sil
    r = run_sil(params, "single")
    n = min(len(r["t"]), len(r["x1"]), len(r["x2"]))
    ref = np.array([reference(params, float(t)) for t in r["t"][:n]]).reshape(n, 3)
    seq = np.column_stack([r["x1"][:n], r["x2"][:n], ref]).astype(np.float32)
    planned = round(params.simulation.horizon / params.simulation.ts)
    return seq, {"samples": int(n), "planned": int(planned), "stopped": stop_text(r.get("stopped"))}


def stop_text(stopped) -> str | None:
    """run_sil's ``stopped`` ({"t", "reason"} or None) as one short sentence."""
    if stopped is None:
        return None
    if isinstance(stopped, dict) and "t" in stopped:
        return f"stopped at t = {float(stopped['t']):g} s: {stopped.get('reason', '?')}"[:300]
    return str(stopped)[:300]


def synthetic_sequence(params, n: int = 400) -> np.ndarray:
    """A closed-loop-like sequence without the simulator (for the build's stack probe): the file's
    reference y_d = A cos(omega t) sampled every ts, and a tracking error that starts at the file's
    x1(0) - y_d(0), x2(0) - y_d_dot(0) and dies out as on the sliding surface s = 0 (rate lambda_s,
    critically damped)."""
    ts, A, w = params.simulation.ts, params.reference.amplitude, params.reference.omega
    lam = params.gains.lambda_s
    t = np.arange(n) * ts
    e1_0, e2_0 = params.initial.x1 - A, params.initial.x2
    c = e2_0 + lam * e1_0
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):   # extreme files: inf, not a warning
        yd, yd_dot, yd_ddot = A * np.cos(w * t), -A * w * np.sin(w * t), -A * w * w * np.cos(w * t)
        decay = np.exp(-lam * t)
        e1 = (e1_0 + c * t) * decay
        e2 = (c - lam * (e1_0 + c * t)) * decay
        return np.column_stack([yd + e1, yd_dot + e2, yd, yd_dot, yd_ddot]).astype(np.float32)


def _log_uniform(rng: np.random.Generator, lo: float, hi: float, shape, signed: bool) -> np.ndarray:
    x = 10.0 ** rng.uniform(math.log10(lo), math.log10(hi), shape)
    if signed:
        x *= rng.choice([-1.0, 1.0], shape)
    return x


def random_cases(n: int = 2000, seed: int = 20261201) -> np.ndarray:
    """n random single steps: magnitudes log-uniform in [1e-6, 1e3] with random signs for the
    inputs and estimates (about 10 % of the estimates exactly zero, 5 % of the cases with all
    estimates zero as after pam_ftc_init), gains log-uniform in [1e-3, 1e2], ts in [1e-5, 1e-1]."""
    rng = np.random.default_rng(seed)
    c = np.empty((n, 20))
    c[:, 0:5] = _log_uniform(rng, 1e-6, 1e3, (n, 5), True)
    est = _log_uniform(rng, 1e-6, 1e3, (n, 7), True)
    est[rng.random((n, 7)) < 0.10] = 0.0
    est[rng.random(n) < 0.05] = 0.0
    c[:, 5:12] = est
    c[:, 12:19] = _log_uniform(rng, 1e-3, 1e2, (n, 7), False)
    c[:, 19] = _log_uniform(rng, 1e-5, 1e-1, n, False)
    return c.astype(np.float32)


def special_cases(gains) -> np.ndarray:
    """Hand-made steps with the file's gains (``gains``: file_gains order): every error code,
    infinities and NaN, signed zeros, subnormals, the extremes of tanh's argument
    (|s G^T w / eps_v| tiny, near 0.55 and 9, huge)."""
    nan, inf = float("nan"), float("inf")
    x0 = [0.5, -0.2, 0.4, 0.1, -1.0]
    p0, g0 = [1.0, -2.0, 0.5], [0.3, 0.2, 0.1, 0.05]
    base = [float(x) for x in gains]
    lam, eps_v = float(np.float32(base[0])), float(np.float32(base[6]))   # as the step sees them
    rows = []

    def case(x=None, p=None, g=None, gains=None):
        rows.append(list(x or x0) + list(p or p0) + list(g or g0) + list(gains or base))

    case()
    case(p=[0.0] * 3, g=[0.0] * 4)                                   # as after init
    case(x=[0.0] * 5, p=[0.0] * 3, g=[0.0] * 4)                      # all zero
    case(x=[-0.0] * 5, p=[-0.0] * 3, g=[-0.0] * 4)                   # all negative zero
    for i in range(5):                                              # PAM_FTC_ERR_INPUT
        for bad in (nan, inf, -inf):
            x = list(x0)
            x[i] = bad
            case(x=x)
    for i in range(8):                                              # PAM_FTC_ERR_GAINS
        for bad in (0.0, -1.0, nan, inf):
            gains = list(base)
            gains[i] = bad
            case(gains=gains)
    for i in range(7):                                              # PAM_FTC_ERR_STATE
        p, g = list(p0), list(g0)
        (p if i < 3 else g)[i if i < 3 else i - 3] = nan if i % 2 else inf
        case(p=p, g=g)
    case(x=[1e20, 0.0, 0.0, 0.0, 0.0])                              # ||x||^2 overflows: RANGE
    case(x=[3e38, 3e38, -3e38, -3e38, 0.0])                         # e1, e2 overflow: RANGE
    case(g=[3e38, 3e38, 3e38, 3e38])                                # G^T w overflows: RANGE
    case(x=[1e-40, -1e-41, 1e-42, 0.0, 1e-45], p=[1e-40, 0.0, -1e-39], g=[1e-38, 1e-40, 0.0, 1e-45])
    for s in (1e-30, 1e-8, 1e-3, 0.3, 0.5499, 0.55, 0.5501, 1.0, 4.0, 9.06, 9.0625, 9.07, 20.0, 1e30):
        for sign in (1.0, -1.0):                                    # tanh argument ~ sign * s
            # x = (0, 0): w = [1, 0, 0, |p_hat[2]|] with p_hat[2] = 0 -> G^T w = g0 = 1,
            # s = lambda_s * (0 - yd) + (0 - 0) -> argument = s / eps_v = -lambda_s yd / eps_v
            yd = -sign * s * eps_v / lam
            case(x=[0.0, 0.0, yd, 0.0, 0.0], p=[0.1, 0.2, 0.0], g=[1.0, 0.0, 0.0, 0.0])
    return np.array(rows, dtype=np.float32)


def tanh_range_cases(gains, n: int = N_TANH, seed: int = 20261202) -> np.ndarray:
    """n steps near the operating point (|x| ~ 1, the file's gains jittered, v dominated by the
    robust term) whose tanh argument s*G^T w/eps_v is spread log-uniformly over [1e-4, 12] with random signs:
    log-uniform random inputs mostly give |argument| >> 9, where tanh is exactly +-1, and would
    hardly exercise tanh at all."""
    rng = np.random.default_rng(seed)
    c = np.empty((n, 20))
    c[:, 0:2] = rng.normal(0.0, 1.0, (n, 2))
    c[:, 3:5] = rng.normal(0.0, 1.0, (n, 2))
    c[:, 5:8] = rng.normal(0.0, 0.01, (n, 3))     # small p_hat, larger G_hat: the robust term
    c[:, 8:12] = np.abs(rng.normal(0.0, 3.0, (n, 4)))  # G^T w tanh(.) dominates v
    c[:, 12:20] = np.array(gains, dtype=float) * 10.0 ** rng.uniform(-0.3, 0.3, (n, 8))
    x1, x2, yd_dot = c[:, 0], c[:, 1], c[:, 3]
    p, g, lam, eps = c[:, 5:8], c[:, 8:12], c[:, 12], c[:, 18]
    n2 = x1 * x1 + x2 * x2
    e2 = x2 - yd_dot
    gw = g[:, 0] + g[:, 1] * np.sqrt(n2) + g[:, 2] * n2 + g[:, 3] * np.abs(p[:, 2] + p[:, 0] * e2 + p[:, 1] * x1)
    arg = _log_uniform(rng, 1e-4, 12.0, n, True)
    s = arg * eps / gw
    c[:, 2] = x1 - (s - e2) / lam          # yd giving that s
    return c.astype(np.float32)


def pil_cases(params, n_random: int = 2000, seed: int = 20261201, n_tanh: int = N_TANH) -> np.ndarray:
    """The single-step cases of the PIL run: random, tanh-range and hand-made (the file's gains)."""
    gains = file_gains(params)
    return np.concatenate([random_cases(n_random, seed), tanh_range_cases(gains, n_tanh, seed + 1),
                           special_cases(gains)])


def fixed_cases() -> int:
    """How many cases pil_cases adds to the random ones (the tanh-range and hand-made cases)."""
    return N_TANH + len(special_cases((1.0,) * 8))


def write_inputs(folder: Path, seq: np.ndarray, cases: np.ndarray, *, reps: int = 50,
                 timed: int | None = None, time: bool = True, paint: bool = True) -> None:
    """The harness's input files and its configuration into folder."""
    if seq.shape[1:] != (5,) or cases.shape[1:] != (20,):
        raise ValueError("sequence records have 5 floats, cases 20")
    if len(seq) > SEQ_MAX or len(cases) > CASES_MAX:
        raise ValueError(f"the harness holds at most {SEQ_MAX} sequence records and {CASES_MAX} cases")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / SEQ_FILE).write_bytes(np.ascontiguousarray(seq, dtype="<f4").tobytes())
    (folder / CASES_FILE).write_bytes(np.ascontiguousarray(cases, dtype="<f4").tobytes())
    (folder / CONFIG_FILE).write_text(
        f"reps {reps}\ntimed {len(seq) if timed is None else timed}\n"
        f"time {int(time)}\npaint {int(paint)}\n")
