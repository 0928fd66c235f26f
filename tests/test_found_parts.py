"""Every part found in its folder works everywhere the toolbox takes such a part.

A hysteresis model is a module of ``hysteresis_ftc/blocks/actuators``, a
controller one of ``.../controllers``, a failure pattern one of
``hysteresis_ftc/failures``; each is found by being there. These tests run
over whatever is found, so a new module is checked in the closed loop, in
study files, in sensing and in the failure machinery without a line added
here. The loops are short: the point is that each part is taken, and that
what it gives is finite and where the part says it is (the models'
operators are checked against exact references in their own tests).
"""

import math
import tomllib

import numpy as np
import pytest

import hysteresis_ftc as hf
from hysteresis_ftc import blocks, failures
from hysteresis_ftc.studies.sweep import load_study, parse_spec
from hysteresis_ftc.systems import closed_loop, paper

MODELS = sorted(blocks.ACTUATOR_MODELS)
CONTROLLERS = sorted(blocks.CONTROLLERS)
KINDS = sorted(failures.KINDS)


def actuator(name, j):
    fn = blocks.ACTUATOR_MODELS[name]
    return fn(name=f"actuator{j + 1}", **blocks.actuators.EXAMPLES[name])


def paper_loop(**kw):
    kw = {**paper.TRUTH, **paper.PARAMETERS, **kw}
    return closed_loop(paper.model(), **paper.case_keywords(kw, paper.model()))


@pytest.mark.parametrize("name", MODELS)
def test_every_model_drives_the_papers_loop(name):
    loop = paper_loop(actuators=[actuator(name, 0), actuator(name, 1)])
    r = hf.simulate(loop, 0.05, n_points=11)
    assert np.all(np.isfinite(r.outputs["y"])) and np.all(np.isfinite(r.outputs["u[0]"]))
    assert r.time[-1] == pytest.approx(0.05)


def _table(example):
    """An inline TOML table of a model's example keywords."""
    def value(v):
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, (int, float)) else f'"{v}"'
    return ", ".join(f"{k} = {value(v)}" for k, v in example.items())


@pytest.mark.parametrize("name", MODELS)
def test_every_model_is_named_in_a_study_file(name):
    example = _table(blocks.actuators.EXAMPLES[name])
    spec = parse_spec(tomllib.loads(f"""
[study]
name = "found-{name}"
design = "oat"
outputs = ["ise"]
[loop]
case = 1
actuators = {{ model = "{name}"{", " + example if example else ""} }}
[simulation]
t_final = 0.05
n_points = 11
[parameters]
"adaptation.Gamma" = {{ low = 5e-4, high = 5e-4, num = 1 }}
"""))
    study = load_study(spec)
    system = study.loop._system
    acts = {s.name: s for s in system.syslist if s.name.startswith("actuator")}
    assert hf.declare.block_info(acts["actuator1"]).factory == \
        blocks.ACTUATOR_MODELS[name].__name__
    result = study.run(engine="serial", progress=False)
    assert list(result.table["status"]) == ["ok"]


@pytest.mark.parametrize("name", MODELS)
def test_every_model_is_sensed(name):
    from hysteresis_ftc.sensing import actuated_plant, simulate_sampled

    loop = paper_loop(actuators=[actuator(name, 0), actuator(name, 1)], lag=1e-3)
    process = actuated_plant(loop)
    assert process.nstates == loop.nstates - 4  # without the controller's estimates
    r = simulate_sampled(loop, 0.01, Ts=1e-3)
    assert np.all(np.isfinite(r.outputs["v[0]"]))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_closes_the_papers_loop(name):
    fn = blocks.CONTROLLERS[name]
    example = dict(blocks.controllers.EXAMPLES[name])
    ctrl = fn(paper.model(), name="controller", **example)
    jumps = hf.declare.block_info(ctrl).discontinuous  # a pure sign needs a lag, RK4
    loop = closed_loop(paper.model(), controller=ctrl, a=paper.TRUTH["a"],
                       b=paper.TRUTH["b"], x0=paper.PARAMETERS["x0"],
                       lag=1e-3 if jumps else None)
    method = dict(method="RK4", max_step=1e-4) if jumps else {}
    r = hf.simulate(loop, 0.02, n_points=11, **method)
    assert np.all(np.isfinite(r.outputs["e"]))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_is_named_in_a_study_file(name):
    from hysteresis_ftc.studies.sweep._objects import controller_from_spec

    block = controller_from_spec({"model": name, **blocks.controllers.EXAMPLES[name]},
                                 paper.model())
    assert block.name == "controller"
    assert hf.declare.block_info(block).factory == blocks.CONTROLLERS[name].__name__


def failure(kind):
    return failures.from_spec({"kind": kind, **failures.EXAMPLES[kind]})


@pytest.mark.parametrize("kind", KINDS)
def test_every_failure_switches_as_it_declares(kind):
    f = failure(kind)
    assert isinstance(f, failures.Failure) and f.describe()
    sw = blocks.failure_switch(name="failure1", failure=f)
    pieces = failures.segments(f)
    assert pieces and all(s < e for s, e, _ in pieces)
    for start, end, acting in pieces:
        t = start + 0.5 * (min(end, start + 1.0) - start)
        rho = acting.effectiveness
        if acting.drift is not None:
            expr, sym = acting.drift
            rho *= float(expr.subs(sym, t))
        u = float(sw.output(t, [], [3.0])[0])
        assert u == pytest.approx(rho * 3.0 + acting.stuck_value, rel=1e-12, abs=1e-12)
    before = min(s for s, _, _ in pieces) - 0.5
    if before > 0:
        assert float(sw.output(before, [], [3.0])[0]) == 3.0


@pytest.mark.parametrize("kind", KINDS)
def test_every_failure_has_study_names_that_round_trip(kind):
    f = failure(kind)
    entries = failures.failure_entries(f)
    assert entries
    for name, value, _ in entries:
        changed = failures.with_failure_entry(f, name, value + 0.25)
        assert dict((n, v) for n, v, _ in failures.failure_entries(changed))[name] == \
            pytest.approx(value + 0.25)


@pytest.mark.parametrize("kind", KINDS)
def test_every_failure_in_the_loop_and_assumption_2(kind):
    f = failure(kind)
    loop = paper_loop(failures=[f, None])
    r = hf.simulate(loop, 0.05, n_points=11)
    assert np.all(np.isfinite(r.outputs["e"]))
    if f.stuck:
        with pytest.raises(ValueError, match="Assumption 2"):
            paper_loop(failures=[f, failure(kind)])
    else:
        paper_loop(failures=[f, failure(kind)])


@pytest.mark.parametrize("kind", KINDS)
def test_every_failure_has_a_detector_truth(kind):
    from hysteresis_ftc.sensing import detection_report

    class Response:
        time = np.array([0.0, 10.0])
        outputs = {"status[0]": np.array([0.0, 0.0]),
                   "detected_at[0]": np.array([math.nan, math.nan])}

    report = detection_report(Response(), [failure(kind)])
    assert report["actuators"][0]["truth"] == failure(kind).diagnosis
