"""The designed controller tracks on small plants of relative degree 1, 2, 3.

Each plant (``tests/_plants.py``) has Bouc-Wen actuators and at least one
failure; the loop is ``systems.closed_loop`` simulated with ``simulate``.

The bounds on the error come from the design itself. Completing squares in
the identity checked by ``test_lyapunov.py``,

    V' = -sum c_i z_i^2 - g z_rho^2 (1 + delta^2 + sum beta_j^2)
         + z_rho (d + eta + sum_j b_j beta_j rho_j mu_j2 zeta_j),

with ``|d| <= D``, ``|eta| <= delta`` and ``|zeta_j| <= zbar_j`` (the
Bouc-Wen bound) gives (22): ``V' <= -sum c_i z_i^2 + D0 / g`` with
``D0 = (D^2 + 1 + sum_j (b_j rho_j mu_j2 zbar_j)^2) / 4``, the D_0 of (23).

* Energy bound (rigorous, loose). On the interval after the last failure
  ``t_s`` (where V is continuous), since ``V >= 0``,
  ``int_{T-1}^{T} e^2 dt <= (V(t_s) + D0 int_{t_s}^{T} dt / g) / c_1``.
* Practical-tracking radius (the residual set of (22) once the estimates
  have settled): ``sum c_i z_i^2 > D0 / g`` makes V decrease, so ``|e| <=
  |z|`` ends up below ``sqrt(D0 / (min c_i * g))``, with ``g`` its least
  value over the final second.
"""

import functools

import _plants
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

from hysteresis_ftc import gains, simulate
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.systems import closed_loop

ACTUATOR = dict(mu1=1.0, mu2=0.5, chi1=1.0, chi2=0.2, L=1.0, zeta0=0.0)
ZETA_BAR = max(abs(ACTUATOR["zeta0"]),
               (1.0 / (ACTUATOR["chi1"] + ACTUATOR["chi2"])) ** (1.0 / ACTUATOR["L"]))
AMPLITUDE = 0.5  # y_r = 0.5 sin t

BOUNDED = (gains.bounded(), lambda t: np.exp(2.5 * np.arctan(t)))

#: Per plant: horizon, gains, and failures as (at, rho_j, u_kj) or None.
SETUPS = {
    "rho1_zero_dynamics": dict(
        t_final=5.0, c=3.0, g=BOUNDED, Gamma=2.0, Gamma_k=2.0,
        failures=[None, (1.0, 0.0, 0.5)]),
    "rho2_three_inputs": dict(
        t_final=5.0, c=5.0, g=BOUNDED, Gamma=20.0, Gamma_k=20.0,
        failures=[(1.0, 0.5, 0.0), None, (2.0, 0.0, -0.3)]),
    # rho = 3 is slow with the interpreted loop (about 15 s of CPU).
    "rho3_zero_dynamics": dict(
        t_final=3.0, c=3.0, g=(gains.constant(5.0), lambda t: 5.0),
        Gamma=5.0, Gamma_k=5.0, failures=[(1.0, 0.5, 0.0), None]),
}
PLANT_PARAMS = [
    "rho1_zero_dynamics", "rho2_three_inputs",
    pytest.param("rho3_zero_dynamics", marks=pytest.mark.slow)]


def _failure(spec):
    if spec is None:
        return None
    at, rho, uk = spec
    return Stuck(at=at, value=uk) if rho == 0.0 else PartialLoss(at=at, rho=rho)


@functools.cache
def _run(plant_name):
    p = _plants.get(plant_name)
    setup = SETUPS[plant_name]
    gain, g_np = setup["g"]
    t_final = setup["t_final"]
    loop = closed_loop(
        p.model, **p.truth(), x0=list(p.x0), xi0=list(p.xi0) or None,
        reference=AMPLITUDE * sp.sin(p.model.t), c=[setup["c"]] * p.rho, gain=gain,
        Gamma=setup["Gamma"], Gamma_k=setup["Gamma_k"], actuators=ACTUATOR,
        failures=[_failure(f) for f in setup["failures"]], a_hat0=[0.0] * p.q)
    resp = simulate(loop, t_final, n_points=int(round(100 * t_final)) + 1)
    return p, setup, g_np, resp


