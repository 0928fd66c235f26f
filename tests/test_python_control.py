"""The blocks under python-control alone: its simulator, ``params``, ``interconnect``,
``linearize``, ``find_eqpt``, and describing functions of every hysteresis model.

Every reference here is written independently of the package: the closed forms
of the Bouc-Wen (``L = 1``, ``chi2 = 0``) and backlash-like laws on each
monotone piece of ``A sin t``, the play operator applied to the sampled input,
python-control's own backlash describing function, and an FFT of a simulated
steady cycle.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.errors import ParameterError

t = sp.Symbol("t")
A = 2.5
PI = dict(p0=0.4, thresholds=[0.0, 0.5, 1.2], weights=[0.3, 0.2, 0.1])
BACKLASH = dict(alpha=1.5, c=2.0, B1=0.8)


def make(model, name="actuator1", **kw):
    if model == "bouc_wen":
        return blocks.bouc_wen_actuator(name=name, **{"chi1": 1.5, **kw})
    if model == "backlash_like":
        return blocks.backlash_like_actuator(name=name, **{**BACKLASH, **kw})
    return blocks.prandtl_ishlinskii_actuator(name=name, **{**PI, **kw})


MODELS = ["bouc_wen", "backlash_like", "prandtl_ishlinskii"]


# ---------------------------------------------------------------------------
# Independent references on u = A sin t from u = 0 (monotone pieces end at the
# extrema t = pi/2 + k pi).
# ---------------------------------------------------------------------------

def _pieces(T):
    """For each time: the direction of the input and its value at the piece's start."""
    k = np.floor((T + np.pi / 2) / np.pi)  # piece index: 0 rising from 0, 1 falling, ...
    s = np.where(k % 2 == 0, 1.0, -1.0)
    start = np.where(k == 0, 0.0, -s * A)  # the extremum the piece starts from
    return k.astype(int), s, start


def bouc_wen_exact(T, mu1, mu2, chi1):
    """``dzeta/du = 1 - chi1 s zeta`` on a piece of direction ``s`` (``L = 1``, ``chi2 = 0``)."""
    k, s, start = _pieces(T)
    u = A * np.sin(T)
    z_start = {0: 0.0}
    for j in range(1, k.max() + 1):  # zeta at the start of piece j
        sj, u0 = (1.0 if (j - 1) % 2 == 0 else -1.0), (0.0 if j == 1 else (A if j % 2 == 0 else -A))
        u1 = sj * A
        z0 = z_start[j - 1]
        z_start[j] = sj / chi1 + (z0 - sj / chi1) * math.exp(-chi1 * abs(u1 - u0))
    z0 = np.array([z_start[j] for j in k])
    zeta = s / chi1 + (z0 - s / chi1) * np.exp(-chi1 * np.abs(u - start))
    return mu1 * u + mu2 * zeta


def backlash_exact(T, alpha, c, B1):
    """``e = c u - v``: ``de/du = (c - B1) - alpha s e`` on a piece of direction ``s``."""
    k, s, start = _pieces(T)
    u = A * np.sin(T)
    e_start = {0: 0.0}
    for j in range(1, k.max() + 1):
        sj, u0 = (1.0 if (j - 1) % 2 == 0 else -1.0), (0.0 if j == 1 else (A if j % 2 == 0 else -A))
        e0, target = e_start[j - 1], sj * (c - B1) / alpha
        e_start[j] = target + (e0 - target) * math.exp(-alpha * abs(sj * A - u0))
    e0 = np.array([e_start[j] for j in k])
    target = s * (c - B1) / alpha
    return c * u - (target + (e0 - target) * np.exp(-alpha * np.abs(u - start)))


def plays_exact(u, p0, thresholds, weights):
    """The Prandtl-Ishlinskii operator applied to the samples ``u`` (from memories 0)."""
    w = np.zeros(len(thresholds))
    out = np.empty(u.size)
    for i, x in enumerate(u):
        w = np.clip(w, x - np.asarray(thresholds), x + np.asarray(thresholds))
        out[i] = p0 * x + np.dot(weights, w)
    return out


