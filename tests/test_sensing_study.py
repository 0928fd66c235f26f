"""The sampled-data study: a tiny sweep, its failure records, its plots."""

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from hysteresis_ftc.failures import Stuck
from hysteresis_ftc.sensing import failure_detector, simulate_sampled
from hysteresis_ftc.studies import sampled_data
from hysteresis_ftc.systems import paper


@pytest.fixture(scope="module")
def result():
    with np.errstate(all="ignore"):
        return sampled_data.run(case=2, t_final=0.3, settle=0.15, periods=(4e-3, 3e-2),
                                noise_levels=(1e-3,), timeout=60.0)


@pytest.mark.slow
def test_sweep_records_every_run_and_its_failures(result):
    table = result.table
    assert len(table) == 3 * 2
    assert set(table["configuration"]) == set(sampled_data.CONFIGURATIONS)
    fine = table[table["Ts"] == 4e-3]
    coarse = table[table["Ts"] == 3e-2]
    assert (fine["status"] == "ok").all()
    # with c = 60 and a gain near 50, a 30 ms hold loses the loop; the sweep
    # records it and goes on
    assert (coarse["status"] == "failed").all()
    assert coarse["message"].str.contains("Sampled-data simulation|cholesky|finite",
                                          regex=True).all()
    # tracking near the continuous loop's error floor (Theory, item 4)
    assert (fine["max_abs_e"] < 0.05).all()
    assert (fine["chattering"] > 0).all()
    workable = result.workable.set_index("configuration")
    assert (workable["largest_Ts"] == 4e-3).all()
    assert result.params["case"] == 2 and result.params["periods"] == [4e-3, 3e-2]


@pytest.mark.slow
def test_identified_actuators_are_reported_with_their_errors(result):
    ident = result.identification
    assert len(ident) == 2
    for row in ident:
        assert row["success"]
        for key in ("mu1", "mu2", "chi1", "chi2"):
            assert row[f"{key}_error"] == pytest.approx(row[key] - row[f"{key}_truth"])
        # v = mu1 w + mu2 zeta: mu1 is fixed by the large commands
        assert abs(row["mu1_error"]) < 1e-3
        assert row["rms_residual"] < 0.05


@pytest.mark.slow
def test_plots_draw_on_given_axes(result):
    fig, axes = plt.subplots(1, 2)
    drawn = sampled_data.plot(result, ax=axes)
    assert drawn[0] is axes[0] and len(axes[0].lines) == 3
    assert sampled_data.plot(result)[0].get_xscale() == "log"
    plt.close("all")


def test_plot_diagnosis_shows_the_hypotheses():
    failures = [Stuck(at=0.05, value=45.0), None]
    loop = paper.closed_loop_case(2, lag=1e-3, failures=failures)
    det = failure_detector(paper.model(), Ts=4e-3, lag=1e-3, measured=["y"],
                           noise_std=1e-3, a=[2.0], b=[1.0, 1.0], x0=[0.3, 0.0])
    resp = simulate_sampled(loop, 0.1, Ts=4e-3, noise_std=1e-3, seed=0, monitor=det)
    ax = sampled_data.plot_diagnosis(resp, failures)
    assert len(ax.lines) >= 5
    plain = simulate_sampled(loop, 0.02, Ts=4e-3)
    with pytest.raises(ValueError, match="'response' parameter of plot_diagnosis"):
        sampled_data.plot_diagnosis(plain)
    plt.close("all")


def test_bad_study_settings_name_the_parameter():
    with pytest.raises(ValueError, match=r"'periods\[0\]' parameter of "
                       r"sampled_data.run must be a finite float > 0"):
        sampled_data.run(periods=(0.0,))
    with pytest.raises(ValueError, match="'configurations' parameter"):
        sampled_data.run(configurations=("kalman",))
    with pytest.raises(ValueError, match="'case' parameter"):
        sampled_data.run(case=4)
    with pytest.raises(ValueError, match="'settle' parameter"):
        sampled_data.run(t_final=0.5, settle=1.0)
    with pytest.raises(ValueError, match="'cases' parameter of "
                       "sampled_data.run_detection"):
        sampled_data.run_detection(cases=(5,))
    assert math.isnan(sampled_data.largest_workable_period(
        _failed_table()).iloc[0]["largest_Ts"])


def _failed_table():
    import pandas as pd

    return pd.DataFrame([dict(configuration="state", noise=0.0, Ts=1e-3,
                              status="failed", max_abs_e=math.nan)])
