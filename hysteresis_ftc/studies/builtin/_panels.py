"""Side-by-side heat maps of a grid study's metrics, for the built-in studies."""

from __future__ import annotations

import numpy as np

from ..sweep import plot_heatmap


def heatmap_panels(result, panels, *, x, y, ax=None, figsize=(11.0, 4.2)):
    """One heat map per ``(metric, title)`` of ``panels``, ``x`` against ``y``.

    The colour scale is logarithmic where :func:`plot_heatmap` makes it so
    (positive values over more than two decades).

    Parameters
    ----------
    result : StudyResult
        A grid study over the parameters ``x`` and ``y`` (other parameters
        filtered out by the caller).
    panels : sequence of (str, str)
        The metric and the panel's title.
    x, y : str
        The parameters of the axes.
    ax : sequence of matplotlib Axes, optional
        One per panel; a new figure by default.
    figsize : pair of float
        Size of the new figure.

    Returns
    -------
    numpy.ndarray of Axes
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(1, len(panels), figsize=figsize, layout="constrained")
    ax = np.atleast_1d(ax)
    for a, (metric, title) in zip(ax, panels):
        plot_heatmap(result, metric, x=x, y=y, ax=a)
        a.set_title(title)
    return ax