def exact(model, T, **kw):
    if model == "bouc_wen":
        p = {"mu1": 1.0, "mu2": 1.0, "chi1": 1.5, **kw}
        return bouc_wen_exact(T, p["mu1"], p["mu2"], p["chi1"])
    if model == "backlash_like":
        return backlash_exact(T, **{**BACKLASH, **kw})
    return plays_exact(A * np.sin(T), **{**PI, **kw})


# the grid holds the extrema (4 pi / 800 * 100 = pi / 2), where the plays reverse
T = np.linspace(0.0, 4.0 * np.pi, 801)
U = np.vstack([A * np.sin(T), A * np.cos(T)])
# rtol 1e-6: the rate form of the plays is discontinuous where a memory meets an edge
# of its band, and tighter tolerances cost the solver many short steps there
IVP = dict(solve_ivp_kwargs=dict(rtol=1e-6, atol=1e-8, max_step=0.05))


def test_the_references_are_what_they_claim():
    # the closed forms against a plain integration of the laws along the input
    from scipy.integrate import solve_ivp

    def bw(tt, z):
        ud = A * math.cos(tt)
        return [ud - 1.5 * abs(ud) * z[0]]

    def bl(tt, v):
        u, ud = A * math.sin(tt), A * math.cos(tt)
        return [BACKLASH["alpha"] * abs(ud) * (BACKLASH["c"] * u - v[0]) + BACKLASH["B1"] * ud]

    for rhs, ref in ((bw, lambda z: A * np.sin(T) + z), (bl, lambda v: v)):
        sol = solve_ivp(rhs, (0, T[-1]), [0.0], t_eval=T, rtol=1e-11, atol=1e-12,
                        max_step=0.01)
        model = "bouc_wen" if rhs is bw else "backlash_like"
        np.testing.assert_allclose(ref(sol.y[0]), exact(model, T), atol=1e-8)


@pytest.mark.parametrize("model", MODELS)
def test_each_model_follows_its_operator_under_input_output_response(model):
    act = make(model)
    r = ct.input_output_response(act, T, U, **IVP)
    ref = exact(model, T)
    err = np.max(np.abs(r.outputs - ref)) / np.ptp(ref)
    print(f"{model}: {float(err):.2e} of the range")
    assert err < 1e-3, err


def test_simulate_keeps_the_plays_exact():
    act = make("prandtl_ishlinskii")
    r = hf.simulate(act, T[-1], inputs={"uc": A * sp.sin(t), "uc_dot": A * sp.cos(t)},
                    n_points=T.size, max_step=0.5)
    ref = exact("prandtl_ishlinskii", T)
    assert np.max(np.abs(r.outputs["v"] - ref)) / np.ptp(ref) < 1e-12


def test_the_memories_under_input_output_response_are_the_plays():
    act = make("prandtl_ishlinskii")
    r = ct.input_output_response(act, T, U, **IVP)
    w = np.zeros(3)
    for k, x in enumerate(U[0]):
        w = np.clip(w, x - np.asarray(PI["thresholds"]), x + np.asarray(PI["thresholds"]))
        if k % 50 == 0:
            np.testing.assert_allclose(r.states[:, k], w, atol=5e-4)  # 2e-4 of A


