"""Built-in study: the paper's controller against the controllers it claims to beat.

The paper's evidence is three simulations of its own controller. The study
file ``specs/controller_comparison.toml`` runs, on the same plant,
actuators and failures, controllers that lack one ingredient each (see
:mod:`hysteresis_ftc.blocks`): the paper's
(:func:`~hysteresis_ftc.blocks.backstepping_controller`), the same with
adaptation off (:func:`~hysteresis_ftc.blocks.nominal_controller`), without
the high-gain terms (:func:`~hysteresis_ftc.blocks.no_high_gain_controller`),
and with the robust ``-K sign(z_rho)`` of the designs it contrasts itself
with, pure and with a boundary layer
(:func:`~hysteresis_ftc.blocks.sign_robust_controller`); on Cases 1-3, an
intermittent and a sequential failure, and the three hysteresis models of
the ``hysteresis_models`` study. Every loop has a 1 ms actuator lag, which
the pure sign needs. It records the error floor, the rms error, the peak
and total variation of ``u_1`` and the chattering index
(:func:`~hysteresis_ftc.studies.metrics.chattering`) of both actuator
outputs; :func:`table` condenses them per controller and :func:`plot`
draws them.
"""

from __future__ import annotations

from ._panels import heatmap_panels
from ._registry import run_builtin

__all__ = ["run", "table", "plot"]

NAME = "controller_comparison"


def run(out=None, *, engine="joblib", workers=None, progress=True, **overrides):
    """Run the study; returns a :class:`~hysteresis_ftc.studies.sweep.StudyResult`.

    Parameters as in :func:`hysteresis_ftc.studies.builtin.adaptation_gain.run`.
    """
    return run_builtin(NAME, out, engine=engine, workers=workers, progress=progress,
                       **overrides)


def table(result):
    """Per controller: runs that completed, and the medians and worst values.

    Parameters
    ----------
    result : StudyResult
        From :func:`run`.

    Returns
    -------
    pandas.DataFrame
        One row per controller: ``runs``, ``ok``, the median and largest
        ``max_abs_e_final``, the median ``rms_e``, the median ``u_tv[0]``
        and the median chattering index of ``u_1`` and ``u_2``, over the runs
        that completed.
    """
    import pandas as pd

    t = result.table
    rows = []
    for name, group in t.groupby("controller", sort=False):
        ok = group[group["status"] == "ok"]
        rows.append({
            "controller": name, "runs": len(group), "ok": len(ok),
            "floor_median": ok["max_abs_e_final"].median(),
            "floor_max": ok["max_abs_e_final"].max(),
            "rms_e_median": ok["rms_e"].median(),
            "u_tv_median": ok["u_tv[0]"].median(),
            "chattering_u1": ok["chattering[0]"].median(),
            "chattering_u2": ok["chattering[1]"].median()})
    return pd.DataFrame(rows).set_index("controller")


def plot(result, ax=None):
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
