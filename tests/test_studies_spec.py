"""Study files: good ones load, bad ones are refused naming the offending key."""

import re
import textwrap

import _sweep_helpers as H
import numpy as np
import pytest

from hysteresis_ftc import blocks, failures
from hysteresis_ftc.studies.sweep import LocalSensitivity, Morris, OneAtATime, SpecError, load_study

GOOD = """
[study]
name = "gamma"
design = "oat"
outputs = ["ise"]

[loop]
case = 1
gain = "bounded"
[loop.set]
"lag.tau" = 0.001

[simulation]
t_final = 2.0
n_points = 201
rtol = 1e-7

[parameters]
"adaptation.Gamma" = { low = 1e-4, high = 1.0, num = 5, scale = "log" }
"controller.c[0]" = [30.0, 60.0]

[engine]
name = "serial"
"""


def write(tmp_path, text):
    path = tmp_path / "study.toml"
    path.write_text(textwrap.dedent(text))
    return path


def test_a_good_file_loads(tmp_path):
    study = load_study(write(tmp_path, GOOD))
    assert isinstance(study.design, OneAtATime)
    np.testing.assert_allclose(study.design.values["adaptation.Gamma"],
                               [1e-4, 1e-3, 1e-2, 1e-1, 1.0], rtol=1e-12)
    assert study.loop.nominal("lag.tau") == 0.001
    assert study.t_final == 2.0 and study.n_points == 201
    assert study.solver_options()["rtol"] == 1e-7
    assert study.spec()["engine"] == {"name": "serial"}


def test_global_and_local_designs_load(tmp_path):
    morris = load_study(write(tmp_path, """
        [study]
        name = "m"
        design = "morris"
        [loop]
        case = 3
        [design]
        trajectories = 3
        seed = 7
        [parameters]
        "actuator1.chi1" = { low = 0.5, high = 1.5 }
        "failure2.value" = [20.0, 60.0]
        """))
    assert isinstance(morris.design, Morris)
    assert morris.design.bounds == {"actuator1.chi1": (0.5, 1.5),
                                    "failure2.value": (20.0, 60.0)}
    assert (morris.design.trajectories, morris.design.seed) == (3, 7)
    local = load_study(write(tmp_path, """
        [study]
        name = "l"
        design = "local"
        [loop]
        case = 1
        [parameters]
        "adaptation.Gamma" = "loop"
        "controller.c[0]" = 50.0
        """))
    assert isinstance(local.design, LocalSensitivity)
    assert local.design.at == {"controller.c[0]": 50.0}


BAD = [
    ("[studies]\nname = 'x'\n", r"key 'studies' is not a known key"),
    (GOOD.replace('name = "gamma"', 'name = "gamma"\ncolour = "red"'),
     r"key 'study\.colour' is not a known key of \[study\]"),
    (GOOD.replace('design = "oat"', 'design = "sobl"'),
     r"key 'study\.design' must be one of 'oat', 'grid'"),
    (GOOD.replace("t_final = 2.0", 't_final = "ten"'),
     r"key 'simulation\.t_final' must be a finite float > 0(\.0)?; got 'ten'"),
    (GOOD.replace("t_final = 2.0", "t_final = -2.0"),
     r"key 'simulation\.t_final' must be a finite float > 0(\.0)?; got -2\.0"),
    (GOOD.replace("n_points = 201", "n_points = 2.5"),
     r"key 'simulation\.n_points' must be an integer >= 2"),
    (GOOD.replace("case = 1", "case = 4"), r"key 'loop\.case' must be 1, 2 or 3"),
    (GOOD.replace('gain = "bounded"', 'gain = "exp"'), r"key 'loop\.gain' must be one of"),
    (GOOD.replace('"controller.c[0]" = [30.0, 60.0]', '"controller.c[7]" = [30.0]'),
     r"key 'parameters\.\"controller\.c\[7\]\"' is not a parameter of the loop.*"
     r"Valid names: .*controller\.c\[1\]"),
    (GOOD.replace('"controller.c[0]" = [30.0, 60.0]', '"actuator1.chi1" = [1.0, -1.0]'),
     r"key 'parameters\.\"actuator1\.chi1\"' has a value outside its domain.*"
     r"'chi1' parameter of bouc_wen_actuator"),
    (GOOD.replace('"lag.tau" = 0.001', '"lag.tau" = -1.0'),
     r"key 'loop\.set\.\"lag\.tau\"' is not usable"),
    (GOOD.replace("num = 5,", ""), r"key 'parameters\.\"adaptation\.Gamma\"\.num' is required"),
    (GOOD.replace("low = 1e-4", "low = -1e-4"),
     r"key 'parameters\.\"adaptation\.Gamma\"\.low' and 'high' must be > 0 for a log range"),
    (GOOD.replace('name = "serial"', 'name = "spark"'), r"key 'engine\.name' must be one of"),
    (GOOD.replace("[engine]", "[metrics]\nfunctions = ['nomodule:f']\n[engine]"),
     r"key 'metrics\.functions\[0\]' is not usable"),
    (GOOD.replace('design = "oat"', 'design = "sobol"')
     .replace('"adaptation.Gamma" = { low = 1e-4, high = 1.0, num = 5, scale = "log" }\n', "")
     .replace('[30.0, 60.0]', '[30.0, 60.0]\n[design]\nn = 12'),
     r"key 'design\.n' must be a power of 2"),
    (GOOD.replace('design = "oat"', 'design = "morris"'),
     r"key 'parameters\.\"adaptation\.Gamma\"\.num' is not a known key"),
    (GOOD.replace("[study]\n", "[study\n"), r"key '<file>' is not valid TOML"),
    (GOOD.replace('[loop]\ncase = 1\n', '[loop]\n'),
     r"key 'loop\.case' or 'loop\.factory' is required"),
]