def test_memories_outside_their_bands_are_refused_under_python_control():
    """The rate form follows the play only from a memory within its band: a
    state outside it would give a wrong answer without a word, so it is refused."""
    act = blocks.prandtl_ishlinskii_actuator(name="actuator1", p0=1.0,
                                             thresholds=[0.0, 1.0, 2.0],
                                             weights=[0.5, 0.3, 0.2])
    T = np.linspace(0.0, 2.0, 201)
    U = [2.5 * np.sin(T), 2.5 * np.cos(T)]
    with pytest.raises(ParameterError, match=r"'X0' parameter of the block 'actuator1'.*"
                       r"\[0\.0, 1\.0, 0\.0\]"):
        ct.input_output_response(act, T, U, X0=[0.0, 1.5, 0.0])
    # on the edge of a band, and inside, the start is the play's own
    edge = ct.input_output_response(act, T, U, X0=[0.0, 1.0, -2.0], **IVP)
    assert np.all(np.abs(edge.states[1] - U[0]) <= 1.0 + 1e-3)
    # inside a loop too: python-control hands each block its first state
    source = ct.nlsys(None, lambda t, x, u, params: [2.5 * np.sin(t), 2.5 * np.cos(t)],
                      inputs=[], outputs=["uc", "uc_dot"], name="source")
    loop = ct.interconnect([source, act], inplist=[], outlist=["actuator1.v"])
    with pytest.raises(ParameterError, match="'X0' parameter of the block 'actuator1'"):
        ct.input_output_response(loop, T, X0=[3.0, 0.0, 0.0])


@pytest.mark.slow
def test_the_paper_loop_with_plays_is_the_same_under_both_simulators():
    # the paper's loop with two Prandtl-Ishlinskii actuators: python-control's own
    # simulator (the plays' rate form) against simulate (memories projected at the
    # reversals); they differed by 0.26 in u1 over 3 s before the rate form
    from hysteresis_ftc.systems import paper

    plays = [blocks.prandtl_ishlinskii_actuator(name=f"actuator{j}", p0=0.5,
                                                thresholds=[0.5, 1.5, 2.5, 3.5],
                                                weights=[0.125] * 4) for j in (1, 2)]
    loop = paper.closed_loop_case(1, actuators=plays)
    exact = hf.simulate(loop, 1.5, n_points=151, rtol=1e-9, atol=1e-11)
    own = ct.input_output_response(loop, exact.time, 0, hf.initial_state(loop),
                                   solve_ivp_kwargs=dict(rtol=1e-6, atol=1e-8))
    for name in ("u[0]", "u[1]"):
        row = list(loop.output_labels).index(name)
        assert (np.max(np.abs(own.outputs[row] - exact.outputs[name]))
                < 1e-4 * np.ptp(exact.outputs[name])), name


# ---------------------------------------------------------------------------
# params
# ---------------------------------------------------------------------------

CHANGES = {"bouc_wen": {"mu1": 2.0, "chi1": 0.7}, "backlash_like": {"alpha": 0.6},
           "prandtl_ishlinskii": {"weights": [0.1, 0.4, 0.3]}}


@pytest.mark.parametrize("model", MODELS)
def test_every_block_reports_its_parameters_under_its_name(model):
    act = make(model)
    assert act.params and all(k.startswith("actuator1.") for k in act.params)
    for k in CHANGES[model]:
        assert f"actuator1.{k}" in act.params


@pytest.mark.parametrize("model", MODELS)
def test_params_change_the_trajectory_as_rebuilding_the_block_does(model):
    changes = CHANGES[model]
    act = make(model)
    given = ct.input_output_response(act, T, U,
                                     params={f"actuator1.{k}": v for k, v in changes.items()},
                                     **IVP)
    rebuilt = ct.input_output_response(make(model, **changes), T, U, **IVP)
    default = ct.input_output_response(act, T, U, **IVP)
    np.testing.assert_allclose(given.outputs, rebuilt.outputs, rtol=0, atol=1e-12)
    assert np.max(np.abs(given.outputs - default.outputs)) > 0.05
    ref = exact(model, T, **changes)
    assert np.max(np.abs(given.outputs - ref)) / np.ptp(ref) < 1e-3


