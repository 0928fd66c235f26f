"""CVODE stepped from compiled code against CVODE through scikit-sundae.

The fast mode of the CVODE driver hands SUNDIALS the loop's right-hand side
and Jacobian as C functions and steps it from a compiled loop
(``simulation.drivers._sundials``); scikit-sundae's ``solve``, whose Cython
wrappers call back into Python, is the independent reference: the same
library with the same options must make the same steps, so the
trajectories, the solver's counts and every guard's outcome are compared
for equality, not within a tolerance.
"""

import gc
import weakref

import numpy as np
import pytest
import sympy as sp

from hysteresis_ftc import SimulationError, StrictFeedbackModel, simulate
from hysteresis_ftc.simulation.drivers import _sundials, cvode as _cvode
from hysteresis_ftc.systems import closed_loop, paper


def _both(monkeypatch, loop, t_final, **kw):
    """``simulate`` on the direct path and on scikit-sundae's, or the errors raised."""
    out = {}
    for direct in (True, False):
        monkeypatch.setattr(_cvode, "DIRECT", direct)
        try:
            out[direct] = simulate(loop, t_final, **kw)
        except SimulationError as exc:
            out[direct] = exc
    return out[True], out[False]


def test_the_libraries_of_scikit_sundae_are_found():
    # the test extras install scikit-sundae's wheel, which ships SUNDIALS
    lib = _sundials.library()
    assert lib is not None
    assert all(isinstance(a, int) and a > 0 for a in lib.address.values())


def test_the_fast_mode_runs_on_the_direct_path(monkeypatch):
    calls = []
    solve = _sundials.DirectCvode.solve
    monkeypatch.setattr(_sundials.DirectCvode, "solve",
                        lambda self, *a: calls.append(a[0].size) or solve(self, *a))
    simulate(paper.closed_loop_case(3), 7.0, n_points=701)
    assert len(calls) == 3  # the segments cut at the failure instants 3 s and 6 s


@pytest.mark.parametrize("case, jacobian", [(1, True), (2, True), (3, True), (3, False)])
def test_the_same_steps_as_scikit_sundae(monkeypatch, case, jacobian):
    direct, reference = _both(monkeypatch, paper.closed_loop_case(case), 7.0, n_points=701,
                              jacobian=jacobian)
    np.testing.assert_array_equal(direct.time, reference.time)
    np.testing.assert_array_equal(direct.states, reference.states)
    np.testing.assert_array_equal(direct.outputs, reference.outputs)
    assert direct.solver_stats == reference.solver_stats
    assert direct.solver_stats["nfev"] > 1000


def _loop(**kw):
    x1, x2 = sp.symbols("x1 x2")
    model = StrictFeedbackModel(x=[x1, x2], phi=[x1**2, 0], beta=[1, 1 + x1**2],
                                b_sign=[1, 1])
    return closed_loop(model, a=[0.5], c=[5, 5], Gamma=1.0, Gamma_k=1.0, **kw)


def _same_failure(direct, reference, reason):
    assert isinstance(direct, SimulationError), direct
    assert isinstance(reference, SimulationError), reference
    assert direct.reason == reference.reason == reason
    assert str(direct) == str(reference)
    assert direct.t_reached == reference.t_reached
    np.testing.assert_array_equal(direct.response.time, reference.response.time)
    np.testing.assert_array_equal(direct.response.states, reference.response.states)


def test_max_steps_stops_both_at_the_same_step(monkeypatch):
    needed = simulate(_loop(), 10.0).solver_stats["steps"]
    _same_failure(*_both(monkeypatch, _loop(), 10.0, max_steps=needed // 2), "max_steps")


def test_the_state_bound_stops_both_at_the_same_step(monkeypatch):
    # the state bound is checked on every state CVODE evaluates at
    direct, reference = _both(monkeypatch, _loop(x0=[1.0, 0.0]), 10.0, state_bound=1.0 + 1e-9)
    _same_failure(direct, reference, "state_bound")


def test_a_non_finite_right_hand_side_stops_both_at_the_same_step(monkeypatch):
    x1 = sp.Symbol("x1")
    model = StrictFeedbackModel(x=[x1], phi=[sp.sqrt(x1)], beta=[1], b_sign=[1])
    loop = closed_loop(model, a=[0.5], c=[2.0], Gamma=1.0, Gamma_k=1.0, x0=[0.3])
    _same_failure(*_both(monkeypatch, loop, 3.0), "nonfinite")


def test_a_block_guard_stops_both_at_the_same_instant(monkeypatch):
    x1 = sp.Symbol("x1")
    with pytest.warns(UserWarning, match="can vanish"):
        model = StrictFeedbackModel(x=[x1], phi=[x1], beta=[x1], b_sign=[1])
    loop = closed_loop(model, a=[0.5], c=[2.0], Gamma=1.0, Gamma_k=1.0, x0=[0.3])
    _same_failure(*_both(monkeypatch, loop, 5.0), "guard")


def test_the_time_limit_stops_the_direct_path(monkeypatch):
    monkeypatch.setattr(_cvode, "DIRECT", True)
    with pytest.raises(SimulationError, match="time limit") as info:
        simulate(paper.closed_loop_case(3), 10.0, n_points=2001, timeout=1e-4)
    assert info.value.reason == "timeout"
    assert info.value.t_reached < 10.0
    assert info.value.response.time[-1] <= info.value.t_reached


def test_the_solvers_are_freed(monkeypatch):
    # the SUNDIALS objects go when the run's driver does: a study's workers
    # run thousands of simulations in one process
    made, freed = [], []
    init, free = _sundials.DirectCvode.__init__, _sundials._free

    def tracked(self, *a, **kw):
        init(self, *a, **kw)
        made.append(weakref.ref(self))

    monkeypatch.setattr(_sundials.DirectCvode, "__init__", tracked)
    monkeypatch.setattr(_sundials, "_free", lambda lib, owned: freed.append(1) or free(lib, owned))
    loop = paper.closed_loop_case(1)
    for _ in range(5):
        simulate(loop, 0.5, n_points=51)
    gc.collect()
    assert len(made) == 5
    assert all(ref() is None for ref in made)
    assert len(freed) == 5


def test_another_sundials_than_7_is_left_to_scikit_sundae(monkeypatch):
    # the signatures are SUNDIALS 7's: a library of another major version is
    # not driven directly (its functions could take other arguments)
    monkeypatch.setattr(_sundials, "_MAJOR", 8)
    _sundials.library.cache_clear()
    try:
        assert _sundials.library() is None
        loop = paper.closed_loop_case(1)
        calls = []
        monkeypatch.setattr(_sundials.DirectCvode, "solve", lambda *a: calls.append(a))
        through_sksundae = simulate(loop, 0.5, n_points=51)
        assert calls == []
    finally:
        monkeypatch.undo()
        _sundials.library.cache_clear()
    assert _sundials.library() is not None
    np.testing.assert_array_equal(through_sksundae.states,
                                  simulate(loop, 0.5, n_points=51).states)
