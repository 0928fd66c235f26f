"""Study plots show what the table and the analysis hold, failed runs included."""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from hysteresis_ftc.studies.sweep import (
    StudyResult,
    plot_heatmap,
    plot_morris,
    plot_result,
    plot_sobol,
    plot_sweep,
)


def result(design, table, parameters, analysis=None, outputs=("ise",)):
    return StudyResult(name="t", design=design, table=pd.DataFrame(table),
                       parameters=tuple(parameters), outputs=tuple(outputs),
                       analysis=analysis or {}, spec={}, version="0")


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def test_sweep_marks_failed_runs():
    r = result("oat", {"run": [0, 1, 2, 3], "group": ["p"] * 4, "p": [1.0, 10.0, 100.0, 1000.0],
                       "ise": [1.0, np.nan, 0.01, 0.001],
                       "status": ["ok", "failed", "ok", "ok"]}, ["p"])
    ax = plot_sweep(r)
    curve, failed = ax.lines[0], ax.lines[1]
    np.testing.assert_array_equal(curve.get_xdata(), [1.0, 100.0, 1000.0])
    np.testing.assert_array_equal(failed.get_xdata(), [10.0])
    assert "failed (1)" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"


def test_heatmap_hatches_failed_cells():
    xs, ys = [1.0, 2.0, 3.0], [0.1, 0.2]
    rows = [(x, y) for x in xs for y in ys]
    status = ["ok"] * 6
    status[4] = "failed"
    r = result("grid", {"run": range(6), "group": ["grid"] * 6, "x": [a for a, _ in rows],
                        "y": [b for _, b in rows], "ise": [a * b for a, b in rows],
                        "status": status}, ["x", "y"])
    ax = plot_heatmap(r)
    z = ax.collections[0].get_array()
    assert z.shape == (2, 3)
    assert np.ma.is_masked(z[0, 2])  # (x = 3, y = 0.1) failed
    assert z[1, 2] == pytest.approx(0.6)
    assert sum(p.get_hatch() == "xx" for p in ax.patches) == 1
    labelled = plot_heatmap(r, annotate=True)
    assert sorted(t.get_text() for t in labelled.texts) == [
        "0.1", "0.2", "0.2", "0.4", "0.6", "failed"]


def test_sobol_bars_carry_the_indices_and_intervals():
    analysis = {"ise": {"names": ["a", "b"], "S1": [0.2, 0.7], "S1_conf": [0.05, 0.1],
                        "ST": [0.25, 0.8], "ST_conf": [0.06, 0.12]}}
    r = result("sobol", {"run": [0], "group": ["sobol"], "a": [0.0], "b": [0.0],
                         "ise": [1.0], "status": ["ok"]}, ["a", "b"], analysis)
    ax = plot_sobol(r)
    heights = [p.get_height() for p in ax.patches]
    assert heights == [0.2, 0.7, 0.25, 0.8]
    from matplotlib.container import ErrorbarContainer

    bars = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
    assert len(bars) == 2  # S1 and ST each with their intervals
    # the error bar of S1 of "b" spans S1 +- S1_conf
    seg = bars[0].lines[2][0].get_segments()[1]
    np.testing.assert_allclose([seg[0][1], seg[1][1]], [0.6, 0.8])
    assert plot_result(r) is not None


def test_morris_points_are_mu_star_and_sigma():
    analysis = {"ise": {"names": ["a", "b"], "mu_star": [3.0, 0.5], "sigma": [0.1, 0.4],
                        "mu": [3.0, -0.5], "mu_star_conf": [0.2, 0.1]}}
    r = result("morris", {"run": [0], "group": ["morris"], "a": [0.0], "b": [0.0],
                          "ise": [1.0], "status": ["ok"]}, ["a", "b"], analysis)
    ax = plot_morris(r)
    pts = ax.lines[0]
    np.testing.assert_array_equal(pts.get_xdata(), [3.0, 0.5])
    np.testing.assert_array_equal(pts.get_ydata(), [0.1, 0.4])
    assert [t.get_text() for t in ax.texts] == ["a", "b"]


def test_morris_lists_negligible_parameters_instead_of_overprinting():
    analysis = {"ise": {"names": ["a", "b", "c"], "mu_star": [3.0, 0.01, 0.02],
                        "sigma": [0.1, 0.0, 0.0], "mu": [3.0, 0.01, 0.02],
                        "mu_star_conf": [0.2, 0.0, 0.0]}}
    r = result("morris", {"run": [0], "group": ["morris"], "ise": [1.0], "status": ["ok"]},
               ["a", "b", "c"], analysis)
    texts = [t.get_text() for t in plot_morris(r).texts]
    assert texts[0] == "a" and texts[1].endswith("b\nc")


def test_a_plot_of_an_analysis_that_failed_says_why():
    r = result("sobol", {"run": [0], "group": ["sobol"], "a": [0.0], "ise": [1.0],
                         "status": ["ok"]}, ["a"], {"ise": {"error": "3 of 8 runs failed"}})
    with pytest.raises(ValueError, match="No indices of 'ise': 3 of 8 runs failed"):
        plot_sobol(r)


def test_local_sensitivities_hatch_the_unresolved_ones():
    from hysteresis_ftc.studies.sweep import plot_local

    analysis = {"ise": {"a": {"normalised": 1.5, "resolved": True},
                        "b": {"normalised": 0.0, "resolved": False}}}
    r = result("local", {"run": [0], "group": ["base"], "ise": [1.0], "status": ["ok"]},
               ["a", "b"], analysis)
    ax = plot_local(r)
    assert [p.get_height() for p in ax.patches] == [1.5, 0.0]
    assert [p.get_hatch() for p in ax.patches] == [None, "//"]


