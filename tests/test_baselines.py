"""The baseline controllers against independent checks.

* ``nominal_controller`` is the limit of the paper's loop as the adaptation
  gains go to zero;
* ``no_high_gain_controller`` is the paper's design with ``g = 0``, and its
  last stabilising function differs from the paper's by the three high-gain
  terms of (8), computed here from the model's own expressions;
* ``sign_robust_controller`` with a wide boundary layer is the linear term
  ``-(K/eps) z_rho``, and without one the term ``-K sign(z_rho)``, ``K``
  computed here from the model's expressions;
* ``closed_loop`` refuses the loop a pure sign cannot be simulated in.
"""

import math

import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks, gains
from hysteresis_ftc.systems import closed_loop, paper

MODEL = paper.model()
RNG = np.random.default_rng(7)
GAMMA = paper.PARAMETERS["Gamma"]


def evaluate(block, values, t=0.4):
    """The block's outputs, by name, at inputs given by name."""
    u = np.array([values[name] for name in block.input_labels])
    y = block.output(t, np.zeros(block.nstates), u)
    return dict(zip(block.output_labels, y))


def random_inputs(block, scale=0.5):
    return {name: float(RNG.uniform(-scale, scale)) for name in block.input_labels}


def model_function(expr):
    """A sympy expression of the model's states, as a numpy function of ``x``."""
    return sp.lambdify([MODEL.x], expr, "math")


DELTA = model_function(MODEL.delta)
BETA = [model_function(b) for b in MODEL.beta]


def x_of(values):
    return [values[f"x[{i}]"] for i in range(MODEL.rho)]


# --------------------------------------------------------------------------
# nominal: the paper's loop with adaptation switched off.
# --------------------------------------------------------------------------

def _paper_loop(**kw):
    return paper.closed_loop_case(1, iss="off", **kw)


def _nominal_loop():
    p = paper.PARAMETERS
    ctrl = blocks.nominal_controller(MODEL, c=p["c"], a_hat0=p["a_hat0"],
                                     k_hat0=p["k_hat0"])
    return _paper_loop(controller=ctrl)


def test_nominal_loop_has_no_update_laws():
    names = {s.name for s in _nominal_loop().syslist}
    assert "adaptation" not in names
    assert "controller" in names


def test_paper_loop_tends_to_the_nominal_one_as_the_adaptation_gains_vanish():
    # the gap is of first order in the gains, down to the solver's tolerance
    T, tight = 1.0, dict(rtol=1e-10, atol=1e-12)
    nominal = hf.simulate(_nominal_loop(), T, n_points=201, **tight)
    gaps = {}
    for gamma in (1e-3, 1e-6, 1e-12):
        r = hf.simulate(_paper_loop(Gamma=gamma, Gamma_k=gamma), T, n_points=201, **tight)
        gaps[gamma] = np.max(np.abs(r.outputs["y"] - nominal.outputs["y"]))
    assert gaps[1e-3] > 1e-3                       # adaptation does change the loop
    assert gaps[1e-6] / gaps[1e-3] == pytest.approx(1e-3, rel=0.2)
    assert gaps[1e-12] < 1e-9


# --------------------------------------------------------------------------
# no_high_gain: g = 0.
# --------------------------------------------------------------------------

def test_no_high_gain_equals_the_paper_design_with_a_zero_high_gain():
    zero = gains.HighGain("zero built here", sp.Integer(0), True, False, "g = 0")
    reference = blocks.backstepping_controller(MODEL, c=[3.0, 4.0], Gamma=0.7, gain=zero)
    baseline = blocks.no_high_gain_controller(MODEL, c=[3.0, 4.0], Gamma=0.7)
    assert baseline.input_labels == reference.input_labels
    assert baseline.output_labels == reference.output_labels
    for _ in range(5):
        values = random_inputs(reference)
        got, want = evaluate(baseline, values), evaluate(reference, values)
        np.testing.assert_allclose([got[k] for k in want], list(want.values()),
                                   rtol=1e-12, atol=1e-12)


