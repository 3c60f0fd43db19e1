"""Independent reference ("oracle") for the PAM fault-tolerant controller.

Written directly from Ma, Yan, Zhao, Ji, "Robust adaptive control approach for pneumatic
artificial muscle system with actuator faults" (Sections 2-5), with the errata listed in
generated/derivation/report.md applied, and from the step contract at the top of
generated/c/pam_ftc.h. It deliberately imports nothing from derivation/, codegen/ or
simulation/: only the standard library and NumPy.

Corrections used (report.md, "Errata"):
  * (1)  J*theta'' + b_v*theta' + d = (F1 - F2)*r      (muscles drive the joint)
  * (5)  omega1 = 2*c0*u0*r^2*(2*c1*eps0 + c2)/(l0*J)  multiplies x1 = theta
         omega2 = 2*c0*c_u*r*(c1*eps0^2 + c2*eps0 + c3)/J   (c_u, not u0)
  * (20) tanh, not tan, in the robust term
  * (13)/(27) optional regressor [e2, x1, yd_ddot] ("reference") besides the printed [e2, x1, 1]

The step's variants, from the design of the sampled loop and the valve limits (not from the toolkit):
  * robust "sampled": (20) with the width eps_s = eps_v + min(2 ts b (G_hat^T w)^2, eps_w), where
    b = rho_bar * max of the input gain of (1)-(4) over the operating angles (variant_constants),
    rho_bar = max(1, rho_inf, rho_inf + rho_amp) bounding rho
  * saturate: the command sent is v clipped to |v| <= u_max = min(u0 - u_l_min, u_l_max - u0)/c_u
    (both valve voltages u0 +- c_u v of (2)-(3) in [u_l_min, u_l_max]); on a sample where the law's v
    is beyond u_max the forcing terms of (21)-(22) are off, so the estimates only leak

The plant as a valve makes it (shared/DESIGN.md's loop): each valve voltage u0 +- c_u*u clipped to
[u_l_min, u_l_max]; the viscous friction b_v acts unless [disturbance] includes_damping. A file without
[actuator] has no valve range (nothing is clipped, no saturation); one without [campaign] widens the
operating angles by nothing.
"""
import math
import tomllib
from functools import lru_cache

import numpy as np


# The README's defaults (its "Every params key" table), for the keys the oracle reads; written from the
# table, not from derivation/schema.py, so that a default changed in one place and not the other fails.
DEFAULTS = {
    "physical": {"c4": 0.0, "c_u": 1.0, "eps_max": 1.0},
    "initial": {"x1": 0.0, "x2": 0.0, "p_hat": [0.0, 0.0, 0.0], "g_hat": [0.0, 0.0, 0.0, 0.0]},
    "fault": {"rho_inf": 1.0, "rho_amp": 0.0, "rho_rate": 0.0, "phi_min": 0.0, "phi_max": 0.0,
              "phi_mode": "constant", "phi_seed": 0},
    "disturbance": {"a_sin": 0.0, "a_sgn": 0.0, "includes_damping": False},
    "controller": {"regressor": "paper", "discretization": "euler", "robust": "paper", "eps_w": 0.0},
}


def load(path):
    """The params file (params/paper.toml format), parsed with tomllib, with the documented defaults
    of every key the oracle reads filled in (omega_over_pi from frequency_hz: omega = 2 pi f)."""
    with open(path, "rb") as f:
        prm = tomllib.load(f)
    for section, keys in DEFAULTS.items():
        table = prm.setdefault(section, {})
        for k, v in keys.items():
            table.setdefault(k, v)
    fault, ref = prm["fault"], prm["reference"]
    fault.setdefault("rho_min", min(fault["rho_inf"], fault["rho_inf"] + fault["rho_amp"]))
    if "frequency_hz" in ref:
        ref["omega_over_pi"] = 2.0 * ref.pop("frequency_hz")
    return prm


NO_VALVES = {"u_l_min": -math.inf, "u_l_max": math.inf, "saturate": False}   # a file without [actuator]


def actuator(prm):
    """The file's [actuator] table, or no valve range (NO_VALVES) when it has none."""
    return prm.get("actuator", NO_VALVES)


