"""The paper's Section 5: Cases 1-3, their figures and their metrics."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from .._simulate import simulate
from .._validation import check_int, check_real, fail
from ..systems import paper as _paper
from .._files import write_atomic
from .metrics import paper_metrics

__all__ = ["run_case", "plot_case", "reproduce", "write_json_atomic"]


def run_case(case, gain="bounded", t_final=10.0, n_points=2001, **overrides):
    """Simulate Case 1, 2 or 3 with the parameters of (26).

    Parameters
    ----------
    case : {1, 2, 3}
        1: no failure; 2: ``u1`` stuck at 45 from 3 s; 3: ``u2`` stuck at 40
        from 3 s and ``u1`` at 40 % from 6 s.
    gain : HighGain or {"bounded", "literal", "polynomial", "constant"}
        Reading of the high-gain function (NOTES.md item 3).
    t_final : float, > 0, default=10.0
    n_points : int, >= 2, default=2001
    **overrides
        Keywords of :func:`hysteresis_ftc.systems.closed_loop` replacing
        the paper's values (``Gamma=0.05``, ``lag=1e-3``, ...).

    Returns
    -------
    control.TimeResponseData
        With ``response.params`` recording the case, the gain, the horizon
        and the overrides, and ``response.wall_s`` the wall time.

    Raises
    ------
    hysteresis_ftc.SimulationError
        If the integration fails (the literal gain does, near t = 2 s).
    """
    if case not in _paper.CASES:
        fail("run_case", "case", f"one of {sorted(_paper.CASES)}", case)
    t_final = check_real("run_case", "t_final", t_final, low=0.0, closed="neither")
    n_points = check_int("run_case", "n_points", n_points, low=2)
    loop = _paper.closed_loop_case(case, gain=gain, **overrides)
    start = time.perf_counter()
    response = simulate(loop, t_final, n_points=n_points)
    response.wall_s = time.perf_counter() - start
    gain_name = gain if isinstance(gain, str) else gain.name
    response.params = dict(case=case, gain=gain_name, t_final=t_final,
                           n_points=n_points, **{k: repr(v) for k, v in overrides.items()})
    return response


def plot_case(response, axes=None):
    """Draw the paper's figure pair for one case.

    Parameters
    ----------
    response : control.TimeResponseData
        From :func:`run_case`.
    axes : sequence of 2 matplotlib Axes, optional
        Where to draw: output, reference and error; actuator outputs
        ``u_1``, ``u_2``. New figures are made when omitted.

    Returns
    -------
    list of matplotlib.figure.Figure
        The figures drawn on (two when ``axes`` is omitted).
    """
    import matplotlib.pyplot as plt

    if axes is None:
        figs = [plt.figure(figsize=(6.4, 4.0)) for _ in range(2)]
        axes = [f.add_subplot() for f in figs]
    else:
        if len(axes) != 2:
            fail("plot_case", "axes", "a sequence of 2 matplotlib Axes", axes)
        figs = list(dict.fromkeys(ax.figure for ax in axes))
    t, out = response.time, response.outputs
    ax = axes[0]
    ax.plot(t, out["y"], label="$y$")
    ax.plot(t, out["y_r"], "--", label="$y_r$")
    ax.plot(t, out["e"], label="$e = y - y_r$")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper right")
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    for lab in response.output_labels:
        if lab.startswith("u["):
            j = int(lab[2:-1]) + 1
            ax.plot(t, out[lab], label=f"$u_{j}$")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper right")
    ax.grid(True, alpha=0.3)
    case = getattr(response, "params", {}) or {}
    if "case" in case:
        axes[0].set_title(f"Case {case['case']}: output, reference and error")
        axes[1].set_title(f"Case {case['case']}: actuator outputs")
    return figs


def write_json_atomic(path, data):
    """Write ``data`` as JSON so that an interrupted write leaves no corrupt file."""
    write_atomic(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


def _savefig_atomic(fig, path):
    path = Path(path)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    fig.savefig(tmp, dpi=120, bbox_inches="tight")
    os.replace(tmp, path)


def reproduce(out_dir, cases=(1, 2, 3), gain="bounded", t_final=10.0,
              n_points=2001, log=print):
    """Run the paper's cases and write ``fig1.png .. fig6.png`` and ``metrics.json``.

    Case ``k`` gives ``fig(2k-1).png`` (output, reference, error) and
    ``fig(2k).png`` (``u_1``, ``u_2``), numbered as in the paper. A case
    whose simulation fails is recorded in ``metrics.json`` with its status
    and message, and the others still run.

    Returns
    -------
    dict
        The content of ``metrics.json``: one entry per case.
    """
    import matplotlib.pyplot as plt

    from .._simulate import SimulationError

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
        try:
            response = run_case(case, gain=gain, t_final=t_final, n_points=n_points)
            entry = dict(paper_metrics(response), status="ok", message="")
        except SimulationError as exc:
            response = exc.response
            entry = dict(status="failed", message=str(exc), t_reached=exc.t_reached)
        entry["wall_s"] = time.perf_counter() - start
        entry["gain"] = gain if isinstance(gain, str) else gain.name
        metrics[key] = entry
        if response is not None and response.time.size > 1:
            figs = plot_case(response)
            if entry["status"] != "ok":
                for f in figs:
                    f.axes[0].set_title(f"Case {case} ({entry['gain']}): stopped at "
                                        f"t = {entry['t_reached']:.3g} s")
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
