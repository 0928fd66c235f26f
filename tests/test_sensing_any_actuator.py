"""Sensing on loops of any actuator: the sampled loop, the memories, the models.

References are written here from the models' definitions: the play
operator applied to the sampled lag output, a continuous loop under
:func:`hysteresis_ftc.simulate`, the lag and actuator equations integrated
by scipy, and the closed form of the backlash-like model along a monotone
input.
"""

import control as ct
import numpy as np
import pytest
import scipy.integrate
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc._meta import block_info
from hysteresis_ftc.failures import Drifting, Stuck
from hysteresis_ftc.sensing import actuated_plant, flat_process, simulate_sampled
from hysteresis_ftc.systems import paper

LAG = 1e-3
PI = dict(p0=0.5, thresholds=[0.5, 1.5, 2.5, 3.5], weights=[0.125] * 4)
SU = dict(alpha=1.0, c=3.1635, B1=0.345)  # Su et al. (2000)

z_s, s_s, uc_s, ucd_s = sp.symbols("z s uc uc_dot")
a_s, tau2_s, b_s = sp.symbols("a tau2 b")


def pi(name):
    return blocks.prandtl_ishlinskii_actuator(name=name, **PI)


def backlash(name):
    return blocks.backlash_like_actuator(name=name, **SU)


def user(name):
    """A user's actuator with two states that reads ``uc_dot`` before ``uc``:
    ``z' = uc' - a |uc'| z``, ``s' = (uc - s) / tau2``, ``v = s + b z``."""
    return blocks.equations_block(
        name=name, states=[z_s, s_s], inputs=[ucd_s, uc_s],
        update=[ucd_s - a_s * sp.Abs(ucd_s) * z_s, (uc_s - s_s) / tau2_s],
        outputs={"v": s_s + b_s * z_s}, params={a_s: 2.0, tau2_s: 5e-3, b_s: 0.5})


def gain(name):
    """A foreign block without state or declaration: ``v = 1.5 uc``."""
    return ct.nlsys(None, lambda t, x, u, params: np.array([1.5 * u[0]]), name=name,
                    inputs=["uc"], outputs=["v"])


KINDS = {"PI": (pi, pi), "backlash": (backlash, backlash), "user": (user, user),
         "mixed": (lambda name: dict(chi1=2.0), pi), "foreign": (gain, backlash)}


def loop_of(kind, case=2, **kw):
    first, second = KINDS[kind]
    return paper.closed_loop_case(case, lag=LAG, actuators=[first("actuator1"),
                                                            second("actuator2")], **kw)


# --------------------------------------------------------------------------
# The continuous part.
# --------------------------------------------------------------------------

