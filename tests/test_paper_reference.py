"""The composed block diagram of the paper's Cases 1 and 3 against an
independent single-ODE implementation of the same equations.

The reference below shares no code with ``hysteresis_ftc`` (the package is
imported only to build and simulate the block diagram). It writes out by
hand, for the paper's Section 5:

* the plant (25): ``x1' = x2 + theta (1 + x1^2)``,
  ``x2' = theta (1 + sin x1) + b1 beta1 u1 + b2 beta2 u2 + eta``;
* Bouc-Wen (2) in standard form with ``mu = 1``, ``chi1 = 1``,
  ``chi2 = 0``, ``L = 1``: ``zeta' = uc' - |uc'| zeta``, ``v = uc + zeta``;
* the failures (3): ``u = rho v + u_k`` after the failure instant;
* the controller (5)-(11) for rho = 2 with the gain ``exp(2.5 atan t)``,
  its command derivative ``uc'`` differentiated with sympy here;
* the update laws (12)-(13) and the values (26).

Errors are normalised scipy-style by ``atol + rtol * max|signal|`` (the
maximum over the run, since ``y`` and ``u`` cross zero). A tolerance-
controlled integration is accurate to the tolerance times the problem's
error amplification, which for this loop is large (high gains, Bouc-Wen
switching). So the bound is calibrated on the reference itself: the
package at (rtol, atol) must be as close to a reference integrated 100
times more tightly as the same reference integrated at (rtol, atol) is,
up to a factor FACTOR (plus SLACK tolerance units). A wrong term anywhere
in the loop gives errors of 1e3 tolerance units and more.
"""

import functools
import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from hysteresis_ftc import simulate
from hysteresis_ftc.systems import paper

RTOL, ATOL = 1e-9, 1e-11
TIGHT = 1e-2  # the reference "truth" is integrated at RTOL * TIGHT, ATOL * TIGHT
FACTOR, SLACK = 5.0, 5.0

# Section 5 and (26).
THETA, B = 2.0, (1.0, 1.0)
C1 = C2 = 60.0
GAMMA, GAMMA_K = 0.0005, 0.0001
S0 = dict(x1=0.3, x2=0.0, zeta1=0.0, zeta2=0.0, a_hat=1.5, k1=0.4, k2=0.0, k3=0.0)
ORDER = list(S0)  # reference state order


@functools.cache
def _controller():
    """The control law (11) for rho = 2, written out from (5)-(10).

    Returns a function of ``(x1, x2, a_hat, k1, k2, k3, t)`` giving
    ``uc``, the gradients of ``uc`` with respect to those seven arguments
    (for the exact ``uc'``), ``z2``, ``tau2`` and ``omega``.
    """
    x1, x2, ah, k1, k2, k3, t = sp.symbols("x1 x2 a_hat k1 k2 k3 t")
    c1, c2, Gamma = sp.Integer(60), sp.Integer(60), sp.Rational(5, 10000)
    yr, yr1, yr2 = sp.sin(3 * t), 3 * sp.cos(3 * t), -9 * sp.sin(3 * t)
    g = sp.exp(sp.Rational(5, 2) * sp.atan(t))  # the bounded reading of f
    phi1, phi2 = 1 + x1**2, 1 + sp.sin(x1)
    beta1, beta2 = sp.Rational(19, 10) + sp.sin(x1) / 10, sp.exp(x1)
    delta = sp.Rational(2, 5) * x1**2

    z1 = x1 - yr
    alpha1 = -c1 * z1 - phi1 * ah  # (6)
    da1_dx1 = -c1 - 2 * x1 * ah  # partial derivatives of alpha1, by hand
    da1_dyr = c1
    da1_dah = -phi1
    z2 = x2 - yr1 - alpha1  # (5)
    omega2 = phi2 - da1_dx1 * phi1  # (9)
    tau2 = phi1 * z1 + omega2 * z2  # (6), (9)
    alpha2 = (-omega2 * ah - z1 - c2 * z2 + yr2  # (8), phi0 = 0
              + da1_dx1 * x2 + da1_dyr * yr1
              + da1_dah * Gamma * tau2
              - g * z2 - g * delta**2 * z2 - g * (beta1**2 + beta2**2) * z2)
    k_omega = k1 * alpha2 + k2 * beta1 + k3 * beta2  # (10)
    uc = [k_omega / beta1, k_omega / beta2]  # (11), sign(b) = +1
    args = (x1, x2, ah, k1, k2, k3, t)
    grads = [[sp.diff(u, s) for s in args] for u in uc]
    # Hand-written partials agree with sympy's.
    assert sp.simplify(sp.diff(alpha1, x1) - da1_dx1) == 0
    assert sp.simplify(sp.diff(alpha1, ah) - da1_dah) == 0
    return sp.lambdify(args, [uc, grads, z2, tau2, [alpha2, beta1, beta2]], "math")


