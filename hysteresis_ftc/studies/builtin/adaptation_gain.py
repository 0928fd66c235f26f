r"""Built-in study: the adaptation gain :math:`\Gamma` against the error floor.

Theory, item 4: with the paper's :math:`\Gamma = 0.0005` the estimate
:math:`\hat a` barely moves from 1.5 towards :math:`\theta = 2` in 10 s, and the first
backstepping step leaves a tracking error of about
:math:`(\theta - \hat a) \varphi_1 / c_1`, on the order of :math:`10^{-2}`: the error does
not "vanish". This study sweeps ``Gamma`` over five decades on Case 1 (study
file ``specs/adaptation_gain.toml``) and records the maximum error over the
last second, the integral of squared error, the final estimate and the
command's total variation.

:func:`plot` draws the error floor against ``Gamma`` together with the
floor predicted from the final estimate,
:math:`(\theta - \hat a(T)) \max \varphi_1 / c_1` with
:math:`\max \varphi_1 = 1 + \max y_r^2 = 2` (the first step's residual),
so a reader sees whether the floor is the estimation error and nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...systems import paper as _paper
from ..sweep import plot_sweep
from ._registry import run_builtin

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from os import PathLike

    from matplotlib.axes import Axes
    from numpy.typing import ArrayLike

    from ..sweep import StudyResult

__all__ = ["run", "plot", "predicted_floor"]

NAME = "adaptation_gain"


def run(out: str | PathLike[str] | None = None, *, engine: str | Any = "joblib",
        workers: int | None = None, progress: bool = True,
        **overrides: Any) -> StudyResult:
    """Run the study; returns a :class:`~hysteresis_ftc.studies.sweep.StudyResult`.

    Parameters
    ----------
    out : path, optional
        Output directory (resumable); nothing is written without it.
    engine, workers, progress
        See :meth:`~hysteresis_ftc.studies.sweep.Study.run`.
    **overrides
        ``t_final``, ``n_points``, ``parameters``, ``design``, ``loop_set``
        replacing the study file's (see
        :func:`~hysteresis_ftc.studies.builtin.load_builtin`).

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import adaptation_gain
    >>> result = adaptation_gain.run(engine="serial", progress=False, t_final=0.05,
    ...                              n_points=11, parameters={"adaptation.Gamma": [5e-4, 5e-2]})
    >>> result.table["adaptation.Gamma"].tolist(), result.n_failed
    ([0.0005, 0.05], 0)
    """
    return run_builtin(NAME, out, engine=engine, workers=workers, progress=progress,
                       **overrides)


def predicted_floor(a_hat_final: ArrayLike) -> np.ndarray:
    r"""The floor :math:`(\theta - \hat a) \max \varphi_1 / c_1` of Theory, item 4.

    With the paper's :math:`\theta = 2` and :math:`c_1 = 60`.

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin.adaptation_gain import predicted_floor
    >>> predicted_floor([1.0, 2.0]).round(4).tolist()
    [0.0333, 0.0]
    """
    theta = _paper.TRUTH["a"][0]
    c1 = _paper.PARAMETERS["c"][0]
    return np.abs(theta - np.asarray(a_hat_final, dtype=float)) * 2.0 / c1


def plot(result: StudyResult, ax: Axes | None = None) -> Axes:
    """Error floor against ``Gamma`` (log-log), with the predicted floor.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from hysteresis_ftc.studies.builtin import adaptation_gain
    >>> result = adaptation_gain.run(engine="serial", progress=False, t_final=0.05,
    ...                              n_points=11, parameters={"adaptation.Gamma": [5e-4, 5e-2]})
    >>> adaptation_gain.plot(result).get_xlabel()
    'adaptation gain $\\\\Gamma$'
    """
    ax = plot_sweep(result, "max_abs_e_final", "adaptation.Gamma", ax=ax,
                    label="max |e| over the last second", logy=True)
    t = result.table[result.table["status"] == "ok"].sort_values("adaptation.Gamma")
    ax.plot(t["adaptation.Gamma"], predicted_floor(t["a_hat_final[0]"]), "--",
            label=r"$(\theta - \hat a(T))\,\max\varphi_1 / c_1$")
    ax.axvline(_paper.PARAMETERS["Gamma"], color="grey", lw=0.8, ls=":")
    ax.set_xlabel(r"adaptation gain $\Gamma$")
    ax.set_ylabel("tracking error")
    ax.set_title("Case 1: error floor against the adaptation gain")
    ax.legend(loc="best")
    return ax