def plant_coefficients(prm):
    """(omega1, omega2) of eqs (5), (7), corrected (c_u in omega2; omega1 multiplies x1)."""
    p = prm["physical"]
    c0, c1, c2, c3, cu = p["c0"], p["c1"], p["c2"], p["c3"], p["c_u"]
    J, r, u0, l0, e0 = p["J"], p["r"], p["u0"], p["l0"], p["eps0"]
    omega1 = 2.0 * c0 * u0 * r ** 2 * (2.0 * c1 * e0 + c2) / (l0 * J)
    omega2 = 2.0 * c0 * cu * r * (c1 * e0 ** 2 + c2 * e0 + c3) / J
    return float(omega1), float(omega2)


def reference(prm, t):
    """Section 5: yd = A*cos(w*t), w = omega_over_pi*pi, with its exact first two derivatives."""
    A = prm["reference"]["amplitude"]
    w = prm["reference"]["omega_over_pi"] * math.pi
    c, s = math.cos(w * t), math.sin(w * t)
    return A * c, -A * w * s, -A * w * w * c


def rho(prm, t):
    """Multiplicative fault of eq (6), Section 5: rho(t) = rho_inf + rho_amp*exp(-rho_rate*t)."""
    f = prm["fault"]
    return f["rho_inf"] + f["rho_amp"] * math.exp(-f["rho_rate"] * t)


@lru_cache(maxsize=None)
def _phi_draw(seed, lo, hi):
    return float(np.random.default_rng(seed).uniform(lo, hi))


def phi(prm):
    """Additive fault of eq (6): one uniform draw in [phi_min, phi_max] (phi_mode "constant")."""
    f = prm["fault"]
    if f.get("phi_mode", "constant") != "constant":
        raise ValueError("oracle supports phi_mode = 'constant' only")
    return _phi_draw(f["phi_seed"], f["phi_min"], f["phi_max"])


def _sign(a):
    """np.sign for a scalar: -1, 0 or +1 (sign(0) = 0)."""
    return 1.0 if a > 0 else (-1.0 if a < 0 else 0.0)


def d_s(prm, x1, x2):
    """Section 5 disturbance ("d_v", read as d_s of (5)): a_sin*sin(x1)*x2 + a_sgn*sgn(x1*x2)."""
    d = prm["disturbance"]
    return d["a_sin"] * math.sin(x1) * x2 + d["a_sgn"] * _sign(x1 * x2)


def input_gain(prm, theta):
    """d(x2')/du of (1)-(4) at the angle theta: (r c0 c_u/J)(g(eps1) + g(eps2)), g the force profile of (4)."""
    p = prm["physical"]
    g = lambda e: p["c1"] * e * e + p["c2"] * e + p["c3"]  # noqa: E731
    dlt = p["r"] * theta / p["l0"]
    return p["r"] * p["c0"] * p["c_u"] / p["J"] * (g(p["eps0"] + dlt) + g(p["eps0"] - dlt))


def operating_angle(prm):
    """The angles the input-gain bound covers: |theta| up to the largest reference amplitude plus the
    largest start (file, and campaign if any), and no further than both contractions stay in [0, eps_max]."""
    p, c = prm["physical"], prm.get("campaign", {"amplitude": [], "x1_0": []})
    amp = max([abs(prm["reference"]["amplitude"])] + [abs(a) for a in c.get("amplitude", [])])   # default: the file's
    start = max([abs(prm["initial"]["x1"])] + [abs(x) for x in c.get("x1_0", [])])
    eps_max = p.get("eps_max", 1.0)
    return min(amp + start, min(p["eps0"], eps_max - p["eps0"]) * p["l0"] / p["r"])


def variant_constants(prm):
    """b (input-gain bound), eps_w (cap of the widening) and u_max (valve limit on v) of the file.
    b = rho_bar * the largest input gain over the operating angles: g(eps0 + d) + g(eps0 - d) is even
    and quadratic in d, so its largest value is at d = 0 or at the largest angle."""
    f, p, a = prm["fault"], prm["physical"], actuator(prm)
    rho_bar = max(1.0, f["rho_inf"], f["rho_inf"] + f["rho_amp"])
    return {"b": rho_bar * max(input_gain(prm, 0.0), input_gain(prm, operating_angle(prm))),
            "eps_w": float(prm["controller"]["eps_w"]),
            "u_max": min(p["u0"] - a["u_l_min"], a["u_l_max"] - p["u0"]) / p["c_u"]}


