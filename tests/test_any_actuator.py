"""closed_loop with any actuator and any failure pattern, and studies of them by name."""

import math
import pickle

import control as ct
import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.declare._record import block_info
from hysteresis_ftc.failures import Drifting, Intermittent, PartialLoss, Stuck
from hysteresis_ftc.studies.sweep import Grid, Loop, OneAtATime, ParameterError, Study
from hysteresis_ftc.systems import closed_loop, paper

t = sp.Symbol("t")
w_s, uc_s, tau_s, vmax_s = sp.symbols("w uc tau v_max")


def saturated(name, tau=0.02, v_max=20.0):
    """A user's actuator: ``tau w' = uc - w``, ``v = v_max tanh(w / v_max)``."""
    return blocks.equations_block(
        name=name, states=[w_s], inputs=[uc_s], update=[(uc_s - w_s) / tau_s],
        outputs={"v": vmax_s * sp.tanh(w_s / vmax_s)},
        params={tau_s: tau, vmax_s: v_max}, domains={tau_s: "> 0", vmax_s: "> 0"})


def pi(name):
    return blocks.prandtl_ishlinskii_actuator(name=name, p0=0.5,
                                              thresholds=[0.5, 1.5, 2.5, 3.5],
                                              weights=[0.125] * 4)


def backlash(name):
    return blocks.backlash_like_actuator(name=name, alpha=1.0, c=3.1635, B1=0.345)


def blocks_of(loop):
    return {s.name: s for s in loop.syslist}


# --------------------------------------------------------------------------
# Loops composed of any actuator.
# --------------------------------------------------------------------------

def wide(name):
    """The user's actuator with room for the start-up commands (|uc| up to 305)."""
    return saturated(name, v_max=400.0)


@pytest.mark.parametrize("make", [pi, backlash, wide], ids=["PI", "backlash", "user"])
def test_any_actuator_runs_as_one_numba_function_and_tracks(make):
    loop = paper.closed_loop_case(3, actuators=[make("actuator1"), make("actuator2")])
    fast = hf.compile_loop(loop)
    assert fast.compiled.backend == "numba"
    r = hf.simulate(loop, 10.0, n_points=2001)
    floor = np.max(np.abs(r.outputs["e"][r.time > 9.0]))
    assert floor < 0.05  # the paper's own floor is 2.6e-2 in Case 3


def test_the_rate_is_connected_only_to_actuators_whose_law_reads_it():
    loop = paper.closed_loop_case(1, actuators=[saturated("actuator1"), backlash("actuator2")])
    assert blocks_of(loop)["actuator1"].input_labels == ["uc"]
    assert blocks_of(loop)["actuator2"].input_labels == ["uc", "uc_dot"]
    rates = {row[0] for row in _connected_inputs(loop)}
    assert "actuator2.uc_dot" in rates and "actuator1.uc_dot" not in rates
    lagged = paper.closed_loop_case(1, lag=1e-3,
                                    actuators=[saturated("actuator1"), backlash("actuator2")])
    r = hf.simulate(lagged, 1.0, n_points=101)
    assert r.success


def _connected_inputs(loop):
    """``[(block.input,)]`` of the inputs of ``loop``'s blocks that something drives."""
    names = [f"{s.name}.{lab}" for s in loop.syslist for lab in s.input_labels]
    return [(names[i],) for i in np.flatnonzero(np.any(loop.connect_map != 0, axis=1))]


def test_dicts_and_blocks_mix():
    loop = paper.closed_loop_case(1, actuators=[dict(chi1=2.0), pi("actuator2")])
    b = blocks_of(loop)
    assert block_info(b["actuator1"]).params["chi1"] == 2.0
    assert block_info(b["actuator2"]).factory == "prandtl_ishlinskii_actuator"


