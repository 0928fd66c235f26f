"""The compiled sampled-data engine against the interpreted computer.

``simulate_sampled`` runs a loop without estimator, monitor or computer in
one call of a numba module (``codegen.sampled_module``): the digital step
printed from the same ``DigitalStep`` the C export prints, the process
stepped by solve_ivp's RK45 in compiled code. With an estimator or a
monitor the same module's functions are called once a period, the filter
running between them. Here its record is compared with the interpreted
path (the controller block evaluated by python-control, the flat process
or the interconnection integrated by ``solve_ivp``), which is independent
code; the limit Ts -> 0 against the continuous loop is in
``test_sensing_sampled.py``.
"""

import numpy as np
import pytest
import sympy as sp

from hysteresis_ftc import SimulationError, StrictFeedbackModel, blocks
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.sensing import _sampled, failure_detector, simulate_sampled, ukf_estimator
from hysteresis_ftc.systems import closed_loop, paper

pytest.importorskip("numba")

LAG = 1e-3


def _interpreted(monkeypatch, *args, **kw):
    """The same run on the interpreted path (the compiled engine refused)."""
    with monkeypatch.context() as m:
        m.setattr(_sampled, "_compiled_engine", lambda loop, Ts: None)
        return simulate_sampled(*args, **kw)


def _compiled(monkeypatch, *args, **kw):
    """The run, failing if it did not take the compiled engine."""
    def refuse(self):
        raise AssertionError("the interpreted path ran")
    with monkeypatch.context() as m:
        m.setattr(_sampled._Run, "simulate", refuse)
        return simulate_sampled(*args, **kw)


def _stepped(monkeypatch, *args, **kw):
    """The run, failing unless the compiled module integrated every period
    with the filters between (neither solve_ivp nor the one-call engine)."""
    def refuse(*a, **k):
        raise AssertionError("not the period-by-period compiled path")
    with monkeypatch.context() as m:
        m.setattr(_sampled._Run, "advance", refuse)
        m.setattr(_sampled._Run, "simulate_compiled", refuse)
        return simulate_sampled(*args, **kw)


def _same(a, b, rtol=1e-9, atol=1e-11):
    assert a.output_labels == b.output_labels and a.state_labels == b.state_labels
    np.testing.assert_array_equal(a.time, b.time)
    scale = np.max(np.nan_to_num(np.abs(b.outputs)), axis=1, keepdims=True) + 1.0
    # a detector's outputs are NaN where it has nothing to say: the same NaNs
    np.testing.assert_array_equal(np.isnan(a.outputs), np.isnan(b.outputs))
    np.testing.assert_allclose(np.nan_to_num(a.outputs / scale),
                               np.nan_to_num(b.outputs / scale), rtol=0, atol=rtol)
    np.testing.assert_allclose(a.states, b.states, rtol=rtol, atol=atol)


@pytest.mark.parametrize("delay", [False, True], ids=["hold", "delay"])
def test_compiled_engine_records_what_the_interpreted_computer_does(monkeypatch, delay):
    # a stuck actuator between two samples (a segment boundary inside a
    # period), seeded noise and quantisation: every recorded signal agrees
    # to the solver's rounding, the noise stream bit for bit
    loop = paper.closed_loop_case(2, lag=LAG, failures=[Stuck(at=0.1337, value=45.0),
                                                         PartialLoss(at=0.05, rho=0.5)])
    kw = dict(Ts=1e-3, delay=delay, noise_std={"x[0]": 1e-3, "x[1]": 1e-2},
              quantization=1e-4, seed=7)
    fast = _compiled(monkeypatch, loop, 0.3, **kw)
    slow = _interpreted(monkeypatch, loop, 0.3, **kw)
    _same(fast, slow)
    out = fast.outputs
    reading, true = (out[fast.output_labels.index(s)] for s in ("meas[1]", "x[1]"))
    assert np.mean(reading != true) > 0.9  # the noise is there
    assert fast.final["rng"] == slow.final["rng"]
    for key in ("xp", "a_hat", "k_hat", "held"):
        np.testing.assert_allclose(fast.final[key], slow.final[key], rtol=1e-9, atol=1e-11)
    # and against python-control's resolution of the interconnection
    _same(fast, _interpreted(monkeypatch, loop, 0.3, fast=False, **kw))