def test_plot_result_picks_the_plot_of_the_design():
    grid = result("grid", {"run": range(4), "group": ["grid"] * 4, "x": [1.0, 1.0, 2.0, 2.0],
                           "y": [1.0, 2.0, 1.0, 2.0], "ise": [1.0, 2.0, 3.0, 4.0],
                           "status": ["ok"] * 4}, ["x", "y"])
    assert plot_result(grid).collections  # a heat map
    oat = result("oat", {"run": range(2), "group": ["x"] * 2, "x": [1.0, 2.0],
                         "ise": [1.0, 2.0], "status": ["ok"] * 2}, ["x"])
    ax = plot_result(oat)
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), [1.0, 2.0])


# -- readable labels, a title, every output -----------------------------------------

def test_sweep_axes_carry_readable_names_with_units_and_a_title():
    r = result("oat", {"run": [0, 1], "group": ["lag.tau"] * 2, "lag.tau": [1e-3, 1e-2],
                       "max_abs_e_final": [0.1, 0.2], "status": ["ok", "ok"]},
               ["lag.tau"], outputs=("max_abs_e_final",))
    ax = plot_sweep(r)
    assert ax.get_xlabel() == r"lag time constant $\tau$ [s]"
    assert ax.get_ylabel() == r"max $|e|$ over the final window"
    assert ax.get_title().startswith("t: ")


@pytest.mark.parametrize("name, label", [
    ("actuator1.chi1", r"actuator1 $\chi_{1}$"),
    ("adaptation.Gamma_k", r"adaptation $\Gamma_{k}$"),
    ("failure1.at", "failure1 instant $t_F$ [s]"),
    ("failure2.value", "failure2 stuck value $u_k$"),
    ("controller.c[0]", "controller $c_{1}$"),
    ("gain", "gain reading"),
])
def test_parameter_labels(name, label):
    from hysteresis_ftc.studies.sweep import parameter_label

    assert parameter_label(name) == label


def test_a_metric_function_labels_its_own_columns():
    from hysteresis_ftc.studies.builtin.actuator_lag import deviation_from_exact
    from hysteresis_ftc.studies.metrics import metric_label

    assert metric_label("dev_y", [deviation_from_exact]) == r"max $|y - y_{exact}|$"
    assert metric_label("uc_tv[1]") == "total variation of $u_{c2}$"
    assert metric_label("unknown_metric") == "unknown_metric"


def test_plot_study_draws_every_output_with_labels_and_a_title():
    from hysteresis_ftc.studies.sweep import plot_study

    outputs = ("ise", "max_abs_e_final", "uc_peak[0]")
    r = result("oat", {"run": [0, 1, 2], "group": ["adaptation.Gamma"] * 3,
                       "adaptation.Gamma": [1e-3, 1e-2, 1e-1], "ise": [3.0, 2.0, 1.0],
                       "max_abs_e_final": [0.3, 0.2, 0.1], "uc_peak[0]": [10.0, 20.0, 30.0],
                       "status": ["ok"] * 3}, ["adaptation.Gamma"], outputs=outputs)
    fig = plot_study(r)
    panels = [ax for ax in fig.axes if ax.has_data()]
    assert len(panels) == 3
    for ax, metric in zip(panels, outputs):
        assert ax.get_ylabel() and ax.get_ylabel() != metric
        assert ax.get_xlabel() == r"adaptation $\Gamma$"
        assert ax.get_title()
        np.testing.assert_array_equal(ax.lines[0].get_ydata(), r.table[metric])
    assert fig.get_suptitle() == "t"
    assert fig.get_figwidth() * 200 >= 1600


def test_plot_study_says_why_a_metric_is_not_plotted():
    from hysteresis_ftc.studies.sweep import plot_study

    r = result("sobol", {"run": [0], "group": ["sobol"], "a": [0.0], "ise": [1.0],
                         "status": ["ok"]}, ["a"], {"ise": {"error": "3 of 8 runs failed"}})
    fig = plot_study(r)
    assert any("3 of 8 runs failed" in t.get_text() for ax in fig.axes for t in ax.texts)


def test_a_grid_of_three_parameters_maps_two_with_the_median_over_the_third():
    """Each cell is the median over the third parameter, in the order the
    study gave the names; a cell with a failed run says how many of its runs
    failed."""
    rows = [(c, f, a) for c in ("paper", "nominal") for f in ("case1", "case2")
            for a in ("bw", "bl", "pi")]
    ise = {("paper", "case1"): [1.0, 5.0, 2.0], ("paper", "case2"): [3.0, 4.0, 30.0],
           ("nominal", "case1"): [7.0, 8.0, 9.0], ("nominal", "case2"): [1.0, 1.0, 1.0]}
    values = [ise[(c, f)][("bw", "bl", "pi").index(a)] for c, f, a in rows]
    status = ["failed" if (c, f, a) == ("nominal", "case2", "pi") else "ok"
              for c, f, a in rows]
    r = result("grid", {"run": range(12), "group": ["grid"] * 12,
                        "controller": [c for c, _, _ in rows],
                        "failures": [f for _, f, _ in rows],
                        "actuators": [a for _, _, a in rows], "ise": values,
                        "status": status}, ["controller", "failures", "actuators"])
    ax = plot_result(r)
    z = ax.collections[0].get_array()
    # y = failures (case1, case2), x = controller (paper, nominal), as given
    np.testing.assert_allclose(z, [[2.0, 8.0], [4.0, 1.0]])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["paper", "nominal"]
    assert "median over actuators" in ax.get_title()
    assert [t.get_text() for t in ax.texts] == ["1/3 failed"]
