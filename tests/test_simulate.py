"""``simulate``: segments across failure instants, the output grid, the
guards that turn a failed integration into ``SimulationError``, and the
rejection of bad arguments."""

import functools
import json
import subprocess
import sys

import _plants
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

from hysteresis_ftc import SimulationError, StrictFeedbackModel, gains, simulate
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.systems import closed_loop

# Failure instants on the default grid of _response (spacing 1/64 s, exact
# in binary): actuator 2 stuck at 0.5 from 0.75 s, actuator 1 at 40 % from
# 1.125 s.
T_STUCK, U_STUCK = 0.75, 0.5
T_LOSS, RHO_LOSS = 1.125, 0.4


@functools.cache
def _loop():
    p = _plants.get("rho1_zero_dynamics")
    return closed_loop(
        p.model, **p.truth(), x0=list(p.x0), xi0=list(p.xi0),
        reference=sp.sin(p.model.t) / 2, c=[3.0], gain=gains.constant(5.0),
        Gamma=2.0, Gamma_k=2.0,
        failures=[PartialLoss(at=T_LOSS, rho=RHO_LOSS), Stuck(at=T_STUCK, value=U_STUCK)])


@functools.cache
def _response(t_final=1.5, n_points=97):
    return simulate(_loop(), t_final, n_points=n_points, rtol=1e-8, atol=1e-10)


def test_output_at_a_failure_instant_is_the_post_failure_value():
    resp = _response()
    t = resp.time
    u1, u2 = (np.asarray(resp.outputs[k]) for k in ("u[0]", "u[1]"))
    v1, v2 = (np.asarray(resp.outputs[k]) for k in ("v[0]", "v[1]"))
    k_stuck = int(np.flatnonzero(t == T_STUCK)[0])
    k_loss = int(np.flatnonzero(t == T_LOSS)[0])
    # Stuck: u2 = v2 before, exactly the stuck value from the instant on.
    np.testing.assert_array_equal(u2[:k_stuck], v2[:k_stuck])
    assert abs(v2[k_stuck - 1] - U_STUCK) > 1e-3  # a real jump
    np.testing.assert_array_equal(u2[k_stuck:], U_STUCK)
    # Partial loss: u1 = v1 before, 0.4 v1 from the instant on.
    np.testing.assert_array_equal(u1[:k_loss], v1[:k_loss])
    np.testing.assert_allclose(u1[k_loss:], RHO_LOSS * v1[k_loss:], rtol=1e-15)


