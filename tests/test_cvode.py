"""The CVODE driver of ``simulate``: same trajectories, same guards, same errors.

SUNDIALS CVODE (through scikit-sundae, installed by the test extras) is the
default driver of loops on the numba back end. These tests check that it
agrees with python-control's ``input_output_response`` within the solver's
accuracy on the paper's Cases 1-3 and on the benchmark's relative-degree-3
and -4 chains, that its fast mode (one CVODE call per segment, the guards
compiled into the right-hand side) and its stepwise mode (one step at a
time from Python, every guard after every step) make the same steps, and
that the options and the driver's choice behave as documented. Errors are
normalised scipy-style by ``atol + rtol * max|signal|``, and bounds are
calibrated on each driver's own error (as in ``test_paper_reference.py``).
"""

import math
from pathlib import Path

import _benchmarks
import control as ct
import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import SimulationError, StrictFeedbackModel, simulate
from hysteresis_ftc.simulation.drivers import cvode as _cvode
from hysteresis_ftc.systems import closed_loop, paper

ROOT = Path(__file__).resolve().parents[1]
SIGNALS = ("y", "u[0]", "u[1]", "a_hat[0]", "k_hat[0]", "k_hat[1]", "k_hat[2]")
FACTOR, SLACK = 5.0, 5.0


def test_the_test_environment_has_cvode():
    assert _cvode.available()  # the test extras install scikit-sundae


def _normalised(a, b, rtol, atol):
    """Largest ``|a - b|`` per signal, in tolerance units of ``b``."""
    return {k: float(np.max(np.abs(np.asarray(a[k]) - np.asarray(b[k])))
                     / (atol + rtol * np.max(np.abs(np.asarray(b[k]))))) for k in b}


def _outputs(resp):
    return {k: np.asarray(resp.outputs[k]) for k in SIGNALS}


# ------------------------------------------------- agreement with the old path
@pytest.mark.parametrize("case, t_final", [
    (1, 3.0), (2, 5.0), pytest.param(3, 7.0, marks=pytest.mark.slow)])
def test_the_default_driver_agrees_with_input_output_response(case, t_final):
    # Each driver at (rtol, atol) against itself at 100 times tighter
    # tolerances gives its own error; the two drivers at (rtol, atol) must
    # differ by no more than FACTOR times the sum of those, plus SLACK units.
    rtol, atol, n = 1e-9, 1e-11, int(100 * t_final) + 1
    loop = paper.closed_loop_case(case)
    runs = {}
    for driver in ("cvode", "input_output_response"):
        for tight in (1.0, 1e-2):
            resp = simulate(loop, t_final, n_points=n, rtol=rtol * tight,
                            atol=atol * tight, driver=driver)
            assert resp.solver_stats["driver"] == driver
            runs[driver, tight] = _outputs(resp)
    own_cvode = _normalised(runs["cvode", 1.0], runs["cvode", 1e-2], rtol, atol)
    own_lsoda = _normalised(runs["input_output_response", 1.0],
                            runs["input_output_response", 1e-2], rtol, atol)
    between = _normalised(runs["cvode", 1.0], runs["input_output_response", 1.0],
                          rtol, atol)
    for k in SIGNALS:
        bound = FACTOR * (own_cvode[k] + own_lsoda[k]) + SLACK
        assert between[k] <= bound, (k, between, own_cvode, own_lsoda)


def test_at_the_default_tolerances_the_paper_metrics_agree():
    # what a user of run_case sees: the error floor of NOTES item 4 (the
    # docs' Theory page), the same on both drivers to a few percent
    from hysteresis_ftc.studies.metrics import paper_metrics

    for case in (1, 2, 3):
        loop = paper.closed_loop_case(case)
        new = paper_metrics(simulate(loop, 10.0, n_points=2001))
        old = paper_metrics(simulate(loop, 10.0, n_points=2001,
                                     driver="input_output_response"))
        assert new["max_abs_e_last_1s"] == pytest.approx(old["max_abs_e_last_1s"],
                                                         rel=0.05)
        assert new["rms_e"] == pytest.approx(old["rms_e"], rel=0.01)


