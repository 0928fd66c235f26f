"""The hysteresis library driven open loop, against exact operators written here.

Each actuator is driven by ``uc = A sin(w t)`` (and its exact derivative
where the law reads it) through :func:`hysteresis_ftc.simulate`, and its
output is compared with a reference written in this file from the model's
definition: the closed form of the backlash-like model on each monotone
piece of the input, the Bouc-Wen ODE with ``mu2 = B1 - c`` integrated by
scipy, and the play operator ``max(u - r, min(u + r, w))`` applied to a
finely sampled input.
"""

import control as ct
import numpy as np
import pytest
import scipy.integrate
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks

t = sp.Symbol("t")
SU = dict(alpha=1.0, c=3.1635, B1=0.345)  # Su et al. (2000)
PI = dict(p0=0.5, thresholds=[0.0, 0.5, 1.5, 2.5], weights=[0.2, 0.15, 0.1, 0.05])


def driven(actuator, amplitude=3.0, omega=1.0, rate=True):
    """``actuator1`` driven open loop by ``amplitude sin(omega t)``."""
    outputs = {"uc": amplitude * sp.sin(omega * t)}
    connections = [["actuator1.uc", "source.uc"]]
    if rate:
        outputs["uc_dot"] = amplitude * omega * sp.cos(omega * t)
        connections.append(["actuator1.uc_dot", "source.uc_dot"])
    source = blocks.equations_block(name="source", outputs=outputs, t=t)
    return ct.interconnect([source, actuator], connections=connections, inplist=[],
                           outlist=["actuator1.v", "source.uc"], outputs=["v", "uc"],
                           name="driven")


# --------------------------------------------------------------------------
# Backlash-like (Su et al. 2000).
# --------------------------------------------------------------------------

def backlash_exact(T, A, alpha, c, B1, v0=0.0):
    """The closed form on each monotone piece of ``A sin t`` (pieces end at the
    extrema ``t = pi/2 + k pi``): ``v - c u`` relaxes to ``-/+ (c - B1)/alpha``
    as ``exp(-alpha |u - u_k|)``."""
    breaks = np.r_[0.0, np.pi / 2 + np.pi * np.arange(int(T[-1] / np.pi) + 2)]
    out = np.empty_like(T)
    u_k, w_k = 0.0, v0  # input and v - c u at the piece's start
    for a, b in zip(breaks[:-1], breaks[1:]):
        s = 1.0 if np.cos(0.5 * (a + b)) > 0 else -1.0  # direction of the piece
        target = s * (B1 - c) / alpha
        sel = (T >= a) & (T <= b)
        u = A * np.sin(T[sel])
        out[sel] = c * u + target + (w_k - target) * np.exp(-alpha * np.abs(u - u_k))
        u_end = A * np.sin(b)
        w_k = target + (w_k - target) * np.exp(-alpha * abs(u_end - u_k))
        u_k = u_end
    return out


def test_backlash_like_follows_its_closed_form():
    act = blocks.backlash_like_actuator(name="actuator1", **SU)
    r = hf.simulate(driven(act), 12.0, n_points=1201, rtol=1e-10, atol=1e-12)
    exact = backlash_exact(r.time, 3.0, **SU)
    span = np.ptp(exact)
    assert np.max(np.abs(r.outputs["v"] - exact)) / span < 1e-6


