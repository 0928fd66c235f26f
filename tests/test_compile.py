"""The compiled loop: same system, one ordered pass, exact Jacobian."""

import control as ct
import numpy as np
import pytest

import hysteresis_ftc as hf
from hysteresis_ftc import AlgebraicLoopError, compile_loop
from hysteresis_ftc.systems import paper


@pytest.fixture(scope="module")
def case3():
    loop = paper.closed_loop_case(3)
    return loop, compile_loop(loop)


def _random_states(loop, n, seed):
    rng = np.random.default_rng(seed)
    x0 = hf.initial_state(loop)
    return [x0 + rng.normal(scale=0.3, size=x0.size) for _ in range(n)]


def test_same_signals_as_the_interconnection(case3):
    loop, fast = case3
    assert fast.state_labels == loop.state_labels
    assert fast.output_labels == loop.output_labels
    assert fast.ninputs == loop.ninputs == 0


@pytest.mark.parametrize("t", [0.0, 2.9, 3.0, 4.5, 6.0, 8.0])
def test_rhs_and_outputs_equal_the_fixed_point_sweep(case3, t):
    # python-control's own evaluation of the same blocks is the reference;
    # the order of floating-point operations is the same, so they agree to
    # the last bit (1e-12 relative leaves room for a reordered sum).
    loop, fast = case3
    for x in _random_states(loop, 5, seed=int(10 * t)):
        ref = loop._rhs(t, x, np.zeros(0))
        np.testing.assert_allclose(fast._rhs(t, x, np.zeros(0)), ref,
                                   rtol=1e-12, atol=1e-12 * np.abs(ref).max())
        ref = loop._out(t, x, np.zeros(0))
        np.testing.assert_allclose(fast._out(t, x, np.zeros(0)), ref,
                                   rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_trajectories_equal_the_uncompiled_interconnection():
    # Issue 4: the compiled loop's trajectories equal the uncompiled
    # interconnection's to 1e-10 (same solver, no Jacobian on either side).
    # The "python" back end performs the same floating-point operations; the
    # numba back end rounds differently, which this loop amplifies
    # (test_codegen compares it by accuracy instead).
    loop = paper.closed_loop_case(2)
    slow = hf.simulate(loop, 3.5, n_points=351, compiled=False)
    fast = hf.simulate(loop, 3.5, n_points=351, jacobian=False, backend="python")
    np.testing.assert_allclose(fast.states, slow.states, rtol=0, atol=1e-10)
    np.testing.assert_allclose(fast.outputs, slow.outputs, rtol=1e-10,
                               atol=1e-10 * np.abs(slow.outputs).max())


@pytest.mark.parametrize("t", [0.5, 3.5, 7.0])
def test_jacobian_matches_central_differences(case3, t):
    loop, fast = case3
    plan = fast.compiled
    for x in _random_states(loop, 3, seed=int(t * 7)):
        J = plan.jacobian(t, x)
        h = 1e-6 * (1.0 + np.abs(x))
        cols = [(plan.rhs(t, x + h[k] * e) - plan.rhs(t, x - h[k] * e)) / (2 * h[k])
                for k, e in enumerate(np.eye(x.size))]
        fd = np.column_stack(cols)
        scale = 1e-5 * (1.0 + np.abs(fd).max(axis=1, keepdims=True))
        assert np.all(np.abs(J - fd) <= scale), np.max(np.abs(J - fd) / scale)


def test_vectorised_outputs_equal_pointwise(case3):
    loop, fast = case3
    plan = fast.compiled
    t = np.linspace(0.0, 10.0, 41)
    X = np.column_stack(_random_states(loop, t.size, seed=3))
    vec = plan.outputs_vectorized(t, X)
    point = np.column_stack([plan.outputs(tk, X[:, k]) for k, tk in enumerate(t)])
    np.testing.assert_allclose(vec, point, rtol=1e-12, atol=1e-12)


def test_foreign_block_without_kernel_is_evaluated_through_python_control():
    # A user's own block (here an output disturbance filter on y) has no
    # kernel: the compiled loop calls its python-control functions.
    sys_a = ct.nlsys(lambda t, x, u, p: -x + u, lambda t, x, u, p: 2 * x,
                     inputs=["u"], outputs=["y"], states=["x"], name="a")
    sys_b = ct.nlsys(lambda t, x, u, p: -3 * x + u[0], lambda t, x, u, p: -x,
                     inputs=["r"], outputs=["w"], states=["x"], name="b")
    loop = ct.interconnect([sys_a, sys_b], connections=[["a.u", "b.w"], ["b.r", "a.y"]],
                           inplist=[], outlist=["a.y", "b.w"], outputs=["y", "w"])
    fast = compile_loop(loop)
    x = np.array([0.7, -0.2])
    np.testing.assert_array_equal(fast._rhs(0.0, x, np.zeros(0)),
                                  loop._rhs(0.0, x, np.zeros(0)))
    assert fast.compiled.jacobian is None


def test_algebraic_loop_is_rejected_naming_the_blocks():
    static_a = ct.nlsys(None, lambda t, x, u, p: u + 1.0, inputs=["u"], outputs=["y"],
                        name="first")
    static_b = ct.nlsys(None, lambda t, x, u, p: 0.5 * u, inputs=["u"], outputs=["y"],
                        name="second")
    loop = ct.interconnect([static_a, static_b],
                           connections=[["first.u", "second.y"], ["second.u", "first.y"]],
                           inplist=[], outlist=["first.y"], outputs=["y"])
    with pytest.raises(AlgebraicLoopError, match=r"\['first', 'second'\]"):
        compile_loop(loop)


def test_bad_loop_is_rejected():
    with pytest.raises(TypeError, match="'loop' parameter of compile_loop"):
        compile_loop(hf.blocks.bouc_wen_actuator())