def test_a_plain_nlsys_actuator_runs_on_the_python_back_end():
    def out(tt, x, u, params):
        return np.array([1.5 * u[0]])

    gain = [ct.nlsys(None, out, name=f"actuator{j}", inputs=["uc"], outputs=["v"])
            for j in (1, 2)]
    loop = paper.closed_loop_case(1, actuators=gain)
    assert hf.compile_loop(loop).compiled.backend == "python"
    assert hf.simulate(loop, 0.5, n_points=51).success


@pytest.mark.parametrize("actuators, exc, pattern", [
    ([pi("actuator2"), pi("actuator1")], ValueError,
     r"'actuators' parameter of closed_loop must be blocks named after their place: "
     r"entry 0 must be named 'actuator1'"),
    ([pi("actuator1"), blocks.actuator_lag(name="actuator2")], ValueError,
     r"'actuators' parameter of closed_loop must be an actuator block with an output "
     r"'v' \(actuator2 has outputs \['w', 'w_dot'\]\)"),
    ([pi("actuator1"), blocks.failure_switch(name="actuator2")], ValueError,
     r"inputs are 'uc' and, if its law needs the rate, 'uc_dot' \(actuator2 has inputs "
     r"\['v'\]\)"),
    (pi("actuator1"), TypeError, r"a sequence of m = 2 blocks"),
    ([pi("actuator1")], ValueError, r"one entry or a sequence of m = 2 entries"),
    ([{}, dict(alpha=1.0)], ValueError, r"unknown: \['alpha'\]"),
    ([{}, 3.0], TypeError, r"'actuators' parameter of closed_loop"),
])
def test_wrong_actuator_blocks_are_refused_naming_what_is_wrong(actuators, exc, pattern):
    with pytest.raises(exc, match=pattern):
        paper.closed_loop_case(1, actuators=actuators)


def test_a_user_actuator_refuses_a_value_outside_its_domain():
    with pytest.raises(ValueError, match=r"'params\[tau\]' parameter of equations_block "
                       r"must be a finite float > 0"):
        saturated("actuator1", tau=-1.0)


def test_abs_in_an_equations_block_differentiates():
    z, u = sp.symbols("z u")
    blk = blocks.equations_block(name="b", states=[z], inputs=[u],
                                 update=[u - sp.Abs(u) * z], outputs={"v": z + sp.Abs(z)})
    fx, fu, hx, hu = block_info(blk).kernel.jacobian(0.0, [0.5], [-2.0])
    np.testing.assert_allclose([fx[0, 0], fu[0, 0], hx[0, 0], hu[0, 0]],
                               [-2.0, 1.5, 2.0, 0.0])


# --------------------------------------------------------------------------
# Failure patterns beyond Remark 1.
# --------------------------------------------------------------------------

def test_an_intermittent_failure_ends_and_the_simulation_cuts_there():
    loop = paper.closed_loop_case(1, failures=[Intermittent(Stuck(at=3.0, value=45.0),
                                                            until=6.0), None])
    assert block_info(loop).events == (3.0, 6.0)
    r = hf.simulate(loop, 8.0, n_points=801)
    u1, uc1, v1 = r.outputs["u[0]"], r.outputs["uc[0]"], r.outputs["v[0]"]
    stuck = (r.time >= 3.0) & (r.time < 6.0)
    assert np.all(u1[stuck] == 45.0)
    np.testing.assert_array_equal(u1[r.time >= 6.0], v1[r.time >= 6.0])
    assert np.max(np.abs(r.outputs["e"][r.time > 7.5])) < 0.05
    del uc1


def test_a_sequence_on_one_actuator_switches_at_each_instant():
    loop = paper.closed_loop_case(1, failures=[[PartialLoss(at=2.0, rho=0.5),
                                                Stuck(at=5.0, value=10.0)], None])
    r = hf.simulate(loop, 6.0, n_points=601)
    u1, v1 = r.outputs["u[0]"], r.outputs["v[0]"]
    mid = (r.time >= 2.0) & (r.time < 5.0)
    np.testing.assert_allclose(u1[mid], 0.5 * v1[mid], rtol=1e-14)
    assert np.all(u1[r.time >= 5.0] == 10.0)