def test_no_high_gain_lacks_exactly_the_three_high_gain_terms_of_8():
    g0 = 7.5
    paper_ctrl = blocks.backstepping_controller(MODEL, c=[3.0, 4.0], Gamma=0.7,
                                                gain=gains.constant(g0))
    baseline = blocks.no_high_gain_controller(MODEL, c=[3.0, 4.0], Gamma=0.7)
    z_rho = f"z[{MODEL.rho - 1}]"
    for _ in range(5):
        values = random_inputs(paper_ctrl)
        full, bare = evaluate(paper_ctrl, values), evaluate(baseline, values)
        x = x_of(values)
        high_gain = g0 * (1 + DELTA(x) ** 2 + sum(b(x) ** 2 for b in BETA)) * full[z_rho]
        assert full[z_rho] == pytest.approx(bare[z_rho], rel=1e-12)
        assert bare["alpha_rho"] - full["alpha_rho"] == pytest.approx(high_gain, rel=1e-9)
        for i in range(MODEL.q):
            assert full[f"tau[{i}]"] == pytest.approx(bare[f"tau[{i}]"], rel=1e-12)


# --------------------------------------------------------------------------
# sign_robust: -K(x) sign(z_rho), K = K0 + delta + H sum |beta_j|.
# --------------------------------------------------------------------------

def robust_gain(values, K0, H):
    x = x_of(values)
    return K0 + DELTA(x) + H * sum(abs(b(x)) for b in BETA)


@pytest.mark.parametrize("boundary_layer", [None, 1e6])
def test_sign_robust_adds_the_robust_term_to_the_no_high_gain_design(boundary_layer):
    K0, H = 2.5, 0.8
    robust = blocks.sign_robust_controller(MODEL, c=[3.0, 4.0], Gamma=0.7, K0=K0,
                                           hysteresis_bound=H,
                                           boundary_layer=boundary_layer)
    bare = blocks.no_high_gain_controller(MODEL, c=[3.0, 4.0], Gamma=0.7)
    z_rho = f"z[{MODEL.rho - 1}]"
    for _ in range(5):
        values = random_inputs(robust)
        got, ref = evaluate(robust, values), evaluate(bare, values)
        K = robust_gain(values, K0, H)
        switch = (math.copysign(1.0, ref[z_rho]) if boundary_layer is None
                  else ref[z_rho] / boundary_layer)      # |z_rho| << eps: linear
        assert got["alpha_rho"] == pytest.approx(ref["alpha_rho"] - K * switch, rel=1e-9)


def test_sign_robust_saturates_outside_the_boundary_layer():
    K0, H, eps = 2.5, 0.8, 1e-3
    sat = blocks.sign_robust_controller(MODEL, K0=K0, hysteresis_bound=H,
                                        boundary_layer=eps)
    sign = blocks.sign_robust_controller(MODEL, K0=K0, hysteresis_bound=H)
    z_rho = f"z[{MODEL.rho - 1}]"
    values = random_inputs(sat)
    a, b = evaluate(sat, values), evaluate(sign, values)
    assert abs(a[z_rho]) > eps           # random inputs of scale 0.5
    assert a["alpha_rho"] == pytest.approx(b["alpha_rho"], rel=1e-12)
    assert a["uc_dot[0]"] == pytest.approx(b["uc_dot[0]"], rel=1e-9)


def test_pure_sign_is_recorded_as_discontinuous():
    from hysteresis_ftc.declare._record import block_info
    assert block_info(blocks.sign_robust_controller(MODEL)).params["discontinuous"]
    assert not block_info(blocks.sign_robust_controller(
        MODEL, boundary_layer=0.01)).params["discontinuous"]


# --------------------------------------------------------------------------
# closed_loop and the pure sign.
# --------------------------------------------------------------------------

def test_pure_sign_without_a_lag_is_refused_naming_lag_and_why():
    with pytest.raises(ValueError, match=r"The 'lag' parameter of closed_loop.*Dirac"):
        _paper_loop(controller=blocks.sign_robust_controller(MODEL, c=[60.0, 60.0], Gamma=GAMMA))


