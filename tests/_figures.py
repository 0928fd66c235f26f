"""Checks of drawn figures shared by the figure tests: labels, clipping, legends."""

from __future__ import annotations


def visible_texts(fig):
    """Every visible, non-empty text artist of ``fig`` (titles, labels, ticks, legends)."""
    from matplotlib.text import Text

    return [t for t in fig.findobj(Text)
            if t.get_visible() and t.get_text().strip() and t.figure is fig]


def clipped_texts(fig):
    """What of ``fig`` reaches outside the figure once it is drawn.

    Each axes' tight box (its labels, title, drawn tick labels, legend and
    texts) and the figure's own texts (``suptitle``) must lie inside the
    figure; a clipped one is reported by its title, or its text.
    """
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox

    def outside(ext):
        return (ext.x0 < box.x0 - 1 or ext.y0 < box.y0 - 1 or ext.x1 > box.x1 + 1
                or ext.y1 > box.y1 + 1)

    out = [f"axes {ax.get_title()!r}" for ax in fig.axes
           if ax.get_visible() and outside(ax.get_tightbbox(renderer))]
    out += [t.get_text() for t in fig.texts
            if t.get_visible() and t.get_text() and outside(t.get_window_extent(renderer))]
    return out


def data_axes(fig):
    """The axes of ``fig`` that hold data, colour bars left out."""
    return [ax for ax in fig.axes
            if ax.has_data() and not hasattr(ax, "_colorbar")]


def legend_overlaps_axes(ax):
    """Whether the legend of ``ax`` lies over its plotting area."""
    legend = ax.get_legend()
    if legend is None:
        return False
    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    return legend.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer))