@pytest.mark.parametrize("rho, c", [(3, 5.0), pytest.param(4, 1.0, marks=pytest.mark.slow)])
def test_the_chains_of_relative_degree_3_and_4_are_as_accurate_as_a_fused_rhs(rho, c):
    # The benchmark's rho = 3 loop and its rho = 4 scaling loop against the
    # one-function right-hand side printed from the design's program and the
    # paper's equations (no blocks, no generated code of the package, no
    # driver of the package) at rtol 1e-11. The hysteresis states of these
    # stiff chains amplify errors erratically: one run's error is a draw
    # (measured at rho = 4 on CVODE, from rtol 1e-6 to 1e-9: the package
    # 1.3e-5 to 0.30 of their range, the fused function 1.3e-5 to 0.58, each
    # not monotone in rtol). So each path is judged by its median error over
    # seven tolerances against the fused function's on the same solver (the
    # benchmark's (a) against (v), (i) against (d)), and must converge: at
    # rtol 1e-9 within 1e-3 of the range.
    bench = _benchmarks.load("bench_simulation")
    spec = bench.chain_spec(rho, 2, c=c)
    t_final, n = 3.0, 301  # across the failure at 2 s
    grid = np.linspace(0.0, t_final, n)
    loop = bench.build_loop(spec)
    x0 = hf.initial_state(loop)
    one = bench.one_function_for(spec).jit()
    segs = bench.segments_for(spec["failures"], t_final)
    _, X_ref, _ = one.simulate(x0, t_final, grid, segs, "numba", rtol=1e-11, atol=1e-13)
    span = np.max(np.abs(X_ref), axis=1, keepdims=True) + 1e-8

    def err(X):
        return float(np.max(np.abs(np.asarray(X) - X_ref) / span))

    errors = {k: [] for k in ("cvode", "input_output_response", "cvode fused",
                              "numba fused")}
    for rtol in np.logspace(-6, -9, 7):
        atol = 1e-2 * rtol
        for driver in ("cvode", "input_output_response"):
            resp = simulate(loop, t_final, n_points=n, driver=driver, rtol=rtol,
                            atol=atol, max_steps=10**6)
            errors[driver].append(err(resp.states))
        for kind in ("cvode", "numba"):
            errors[kind + " fused"].append(err(one.simulate(x0, t_final, grid, segs, kind,
                                                            rtol=rtol, atol=atol)[1]))
    median = {k: float(np.median(v)) for k, v in errors.items()}
    assert median["cvode"] <= 2 * FACTOR * median["cvode fused"] + 1e-6, errors
    assert (median["input_output_response"] <= 2 * FACTOR * median["numba fused"] + 1e-6), \
        errors
    assert errors["cvode"][-1] < 1e-3 and errors["input_output_response"][-1] < 1e-3, errors


# --------------------------------------------------------- fast and stepwise
def test_the_fast_and_the_stepwise_modes_make_the_same_steps(monkeypatch):
    # The stepwise mode decides what stopped a failing run; that is only
    # sound if it retraces the fast mode's steps: the same trajectory to
    # round-off, across both failure instants of Case 3.
    loop = paper.closed_loop_case(3)
    fast = simulate(loop, 7.0, n_points=701)
    monkeypatch.setattr(_cvode.CvodeDriver, "_fast", lambda self, *args: None)
    stepwise = simulate(loop, 7.0, n_points=701)
    X, Y = np.asarray(fast.states), np.asarray(stepwise.states)
    span = np.max(np.abs(X), axis=1, keepdims=True)
    assert np.max(np.abs(X - Y) / span) < 1e-9
    assert fast.solver_stats["steps"] == stepwise.solver_stats["steps"]


def _loop():
    x1, x2 = sp.symbols("x1 x2")
    model = StrictFeedbackModel(x=[x1, x2], phi=[x1**2, 0], beta=[1, 1 + x1**2],
                                b_sign=[1, 1])
    return closed_loop(model, a=[0.5], c=[5, 5], Gamma=1.0, Gamma_k=1.0)


def test_max_steps_stops_cvode_with_the_response_so_far():
    needed = simulate(_loop(), 10.0).solver_stats["steps"]  # step attempts
    half = needed // 2
    with pytest.raises(SimulationError, match=rf"\(CVODE\): more than max_steps = {half} "
                                              r"solver steps") as info:
        simulate(_loop(), 10.0, max_steps=half)
    exc = info.value
    assert exc.reason == "max_steps"
    assert 0.0 < exc.t_reached < 10.0
    assert exc.response.time.size > 1 and exc.response.time[-1] <= exc.t_reached
    assert not exc.response.success


