"""Built-in study: the paper's controller against baselines and the field's designs.

The paper's evidence is three simulations of its own controller. The study
file ``specs/controller_comparison.toml`` runs, on the same plant,
actuators and failures, controllers that lack one ingredient each (see
:mod:`hysteresis_ftc.blocks`): the paper's
(:func:`~hysteresis_ftc.blocks.backstepping_controller`), the same with
adaptation off (:func:`~hysteresis_ftc.blocks.nominal_controller`), without
the high-gain terms (:func:`~hysteresis_ftc.blocks.no_high_gain_controller`),
and with the robust ``-K sign(z_rho)`` of the designs it contrasts itself
with, pure and with a boundary layer
(:func:`~hysteresis_ftc.blocks.sign_robust_controller`); and the designs the
field compares with, each with the paper's failure compensation kept:
dynamic surface control
(:func:`~hysteresis_ftc.blocks.dynamic_surface_controller`), command-filtered
backstepping (:func:`~hysteresis_ftc.blocks.command_filtered_controller`),
prescribed performance with the final bound ``rho_inf = 0.01``
(:func:`~hysteresis_ftc.blocks.prescribed_performance_controller`) and a
Nussbaum gain in place of the known signs
(:func:`~hysteresis_ftc.blocks.nussbaum_controller`). All run on Cases 1-3,
an intermittent and a sequential failure, and the three hysteresis models
of the ``hysteresis_models`` study. Every loop has a 1 ms actuator lag,
which the pure sign needs. It records the error floor, the rms error, the
peak and total variation of ``u_1``, the chattering index
(:func:`~hysteresis_ftc.studies.metrics.chattering`) of both actuator
outputs, and, by :func:`transient_effort_funnel`, the transient (the
largest error after the start-up), the control effort and the funnel's
margin; :func:`table` condenses them per controller and :func:`plot` draws
them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ._panels import heatmap_panels
from ._registry import run_builtin

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Sequence
    from os import PathLike

    import pandas as pd
    from matplotlib.axes import Axes

    from ..sweep import StudyResult

__all__ = ["run", "table", "plot", "transient_effort_funnel"]

NAME = "controller_comparison"

#: The start-up the transient leaves out, in seconds.
START_UP = 1.0


def transient_effort_funnel(response: Any, params: Mapping[str, Any]) -> dict[str, float]:
    """The transient, the control effort and the funnel's margin of one run.

    Parameters
    ----------
    response : control.TimeResponseData
        A closed-loop response (outputs ``e``, ``uc[j]``, and ``funnel`` for a
        prescribed-performance controller).
    params : mapping
        The run's parameters (not read).

    Returns
    -------
    dict
        ``transient``: the largest ``|e|`` after the first second (the
        start-up left out; what the failures cause); ``effort``: the
        integral of ``sum_j uc_j^2`` over the horizon (trapezoidal), what the
        controller commands (a stuck actuator's output is not its effort);
        ``funnel_margin``: the
        smallest ``1 - |e(t)| / rho(t)`` over the output times for a
        controller with a funnel (positive while the funnel holds), NaN
        otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from hysteresis_ftc.studies.builtin.controller_comparison import (
    ...     transient_effort_funnel)
    >>> t = np.linspace(0.0, 2.0, 201)
    >>> r = SimpleNamespace(time=t, output_labels=["e", "uc[0]"],
    ...                     outputs={"e": np.exp(-t), "uc[0]": np.ones_like(t)})
    >>> out = transient_effort_funnel(r, {})
    >>> round(out["transient"], 4), round(out["effort"], 4), out["funnel_margin"]
    (0.3679, 2.0, nan)
    """
    tt = np.asarray(response.time, dtype=float)
    out = response.outputs
    e = np.abs(np.asarray(out["e"], dtype=float))
    after = tt >= min(START_UP, tt[-1])
    power = np.zeros_like(tt)
    for lab in response.output_labels:
        if lab.startswith("uc["):
            power = power + np.asarray(out[lab], dtype=float) ** 2
    effort = float(np.sum((power[1:] + power[:-1]) * np.diff(tt)) / 2.0)
    margin = float("nan")
    if "funnel" in response.output_labels:
        margin = float(np.min(1.0 - e / np.asarray(out["funnel"], dtype=float)))
    return {"transient": float(np.max(e[after])), "effort": effort,
            "funnel_margin": margin}


transient_effort_funnel.labels = {  # type: ignore[attr-defined]  # read by metric_label
    "transient": r"max $|e|$ after the first second",
    "effort": r"control effort $\int_0^T \sum_j u_{cj}^2\,dt$",
    "funnel_margin": r"funnel margin min $1 - |e| / \varrho$",
}


def run(out: str | PathLike[str] | None = None, *, engine: str | Any = "joblib",
        workers: int | None = None, progress: bool = True,
        **overrides: Any) -> StudyResult:
    """Run the study; returns a :class:`~hysteresis_ftc.studies.sweep.StudyResult`.

    Parameters as in :func:`hysteresis_ftc.studies.builtin.adaptation_gain.run`.

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import controller_comparison
    >>> result = controller_comparison.run(engine="serial", progress=False, t_final=0.05,
    ...                                    n_points=11, parameters={
    ...                                        "controller": ["paper"], "actuators": ["bouc_wen"],
    ...                                        "failures": ["case1", "case2"]})
    >>> result.table[["controller", "failures", "status"]].values.tolist()
    [['paper', 'case1', 'ok'], ['paper', 'case2', 'ok']]
    """
    return run_builtin(NAME, out, engine=engine, workers=workers, progress=progress,
                       **overrides)


def table(result: StudyResult) -> pd.DataFrame:
    """Per controller: runs that completed, and the medians and worst values.

    Parameters
    ----------
    result : StudyResult
        From :func:`run`.

    Returns
    -------
    pandas.DataFrame
        One row per controller: ``runs``, ``ok``, the median and largest
        ``max_abs_e_final``, the median ``rms_e``, the median ``u_tv[0]``,
        the median chattering index of ``u_1`` and ``u_2``, and, when the
        study recorded them (:func:`transient_effort_funnel`), the median
        and largest ``transient``, the median ``effort`` and the smallest
        ``funnel_margin``, over the runs that completed.

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import controller_comparison
    >>> result = controller_comparison.run(engine="serial", progress=False, t_final=0.05,
    ...                                    n_points=11, parameters={
    ...                                        "controller": ["paper"], "actuators": ["bouc_wen"],
    ...                                        "failures": ["case1", "case2"]})
    >>> summary = controller_comparison.table(result)
    >>> summary.index.tolist(), summary["runs"].tolist(), list(summary.columns)[:4]
    (['paper'], [2], ['runs', 'ok', 'floor_median', 'floor_max'])
    """
    import pandas as pd

    t = result.table
    rows = []
    for name, group in t.groupby("controller", sort=False):
        ok = group[group["status"] == "ok"]
        row = {
            "controller": name, "runs": len(group), "ok": len(ok),
            "floor_median": ok["max_abs_e_final"].median(),
            "floor_max": ok["max_abs_e_final"].max(),
            "rms_e_median": ok["rms_e"].median(),
            "u_tv_median": ok["u_tv[0]"].median(),
            "chattering_u1": ok["chattering[0]"].median(),
            "chattering_u2": ok["chattering[1]"].median()}
        if "transient" in ok:
            row.update(transient_median=ok["transient"].median(),
                       transient_max=ok["transient"].max(),
                       effort_median=ok["effort"].median(),
                       funnel_margin_min=ok["funnel_margin"].min())
        rows.append(row)
    return pd.DataFrame(rows).set_index("controller")


def plot(result: StudyResult, ax: Sequence[Axes] | None = None) -> np.ndarray:
    """Error floor and chattering, controllers against failure patterns (Bouc-Wen).

    Parameters
    ----------
    result : StudyResult
        From :func:`run`.
    ax : pair of matplotlib Axes, optional
        Where to draw; a new figure with two panels by default.

    Returns
    -------
    numpy.ndarray of Axes

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from hysteresis_ftc.studies.builtin import controller_comparison
    >>> result = controller_comparison.run(engine="serial", progress=False, t_final=0.05,
    ...                                    n_points=11, parameters={
    ...                                        "controller": ["paper"], "actuators": ["bouc_wen"],
    ...                                        "failures": ["case1", "case2"]})
    >>> controller_comparison.plot(result).shape  # two panels
    (2,)
    """
    from ..sweep import StudyResult

    bw = result.table[result.table["actuators"] == "bouc_wen"]
    sub = StudyResult(name=result.name, design=result.design, table=bw,
                      parameters=("failures", "controller"), outputs=result.outputs,
                      analysis={}, spec=result.spec, version=result.version)
    return heatmap_panels(sub, [
        ("max_abs_e_final", "error floor: max |e| over the last second (Bouc-Wen)"),
        ("chattering[0]", "chattering: reversals of u_1 per second (Bouc-Wen)")],
        x="failures", y="controller", ax=ax, figsize=(12.0, 4.4))
