"""closed_loop: the block diagram is wired as documented.

The wiring is checked at points, without simulating: the loop's outputs
and state derivative at a state are compared with the paper's equations
(25), (2), (3), (11)-(13) written out here by hand, and the exact command
rate ``uc_dot`` with a finite difference of ``uc`` along the loop's flow
(Theory, item 5). Then the loop is built for other shapes (m = 1, m = 3,
zero dynamics, a lag) and rejects bad arguments.
"""

import math
import re
import warnings

import control as ct
import numpy as np
import pytest
import sympy as sp

from hysteresis_ftc import StrictFeedbackModel, initial_state, simulate
from hysteresis_ftc.blocks import PartialLoss, Stuck
from hysteresis_ftc.systems import closed_loop, paper

x1, x2, x3, z1 = sp.symbols("x1 x2 x3 z1")

THETA, B = 2.0, (1.0, 1.0)
ACTUATORS = [dict(mu1=2.0, mu2=0.5, chi1=1.0, chi2=0.3, L=1.0),
             dict(mu1=0.7, mu2=3.0, chi1=2.0, chi2=-0.5, L=2.0)]


def paper_outputs():
    """The documented outputs of closed_loop for the paper's model."""
    return ["y", "y_r", "e", "x[0]", "x[1]", "u[0]", "u[1]", "v[0]", "v[1]",
              "uc[0]", "uc[1]", "uc_dot[0]", "uc_dot[1]", "a_hat[0]",
              "k_hat[0]", "k_hat[1]", "k_hat[2]", "z[0]", "z[1]", "alpha_rho",
              "tau[0]", "omega[0]", "omega[1]", "omega[2]"]