def test_a_guard_at_the_initial_state_and_at_every_step_on_cvode():
    # beta = x1 crosses zero: the fast mode sees the change of sign at an
    # output time, and the stepwise mode finds the step (as LSODA's path does)
    x1 = sp.Symbol("x1")
    with pytest.warns(UserWarning, match="can vanish"):
        model = StrictFeedbackModel(x=[x1], phi=[x1], beta=[x1], b_sign=[1])
    loop = closed_loop(model, a=[0.5], c=[2.0], Gamma=1.0, Gamma_k=1.0, x0=[0.3])
    results = {}
    for driver in ("cvode", "input_output_response"):
        with pytest.raises(SimulationError, match=r"beta\[0\] = x1 changed sign") as info:
            simulate(loop, 5.0, driver=driver)
        results[driver] = info.value
        assert info.value.reason == "guard"
        assert np.all(np.asarray(info.value.response.outputs["x[0]"])[:-1] > 0)
    # the same instant, to the solvers' accuracy
    assert results["cvode"].t_reached == pytest.approx(
        results["input_output_response"].t_reached, abs=1e-2)


def test_a_python_right_hand_side_that_raises_on_cvode():
    # a foreign block runs on the "python" back end; CVODE can still drive
    # it (stepwise), and the exception is a SimulationError naming the block
    root = ct.nlsys(lambda t, x, u, p: [-math.sqrt(x[0])], lambda t, x, u, p: [x[0]],
                    states=["x"], outputs=["x"], inputs=0, name="root")
    loop = ct.interconnect([root], inplist=[], outlist=["root.x"], outputs=["x"],
                           name="root_loop")
    with pytest.raises(SimulationError, match=r"\(CVODE\): the right-hand side raised "
                                              r"ValueError: math domain error in block "
                                              r"'root', computing d/dt x$") as info:
        simulate(loop, 4.0, initial=[1.0], driver="cvode")
    exc = info.value
    assert (exc.reason, exc.block) == ("exception", "root")
    assert isinstance(exc.__cause__, ValueError)
    assert 1.0 < exc.t_reached < 2.0
    x = np.asarray(exc.response.outputs["x"])
    np.testing.assert_allclose(x, (1 - exc.response.time / 2) ** 2, rtol=1e-4, atol=1e-6)


def test_cvode_prints_nothing_when_it_fails(capsys):
    # SUNDIALS reports its failures by printing them; the SimulationError says it
    x1 = sp.Symbol("x1")
    model = StrictFeedbackModel(x=[x1], phi=[sp.sqrt(x1)], beta=[1], b_sign=[1])
    loop = closed_loop(model, a=[0.5], c=[2.0], Gamma=1.0, Gamma_k=1.0, x0=[0.3])
    with pytest.raises(SimulationError, match="non-finite"):
        simulate(loop, 3.0)
    assert capsys.readouterr().out == ""


# ----------------------------------------------------------- the driver option
def test_the_driver_is_chosen_as_documented():
    loop = paper.closed_loop_case(1)
    assert simulate(loop, 0.1).solver_stats["driver"] == "cvode"
    assert simulate(loop, 0.1).solver_stats["method"] == "CVODE"
    resp = simulate(loop, 0.1, method="RK45")  # a solve_ivp method: its driver
    assert resp.solver_stats == dict(driver="input_output_response", method="RK45",
                                     steps=resp.solver_stats["steps"], nfev=None, njev=None)
    assert simulate(loop, 0.1, backend="python").solver_stats["driver"] == \
        "input_output_response"
    assert simulate(loop, 0.1, backend="python", driver="cvode").solver_stats["driver"] \
        == "cvode"
    stats = simulate(loop, 1.0).solver_stats
    assert stats["nfev"] > stats["steps"] > 10 and stats["njev"] >= 1


def test_without_scikit_sundae_auto_is_input_output_response(monkeypatch):
    monkeypatch.setattr(_cvode, "available", lambda: False)
    loop = paper.closed_loop_case(1)
    assert simulate(loop, 0.1).solver_stats["driver"] == "input_output_response"
    with pytest.raises(ImportError, match=r"'driver' parameter of simulate is 'cvode', "
                                          r"but scikit-sundae cannot be imported"):
        simulate(loop, 0.1, driver="cvode")


@pytest.mark.parametrize("kwargs, match", [
    (dict(driver="sundials"), r"The 'driver' parameter of simulate must be one of "
                              r"\['auto', 'cvode', 'rk4', 'input_output_response'\]"),
    (dict(driver="cvode", method="BDF"), r"The 'method' parameter of simulate must be "
                                         r"None with driver='cvode'"),
    (dict(driver="cvode", compiled=False), r"The 'compiled' parameter of simulate must "
                                           r"be True with driver='cvode'"),
])
def test_bad_driver_options_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate(paper.closed_loop_case(1), 0.1, **kwargs)
