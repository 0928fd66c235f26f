"""Plots of a study: sweep curves, Sobol bars, Morris mu*-sigma, heat maps.

Each function draws on ``ax`` (a new figure when omitted) and returns the
Axes. Failed runs are never silently dropped: sweep curves mark them with a
red cross at the bottom of the axes, heat maps hatch their cells.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_sweep", "plot_sobol", "plot_morris", "plot_heatmap", "plot_local",
           "plot_result"]


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt
        _, ax = plt.subplots(figsize=(6.4, 4.0))
    return ax


def _metric(result, metric):
    metric = metric or result.outputs[0]
    if metric not in result.table:
        raise ValueError(f"The 'metric' parameter must be a column of the table "
                         f"({', '.join(c for c in result.table.columns if c not in result.parameters)}). "
                         f"Got {metric!r} instead.")
    return metric


def _logscale(values):
    v = np.asarray([x for x in values if isinstance(x, (int, float))], dtype=float)
    v = v[np.isfinite(v)]
    return v.size > 1 and np.all(v > 0) and v.max() / v.min() >= 50


def plot_sweep(result, metric=None, parameter=None, *, ax=None, logy=None, label=None,
               mark_failed=True):
    """Metric against a swept parameter, failed runs marked.

    Parameters
    ----------
    result : StudyResult
        From a one-at-a-time or grid study.
    metric : str, optional
        A metric column; the first of ``result.outputs`` by default.
    parameter : str, optional
        The swept parameter; the first of ``result.parameters`` by default.
        With a one-at-a-time study, only the runs of that sweep are used.
    ax : matplotlib Axes, optional
    logy : bool, optional
        Log scale on the metric axis; automatic (positive values spanning
        two decades) by default.
    label : str, optional
        Legend label of the curve.
    mark_failed : bool, default=True
        Mark the runs that are not ok with red crosses.
    """
    ax = _axes(ax)
    metric = _metric(result, metric)
    parameter = parameter or result.parameters[0]
    t = result.table
    if "group" in t and parameter in set(t["group"]):
        t = t[t["group"] == parameter]
    t = t[t[parameter].notna()]
    x = t[parameter].to_numpy()
    y = t[metric].to_numpy(dtype=float)
    ok = (t["status"] == "ok").to_numpy() & np.isfinite(y)
    categorical = not all(isinstance(v, (int, float, np.floating, np.integer)) for v in x)
    if categorical:
        cats = list(dict.fromkeys(x))
        xs = np.array([cats.index(v) for v in x], dtype=float)
        ax.set_xticks(range(len(cats)), cats)
    else:
        order = np.argsort(x.astype(float))
        xs, x, y, ok = x[order].astype(float), x[order], y[order], ok[order]
    ax.plot(xs[ok], y[ok], "o-", label=label or metric)
    if logy is None:
        logy = bool(np.any(ok)) and _logscale(y[ok])
    if logy:
        ax.set_yscale("log")
    if not categorical and _logscale(xs):
        ax.set_xscale("log")
    if mark_failed and np.any(~ok):
        ax.plot(xs[~ok], np.zeros(int(np.sum(~ok))), "x", color="red", ms=9, mew=2,
                transform=ax.get_xaxis_transform(), clip_on=False,
                label=f"failed ({int(np.sum(~ok))})")
    ax.set_xlabel(parameter)
    ax.set_ylabel(metric)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return ax


def _indices(result, metric):
    if metric is None:  # the first output that has indices
        usable = [m for m in result.outputs if "error" not in result.analysis.get(m, {"error": 1})]
        metric = usable[0] if usable else result.outputs[0]
    entry = result.analysis.get(metric)
    if entry is None:
        raise ValueError(f"The 'metric' parameter must be one of {sorted(result.analysis)}. "
                         f"Got {metric!r} instead.")
    if "error" in entry:
        raise ValueError(f"No indices of {metric!r}: {entry['error']}")
    return metric, entry


def plot_sobol(result, metric=None, *, ax=None):
    """First-order and total indices with their confidence intervals as bars.

    Works for Sobol and eFAST results (``S1``, ``ST`` and their ``_conf``).
    """
    ax = _axes(ax)
    metric, e = _indices(result, metric)
    names = e["names"]
    k = np.arange(len(names))
    w = 0.38
    ax.bar(k - w / 2, e["S1"], w, yerr=e.get("S1_conf"), capsize=3, label="first order $S_1$")
    ax.bar(k + w / 2, e["ST"], w, yerr=e.get("ST_conf"), capsize=3, label="total $S_T$")
    ax.set_xticks(k, names, rotation=30, ha="right")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel(f"index of {metric}")
    ax.set_title(f"{result.design.upper() if result.design == 'fast' else 'Sobol'} "
                 f"indices ({len(result.table)} runs)")
    ax.legend(loc="best")
    ax.grid(True, axis="y", alpha=0.3)
    return ax


def plot_morris(result, metric=None, *, ax=None):
    """Morris screening: ``sigma`` against ``mu*``, each parameter labelled."""
    ax = _axes(ax)
    metric, e = _indices(result, metric)
    mu, sigma = np.asarray(e["mu_star"]), np.asarray(e["sigma"])
    ax.errorbar(mu, sigma, xerr=e.get("mu_star_conf"), fmt="o", capsize=3)
    big = mu >= 0.05 * float(np.max(mu, initial=0.0))
    for name, a, b, show in zip(e["names"], mu, sigma, big):
        if show:
            ax.annotate(name, (a, b), textcoords="offset points", xytext=(4, 4), fontsize=8)
    small = [n for n, show in zip(e["names"], big) if not show]
    if small:  # clustered at the origin: list them instead of overprinting
        ax.text(0.98, 0.02, "mu* < 5 % of the largest:\n" + "\n".join(small),
                transform=ax.transAxes, ha="right", va="bottom", fontsize=7,
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "grey"})
    top = max(float(np.max(mu, initial=0)), float(np.max(sigma, initial=0))) * 1.1 or 1.0
    ax.plot([0, top], [0, top], ":", color="grey", lw=0.8, label=r"$\sigma = \mu^*$")
    ax.set_xlabel(r"$\mu^*$ (mean |elementary effect|)")
    ax.set_ylabel(r"$\sigma$ (spread: nonlinearity, interactions)")
    ax.set_title(f"Morris screening of {metric}")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    return ax


def plot_heatmap(result, metric=None, x=None, y=None, *, ax=None, log=None):
    """A two-parameter grid as a heat map; failed cells hatched and marked."""
    import matplotlib.colors as mcolors
    from matplotlib.patches import Rectangle

    ax = _axes(ax)
    metric = _metric(result, metric)
    if x is None or y is None:
        if len(result.parameters) < 2:
            raise ValueError("plot_heatmap needs a grid of two parameters; the study "
                             f"varies {list(result.parameters)}.")
        x, y = x or result.parameters[0], y or result.parameters[1]
    t = result.table
    xs, ys = list(dict.fromkeys(sorted(t[x]))), list(dict.fromkeys(sorted(t[y])))
    z = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros_like(z, dtype=bool)
    for _, row in t.iterrows():
        i, j = ys.index(row[y]), xs.index(row[x])
        if row["status"] == "ok":
            z[i, j] = row[metric]
        else:
            failed[i, j] = True
    finite = z[np.isfinite(z)]
    if log is None:
        log = finite.size > 1 and np.all(finite > 0) and finite.max() / finite.min() > 100
    norm = mcolors.LogNorm() if log else None
    mesh = ax.pcolormesh(np.arange(len(xs) + 1) - 0.5, np.arange(len(ys) + 1) - 0.5,
                         np.ma.masked_invalid(z), norm=norm, shading="flat")
    ax.figure.colorbar(mesh, ax=ax, label=metric)
    for i, j in zip(*np.nonzero(failed)):
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="xx",
                               edgecolor="red"))
        ax.text(j, i, "failed", ha="center", va="center", color="red", fontsize=7)
    ax.set_xticks(range(len(xs)), [f"{v:.3g}" if isinstance(v, float) else str(v) for v in xs],
                  rotation=30, ha="right")
    ax.set_yticks(range(len(ys)), [f"{v:.3g}" if isinstance(v, float) else str(v) for v in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    return ax


def plot_local(result, metric=None, *, ax=None):
    """Normalised local sensitivities as bars; unresolved ones hatched."""
    ax = _axes(ax)
    metric, e = _indices(result, metric)
    names = list(e)
    vals = [e[n]["normalised"] for n in names]
    bars = ax.bar(range(len(names)), vals)
    for bar, n in zip(bars, names):
        if not e[n]["resolved"]:
            bar.set_hatch("//")
            bar.set_facecolor("lightgrey")
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel(f"normalised sensitivity of {metric}")
    ax.grid(True, axis="y", alpha=0.3)
    return ax


def plot_result(result, metric=None, *, ax=None):
    """The plot that suits the design of ``result``."""
    d = result.design
    if d in ("sobol", "fast"):
        return plot_sobol(result, metric, ax=ax)
    if d == "morris":
        return plot_morris(result, metric, ax=ax)
    if d == "local":
        return plot_local(result, metric, ax=ax)
    if d == "grid" and len(result.parameters) == 2:
        return plot_heatmap(result, metric, ax=ax)
    ax = _axes(ax)
    for p in result.parameters:
        plot_sweep(result, metric, p, ax=ax, label=p)
    if len(result.parameters) > 1:
        ax.set_xlabel("parameter value")
    return ax
