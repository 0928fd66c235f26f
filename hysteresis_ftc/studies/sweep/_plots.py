"""Plots of a study: sweep curves, Sobol bars, Morris mu*-sigma, heat maps.

Each function draws on ``ax`` (a new figure when omitted) and returns the
Axes; :func:`plot_study` draws every output of a study, one panel each, on
a new figure. Failed runs are never silently dropped: sweep curves mark
them with a red cross at the bottom of the axes, heat maps hatch their
cells. Axes carry readable labels (:func:`parameter_label`,
:func:`~hysteresis_ftc.studies.metrics.metric_label`), not column names.
"""

from __future__ import annotations

import importlib
import math
import re
import textwrap
from typing import TYPE_CHECKING

import numpy as np

from ..metrics import metric_label

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Sequence

    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ._results import StudyResult

__all__ = ["plot_sweep", "plot_sobol", "plot_morris", "plot_heatmap", "plot_local",
           "plot_result", "plot_study", "parameter_label"]

_GREEK = {"alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota",
          "kappa", "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "phi", "chi",
          "psi", "omega", "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Phi",
          "Psi", "Omega"}
# what a parameter is, where its symbol does not say it, and the unit of time
_MEANING = {"at": ("instant", "t_F", "s"), "value": ("stuck value", "u_k", None),
            "rho": ("effectiveness", r"\rho", None), "tau": ("time constant", r"\tau", "s"),
            "Ts": ("sampling period", "T_s", "s")}


def _symbol(name):
    """``"Gamma_k"`` -> ``\\Gamma_k``, ``"chi1"`` -> ``\\chi_1``, ``"c[0]"`` -> ``c_1``."""
    m = re.match(r"^([A-Za-z]+?)_?(\d+)?(?:\[(\d+)\])?$", name)
    if m is None:
        head, tail = (name.split("_", 1) + [""])[:2]
        head = rf"\{head}" if head in _GREEK else head
        return rf"{head}_{{{tail}}}" if tail else head
    head, digits, index = m.groups()
    if head in _GREEK:
        head = rf"\{head}"
    elif len(head) > 1:
        return rf"\mathrm{{{name}}}" if not (digits or index) else \
            rf"\mathrm{{{head}}}_{{{digits or int(index) + 1}}}"
    sub = digits or (str(int(index) + 1) if index is not None else "")
    return f"{head}_{{{sub}}}" if sub else head


def parameter_label(name: str) -> str:
    """A readable label of a study parameter, with its unit where it has one.

    ``"lag.tau"`` -> ``"lag time constant $\\tau$ [s]"``,
    ``"actuator1.chi1"`` -> ``"actuator1 $\\chi_1$"``,
    ``"failure1.at"`` -> ``"failure1 instant $t_F$ [s]"``; a name without a
    block (``"case"``, ``"gain"``) is returned as it is.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import parameter_label
    >>> parameter_label("lag.tau"), parameter_label("gain")
    ('lag time constant $\\\\tau$ [s]', 'gain reading')
    """
    if not isinstance(name, str) or "." not in name:
        return {"gain": "gain reading"}.get(name, str(name))
    block, leaf = name.rsplit(".", 1)
    what, symbol, unit = _MEANING.get(leaf, ("", _symbol(leaf), None))
    words = " ".join(w for w in (block, what) if w)
    return f"{words} ${symbol}$" + (f" [{unit}]" if unit else "")


def _metric_functions(result):
    """The study's own metric functions (for their ``labels``), those that import."""
    refs = ((result.spec or {}).get("metrics") or {}).get("functions") or []
    found = []
    for ref in refs:
        if callable(ref):
            found.append(ref)
            continue
        mod, _, attr = str(ref).partition(":")
        try:
            obj = importlib.import_module(mod)
            for part in attr.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError, ValueError):
            continue
        found.append(obj)
    return found


def _mlabel(result, metric):
    return metric_label(metric, _metric_functions(result))


def _title(result, what):
    return f"{result.name}: {what}"


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt
        _, ax = plt.subplots(figsize=(8.5, 4.6), layout="constrained")
    return ax


def _metric(result, metric):
    metric = metric or result.outputs[0]
    if metric not in result.table:
        columns = ", ".join(c for c in result.table.columns if c not in result.parameters)
        raise ValueError(f"The 'metric' parameter must be a column of the table "
                         f"({columns}). Got {metric!r} instead.")
    return metric


def _logscale(values):
    v = np.asarray([x for x in values if isinstance(x, (int, float))], dtype=float)
    v = v[np.isfinite(v)]
    return v.size > 1 and np.all(v > 0) and v.max() / v.min() >= 50