@pytest.mark.parametrize("text, match", BAD, ids=[m[:40] for _, m in BAD])
def test_a_bad_file_is_refused_naming_the_key(tmp_path, text, match):
    with pytest.raises(SpecError, match=match):
        load_study(write(tmp_path, text))


def test_a_missing_file_is_reported(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_study(tmp_path / "nope.toml")


@pytest.mark.parametrize("rng", [
    '{ low = 1.0, high = 1e-4, num = 5 }',                  # descending: list the values
    '{ low = 1.0, high = 1e-4, num = 5, scale = "log" }',
    '{ low = 0.1, high = 0.1, num = 3 }',                   # three identical runs
])
def test_a_range_from_high_to_low_is_refused_before_any_run(tmp_path, rng):
    text = GOOD.replace('{ low = 1e-4, high = 1.0, num = 5, scale = "log" }', rng)
    with pytest.raises(SpecError, match=r"key 'parameters\.\"adaptation\.Gamma\"\.low' "
                                        r"must be below 'high' \(a range runs from low up "
                                        r"to high; list the values for another order\)"):
        load_study(write(tmp_path, text))


def test_a_range_of_one_value_may_have_low_equal_to_high(tmp_path):
    text = GOOD.replace('{ low = 1e-4, high = 1.0, num = 5, scale = "log" }',
                        '{ low = 0.1, high = 0.1, num = 1 }')
    assert load_study(write(tmp_path, text)).design.values["adaptation.Gamma"] == [0.1]


# --------------------------------------------------------------------------
# Actuator models, failures and alternatives in a study file.
# --------------------------------------------------------------------------

from hysteresis_ftc.declare import block_info  # noqa: E402
from hysteresis_ftc.failures import Drifting, Intermittent, PartialLoss, Stuck  # noqa: E402
from hysteresis_ftc.studies.sweep import load_spec  # noqa: E402
from hysteresis_ftc.studies.sweep._provenance import run_fingerprint  # noqa: E402

MODELS = """
[study]
name = "models"
design = "grid"
outputs = ["max_abs_e_final"]

[loop]
case = 3
{loop}

[simulation]
t_final = 0.2
n_points = 21

[parameters]
{parameters}
"""


def models_study(loop, parameters='"controller.c[0]" = [60.0]'):
    return load_study(load_spec(_toml(MODELS.format(loop=loop, parameters=parameters)))[0])


def _toml(text):
    import tomllib
    return tomllib.loads(text)


def _blocks(loop, values=None):
    return {s.name: s for s in loop.build(values or {}).syslist}


def test_a_study_file_chooses_the_actuator_model_for_all_or_each():
    one = models_study('actuators = { model = "backlash_like", alpha = 2.0, c = 3.0, '
                       'B1 = 0.3 }')
    b = _blocks(one.loop)
    assert all(block_info(b[f"actuator{j}"]).factory == "backlash_like_actuator"
               for j in (1, 2))
    assert block_info(b["actuator2"]).params["alpha"] == 2.0
    assert "actuator1.alpha" in one.loop.names() and "actuators.c" in one.loop.names()
    each = models_study('actuators = [ { model = "bouc_wen", chi1 = 2.0 }, '
                        '{ model = "prandtl_ishlinskii", p0 = 0.5, thresholds = [0.5, 1.5], '
                        'weights = [0.25, 0.25] } ]')
    b = _blocks(each.loop)
    assert block_info(b["actuator1"]).params["chi1"] == 2.0
    assert block_info(b["actuator2"]).factory == "prandtl_ishlinskii_actuator"
    assert "actuator2.thresholds[1]" in each.loop.names()


def test_a_study_file_names_a_model_of_ones_own_by_module_and_function():
    study = models_study('actuators = { model = "hysteresis_ftc.blocks:bouc_wen_actuator", '
                         'chi1 = 3.0 }')
    assert block_info(_blocks(study.loop)["actuator1"]).params["chi1"] == 3.0


def test_a_study_file_writes_every_kind_of_failure():
    study = models_study(
        'failures = [ [ { kind = "PartialLoss", at = 1.0, rho = 0.5 }, '
        '{ kind = "Drifting", at = 2.0, rho = "0.5 * exp(-(t - 2))" } ], '
        '{ kind = "Intermittent", until = 4.0, failure = { kind = "Stuck", at = 3.0, '
        'value = 7.0 } } ]')
    b = _blocks(study.loop)
    f1 = block_info(b["failure1"]).params["failure"]
    f2 = block_info(b["failure2"]).params["failure"]
    assert f1[0] == PartialLoss(at=1.0, rho=0.5) and isinstance(f1[1], Drifting)
    assert f2 == Intermittent(Stuck(at=3.0, value=7.0), until=4.0)
    healthy = models_study('failures = ["none", "none"]')
    assert block_info(_blocks(healthy.loop)["failure1"]).params["failure"] is None


def test_alternatives_in_a_study_file_are_varied_by_name():
    study = models_study(
        '[loop.choices.actuators]\nbouc_wen = { model = "bouc_wen" }\n'
        'backlash = { model = "backlash_like", alpha = 1.0, c = 3.1635, B1 = 0.345 }\n'
        '[loop.choices.failures]\nnone = ["none", "none"]\n'
        'stuck = [{ kind = "Stuck", at = 0.1, value = 45.0 }, "none"]',
        parameters='actuators = ["bouc_wen", "backlash"]\nfailures = ["none", "stuck"]')
    result = study.run(engine="serial", progress=False)
    assert list(result.table["status"]) == ["ok"] * 4
    assert sorted(zip(result.table["actuators"], result.table["failures"])) == [
        ("backlash", "none"), ("backlash", "stuck"), ("bouc_wen", "none"),
        ("bouc_wen", "stuck")]


@pytest.mark.parametrize("loop, key, pattern", [
    ('actuators = { model = "preisach" }', "loop.actuators",
     re.escape(f"must be one of {sorted(blocks.ACTUATOR_MODELS)}")),
    ('actuators = { chi1 = 1.0 }', "loop.actuators", r"a table with a 'model' key"),
    ('actuators = { model = "bouc_wen", chi3 = 1.0 }', "loop.actuators",
     r"unexpected keyword argument 'chi3'"),
    ('actuators = { model = "backlash_like", alpha = 1.0, c = 1.0, B1 = 2.0 }',
     "loop.actuators", r"'B1' parameter of backlash_like_actuator must be less than c"),
    ('actuators = [ { model = "bouc_wen" } ]', "loop.actuators", r"m = 2 tables"),
    ('failures = [ { kind = "Broken", at = 1.0 }, "none" ]', "loop.failures",
     re.escape(f"kind is one of {sorted(failures.KINDS)}")),
    ('failures = [ { kind = "Stuck", at = -1.0 }, "none" ]', "loop.failures",
     r"'at' parameter of Stuck must be a finite float >= 0"),
    ('failures = ["none"]', "loop.failures", r"m = 2 entries"),
    ('[loop.choices.actuators]\nx = { model = "nope" }', "loop.choices.actuators.x",
     r"is not usable"),
])
def test_a_bad_actuator_or_failure_names_its_key(loop, key, pattern):
    with pytest.raises(SpecError, match=re.escape(f"key {key!r}") + ".*" + pattern):
        models_study(loop)


def test_the_fingerprint_covers_the_actuator_model_and_its_parameters():
    def fp(loop):
        return run_fingerprint(load_spec(_toml(MODELS.format(
            loop=loop, parameters='"controller.c[0]" = [60.0]')))[0])

    a = fp('actuators = { model = "backlash_like", alpha = 1.0, c = 3.0, B1 = 0.3 }')
    assert a == fp('actuators = { model = "backlash_like", alpha = 1.0, c = 3.0, B1 = 0.3 }')
    assert a != fp('actuators = { model = "backlash_like", alpha = 2.0, c = 3.0, B1 = 0.3 }')
    assert a != fp('actuators = { model = "bouc_wen" }')


# --------------------------------------------------------------------------
# The controller and the lag of a study file.
# --------------------------------------------------------------------------

SIGN_LAYER = ('lag = 0.001\ncontroller = { model = "sign_robust", Gamma = 0.0005, '
              'boundary_layer = 0.01 }')


def test_a_study_file_gives_the_controller_and_varies_its_own_parameters():
    study = models_study(SIGN_LAYER, '"controller.K0" = [10.0, 50.0]')
    assert {"controller.K0", "controller.boundary_layer"} <= set(study.loop.names())
    b = _blocks(study.loop, {"controller.K0": 7.0, "adaptation.Gamma": 0.01})
    params = block_info(b["controller"]).params
    assert block_info(b["controller"]).factory == "sign_robust_controller"
    assert params["K0"] == 7.0 and params["boundary_layer"] == 0.01
    # one Gamma serves the tuning functions and the update laws
    assert params["Gamma"][0][0] == 0.01
    assert block_info(b["adaptation"]).params["Gamma"][0][0] == 0.01
    assert block_info(b["lag1"]).params["tau"] == 0.001
    result = study.run(engine="serial", progress=False)
    assert list(result.table["status"]) == ["ok", "ok"]


def test_a_study_file_varies_the_controller_by_name():
    study = models_study(
        '[loop.choices.controller]\npaper = { model = "backstepping", Gamma = 0.0005 }\n'
        'nominal = { model = "nominal", a_hat0 = [1.5], k_hat0 = [0.4, 0.0, 0.0] }\n'
        'no_high_gain = { model = "no_high_gain", Gamma = 0.0005 }',
        parameters='controller = ["paper", "nominal", "no_high_gain"]')
    built = {name: _blocks(study.loop, {"controller": name})
             for name in ("paper", "nominal", "no_high_gain")}
    assert "adaptation" not in built["nominal"]
    assert block_info(built["no_high_gain"]["controller"]).factory == \
        "no_high_gain_controller"
    result = study.run(engine="serial", progress=False)
    assert sorted(result.table["controller"]) == ["no_high_gain", "nominal", "paper"]
    assert set(result.table["status"]) == {"ok"}


@pytest.mark.parametrize("loop, key, pattern", [
    ('controller = { model = "pid" }', "loop.controller", r"must be one of \['backstepping'"),
    ('controller = 3', "loop.controller", r"must be a table"),
    ('controller = { model = "nominal", Gamma = 1.0 }', "loop.controller",
     r"unexpected keyword argument 'Gamma'"),
    ('controller = { model = "sign_robust", K0 = -1.0 }', "loop.controller",
     r"'K0' parameter of sign_robust_controller"),
    ('controller = { model = "sign_robust", Gamma = 0.0005 }', "loop.controller",
     r"'lag' parameter of closed_loop .*Dirac"),
    ('lag = -1.0', "loop.lag", r"must be a number > 0"),
    ('lag = "fast"', "loop.lag", r"must be a number"),
])
def test_a_bad_controller_or_lag_names_its_key(loop, key, pattern):
    with pytest.raises(SpecError, match=re.escape(f"key {key!r}") + ".*" + pattern):
        models_study(loop, '"plant.a[0]" = [2.0]')


def test_discontinuous_solver_options_apply_to_the_pure_sign_runs_only():
    study = models_study(
        'lag = 0.001\n[loop.choices.controller]\n'
        'paper = { model = "backstepping", Gamma = 0.0005 }\n'
        'sign = { model = "sign_robust", Gamma = 0.0005, K0 = 50.0 }\n'
        '[simulation.discontinuous]\nmethod = "RK4"\nmax_step = 1e-5\nmax_steps = 100000',
        parameters='controller = ["paper", "sign"]')
    from hysteresis_ftc.studies.sweep._study import run_solver
    solver = study.solver_options()
    assert solver["discontinuous"] == {"method": "RK4", "max_step": 1e-5,
                                       "max_steps": 100000}
    sign = run_solver(solver, study.loop.build({"controller": "sign"}))
    smooth = run_solver(solver, study.loop.build({"controller": "paper"}))
    assert sign["method"] == "RK4" and sign["max_step"] == 1e-5
    assert sign["driver"] == "rk4"  # its own driver, the compiled kernel
    assert "method" not in smooth and "discontinuous" not in smooth
    assert smooth["driver"] == "auto"
    result = study.run(engine="serial", progress=False)
    assert list(result.table["status"]) == ["ok", "ok"]


def test_a_discontinuous_method_takes_its_driver_from_cvode():
    """The runs that get a method leave the CVODE driver the other runs keep
    (simulate refuses a method on CVODE): RK4 for its own driver, another
    method for solve_ivp's."""
    from hysteresis_ftc.studies.sweep._study import run_solver
    data = _toml(MODELS.format(
        loop='lag = 0.001\n[loop.choices.controller]\n'
             'paper = { model = "backstepping", Gamma = 0.0005 }\n'
             'sign = { model = "sign_robust", Gamma = 0.0005, K0 = 50.0 }',
        parameters='controller = ["paper", "sign"]'))
    data["simulation"].update(driver="cvode",
                              discontinuous={"method": "RK4", "max_step": 1e-5})
    study = load_study(load_spec(data)[0])
    solver = study.solver_options()
    sign = run_solver(solver, study.loop.build({"controller": "sign"}))
    smooth = run_solver(solver, study.loop.build({"controller": "paper"}))
    assert (sign["driver"], sign["method"]) == ("rk4", "RK4")
    assert smooth["driver"] == "cvode" and "method" not in smooth
    solver["discontinuous"] = {"method": "Radau"}
    sign = run_solver(solver, study.loop.build({"controller": "sign"}))
    assert (sign["driver"], sign["method"]) == ("input_output_response", "Radau")


@pytest.mark.parametrize("table, key, pattern", [
    ('[simulation.discontinuous]\nmethod = "Euler"', "simulation.discontinuous.method",
     "must be None or one of"),
    ('[simulation.discontinuous]\nstep = 1e-5', "simulation.discontinuous.step",
     "is not a known key"),
    ('[simulation.discontinuous]\nmax_step = -1.0', "simulation.discontinuous.max_step",
     "must be a finite float > 0"),
])
def test_bad_discontinuous_solver_options_name_their_key(table, key, pattern):
    with pytest.raises(SpecError, match=re.escape(f"key {key!r}") + ".*" + pattern):
        models_study(table, '"plant.a[0]" = [2.0]')


def test_a_study_file_refuses_a_method_on_the_cvode_driver_naming_the_key():
    data = _toml(MODELS.format(loop="", parameters='"plant.a[0]" = [2.0]'))
    data["simulation"].update(driver="cvode", method="Radau")
    with pytest.raises(SpecError, match=re.escape("key 'simulation.method'") + ".*CVODE"):
        load_spec(data)


def test_study_refuses_a_method_on_the_cvode_driver_before_any_run():
    from hysteresis_ftc.studies.sweep import Grid, Loop, Study
    for solver in ({"driver": "cvode", "method": "Radau"},
                   {"discontinuous": {"driver": "cvode", "method": "RK4", "max_step": 1e-5}}):
        with pytest.raises(ValueError, match="The 'solver' parameter of Study gives .* "
                                             "simulate refuses: The 'method' parameter of "
                                             "simulate must be None with driver='cvode'"):
            Study(Loop.paper(1), Grid({"plant.a[0]": [2.0]}), solver=solver)


def test_study_refuses_a_bad_discontinuous_solver_naming_it():
    from hysteresis_ftc.studies.sweep import Grid, Loop, Study
    for bad in ({"step": 1e-5}, "RK4", {"discontinuous": {}}):
        with pytest.raises(ValueError, match="The 'solver' parameter of Study takes as "
                           "'discontinuous' a dict"):
            Study(Loop.paper(1), Grid({"plant.a[0]": [2.0]}),
                  solver={"discontinuous": bad})


# --------------------------------------------- issue 23, item 4: a file checked whole
TINY = H.CASE1_STUDY

ISSUE_23 = {
    "latin-1": (TINY.replace('"tiny"', '"tiné"').encode("latin-1"),
                r"key '<file>' is not UTF-8 text: the byte 0xe9 at line 3, column 12 "
                r"\(invalid continuation byte\)"),
    "utf-16": (TINY.encode("utf-16"), r"key '<file>' is UTF-16 text \(it starts with a "
                                      r"UTF-16 byte-order mark\); a study file is UTF-8"),
    "gain p=-1": (TINY.replace("case = 1", 'case = 1\ngain = { name = "polynomial", p = -1 }'),
                  r"key 'loop\.gain\.p' must be a finite float > 1(\.0)?; got -1"),
    "gain k=0": (TINY.replace("case = 1", 'case = 1\ngain = { name = "constant", k = 0 }'),
                 r"key 'loop\.gain\.k' is not a parameter of the 'constant' gain, whose "
                 r"parameter is 'g'"),
    "gain k=-1": (TINY.replace("case = 1", 'case = 1\ngain = { name = "bounded", k = -1 }'),
                  r"key 'loop\.gain\.k' must be a finite float > 0(\.0)?; got -1"),
    "set = 5": (TINY.replace("case = 1", "case = 1\nset = 5"),
                r"key 'loop\.set' must be a table of parameter names and values; got 5"),
    "num = 10**12": (TINY.replace("[0.0005, 0.05]", "{ low = 1e-4, high = 1.0, "
                                                     "num = 1000000000000 }"),
                     r"key 'parameters' asks for 1,000,000,000,000 runs, more than this "
                     r"machine can hold: .* of results in memory"),
    "num = 1e18": (TINY.replace("[0.0005, 0.05]", "{ low = 1e-4, high = 1.0, num = 1e18 }"),
                   r"key 'parameters\.\"adaptation\.Gamma\"\.num' must be an integer >= 1; "
                   r"got 1e\+18"),
    "sobol n = 2^40": (TINY.replace('"oat"', '"sobol"').replace(
        "[0.0005, 0.05]", "[0.0005, 0.05]\n[design]\nn = 1099511627776"),
        r"key 'design' asks for 3,298,534,883,328 runs, more than this machine can hold"),
    "morris levels = 1": (TINY.replace('"oat"', '"morris"').replace(
        "[0.0005, 0.05]", "[0.0005, 0.05]\n[design]\nlevels = 1"),
        r"key 'design\.levels' must be an integer >= 2; got 1"),
    "morris levels = 5": (TINY.replace('"oat"', '"morris"').replace(
        "[0.0005, 0.05]", "[0.0005, 0.05]\n[design]\nlevels = 5"),
        r"key 'design\.levels' must be an even integer >= 2"),
    "morris trajectories = 10**8": (TINY.replace('"oat"', '"morris"').replace(
        "[0.0005, 0.05]", "[0.0005, 0.05]\n[design]\ntrajectories = 100000000"),
        r"key 'design' asks for 200,000,000 runs, more than this machine can hold"),
    "RK4 without max_step": (TINY.replace("n_points = 11", 'n_points = 11\nmethod = "RK4"'),
                             r"key 'simulation\.max_step' is required: it must be the fixed "
                             r"step \(a finite float > 0\) with method='RK4'"),
    "n_points = 10**18": (TINY.replace("n_points = 11", "n_points = 1000000000000000000"),
                          r"key 'simulation\.n_points' must be an integer >= 2 whose output "
                          r"grid fits in memory: at most [\d,]+ points of \d+ signals on this "
                          r"machine"),
    "a broken factory": (TINY.replace("case = 1", 'factory = "nomodule:loop"'),
                         r"key 'loop\.factory' is not usable: The loop factory "
                         r"'nomodule:loop' cannot be imported"),
    "n given to oat": (TINY + "[design]\nn = 4\n",
                       r"key 'design\.n' is not a known key of \[design\]; \[design\] takes "
                       r"no keys for the 'oat' design"),
    "a list as model": (TINY.replace("case = 1", 'case = 1\nactuators = { model = '
                                                 '["bouc_wen"] }'),
                        r"key 'loop\.actuators' is not usable: the actuator model must be one "
                        r"of .* \(a string\); got \['bouc_wen'\]"),
    "a bad Drifting rho": (TINY.replace("case = 1", 'case = 1\nfailures = [ { kind = '
                                                    '"Drifting", rho = "0.5 + " }, "none" ]'),
                           r"key 'loop\.failures' is not usable: the drifting effectiveness "
                           r"rho = '0\.5 \+ ' is not an expression of t \(SyntaxError: "
                           r"invalid syntax"),
    "a factory's gain": (TINY.replace("case = 1", 'factory = "_sweep_helpers:tiny_loop"\n'
                                                  'gain = "polynomial"'),
                         r"key 'loop\.gain' is the gain of the paper's loop \(loop\.case\) and "
                         r"does not act on a loop\.factory's Loop"),
    "outputs = []": (TINY.replace('design = "oat"', 'design = "oat"\noutputs = []'),
                     r"key 'study\.outputs' must name at least one metric"),
    "workers = 10**6": (TINY + '[engine]\nworkers = 1000000\n',
                        r"key 'engine\.workers' must be an integer >= 1 that this machine can "
                        r"hold: 1,000,000 workers would take about"),
    "a scheduler for joblib": (TINY + '[engine]\nname = "joblib"\nscheduler = "tcp://h:1"\n',
                               r"key 'engine\.scheduler' is only used by the 'dask' engine"),
    "a nan in a list": (TINY.replace("[0.0005, 0.05]", "[0.0005, nan]"),
                        r"key 'parameters\.\"adaptation\.Gamma\"\[1\]' must be a finite number "
                        r"or a string; got nan"),
}


@pytest.mark.parametrize("text, match", ISSUE_23.values(), ids=list(ISSUE_23))
def test_the_files_of_issue_23_are_refused_in_one_line_naming_the_key(tmp_path, text,
                                                                      match):
    path = tmp_path / "study.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(SpecError, match=match) as info:
        load_study(path)
    assert "\n" not in str(info.value)


def test_a_utf8_byte_order_mark_is_read_as_the_file(tmp_path):
    path = tmp_path / "study.toml"
    path.write_bytes(b"\xef\xbb\xbf" + TINY.encode())
    assert load_study(path).name == "tiny"


def test_a_parameter_whose_values_make_the_same_loop_is_refused(monkeypatch):
    # every block records its parameters; one that no block takes up does not act
    from hysteresis_ftc.studies.sweep import _loop

    loop = _loop.Loop.paper(1)
    real = _loop.built_signature
    monkeypatch.setattr(_loop, "built_signature", lambda system: "same")
    import hysteresis_ftc.studies.sweep._study as study_module

    monkeypatch.setattr(study_module, "built_signature", lambda system: "same")
    with pytest.raises(SpecError, match=r"key 'parameters\.\"adaptation\.Gamma\"' does not "
                                        r"act on the loop: its values 0\.0005 and 0\.05 make "
                                        r"the same blocks"):
        load_study(_toml(TINY))
    monkeypatch.setattr(study_module, "built_signature", real)
    # and the real signature tells every parameter of the paper's loop apart
    base = real(loop.build({}))
    for name in loop.names():
        value = loop.nominal(name)
        if isinstance(value, float) and name not in ("case",):
            assert real(loop.build({name: value * 1.5 if value else 0.5})) != base, name


def _toml(text):
    import tomllib

    return tomllib.loads(text)


def test_check_says_how_large_a_study_is_within_seconds_without_running_it(tmp_path,
                                                                          capsys,
                                                                          monkeypatch):
    import time

    from hysteresis_ftc.cli import main
    from hysteresis_ftc.studies.sweep import _size

    # 16.9 GB of table: the memory free at the moment must not decide the test
    monkeypatch.setattr(_size, "available_memory", lambda: 64 * 10**9)

    path = tmp_path / "big.toml"
    path.write_text(TINY.replace('"oat"', '"grid"').replace('case = 1', 'factory = '
                    '"_sweep_helpers:tiny_loop"').replace(
        '"adaptation.Gamma" = [0.0005, 0.05]',
        '"controller.c[0]" = { low = 1.0, high = 3.0, num = 2000 }\n'
        '"plant.a[0]" = { low = 0.1, high = 1.0, num = 2000 }'))
    start = time.monotonic()
    assert main(["sweep", str(path), "--check"]) == 0
    took = time.monotonic() - start
    out = capsys.readouterr().out
    assert out.startswith("tiny: 4,000,000 runs of 11 points (about 9.68e+08 output values; ")
    assert out.strip().endswith("of table in memory); the study file is usable")
    assert took < 10, took  # the runs are not listed, let alone made
    assert not (tmp_path / "results").exists()