def test_pure_sign_is_accepted_by_actuators_that_do_not_read_the_rate():
    import sympy as sp

    uc, k = sp.symbols("uc k")
    static = [blocks.equations_block(name=f"actuator{j + 1}", inputs=[uc],
                                     outputs={"v": k * uc}, params={k: 1.5})
              for j in range(2)]
    loop = _paper_loop(controller=blocks.sign_robust_controller(MODEL, c=[60.0, 60.0], Gamma=GAMMA),
                       actuators=static)
    assert {s.name for s in loop.syslist} >= {"actuator1", "adaptation"}


def test_pure_sign_needs_a_lag_before_a_prandtl_ishlinskii_actuator():
    # its plays' rate form reads uc_dot, which misses the jumps of a pure sign
    pi = [blocks.prandtl_ishlinskii_actuator(name=f"actuator{j + 1}", p0=0.5,
                                             thresholds=[0.5, 1.5], weights=[0.25, 0.25])
          for j in range(2)]
    ctrl = blocks.sign_robust_controller(MODEL, c=[60.0, 60.0], Gamma=GAMMA)
    with pytest.raises(ValueError, match=r"The 'lag' parameter of closed_loop.*actuator1"):
        _paper_loop(controller=ctrl, actuators=pi)
    assert _paper_loop(controller=ctrl, actuators=pi, lag=1e-3).nstates


def _sign_loop(K0, **kw):
    ctrl = blocks.sign_robust_controller(MODEL, c=[60.0, 60.0], Gamma=GAMMA, K0=K0, **kw)
    return _paper_loop(controller=ctrl, lag=1e-3)


def test_pure_sign_that_reaches_its_surface_stalls_a_variable_step_solver():
    # K0 = 50 reaches z_rho = 0 near t = 0.06 s; every step then crosses the
    # switch, LSODA shrinks them to its tolerance, and the step limit stops it
    with pytest.raises(hf.SimulationError, match="max_steps") as info:
        hf.simulate(_sign_loop(50.0), 0.5, n_points=51, max_steps=20_000)
    assert 0.0 < info.value.t_reached < 0.1


@pytest.mark.slow
def test_pure_sign_runs_on_the_fixed_step_solver_and_chatters():
    from hysteresis_ftc.studies.metrics import chattering
    T, grid = 1.5, dict(n_points=15001)        # 0.1 ms output grid
    fixed = dict(method="RK4", max_step=1e-5, max_steps=200_000)
    sign = hf.simulate(_sign_loop(50.0), T, **grid, **fixed)
    layer = hf.simulate(_sign_loop(50.0, boundary_layer=0.01), T, **grid, **fixed)
    smooth = hf.simulate(_paper_loop(lag=1e-3), T, **grid)
    z_rho = sign.outputs["z[1]"][sign.time > 0.5]
    assert np.sum(np.diff(np.sign(z_rho)) != 0) > 500     # slides: ~1.4 kHz switching
    index = {name: chattering(r.outputs["u[0]"], r.time, start=0.5)
             for name, r in (("sign", sign), ("layer", layer), ("paper", smooth))}
    assert index["sign"] > 1000
    assert index["layer"] < 50 and index["paper"] < 50
    for r in (sign, layer, smooth):
        assert np.max(np.abs(r.outputs["e"][r.time > 1.0])) < 0.05


def test_boundary_layer_runs_without_a_lag():
    ctrl = blocks.sign_robust_controller(MODEL, c=[60.0, 60.0], Gamma=GAMMA, boundary_layer=0.01)
    r = hf.simulate(_paper_loop(controller=ctrl), 1.0, n_points=201)
    assert r.success
    assert np.max(np.abs(r.outputs["e"][r.time > 0.5])) < 0.1


def test_update_law_keywords_are_refused_for_a_controller_that_does_not_adapt():
    p = paper.PARAMETERS
    ctrl = blocks.nominal_controller(MODEL, c=p["c"])
    for key, value in (("Gamma", 0.1), ("a_hat0", [1.0]), ("k_hat0", [1.0, 0.0, 0.0])):
        with pytest.raises(ValueError, match=rf"The '{key}' parameter of closed_loop must "
                           r"be None with a controller block that gives no tau"):
            closed_loop(MODEL, controller=ctrl, **{key: value})
    # the paper's case drops them itself: its Gamma is the update laws'
    assert "adaptation" not in {s.name for s in
                                paper.closed_loop_case(1, controller=ctrl).syslist}
