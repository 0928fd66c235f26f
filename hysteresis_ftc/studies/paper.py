"""The paper's Section 5: Cases 1-3, their figures and their metrics."""

from __future__ import annotations

import datetime
import inspect
import json
import numbers
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..declare import check_int, check_real, fail
from ..simulation import SimulationError, simulate
from ..systems import paper as _paper
from ._files import write_atomic
from .metrics import paper_metrics

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Callable, Iterable, Sequence

    import control as ct
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..gains import HighGain

__all__ = ["run_case", "plot_case", "failure_label", "solver_options", "reproduce",
           "write_json_atomic"]


def solver_options() -> dict[str, Any]:
    """The solver options :func:`run_case` simulates with: the simulator's defaults.

    Returns
    -------
    dict
        ``method``, ``rtol``, ``atol``, ``max_step``, ``max_steps``,
        ``driver``, read from the signature of :func:`hysteresis_ftc.simulate`
        (``method`` ``None`` and ``driver`` ``"auto"``: :func:`run_case`
        records the driver and method a run used).

    Examples
    --------
    >>> from hysteresis_ftc.studies.paper import solver_options
    >>> options = solver_options()
    >>> options["rtol"], options["atol"], options["driver"]
    (1e-06, 1e-08, 'auto')
    """
    defaults = inspect.signature(simulate).parameters
    return {k: defaults[k].default for k in ("method", "rtol", "atol", "max_step",
                                             "max_steps", "driver")}


#: The loops :func:`run_case` built, by their arguments (a few: one per
#: case and gain reading a script compares).
_LOOPS: dict[Any, Any] = {}


def _case_loop(case, gain, overrides):
    """The loop of ``case``, built once for the same (hashable) arguments.

    Building it (the blocks, their interconnection) costs about a third of
    what simulating the paper's 10 s costs on the compiled path; a script
    that runs a case again, or each case for several readings of the gain,
    builds each loop once. A loop is not changed by simulating it.
    """
    try:
        key = (case, gain, tuple(sorted(overrides.items())))
        hash(key)
    except TypeError:  # a list, an array or a block among the overrides
        return _paper.closed_loop_case(case, gain=gain, **overrides)
    loop = _LOOPS.get(key)
    if loop is None:
        while len(_LOOPS) >= 16:
            _LOOPS.pop(next(iter(_LOOPS)))
        loop = _LOOPS[key] = _paper.closed_loop_case(case, gain=gain, **overrides)
    return loop


def run_case(case: int, gain: str | HighGain = "bounded", t_final: float = 10.0,
             n_points: int = 2001, **overrides: Any) -> ct.TimeResponseData:
    """Simulate Case 1, 2 or 3 with the parameters of (26) (see :ref:`paper-values`).

    Parameters
    ----------
    case : {1, 2, 3}
        1: no failure; 2: ``u1`` stuck at 45 from 3 s; 3: ``u2`` stuck at 40
        from 3 s and ``u1`` at 40 % from 6 s.
    gain : HighGain or {"bounded", "literal", "polynomial", "constant"}
        Reading of the high-gain function (Theory, item 3).
    t_final : float, > 0, default=10.0
    n_points : int, >= 2, default=2001
    **overrides
        Keywords of :func:`hysteresis_ftc.systems.closed_loop` replacing
        the paper's values (``Gamma=0.05``, ``lag=1e-3``, ...).

    Returns
    -------
    control.TimeResponseData
        With ``response.params`` recording the case, the gain, the horizon,
        the solver options (:func:`solver_options`) and the overrides,
        ``response.wall_s`` the wall time and ``response.system`` the loop
        simulated (its failures are what :func:`plot_case` marks).

    Raises
    ------
    hysteresis_ftc.SimulationError
        If the integration fails (the literal gain does, near t = 2 s).

    Examples
    --------
    Case 2 over 4 s: the first actuator sticks at 45 from 3 s, and the
    error a second later is of the order of the floor (Theory, item 4):

    >>> import numpy as np
    >>> from hysteresis_ftc.studies.paper import run_case
    >>> response = run_case(2, t_final=4.0, n_points=401)
    >>> response.params["case"], float(response.time[-1])
    (2, 4.0)
    >>> bool(np.max(np.abs(response.outputs["e"][response.time >= 3.0])) < 0.05)
    True
    """
    if case not in _paper.CASES:
        fail("run_case", "case", f"one of {sorted(_paper.CASES)}", case)
    t_final = check_real("run_case", "t_final", t_final, low=0.0, closed="neither")
    n_points = check_int("run_case", "n_points", n_points, low=2)
    loop = _case_loop(case, gain, overrides)
    gain_name = gain if isinstance(gain, str) else gain.name
    params: dict[str, Any] = dict(case=case, gain=gain_name, t_final=t_final,
                                  n_points=n_points, solver=solver_options(),
                                  **{k: repr(v) for k, v in overrides.items()})
    start = time.perf_counter()
    try:
        response = simulate(loop, t_final, n_points=n_points)
    except SimulationError as exc:
        if exc.response is not None:
            exc.response.system, exc.response.params = loop, params
        raise
    response.wall_s = time.perf_counter() - start
    used = getattr(response, "solver_stats", {})
    params["solver"].update({k: used[k] for k in ("driver", "method") if k in used})
    response.system, response.params = loop, params
    return response