def test_two_actuators_keep_their_own_mu1_through_interconnect():
    a1, a2 = make("bouc_wen", "actuator1"), make("bouc_wen", "actuator2")
    pair = ct.interconnect([a1, a2], inplist=[["actuator1.uc", "actuator2.uc"],
                                              ["actuator1.uc_dot", "actuator2.uc_dot"]],
                           inputs=["uc", "uc_dot"],
                           outlist=["actuator1.v", "actuator2.v"], outputs=["v1", "v2"])
    assert pair.params["actuator1.mu1"] == pair.params["actuator2.mu1"] == 1.0
    r = ct.input_output_response(pair, T, U, params={"actuator1.mu1": 3.0}, **IVP)
    np.testing.assert_allclose(r.outputs[0], exact("bouc_wen", T, mu1=3.0), atol=1e-4)
    np.testing.assert_allclose(r.outputs[1], exact("bouc_wen", T), atol=1e-4)


def test_simulate_params_reuse_the_compiled_code(monkeypatch):
    from hysteresis_ftc.codegen import _loop

    act = make("bouc_wen")
    drive = {"uc": A * sp.sin(t), "uc_dot": A * sp.cos(t)}
    base = hf.simulate(act, T[-1], inputs=drive, n_points=T.size, backend="numba",
                       rtol=1e-10, atol=1e-12)
    calls = []
    real = _loop._codegen.generate_source
    monkeypatch.setattr(_loop._codegen, "generate_source",
                        lambda plan: calls.append(plan) or real(plan))
    soft = hf.simulate(act, T[-1], inputs=drive, n_points=T.size, backend="numba",
                       rtol=1e-10, atol=1e-12, params={"actuator1.chi1": 0.7})
    assert calls == []  # the same structure: the source and machine code are reused
    assert soft.solver_stats["driver"] and base.outputs["v"].shape == T.shape
    np.testing.assert_allclose(soft.outputs["v"], exact("bouc_wen", T, chi1=0.7), atol=1e-7)
    np.testing.assert_allclose(base.outputs["v"], exact("bouc_wen", T), atol=1e-7)


def test_simulate_params_on_a_loop_match_input_output_response():
    from hysteresis_ftc.systems import paper

    loop = paper.closed_loop_case(1)
    new = {"actuator1.chi1": 0.5, "actuator2.mu1": 1.2}
    got = hf.simulate(loop, 0.5, params=new, n_points=51, rtol=1e-9, atol=1e-11)
    X0 = hf.initial_state(loop)
    ref = ct.input_output_response(loop, got.time, 0, X0, params=new,
                                   solve_ivp_kwargs=dict(rtol=1e-9, atol=1e-11))
    y = list(loop.output_labels).index("y")
    np.testing.assert_allclose(got.outputs["y"], ref.outputs[y], atol=1e-6)
    default = hf.simulate(loop, 0.5, n_points=51, rtol=1e-9, atol=1e-11)
    assert np.max(np.abs(got.outputs["u[0]"] - default.outputs["u[0]"])) > 1e-3


def test_a_loops_controller_and_failure_params_are_those_of_the_rebuilt_loop():
    from hysteresis_ftc.failures import Stuck
    from hysteresis_ftc.systems import paper

    loop = paper.closed_loop_case(2)
    assert loop.params["controller.c"].tolist() == [60.0, 60.0]
    new = {"controller.c": [40.0, 50.0], "failure1.at": 1.0, "failure1.value": 30.0}
    given = hf.simulate(loop, 2.0, params=new, n_points=201)
    rebuilt = hf.simulate(paper.closed_loop_case(2, c=[40.0, 50.0],
                                                 failures=[Stuck(at=1.0, value=30.0), None]),
                          2.0, n_points=201)
    for name in ("y", "u[0]", "u[1]"):
        np.testing.assert_allclose(given.outputs[name], rebuilt.outputs[name], rtol=0,
                                   atol=1e-9 * np.ptp(rebuilt.outputs[name]))
    stuck = given.time > 1.0
    assert np.all(given.outputs["u[0]"][stuck] == 30.0)


