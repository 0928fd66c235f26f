"""Built-in study: robustness of Case 3 to hysteresis and failure parameters.

Case 3 (``u2`` stuck at 40 from 3 s, ``u1`` at 40 % effectiveness from
6 s) is the paper's hardest. Its claim is that the design compensates any
such failures whatever the hysteresis. The study varies the hysteresis
shape of both actuators (``chi1``, ``chi2``, ``L``, ``mu2``) and the failure
instants and values, in two stages:

1. Morris screening of all twelve (``specs/case3_robustness.toml``);
2. Sobol first-order and total indices of the ``top`` parameters by
   ``mu*`` (``specs/case3_robustness_sobol.toml``), the others fixed at the
   paper's values.

:class:`Result` holds both stages.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from ..sweep import plot_morris, plot_sobol
from ._registry import load_builtin, run_builtin

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Sequence
    from os import PathLike

    from matplotlib.axes import Axes

    from ..sweep import StudyResult

__all__ = ["run", "plot", "Result"]


@dataclasses.dataclass(frozen=True)
class Result:
    """Both stages of the study.

    Attributes
    ----------
    morris : StudyResult
    sobol : StudyResult or None
        ``None`` when run with ``top=0``.
    selected : tuple of str
        The parameters kept for the Sobol stage, by decreasing ``mu*``.

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import case3_robustness
    >>> result = case3_robustness.run(engine="serial", progress=False, top=0, t_final=0.05,
    ...                               n_points=11, design={"trajectories": 2},
    ...                               parameters={"failure2.value": [20.0, 60.0],
    ...                                           "actuator1.chi1": [0.6, 2.0]})
    >>> isinstance(result, case3_robustness.Result), result.morris.parameters, result.selected
    (True, ('failure2.value', 'actuator1.chi1'), ())
    """

    morris: StudyResult
    sobol: StudyResult | None
    selected: tuple[str, ...]


def run(out: str | PathLike[str] | None = None, *, engine: str | Any = "joblib",
        workers: int | None = None, progress: bool = True, top: int = 4,
        metric: str = "max_abs_e_final", sobol_n: int | None = None,
        **overrides: Any) -> Result:
    """Run Morris, then Sobol on the ``top`` parameters by ``mu*`` of ``metric``.

    Parameters
    ----------
    out : path, optional
        Output directory; the stages go to ``out/morris`` and ``out/sobol``.
    engine, workers, progress
        See :meth:`~hysteresis_ftc.studies.sweep.Study.run`.
    top : int, default=4
        How many parameters the Sobol stage varies (0: Morris only).
    metric : str, default="max_abs_e_final"
        The metric whose ``mu*`` ranks the parameters.
    sobol_n : int, optional
        Base sample size of the Sobol stage (power of 2); the file's by default.
    **overrides
        ``t_final``, ``n_points``, ``design``, ``parameters`` for both stages
        (``design`` only for the Morris stage).

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import case3_robustness
    >>> result = case3_robustness.run(engine="serial", progress=False, top=0, t_final=0.05,
    ...                               n_points=11, design={"trajectories": 2},
    ...                               parameters={"failure2.value": [20.0, 60.0],
    ...                                           "actuator1.chi1": [0.6, 2.0]})
    >>> result.morris.design, len(result.morris.table), result.sobol  # top=0: Morris only
    ('morris', 6, None)
    """
    def sub(name):
        return None if out is None else f"{out}/{name}"

    design = overrides.pop("design", None)
    morris = run_builtin("case3_robustness", sub("morris"), engine=engine, workers=workers,
                         progress=progress, design=design, **overrides)
    if top <= 0:
        return Result(morris, None, ())
    entry = morris.analysis[metric]
    if "error" in entry:
        raise RuntimeError(f"The Morris stage gave no ranking of {metric!r}: "
                           f"{entry['error']}")
    order = np.argsort(entry["mu_star"])[::-1][:top]
    selected = tuple(entry["names"][i] for i in order)
    spec, _ = load_builtin("case3_robustness_sobol", **{
        k: v for k, v in overrides.items() if k in ("t_final", "n_points", "parameters")})
    params = {n: spec["parameters"][n] for n in selected}
    sobol = run_builtin("case3_robustness_sobol", sub("sobol"), engine=engine,
                        workers=workers, progress=progress, parameters=params,
                        design=None if sobol_n is None else {"n": sobol_n},
                        **{k: v for k, v in overrides.items() if k != "parameters"})
    return Result(morris, sobol, selected)


def plot(result: Result,
         ax: Sequence[Axes] | None = None) -> Sequence[Axes] | np.ndarray:
    """Morris ``mu*``-``sigma`` and Sobol bars side by side.

    ``ax`` is a sequence of two Axes (new figure when omitted). Returns them.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from hysteresis_ftc.studies.builtin import case3_robustness
    >>> result = case3_robustness.run(engine="serial", progress=False, top=0, t_final=0.05,
    ...                               n_points=11, design={"trajectories": 2},
    ...                               parameters={"failure2.value": [20.0, 60.0],
    ...                                           "actuator1.chi1": [0.6, 2.0]})
    >>> case3_robustness.plot(result).shape  # the Morris panel, and the Sobol one (empty here)
    (2,)
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(1, 2, figsize=(12.0, 4.5))
    for stage, draw, axis in ((result.morris, plot_morris, ax[0]),
                              (result.sobol, plot_sobol, ax[1])):
        if stage is None:
            axis.set_axis_off()
            continue
        try:
            draw(stage, ax=axis)
        except ValueError as exc:  # e.g. a metric that did not vary
            axis.text(0.5, 0.5, str(exc), ha="center", va="center", wrap=True,
                      transform=axis.transAxes, fontsize=8)
    return ax
