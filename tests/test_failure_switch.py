"""The failure switch, the failure model (3) with Remark 1 and Assumption 2.

After its instant ``t_F`` a failed actuator delivers ``u = rho v + u_k``
with ``rho u_k = 0``: ``rho = 1`` healthy, ``0 < rho < 1`` partial loss,
``rho = 0`` stuck at ``u_k`` (``u_k = 0``: floating). One failure per
actuator, never a recovery (Remark 1); at most ``m - 1`` stuck (Assumption 2).
"""

import math

import control as ct
import numpy as np
import pytest
import sympy as sp

from hysteresis_ftc import StrictFeedbackModel
from hysteresis_ftc.blocks import PartialLoss, Stuck, failure_switch
from hysteresis_ftc.declare._record import block_info
from hysteresis_ftc.failures import Drifting, Intermittent
from hysteresis_ftc.systems import closed_loop, paper

V_VALUES = [-7.5, -1.0, 0.0, 0.3, 12.0]


def out(sw, t, v):
    y = sw.output(t, np.zeros(0), np.array([v]))
    assert y.shape == (1,)
    return float(y[0])


# --------------------------------------------------------------------------
# Outputs before and after the failure instant.
# --------------------------------------------------------------------------

@pytest.mark.parametrize("v", V_VALUES)
@pytest.mark.parametrize("t", [0.0, 2.9, 3.0, 1e3])
def test_healthy_passes_v_through(t, v):
    assert out(failure_switch(), t, v) == v
    assert out(failure_switch(failure=None), t, v) == v


@pytest.mark.parametrize("v", V_VALUES)
@pytest.mark.parametrize("rho", [0.4, 1e-3, 0.999])
def test_partial_loss_scales_after_its_instant(rho, v):
    sw = failure_switch(name="failure1", failure=PartialLoss(at=6.0, rho=rho))
    for t in (0.0, 5.0, 6.0 - 1e-9):
        assert out(sw, t, v) == v
    for t in (6.0, 6.0 + 1e-9, 7.0, 100.0):
        assert out(sw, t, v) == pytest.approx(rho * v, rel=1e-15, abs=0.0)


@pytest.mark.parametrize("v", V_VALUES)
@pytest.mark.parametrize("value", [45.0, 40.0, -3.0])
def test_stuck_holds_its_value_after_its_instant(value, v):
    sw = failure_switch(failure=Stuck(at=3.0, value=value))
    for t in (0.0, 2.999999):
        assert out(sw, t, v) == v
    for t in (3.0, 3.5, 50.0):
        assert out(sw, t, v) == value


@pytest.mark.parametrize("v", V_VALUES)
def test_floating_actuator_outputs_zero(v):
    for sw in (failure_switch(failure=Stuck(at=1.0)),
               failure_switch(failure=Stuck(at=1.0, value=0.0))):
        assert out(sw, 0.5, v) == v
        assert out(sw, 1.0, v) == 0.0
        assert out(sw, 9.0, v) == 0.0


def test_failure_at_time_zero_is_failed_from_the_start():
    assert out(failure_switch(failure=Stuck(at=0.0, value=2.0)), 0.0, 5.0) == 2.0
    assert out(failure_switch(failure=PartialLoss(at=0.0, rho=0.5)), 0.0, 5.0) == 2.5


def test_switch_over_a_time_series():
    # The block alone in input_output_response: a ramp v = t through a
    # partial loss at t = 1 and a stuck actuator at t = 2.
    T = np.linspace(0.0, 3.0, 31)
    for failure, expected in [
            (PartialLoss(at=1.0, rho=0.25), np.where(T < 1.0, T, 0.25 * T)),
            (Stuck(at=2.0, value=-4.0), np.where(T < 2.0, T, -4.0))]:
        sw = failure_switch(failure=failure)
        resp = ct.input_output_response(sw, T, T[None, :])
        np.testing.assert_allclose(np.asarray(resp.outputs).ravel(), expected,
                                   rtol=1e-15, atol=1e-15)


def test_signals_and_recorded_event():
    sw = failure_switch(name="failure2", failure=Stuck(at=3.0, value=40.0))
    assert isinstance(sw, ct.NonlinearIOSystem)
    assert sw.name == "failure2"
    assert sw.input_labels == ["v"]
    assert sw.output_labels == ["u"]
    assert sw.nstates == 0
    # the failure instant is recorded for segment-by-segment simulation
    assert block_info(sw).events == (3.0,)
    assert block_info(failure_switch()).events == ()


