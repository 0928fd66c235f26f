"""Parameters by name: each name reaches the block it names; bad ones are refused."""

import pickle

import numpy as np
import pytest

from hysteresis_ftc.declare._record import block_info
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.studies.sweep import Loop, OneAtATime, ParameterError, Study


@pytest.fixture(scope="module")
def case3():
    return Loop.paper(3)


def _block(system, name):
    return block_info({s.name: s for s in system.syslist}[name]).params


# (name, value, block, how to read the value back from the block's own record)
CASES = [
    ("controller.c[0]", 12.0, "controller", lambda p: p["c"][0]),
    ("controller.c[1]", 7.0, "controller", lambda p: p["c"][1]),
    ("adaptation.Gamma", 0.25, "adaptation", lambda p: p["Gamma"][0, 0]),
    ("adaptation.Gamma_k", 0.5, "adaptation", lambda p: p["Gamma_k"][2, 2]),
    ("adaptation.Gamma_k[1]", 0.125, "adaptation", lambda p: p["Gamma_k"][1, 1]),
    ("adaptation.a_hat0[0]", 1.75, "adaptation", lambda p: p["a_hat0"][0]),
    ("adaptation.k_hat0[2]", 0.3, "adaptation", lambda p: p["k_hat0"][2]),
    ("actuator1.chi1", 2.0, "actuator1", lambda p: p["chi1"]),
    ("actuator2.L", 3.0, "actuator2", lambda p: p["L"]),
    ("actuator1.zeta0", 0.2, "actuator1", lambda p: p["zeta0"]),
    ("actuators.mu2", 0.5, "actuator2", lambda p: p["mu2"]),
    ("failure1.at", 4.5, "failure1", lambda p: p["failure"].at),
    ("failure1.rho", 0.7, "failure1", lambda p: p["failure"].rho),
    ("failure2.value", -12.0, "failure2", lambda p: p["failure"].value),
    ("plant.a[0]", 2.5, "plant", lambda p: p["a"][0]),
    ("plant.x0[0]", -0.4, "plant", lambda p: p["x0"][0]),
    ("plant.b[1]", 0.8, "plant", lambda p: p["b"][1]),
    ("lag.tau", 0.02, "lag1", lambda p: p["tau"]),
]


@pytest.mark.parametrize("name, value, block, read", CASES, ids=[c[0] for c in CASES])
def test_name_reaches_its_block(case3, name, value, block, read):
    system = case3.build({name: value})
    assert read(_block(system, block)) == value
    assert name in case3.names()


def test_controller_and_update_law_share_gamma(case3):
    system = case3.build({"controller.Gamma": 0.03})
    assert _block(system, "controller")["Gamma"][0, 0] == 0.03
    assert _block(system, "adaptation")["Gamma"][0, 0] == 0.03


def test_gain_reading_and_its_parameter(case3):
    system = case3.build({"gain": "polynomial", "gain.p": 3.0})
    g = _block(system, "controller")["gain"]
    assert g.name == "polynomial"
    assert g.value(1.0) == pytest.approx(2.0**3, rel=1e-14)


def test_case_switches_the_failures():
    loop = Loop.paper(1)
    system = loop.build({"case": 2})
    assert _block(system, "failure1")["failure"] == Stuck(at=3.0, value=45.0)
    assert _block(system, "failure2")["failure"] is None
    assert loop.failure_times({"case": 3}) == {0: 6.0, 1: 3.0}


def test_other_values_stay_at_the_paper_values(case3):
    system = case3.build({"actuator1.chi1": 2.0})
    assert _block(system, "actuator2")["chi1"] == 1.0
    assert _block(system, "failure1")["failure"] == PartialLoss(at=6.0, rho=0.4)
    assert list(_block(system, "controller")["c"]) == [60.0, 60.0]


def test_nominal_values_are_the_paper_values(case3):
    assert case3.nominal("failure2.at") == 3.0
    assert case3.nominal("adaptation.Gamma") == 0.0005
    assert case3.nominal("gain.k") == 2.5
    assert case3.nominal("gain") == "bounded"
    assert case3.nominal("lag.tau") is None


def test_unknown_name_lists_the_valid_names(case3):
    with pytest.raises(ParameterError, match=r"Unknown parameter name 'actuator1\.chi3'.*"
                       r"Valid names: .*actuator1\.chi1.*failure2\.value"):
        case3.build({"actuator1.chi3": 1.0})


def test_a_failure_parameter_of_the_wrong_kind_says_what_the_failure_is(case3):
    with pytest.raises(ParameterError, match=r"failure1\.value.*PartialLoss\(at=6\.0"):
        case3.build({"failure1.value": 1.0})