def variant(prm):
    """(robust, saturate) the file selects: [controller] robust, [actuator] saturate."""
    return prm["controller"]["robust"], bool(actuator(prm)["saturate"])


def gains(prm):
    """Gains of (9), (18)-(22) from [gains], the sample period ts from [simulation], and the
    variant constants b, eps_w, u_max (used only by the variants that need them)."""
    g = {k: float(prm["gains"][k])
         for k in ("lambda_s", "gamma0", "gamma1", "gamma2", "h1", "h2", "eps_v")}
    g["ts"] = float(prm["simulation"]["ts"])
    g.update(variant_constants(prm))
    return g


def width(gw, g, robust):
    """The width of (20): eps_v ("paper"), or eps_v + min(2 ts b gw^2, eps_w) ("sampled")."""
    if robust == "paper":
        return g["eps_v"]
    if robust == "sampled":
        return g["eps_v"] + min(2.0 * g["ts"] * g["b"] * gw * gw, g["eps_w"])
    raise ValueError(f"unknown robust term {robust!r}")


def signals(x1, x2, yd, yd_dot, yd_ddot, p_hat, g_hat, g, regressor, robust="paper"):
    """Common part of (8), (9), (13), (17)-(20): returns v, s, phi_vec (list), w (list)."""
    p_hat, g_hat = [float(a) for a in p_hat], [float(a) for a in g_hat]
    e1, e2 = x1 - yd, x2 - yd_dot                                   # (8)
    s = g["lambda_s"] * e1 + e2                                      # (9)
    if regressor == "paper":
        phv = [e2, x1, 1.0]                                          # (13) as printed
    elif regressor == "reference":
        phv = [e2, x1, yd_ddot]                                      # (13) corrected, erratum (27)
    else:
        raise ValueError(f"unknown regressor {regressor!r}")
    v_a = -(p_hat[0] * phv[0] + p_hat[1] * phv[1] + p_hat[2] * phv[2])   # (19)
    nx = math.sqrt(x1 * x1 + x2 * x2)
    w = [1.0, nx, nx * nx, abs(v_a)]                                 # (17)
    gw = g_hat[0] * w[0] + g_hat[1] * w[1] + g_hat[2] * w[2] + g_hat[3] * w[3]
    v_r = -gw * math.tanh(s * gw / width(gw, g, robust))              # (20), tanh
    v = -g["gamma0"] * s + v_a + v_r                                 # (18)
    return float(v), float(s), phv, w


def law(x1, x2, yd, yd_dot, yd_ddot, p_hat, g_hat, g, regressor):
    """Continuous controller (8), (9), (17)-(22). Returns (v, s, p_hat_dot, g_hat_dot)."""
    v, s, phv, w = signals(x1, x2, yd, yd_dot, yd_ddot, p_hat, g_hat, g, regressor)
    g1, g2, h1, h2 = g["gamma1"], g["gamma2"], g["h1"], g["h2"]
    p_dot = np.array([g1 * s * phv[i] - h1 * g1 * p_hat[i] for i in range(3)])      # (21)
    g_dot = np.array([g2 * abs(s) * w[i] - h2 * g2 * g_hat[i] for i in range(4)])   # (22)
    return v, s, p_dot, g_dot


def step(x1, x2, yd, yd_dot, yd_ddot, p_hat, g_hat, g, regressor, discretization, robust="paper",
         saturate=False):
    """One sample of the C contract (pam_ftc.h): v, s from the estimates held at the start,
    then the estimates advanced over ts by Euler, or exactly ("exact": s*phi and |s|*w held,
    x' = b - a*x solved over ts). Returns (v, s, p_hat_next, g_hat_next).

    saturate: the returned v is the law's v clipped to [-u_max, u_max]; when the law's |v| > u_max
    the forcing s*phi, |s|*w is off for this sample (anti-windup): the estimates only leak."""
    v, s, phv, w = signals(x1, x2, yd, yd_dot, yd_ddot, p_hat, g_hat, g, regressor, robust)
    on = 1.0
    if saturate:
        u_max = g["u_max"]
        on = 1.0 if abs(v) <= u_max else 0.0
        v = max(-u_max, min(u_max, v))
    ts, g1, g2, h1, h2 = g["ts"], g["gamma1"], g["gamma2"], g["h1"], g["h2"]
    if discretization == "euler":
        pn = [p_hat[i] + ts * (on * g1 * s * phv[i] - h1 * g1 * p_hat[i]) for i in range(3)]
        gn = [g_hat[i] + ts * (on * g2 * abs(s) * w[i] - h2 * g2 * g_hat[i]) for i in range(4)]
    elif discretization == "exact":
        kp, kg = -math.expm1(-h1 * g1 * ts), -math.expm1(-h2 * g2 * ts)
        pn = [p_hat[i] + kp * (on * s * phv[i] / h1 - p_hat[i]) for i in range(3)]
        gn = [g_hat[i] + kg * (on * abs(s) * w[i] / h2 - g_hat[i]) for i in range(4)]
    else:
        raise ValueError(f"unknown discretization {discretization!r}")
    return v, s, np.array(pn), np.array(gn)