#: Fraction of the horizon after which the actuator plots zoom on the steady
#: behaviour (the start-up swing of the high-gain controller is over by then).
STEADY_AFTER = 0.05


def failure_label(failure: object, actuator: int) -> str:
    """A short label of what ``failure`` does to actuator ``actuator`` (1-based).

    ``"u2 stuck at 40"``, ``"u1 floating"`` (stuck at 0), ``"u1 at 40 %"``
    (partial loss of effectiveness); a failure that ends (one with a
    ``failure`` and an ``until``, as an intermittent one) is its failure's
    label and ``"until t = ... s"``, and an effectiveness that is not a
    number (a drift ``rho(t)``) ``"u1 drifting"``. For a failure class it
    does not know, ``"u1: "`` and the object's ``repr`` when it is short,
    else its class name.

    Examples
    --------
    >>> from hysteresis_ftc.failures import PartialLoss, Stuck
    >>> from hysteresis_ftc.studies.paper import failure_label
    >>> failure_label(Stuck(at=3.0, value=40.0), 2), failure_label(PartialLoss(at=6.0, rho=0.4), 1)
    ('u2 stuck at 40', 'u1 at 40 %')
    """
    from ..failures import Failure

    u = f"u{actuator}"
    if isinstance(failure, Failure):
        return f"{u} {failure.describe()}"
    inner, until = getattr(failure, "failure", None), getattr(failure, "until", None)
    if inner is not None and isinstance(until, numbers.Real):
        return f"{failure_label(inner, actuator)} until t = {until:g} s"
    rho = getattr(failure, "rho", None)
    if rho is not None and not isinstance(rho, numbers.Real):
        return f"{u} drifting"
    text = repr(failure)
    return f"{u}: {text if len(text) <= 40 else type(failure).__name__}"


def _failure_instants(failure):
    """The instants at which ``failure`` acts: its ``at``, else its ``times``."""
    for attr in ("at", "times", "events"):
        value = getattr(failure, attr, None)
        if value is None:
            continue
        try:
            values = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
        except (TypeError, ValueError):
            return []
        return [float(v) for v in values if np.isfinite(v)]
    return []


def _marks_of(failure, actuator):
    """``[(t, tag, phrase)]`` of one failure: the line's tag, the title's phrase."""
    inner, until = getattr(failure, "failure", None), getattr(failure, "until", None)
    if inner is not None and isinstance(until, numbers.Real):  # a failure that ends
        label = failure_label(inner, actuator)
        return ([(t, label, f"{label} from t = {t:g} to {until:g} s")
                 for t in _failure_instants(failure)]
                + [(float(until), f"u{actuator} healthy again", None)])
    label = failure_label(failure, actuator)
    return ([(t, label, f"{label} from t = {t:g} s") for t in _failure_instants(failure)]
            or [(None, label, label)])