def test_assumption_2_is_checked_at_every_instant():
    ok = [Intermittent(Stuck(at=1.0), until=2.0), Stuck(at=3.0, value=1.0)]
    assert isinstance(paper.closed_loop_case(1, failures=ok), ct.InterconnectedSystem)
    both = [Intermittent(Stuck(at=1.0), until=4.0), Stuck(at=3.0, value=1.0)]
    with pytest.raises(ValueError, match=r"Assumption 2 allows at most m - 1 = 1 .*make "
                       r"2 of the 2 actuators stuck \(actuators \[1, 2\] at t = 3 s\)"):
        paper.closed_loop_case(1, failures=both)


def test_a_drifting_effectiveness_is_checked_on_the_horizon():
    leaves = Drifting(at=2.0, rho=1 - sp.Rational(1, 5) * (t - 2))  # 0 at t = 7
    loop = paper.closed_loop_case(1, failures=[leaves, None])
    with pytest.raises(ValueError, match=r"'rho' parameter of Drifting must be an "
                       r"effectiveness that stays in "
                       r"\(0, 1\].*at t = 7"):
        hf.simulate(loop, 10.0)
    r = hf.simulate(loop, 5.0, n_points=501)
    at4 = np.argmin(np.abs(r.time - 4.0))
    assert r.outputs["u[0]"][at4] == pytest.approx(0.6 * r.outputs["v[0]"][at4], rel=1e-12)


def test_a_drifting_effectiveness_that_ends_is_checked_only_while_it_lasts():
    leaves = Drifting(at=2.0, rho=1 - sp.Rational(1, 5) * (t - 2))
    loop = paper.closed_loop_case(1, failures=[Intermittent(leaves, until=5.0), None])
    assert hf.simulate(loop, 8.0, n_points=81).success


# --------------------------------------------------------------------------
# Studies name every actuator's and failure's parameters.
# --------------------------------------------------------------------------

def test_a_study_names_the_parameters_each_actuator_declares():
    loop = Loop.paper(1, actuators=[pi("actuator1"), saturated("actuator2")])
    names = loop.names()
    for name in ("actuator1.p0", "actuator1.thresholds[3]", "actuator1.weights[0]",
                 "actuator1.w0[2]", "actuator2.tau", "actuator2.v_max", "actuator2.x0[0]"):
        assert name in names
    assert not any(n.startswith("actuators.") for n in names)  # models differ
    built = loop.build({"actuator1.thresholds[0]": 0.25, "actuator2.tau": 0.05})
    b = blocks_of(built)
    np.testing.assert_array_equal(block_info(b["actuator1"]).params["thresholds"],
                                  [0.25, 1.5, 2.5, 3.5])
    assert block_info(b["actuator2"]).params["params"][tau_s] == 0.05
    with pytest.raises(ParameterError, match=r"'thresholds' parameter of "
                       r"prandtl_ishlinskii_actuator must be strictly increasing"):
        loop.build({"actuator1.thresholds[0]": 2.0})
    with pytest.raises(ParameterError, match=r"'params\[tau\]' parameter of "
                       r"equations_block must be a finite float > 0"):
        loop.build({"actuator2.tau": 0.0})


def test_a_group_name_sets_every_actuator_of_one_model():
    loop = Loop.paper(1, actuators=[backlash("actuator1"), backlash("actuator2")])
    assert loop.nominal("actuators.c") == 3.1635
    built = loop.build({"actuators.alpha": 2.0})
    assert all(block_info(blocks_of(built)[f"actuator{j}"]).params["alpha"] == 2.0
               for j in (1, 2))