def valves(prm, t, v):
    """The two valve voltages the plant gets: u = rho*v + phi (6) sent as u0 +- c_u*u (2)-(3), each
    clipped to the valve's range [u_l_min, u_l_max] of [actuator]."""
    p, a = prm["physical"], actuator(prm)
    u = rho(prm, t) * v + phi(prm)
    lo, hi = a["u_l_min"], a["u_l_max"]
    return min(max(p["u0"] + p["c_u"] * u, lo), hi), min(max(p["u0"] - p["c_u"] * u, lo), hi)


def friction(prm, x2):
    """The viscous friction -(b_v/J)*x2 the plant adds to the file's disturbance, unless the file's
    [disturbance] declares includes_damping (then its d_s is the paper's lumped d_s of (5))."""
    if prm["disturbance"].get("includes_damping", False):
        return 0.0
    return -prm["physical"]["b_v"] / prm["physical"]["J"] * x2


def x2_dot_linear(prm, t, x1, x2, v):
    """Plant (7): x2' = omega1*x1 + omega2*u_a + d_s, where u_a = (u_l1 - u_l2)/(2 c_u) is the
    differential command the clipped valves apply (= rho*v + phi while neither clips)."""
    om1, om2 = plant_coefficients(prm)
    ul1, ul2 = valves(prm, t, v)
    u_a = (ul1 - ul2) / (2.0 * prm["physical"]["c_u"])
    return om1 * x1 + om2 * u_a + d_s(prm, x1, x2) + friction(prm, x2)


def x2_dot_nonlinear(prm, t, x1, x2, v):
    """Nonlinear model (1)-(4), corrected (1): J*theta'' + b_v*theta' + d = (F1 - F2)*r with each
    muscle's pressure from its clipped valve; d = -J*d_s (the file's disturbance as an acceleration),
    and under includes_damping d = -J*d_s - b_v*theta' (the friction is inside the lumped d_s)."""
    p = prm["physical"]
    c0, c1, c2, c3, c4 = p["c0"], p["c1"], p["c2"], p["c3"], p["c4"]
    J, bv, r, l0, e0 = p["J"], p["b_v"], p["r"], p["l0"], p["eps0"]
    ul1, ul2 = valves(prm, t, v)
    P1, P2 = c0 * ul1, c0 * ul2                                      # (2), (3)
    eps1 = e0 + r * x1 / l0
    eps2 = e0 - r * x1 / l0
    F1 = P1 * (c1 * eps1 ** 2 + c2 * eps1 + c3) + c4                 # (4)
    F2 = P2 * (c1 * eps2 ** 2 + c2 * eps2 + c3) + c4
    d = -J * d_s(prm, x1, x2) - (bv * x2 if prm["disturbance"].get("includes_damping", False) else 0.0)
    return ((F1 - F2) * r - bv * x2 - d) / J                         # (1), corrected


_PLANTS = {"linear": x2_dot_linear, "nonlinear": x2_dot_nonlinear}


def closed_loop_rhs(prm, t, X, plant="linear", regressor=None):
    """Continuous closed loop (7) or (1)-(4) with (18)-(22); X = [x1, x2, p_hat(3), g_hat(4)]."""
    regressor = regressor or prm["controller"]["regressor"]
    x1, x2 = float(X[0]), float(X[1])
    yd, yd_dot, yd_ddot = reference(prm, t)
    v, _, p_dot, g_dot = law(x1, x2, yd, yd_dot, yd_ddot, X[2:5], X[5:9], gains(prm), regressor)
    x2d = _PLANTS[plant](prm, t, x1, x2, v)
    return np.concatenate(([x2, x2d], p_dot, g_dot))