def build_quietly(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return closed_loop(*args, **kwargs)


def case_quietly(case, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return paper.closed_loop_case(case, **kw)


def evaluate(loop, t, state):
    X = np.array([state[lab] for lab in loop.state_labels])
    out = dict(zip(loop.output_labels, loop.output(t, X, np.zeros(0))))
    dx = dict(zip(loop.state_labels, loop.dynamics(t, X, np.zeros(0))))
    return X, out, dx


RNG = np.random.default_rng(7)


def random_paper_state():
    return {"plant_x[0]": RNG.uniform(-0.5, 0.5), "plant_x[1]": RNG.uniform(-1, 1),
            "adaptation_a_hat[0]": RNG.uniform(1.0, 2.5),
            "adaptation_k_hat[0]": RNG.uniform(0.2, 1.0),
            "adaptation_k_hat[1]": RNG.uniform(-0.1, 0.1),
            "adaptation_k_hat[2]": RNG.uniform(-0.1, 0.1),
            "actuator1_zeta": RNG.uniform(-0.5, 0.5),
            "actuator2_zeta": RNG.uniform(-0.5, 0.5)}


# --------------------------------------------------------------------------
# Structure.
# --------------------------------------------------------------------------

@pytest.mark.parametrize("case", [1, 2, 3])
def test_paper_cases_build_without_warnings(case):
    loop = case_quietly(case)
    assert isinstance(loop, ct.InterconnectedSystem)
    assert loop.ninputs == 0
    assert loop.output_labels == paper_outputs()
    assert [s.name for s in loop.syslist] == [
        "plant", "reference", "controller", "adaptation",
        "actuator1", "failure1", "actuator2", "failure2"]
    assert loop.state_labels == [
        "plant_x[0]", "plant_x[1]", "adaptation_a_hat[0]", "adaptation_k_hat[0]",
        "adaptation_k_hat[1]", "adaptation_k_hat[2]", "actuator1_zeta",
        "actuator2_zeta"]
    # every block input is driven and every block output used
    unused_inputs, unused_outputs = loop.unused_signals()
    assert unused_inputs == {} and unused_outputs == {}


def test_lag_adds_one_block_per_actuator():
    loop = case_quietly(1, lag=1e-3)
    names = [s.name for s in loop.syslist]
    assert "lag1" in names and "lag2" in names
    assert {"lag1_w", "lag2_w"} <= set(loop.state_labels)
    assert loop.output_labels == paper_outputs()
    assert loop.unused_signals() == ({}, {})


# --------------------------------------------------------------------------
# Point checks of the wiring against the paper's equations.
# --------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(4))
def test_paper_loop_outputs_and_derivative_by_hand(seed):
    failures = [PartialLoss(at=6.0, rho=0.4), Stuck(at=3.0, value=40.0)]
    loop = case_quietly(3, actuators=ACTUATORS)
    Gamma, Gamma_k = paper.PARAMETERS["Gamma"], paper.PARAMETERS["Gamma_k"]
    for t in (0.7 + seed, 3.2 + seed, 6.5 + seed):
        s = random_paper_state()
        _, o, dx = evaluate(loop, t, s)
        X1, X2 = s["plant_x[0]"], s["plant_x[1]"]
        k_hat = np.array([s[f"adaptation_k_hat[{i}]"] for i in range(3)])
        zeta = [s["actuator1_zeta"], s["actuator2_zeta"]]

        yr = math.sin(3 * t)
        assert o["y"] == X1 and o["x[0]"] == X1 and o["x[1]"] == X2
        assert o["y_r"] == pytest.approx(yr, rel=1e-14, abs=1e-14)
        assert o["e"] == pytest.approx(X1 - yr, rel=1e-14, abs=1e-14)
        assert o["z[0]"] == pytest.approx(X1 - yr, rel=1e-14, abs=1e-14)
        assert o["a_hat[0]"] == s["adaptation_a_hat[0]"]
        assert [o[f"k_hat[{i}]"] for i in range(3)] == k_hat.tolist()

        # (10)-(11): omega = [alpha_rho, beta_1, beta_2], uc_j = k^T omega / beta_j
        beta = [1.9 + 0.1 * math.sin(X1), math.exp(X1)]
        omega = np.array([o["alpha_rho"], *beta])
        assert [o["omega[0]"], o["omega[1]"], o["omega[2]"]] == pytest.approx(
            omega.tolist(), rel=1e-14)
        for j in range(2):
            assert o[f"uc[{j}]"] == pytest.approx(k_hat @ omega / beta[j], rel=1e-12)

        # (2): v_j = mu1 uc_j + mu2 zeta_j; (3): the failures of Case 3
        for j, act in enumerate(ACTUATORS):
            assert o[f"v[{j}]"] == pytest.approx(
                act["mu1"] * o[f"uc[{j}]"] + act["mu2"] * zeta[j], rel=1e-13)
        rho1 = 0.4 if t >= failures[0].at else 1.0
        assert o["u[0]"] == pytest.approx(rho1 * o["v[0]"], rel=1e-14)
        assert o["u[1]"] == (40.0 if t >= failures[1].at else o["v[1]"])

        # (25): the plant with the true theta, b and eta
        eta = 0.1 * X1**2 * (1 + math.sin(t)) * (1 + math.sin(X2))
        assert dx["plant_x[0]"] == pytest.approx(X2 + (1 + X1**2) * THETA, rel=1e-13)
        assert dx["plant_x[1]"] == pytest.approx(
            (1 + math.sin(X1)) * THETA + B[0] * beta[0] * o["u[0]"]
            + B[1] * beta[1] * o["u[1]"] + eta, rel=1e-12)

        # (2): the Bouc-Wen rates, driven by the command rates
        for j, act in enumerate(ACTUATORS):
            ud, z = o[f"uc_dot[{j}]"], zeta[j]
            rate = (ud - act["chi1"] * abs(ud) * abs(z) ** (act["L"] - 1) * z
                    - act["chi2"] * ud * abs(z) ** act["L"])
            assert dx[f"actuator{j + 1}_zeta"] == pytest.approx(rate, rel=1e-12)

        # (12)-(13): the update laws, fed by tau_rho, omega and z_rho
        assert dx["adaptation_a_hat[0]"] == pytest.approx(Gamma * o["tau[0]"],
                                                          rel=1e-13)
        for i in range(3):
            assert dx[f"adaptation_k_hat[{i}]"] == pytest.approx(
                -Gamma_k * omega[i] * o["z[1]"], rel=1e-12)


def flow_difference(loop, t, X, label, h):
    """d/dt of an output along the loop's flow, by a central difference."""
    u0 = np.zeros(0)
    f = loop.dynamics(t, X, u0)
    i = loop.output_labels.index(label)
    plus = loop.output(t + h, X + h * f, u0)[i]
    minus = loop.output(t - h, X - h * f, u0)[i]
    return (plus - minus) / (2 * h)


@pytest.mark.parametrize("seed", range(3))
def test_uc_dot_is_the_derivative_of_uc_along_the_loop(seed):
    loop = case_quietly(1, actuators=ACTUATORS)
    for t in (0.3 + seed, 1.7 + seed):
        s = random_paper_state()
        X, o, _ = evaluate(loop, t, s)
        for j in range(2):
            fd = flow_difference(loop, t, X, f"uc[{j}]", 1e-6)
            assert o[f"uc_dot[{j}]"] == pytest.approx(fd, rel=1e-5,
                                                      abs=1e-7 * abs(o[f"uc[{j}]"]))


def test_lag_wiring():
    tau = 0.05
    loop = case_quietly(1, lag=tau, actuators=ACTUATORS)
    s = random_paper_state()
    s.update({"lag1_w": 0.8, "lag2_w": -0.3})
    _, o, dx = evaluate(loop, 1.3, s)
    for j, act in enumerate(ACTUATORS):
        w = s[f"lag{j + 1}_w"]
        w_dot = (o[f"uc[{j}]"] - w) / tau
        # the actuator sees the lag's output and its rate, not the command
        assert dx[f"lag{j + 1}_w"] == pytest.approx(w_dot, rel=1e-13)
        assert o[f"v[{j}]"] == pytest.approx(
            act["mu1"] * w + act["mu2"] * s[f"actuator{j + 1}_zeta"], rel=1e-13)
        z = s[f"actuator{j + 1}_zeta"]
        rate = (w_dot - act["chi1"] * abs(w_dot) * abs(z) ** (act["L"] - 1) * z
                - act["chi2"] * w_dot * abs(z) ** act["L"])
        assert dx[f"actuator{j + 1}_zeta"] == pytest.approx(rate, rel=1e-12)


# --------------------------------------------------------------------------
# Other shapes: m = 1, m = 3, zero dynamics; each builds quietly and runs.
# --------------------------------------------------------------------------

def model_m1():
    return StrictFeedbackModel(x=[x1], phi=[x1**2], beta=[1 + 0.5 * sp.cos(x1)],
                               b_sign=[1], name="m1")


def model_m3():
    return StrictFeedbackModel(x=[x1, x2], phi=[[x1, 0], [0, x1 * x2]],
                               beta=[1, 2, 1 + x1**2], b_sign=[1, -1, 1], name="m3")


def model_zero_dynamics():
    return StrictFeedbackModel(x=[x1, x2], phi=[x1, sp.sin(x1)], beta=[1, 1],
                               b_sign=[1, 1], xi=[z1], psi=[-z1 + x1],
                               phi_xi=[[x2]], phi0=-z1, name="zd")


def model_rho3():
    return StrictFeedbackModel(x=[x1, x2, x3], phi=[x1, 0, x2 * x1], beta=[1],
                               b_sign=[-1], name="rho3")


SHAPES = {
    "m1": (model_m1, dict(a=[0.5], b=[2.0], x0=[0.2], reference=0.0),
           ["actuator1", "failure1"]),
    "m3": (model_m3, dict(a=[0.5, -0.3], b=[1.0, -2.0, 0.5], x0=[0.1, 0.0],
                          failures=[Stuck(at=0.1, value=0.2), None,
                                    PartialLoss(at=0.15, rho=0.5)]),
           ["actuator1", "failure1", "actuator2", "failure2", "actuator3", "failure3"]),
    "zero_dynamics": (model_zero_dynamics, dict(a=[1.0], xi0=[0.4], x0=[0.1, 0.0]),
                      ["actuator1", "failure1", "actuator2", "failure2"]),
    "rho3": (model_rho3, dict(a=[0.3], b=[-1.0], x0=[0.1, 0.0, 0.0]),
             ["actuator1", "failure1"]),
}


def expected_outputs(model):
    rho, q, m, nz = model.rho, model.q, model.m, model.nz

    def vec(base, n):
        return [f"{base}[{i}]" for i in range(n)]
    return (["y", "y_r", "e"] + vec("x", rho) + vec("xi", nz) + vec("u", m)
            + vec("v", m) + vec("uc", m) + vec("uc_dot", m) + vec("a_hat", q)
            + vec("k_hat", m + 1) + vec("z", rho) + ["alpha_rho"] + vec("tau", q)
            + vec("omega", m + 1))


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_other_shapes_build_and_run(shape):
    make, kw, act_blocks = SHAPES[shape]
    model = make()
    loop = build_quietly(model, c=2.0, Gamma=0.5, Gamma_k=0.5, gain="constant",
                         **kw)
    assert loop.ninputs == 0
    assert loop.output_labels == expected_outputs(model)
    names = [s.name for s in loop.syslist]
    assert names[:4] == ["plant", "reference", "controller", "adaptation"]
    assert names[4:] == act_blocks
    assert loop.unused_signals() == ({}, {})
    assert loop.nstates == model.n + model.q + model.m + 1 + model.m

    resp = simulate(loop, 0.3, n_points=7)
    assert resp.success
    assert np.all(np.isfinite(np.asarray(resp.states)))
    out = {lab: np.asarray(resp.outputs[lab]) for lab in loop.output_labels}
    np.testing.assert_allclose(out["e"], out["y"] - out["y_r"], rtol=0, atol=1e-12)
    if model.nz:
        xi0 = kw["xi0"][0]
        assert out["xi[0]"][0] == pytest.approx(xi0)
        assert initial_state(loop, {"plant.xi": [0.0]}).size == loop.nstates


def test_zero_dynamics_wiring_by_hand():
    model = model_zero_dynamics()
    loop = build_quietly(model, **SHAPES["zero_dynamics"][1])
    s = dict(zip(loop.state_labels, initial_state(loop)))
    s.update({"plant_x[0]": 0.3, "plant_x[1]": -0.2, "plant_xi[0]": 0.7})
    _, o, dx = evaluate(loop, 0.4, s)
    a = 1.0
    # xi' = psi + phi_xi a = -xi + x1 + x2 a
    assert o["xi[0]"] == 0.7
    assert dx["plant_xi[0]"] == pytest.approx(-0.7 + 0.3 + (-0.2) * a, rel=1e-14)
    # x2' = phi0 + phi_2 a + u1 + u2 = -xi + sin(x1) a + u1 + u2
    assert dx["plant_x[1]"] == pytest.approx(
        -0.7 + math.sin(0.3) * a + o["u[0]"] + o["u[1]"], rel=1e-13)


# --------------------------------------------------------------------------
# Rejected arguments.
# --------------------------------------------------------------------------

@pytest.mark.parametrize("actuators, exc, pattern", [
    ("paper", TypeError, "The 'actuators' parameter of closed_loop"),
    (3.0, TypeError, "The 'actuators' parameter of closed_loop"),
    ([{}, "x"], TypeError, "The 'actuators' parameter of closed_loop"),
    (dict(chi3=1.0), ValueError, r"The 'actuators' parameter of closed_loop.*unknown: \['chi3'\]"),
    ([{}, dict(mu=1.0)], ValueError, r"unknown: \['mu'\]"),
    ([{}, {}, {}], ValueError, "The 'actuators' parameter of closed_loop must be "
                               "one entry or a sequence of m = 2 entries"),
    ([{}], ValueError, "m = 2 entries"),
    (dict(chi1=-1.0), ValueError,
     re.escape("""The "actuators[0]['chi1']" parameter of closed_loop must be a finite""")),
    ([{}, dict(chi1=1.0, chi2=2.0)], ValueError,
     re.escape("""The "actuators[1]['chi2']" parameter of closed_loop must be abs(chi2)""")),
    (dict(L=0.0), ValueError,
     re.escape("""The "actuators[0]['L']" parameter of closed_loop must be a finite""")),
])
def test_bad_actuators(actuators, exc, pattern):
    with pytest.raises(exc, match=pattern):
        paper.closed_loop_case(1, actuators=actuators)


@pytest.mark.parametrize("failures, exc, pattern", [
    (Stuck(at=3.0, value=45.0), TypeError, "The 'failures' parameter of closed_loop"),
    ("none", TypeError, "The 'failures' parameter of closed_loop"),
    ([None], ValueError, "The 'failures' parameter of closed_loop must be a "
                         "sequence of m = 2 entries"),
    ([None, None, None], ValueError, "m = 2 entries"),
    ([None, "stuck"], TypeError, re.escape("The 'failures[1]' parameter of closed_loop")),
    ([0.4, None], TypeError, re.escape("The 'failures[0]' parameter of closed_loop")),
    ([[Stuck(at=1.0), None], None], TypeError,
     re.escape("The 'failures[0]' parameter of closed_loop") + ".*Intermittent"),
    ([[Stuck(at=2.0), Stuck(at=1.0)], None], ValueError,
     re.escape("The 'failures[0]' parameter of closed_loop") + ".*sorted"),
    ([Stuck(at=1.0), Stuck(at=2.0)], ValueError, "Assumption 2"),
])
def test_bad_failures(failures, exc, pattern):
    with pytest.raises(exc, match=pattern):
        paper.closed_loop_case(1, failures=failures)


@pytest.mark.parametrize("kw, exc, pattern", [
    (dict(lag=0.0), ValueError, "The 'lag' parameter of closed_loop"),
    (dict(lag=-1e-3), ValueError, "The 'lag' parameter of closed_loop"),
    (dict(lag=math.nan), ValueError, "The 'lag' parameter of closed_loop"),
    (dict(lag="fast"), TypeError, "The 'lag' parameter of closed_loop"),
    (dict(Gamma=-1.0), ValueError, "The 'Gamma' parameter of closed_loop"),
    (dict(c=[60.0]), ValueError, "The 'c' parameter of closed_loop must be a sequence "
                                 "of 2 finite floats"),
    (dict(x0=[0.3]), ValueError, "The 'x0' parameter of closed_loop"),
    (dict(k_hat0=[0.4, 0.0]), ValueError, "The 'k_hat0' parameter of closed_loop"),
    (dict(gain="fast"), ValueError, "The 'gain' parameter of closed_loop"),
    (dict(reference="sin(t)"), TypeError, "The 'reference' parameter of closed_loop"),
    (dict(a_hat0=[1.0, 2.0]), ValueError, "The 'a_hat0' parameter of closed_loop"),
])
def test_other_bad_arguments(kw, exc, pattern):
    with pytest.raises(exc, match=pattern):
        paper.closed_loop_case(1, **kw)


def test_one_c_is_every_step():
    """``c=5`` is ``c=[5] * rho``, as closed_loop's docstring says."""
    loop = paper.closed_loop_case(1, c=5.0)
    from hysteresis_ftc.declare._record import block_info
    ctrl = {s.name: s for s in loop.syslist}["controller"]
    np.testing.assert_array_equal(block_info(ctrl).params["c"], [5.0, 5.0])


def test_model_must_be_a_model():
    with pytest.raises(TypeError, match="The 'model' parameter of closed_loop"):
        closed_loop("paper")