def _failure_marks(loop):
    """``[(t, tag, phrase), ...]`` of the failures recorded on ``loop``, in time order.

    The failures are read from the loop's own record
    (``block_info(loop).params["failures"]``, one entry per actuator, each
    ``None``, one failure or a sequence of them); a loop without a record has
    none.
    """
    from ..declare import block_info

    info = block_info(loop) if loop is not None else None
    entries = (info.params.get("failures") if info is not None else None) or []
    marks = []
    for j, entry in enumerate(entries, start=1):
        for failure in entry if isinstance(entry, (list, tuple)) else [entry]:
            if failure is not None:
                marks += _marks_of(failure, j)
    return sorted(marks, key=lambda m: (m[0] is None, m[0] or 0.0))


def _case_title(response, marks):
    """``"Case 3: u2 stuck at 40 from t = 3 s; u1 at 40 % from t = 6 s"``."""
    params = getattr(response, "params", None) or {}
    what = "; ".join(phrase for _, _, phrase in marks if phrase) or "no failure"
    head = f"Case {params['case']}" if "case" in params else getattr(response, "sysname", "")
    return f"{head}: {what}" if head else what


def _tag_rows(ax, marks, t_end):
    """``[(t, label, row)]``: the failure tags above ``ax``, stacked where they would overlap.

    A tag goes on the lowest row where it clears the tags already there,
    judged from the axes' width and the tags' lengths (8 pt text).
    """
    fig = ax.figure
    width_pt = max(ax.get_position().width * fig.get_figwidth() * 72.0, 1.0)
    placed, rows = [], []
    for t, label, _ in marks:
        if t is None or not 0.0 <= t <= t_end:
            continue
        x = t / (t_end or 1.0) * width_pt
        half = 0.3 * 8.0 * len(label) + 3.0
        row = 0
        while any(r == row and abs(x - x0) < half + h0 for x0, h0, r in rows):
            row += 1
        rows.append((x, half, row))
        placed.append((t, label, row))
    return placed


def _title_pad(tags):
    """Room between an axes and its title for ``tags`` rows of failure tags."""
    return 6 + 11 * (1 + max((row for _, _, row in tags), default=-1))


def _mark_failures(ax, tags):
    """A dotted vertical line per failure instant, its tag above the axes."""
    for t, label, row in tags:
        ax.axvline(t, color="0.25", ls=":", lw=1.2, zorder=1.5, label="_failure")
        ax.annotate(label, (t, 1.0), xycoords=ax.get_xaxis_transform(),
                    xytext=(0, 2 + 11 * row), textcoords="offset points", ha="center",
                    va="bottom", fontsize=8, color="0.25", gid="failure",
                    annotation_clip=False)


