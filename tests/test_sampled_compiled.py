"""The compiled sampled-data engine against the interpreted computer.

``simulate_sampled`` runs a loop without estimator, monitor or computer in
one call of a numba module (``codegen.sampled_module``): the digital step
printed from the same ``DigitalStep`` the C export prints, the process
stepped by solve_ivp's RK45 in compiled code. Here its record is compared
with the interpreted path (the controller block evaluated by
python-control, the flat process or the interconnection integrated by
``solve_ivp``), which is independent code; the limit Ts -> 0 against the
continuous loop is in ``test_sensing_sampled.py``.
"""

import numpy as np
import pytest

from hysteresis_ftc import SimulationError, blocks
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.sensing import _sampled, simulate_sampled
from hysteresis_ftc.systems import paper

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


def _same(a, b, rtol=1e-9, atol=1e-11):
    assert a.output_labels == b.output_labels and a.state_labels == b.state_labels
    np.testing.assert_array_equal(a.time, b.time)
    scale = np.max(np.abs(b.outputs), axis=1, keepdims=True) + 1.0
    np.testing.assert_allclose(a.outputs / scale, b.outputs / scale, rtol=0, atol=rtol)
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