def test_compiled_engine_projects_the_memories(monkeypatch):
    # Prandtl-Ishlinskii actuators: the plays projected at every sampling
    # and failure instant, as the interpreted computer does
    pis = [blocks.prandtl_ishlinskii_actuator(name=f"actuator{j}", p0=0.5,
                                              thresholds=[0.5, 1.5, 2.5, 3.5],
                                              weights=[0.125] * 4) for j in (1, 2)]
    loop = paper.closed_loop_case(1, lag=LAG, actuators=pis,
                                  failures=[PartialLoss(at=0.0405, rho=0.4), None])
    fast = _compiled(monkeypatch, loop, 0.08, Ts=1e-3)
    slow = _interpreted(monkeypatch, loop, 0.08, Ts=1e-3)
    # both integrate the plays' rate form between the projections, whose
    # right-hand side is discontinuous where a memory meets its band: a branch
    # taken differently at rounding level moves an accepted step, so the two
    # paths agree to the solver's tolerance (rtol = 1e-5), not to rounding
    _same(fast, slow, rtol=1e-5, atol=1e-7)
    # the plays move: the projection is exercised
    plays = [i for i, s in enumerate(fast.state_labels) if "actuator" in s]
    assert plays and np.ptp(fast.states[plays], axis=1).max() > 1e-3


def test_compiled_engine_resumes_exactly(monkeypatch):
    noise = {"x[0]": 1e-3, "x[1]": 1e-2}
    loop = paper.closed_loop_case(2, lag=LAG, failures=[Stuck(at=0.0305, value=45.0),
                                                         None])
    full = _compiled(monkeypatch, loop, 0.05, Ts=1e-3, noise_std=noise, seed=4)
    head = _compiled(monkeypatch, loop, 0.03, Ts=1e-3, noise_std=noise, seed=4)
    tail = _compiled(monkeypatch, loop, 0.05, Ts=1e-3, noise_std=noise, resume=head)
    for lab in ("y", "u[0]", "uc[1]", "meas[1]", "a_hat[0]", "k_hat[2]"):
        np.testing.assert_array_equal(head.outputs[lab], full.outputs[lab][:31])
        np.testing.assert_allclose(tail.outputs[lab], full.outputs[lab][30:],
                                   rtol=1e-12, atol=1e-14)
    # a compiled head continued by the interpreted computer: the same run
    other = _interpreted(monkeypatch, loop, 0.05, Ts=1e-3, noise_std=noise, resume=head)
    np.testing.assert_allclose(other.outputs, tail.outputs, rtol=1e-9, atol=1e-9)


def test_compiled_engine_stops_as_the_interpreted_one(monkeypatch):
    # a state bound the plant's input crosses: the same error, the same
    # instants recorded before it, on both paths
    loop = paper.closed_loop_case(2, lag=LAG)
    errors = []
    for run in (_compiled, _interpreted):
        with pytest.raises(SimulationError, match="state_bound") as info:
            run(monkeypatch, loop, 0.05, Ts=1e-3, state_bound=3.0)
        errors.append(info.value)
    fast, slow = errors
    assert "a state exceeded state_bound = 3" in str(fast)
    assert str(fast).split(":")[0] == str(slow).split(":")[0]
    assert fast.t_reached == slow.t_reached
    assert fast.response.outputs.shape == slow.response.outputs.shape
    assert not fast.response.success
    _same(fast.response, slow.response)


def test_compiled_engine_checks_the_time_limit(monkeypatch):
    loop = paper.closed_loop_case(2, lag=LAG)
    _compiled(monkeypatch, loop, 0.01, Ts=1e-3)  # compiled and loaded
    with pytest.raises(SimulationError, match="the time limit of 1e-06 s was reached") \
            as info:
        _compiled(monkeypatch, loop, 1.0, Ts=1e-3, timeout=1e-6)
    resp = info.value.response
    assert not resp.success and 1 <= resp.time.size < 1001
    assert info.value.t_reached < 1.0
    assert np.all(np.isfinite(resp.outputs))


# -- with an estimator or a monitor: the module once a period, the filters between

NOISE = {"x[0]": 1e-3}


def _filters(kind):
    model = paper.model()
    if kind == "ukf":
        return dict(estimator=ukf_estimator(model, Ts=1e-3, lag=LAG, noise_std=1e-3))
    detector = failure_detector(model, Ts=1e-3, lag=LAG, noise_std=1e-3,
                                a=paper.TRUTH["a"], b=paper.TRUTH["b"])
    return {kind: detector}