def test_a_loop_of_user_actuators_pickles_and_runs_in_a_study():
    loop = Loop.paper(2, actuators=[saturated("actuator1"), saturated("actuator2")])
    back = pickle.loads(pickle.dumps(loop))
    assert back.names() == loop.names()
    study = Study(loop, OneAtATime({"actuator1.tau": [0.01, 0.04]}), t_final=0.5,
                  n_points=51)
    result = study.run(engine="serial", progress=False)
    assert list(result.table["status"]) == ["ok", "ok"]
    assert result.table["actuator1.tau"].tolist() == [0.01, 0.04]


def test_sequences_and_intermittent_failures_have_their_names():
    loop = Loop.paper(1, failures=[[PartialLoss(at=2.0, rho=0.5), Stuck(at=5.0, value=1.0)],
                                   Intermittent(Stuck(at=1.0, value=3.0), until=2.0)])
    names = loop.names()
    for name in ("failure1.at[0]", "failure1.rho[0]", "failure1.at[1]",
                 "failure1.value[1]", "failure2.at", "failure2.value", "failure2.until"):
        assert name in names
    assert "failure1.rho[1]" not in names
    built = loop.build({"failure1.value[1]": -7.0, "failure2.until": 2.5})
    f1 = block_info(blocks_of(built)["failure1"]).params["failure"]
    f2 = block_info(blocks_of(built)["failure2"]).params["failure"]
    assert f1[1] == Stuck(at=5.0, value=-7.0) and f2.until == 2.5
    with pytest.raises(ParameterError, match=r"'until' parameter of Intermittent must "
                       r"be after the failure's instant"):
        loop.build({"failure2.until": 0.5})


def test_choices_let_a_study_vary_the_actuator_model():
    loop = Loop.paper(1, choices={"actuators": {
        "bouc_wen": {}, "pi": [pi("actuator1"), pi("actuator2")]}})
    assert loop.nominal("actuators") == "bouc_wen"
    assert "actuator1.chi1" in loop.names() and "actuator1.p0" in loop.names()
    study = Study(loop, Grid({"actuators": ["bouc_wen", "pi"]}), t_final=0.3, n_points=31)
    result = study.run(engine="serial", progress=False)
    assert list(result.table["status"]) == ["ok", "ok"]
    with pytest.raises(ParameterError, match=r"'actuator1.p0' does not apply to the loop "
                       r"with actuators = 'bouc_wen'"):
        loop.build({"actuator1.p0": 2.0})
    with pytest.raises(ParameterError, match=r"Parameter 'actuators' must be one of "
                       r"\['bouc_wen', 'pi'\]"):
        loop.build({"actuators": "preisach"})


def test_bad_choices_are_refused():
    with pytest.raises(ValueError, match=r"'choices' parameter of Loop must name keywords "
                       r"of closed_loop"):
        Loop.paper(1, choices={"actuator": {"a": {}}})
    with pytest.raises(TypeError, match=r"alternatives of 'actuators'"):
        Loop.paper(1, choices={"actuators": {}})


def test_closed_loop_names_come_from_the_declarations_only():
    """A block's parameter names are its factory's declarations, nothing else."""
    loop = closed_loop(paper.model(), actuators=[pi("actuator1"), pi("actuator2")],
                       failures=[None, PartialLoss(at=1.0, rho=0.5)])
    entries, aliases = hf.systems.loop_parameters(loop)
    names = [n for n, _, _ in entries]
    declared = [p.name for p in blocks.prandtl_ishlinskii_actuator.declared_params]
    assert sorted({n.split(".")[1].split("[")[0] for n in names
                   if n.startswith("actuator1.")}) == sorted(declared)
    assert aliases == {"controller.Gamma": "adaptation.Gamma"}
    assert math.isclose(dict((n, v) for n, v, _ in entries)["failure2.rho"], 0.5)


# --------------------------------------------------------------------------
# A controller of one's own.
# --------------------------------------------------------------------------