# ---------------------------------------------------------------------------
# simulate(..., inputs=...)
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("form", ["array", "function", "sympy", "dict"])
def test_every_form_of_inputs_drives_the_block_alike(form):
    grid = np.linspace(0.0, 2.0 * np.pi, 2001)
    inputs = {"array": np.vstack([A * np.sin(grid), A * np.cos(grid)]),
              "function": lambda s: [A * math.sin(s), A * math.cos(s)],
              "sympy": [A * sp.sin(t), A * sp.cos(t)],
              "dict": {"uc": A * sp.sin(t), "uc_dot": lambda s: A * math.cos(s)}}[form]
    r = hf.simulate(make("backlash_like"), grid[-1], inputs=inputs, n_points=grid.size,
                    rtol=1e-9, atol=1e-11, max_step=0.01)
    # a linearly interpolated array is exact to O(h^2) = 1e-5 of the signal
    tol = 2e-5 if form == "array" else 1e-7
    ref = exact("backlash_like", grid)
    assert np.max(np.abs(r.outputs["v"] - ref)) / np.ptp(ref) < tol
    np.testing.assert_allclose(r.inputs[0], A * np.sin(grid), atol=1e-12)


# ---------------------------------------------------------------------------
# Bad input: one clear error each, naming it
# ---------------------------------------------------------------------------

def test_params_of_another_name_are_refused_with_the_key_expected():
    act = make("bouc_wen")
    with pytest.raises(ParameterError, match=r"'params' parameter of the block 'actuator1'"
                       r".*'mu1' is 'actuator1.mu1'"):
        ct.input_output_response(act, T[:5], U[:, :5], params={"mu1": 2.0})
    with pytest.raises(ParameterError, match=r"'params' parameter of simulate must be a dict "
                       r"whose keys are among .*'actuator1.mu3' names no block's parameter"):
        hf.simulate(act, 1.0, inputs=[sp.sin(t), sp.cos(t)], params={"actuator1.mu3": 1.0})


def test_params_outside_their_domain_are_refused_as_the_factory_does():
    act = make("bouc_wen")
    with pytest.raises(ParameterError, match=r"'actuator1.chi1' parameter of "
                       r"bouc_wen_actuator must be a finite float > 0.0. Got -1.0"):
        ct.input_output_response(act, T[:5], U[:, :5], params={"actuator1.chi1": -1.0})
    with pytest.raises(ParameterError, match=r"\"params\['actuator1.L'\]\" parameter of "
                       r"simulate must be a finite float >= 1.0. Got 0.5"):
        hf.simulate(act, 1.0, inputs=[sp.sin(t), sp.cos(t)], params={"actuator1.L": 0.5})


def test_params_that_change_the_signals_are_refused():
    with pytest.raises(ParameterError, match=r"keeps the states of the block 'actuator1'"):
        hf.simulate(make("prandtl_ishlinskii"), 1.0, inputs=[sp.sin(t), sp.cos(t)],
                    params={"actuator1.thresholds": [0.0, 1.0],
                            "actuator1.weights": [0.3, 0.2]})


@pytest.mark.parametrize("inputs, match", [
    (np.zeros((3, 11)), r"an array of shape \(2, 11\): one row per input"),
    (np.zeros((2, 7)), r"an array of shape \(2, 11\).*give input_times"),
    (lambda s: [0.0], r"a function of t that returns 2 values.*Got '1 values at t = 0'"),
    ([sp.sin(t)], r"a sequence of 2 signals, one per input"),
    (None, r"the signals of the inputs \['uc', 'uc_dot'\]"),
])
def test_inputs_of_the_wrong_shape_are_refused(inputs, match):
    with pytest.raises(ParameterError, match=r"'inputs' parameter of simulate must be "
                       + match):
        hf.simulate(make("bouc_wen"), 1.0, inputs=inputs, n_points=11)