def _observer_final(a, b):
    for key in ("xp", "a_hat", "k_hat", "held"):
        np.testing.assert_allclose(a.final[key], b.final[key], rtol=1e-9, atol=1e-11)
    for key in ("est", "mon"):
        if b.final[key] is None:
            assert a.final[key] is None
        else:
            np.testing.assert_allclose(a.final[key], b.final[key], rtol=1e-7, atol=1e-9)
    assert a.final["rng"] == b.final["rng"]


@pytest.mark.parametrize("kind", ["ukf", "estimator", "monitor"],
                         ids=["ukf", "detector-as-estimator", "detector-as-monitor"])
@pytest.mark.parametrize("delay", [False, True], ids=["hold", "delay"])
def test_filters_between_compiled_periods_record_what_the_interpreted_run_does(
        monkeypatch, kind, delay):
    # Case 2 (a stuck actuator at 0.1 s, inside no period boundary: a piece
    # boundary), the filters fed seeded noise: every signal of the record,
    # the filters' outputs included, and the final state agree with the
    # interpreted computer (flat process under solve_ivp, the controller
    # block through python-control) to the solver's rounding
    loop = paper.closed_loop_case(2, lag=LAG, failures=[Stuck(at=0.1003, value=45.0),
                                                         None])
    kw = dict(Ts=1e-3, delay=delay, noise_std=NOISE, seed=11, **_filters(kind))
    fast = _stepped(monkeypatch, loop, 0.2, **kw)
    slow = _interpreted(monkeypatch, loop, 0.2, **kw)
    _same(fast, slow, rtol=1e-8)
    _observer_final(fast, slow)
    labels = fast.output_labels
    if kind == "ukf":
        assert "nis" in labels and "nees" in labels
    else:
        assert "status[0]" in labels and "p_base" in labels
    # the state fed back is the filter's estimate (the unmeasured x[1] is not
    # the truth), or beside a monitor the reading of every state
    x_fb, x1 = (fast.outputs[labels.index(s)] for s in ("x_fb[1]", "x[1]"))
    if kind == "monitor":
        np.testing.assert_array_equal(x_fb, fast.outputs[labels.index("meas[1]")])
    else:
        np.testing.assert_array_equal(x_fb, fast.outputs[labels.index("x_hat[1]")])
        assert np.max(np.abs(x_fb - x1)) > 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["ukf", "monitor"])
def test_filters_between_compiled_periods_agree_with_the_interconnection(monkeypatch,
                                                                         kind):
    # python-control's input_output_response of the interconnected process
    # between the instants (fast=False): the independent reference
    loop = paper.closed_loop_case(2, lag=LAG)
    kw = dict(Ts=1e-3, noise_std=NOISE, seed=5, **_filters(kind))
    fast = _stepped(monkeypatch, loop, 0.12, **kw)
    _same(fast, _interpreted(monkeypatch, loop, 0.12, fast=False, **kw), rtol=1e-7)


@pytest.mark.parametrize("kind", ["ukf", "monitor"])
def test_filters_between_compiled_periods_resume_across_paths(monkeypatch, kind):
    # a compiled head continued on the compiled path and on the interpreted
    # one, and an interpreted head continued compiled: one longer run
    loop = paper.closed_loop_case(2, lag=LAG, failures=[Stuck(at=0.0305, value=45.0),
                                                         None])
    kw = dict(Ts=1e-3, noise_std=NOISE, **_filters(kind))
    full = _stepped(monkeypatch, loop, 0.06, seed=4, **kw)
    head = _stepped(monkeypatch, loop, 0.03, seed=4, **kw)
    tail = _stepped(monkeypatch, loop, 0.06, resume=head, **kw)
    other = _interpreted(monkeypatch, loop, 0.06, resume=head, **kw)
    slow_head = _interpreted(monkeypatch, loop, 0.03, seed=4, **kw)
    again = _stepped(monkeypatch, loop, 0.06, resume=slow_head, **kw)
    for lab in full.output_labels:
        np.testing.assert_array_equal(head.outputs[lab], full.outputs[lab][:31])
    scale = np.max(np.nan_to_num(np.abs(full.outputs)), axis=1) + 1.0
    for cont in (tail, other, again):
        np.testing.assert_allclose(np.nan_to_num(cont.outputs.T / scale),
                                   np.nan_to_num(full.outputs[:, 30:].T / scale),
                                   rtol=0, atol=1e-8)
    _observer_final(tail, full)
    _observer_final(other, full)


