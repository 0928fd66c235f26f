"""The compiled RK4 driver: the steps of FixedStepRK4, exact solutions, the guards.

The ``"rk4"`` driver integrates a loop on the ``"numba"`` back end in one
call of the loop module's kernel per segment. It must make the steps that
:class:`~hysteresis_ftc.simulation.FixedStepRK4` makes under ``solve_ivp``
(the ``"input_output_response"`` driver with ``method="RK4"``), bit for bit,
on loops with failures and with memory blocks; converge at fourth order
to an exact solution; and stop on every guard as that path does, with the
same time reached, message and partial response.
"""

import control as ct
import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import SimulationError, blocks
from hysteresis_ftc.blocks import equations_block
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.systems import closed_loop, paper

FIXED = dict(method="RK4")


def _both(loop, t_final, **kw):
    """The run on the compiled kernel and on the solve_ivp path, or their errors."""
    out = []
    for driver in ("rk4", "input_output_response"):
        try:
            out.append(hf.simulate(loop, t_final, driver=driver, **FIXED, **kw))
        except SimulationError as exc:
            out.append(exc)
    return out


def _same_response(a, b):
    assert a.time.tolist() == b.time.tolist()
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(np.asarray(a.outputs), np.asarray(b.outputs))


def _same_error(a, b):
    assert isinstance(a, SimulationError) and isinstance(b, SimulationError)
    assert (a.reason, a.block, a.signal) == (b.reason, b.block, b.signal)
    assert a.t_reached == b.t_reached
    assert str(a).replace("(RK4)", "") == str(b).replace("(RK4)", "")
    _same_response(a.response, b.response)


def _sign_loop(**kw):
    model = paper.model()
    ctrl = blocks.sign_robust_controller(model, c=[60.0, 60.0], Gamma=0.0005, K0=50.0,
                                         hysteresis_bound=1.0)
    return paper.closed_loop_case(1, controller=ctrl, lag=1e-3, **kw)


def _plays(j):
    return blocks.prandtl_ishlinskii_actuator(
        name=f"actuator{j}", p0=0.5, thresholds=[0.5, 1.5, 2.5, 3.5], weights=[0.125] * 4)


@pytest.mark.parametrize("memory", [False, True], ids=["bouc_wen", "prandtl_ishlinskii"])
def test_the_kernel_makes_the_steps_of_fixed_step_rk4_bit_for_bit(memory):
    # the pure sign slides on its surface from t = 0.06 s: every step switches;
    # a stuck actuator at 5 ms and a partial loss at 10 ms cut the horizon
    failures = [Stuck(at=0.005, value=45.0), PartialLoss(at=0.01, rho=0.5)]
    loop = _sign_loop(failures=failures,
                      **(dict(actuators=[_plays(1), _plays(2)]) if memory else {}))
    fast, slow = _both(loop, 0.015, max_step=1e-5, n_points=151)
    assert fast.solver_stats["driver"] == "rk4" and fast.solver_stats["steps"] == 1500
    assert slow.solver_stats["steps"] == 1500
    _same_response(fast, slow)
    if memory:  # the plays moved: the memories were projected at the reversals
        plays = [i for i, s in enumerate(fast.state_labels) if "_w[" in s]
        assert min(np.unique(fast.states[i]).size for i in plays) > 3


def _gaussian_loop(a=3.0, x0=2.0):
    """x' = -a t x, so x = x0 exp(-a t^2 / 2)."""
    x, aa, t = sp.symbols("x a t")
    decay = equations_block(name="decay", states=[x], update=[-aa * t * x],
                            outputs={"x": x}, params={aa: a}, t=t, x0=[x0])
    return ct.interconnect([decay], inplist=[], outlist=["decay.x"], outputs=["x"],
                           name="gaussian")


def test_the_kernel_converges_at_fourth_order_to_the_exact_solution():
    loop, T = _gaussian_loop(), 1.5
    errors = []
    for h in (0.05, 0.025, 0.0125):
        resp = hf.simulate(loop, T, driver="rk4", **FIXED, max_step=h, n_points=31)
        exact = 2.0 * np.exp(-1.5 * resp.time ** 2)
        # between the steps: the cubic Hermite interpolant, third order
        errors.append(abs(resp.outputs["x"][-1] - exact[-1]))
        np.testing.assert_allclose(resp.outputs["x"], exact, atol=50 * h ** 3)
    order = np.log2(errors[0] / errors[1]), np.log2(errors[1] / errors[2])
    assert all(3.8 < k < 4.2 for k in order), order