def simulate_sampled(prm, plant="linear", regressor=None, discretization=None, horizon=None,
                     substeps=4, rounding_seed=None, robust=None, saturate=None):
    """Sampled-data loop: step() at t_k = k*ts, v held over [t_k, t_k + ts], plant integrated
    by `substeps` classical RK4 steps. Records the estimates used at each sample (and v as sent,
    i.e. clipped with saturation). robust, saturate: None takes the file's choice.

    rounding_seed: if given, every controller result (v, the next estimates) is moved by one ulp up
    or down at random each sample: an implementation as correct as this one that rounds
    differently, to measure how far such a difference alone carries the loop where it is chaotic."""
    noise = None if rounding_seed is None else np.random.default_rng(rounding_seed)
    one_ulp = lambda x: np.nextafter(x, np.where(noise.random(np.shape(x)) < 0.5, -np.inf, np.inf))
    regressor = regressor or prm["controller"]["regressor"]
    discretization = discretization or prm["controller"]["discretization"]
    robust = robust or variant(prm)[0]
    saturate = variant(prm)[1] if saturate is None else saturate
    horizon = prm["simulation"]["horizon"] if horizon is None else horizon
    g = gains(prm)
    ts = g["ts"]
    N = int(round(horizon / ts))
    f = _PLANTS[plant]
    x1, x2 = float(prm["initial"]["x1"]), float(prm["initial"]["x2"])
    p_hat = np.array(prm["initial"]["p_hat"], dtype=float)
    g_hat = np.array(prm["initial"]["g_hat"], dtype=float)
    out = {k: np.empty(N) for k in ("t", "x1", "x2", "v", "s")}
    out["p_hat"], out["g_hat"] = np.empty((N, 3)), np.empty((N, 4))
    h = ts / substeps
    for k in range(N):
        tk = k * ts
        v, s, p_next, g_next = step(x1, x2, *reference(prm, tk), p_hat, g_hat, g,
                                    regressor, discretization, robust, saturate)
        if noise is not None:
            v, p_next, g_next = float(one_ulp(v)), one_ulp(np.asarray(p_next)), one_ulp(np.asarray(g_next))
        out["t"][k], out["x1"][k], out["x2"][k], out["v"][k], out["s"][k] = tk, x1, x2, v, s
        out["p_hat"][k], out["g_hat"][k] = p_hat, g_hat
        for j in range(substeps):                                    # classical RK4, v held
            t = tk + j * h
            k1a, k1b = x2, f(prm, t, x1, x2, v)
            k2a, k2b = x2 + h / 2 * k1b, f(prm, t + h / 2, x1 + h / 2 * k1a, x2 + h / 2 * k1b, v)
            k3a, k3b = x2 + h / 2 * k2b, f(prm, t + h / 2, x1 + h / 2 * k2a, x2 + h / 2 * k2b, v)
            k4a, k4b = x2 + h * k3b, f(prm, t + h, x1 + h * k3a, x2 + h * k3b, v)
            x1 += h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
            x2 += h / 6 * (k1b + 2 * k2b + 2 * k3b + k4b)
        p_hat, g_hat = p_next, g_next
    out["x_final"] = np.array([x1, x2])
    return out


def simulate_continuous(prm, plant="linear", regressor=None, horizon=None, h=1e-3):
    """Fixed-step classical RK4 of closed_loop_rhs over [0, horizon], N = round(horizon/h)."""
    horizon = prm["simulation"]["horizon"] if horizon is None else horizon
    N = int(round(horizon / h))
    X = np.empty((N + 1, 9))
    X[0] = np.concatenate(([prm["initial"]["x1"], prm["initial"]["x2"]],
                           prm["initial"]["p_hat"], prm["initial"]["g_hat"]))
    t = np.arange(N + 1) * h

    def F(tt, xx):
        return closed_loop_rhs(prm, tt, xx, plant, regressor)

    for k in range(N):
        tk, x = k * h, X[k]
        k1 = F(tk, x)
        k2 = F(tk + h / 2, x + h / 2 * k1)
        k3 = F(tk + h / 2, x + h / 2 * k2)
        k4 = F(tk + h, x + h * k3)
        X[k + 1] = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return {"t": t, "X": X}
