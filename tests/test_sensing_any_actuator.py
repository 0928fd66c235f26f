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
from hysteresis_ftc.declare._record import block_info
from hysteresis_ftc.failures import Drifting, Stuck
from hysteresis_ftc.sensing import (
    actuated_plant,
    detection_report,
    failure_detector,
    flat_process,
    simulate_sampled,
    ukf_estimator,
)
from hysteresis_ftc.sensing._discrete import DiscreteModel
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
    # the Prandtl-Ishlinskii block reads the rate (its plays' rate form)
    assert blocks_["actuator2"].input_labels == ["uc", "uc_dot"]
    inputs = [f"{s.name}.{lab}" for s in process.syslist for lab in s.input_labels]
    outputs = [f"{s.name}.{lab}" for s in process.syslist for lab in s.output_labels]
    row = process.connect_map[inputs.index("actuator2.uc_dot")]
    assert [outputs[j] for j in np.flatnonzero(row)] == ["lag2.w_dot"]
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


def test_a_resumed_run_of_a_memory_loop_continues_exactly():
    # the memories are part of the state a continuation starts from
    noise = {"x[0]": 1e-3}
    stuck = [Stuck(at=0.0305, value=45.0), None]
    full = simulate_sampled(loop_of("PI", failures=stuck), 0.05, Ts=1e-3,
                            noise_std=noise, seed=4)
    head = simulate_sampled(loop_of("PI", case=1), 0.03, Ts=1e-3, noise_std=noise,
                            seed=4)
    tail = simulate_sampled(loop_of("PI", failures=stuck), 0.05, Ts=1e-3,
                            noise_std=noise, resume=head)
    for lab in ("y", "v[0]", "uc[1]", "meas[0]"):
        np.testing.assert_array_equal(head.outputs[lab], full.outputs[lab][:31])
        np.testing.assert_allclose(tail.outputs[lab], full.outputs[lab][30:],
                                   rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(tail.states, full.states[:, 30:], rtol=1e-12, atol=1e-14)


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


def test_a_loop_with_a_controller_of_one_s_own_is_refused():
    x0, x1, r0, r1 = sp.symbols("x[0] x[1] yr[0] yr[1]")
    pd = blocks.equations_block(name="controller", inputs=[x0, x1, r0, r1],
                                outputs={"uc[0]": -40 * (x0 - r0) - 8 * (x1 - r1),
                                         "uc[1]": sp.Integer(0),
                                         "uc_dot[0]": sp.Integer(0),
                                         "uc_dot[1]": sp.Integer(0)})
    loop = paper.closed_loop_case(1, lag=LAG, controller=pd)
    with pytest.raises(ValueError, match=r"'loop' parameter of simulate_sampled must "
                       r"be a closed loop with the paper's controller and update laws"):
        simulate_sampled(loop, 0.01, Ts=1e-3)


def test_a_drifting_effectiveness_is_checked_on_the_sampled_horizon():
    t = sp.Symbol("t")
    leaves = Drifting(at=0.01, rho=1 - 10 * (t - 0.01))  # 0 at t = 0.11
    loop = loop_of("PI", failures=[leaves, None])
    with pytest.raises(ValueError, match=r"'rho' parameter of Drifting must be an "
                       r"effectiveness that stays in \(0, 1\]"):
        simulate_sampled(loop, 0.2, Ts=1e-3)
    resp = simulate_sampled(loop, 0.05, Ts=1e-3)
    k = 40
    rho = 1 - 10 * (resp.time[k] - 0.01)
    assert resp.outputs["u[0]"][k] == pytest.approx(rho * resp.outputs["v[0]"][k],
                                                    rel=1e-12)


# --------------------------------------------------------------------------
# The estimator's and the detector's model of any actuator.
# --------------------------------------------------------------------------

def model_of(actuators, Ts=2e-3, **kw):
    return DiscreteModel("test", paper.model(), Ts=Ts, lag=LAG, actuators=actuators,
                         **kw)


def lag_path(w0, uc, s):
    """The lag's exact response to a held command, and its rate."""
    w = uc + (w0 - uc) * np.exp(-s / LAG)
    return w, (uc - w) / LAG


def test_a_bouc_wen_block_is_predicted_by_its_closed_form():
    # along a rising input from zeta0 >= 0 the law (2) with L = 1 is
    # dzeta/dw = 1 - (chi1 + chi2) zeta: zeta relaxes to 1 / (chi1 + chi2)
    # as exp(-(chi1 + chi2) (w - w0))
    p = dict(mu1=0.7, mu2=1.3, chi1=1.2, chi2=0.3)
    bw = [blocks.bouc_wen_actuator(name=f"actuator{j}", **p) for j in (1, 2)]
    dm = model_of(bw)
    assert dm.state_labels() == ["w[0]", "w[1]", "zeta[0]", "zeta[1]"]
    A0, uc = np.array([1.0, -2.0, 0.2, 0.0]), np.array([5.0, 3.0])
    s = np.linspace(0.0, 2e-3, 9)
    v, A_end = dm.actuator_path(A0, uc, s)
    k = p["chi1"] + p["chi2"]
    for j in (0, 1):
        w, _ = lag_path(A0[j], uc[j], s)
        zeta = 1 / k + (A0[2 + j] - 1 / k) * np.exp(-k * (w - A0[j]))
        np.testing.assert_allclose(v[j], p["mu1"] * w + p["mu2"] * zeta, rtol=1e-13)
        assert A_end[2 + j] == pytest.approx(zeta[-1], rel=1e-13)
    # and the block gives the prediction of its dict, bit for bit
    X = np.array([[0.3, -0.1], [0.2, 0.4]])
    healthy = lambda v, X: np.broadcast_to(v, (X.shape[0], 2))  # noqa: E731
    Xb, Ab = dm.predict(X, A0, uc, healthy)
    Xd, Ad = model_of([p, p]).predict(X, A0, uc, healthy)
    np.testing.assert_array_equal(Xb, Xd)
    np.testing.assert_array_equal(Ab, Ad)


def backlash_closed_form(w0, v0, w, alpha, c, B1):
    """Along a rising input: ``v - c w`` relaxes to ``(B1 - c) / alpha``."""
    target = (B1 - c) / alpha
    return c * w + target + (v0 - c * w0 - target) * np.exp(-alpha * (w - w0))


def test_a_backlash_like_block_is_integrated_along_the_lag_path():
    dm = model_of([backlash("actuator1"), backlash("actuator2")])
    assert dm.state_labels() == ["w[0]", "w[1]", "actuator1_v", "actuator2_v"]
    A0, uc = np.array([0.5, 1.0, 1.2, 2.0]), np.array([40.0, 1.5])
    s = np.linspace(0.0, 2e-3, 9)
    v, A_end = dm.actuator_path(A0, uc, s, t=1.0)
    for j in (0, 1):
        w, _ = lag_path(A0[j], uc[j], s)
        exact = backlash_closed_form(A0[j], A0[2 + j], w, **SU)
        np.testing.assert_allclose(v[j], exact, rtol=0, atol=1e-8 * np.ptp(exact))
        assert A_end[2 + j] == pytest.approx(exact[-1], abs=1e-8 * np.ptp(exact))
    np.testing.assert_allclose(A_end[:2], lag_path(A0[:2], uc, s[-1])[0], rtol=1e-14)


def test_a_user_block_is_integrated_along_the_lag_path():
    # the user's equations, written again here, integrated by scipy with the
    # lag as a state: w' = (uc - w) / tau, z' = w' - a |w'| z, s' = (w - s) / tau2
    dm = model_of([user("actuator1"), dict()])
    assert dm.state_labels() == ["w[0]", "w[1]", "actuator1_z", "actuator1_s", "zeta[1]"]
    A0, uc = np.array([2.0, 0.0, -0.3, 1.0, 0.1]), np.array([-6.0, 1.0])
    s = np.linspace(0.0, 2e-3, 9)
    v, A_end = dm.actuator_path(A0, uc, s)

    def rhs(tt, y):
        w, z, s_ = y
        w_dot = (uc[0] - w) / LAG
        return [w_dot, w_dot - 2.0 * abs(w_dot) * z, (w - s_) / 5e-3]

    ref = scipy.integrate.solve_ivp(rhs, (0, s[-1]), [A0[0], A0[2], A0[3]], t_eval=s,
                                    method="Radau", rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(v[0], ref.y[2] + 0.5 * ref.y[1], rtol=0, atol=1e-8)
    np.testing.assert_allclose(A_end[2:4], ref.y[1:, -1], rtol=0, atol=1e-8)


def test_a_memory_block_is_projected_at_the_ends_of_the_period():
    dm = model_of([pi("actuator1"), pi("actuator2")])
    r, p = np.array(PI["thresholds"]), np.array(PI["weights"])
    m0 = np.array([0.0, 1.0, -2.0, 3.0])
    A0 = np.concatenate([[0.2, 0.0], m0, np.zeros(4)])
    uc = np.array([-3.0, 0.0])
    s = np.linspace(0.0, 2e-3, 9)
    v, A_end = dm.actuator_path(A0, uc, s)
    start = np.clip(m0, 0.2 - r, 0.2 + r)  # the plays at the period's start
    w, _ = lag_path(0.2, -3.0, s)
    plays_ = np.clip(start[None, :], w[:, None] - r, w[:, None] + r)
    np.testing.assert_allclose(v[0], PI["p0"] * w + plays_ @ p, rtol=1e-13)
    np.testing.assert_allclose(A_end[2:6], plays_[-1], rtol=1e-13)
    np.testing.assert_allclose(A_end[6:], np.zeros(4), atol=1e-15)


@pytest.mark.parametrize("kind", ["PI", "backlash"])
def test_the_estimator_on_the_loop_s_own_actuators_is_consistent(kind):
    # the truth is the declared plant (no eta); with its own actuators the
    # filter follows x[1] from y alone, with a normalised error of the size
    # of its chi-square; a Bouc-Wen model of the same loop is far off
    loop = loop_of(kind, case=1, eta=None)
    own = [s for s in loop.syslist if s.name.startswith("actuator")]
    errors, nees = {}, {}
    for label, actuators in (("own", own), ("bouc_wen", None)):
        est = ukf_estimator(paper.model(), Ts=2e-3, lag=LAG, measured=["y"],
                            noise_std=1e-3, a=paper.TRUTH["a"], b=paper.TRUTH["b"],
                            x0=paper.PARAMETERS["x0"], P0=np.diag([4e-6, 1.0]),
                            Q=np.diag([1e-12, 1e-10]), actuators=actuators)
        resp = simulate_sampled(loop, 0.4, Ts=2e-3, noise_std=1e-3, seed=0,
                                estimator=est)
        late = resp.time > 0.2
        errors[label] = float(np.max(np.abs(resp.outputs["x_hat[1]"][late]
                                            - resp.outputs["x[1]"][late])))
        nees[label] = float(np.median(resp.outputs["nees"][late]))
    assert errors["own"] < 5e-3 and nees["own"] < 3.0, (errors, nees)
    assert errors["bouc_wen"] > 100 * errors["own"], errors


@pytest.mark.parametrize("kind", ["user", "foreign", "mixed"])
def test_the_estimator_runs_on_a_user_s_foreign_or_mixed_actuators(kind):
    loop = loop_of(kind, case=1, eta=None)
    own = [s for s in loop.syslist if s.name.startswith("actuator")]
    est = ukf_estimator(paper.model(), Ts=2e-3, lag=LAG, measured=["y"],
                        noise_std=1e-3, a=paper.TRUTH["a"], b=paper.TRUTH["b"],
                        x0=paper.PARAMETERS["x0"], P0=np.diag([4e-6, 1.0]),
                        Q=np.diag([1e-12, 1e-10]), actuators=own)
    resp = simulate_sampled(loop, 0.3, Ts=2e-3, noise_std=1e-3, seed=0, estimator=est)
    late = resp.time > 0.15
    error = np.max(np.abs(resp.outputs["x_hat[1]"][late] - resp.outputs["x[1]"][late]))
    assert error < 5e-3 and np.median(resp.outputs["nees"][late]) < 3.0


def test_the_filters_carry_each_actuator_s_states_by_its_loop_name():
    loop = loop_of("mixed")
    own = [s for s in loop.syslist if s.name.startswith("actuator")]
    expected = ["w[0]", "w[1]", "zeta[0]"] + [f"actuator2_{s}"
                                              for s in own[1].state_labels]
    w0 = [0.5, -0.5, 1.0, 0.0]
    own[1] = blocks.prandtl_ishlinskii_actuator(name="actuator2", w0=w0, **PI)
    for factory in (ukf_estimator, failure_detector):
        block = factory(paper.model(), Ts=2e-3, lag=LAG, actuators=own)
        assert block.state_labels[-len(expected):] == expected
        x0 = dict(zip(block.state_labels, block_info(block).x0))
        assert [x0[f"actuator2_w[{i}]"] for i in range(4)] == w0


def _detector(actuators):
    return failure_detector(paper.model(), Ts=2e-3, lag=LAG, measured=["y"],
                            noise_std=1e-3, a=paper.TRUTH["a"], b=paper.TRUTH["b"],
                            x0=paper.PARAMETERS["x0"], P0=np.diag([4e-6, 1.0]),
                            actuators=actuators)


@pytest.mark.parametrize("kind", ["PI", "backlash"])
def test_the_detector_finds_a_stuck_actuator_of_any_model(kind):
    failures = [Stuck(at=0.1, value=45.0), None]
    loop = loop_of(kind, failures=failures)
    own = [s for s in loop.syslist if s.name.startswith("actuator")]
    resp = simulate_sampled(loop, 0.4, Ts=2e-3, noise_std=1e-3, seed=0,
                            monitor=_detector(own))
    first, second = detection_report(resp, failures)["actuators"]
    assert first["outcome"] == "detected" and 0.0 < first["delay"] < 0.2
    assert second["outcome"] == "quiet"
    assert resp.outputs["stuck_value[0]"][-1] == pytest.approx(45.0, abs=0.5)


@pytest.mark.parametrize("kind", ["PI", "backlash"])
def test_on_a_healthy_loop_the_detector_believes_its_own_model(kind):
    # with the loop's own actuators the base hypothesis keeps its probability;
    # a Bouc-Wen model of the same actuators explains the data so badly that
    # the bank moves its probability to the failure hypotheses
    loop = loop_of(kind, case=1)
    own = [s for s in loop.syslist if s.name.startswith("actuator")]
    p_base = {}
    for label, actuators in (("own", own), ("bouc_wen", None)):
        resp = simulate_sampled(loop, 0.4, Ts=2e-3, noise_std=1e-3, seed=0,
                                monitor=_detector(actuators))
        p_base[label] = float(np.min(resp.outputs["p_base"][10:]))
        if label == "own":
            report = detection_report(resp, [None, None])
            assert [a["outcome"] for a in report["actuators"]] == ["quiet", "quiet"]
    assert p_base["own"] > 0.9 and p_base["bouc_wen"] < 1e-2, p_base


def test_the_actuators_are_checked_by_their_blocks():
    model = paper.model()
    # a dict is checked by the Bouc-Wen block itself (chi1 + chi2 > 0 included),
    # the message naming the argument as given, the block's own as the cause
    with pytest.raises(ValueError, match=r"\"actuators\[0\]\['chi2'\]\" parameter of "
                       r"ukf_estimator must be abs\(chi2\) <= chi1 = 1.0 and chi1 \+ "
                       r"chi2 > 0") as info:
        ukf_estimator(model, Ts=1e-3, lag=LAG, actuators=dict(chi1=1.0, chi2=-1.0))
    assert "parameter of bouc_wen_actuator" in str(info.value.__cause__)
    with pytest.raises(ValueError, match=r"\"actuators\[1\]\['mu1'\]\" parameter of "
                       r"failure_detector must be a finite float > 0"):
        failure_detector(model, Ts=1e-3, lag=LAG, actuators=[{}, dict(mu1=-1.0)])
    with pytest.raises(ValueError, match=r"'actuators' parameter of ukf_estimator must "
                       r"be dicts with keys among .*\(unknown: \['alpha'\]\)"):
        ukf_estimator(model, Ts=1e-3, lag=LAG, actuators=dict(alpha=1.0))
    with pytest.raises(ValueError, match=r"'actuators' parameter of failure_detector "
                       r"must be one dict or a sequence of m = 2 dicts or actuator "
                       r"blocks"):
        failure_detector(model, Ts=1e-3, lag=LAG, actuators=[pi("actuator1")])
    with pytest.raises(ValueError, match=r"'actuators' parameter of ukf_estimator must "
                       r"be blocks named after their place: entry 1 must be named "
                       r"'actuator2'"):
        ukf_estimator(model, Ts=1e-3, lag=LAG, actuators=[pi("actuator1"), pi("act")])
    with pytest.raises(TypeError, match=r"'actuators' parameter of ukf_estimator must "
                       r"be a dict of bouc_wen_actuator keywords, or a sequence"):
        ukf_estimator(model, Ts=1e-3, lag=LAG, actuators=3.0)
