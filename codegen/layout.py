"""The firmware API's data layout, once: struct members with units and equations.

The templates render the C structs from these lists, the loader builds its ctypes structures
from them, and functions.py names the CasADi step's inputs and outputs after them, so the three
can never disagree.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Member:
    name: str
    size: int        # 1 = scalar, n = array of n
    unit: str
    equation: str
    meaning: str


GAINS = [
    Member("lambda_s", 1, "1/s", "9", "slope of the filtered error s = lambda_s*e1 + e2"),
    Member("gamma0", 1, "V*s/rad", "18", "feedback gain on s in v = -gamma0*s + v_a + v_r"),
    Member("gamma1", 1, "1/s per unit of s*phi", "21", "adaptation gain of p_hat"),
    Member("gamma2", 1, "1/s per unit of |s|*w", "22", "adaptation gain of G_hat"),
    Member("h1", 1, "1", "21", "leakage of p_hat (p_hat decays at rate h1*gamma1)"),
    Member("h2", 1, "1", "22", "leakage of G_hat (G_hat decays at rate h2*gamma2)"),
    Member("eps_v", 1, "V*rad/s", "20", "smoothing width of the robust term tanh(s*G_hat^T w/eps_v)"),
    Member("ts", 1, "s", "21-22", "sample period: the estimates advance by ts per call"),
]

STATE = [
    Member("p_hat", 3, "V/(rad/s), V/rad, V (paper) or V*s^2/rad (reference)", "19, 21",
           "estimate of p, the regressor weights of v_a = -p_hat^T phi"),
    Member("g_hat", 4, "V, V/rad, V/rad^2, 1", "20, 22",
           "estimate of G = [lambda0, lambda1, lambda2, beta], the robust term's bound weights"),
]

INPUT = [
    Member("x1", 1, "rad", "7", "measured joint angle theta"),
    Member("x2", 1, "rad/s", "7", "measured joint angular velocity"),
    Member("yd", 1, "rad", "8", "reference angle x_{1,d}"),
    Member("yd_dot", 1, "rad/s", "8", "reference velocity x_{2,d} = d/dt yd"),
    Member("yd_ddot", 1, "rad/s^2", "8", "reference acceleration d/dt x_{2,d} (used by the 'reference' regressor)"),
]

OUTPUT = [
    Member("v", 1, "V", "18", "v = -gamma0*s + v_a + v_r: the differential command u of eqs (2)-(3), V "
                              "(under a fault the valves receive rho*v + phi; pam_ftc_valve_voltages gives u_l1, u_l2)"),
    Member("s", 1, "rad/s", "9", "filtered tracking error s = lambda_s*(x1 - yd) + (x2 - yd_dot)"),
]

# The CasADi step function: inputs = INPUT scalars, then the state arrays, then the GAINS;
# outputs = OUTPUT scalars, then the next state arrays.
STEP_INPUTS = [*INPUT, *STATE, *GAINS]
STEP_OUTPUTS = [*OUTPUT, *(Member(m.name + "_next", m.size, m.unit, m.equation, "value after one sample")
                           for m in STATE)]

# Compile-time constants of a step variant (robust 'sampled', saturate): extra inputs of the CasADi step, printed as
# macros of the generated header, present only in the variants that use them.
CONSTANTS = [
    Member("input_gain_max", 1, "1/(V*s^2)", "20, sampled",
           "b = rho_bar*omega2 >= rho(t)*omega2, rho_bar = max(1, rho_inf, rho_inf + rho_amp): input gain bound"),
    Member("eps_w", 1, "V*rad/s", "20, sampled", "cap of the widening: eps_s = eps_v + min(2*ts*b*(G_hat^T w)^2, eps_w)"),
    Member("u_max", 1, "V", "valve limit", "admissible |v|: u_max = min(u0 - u_l_min, u_l_max - u0)/c_u"),
]
MACROS = {"input_gain_max": "PAM_FTC_INPUT_GAIN_MAX", "eps_w": "PAM_FTC_EPS_W", "u_max": "PAM_FTC_V_MAX"}


def step_constants(robust: str = "paper", saturate: bool = False) -> list[Member]:
    """The CONSTANTS a variant's step reads: b and eps_w for robust 'sampled', u_max with saturation."""
    names = (["input_gain_max", "eps_w"] if robust == "sampled" else []) + (["u_max"] if saturate else [])
    return [m for m in CONSTANTS if m.name in names]


# The valves of eqs (2)-(3), compile-time constants of every build (printed as header macros, not step
# inputs): pam_ftc_valve_voltages maps out->v, the differential command u, to u_l1 = u0 + c_u*u (muscle 1,
# eps1 = eps0 + r*theta/l0, the one that pulls theta positive) and u_l2 = u0 - c_u*u, each limited to
# the valve's physical range [u_l_min, u_l_max].
VALVE = [
    Member("u0", 1, "V", "2-3", "bias voltage of both valves ([physical] u0)"),
    Member("c_u", 1, "V/V", "2-3", "voltage coefficient: u_l1 = u0 + c_u*u, u_l2 = u0 - c_u*u ([physical] c_u)"),
    Member("u_l_min", 1, "V", "2-3", "lowest voltage a valve takes ([actuator] u_l_min)"),
    Member("u_l_max", 1, "V", "2-3", "highest voltage a valve takes ([actuator] u_l_max)"),
]
VALVE_MACROS = {"u0": "PAM_FTC_U0", "c_u": "PAM_FTC_C_U", "u_l_min": "PAM_FTC_U_L_MIN", "u_l_max": "PAM_FTC_U_L_MAX"}

# Every function of the API, as the unprefixed build names it (--prefix renames them all).
FUNCTIONS = ("pam_ftc_gains_default", "pam_ftc_set_gains", "pam_ftc_init", "pam_ftc_step", "pam_ftc_valve_voltages")
