"""The paper's Section 5 loop as one ODE, for a controller written from its equations.

Shares no code with ``hysteresis_ftc``. The plant (25), the Bouc-Wen
actuators (2) in standard form with ``mu = chi1 = L = 1``, ``chi2 = 0``
(``zeta' = uc' - |uc'| zeta``, ``v = uc + zeta``), the failures (3)
(``u = rho v + u_k`` after the failure instant) and the update laws
(12)-(13) are written out here by hand; the controller is a
:class:`Controller`: sympy expressions of the plant state, the estimates,
the time and its own states, written in each test module from the
equations of the design's paper. Its command rate ``uc'`` (which drives the
Bouc-Wen law) is sympy's derivative of its ``uc`` along the loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

#: Section 5 and the values (26).
THETA = 2.0
C1 = C2 = 60.0
GAMMA, GAMMA_K = 0.0005, 0.0001
X0 = (0.3, 0.0)
A_HAT0, K_HAT0 = 1.5, (0.4, 0.0, 0.0)

x1, x2, a_hat, k1, k2, k3, t = sp.symbols("x1 x2 a_hat k1 k2 k3 t", real=True)
#: The arguments every controller expression may use, besides its own states.
ARGS = (x1, x2, a_hat, k1, k2, k3, t)

# The model's known functions (25) and the reference, as sympy expressions.
PHI1, PHI2 = 1 + x1**2, 1 + sp.sin(x1)
BETA1, BETA2 = sp.Rational(19, 10) + sp.sin(x1) / 10, sp.exp(x1)
DELTA = sp.Rational(2, 5) * x1**2
YR = sp.sin(3 * t)
GAIN = sp.exp(sp.Rational(5, 2) * sp.atan(t))  # the bounded reading of the gain

#: The failure segments of Cases 1-3: ``(t_start, rho, u_k)``.
CASES = {
    1: [(0.0, (1.0, 1.0), (0.0, 0.0))],
    2: [(0.0, (1.0, 1.0), (0.0, 0.0)), (3.0, (0.0, 1.0), (45.0, 0.0))],
    3: [(0.0, (1.0, 1.0), (0.0, 0.0)), (3.0, (1.0, 0.0), (0.0, 40.0)),
        (6.0, (0.4, 0.0), (0.0, 40.0))],
}


def high_gain_terms(z_rho):
    """The three high-gain terms of (8): ``-g (1 + delta^2 + beta_1^2 + beta_2^2) z_rho``."""
    return -GAIN * z_rho - GAIN * DELTA**2 * z_rho - GAIN * (BETA1**2 + BETA2**2) * z_rho


@dataclass
class Controller:
    """A controller for the plant (25), from its paper's equations.

    ``uc`` (two expressions), ``z_rho``, ``tau`` (the scalar tuning function
    of (12)) and ``omega`` (three entries, for (13)) are expressions of
    :data:`ARGS` and ``states``; ``rates`` the states' derivatives and
    ``start`` their initial values, expressions of :data:`ARGS` only.
    """

    uc: list
    z_rho: sp.Expr
    tau: sp.Expr
    omega: list
    states: tuple = ()
    rates: list = field(default_factory=list)
    start: list = field(default_factory=list)

    def compiled(self):
        args = (*ARGS, *self.states)
        grads = [[sp.diff(u, s) for s in args] for u in self.uc]
        return (sp.lambdify(args, [self.uc, grads, self.z_rho, self.tau, self.omega,
                                   list(self.rates)], "math"),
                sp.lambdify(ARGS, list(self.start), "math"))


def _rhs(tt, s, law, n_c, rho, uk, b, gamma_k):
    """The whole loop as one ODE: plant, actuators, update laws, controller states."""
    x1v, x2v, zeta1, zeta2, ah, k1v, k2v, k3v = s[:8]
    cs = s[8:8 + n_c]
    uc, grads, z_rho, tau, omega, crates = law(x1v, x2v, ah, k1v, k2v, k3v, tt, *cs)
    v = (uc[0] + zeta1, uc[1] + zeta2)
    u = (rho[0] * v[0] + uk[0], rho[1] * v[1] + uk[1])
    beta1, beta2 = 1.9 + 0.1 * math.sin(x1v), math.exp(x1v)
    eta = 0.1 * x1v**2 * (1 + math.sin(tt)) * (1 + math.sin(x2v))
    dx1 = x2v + THETA * (1 + x1v**2)
    dx2 = THETA * (1 + math.sin(x1v)) + b[0] * beta1 * u[0] + b[1] * beta2 * u[1] + eta
    dah = GAMMA * tau
    dk = [-g * w * z_rho for g, w in zip(gamma_k, omega)]
    rates = (dx1, dx2, dah, *dk, 1.0, *crates)
    uc_dot = [sum(gi * r for gi, r in zip(gr, rates)) for gr in grads]
    dzeta = [ud - abs(ud) * z for ud, z in zip(uc_dot, (zeta1, zeta2))]
    return [dx1, dx2, *dzeta, dah, *dk, *crates]


def simulate_reference(controller, case, grid, *, rtol, atol, b=(1.0, 1.0),
                       gamma_k=(GAMMA_K,) * 3, k_hat0=K_HAT0):
    """Integrate the loop of ``controller`` on ``grid`` through the failures of ``case``.

    Returns
    -------
    dict
        ``y``, ``u[0]``, ``u[1]``, ``a_hat[0]``, ``k_hat[j]`` and the
        controller's states ``c[k]`` on the grid.
    """
    law, start = controller.compiled()
    n_c = len(controller.states)
    s = [*X0, 0.0, 0.0, A_HAT0, *k_hat0]
    s += list(start(*X0, A_HAT0, *k_hat0, 0.0))
    segments = [seg for seg in CASES[case] if seg[0] < grid[-1]]
    bounds = [seg[0] for seg in segments] + [grid[-1]]
    states, us = [], []
    for k, (t0, rho, uk) in enumerate(segments):
        t1 = bounds[k + 1]
        last = k == len(segments) - 1
        sel = grid[(grid >= t0) & ((grid <= t1) if last else (grid < t1))]
        sol = solve_ivp(_rhs, (t0, t1), s, method="LSODA", rtol=rtol, atol=atol,
                        t_eval=sel, dense_output=True, args=(law, n_c, rho, uk, b, gamma_k))
        assert sol.success, sol.message
        states.append(sol.y)
        for tt, col in zip(sol.t, sol.y.T):
            uc = law(*col[[0, 1, 4, 5, 6, 7]], tt, *col[8:8 + n_c])[0]
            us.append([rho[0] * (uc[0] + col[2]) + uk[0], rho[1] * (uc[1] + col[3]) + uk[1]])
        s = sol.sol(t1)
    X, U = np.hstack(states), np.array(us).T
    out = {"y": X[0], "u[0]": U[0], "u[1]": U[1], "a_hat[0]": X[4]}
    out.update({f"k_hat[{j}]": X[5 + j] for j in range(3)})
    out.update({f"c[{k}]": X[8 + k] for k in range(n_c)})
    return out


# --------------------------------------------------------------------------
# comparisons of the package with the reference (these drive the package)


def block_inputs(block, rng, at):
    """Random inputs of a controller block by name; ``yr[k]`` those of ``y_r`` at ``at``."""
    values = {name: float(rng.uniform(-1.0, 1.0)) for name in block.input_labels}
    for k in range(4):
        values[f"yr[{k}]"] = float(sp.diff(YR, t, k).subs(t, at))
    return values


def compare_at_random_points(block, controller, *, n_points=8, seed=3, adjust=None,
                             rtol=1e-9):
    """The block's command, command rate, ``z_rho``, ``tau``, ``omega`` and state
    rates against the reference's formulas at random inputs, states and times.

    The states are uniform on [-1, 1]; ``adjust(values, at, rng)`` may change
    the drawn inputs (by name) at the time ``at``.
    """
    rng = np.random.default_rng(seed)
    law, _ = controller.compiled()
    for _ in range(n_points):
        tt = float(rng.uniform(0.0, 10.0))
        values = block_inputs(block, rng, tt)
        if adjust is not None:
            adjust(values, tt, rng)
        xs = rng.uniform(-1.0, 1.0, size=block.nstates)
        u = np.array([values[n] for n in block.input_labels])
        got = dict(zip(block.output_labels, block.output(tt, xs, u)))
        args = [values["x[0]"], values["x[1]"], values["a_hat[0]"], values["k_hat[0]"],
                values["k_hat[1]"], values["k_hat[2]"], tt, *xs]
        uc, grads, z_rho, tau, omega, rates = law(*args)
        known = [values["x_dot[0]"], values["x_dot[1]"], values["a_hat_dot[0]"],
                 values["k_hat_dot[0]"], values["k_hat_dot[1]"], values["k_hat_dot[2]"]]
        uc_dot = [sum(g * r for g, r in zip(gr, [*known, 1.0, *rates])) for gr in grads]
        np.testing.assert_allclose([got["uc[0]"], got["uc[1]"]], uc, rtol=rtol, atol=1e-12)
        np.testing.assert_allclose([got["uc_dot[0]"], got["uc_dot[1]"]], uc_dot,
                                   rtol=rtol, atol=1e-10)
        np.testing.assert_allclose([got["z[1]"], got["tau[0]"]], [z_rho, tau], rtol=rtol,
                                   atol=1e-12)
        np.testing.assert_allclose([got[f"omega[{j}]"] for j in range(3)], omega,
                                   rtol=rtol, atol=1e-12)
        if block.nstates:
            np.testing.assert_allclose(block.dynamics(tt, xs, u), rates, rtol=rtol,
                                       atol=1e-12)


def trajectory(controller, loop, *, case=3, t_final=7.0, n_points=701, **reference):
    """The reference's signals and the package's response of ``loop`` on one grid,
    both integrated at rtol 1e-11, atol 1e-13."""
    from hysteresis_ftc import simulate

    grid = np.linspace(0.0, t_final, n_points)
    truth = simulate_reference(controller, case, grid, rtol=1e-11, atol=1e-13, **reference)
    response = simulate(loop, t_final, n_points=n_points, rtol=1e-11, atol=1e-13,
                        max_steps=500_000)
    np.testing.assert_allclose(response.time, grid, atol=1e-12)
    return truth, response


def largest_gaps(truth, response, signals=("y", "a_hat[0]", "k_hat[0]")):
    """``{signal: max |package - reference|}``."""
    return {s: float(np.max(np.abs(np.asarray(response.outputs[s]) - truth[s])))
            for s in signals}