@pytest.mark.parametrize("failure, rho, uk", [
    (PartialLoss(at=1.0, rho=0.4), 0.4, 0.0),
    (Stuck(at=1.0, value=45.0), 0.0, 45.0),
    (Stuck(at=1.0), 0.0, 0.0),
])
def test_failure_descriptions_satisfy_rho_uk_zero(failure, rho, uk):
    # the corrected (3): u = rho v + u_k with rho u_k = 0
    assert failure.effectiveness == rho
    assert failure.stuck_value == uk
    assert failure.effectiveness * failure.stuck_value == 0.0


# --------------------------------------------------------------------------
# Bad failure descriptions.
# --------------------------------------------------------------------------

@pytest.mark.parametrize("rho", [0.0, 1.0, 1.5, -0.1, math.nan, math.inf])
def test_partial_loss_rho_outside_open_unit_interval(rho):
    with pytest.raises(ValueError, match=r"The 'rho' parameter of PartialLoss "
                       r"must be a finite float > 0\.0 and < 1\.0"):
        PartialLoss(at=1.0, rho=rho)


@pytest.mark.parametrize("rho", ["0.5", None, [0.5], True])
def test_partial_loss_rho_wrong_type(rho):
    with pytest.raises(TypeError, match="'rho' parameter of PartialLoss"):
        PartialLoss(at=1.0, rho=rho)


@pytest.mark.parametrize("cls, kw", [(PartialLoss, dict(rho=0.5)), (Stuck, {})])
@pytest.mark.parametrize("at", [-0.1, -1e-12, math.nan, -math.inf, math.inf])
def test_bad_failure_instant(cls, kw, at):
    with pytest.raises(ValueError, match=f"The 'at' parameter of {cls.__name__} "
                       r"must be a finite float >= 0\.0"):
        cls(at=at, **kw)


@pytest.mark.parametrize("cls, kw", [(PartialLoss, dict(rho=0.5)), (Stuck, {})])
def test_failure_instant_wrong_type(cls, kw):
    with pytest.raises(TypeError, match=f"'at' parameter of {cls.__name__}"):
        cls(at="3", **kw)


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_stuck_value_not_finite(value):
    with pytest.raises(ValueError, match="'value' parameter of Stuck"):
        Stuck(at=1.0, value=value)


def test_stuck_value_wrong_type():
    with pytest.raises(TypeError, match="'value' parameter of Stuck"):
        Stuck(at=1.0, value="45")


@pytest.mark.parametrize("failure", ["stuck", 0.4, {"at": 1.0}, Stuck])
def test_switch_rejects_what_is_not_a_failure(failure):
    with pytest.raises(TypeError, match="'failure' parameter of failure_switch"):
        failure_switch(failure=failure)


# --------------------------------------------------------------------------
# Beyond Remark 1: sequences, intermittent and drifting failures.
# --------------------------------------------------------------------------

def _outputs(sw, times, v=10.0):
    return [float(sw.output(t, [], [v])[0]) for t in times]


def test_a_sequence_of_failures_acts_piece_by_piece():
    sw = failure_switch(failure=[PartialLoss(at=1.0, rho=0.5), Stuck(at=2.0, value=7.0)])
    assert _outputs(sw, [0.5, 1.0, 1.5, 2.0, 9.0]) == [10.0, 5.0, 5.0, 7.0, 7.0]
    assert block_info(sw).events == (1.0, 2.0)


def test_an_intermittent_failure_ends_and_the_actuator_recovers():
    sw = failure_switch(failure=Intermittent(Stuck(at=1.0, value=3.0), until=2.5))
    assert _outputs(sw, [0.9, 1.0, 2.4, 2.5, 5.0]) == [10.0, 3.0, 3.0, 10.0, 10.0]
    assert block_info(sw).events == (1.0, 2.5)


def test_a_sequence_with_a_gap_is_healthy_in_the_gap():
    sw = failure_switch(failure=[Intermittent(PartialLoss(at=1.0, rho=0.2), until=2.0),
                                 Stuck(at=3.0, value=-4.0)])
    assert _outputs(sw, [1.5, 2.5, 3.5]) == [2.0, 10.0, -4.0]


