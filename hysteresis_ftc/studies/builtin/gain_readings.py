r"""Built-in study: the three readings of the high-gain function on Cases 1-3.

Theory, items 2 and 3: the paper's condition on the gain cannot hold, and
"the high-gain function" reads three ways. The study file
``specs/gain_readings.toml`` runs every case under

* ``literal`` -- :math:`e^{e^{2.5 \arctan t}}`, the text read literally: where
  does the solver stop (``t_reached``)?
* ``bounded`` -- :math:`e^{2.5 \arctan t} \le 50.8`, the likely intent: what error
  floor does it reach?
* ``polynomial`` -- :math:`(1 + t)^2`, unbounded, meets the integral condition
  of the proof: does the error keep going down (asymptotic tracking), and
  what does it cost in control effort (peak and total variation of the
  commands)?

:func:`error_envelope` records ``max |e|`` over the second (a tenth of the
horizon) before ``T/5``, ``T/2`` and ``T``, so a decay shows as a falling
sequence.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

import numpy as np

from ._registry import run_builtin

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Mapping
    from os import PathLike

    import control as ct
    from matplotlib.axes import Axes

    from ..sweep import StudyResult

__all__ = ["run", "plot", "error_envelope"]

NAME = "gain_readings"


def error_envelope(response: ct.TimeResponseData,
                   params: Mapping[str, Any]) -> dict[str, float]:
    """``max |e|`` over the windows ending at ``T/5``, ``T/2`` and ``T``.

    Each window is ``min(1, T/10)`` long; keys ``max_abs_e_t<time>``
    (``max_abs_e_t2``, ``max_abs_e_t5``, ``max_abs_e_t10`` for ``T = 10``).

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin.gain_readings import error_envelope
    >>> from hysteresis_ftc.studies.paper import run_case
    >>> envelope = error_envelope(run_case(2, t_final=4.0, n_points=401), {})
    >>> {key: round(value, 4) for key, value in envelope.items()}
    {'max_abs_e_t0.8': 0.027, 'max_abs_e_t2': 0.0222, 'max_abs_e_t4': 0.0344}
    """
    t = np.asarray(response.time)
    e = np.abs(np.asarray(response.outputs["e"]))
    T = t[-1]
    w = min(1.0, T / 10)
    out = {}
    for end in (T / 5, T / 2, T):
        sel = (t > end - w - 1e-12) & (t <= end + 1e-12)
        out[f"max_abs_e_t{end:g}"] = float(np.max(e[sel]))
    return out


def _envelope_label(name):
    m = re.match(r"^max_abs_e_t(.+)$", name)
    return rf"max $|e|$ over the window ending at t = {m[1]} s" if m else None


error_envelope.labels = _envelope_label  # type: ignore[attr-defined]  # read by metric_label


def run(out: str | PathLike[str] | None = None, *, engine: str | Any = "joblib",
        workers: int | None = None, progress: bool = True,
        **overrides: Any) -> StudyResult:
    """Run the study; returns a :class:`~hysteresis_ftc.studies.sweep.StudyResult`.

    Parameters as in :func:`hysteresis_ftc.studies.builtin.adaptation_gain.run`.

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import gain_readings
    >>> result = gain_readings.run(engine="serial", progress=False, t_final=0.05, n_points=11,
    ...                            parameters={"case": [1, 2], "gain": ["bounded"]})
    >>> result.table[["case", "gain", "status"]].values.tolist()
    [[1, 'bounded', 'ok'], [2, 'bounded', 'ok']]
    """
    return run_builtin(NAME, out, engine=engine, workers=workers, progress=progress,
                       **overrides)


def plot(result: StudyResult, ax: Axes | None = None) -> Axes:
    """The error envelope over time for each case and reading; failed runs marked.

    Each curve is ``max |e|`` over the windows of :func:`error_envelope`
    against the window's end; a run that stopped is a red cross at the time
    it reached.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from hysteresis_ftc.studies.builtin import gain_readings
    >>> result = gain_readings.run(engine="serial", progress=False, t_final=0.05, n_points=11,
    ...                            parameters={"case": [1, 2], "gain": ["bounded"]})
    >>> gain_readings.plot(result).get_title()
    'Readings of the high-gain function'
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.0))
    t = result.table
    env = sorted((c for c in t.columns if c.startswith("max_abs_e_t")),
                 key=lambda c: float(c[len("max_abs_e_t"):]))
    times = [float(c[len("max_abs_e_t"):]) for c in env]
    styles = {1: "-", 2: "--", 3: ":"}
    colours = {"literal": "C3", "bounded": "C0", "polynomial": "C2"}
    for _, row in t.iterrows():
        style = styles.get(int(row["case"]), "-")
        colour = colours.get(row["gain"], "k")
        if row["status"] == "ok":
            ax.plot(times, [row[c] for c in env], style, marker="o", color=colour,
                    label=f"Case {int(row['case'])}, {row['gain']}")
        else:
            reached = row["t_reached"]
            known = np.isfinite(reached)
            ax.plot([reached if known else times[0]], [0.0], "x", color="red", ms=9,
                    mew=2, transform=ax.get_xaxis_transform(), clip_on=False,
                    label=f"Case {int(row['case'])}, {row['gain']}: "
                          + (f"stopped at t = {reached:.2f} s" if known
                             else "did not finish (time limit)"))
    ax.set_yscale("log")
    ax.set_xlabel("end of the one-second window [s]")
    ax.set_ylabel("max |e| over the window")
    ax.set_title("Readings of the high-gain function")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return ax