def test_state_is_continuous_across_failure_instants():
    resp = _response()
    X = np.asarray(resp.states)
    # The state at the failure instant is where the segment before it
    # ended: a run that stops at the instant ends in the same state.
    for t_f in (T_STUCK, T_LOSS):
        k = int(np.flatnonzero(resp.time == t_f)[0])
        before = simulate(_loop(), t_f, n_points=k + 1, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(before.time, resp.time[:k + 1], rtol=0, atol=1e-12)
        X_end = np.asarray(before.states)[:, -1]
        # Two runs at rtol 1e-8 agree to a few hundred tolerance units.
        np.testing.assert_allclose(X[:, k], X_end, rtol=1e-5, atol=1e-7)
        # No jump: the step across the instant is like its neighbours'.
        steps = np.abs(np.diff(X[:, k - 3:k + 4], axis=1))
        across = steps[:, 2]  # from t_f - dt to t_f
        assert np.all(across <= 3.0 * np.max(np.delete(steps, 2, axis=1), axis=1) + 1e-9)


@pytest.mark.parametrize("t_final, n_points", [(1.5, 97), (1.3, 7), (0.5, 2)])
def test_output_grid_is_the_requested_one(t_final, n_points):
    # Failure instants are not added to the grid, whether they fall on it
    # (the first case), between its points (the second) or beyond it.
    resp = _response(t_final, n_points)
    grid = np.linspace(0.0, t_final, n_points)
    np.testing.assert_array_equal(resp.time, grid)
    assert np.asarray(resp.outputs["y"]).shape == (n_points,)
    assert np.asarray(resp.states).shape == (_loop().nstates, n_points)


_LITERAL_CHILD = """
import json, time
from hysteresis_ftc import SimulationError
from hysteresis_ftc.studies.paper import run_case
start = time.perf_counter()
try:
    run_case(1, gain="literal")
    out = dict(kind="finished")
except SimulationError as exc:
    out = dict(kind="SimulationError", message=str(exc), t_reached=exc.t_reached,
               solver_message=exc.solver_message,
               response_end=float(exc.response.time[-1]),
               response_success=bool(exc.response.success))
except Exception as exc:
    out = dict(kind=type(exc).__name__, message=str(exc))
out["wall"] = time.perf_counter() - start
print(json.dumps(out))
"""


@pytest.mark.slow
def test_literal_gain_ends_in_simulation_error_within_a_minute():
    # Theory, item 3: exp(exp(2.5 atan t)) reaches 3e8 near t = 2.5 s; the
    # run must stop with SimulationError, not hang. It runs in a child
    # process killed after HARD_LIMIT s, so that a hang costs the suite a
    # bounded time; the wall time of run_case itself must be under 60 s
    # (a guard, not a benchmark).
    hard_limit = 75.0
    try:
        child = subprocess.run([sys.executable, "-c", _LITERAL_CHILD],
                               capture_output=True, text=True, timeout=hard_limit)
    except subprocess.TimeoutExpired:
        child = None  # killed by subprocess.run
    if child is None:
        pytest.fail(f"run_case(1, gain='literal') did not end within {hard_limit:g} s")
    assert child.returncode == 0, child.stderr[-2000:]
    out = json.loads(child.stdout.strip().splitlines()[-1])
    assert out["kind"] == "SimulationError", out
    assert out["wall"] < 60.0, out
    # Where it stops depends on the method and on max_steps: the gain passes
    # 1e5 at t = 1.5 s and LSODA's steps shrink below 1e-5 s from t ~ 1.2 s
    # (with the default max_steps = 50 000 it stops near t = 1.3 s; Radau was
    # seen giving up between 2 and 3 s).
    assert 1.0 <= out["t_reached"] <= 3.5, out
    assert out["solver_message"] and out["solver_message"] in out["message"], out
    assert not out["response_success"] and out["response_end"] <= out["t_reached"], out


def _escaping_loop():
    # x' = x^3 + u with a controller whose gain is far too small: the
    # initial k_hat_1 = 0.01 and negligible adaptation (Gamma = Gamma_k =
    # 1e-20; the estimates move by ~1e-20 x^2) leave u = -0.03 x + zeta,
    # |zeta| <= 1, which cannot stop x^3 from x(0) = 2: a finite escape.
    x = sp.Symbol("x")
    model = StrictFeedbackModel(x=[x], phi=[x**3], beta=[1], b_sign=[1], name="escape")
    return closed_loop(model, a=[1.0], x0=[2.0], reference=0, c=[1.0],
                       gain=gains.constant(1.0), Gamma=1e-20, Gamma_k=1e-20,
                       a_hat0=[0.0], k_hat0=[0.01, 0.0])


def test_state_bound_turns_a_finite_escape_into_simulation_error():
    bound, n_points, t_final = 1e4, 1001, 1.0
    with pytest.raises(SimulationError, match="state_bound") as info:
        simulate(_escaping_loop(), t_final, n_points=n_points, state_bound=bound)
    exc = info.value
    assert "state_bound" in exc.solver_message
    # x' = x^3 - 0.03 x + zeta with |zeta| <= 1 reaches the bound between
    # these two times (t_reached is the last output time before it).
    early = quad(lambda s: 1.0 / (s**3 - 0.03 * s + 1.0), 2.0, bound)[0]
    late = quad(lambda s: 1.0 / (s**3 - 0.03 * s - 1.0), 2.0, bound)[0]
    dt = t_final / (n_points - 1)
    assert early - dt <= exc.t_reached <= late, (early, exc.t_reached, late)
    x = np.asarray(exc.response.outputs["x[0]"])
    assert np.all(np.diff(x) > 0) and x[-1] > 10.0
    k_hat1 = np.asarray(exc.response.outputs["k_hat[0]"])
    np.testing.assert_allclose(k_hat1, 0.01, rtol=1e-9)  # no rescue by adaptation


@pytest.mark.parametrize("backend", ["python", "auto"])
def test_timeout_turns_a_long_run_into_simulation_error(backend):
    # A limit far below the cost of one step of the horizon: it must stop
    # the run whatever the machine's speed (the compiled loop covers 100 s of
    # this loop in a fraction of a second).
    with pytest.raises(SimulationError, match="time limit") as info:
        simulate(_loop(), 1000.0, n_points=11, timeout=1e-6, backend=backend)
    assert 0.0 <= info.value.t_reached < 1000.0
    assert info.value.response is not None


@pytest.mark.parametrize("kwargs, match", [
    (dict(t_final=-1.0), r"'t_final' parameter of simulate"),
    (dict(t_final=0.0), r"'t_final' parameter of simulate"),
    (dict(t_final=float("nan")), r"'t_final' parameter of simulate"),
    (dict(n_points=1), r"'n_points' parameter of simulate"),
    (dict(method="Euler"), r"'method' parameter of simulate"),
    (dict(rtol=0.0), r"'rtol' parameter of simulate"),
    (dict(state_bound=-1.0), r"'state_bound' parameter of simulate"),
    (dict(initial=[0.0, 1.0]), r"'initial' parameter of simulate"),
    (dict(initial=[np.nan] * 9), r"'initial' parameter of simulate"),
])
def test_bad_arguments_are_rejected(kwargs, match):
    args = dict(t_final=1.0)
    args.update(kwargs)
    t_final = args.pop("t_final")
    with pytest.raises(ValueError, match=match):
        simulate(_loop(), t_final, **args)


@pytest.mark.parametrize("kwargs, match", [
    (dict(n_points="10"), r"'n_points' parameter of simulate"),
    (dict(t_final="1"), r"'t_final' parameter of simulate"),
])
def test_bad_argument_types_are_rejected(kwargs, match):
    args = dict(t_final=1.0)
    args.update(kwargs)
    t_final = args.pop("t_final")
    with pytest.raises(TypeError, match=match):
        simulate(_loop(), t_final, **args)


def test_system_with_inputs_needs_their_signals():
    from hysteresis_ftc.blocks import bouc_wen_actuator
    with pytest.raises(ValueError, match=r"'inputs' parameter of simulate must be the "
                       r"signals of the inputs \['uc', 'uc_dot'\] of actuator"):
        simulate(bouc_wen_actuator(), 1.0)