# ---------------------------------------------------------------------------
# linearize and find_eqpt
# ---------------------------------------------------------------------------

def test_linearize_on_a_branch_is_the_branch_slope():
    # rising (uc_dot > 0) at zeta: d zeta'/d uc_dot = 1 - chi1 zeta, the slope of the
    # branch d zeta / d uc; and v = mu1 uc + mu2 zeta
    act = make("bouc_wen", mu1=1.3, mu2=0.7)
    for zeta, rate in ((0.2, 0.5), (-0.4, 1.0), (0.3, -0.5)):
        lin = ct.linearize(act, [zeta], [1.0, rate])
        slope = 1.0 - 1.5 * math.copysign(1.0, rate) * zeta
        np.testing.assert_allclose(lin.A, [[-1.5 * abs(rate)]], atol=1e-6)
        np.testing.assert_allclose(lin.B, [[0.0, slope]], atol=1e-6)
        np.testing.assert_allclose(lin.C, [[0.7]], atol=1e-9)
        np.testing.assert_allclose(lin.D, [[1.3, 0.0]], atol=1e-9)


def test_find_eqpt_of_a_loop_with_hysteresis_finds_one_of_its_continuum():
    # x' = -x + v, uc = r held (uc_dot = 0): every zeta is an equilibrium, x = v
    plant = ct.nlsys(lambda tt, x, u, p: -x + u, lambda tt, x, u, p: x, inputs=["v"],
                     outputs=["x"], states=["x"], name="plant")
    act = make("bouc_wen", mu1=1.3, mu2=0.7)
    loop = ct.interconnect([act, plant], inplist=["actuator1.uc", "actuator1.uc_dot"],
                           inputs=["r", "r_dot"], outlist=["plant.x"], outputs=["x"])
    # held input: the memory does not move, so the equilibria are a continuum,
    # x = mu1 r + mu2 zeta for every zeta; find_eqpt returns one of them
    for guess in ([0.0, 0.0], [0.4, 3.0]):
        xe, ue, result = ct.find_eqpt(loop, guess, [2.0, 0.0], return_result=True)
        assert result.success
        zeta = xe[0]
        np.testing.assert_allclose(xe[1], 1.3 * 2.0 + 0.7 * zeta, atol=1e-8)
        np.testing.assert_allclose(loop.dynamics(0.0, xe, ue), [0.0, 0.0], atol=1e-10)
        lin = ct.linearize(loop, xe, ue)
        np.testing.assert_allclose(lin.A, [[0.0, 0.0], [0.7, -1.0]], atol=1e-6)
        np.testing.assert_allclose(lin.B[1], [1.3, 0.0], atol=1e-6)
    # with the loop's own params
    xe, _ = ct.find_eqpt(loop, [0.0, 0.0], [2.0, 0.0], params={"actuator1.mu1": 2.0})
    np.testing.assert_allclose(xe[1], 2.0 * 2.0 + 0.7 * xe[0], atol=1e-8)


# ---------------------------------------------------------------------------
# Describing functions
# ---------------------------------------------------------------------------

AMPLITUDES = [0.3, 0.6, 1.0, 2.0, 5.0]


def test_one_play_is_pythoncontrols_backlash():
    for r in (0.25, 0.5, 1.0):
        act = blocks.prandtl_ishlinskii_actuator(p0=1e-12, thresholds=[r], weights=[1.0])
        F = blocks.describing_function(act)
        backlash = ct.friction_backlash_nonlinearity(2.0 * r)
        for a in AMPLITUDES:
            assert abs(F.describing_function(a) - backlash.describing_function(a)) < 1e-10