def _rhs(t, s, rho, uk):
    """The whole loop (25), (2), (3), (11)-(13) as one ODE."""
    x1, x2, zeta1, zeta2, ah, k1, k2, k3 = s
    uc, grads, z2, tau2, omega = _controller()(x1, x2, ah, k1, k2, k3, t)
    v = (uc[0] + zeta1, uc[1] + zeta2)
    u = (rho[0] * v[0] + uk[0], rho[1] * v[1] + uk[1])
    beta1, beta2 = 1.9 + 0.1 * math.sin(x1), math.exp(x1)
    eta = 0.1 * x1**2 * (1 + math.sin(t)) * (1 + math.sin(x2))
    dx1 = x2 + THETA * (1 + x1**2)
    dx2 = THETA * (1 + math.sin(x1)) + B[0] * beta1 * u[0] + B[1] * beta2 * u[1] + eta
    dah = GAMMA * tau2
    dk = [-GAMMA_K * w * z2 for w in omega]
    rates = (dx1, dx2, dah, *dk, 1.0)
    uc_dot = [sum(gi * r for gi, r in zip(gr, rates)) for gr in grads]
    dzeta = [ud - abs(ud) * z for ud, z in zip(uc_dot, (zeta1, zeta2))]
    return [dx1, dx2, *dzeta, dah, *dk]


def _reference(grid, segments, rtol, atol):
    """Integrate the reference segment by segment.

    ``segments`` is a list of ``(t_start, rho, uk)``; returns the states
    (8, n) and the actuator outputs ``u`` (2, n) on ``grid``.
    """
    s = [S0[k] for k in ORDER]
    t_final = grid[-1]
    bounds = [seg[0] for seg in segments] + [t_final]
    states, us = [], []
    for k, (t0, rho, uk) in enumerate(segments):
        t1 = bounds[k + 1]
        last = k == len(segments) - 1
        sel = grid[(grid >= t0) & ((grid <= t1) if last else (grid < t1))]
        sol = solve_ivp(_rhs, (t0, t1), s, method="LSODA", rtol=rtol, atol=atol,
                        t_eval=sel, dense_output=True, args=(rho, uk))
        assert sol.success, sol.message
        states.append(sol.y)
        for tt, col in zip(sol.t, sol.y.T):
            x1, x2, zeta1, zeta2, ah, k1, k2, k3 = col
            uc = _controller()(x1, x2, ah, k1, k2, k3, tt)[0]
            us.append([rho[0] * (uc[0] + zeta1) + uk[0], rho[1] * (uc[1] + zeta2) + uk[1]])
        s = sol.sol(t1)
    return np.hstack(states), np.array(us).T


def _signals_reference(states, u):
    ix = {k: i for i, k in enumerate(ORDER)}
    return {"y": states[ix["x1"]], "u[0]": u[0], "u[1]": u[1],
            "a_hat[0]": states[ix["a_hat"]], "k_hat[0]": states[ix["k1"]],
            "k_hat[1]": states[ix["k2"]], "k_hat[2]": states[ix["k3"]]}


def _normalised(sig, truth):
    return {k: float(np.max(np.abs(sig[k] - truth[k]))
                     / (ATOL + RTOL * np.max(np.abs(truth[k])))) for k in truth}


def _compare(case, t_final, n_points, segments, driver="auto"):
    grid = np.linspace(0.0, t_final, n_points)
    truth = _signals_reference(*_reference(grid, segments, RTOL * TIGHT, ATOL * TIGHT))
    same_tol = _signals_reference(*_reference(grid, segments, RTOL, ATOL))

    loop = paper.closed_loop_case(case)
    resp = simulate(loop, t_final, n_points=n_points, rtol=RTOL, atol=ATOL, driver=driver)
    np.testing.assert_allclose(resp.time, grid, rtol=0, atol=1e-12)
    pkg = {k: np.asarray(resp.outputs[k]) for k in truth}

    err_pkg, err_ref = _normalised(pkg, truth), _normalised(same_tol, truth)
    for k in truth:
        bound = FACTOR * err_ref[k] + SLACK
        assert err_pkg[k] <= bound, (
            f"{k}: the block diagram differs from the reference by "
            f"{err_pkg[k]:.3g} tolerance units; the reference's own error at "
            f"the same tolerances is {err_ref[k]:.3g} (bound {bound:.3g}). "
            f"All: package {err_pkg}, reference {err_ref}")
    return err_pkg, err_ref


# the default driver (CVODE with the test extras) and python-control's
DRIVERS = ["auto", "input_output_response"]


@pytest.mark.parametrize("driver", DRIVERS)
def test_case1_block_diagram_equals_single_ode_reference(driver):
    _compare(1, t_final=3.0, n_points=301,
             segments=[(0.0, (1.0, 1.0), (0.0, 0.0))], driver=driver)


@pytest.mark.slow
@pytest.mark.parametrize("driver", DRIVERS)
def test_case3_block_diagram_equals_single_ode_reference(driver):
    # u2 stuck at 40 from 3 s; u1 at 40 % effectiveness from 6 s.
    _compare(3, t_final=7.0, n_points=701, driver=driver, segments=[
        (0.0, (1.0, 1.0), (0.0, 0.0)),
        (3.0, (1.0, 0.0), (0.0, 40.0)),
        (6.0, (0.4, 0.0), (0.0, 40.0)),
    ])


def test_reference_itself_tracks():
    # The reference is the paper's loop: after the transient the tracking
    # error is at the floor of Theory, item 4 (about (theta - a_hat)
    # phi_1 / c_1 <= 0.5 * (1 + 1.3^2) / 60 ~ 2.2e-2).
    grid = np.linspace(0.0, 2.0, 201)
    states, _ = _reference(grid, [(0.0, (1.0, 1.0), (0.0, 0.0))], 1e-6, 1e-8)
    e = states[0] - np.sin(3 * grid)
    assert np.max(np.abs(e[grid >= 1.0])) < 3e-2
