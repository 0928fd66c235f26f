"""Built-in study: the paper's design under other hysteresis models and failures.

The paper proves its design for Bouc-Wen actuators (2) that fail once and
for good (Remark 1). The study file ``specs/hysteresis_models.toml`` runs
the paper's controller, with the design values (26), on a grid of

* three actuator models: the Section 5 Bouc-Wen actuators; the
  backlash-like model of Su et al. (2000) with their values, a special case
  of (2) outside its domain ``mu2 >= 0``; and a Prandtl-Ishlinskii model of
  four plays scaled to the Section 5 actuator (same slope far from a
  reversal, same loop height), which is rate independent and not smooth,
  and whose loops turn the other way;
* five failure patterns: Cases 1-3, an intermittent failure (``u1`` stuck
  at 45 from 3 s, healthy again from 6 s) and a sequence (``u1`` at 50 %
  from 2 s then stuck at 10 from 5 s, ``u2`` at 60 % from 7 s);

and records the error floor (``max_abs_e_final``), the rms error, and the
peak and total variation of the actuator outputs ``u`` and the commands
``uc``. :func:`plot` draws the error floor and the total variation of
``u_1`` as heat maps, models against failures.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ._panels import heatmap_panels
from ._registry import run_builtin

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Sequence
    from os import PathLike

    import numpy as np
    from matplotlib.axes import Axes

    from ..sweep import StudyResult

__all__ = ["run", "plot"]

NAME = "hysteresis_models"


def run(out: str | PathLike[str] | None = None, *, engine: str | Any = "joblib",
        workers: int | None = None, progress: bool = True,
        **overrides: Any) -> StudyResult:
    """Run the study; returns a :class:`~hysteresis_ftc.studies.sweep.StudyResult`.

    Parameters as in :func:`hysteresis_ftc.studies.builtin.adaptation_gain.run`.

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import hysteresis_models
    >>> result = hysteresis_models.run(engine="serial", progress=False, t_final=0.05, n_points=11,
    ...                                parameters={"actuators": ["bouc_wen"],
    ...                                            "failures": ["case1", "case2"]})
    >>> result.table[["actuators", "failures", "status"]].values.tolist()
    [['bouc_wen', 'case1', 'ok'], ['bouc_wen', 'case2', 'ok']]
    """
    return run_builtin(NAME, out, engine=engine, workers=workers, progress=progress,
                       **overrides)


def plot(result: StudyResult, ax: Sequence[Axes] | None = None) -> np.ndarray:
    """Error floor and actuator effort, models against failure patterns.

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
    >>> from hysteresis_ftc.studies.builtin import hysteresis_models
    >>> result = hysteresis_models.run(engine="serial", progress=False, t_final=0.05, n_points=11,
    ...                                parameters={"actuators": ["bouc_wen"],
    ...                                            "failures": ["case1", "case2"]})
    >>> [ax.get_title() for ax in hysteresis_models.plot(result)]  # doctest: +NORMALIZE_WHITESPACE
    ['error floor: max |e| over the last second',
     'effort: total variation of the actuator output u_1']
    """
    return heatmap_panels(result, [
        ("max_abs_e_final", "error floor: max |e| over the last second"),
        ("u_tv[0]", "effort: total variation of the actuator output u_1")],
        x="failures", y="actuators", ax=ax)
