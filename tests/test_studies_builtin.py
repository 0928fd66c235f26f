"""The built-in studies: their files load, and each runs and plots on a tiny horizon."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

import hysteresis_ftc.studies as studies
from hysteresis_ftc.studies import actuator_lag, adaptation_gain, case3_robustness, gain_readings
from hysteresis_ftc.studies.sweep import load_study

SPECS = sorted((Path(studies.builtin.__file__).parent / "specs").glob("*.toml"))
TINY = dict(t_final=0.05, n_points=11, engine="serial", progress=False)


@pytest.mark.parametrize("path", SPECS, ids=[p.stem for p in SPECS])
def test_every_builtin_study_file_loads(path):
    study = load_study(path)
    assert study.name == path.stem
    assert len(study.runs()) >= 7


def test_adaptation_gain_sweeps_five_decades_of_gamma():
    result = adaptation_gain.run(parameters={"adaptation.Gamma": [5e-4, 5e-2]}, **TINY)
    assert list(result.table["adaptation.Gamma"]) == [5e-4, 5e-2]
    # Theory, item 4's floor (theta - a_hat) max phi_1 / c_1, at a_hat = 1.5
    assert adaptation_gain.predicted_floor([1.5]) == pytest.approx([0.5 * 2 / 60])
    ax = adaptation_gain.plot(result)
    assert ax.get_xscale() == "log"
    plt.close(ax.figure)


def test_gain_readings_cover_three_cases_and_three_readings():
    result = gain_readings.run(**TINY)
    t = result.table
    assert sorted(zip(t["case"], t["gain"])) == sorted(
        (c, g) for c in (1, 2, 3) for g in ("literal", "bounded", "polynomial"))
    assert {"max_abs_e_t0.01", "max_abs_e_t0.025", "max_abs_e_t0.05"} <= set(t.columns)
    # the windows are nested in time: the last one's max equals max_abs_e_final's
    # over the same final stretch (window = T / 10 here, metrics window 1 s = all)
    assert np.all(t["max_abs_e_t0.05"] <= t["max_abs_e_final"] + 1e-15)
    plt.close(gain_readings.plot(result).figure)


def test_actuator_lag_deviation_shrinks_with_tau():
    result = actuator_lag.run(parameters={"lag.tau": [1e-3, 1e-2]}, **TINY)
    dev = result.table.set_index("lag.tau")["dev_y"]
    assert 0 < dev[1e-3] < dev[1e-2]
    plt.close(actuator_lag.plot(result).figure)


def test_case3_robustness_screens_then_ranks():
    result = case3_robustness.run(design={"trajectories": 2}, sobol_n=2, top=2, **TINY)
    assert len(result.morris.table) == 2 * (12 + 1)
    assert len(result.selected) == 2
    assert set(result.sobol.parameters) == set(result.selected)
    axes = case3_robustness.plot(result)
    plt.close(axes[0].figure)


@pytest.mark.slow
def test_controller_comparison_separates_the_sign_from_the_smooth_controllers():
    from hysteresis_ftc.studies import controller_comparison

    controllers = ["paper", "nominal", "no_high_gain", "sign_bounds", "sign_robust",
                   "sign_robust_layer", "dynamic_surface", "command_filtered",
                   "prescribed_performance", "nussbaum"]
    result = controller_comparison.run(
        t_final=1.5, n_points=15001, engine="serial", progress=False,
        parameters={"controller": controllers, "failures": ["case1"],
                    "actuators": ["bouc_wen"]})
    t = controller_comparison.table(result)
    assert list(t.index) == controllers
    assert (t["ok"] == 1).all()
    # the pure sign slides and switches at the grid's limit after the first
    # second; the smooth controllers and the boundary layer reverse a few times
    assert t.loc["sign_robust", "chattering_u1"] > 1000
    assert (t.drop(index="sign_robust")["chattering_u1"] < 50).all()
    assert (t["floor_max"] < 0.1).all()
    # the funnel holds (a margin in (0, 1]) and is recorded for its controller only
    assert 0.0 < t.loc["prescribed_performance", "funnel_margin_min"] <= 1.0
    assert t.drop(index="prescribed_performance")["funnel_margin_min"].isna().all()
    assert (t["effort_median"] > 0).all() and (t["transient_max"] < 0.1).all()
    axes = controller_comparison.plot(result)
    plt.close(axes[0].figure)