def _last_failure(setup):
    return max([0.0] + [f[0] for f in setup["failures"] if f is not None])


def _post_failure_regime(p, setup):
    specs = setup["failures"]
    rho_j = np.array([1.0 if f is None else f[1] for f in specs])
    u_k = np.array([0.0 if f is None else f[2] for f in specs])
    return rho_j, u_k


def _D0(p, setup):
    rho_j, _ = _post_failure_regime(p, setup)
    b = np.array(p.b)
    return (p.d_bound**2 + 1.0
            + np.sum((b * rho_j * ACTUATOR["mu2"] * ZETA_BAR) ** 2)) / 4.0


def _energy_bound(p, setup, g_np, resp):
    """Bound on int e^2 over the final second, from V at the last failure."""
    m, t_final, t_s = p.m, setup["t_final"], _last_failure(setup)
    rho_j, u_k = _post_failure_regime(p, setup)
    b, a = np.array(p.b), np.array(p.a)
    S = np.sum(np.abs(b) * rho_j * ACTUATOR["mu1"])
    k_star = np.r_[1.0 / S, -b * u_k / S]  # (15), Theory, item 7
    k = int(np.flatnonzero(np.isclose(resp.time, t_s))[0])
    out = resp.outputs
    z = np.array([out[f"z[{i}]"][k] for i in range(p.rho)])
    a_err = a - np.array([out[f"a_hat[{i}]"][k] for i in range(p.q)])
    k_err = np.array([out[f"k_hat[{i}]"][k] for i in range(m + 1)]) - k_star
    V_s = (0.5 * z @ z + 0.5 * a_err @ a_err / setup["Gamma"]
           + 0.5 * S * k_err @ k_err / setup["Gamma_k"])
    inv_g = quad(lambda t: 1.0 / g_np(t), t_s, t_final)[0]
    return (V_s + _D0(p, setup) * inv_g) / setup["c"]


def _radius(p, setup, g_np):
    t = np.linspace(setup["t_final"] - 1.0, setup["t_final"], 101)
    g_min = min(g_np(tt) for tt in t)
    return np.sqrt(_D0(p, setup) / (setup["c"] * g_min))


@pytest.mark.parametrize("plant_name", PLANT_PARAMS)
def test_tracks_within_the_design_bounds(plant_name):
    p, setup, g_np, resp = _run(plant_name)
    assert resp.success
    t, e = resp.time, np.asarray(resp.outputs["e"])
    last = t >= setup["t_final"] - 1.0
    energy = np.trapezoid(e[last] ** 2, t[last])
    assert energy <= _energy_bound(p, setup, g_np, resp)
    radius = _radius(p, setup, g_np)
    assert np.max(np.abs(e[last])) <= radius
    # The error decays from its initial value to a small fraction of the
    # reference amplitude in the final second.
    assert np.max(np.abs(e[last])) < 0.2 * np.max(np.abs(e))
    assert np.max(np.abs(e[last])) < 0.1 * AMPLITUDE


@pytest.mark.parametrize("plant_name", [
    "rho1_zero_dynamics", pytest.param("rho3_zero_dynamics", marks=pytest.mark.slow)])
def test_zero_dynamics_stay_bounded(plant_name):
    # w' = -w + x1 + k a2 cos(.) is ISS in x (Assumption 4):
    # |w(t)| <= max(|w(0)|, sup |x1| + k |a2|).
    p, setup, _, resp = _run(plant_name)
    w = np.asarray(resp.outputs["xi[0]"])
    x1 = np.asarray(resp.outputs["x[0]"])
    k = {"rho1_zero_dynamics": 0.2, "rho3_zero_dynamics": 0.1}[plant_name]
    assert np.max(np.abs(w)) <= max(abs(p.xi0[0]), np.max(np.abs(x1)) + k * abs(p.a[1])) + 1e-6