def plot_sweep(result: StudyResult, metric: str | None = None, parameter: str | None = None,
               *, ax: Axes | None = None, logy: bool | None = None, label: str | None = None,
               mark_failed: bool = True) -> Axes:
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

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop, OneAtATime, Study, plot_sweep
    >>> study = Study(Loop.paper(1), OneAtATime({"adaptation.Gamma": [5e-4, 5e-2]}),
    ...               t_final=0.05, n_points=11, name="doc")
    >>> ax = plot_sweep(study.run(engine="serial", progress=False))
    >>> ax.get_xlabel(), len(ax.lines)
    ('adaptation $\\\\Gamma$', 1)
    """
    ax = _axes(ax)
    metric = _metric(result, metric)
    parameter = parameter or result.parameters[0]
    t: pd.DataFrame = result.table  # StudyResult.table is declared an object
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
    ax.plot(xs[ok], y[ok], "o-", label=label or _mlabel(result, metric))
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
    ax.set_xlabel(parameter_label(parameter))
    ax.set_ylabel(_mlabel(result, metric))
    if not ax.get_title():
        ax.set_title(_title(result, f"{_mlabel(result, metric)} against "
                                    f"{parameter_label(parameter)}"), fontsize=10)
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


def plot_sobol(result: StudyResult, metric: str | None = None, *,
               ax: Axes | None = None) -> Axes:
    """First-order and total indices with their confidence intervals as bars.

    Works for Sobol and eFAST results (``S1``, ``ST`` and their ``_conf``).

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop, Sobol, Study, plot_sobol
    >>> study = Study(Loop.paper(1), Sobol({"adaptation.Gamma": (1e-3, 1e-1)}, n=2),
    ...               t_final=0.05, n_points=11, name="doc")
    >>> ax = plot_sobol(study.run(engine="serial", progress=False))
    >>> ax.get_title()
    'doc: Sobol indices (6 runs)'
    """
    ax = _axes(ax)
    metric, e = _indices(result, metric)
    table: pd.DataFrame = result.table  # StudyResult.table is declared an object
    names = e["names"]
    k = np.arange(len(names))
    w = 0.38
    ax.bar(k - w / 2, e["S1"], w, yerr=e.get("S1_conf"), capsize=3, label="first order $S_1$")
    ax.bar(k + w / 2, e["ST"], w, yerr=e.get("ST_conf"), capsize=3, label="total $S_T$")
    ax.set_xticks(k, [parameter_label(n) for n in names], rotation=30, ha="right")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("parameter")
    ax.set_ylabel(f"sensitivity index of {_mlabel(result, metric)}")
    ax.set_title(_title(result, f"{result.design.upper() if result.design == 'fast' else 'Sobol'} "
                                f"indices ({len(table)} runs)"), fontsize=10)
    ax.legend(loc="best")
    ax.grid(True, axis="y", alpha=0.3)
    return ax


def plot_morris(result: StudyResult, metric: str | None = None, *,
                ax: Axes | None = None) -> Axes:
    """Morris screening: ``sigma`` against ``mu*``, each parameter labelled.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop, Morris, Study, plot_morris
    >>> design = Morris({"adaptation.Gamma": (1e-3, 1e-1), "actuator1.chi1": (0.5, 1.5)},
    ...                 trajectories=2)
    >>> study = Study(Loop.paper(1), design, t_final=0.05, n_points=11, name="doc")
    >>> ax = plot_morris(study.run(engine="serial", progress=False))
    >>> ax.get_xlabel()
    '$\\\\mu^*$ (mean |elementary effect|)'
    """
    ax = _axes(ax)
    metric, e = _indices(result, metric)
    mu, sigma = np.asarray(e["mu_star"]), np.asarray(e["sigma"])
    ax.errorbar(mu, sigma, xerr=e.get("mu_star_conf"), fmt="o", capsize=3)
    big = mu >= 0.05 * float(np.max(mu, initial=0.0))
    for name, a, b, show in zip(e["names"], mu, sigma, big):
        if show:
            ax.annotate(parameter_label(name), (a, b), textcoords="offset points",
                        xytext=(4, 4), fontsize=8)
    small = [parameter_label(n) for n, show in zip(e["names"], big) if not show]
    if small:  # clustered at the origin: list them instead of overprinting
        ax.text(0.98, 0.02, "mu* < 5 % of the largest:\n" + "\n".join(small),
                transform=ax.transAxes, ha="right", va="bottom", fontsize=7,
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "grey"})
    top = max(float(np.max(mu, initial=0)), float(np.max(sigma, initial=0))) * 1.1 or 1.0
    ax.plot([0, top], [0, top], ":", color="grey", lw=0.8, label=r"$\sigma = \mu^*$")
    ax.set_xlabel(r"$\mu^*$ (mean |elementary effect|)")
    ax.set_ylabel(r"$\sigma$ (spread: nonlinearity, interactions)")
    ax.set_title(_title(result, f"Morris screening of {_mlabel(result, metric)}"),
                 fontsize=10)
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    return ax


def _levels(column):
    """The distinct values of a table column: sorted numbers, or names in the
    order the study gave them."""
    values = list(dict.fromkeys(column))
    if all(isinstance(v, (int, float, np.integer, np.floating)) for v in values):
        return sorted(values)
    return values


def plot_heatmap(result: StudyResult, metric: str | None = None, x: str | None = None,
                 y: str | None = None, *, ax: Axes | None = None, log: bool | None = None,
                 annotate: bool = False) -> Axes:
    """A grid of two parameters as a heat map; failed runs hatched and marked.

    A grid of more parameters is drawn over ``x`` and ``y`` (by default its
    first two) with each cell the median over the other parameters' values,
    as the title says; a cell where some of those runs failed says how many.
    With ``annotate``, each cell that has a value shows it.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Grid, Loop, Study, plot_heatmap
    >>> design = Grid({"adaptation.Gamma": [5e-4, 5e-2], "actuator1.chi1": [0.5, 1.5]})
    >>> study = Study(Loop.paper(1), design, t_final=0.05, n_points=11, name="doc")
    >>> ax = plot_heatmap(study.run(engine="serial", progress=False))
    >>> ax.get_xlabel(), ax.get_ylabel()
    ('adaptation $\\\\Gamma$', 'actuator1 $\\\\chi_{1}$')
    """
    import matplotlib.colors as mcolors
    from matplotlib.patches import Rectangle

    ax = _axes(ax)
    metric = _metric(result, metric)
    if x is None or y is None:
        if len(result.parameters) < 2:
            raise ValueError("plot_heatmap needs a grid of two parameters; the study "
                             f"varies {list(result.parameters)}.")
        x, y = x or result.parameters[0], y or result.parameters[1]
    t: pd.DataFrame = result.table  # StudyResult.table is declared an object
    xs, ys = _levels(t[x]), _levels(t[y])
    z = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros(z.shape, dtype=int)
    runs = np.zeros(z.shape, dtype=int)
    cells: dict[tuple[int, int], list[float]] = {}
    for _, row in t.iterrows():
        i, j = ys.index(row[y]), xs.index(row[x])
        runs[i, j] += 1
        if row["status"] == "ok":
            cells.setdefault((i, j), []).append(row[metric])
        else:
            failed[i, j] += 1
    for (i, j), values in cells.items():
        z[i, j] = np.median(values)
    finite = z[np.isfinite(z)]
    if log is None:
        log = bool(finite.size > 1 and np.all(finite > 0)
                   and finite.max() / finite.min() > 100)
    norm = mcolors.LogNorm() if log else None
    mesh = ax.pcolormesh(np.arange(len(xs) + 1) - 0.5, np.arange(len(ys) + 1) - 0.5,
                         np.ma.masked_invalid(z), norm=norm, shading="flat")
    ax.figure.colorbar(mesh, ax=ax, label=_mlabel(result, metric))
    if annotate:
        for i, j in zip(*np.nonzero(np.isfinite(z) & (failed == 0))):
            ax.text(j, i, f"{z[i, j]:.2g}", ha="center", va="center", fontsize=7,
                    # the stubs type Normalize.__call__ as returning any array-like
                    color="black" if mesh.norm(z[i, j]) > 0.5 else "white")  # type: ignore[operator]
    for i, j in zip(*np.nonzero(failed)):
        every = failed[i, j] == runs[i, j]
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False,
                               hatch="xx" if every else "..", edgecolor="red"))
        ax.text(j, i, "failed" if runs[i, j] == 1 else f"{failed[i, j]}/{runs[i, j]} failed",
                ha="center", va="center", color="red", fontsize=7)
    ax.set_xticks(range(len(xs)), [f"{v:.3g}" if isinstance(v, float) else str(v) for v in xs],
                  rotation=30, ha="right")
    ax.set_yticks(range(len(ys)), [f"{v:.3g}" if isinstance(v, float) else str(v) for v in ys])
    ax.set_xlabel(parameter_label(x))
    ax.set_ylabel(parameter_label(y))
    title = _title(result, _mlabel(result, metric))
    others = [p for p in result.parameters if p not in (x, y)]
    if runs.max(initial=0) > 1:
        title += f" (median over {', '.join(map(parameter_label, others)) or 'repeats'})"
    ax.set_title(title, fontsize=10)
    return ax


def plot_local(result: StudyResult, metric: str | None = None, *,
               ax: Axes | None = None) -> Axes:
    """Normalised local sensitivities as bars; unresolved ones hatched.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import LocalSensitivity, Loop, Study, plot_local
    >>> study = Study(Loop.paper(1), LocalSensitivity(["adaptation.Gamma"]), t_final=0.05,
    ...               n_points=11, name="doc")
    >>> ax = plot_local(study.run(engine="serial", progress=False))
    >>> ax.get_title()
    'doc: local sensitivities'
    """
    ax = _axes(ax)
    metric, e = _indices(result, metric)
    names = list(e)
    vals = [e[n]["normalised"] for n in names]
    bars = ax.bar(range(len(names)), vals)
    for bar, n in zip(bars, names):
        if not e[n]["resolved"]:
            bar.set_hatch("//")
            bar.set_facecolor("lightgrey")
    ax.set_xticks(range(len(names)), [parameter_label(n) for n in names], rotation=30,
                  ha="right")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("parameter")
    ax.set_ylabel(f"normalised sensitivity of {_mlabel(result, metric)}")
    ax.set_title(_title(result, "local sensitivities"), fontsize=10)
    ax.grid(True, axis="y", alpha=0.3)
    return ax


def plot_result(result: StudyResult, metric: str | None = None, *,
                ax: Axes | None = None) -> Axes:
    """The plot that suits the design of ``result``.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop, OneAtATime, Study, plot_result
    >>> study = Study(Loop.paper(1), OneAtATime({"adaptation.Gamma": [5e-4, 5e-2]}),
    ...               t_final=0.05, n_points=11, name="doc")
    >>> plot_result(study.run(engine="serial", progress=False)).get_xlabel()
    'adaptation $\\\\Gamma$'
    """
    d = result.design
    if d in ("sobol", "fast"):
        return plot_sobol(result, metric, ax=ax)
    if d == "morris":
        return plot_morris(result, metric, ax=ax)
    if d == "local":
        return plot_local(result, metric, ax=ax)
    if d == "grid" and len(result.parameters) >= 2:
        return plot_heatmap(result, metric, ax=ax)
    ax = _axes(ax)
    for p in result.parameters:
        plot_sweep(result, metric, p, ax=ax,
                   label=parameter_label(p) if len(result.parameters) > 1 else None)
    if len(result.parameters) > 1:
        ax.set_xlabel("parameter value")
        ax.set_title(_title(result, _mlabel(result, metric)), fontsize=10)
    return ax


def plot_study(result: StudyResult, metrics: Sequence[str] | None = None) -> Figure:
    """Every output of a study, one panel each, on a new figure.

    Each panel is :func:`plot_result` of one metric; a metric whose analysis
    failed gets a panel that says why instead. The figure's title is the
    study's name and description.

    Parameters
    ----------
    result : StudyResult
    metrics : sequence of str, optional
        The metrics to draw; ``result.outputs`` by default.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per metric, two columns from two metrics on, at least
        8.5 in wide (1700 px at 200 dpi).

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop, OneAtATime, Study, plot_study
    >>> study = Study(Loop.paper(1), OneAtATime({"adaptation.Gamma": [5e-4, 5e-2]}),
    ...               t_final=0.05, n_points=11, name="doc")
    >>> figure = plot_study(study.run(engine="serial", progress=False))
    >>> len(figure.axes)  # one panel per output: ise, max_abs_e_final
    2
    """
    import matplotlib.pyplot as plt

    metrics = list(metrics if metrics is not None else result.outputs)
    if not metrics:
        raise ValueError("The 'metrics' parameter of plot_study must name at least one "
                         "metric. Got [] instead.")
    ncols = 1 if len(metrics) == 1 else 2
    nrows = math.ceil(len(metrics) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(8.5 if ncols == 1 else 14.0,
                                                    0.6 + 4.2 * nrows),
                             layout="constrained", squeeze=False)
    for ax, metric in zip(axes.flat, metrics):
        try:
            plot_result(result, metric, ax=ax)
            # the figure's title names the study: each panel keeps the rest of its own
            ax.set_title(ax.get_title().removeprefix(f"{result.name}: ")
                         or _mlabel(result, metric), fontsize=10)
        except ValueError as exc:
            ax.set_axis_off()
            ax.set_title(_mlabel(result, metric), fontsize=10)
            ax.text(0.5, 0.5, f"not plotted: {exc}", ha="center", va="center",
                    wrap=True, transform=ax.transAxes, fontsize=9, color="C3")
    for ax in axes.flat[len(metrics):]:
        ax.set_axis_off()
    description = getattr(result, "spec", {}).get("study", {}).get("description", "")
    fig.suptitle(textwrap.fill(result.name + (f": {description}" if description else ""),
                               width=int(14 * ncols + 40)))
    return fig