def test_max_steps_stops_the_kernel_as_it_stops_the_solve_ivp_path():
    fast, slow = _both(_gaussian_loop(), 1.0, max_step=1e-3, n_points=101, max_steps=250)
    _same_error(fast, slow)
    assert fast.reason == "max_steps" and fast.t_reached == pytest.approx(0.251)
    assert fast.response.time[-1] == pytest.approx(0.25)


def _growth_loop():
    """x' = x from 1: x = e^t passes 10 at t = ln 10."""
    x = sp.Symbol("x")
    grow = equations_block(name="grow", states=[x], update=[x], outputs={"x": x},
                           x0=[1.0])
    return ct.interconnect([grow], inplist=[], outlist=["grow.x"], outputs=["x"],
                           name="growth")


def test_the_state_bound_stops_the_kernel_at_the_step_that_passes_it():
    fast, slow = _both(_growth_loop(), 5.0, max_step=1e-3, n_points=501, state_bound=10.0)
    _same_error(fast, slow)
    assert fast.reason == "state_bound"
    assert np.log(10.0) <= fast.t_reached < np.log(10.0) + 1e-3


def _sqrt_plant_loop():
    x1 = sp.Symbol("x1")
    model = hf.StrictFeedbackModel(x=[x1], phi=[sp.sqrt(x1)], beta=[1], b_sign=[1])
    return closed_loop(model, a=[0.5], c=[2.0], Gamma=1.0, Gamma_k=1.0, x0=[0.3])


def test_a_nan_state_stops_the_kernel_naming_the_state():
    # sqrt(x1 < 0) is NaN in compiled code: the step is taken, the state is NaN
    fast, slow = _both(_sqrt_plant_loop(), 3.0, max_step=1e-3, n_points=301)
    _same_error(fast, slow)
    assert (fast.reason, fast.block, fast.signal) == ("nonfinite", "plant", "x[0]")
    assert 0.5 < fast.t_reached < 3.0


def _vanishing_beta_loop(actuators=None):
    x1 = sp.Symbol("x1")
    with pytest.warns(UserWarning, match="can vanish"):
        model = hf.StrictFeedbackModel(x=[x1], phi=[x1], beta=[x1], b_sign=[1])
    return closed_loop(model, a=[0.5], c=[2.0], Gamma=1.0, Gamma_k=1.0, x0=[0.3],
                       **(dict(actuators=actuators) if actuators else {}))


@pytest.mark.parametrize("memory", [False, True], ids=["plain", "memory"])
def test_a_block_guard_stops_the_kernel_at_the_step_it_trips(memory):
    # beta = x1 follows sin(3 t) through zero: the plant's guard trips at the
    # first step where it changed sign, between two output times
    actuators = [blocks.prandtl_ishlinskii_actuator(
        p0=1.0, thresholds=[0.0, 0.5, 1.0], weights=[0.5, 0.3, 0.2],
        name="actuator1")] if memory else None
    fast, slow = _both(_vanishing_beta_loop(actuators), 3.0, max_step=1e-3, n_points=31)
    _same_error(fast, slow)
    assert fast.reason == "guard" and "beta[0]" in str(fast)
    assert not np.isclose(fast.t_reached, fast.response.time[-1])  # not an output time
    assert np.all(np.asarray(fast.response.outputs["x[0]"]) > 0)


def test_the_time_limit_stops_the_kernel_with_the_response_so_far():
    with pytest.raises(SimulationError, match=r"the time limit of 0\.2 s") as info:
        hf.simulate(_gaussian_loop(), 1e4, driver="rk4", **FIXED, max_step=1e-6,
                    n_points=10001, max_steps=10**12, timeout=0.2)
    exc = info.value
    assert exc.reason == "timeout" and 0.0 < exc.t_reached < 1e4
    resp = exc.response
    assert resp.time[-1] <= exc.t_reached
    np.testing.assert_allclose(resp.outputs["x"], 2.0 * np.exp(-1.5 * resp.time ** 2),
                               rtol=1e-9, atol=1e-12)