def test_a_drifting_effectiveness_follows_its_expression():
    t = sp.Symbol("t")
    drift = 1 - sp.Rational(1, 2) * (1 - sp.exp(-(t - 1)))
    sw = failure_switch(failure=Drifting(at=1.0, rho=drift))
    got = _outputs(sw, [0.5, 1.0, 2.0, 8.0])
    want = [10.0] + [10.0 * (1 - 0.5 * (1 - np.exp(-(tk - 1)))) for tk in (1.0, 2.0, 8.0)]
    np.testing.assert_allclose(got, want, rtol=1e-14)


@pytest.mark.parametrize("failures, pattern", [
    ([Stuck(at=2.0, value=1.0), PartialLoss(at=1.0, rho=0.5)], r"sorted by.*at"),
    ([PartialLoss(at=1.0, rho=0.5), PartialLoss(at=1.0, rho=0.2)], r"sorted by.*at"),
    ([Intermittent(Stuck(at=1.0), until=3.0), PartialLoss(at=2.0, rho=0.5)],
     r"do not overlap.*item 0 lasts until 3\.0"),
])
def test_unsorted_or_overlapping_sequences_are_refused(failures, pattern):
    with pytest.raises(ValueError, match=r"'failure' parameter of failure_switch.*"
                       + pattern):
        failure_switch(failure=failures)


def test_a_recovery_is_an_intermittent_failure_not_a_none():
    with pytest.raises(TypeError, match=r"'failure' parameter of failure_switch.*"
                       r"item 1 is None"):
        failure_switch(failure=[Stuck(at=1.0, value=3.0), None])


@pytest.mark.parametrize("until", [1.0, 0.5])
def test_intermittent_must_end_after_it_begins(until):
    with pytest.raises(ValueError, match=r"'until' parameter of Intermittent must be "
                       r"after the failure's instant at = 1\.0"):
        Intermittent(Stuck(at=1.0), until=until)


def test_intermittent_wraps_a_failure():
    with pytest.raises(TypeError, match=r"'failure' parameter of Intermittent"):
        Intermittent(None, until=2.0)


def test_drifting_rho_is_an_expression_of_t():
    x = sp.Symbol("x")
    with pytest.raises(ValueError, match=r"'rho' parameter of Drifting must be an "
                       r"expression of t only"):
        Drifting(at=1.0, rho=x)


def test_a_sequence_through_closed_loop_names_the_actuator():
    with pytest.raises(ValueError, match=r"'failures\[0\]' parameter of "
                       r"closed_loop.*sorted"):
        paper.closed_loop_case(
            1, failures=[[PartialLoss(at=2.0, rho=0.5), Stuck(at=1.0)], None])


# --------------------------------------------------------------------------
# Assumption 2: at most m - 1 actuators stuck.
# --------------------------------------------------------------------------

def small_model(m):
    x1, x2 = sp.symbols("x1 x2")
    return StrictFeedbackModel(x=[x1, x2], phi=[x1, 0], beta=[1] * m,
                               b_sign=[1] * m, name=f"m{m}")


def test_paper_model_with_both_actuators_stuck_is_rejected():
    with pytest.raises(ValueError, match=r"'failures' parameter of closed_loop must be "
                       r"failure patterns that leave the objective achievable: "
                       r"Assumption 2 allows at most m - 1 = 1 .* make 2 of the 2 "
                       r"actuators stuck"):
        paper.closed_loop_case(1, failures=[Stuck(at=3.0, value=45.0),
                                            Stuck(at=5.0, value=0.0)])


def test_one_stuck_and_one_partial_loss_is_accepted():
    loop = paper.closed_loop_case(3)
    assert sorted(block_info(loop).events) == [3.0, 6.0]


def test_all_actuators_with_partial_loss_is_accepted():
    loop = paper.closed_loop_case(1, failures=[PartialLoss(at=1.0, rho=0.5),
                                               PartialLoss(at=2.0, rho=0.1)])
    assert isinstance(loop, ct.InterconnectedSystem)


def test_single_actuator_cannot_be_stuck():
    with pytest.raises(ValueError, match=r"Assumption 2 allows at most m - 1 = 0 .*make "
                       r"1 of the 1 actuators stuck"):
        closed_loop(small_model(1), failures=[Stuck(at=1.0)])


def test_three_actuators_two_stuck_accepted_three_rejected():
    model = small_model(3)
    loop = closed_loop(model, failures=[Stuck(at=1.0), None, Stuck(at=2.0, value=1.0)])
    assert isinstance(loop, ct.InterconnectedSystem)
    with pytest.raises(ValueError, match=r"Assumption 2.*make 3 of the 3 actuators "
                       r"stuck"):
        closed_loop(model, failures=[Stuck(at=1.0)] * 3)