@pytest.mark.parametrize("kind", sorted(KINDS))
def test_flat_process_agrees_with_the_interconnection(kind):
    loop = loop_of(kind)
    process = actuated_plant(loop)
    flat = flat_process(process)
    assert flat.state_labels == process.state_labels
    assert flat.output_labels == process.output_labels
    rng = np.random.default_rng(1)
    for t in (0.0, 1.0, 2.999, 3.0, 5.0):
        x = rng.normal(size=process.nstates)
        u = 20 * rng.normal(size=process.ninputs)
        np.testing.assert_allclose(flat._rhs(t, x, u), process._rhs(t, x, u),
                                   rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(flat._out(t, x, u), process._out(t, x, u),
                                   rtol=1e-13, atol=1e-12)


def test_the_rate_is_wired_only_to_actuators_that_read_it():
    process = actuated_plant(loop_of("mixed"))
    blocks_ = {s.name: s for s in process.syslist}
    assert blocks_["actuator2"].input_labels == ["uc"]
    # the user's block reads uc_dot first: each input gets the lag's signal by name
    user_loop = actuated_plant(loop_of("user"))
    x = np.zeros(user_loop.nstates)
    labels = user_loop.state_labels
    x[labels.index("lag1_w")] = 2.0
    rates = dict(zip(labels, user_loop._rhs(0.0, x, [7.0, 0.0])))
    w_dot = (7.0 - 2.0) / LAG
    assert rates["actuator1_z"] == pytest.approx(w_dot)  # z = 0: z' = w'
    assert rates["actuator1_s"] == pytest.approx((2.0 - 0.0) / 5e-3)


# --------------------------------------------------------------------------
# Memories under sampling.
# --------------------------------------------------------------------------

def plays(w, thresholds, m0=0.0):
    """The play operators' outputs on the samples ``w`` (monotone in between)."""
    r = np.asarray(thresholds)
    out, prev = np.empty((len(w), r.size)), np.full(r.size, m0)
    for k, wk in enumerate(w):
        prev = np.maximum(wk - r, np.minimum(wk + r, prev))
        out[k] = prev
    return out


@pytest.mark.parametrize("fast", [True, False])
def test_memories_are_the_plays_of_the_sampled_lag_output(fast):
    # within a period the held command makes the lag output monotone, so the
    # memories projected at each sampling and failure instant are the plays
    # of the sampled input; the output is p0 w + sum p_i m_i
    loop = loop_of("PI", failures=[Stuck(at=0.0137, value=45.0), None])
    resp = simulate_sampled(loop, 0.06, Ts=1e-3, fast=fast, noise_std=1e-3, seed=2)
    out = resp.outputs
    for j in (1, 2):
        w = out[f"w[{j - 1}]"]
        assert np.sum(np.diff(np.sign(np.diff(w))) != 0) >= 1  # it reverses
        labels = [f"actuator{j}_w[{i}]" for i in range(4)]
        memories = np.array([resp.states[resp.state_labels.index(lab)]
                             for lab in labels]).T
        expected = plays(w, PI["thresholds"])
        np.testing.assert_allclose(memories, expected, rtol=1e-14, atol=1e-12)
        v = PI["p0"] * w + expected @ np.array(PI["weights"])
        np.testing.assert_allclose(out[f"v[{j - 1}]"], v, rtol=1e-13,
                                   atol=1e-12 * np.ptp(v))


@pytest.mark.parametrize("kind", ["PI", "backlash", "user", "mixed"])
def test_sampled_loop_converges_to_the_continuous_loop(kind):
    # ZOH and forward-Euler adaptation are first order in Ts: halving Ts halves
    # the distance to the same loop simulated in continuous time, for every
    # actuator model (a failure off the sampling grid included)
    horizon = 0.2
    loop = loop_of(kind, failures=[Stuck(at=0.1337, value=45.0), None])
    ref = hf.simulate(loop, horizon, n_points=101, method="RK45", rtol=1e-9,
                      atol=1e-11, backend="python")
    errors = []
    for Ts in (5e-4, 2.5e-4):
        resp = simulate_sampled(loop, horizon, Ts=Ts, rtol=1e-8, atol=1e-10)
        step = int(round(2e-3 / Ts))
        np.testing.assert_allclose(resp.time[::step], ref.time, atol=1e-12)
        errors.append(float(np.max(np.abs(resp.outputs["y"][::step] - ref.outputs["y"]))))
    ratio = errors[0] / errors[1]
    assert 1.8 < ratio < 2.2, errors
    assert errors[1] < 1.5e-3, errors


def test_a_drifting_effectiveness_is_checked_on_the_sampled_horizon():
    t = sp.Symbol("t")
    leaves = Drifting(at=0.01, rho=1 - 10 * (t - 0.01))  # 0 at t = 0.11
    loop = loop_of("PI", failures=[leaves, None])
    with pytest.raises(ValueError, match=r"'rho' parameter of Drifting must stay in "
                       r"\(0, 1\]"):
        simulate_sampled(loop, 0.2, Ts=1e-3)
    resp = simulate_sampled(loop, 0.05, Ts=1e-3)
    k = 40
    rho = 1 - 10 * (resp.time[k] - 0.01)
    assert resp.outputs["u[0]"][k] == pytest.approx(rho * resp.outputs["v[0]"][k],
                                                    rel=1e-12)