def test_filters_between_compiled_periods_stop_as_the_interpreted_run(monkeypatch):
    loop = paper.closed_loop_case(2, lag=LAG)
    kw = dict(Ts=1e-3, noise_std=NOISE, seed=1, state_bound=250.0, **_filters("ukf"))
    errors = []
    for run in (_stepped, _interpreted):
        with pytest.raises(SimulationError, match="a state exceeded state_bound = 250") \
                as info:
            run(monkeypatch, loop, 0.05, **kw)
        errors.append(info.value)
    fast, slow = errors
    assert str(fast) == str(slow) and fast.t_reached == slow.t_reached
    assert not fast.response.success and fast.response.time.size > 1
    _same(fast.response, slow.response, rtol=1e-8)


def test_filters_between_compiled_periods_check_the_time_limit(monkeypatch):
    loop = paper.closed_loop_case(2, lag=LAG)
    kw = dict(Ts=1e-3, **_filters("ukf"))
    _stepped(monkeypatch, loop, 0.005, **kw)  # compiled and loaded
    with pytest.raises(SimulationError, match="the time limit of 0.05 s was reached") \
            as info:
        _stepped(monkeypatch, loop, 100.0, timeout=0.05, **kw)
    resp = info.value.response
    assert not resp.success and 1 <= resp.time.size < 100_001
    assert np.all(np.isfinite(resp.outputs[:resp.output_labels.index("nis")]))


# -- the stops no loop of the paper reaches: a plant rate near the float limit

_X1 = sp.Symbol("x1")


def _scalar_loop(phi, a):
    """``x1' = a phi(x1) + v``, the adaptive controller of (5)-(13) around it."""
    model = StrictFeedbackModel(x=[_X1], phi=[phi], beta=[1], b_sign=[1])
    return closed_loop(model, a=[a], c=[2.0], Gamma=1.0, Gamma_k=1.0, x0=[0.0], lag=LAG)


def _both_stop(monkeypatch, loop, match, estimated, **kw):
    if estimated:  # the same stop with a UKF between the compiled periods
        model, _ = _sampled.loop_blocks("test", loop)
        kw["estimator"] = ukf_estimator(model, Ts=1e-3, lag=LAG, measured=["y"])
    errors = []
    for run in (_stepped if estimated else _compiled, _interpreted):
        with pytest.raises(SimulationError, match=match) as info:
            run(monkeypatch, loop, 1.0, Ts=1e-3, **kw)
        errors.append(info.value)
    fast, slow = errors
    assert str(fast) == str(slow)
    assert fast.t_reached == slow.t_reached
    assert not fast.response.success and fast.response.message == slow.response.message
    _same(fast.response, slow.response)
    return fast


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("estimated", [False, True], ids=["fed-back", "estimated"])
def test_compiled_engine_stops_where_the_state_is_not_finite(monkeypatch, estimated):
    # a constant rate of 1e308: every step of the first period is exact and
    # accepted (the state stays below the bound), but the dense output at the
    # period's end sums stages times coefficients above the largest float
    # (inf - inf): the state at the sampling instant is NaN on both paths
    loop = _scalar_loop(sp.Integer(1), 1e308)
    err = _both_stop(monkeypatch, loop, r"stopped between t = 0 s and 0\.001 s of 1 s "
                     r"\(Ts = 0\.001\): a state became non-finite$", estimated,
                     state_bound=1.7e308)
    assert err.response.time.tolist() == [0.0]


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("estimated", [False, True], ids=["fed-back", "estimated"])
def test_compiled_engine_stops_where_the_step_falls_below_the_float_spacing(monkeypatch,
                                                                            estimated):
    # the rate jumps to 1e308 where x1 crosses 0.2 (at t = 0.054 s): no step
    # across the jump meets the tolerance, and the step size shrinks below
    # the spacing of the floats, as solve_ivp reports it
    gate = sp.Piecewise((1, _X1 > 0.2), (0, True))
    loop = _scalar_loop(gate, 1e308)
    err = _both_stop(monkeypatch, loop, r"stopped between t = 0\.054 s and 0\.055 s of "
                     r"1 s \(Ts = 0\.001\): solve_ivp failed: Required step size is less "
                     r"than spacing between numbers\.$", estimated, state_bound=1.7e308)
    y = err.response.outputs[err.response.output_labels.index("y")]
    assert err.response.time[-1] == pytest.approx(0.054) and y.size == 55
    assert np.all(y < 0.2) and y[-1] > 0.19  # up to the instant before the jump