def pd_controller(kp=40.0, kd=8.0):
    """``uc_j = -kp (x1 - yr) - kd (x2 - yr')``, with its exact rate, for both inputs."""
    x0, x1, r0, r1, r2, d0, d1 = sp.symbols("x[0] x[1] yr[0] yr[1] yr[2] x_dot[0] x_dot[1]")
    k, kd_ = sp.symbols("kp kd")
    uc = -k * (x0 - r0) - kd_ * (x1 - r1)
    rate = -k * (d0 - r1) - kd_ * (d1 - r2)
    return blocks.equations_block(
        name="controller", inputs=[x0, x1, r0, r1, r2, d0, d1],
        outputs={"uc[0]": uc, "uc[1]": uc, "uc_dot[0]": rate, "uc_dot[1]": rate},
        params={k: kp, kd_: kd}, domains={k: "> 0", kd_: ">= 0"})


x1_s, x2_s = sp.symbols("x1 x2")
#: A plant a PD law can hold: x1' = x2 + a x1, x2' = u1 + u2.
LINEAR = hf.StrictFeedbackModel(x=[x1_s, x2_s], phi=[x1_s, 0], beta=[1, 1],
                                b_sign=[1, 1], name="linear")


def test_a_controller_of_ones_own_is_wired_without_update_laws():
    loop = closed_loop(LINEAR, a=[0.5], controller=pd_controller())
    names = {s.name for s in loop.syslist}
    assert "adaptation" not in names and "controller" in names
    assert "a_hat[0]" not in loop.output_labels and "uc_dot[1]" in loop.output_labels
    assert hf.compile_loop(loop).compiled.backend == "numba"
    r = hf.simulate(loop, 4.0, n_points=2001)
    assert np.max(np.abs(r.outputs["e"][r.time > 3.0])) < 0.3  # a PD: bounded, not exact
    # the command rate it gives is the derivative of its command along the loop
    uc, ucd, tt = r.outputs["uc[0]"], r.outputs["uc_dot[0]"], r.time
    mid = slice(200, -200)
    np.testing.assert_allclose(np.gradient(uc, tt)[mid], ucd[mid], rtol=1e-2,
                               atol=1e-2 * np.max(np.abs(ucd[mid])))


def test_a_controller_block_refuses_the_paper_controllers_keywords():
    with pytest.raises(ValueError, match=r"'c' parameter of closed_loop must be None "
                       r"with a controller block"):
        closed_loop(LINEAR, controller=pd_controller(), c=[5.0, 5.0])
    with pytest.raises(ValueError, match=r"'gain' parameter of closed_loop must be None"):
        closed_loop(paper.model(), controller=pd_controller(), gain="polynomial")


@pytest.mark.parametrize("make, pattern", [
    (lambda: blocks.actuator_lag(name="controller"),
     r"a block that gives \['uc\[0\]', 'uc\[1\]', 'uc_dot\[0\]', 'uc_dot\[1\]'\]"),
    (lambda: blocks.equations_block(name="ctrl", outputs={"uc[0]": sp.Integer(0)}),
     r"a block named 'controller'"),
])
def test_a_wrong_controller_block_is_refused(make, pattern):
    with pytest.raises(ValueError, match=pattern):
        paper.closed_loop_case(1, controller=make())


@pytest.mark.parametrize("build", [lambda c: paper.closed_loop_case(1, controller=c),
                                   lambda c: Loop.paper(1, controller=c)],
                         ids=["closed_loop_case", "Loop.paper"])
def test_a_controller_that_is_not_a_block_is_refused_naming_it(build):
    with pytest.raises(TypeError, match=r"'controller' parameter of closed_loop must be "
                       r"None or a control.NonlinearIOSystem. Got 'yes' instead"):
        build("yes")


def test_a_study_varies_the_parameters_of_ones_own_controller():
    loop = Loop(LINEAR, a=[0.5], controller=pd_controller())
    assert "controller.kp" in loop.names() and "adaptation.Gamma" not in loop.names()
    built = loop.build({"controller.kp": 20.0})
    ctrl = blocks_of(built)["controller"]
    assert dict((s.name, v) for s, v in
                block_info(ctrl).params["params"].items())["kp"] == 20.0
