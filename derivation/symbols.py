"""Table 1's symbols and the controller's, defined once for the whole derivation.

Physical constants are positive where the paper's model makes them so (J, r, l0, u0, c0, c_u);
the force-model coefficients c1..c4 and eps0 are plain reals, because the sign of omega2 (the
control direction) depends on them and is checked, not assumed.
"""
import sympy as sp

t = sp.Symbol("t", real=True)

# Table 1 and eqs (1)-(4)
T = sp.Symbol("T", real=True)                      # driving moment of the mechanism
J = sp.Symbol("J", positive=True)                  # moment of inertia
b_v = sp.Symbol("b_v", positive=True)              # damping coefficient
r = sp.Symbol("r", positive=True)                  # radius of the joint
l0 = sp.Symbol("l_0", positive=True)               # initial muscle length
c0 = sp.Symbol("c_0", positive=True)               # proportionality factor (pressure per volt)
c_u = sp.Symbol("c_u", positive=True)              # voltage coefficient
u0 = sp.Symbol("u_0", positive=True)               # initial voltage
c1, c2, c3, c4 = sp.symbols("c_1 c_2 c_3 c_4", real=True)
eps0 = sp.Symbol(r"\varepsilon_0", real=True)        # initial contraction ratio
k0 = sp.Symbol("k_0", real=True)                   # printed in eq (5), never defined
theta = sp.Symbol("theta", real=True)              # joint angle
theta_dot = sp.Symbol(r"\dot{\theta}", real=True)
theta_ddot = sp.Symbol(r"\ddot{\theta}", real=True)
u = sp.Symbol("u", real=True)                      # the differential command the valves receive, u_l = u0 +- c_u*u (2)-(3)
d = sp.Symbol("d", real=True)                      # external disturbance

# Eqs (5)-(7)
omega1, omega2 = sp.symbols("omega_1 omega_2", real=True)
d_s = sp.Symbol("d_s", real=True)
rho = sp.Symbol("rho", positive=True)              # multiplicative fault
rho_min = sp.Symbol("rho_min", positive=True)
phi = sp.Symbol("phi", real=True)                  # additive fault
v = sp.Symbol("v", real=True)                      # designed control signal
x1, x2 = sp.symbols("x_1 x_2", real=True)

# Eqs (8)-(22)
x1d, x2d, x2d_dot = sp.symbols(r"x_{1d} x_{2d} \dot{x}_{2d}", real=True)
e1, e2, s = sp.symbols("e_1 e_2 s", real=True)
lambda_s = sp.Symbol("lambda_s", positive=True)
eta = sp.Symbol("eta", positive=True)              # rho_min * omega2
gamma0, gamma1, gamma2 = sp.symbols("gamma_0 gamma_1 gamma_2", positive=True)
h1, h2 = sp.symbols("h_1 h_2", positive=True)
eps_v = sp.Symbol(r"\varepsilon_v", positive=True)
lambda0, lambda1, lambda2 = sp.symbols("lambda_0 lambda_1 lambda_2", nonnegative=True)
beta = sp.Symbol("beta", nonnegative=True)
v_a, v_r = sp.symbols("v_a v_r", real=True)
p_hat = sp.Matrix(sp.symbols(r"\hat{p}_1:4", real=True))
g_hat = sp.Matrix(sp.symbols(r"\hat{\mathcal{G}}_1:5", real=True))

# The sampled loop's robust term (widened width) and the valve limits: compile-time constants of the step
input_gain_max = sp.Symbol("b", positive=True)       # b >= rho(t)*d(x2')/du over the operating range (derivation/input_gain.py)
eps_w = sp.Symbol(r"\varepsilon_w", nonnegative=True)  # cap of the widening of eq (20)'s width, V*rad/s
u_max = sp.Symbol("u_{max}", positive=True)          # admissible |u|: both valve voltages in range, V