def _legend_outside(ax):
    """The legend right of the axes, where it cannot cover a curve."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
              fontsize=9)


def plot_case(response: ct.TimeResponseData, axes: Sequence[Axes] | np.ndarray | None = None,
              *, loop: ct.InterconnectedSystem | None = None,
              steady_after: float | None = None) -> list[Figure]:
    """Draw the paper's figure pair for one case, failures marked.

    The first figure holds the output ``y``, the reference ``y_r`` and the
    error ``e``; the second the actuator outputs ``u_j`` in two panels: the
    whole run (where the start-up swing of the high-gain terms sets the
    scale) above, and below the same signals zoomed on their values after
    ``steady_after``, so that the steady behaviour and the failures read at
    their own scale. Each failure instant is a dotted vertical line labelled
    with what failed (``"u2 stuck at 40"``), and the titles say what fails
    in the case. Legends sit right of the axes, clear of the curves.

    Parameters
    ----------
    response : control.TimeResponseData
        From :func:`run_case` (or :func:`hysteresis_ftc.simulate` with
        ``loop`` given).
    axes : sequence of 2 or 3 matplotlib Axes, optional
        Where to draw: the output axes, then either one actuator axes (drawn
        zoomed after ``steady_after``, the start-up swing off its scale) or
        two (the whole run, then the zoom). Two new figures are made when
        omitted.
    loop : control.InterconnectedSystem, optional
        The simulated loop, whose recorded failures are marked; by default
        ``response.system``, which :func:`run_case` sets.
    steady_after : float, >= 0, optional
        Start of the zoomed window in seconds; by default
        5 % of the horizon.

    Returns
    -------
    list of matplotlib.figure.Figure
        The figures drawn on (two when ``axes`` is omitted).

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from hysteresis_ftc.studies.paper import plot_case, run_case
    >>> figures = plot_case(run_case(2, t_final=4.0, n_points=401))
    >>> [len(figure.axes) for figure in figures]
    [1, 2]
    >>> figures[0].axes[0].get_title().splitlines()
    ['Case 2: u1 stuck at 45 from t = 3 s', 'output, reference and error']
    """
    import matplotlib.pyplot as plt

    t, out = np.asarray(response.time), response.outputs
    t_end = float(t[-1]) if t.size else 0.0
    if steady_after is None:
        steady_after = STEADY_AFTER * t_end
    steady_after = check_real("plot_case", "steady_after", steady_after, low=0.0)
    if axes is None:
        figs = [plt.figure(figsize=(9.0, 4.2), layout="constrained"),
                plt.figure(figsize=(9.0, 6.0), layout="constrained")]
        ax_out = figs[0].add_subplot()
        ax_full, ax_zoom = figs[1].subplots(
            2, 1, sharex=True, gridspec_kw={"height_ratios": [1, 2]})
    else:
        axes = list(axes) if isinstance(axes, (list, tuple, np.ndarray)) else axes
        if not isinstance(axes, list) or len(axes) not in (2, 3):
            fail("plot_case", "axes", "a sequence of 2 or 3 matplotlib Axes", axes)
        ax_out, *act = axes
        ax_full, ax_zoom = (None, act[0]) if len(act) == 1 else act
        figs = list(dict.fromkeys(ax.figure for ax in axes))
    if loop is None:
        loop = getattr(response, "system", None)
    marks = _failure_marks(loop)
    title = _case_title(response, marks)
    tags = {ax: _tag_rows(ax, marks, t_end)
            for ax in (ax_out, ax_full, ax_zoom) if ax is not None}

    ax_out.plot(t, out["y"], label="output $y$")
    ax_out.plot(t, out["y_r"], "--", label="reference $y_r$")
    ax_out.plot(t, out["e"], label="error $e = y - y_r$")
    ax_out.set_ylabel("$y$, $y_r$, $e$")
    ax_out.set_title(f"{title}\noutput, reference and error", pad=_title_pad(tags[ax_out]))

    labels = [lab for lab in response.output_labels if lab.startswith("u[")]
    us = {f"$u_{int(lab[2:-1]) + 1}$": np.asarray(out[lab]) for lab in labels}
    for ax in (a for a in (ax_full, ax_zoom) if a is not None):
        for name, u in us.items():
            ax.plot(t, u, label=name)
        ax.set_ylabel("actuator output $u_j$")
    if ax_full is not None:
        ax_full.set_title(f"{title}\nactuator outputs over the whole run",
                          pad=_title_pad(tags[ax_full]))
        ax_zoom.set_title(f"zoomed after the start-up, t \u2265 {steady_after:.2g} s",
                          fontsize=10, pad=_title_pad(tags[ax_zoom]))
    else:
        ax_zoom.set_title(f"{title}\nactuator outputs (zoomed after t = "
                          f"{steady_after:.2g} s)", pad=_title_pad(tags[ax_zoom]))
    steady = t >= steady_after
    if us and np.any(steady) and steady_after > 0:
        values = np.concatenate([u[steady] for u in us.values()])
        low, high = float(values.min()), float(values.max())
        span = (high - low) or max(1.0, abs(high))
        low, high = low - 0.08 * span, high + 0.08 * span
        whole = np.concatenate(list(us.values()))
        if whole.min() < low or whole.max() > high:
            ax_zoom.set_ylim(low, high)
            ax_zoom.axvspan(0.0, steady_after, color="0.85", alpha=0.6, lw=0,
                            label=f"start-up, off scale\n(range {whole.min():.3g} "
                                  f"to {whole.max():.3g})")
    for ax in (a for a in (ax_out, ax_full, ax_zoom) if a is not None):
        _mark_failures(ax, tags[ax])
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0.0, t_end or None)
        _legend_outside(ax)
    ax_out.set_xlabel("time $t$ [s]")
    ax_zoom.set_xlabel("time $t$ [s]")
    return figs


def write_json_atomic(path: str | os.PathLike[str], data: Any) -> None:
    """Write ``data`` as JSON so that an interrupted write leaves no corrupt file.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> from hysteresis_ftc.studies.paper import write_json_atomic
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = pathlib.Path(folder, "metrics.json")
    ...     write_json_atomic(path, {"case1": {"rms_e": 0.03}})
    ...     json.loads(path.read_text())
    {'case1': {'rms_e': 0.03}}
    """
    write_atomic(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


#: Resolution of the saved figures: 9 in wide at 200 dpi is 1800 px.
SAVE_DPI = 200


def _savefig_atomic(fig, path):
    path = Path(path)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    fig.savefig(tmp, dpi=SAVE_DPI, bbox_inches="tight")
    os.replace(tmp, path)


def _package_version():
    from .. import __version__

    return __version__


def reproduce(out_dir: str | os.PathLike[str], cases: Iterable[int] = (1, 2, 3),
              gain: str | HighGain = "bounded", t_final: float = 10.0, n_points: int = 2001,
              log: Callable[[str], object] | None = print) -> dict[str, Any]:
    """Run the paper's cases and write ``fig1.png .. fig6.png`` and ``metrics.json``.

    Case ``k`` gives ``fig(2k-1).png`` (output, reference, error) and
    ``fig(2k).png`` (``u_1``, ``u_2``), numbered as in the paper and drawn
    by :func:`plot_case`. A case whose simulation fails is recorded in
    ``metrics.json`` with its status and message, and the others still run.

    Returns
    -------
    dict
        The content of ``metrics.json``: one entry per case (``"case1"``
        ...), each with the metrics of :func:`~hysteresis_ftc.studies.metrics.paper_metrics`,
        ``status`` and ``message``, and what produced it: ``gain``,
        ``t_final``, ``n_points``, ``solver`` (:func:`solver_options`, with
        the driver and method the run used),
        ``package_version``, ``date`` (UTC, ISO 8601) and ``wall_s``.

    Examples
    --------
    >>> import os, tempfile
    >>> from hysteresis_ftc.studies.paper import reproduce
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     results = reproduce(folder, cases=(1,), t_final=0.5, n_points=51, log=None)
    ...     sorted(os.listdir(folder))
    ['fig1.png', 'fig2.png', 'metrics.json']
    >>> results["case1"]["status"]
    'ok'
    """
    import matplotlib.pyplot as plt

    from ..simulation import SimulationError

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics_path = out_dir / "metrics.json"
    metrics = {}
    if metrics_path.exists():
        try:
            metrics = json.loads(metrics_path.read_text())
        except json.JSONDecodeError:
            metrics = {}
    for case in cases:
        key = f"case{case}"
        start = time.perf_counter()
        solver = solver_options()
        try:
            response = run_case(case, gain=gain, t_final=t_final, n_points=n_points)
            entry: dict[str, Any] = dict(paper_metrics(response), status="ok", message="")
            solver = response.params["solver"]
        except SimulationError as exc:
            response = exc.response
            entry = dict(status="failed", message=str(exc), t_reached=exc.t_reached)
        entry["wall_s"] = time.perf_counter() - start
        entry.update(gain=gain if isinstance(gain, str) else gain.name, t_final=t_final,
                     n_points=n_points, solver=solver,
                     package_version=_package_version(),
                     date=datetime.datetime.now(datetime.UTC).isoformat(
                         timespec="seconds"))
        metrics[key] = entry
        if response is not None and response.time.size > 1:
            figs = plot_case(response)
            if entry["status"] != "ok":
                for f in figs:
                    f.suptitle(f"the simulation ({entry['gain']} gain) stopped at "
                               f"t = {entry['t_reached']:.3g} s", color="C3")
            for k, fig in enumerate(figs):
                _savefig_atomic(fig, out_dir / f"fig{2 * case - 1 + k}.png")
                plt.close(fig)
        write_json_atomic(metrics_path, metrics)
        if log is not None:
            if entry["status"] == "ok":
                log(f"case {case}: max|e| over last 1 s = {entry['max_abs_e_last_1s']:.3e}, "
                    f"rms e = {entry['rms_e']:.3e}, max|u| = "
                    f"{np.round(entry['max_abs_u'], 2).tolist()} ({entry['wall_s']:.1f} s)")
            else:
                log(f"case {case}: FAILED: {entry['message']}")
    return metrics
