"""The paper's figures: labels, failure marks, the steady zoom, legends, size.

Everything is read back from the figure objects that
:func:`hysteresis_ftc.studies.paper.plot_case` returns, and from the PNG
files that ``reproduce`` writes.
"""

from dataclasses import dataclass

import matplotlib.image
import matplotlib.pyplot as plt
import numpy as np
import pytest
import sympy as sp
from _figures import clipped_texts, data_axes, legend_overlaps_axes

import hysteresis_ftc as hf
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.studies.paper import failure_label, plot_case, reproduce, run_case


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def case3():
    """Case 3 up to 7 s: both failures (3 s and 6 s) are inside the run."""
    return run_case(3, t_final=7.0, n_points=701)


def _failure_lines(ax):
    """``{x: label}`` of the vertical failure lines of ``ax`` and their tags."""
    xs = sorted(float(line.get_xdata()[0]) for line in ax.lines
                if line.get_label() == "_failure")
    tags = {round(t.xy[0], 9): t.get_text() for t in ax.texts
            if t.get_gid() == "failure"}
    return xs, tags


def test_the_label_of_each_failure_kind():
    assert failure_label(Stuck(at=3.0, value=40.0), 2) == "u2 stuck at 40"
    assert failure_label(Stuck(at=1.0), 1) == "u1 floating"
    assert failure_label(PartialLoss(at=6.0, rho=0.4), 1) == "u1 at 40 %"


@dataclass(frozen=True)
class Intermittent:
    """A failure class the labelling does not know (short repr)."""

    at: float
    until: float


@dataclass(frozen=True)
class Sequential:
    """A failure class the labelling does not know (long repr)."""

    steps: tuple


def test_a_failure_class_it_does_not_know_is_labelled_by_its_repr_or_name():
    assert failure_label(Intermittent(at=1.0, until=2.0), 2) == \
        "u2: " + repr(Intermittent(at=1.0, until=2.0))
    long = Sequential(steps=tuple(range(30)))
    assert failure_label(long, 1) == "u1: Sequential"


def test_every_axis_has_its_labels_and_the_titles_say_what_fails(case3):
    figs = plot_case(case3)
    assert len(figs) == 2
    for fig in figs:
        for ax in data_axes(fig):
            assert ax.get_ylabel(), ax.get_title()
        assert data_axes(fig)[-1].get_xlabel() == "time $t$ [s]"
    assert "$y$" in figs[0].axes[0].get_ylabel()
    assert "$u_j$" in figs[1].axes[0].get_ylabel()
    title = figs[0].axes[0].get_title()
    assert title.startswith("Case 3: u2 stuck at 40 from t = 3 s; u1 at 40 % from t = 6 s")
    assert figs[1].axes[0].get_title().startswith("Case 3: u2 stuck at 40")
    assert "Case 1: no failure" in plot_case(run_case(1, t_final=0.2, n_points=21))[0] \
        .axes[0].get_title()


def test_every_plot_of_a_case_marks_its_failure_instants(case3):
    for fig in plot_case(case3):
        for ax in data_axes(fig):
            xs, tags = _failure_lines(ax)
            assert xs == [3.0, 6.0], ax.get_title()
            assert tags == {3.0: "u2 stuck at 40", 6.0: "u1 at 40 %"}


def test_the_marks_come_from_the_loops_record_not_from_a_table():
    x1, x2 = sp.symbols("x1 x2")
    model = hf.StrictFeedbackModel(x=[x1, x2], phi=[x1**2, 0], beta=[1, 1 + x1**2],
                                   b_sign=[1, 1])
    loop = hf.systems.closed_loop(model, a=[0.5], c=[5, 5],
                                  failures=[None, Stuck(at=0.1, value=0.0)])
    response = hf.simulate(loop, 0.2, n_points=21)
    # a plain simulate() response: the loop is given explicitly
    fig = plot_case(response, loop=loop)[0]
    assert _failure_lines(fig.axes[0]) == ([0.1], {0.1: "u2 floating"})
    assert "u2 floating from t = 0.1 s" in fig.axes[0].get_title()
    # without the loop there is nothing to mark, and nothing is invented
    fig = plot_case(response)[0]
    assert _failure_lines(fig.axes[0]) == ([], {})


def test_the_actuator_plot_zooms_on_the_steady_behaviour(case3):
    fig = plot_case(case3)[1]
    full, zoom = data_axes(fig)
    u = np.concatenate([np.asarray(case3.outputs[f"u[{j}]"]) for j in (0, 1)])
    steady = np.concatenate([np.asarray(case3.outputs[f"u[{j}]"])[case3.time >= 0.35]
                             for j in (0, 1)])
    assert u.min() < -300  # the start-up swing
    low, high = full.get_ylim()
    assert low <= u.min() and high >= u.max()  # the whole run at its own scale
    low, high = zoom.get_ylim()
    assert low <= steady.min() and high >= steady.max()  # every steady value shown
    assert high - low < 0.5 * (u.max() - u.min())  # ... at a scale that reads them
    assert "zoomed after the start-up" in zoom.get_title()


