"""The continuous-time controller integrated with the plant (fixed-step RK4 of the closed loop)."""
from __future__ import annotations

import casadi as ca
import numpy as np

from codegen.functions import closed_loop_rhs, controller_law, rk4_step
from derivation.params import Params

from .sil import reference, valve_records, variant


def run_continuous(params: Params, plant: str = "linear", regressor: str | None = None,
                   horizon: float | None = None, h: float | None = None) -> dict:
    """RK4 with step h of X = [x1, x2, p_hat, G_hat], in one CasADi call (mapaccum).

    The default h = ts/10 resolves the transient, where the robust term's slope (G_hat^T w)^2/eps_v
    is large: x1(20 s) agrees with h = ts/4 to 1e-7 rad. Returns t (N+1), x1, x2, p_hat, g_hat and
    the controller's v and s at every grid point, and ``stopped``: None, or for a loop that diverged
    (the integration overflows to inf/NaN) {"t": first grid time with a non-finite value, "reason"};
    the arrays then end before that time. ``u``, ``u_l1``, ``u_l2``: the command the valves received
    and their limited voltages at every grid point (sil.valve_records).
    """
    params = variant(params, regressor)
    h = h or params.simulation.ts / 10
    n = round((horizon if horizon is not None else params.simulation.horizon) / h)
    step = rk4_step(closed_loop_rhs(params, plant), h)
    X, t = ca.SX.sym("X", 9), ca.SX.sym("t")
    loop = ca.Function("acc", [X, t], [step(t, X)]).mapaccum("loop", n)
    ts = np.arange(n + 1) * h
    X0 = [params.initial.x1, params.initial.x2, *params.initial.p_hat, *params.initial.g_hat]
    traj = np.hstack([np.array(X0)[:, None], np.asarray(loop(X0, ts[:-1][None, :]))]).T
    ref = np.array([reference(params, tk) for tk in ts])
    g = params.gains
    law = controller_law(params.controller.regressor).map(n + 1)
    v, s, _, _ = law(traj[:, 0][None], traj[:, 1][None], ref[:, 0][None], ref[:, 1][None], ref[:, 2][None],
                     traj[:, 2:5].T, traj[:, 5:9].T, g.lambda_s, g.gamma0, g.gamma1, g.gamma2, g.h1, g.h2, g.eps_v)
    run = {"t": ts, "x1": traj[:, 0], "x2": traj[:, 1], "p_hat": traj[:, 2:5], "g_hat": traj[:, 5:9],
           "v": np.asarray(v).ravel(), "s": np.asarray(s).ravel(), "stopped": None}
    run.update(valve_records(params, ts, run["v"]))
    finite = np.isfinite(traj).all(axis=1) & np.isfinite(run["v"]) & np.isfinite(run["s"])
    if not finite.all():
        k = int(np.argmin(finite))
        what = "closed-loop state" if not np.isfinite(traj[k]).all() else "control law output v, s"
        run = {key: val[:k] for key, val in run.items() if key != "stopped"}
        run["stopped"] = {"t": float(ts[k]), "reason": f"{what} not finite (RK4 of the continuous law)"}
    return run