@pytest.mark.parametrize("values, match", [
    ({"actuator1.chi1": -1.0}, r"'chi1' parameter of bouc_wen_actuator"),
    ({"actuator1.chi2": 5.0}, r"abs\(chi2\) <= chi1"),
    ({"failure1.rho": 1.5}, r"'failure1\.rho' = 1\.5 is out of its domain"),
    ({"failure2.at": -1.0}, r"'at' parameter of Stuck"),
    ({"plant.b[0]": -1.0}, r"model's signs"),
    ({"gain.p": 3.0}, r"'gain\.p' does not apply to the 'bounded' gain"),
    ({"gain": "quadratic"}, r"Parameter 'gain' must be one of"),
    ({"controller.c[0]": "sixty"}, r"must be a finite real number"),
    ({"lag.tau": 0.0}, r"'lag' parameter of closed_loop"),
])
def test_out_of_domain_values_are_refused(case3, values, match):
    with pytest.raises(ParameterError, match=match):
        case3.build(values)


def _count(response, params):
    _count.calls += 1
    return 0.0


_count.calls = 0


def test_a_bad_value_stops_the_study_before_any_run():
    study = Study(Loop.paper(1), OneAtATime({"actuator1.chi1": [1.0, 0.5, -1.0]}),
                  t_final=0.05, n_points=6, functions=[_count])
    _count.calls = 0
    with pytest.raises(ParameterError, match=r"'actuator1\.chi1' = -1\.0"):
        study.run(engine="serial", progress=False)
    assert _count.calls == 0


def test_fixed_values_apply_to_every_run_and_count_as_nominal():
    loop = Loop.paper(2).fix({"lag.tau": 0.01, "adaptation.Gamma": 0.05})
    assert loop.nominal("adaptation.Gamma") == 0.05
    system = loop.build({"controller.c[0]": 30.0})
    assert _block(system, "lag2")["tau"] == 0.01
    assert _block(system, "adaptation")["Gamma"][0, 0] == 0.05


def test_a_loop_pickles_for_worker_processes(case3):
    back = pickle.loads(pickle.dumps(case3.fix({"actuator2.chi1": 1.5})))
    assert back.names() == case3.names()
    assert back.nominal("actuator2.chi1") == 1.5
    assert back.model is case3.model  # the paper's model is shared, so designed once
    np.testing.assert_array_equal(
        _block(back.build({"plant.a[0]": 3.0}), "plant")["a"], [3.0])


def failure1_value(response, params):
    return params["failure1.value"]


def test_a_worker_does_not_mistake_a_fixed_loop_for_its_base():
    from hysteresis_ftc.studies.sweep._study import _run_batch

    base = Loop.paper(2)
    fixed = base.fix({"failure1.value": -5.0})
    assert fixed.token != base.token
    options = dict(t_final=0.02, n_points=3, solver={}, functions=[failure1_value])
    rows = [_run_batch((pickle.loads(pickle.dumps(loop)), options, [(0, {}, "g")]))[0]
            for loop in (base, fixed)]
    assert [r["failure1_value"] for r in rows] == [45.0, -5.0]


def test_any_loop_names_its_own_cases_and_pickles_with_them():
    from hysteresis_ftc.systems import paper

    cases = {"calm": {"failures": [None, None]},
             "stuck": {"failures": [Stuck(at=1.5, value=3.0), None], "name": "stuck_loop"}}
    loop = Loop(paper.model(), cases=cases, case="stuck", **paper.TRUTH, **paper.PARAMETERS)
    assert loop.names()[-1] == "case" and loop.nominal("case") == "stuck"
    assert loop.failure_times({}) == {0: 1.5} and loop.failure_times({"case": "calm"}) == {}
    assert loop.build({}).name == "stuck_loop"
    # a run's case sets the case's keywords; its failures take the run's values
    failures = block_info(loop.build({"case": "stuck", "failure1.value": 7.0})).params["failures"]
    assert failures[0] == Stuck(at=1.5, value=7.0)
    again = pickle.loads(pickle.dumps(loop))
    assert again.failure_times({"case": "calm"}) == {} and again.nominal("case") == "stuck"
    with pytest.raises(ParameterError, match=r"'case' must be one of \['calm', 'stuck'\]"):
        loop.build({"case": 3})
    # a loop without cases has no parameter 'case'
    plain = Loop(paper.model(), **paper.TRUTH, **paper.PARAMETERS)
    assert "case" not in plain.names()
    with pytest.raises(ParameterError, match="'case' parameter of Loop needs 'cases'"):
        Loop(paper.model(), case=1, **paper.TRUTH, **paper.PARAMETERS)