def test_case1_steady_swing_is_not_a_flat_line():
    response = run_case(1, t_final=3.0, n_points=301)
    zoom = data_axes(plot_case(response)[1])[1]
    low, high = zoom.get_ylim()
    assert high - low < 40  # the steady +-15 fills the panel instead of 1/20 of it


def test_no_legend_covers_data_and_no_label_is_clipped(case3):
    for fig in plot_case(case3):
        for ax in data_axes(fig):
            assert not legend_overlaps_axes(ax), ax.get_title()
        assert clipped_texts(fig) == []


def test_two_or_three_axes_of_ones_own(case3):
    fig, axes = plt.subplots(1, 3, figsize=(16, 4), layout="constrained")
    assert plot_case(case3, axes=axes) == [fig]
    assert all(ax.get_ylabel() for ax in axes)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), layout="constrained")
    plot_case(case3, axes=axes)
    assert "zoomed after t = 0.35 s" in axes[1].get_title()
    with pytest.raises(ValueError, match="'axes' parameter of plot_case must be a "
                                         "sequence of 2 or 3 matplotlib Axes"):
        plot_case(case3, axes=axes[:1])


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    reproduce(out, cases=(3,), t_final=7.0, n_points=701, log=None)
    return out


@pytest.mark.slow
def test_reproduce_saves_figures_at_least_1600_px_wide(reproduced):
    for name in ("fig5.png", "fig6.png"):
        height, width = matplotlib.image.imread(str(reproduced / name)).shape[:2]
        assert width >= 1600, (name, width)


@pytest.mark.slow
def test_metrics_json_records_what_produced_each_case(reproduced):
    import datetime
    import json

    entry = json.loads((reproduced / "metrics.json").read_text())["case3"]
    assert entry["status"] == "ok"
    assert entry["package_version"] == hf.__version__
    assert entry["t_final"] == 7.0 and entry["n_points"] == 701
    assert entry["gain"] == "bounded"
    # simulate's defaults, and the driver and method they chose (CVODE: the
    # test extras install scikit-sundae)
    assert entry["solver"] == {"method": "CVODE", "rtol": 1e-6, "atol": 1e-8,
                               "max_step": None, "max_steps": 50_000, "driver": "cvode"}
    when = datetime.datetime.fromisoformat(entry["date"])
    assert when.tzinfo is not None
    assert abs((datetime.datetime.now(datetime.UTC) - when).total_seconds()) < 3600
    assert entry["max_abs_e_last_1s"] > 0


# -- failure patterns beyond Remark 1, by their shape (as hysteresis_ftc.failures
# declares them: an Intermittent has a failure, an until and an at; a Drifting an
# expression rho) ----------------------------------------------------------------

@dataclass(frozen=True)
class EndingFailure:
    """Shaped like failures.Intermittent."""

    failure: object
    until: float

    @property
    def at(self):
        return self.failure.at


@dataclass(frozen=True)
class DriftingFailure:
    """Shaped like failures.Drifting: an effectiveness rho(t), not a number."""

    at: float
    rho: object


def test_labels_of_a_failure_that_ends_and_of_a_drift():
    t = sp.Symbol("t")
    ending = EndingFailure(failure=Stuck(at=2.0, value=10.0), until=4.0)
    assert failure_label(ending, 1) == "u1 stuck at 10 until t = 4 s"
    assert failure_label(DriftingFailure(at=1.0, rho=1 - t / 10), 2) == "u2 drifting"


def test_a_sequence_and_a_failure_that_ends_are_marked_at_each_instant(monkeypatch):
    from hysteresis_ftc.declare import BlockRecord
    from hysteresis_ftc.studies import paper as study

    t = sp.Symbol("t")
    record = BlockRecord(factory="closed_loop", params={"failures": [
        (PartialLoss(at=1.0, rho=0.5), EndingFailure(Stuck(at=2.0, value=10.0), until=4.0)),
        DriftingFailure(at=3.0, rho=1 - t / 10)]})
    monkeypatch.setattr("hysteresis_ftc.declare.block_info", lambda loop: record)
    marks = study._failure_marks(object())
    assert [(m[0], m[1]) for m in marks] == [
        (1.0, "u1 at 50 %"), (2.0, "u1 stuck at 10"), (3.0, "u2 drifting"),
        (4.0, "u1 healthy again")]
    title = study._case_title(None, marks)
    assert title == ("u1 at 50 % from t = 1 s; u1 stuck at 10 from t = 2 to 4 s; "
                     "u2 drifting from t = 3 s")


def test_tags_of_close_failure_instants_do_not_overlap():
    response = run_case(3, t_final=4.0, n_points=401,
                        failures=[PartialLoss(at=3.2, rho=0.4), Stuck(at=3.0, value=40.0)])
    for fig in plot_case(response):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        for ax in data_axes(fig):
            boxes = [t.get_window_extent(renderer) for t in ax.texts
                     if t.get_gid() == "failure"]
            assert len(boxes) == 2
            assert not boxes[0].overlaps(boxes[1]), ax.get_title()
            title = ax.title.get_window_extent(renderer)
            assert not any(b.overlaps(title) for b in boxes), ax.get_title()
        assert clipped_texts(fig) == []
