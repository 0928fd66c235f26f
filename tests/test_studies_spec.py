"""Study files: good ones load, bad ones are refused naming the offending key."""

import textwrap

import numpy as np
import pytest

from hysteresis_ftc.studies.sweep import (LocalSensitivity, Morris, OneAtATime, SpecError,
                                          load_study)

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
     r"key 'simulation\.t_final' must be a number > 0; got 'ten'"),
    (GOOD.replace("t_final = 2.0", "t_final = -2.0"),
     r"key 'simulation\.t_final' must be a number > 0; got -2\.0"),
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