def test_the_prandtl_ishlinskii_describing_function_is_the_weighted_sum():
    F = blocks.describing_function(make("prandtl_ishlinskii"))
    assert F.closed_form
    for a in AMPLITUDES:
        expected = PI["p0"] + sum(
            p * (1.0 if r == 0 else complex(ct.friction_backlash_nonlinearity(2 * r)
                                            .describing_function(a)))
            for p, r in zip(PI["weights"], PI["thresholds"]))
        assert abs(F.describing_function(a) - expected) < 1e-10


def _fft_harmonic(model, amplitude, omega=1.0, periods=6, n=720):
    """The first harmonic over the last period of a simulated steady cycle, by FFT."""
    act = make(model)
    period = 2.0 * np.pi / omega
    r = hf.simulate(act, periods * period,
                    inputs={"uc": amplitude * sp.sin(omega * t),
                            "uc_dot": amplitude * omega * sp.cos(omega * t)},
                    n_points=periods * n + 1, rtol=1e-10, atol=1e-12,
                    max_step=period / 40)
    v = r.outputs["v"][-n - 1:-1]
    c1 = np.fft.rfft(v)[1] * 2.0 / n  # = b1 (sin) and a1 (cos): v ~ a1 cos + b1 sin
    b1, a1 = -c1.imag, c1.real
    return (b1 + 1j * a1) / amplitude


@pytest.mark.parametrize("model", MODELS)
def test_the_describing_function_is_the_fft_of_the_steady_cycle(model):
    F = blocks.describing_function(make(model))
    for a in (0.8, 2.0):
        N = F.describing_function(a)
        # plays and the backlash-like law lag their input; the Bouc-Wen block with
        # mu2 > 0 leads it (see the user guide's hysteresis page)
        assert (N.imag > 0) == (model == "bouc_wen")
        assert abs(N - _fft_harmonic(model, a)) < 1e-4 * abs(N), (model, a)


@pytest.mark.parametrize("model", ["bouc_wen", "backlash_like"])
def test_rate_independent_models_have_describing_functions_independent_of_omega(model):
    slow = blocks.describing_function(make(model), omega=1.0)
    fast = blocks.describing_function(make(model), omega=7.0)
    for a in (0.5, 2.0):
        assert abs(slow.describing_function(a) - fast.describing_function(a)) < 1e-7
    assert abs(_fft_harmonic(model, 2.0, omega=7.0) - slow.describing_function(2.0)) < 1e-4


@pytest.mark.parametrize("model", MODELS)
def test_describing_function_response_finds_the_intersection(model):
    # K / (s + 1)^3 meets the real axis at -K/8, among the values of -1/N
    K = {"bouc_wen": 6.0, "backlash_like": 6.0, "prandtl_ishlinskii": 9.0}[model]
    H = ct.tf([K], [1.0, 3.0, 3.0, 1.0])
    F = blocks.describing_function(make(model))
    response = ct.describing_function_response(H, F, np.linspace(0.05, 10.0, 40),
                                               refine=True)
    assert response.intersections, model
    a, w = response.intersections[0]
    assert abs(H(1j * w) * F.describing_function(a) + 1.0) < 1e-4
    # and python-control's plot draws the same curve -1/N(A) through it
    import matplotlib.pyplot as plt

    cplt = ct.describing_function_plot(H, F, np.linspace(0.05, 10.0, 40), refine=True)
    lines = [line for group in cplt.lines.ravel() for line in group if line is not None]
    points = np.concatenate([ln.get_xydata() for ln in lines])
    target = -1.0 / F.describing_function(a)
    assert np.min(np.hypot(points[:, 0] - target.real, points[:, 1] - target.imag)) < 0.05
    plt.close("all")


def test_describing_function_refuses_what_is_not_an_actuator():
    with pytest.raises(ParameterError, match=r"'actuator' parameter of describing_function "
                       r"must be an actuator block with input 'uc'"):
        blocks.describing_function(blocks.actuator_lag(name="lag"))
    with pytest.raises(ParameterError, match=r"'omega' parameter of describing_function"):
        blocks.describing_function(make("bouc_wen"), omega=0.0)