def test_backlash_like_is_bouc_wen_with_mu2_below_zero():
    """(2) with L = 1, chi2 = 0, chi1 = alpha, mu1 = c, mu2 = B1 - c, integrated here."""
    alpha, c, B1 = SU["alpha"], SU["c"], SU["B1"]

    def bouc_wen(tt, z):
        ud = 3.0 * np.cos(tt)
        return [ud - alpha * abs(ud) * z[0]]

    T = np.linspace(0.0, 12.0, 601)
    sol = scipy.integrate.solve_ivp(bouc_wen, (0, 12), [0.0], t_eval=T, rtol=1e-11,
                                    atol=1e-12, method="DOP853")
    v_bw = c * 3.0 * np.sin(T) + (B1 - c) * sol.y[0]
    act = blocks.backlash_like_actuator(name="actuator1", **SU)
    r = hf.simulate(driven(act), 12.0, n_points=601, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(r.outputs["v"], v_bw, atol=1e-6 * np.ptp(v_bw))


@pytest.mark.parametrize("driver", ["input_output_response", "cvode"])
def test_backlash_like_stays_near_the_line_c_uc(driver):
    act = blocks.backlash_like_actuator(name="actuator1", **SU)
    rtol, atol = 1e-6, 1e-8  # simulate's defaults
    r = hf.simulate(driven(act, amplitude=6.0), 20.0, n_points=2001, driver=driver)
    late = r.time > 5.0
    band = (SU["c"] - SU["B1"]) / SU["alpha"]
    gap = np.abs(r.outputs["v"][late] - SU["c"] * r.outputs["uc"][late])
    if driver == "input_output_response":  # LSODA's error on the gap is below 1e-6
        assert gap.max() <= band * (1 + 1e-6)
    else:
        # CVODE's BDF approaches the band within one tolerance unit of v, the
        # signal the gap is taken from (measured: 0.6 units)
        assert gap.max() <= band * (1 + 1e-6) + atol + rtol * np.max(np.abs(r.outputs["v"]))
    assert gap.max() > 0.5 * band  # the loop is really there


def test_backlash_like_is_rate_independent():
    act = blocks.backlash_like_actuator(name="actuator1", **SU)
    slow = hf.simulate(driven(act, omega=1.0), 8.0, n_points=801, rtol=1e-10, atol=1e-12)
    fast = hf.simulate(driven(act, omega=4.0), 2.0, n_points=801, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fast.outputs["v"], slow.outputs["v"],
                               atol=1e-7 * np.ptp(slow.outputs["v"]))


# --------------------------------------------------------------------------
# Prandtl-Ishlinskii: plays as memories, exact between reversals.
# --------------------------------------------------------------------------

def plays_exact(T, u_fn, thresholds, weights, p0, n=400_001):
    """``p0 u + sum p_i F_ri[u]`` with the plays applied to ``n`` samples of ``u``."""
    tt = np.linspace(0.0, T[-1], n)
    uu = u_fn(tt)
    r, p = np.asarray(thresholds), np.asarray(weights)
    w, out = np.zeros(r.size), np.empty(n)
    for k, u in enumerate(uu):
        w = np.maximum(u - r, np.minimum(u + r, w))
        out[k] = p0 * u + p @ w
    return np.interp(T, tt, out)


@pytest.mark.parametrize("backend", ["python", "numba"])
def test_prandtl_ishlinskii_follows_the_play_operator(backend):
    act = blocks.prandtl_ishlinskii_actuator(name="actuator1", **PI)
    r = hf.simulate(driven(act), 20.0, n_points=2001, backend=backend,
                    max_step=0.5)
    exact = plays_exact(r.time, lambda s: 3.0 * np.sin(s), **PI)
    assert np.max(np.abs(r.outputs["v"] - exact)) / np.ptp(exact) < 1e-6


def test_prandtl_ishlinskii_memories_are_the_plays_at_each_reversal():
    act = blocks.prandtl_ishlinskii_actuator(name="actuator1", **PI)
    r = hf.simulate(driven(act), 8.0, n_points=801, max_step=0.5)
    assert r.state_labels == [f"actuator1_w[{i}]" for i in range(4)]
    after_max = (r.time > np.pi / 2 + 0.01) & (r.time < 3 * np.pi / 2 - 0.01)
    for i, ri in enumerate(PI["thresholds"][1:], start=1):
        np.testing.assert_allclose(r.states[i, after_max], 3.0 - ri, rtol=1e-12)


def test_prandtl_ishlinskii_is_rate_independent():
    act = blocks.prandtl_ishlinskii_actuator(name="actuator1", **PI)
    slow = hf.simulate(driven(act, omega=1.0), 8.0, n_points=801,
                       max_step=0.5)
    fast = hf.simulate(driven(act, omega=4.0), 2.0, n_points=801,
                       max_step=0.125)
    np.testing.assert_allclose(fast.outputs["v"], slow.outputs["v"],
                               atol=1e-9 * np.ptp(slow.outputs["v"]))


def test_prandtl_ishlinskii_output_bound():
    act = blocks.prandtl_ishlinskii_actuator(name="actuator1", **PI)
    r = hf.simulate(driven(act), 12.0, n_points=1201, max_step=0.5)
    u, v = r.outputs["uc"], r.outputs["v"]
    bound = PI["p0"] * np.abs(u) + sum(p * (np.abs(u) + ri) for p, ri in
                                       zip(PI["weights"], PI["thresholds"]))
    assert np.all(np.abs(v) <= bound + 1e-12)


def test_a_play_without_threshold_is_the_identity():
    act = blocks.prandtl_ishlinskii_actuator(name="actuator1", p0=1.0, thresholds=[0.0],
                                             weights=[1.0])
    r = hf.simulate(driven(act), 6.0, n_points=601, max_step=0.5)
    np.testing.assert_allclose(r.outputs["v"], 2.0 * r.outputs["uc"], rtol=1e-12,
                               atol=1e-12)


def test_prandtl_ishlinskii_needs_the_compiled_loop():
    act = blocks.prandtl_ishlinskii_actuator(name="actuator1", **PI)
    with pytest.raises(ValueError, match=r"'compiled' parameter of simulate must be "
                       r"True for a loop with memory blocks"):
        hf.simulate(driven(act), 1.0, compiled=False)


def test_the_generated_loop_has_event_and_memory_functions():
    act = blocks.prandtl_ishlinskii_actuator(name="actuator1", **PI)
    plan = hf.compile_loop(driven(act), backend="numba").compiled
    assert plan.backend == "numba"
    assert "def events(t, x, p):" in plan.source and "def memory(t, x, p):" in plan.source
    python = hf.compile_loop(driven(act), backend="python").compiled
    x = np.array([0.3, -0.2, 2.0, 0.1])
    for tt in (0.1, 1.0, 2.5):
        np.testing.assert_allclose(plan.events(tt, x), python.events(tt, x), rtol=1e-14)
        np.testing.assert_allclose(plan.memory(tt, x), python.memory(tt, x), rtol=1e-14)
        np.testing.assert_allclose(python.memory(tt, x)[1:],  # plays clamped at u(t)
                                   np.clip(x[1:], 3 * np.sin(tt) - np.array([0.5, 1.5, 2.5]),
                                           3 * np.sin(tt) + np.array([0.5, 1.5, 2.5])))
