r"""Built-in study: the actuator lag :math:`\tau` going to zero.

Theory, item 5: the Bouc-Wen actuator needs :math:`\dot u_c`. The loop can
give it exactly (the chain rule along the closed loop) or, like a physical
actuator with finite bandwidth, through a first-order lag
:math:`\tau \dot w = u_c - w` whose :math:`\dot w` is explicit. As
:math:`\tau \to 0` the lagged loop should tend to the exact one. The study file
``specs/actuator_lag.toml`` sweeps ``tau`` over three decades on Case 2;
:func:`deviation_from_exact` measures ``max |y - y_exact|`` and
``max_j max |u_j - u_j,exact|`` against the same loop without lag, and
:func:`convergence_order` fits the order of the decay.

The lags start at ``w(0) = 0`` while the command starts at ``u_c(0) != 0``,
so ``u`` has a boundary layer of a few ``tau`` in which it differs from the
exact loop by ``O(1)``: ``dev_u`` is taken after ``10 tau``, ``dev_y`` over
the whole horizon (the layer's effect on ``y`` is ``O(tau)``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...simulation import simulate
from ..sweep import plot_sweep
from ._registry import run_builtin

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Mapping
    from os import PathLike

    import control as ct
    from matplotlib.axes import Axes

    from ..sweep import StudyResult

__all__ = ["run", "plot", "deviation_from_exact", "convergence_order"]

NAME = "actuator_lag"
_EXACT: dict[Any, Any] = {}


def _exact(response):
    loop, solver = response.loop, dict(response.solver)
    values = {k: v for k, v in response.params.items() if k != "lag.tau"}
    values["lag.tau"] = None
    key = (loop.token, repr(sorted(values.items())), repr(sorted(solver.items())))
    if key not in _EXACT:
        t_final, n_points = solver.pop("t_final"), solver.pop("n_points")
        _EXACT.clear()  # one reference per worker at a time is enough
        _EXACT[key] = simulate(loop.build(values), t_final, n_points=n_points, **solver)
    return _EXACT[key]


def deviation_from_exact(response: ct.TimeResponseData,
                         params: Mapping[str, Any]) -> dict[str, float]:
    """``dev_y = max |y - y_exact|`` and ``dev_u = max_j max_(t >= 10 tau) |u_j - u_j,exact|``.

    ``y_exact``, ``u_exact`` come from the same loop with ``lag.tau = None``
    (exact command derivative), simulated on the same grid with the same
    solver options (once per worker process).

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import actuator_lag
    >>> result = actuator_lag.run(engine="serial", progress=False, t_final=0.05, n_points=11,
    ...                           parameters={"lag.tau": [1e-3, 2e-3]})
    >>> [round(dev, 4) for dev in result.table["dev_y"]]  # this metric, one value per run
    [0.0027, 0.0057]
    >>> round(actuator_lag.convergence_order(result), 2)  # dev_y ~ tau: first order
    1.09
    """
    exact = _exact(response)
    out, ref = response.outputs, exact.outputs
    us = [lab for lab in response.output_labels if lab.startswith("u[")]
    tau = params["lag.tau"]
    after = np.asarray(response.time) >= (10 * tau if tau is not None else 0.0)
    dev_u = max((float(np.max(np.abs(np.asarray(out[u])[after] - np.asarray(ref[u])[after]),
                              initial=0.0)) for u in us), default=0.0)
    return {"dev_y": float(np.max(np.abs(np.asarray(out["y"]) - np.asarray(ref["y"])))),
            "dev_u": dev_u}


deviation_from_exact.labels = {  # type: ignore[attr-defined]  # read by metric_label
    "dev_y": r"max $|y - y_{exact}|$",
    "dev_u": r"max$_j$ max $|u_j - u_{j,exact}|$ after $10\tau$",
}


def convergence_order(result: StudyResult, metric: str = "dev_y", smallest: int = 3) -> float:
    """Slope of ``log metric`` against ``log tau`` over the ``smallest`` values of tau.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> import pandas as pd
    >>> from hysteresis_ftc.studies.builtin.actuator_lag import convergence_order
    >>> table = pd.DataFrame({"lag.tau": [1e-3, 2e-3, 4e-3], "dev_y": [1e-4, 4e-4, 1.6e-3],
    ...                       "status": ["ok", "ok", "ok"]})
    >>> round(convergence_order(SimpleNamespace(table=table)), 3)  # a StudyResult's table
    2.0
    """
    t = result.table[result.table["status"] == "ok"].sort_values("lag.tau")
    t = t[np.isfinite(t[metric]) & (t[metric] > 0)].head(smallest)
    if len(t) < 2:
        return float("nan")
    return float(np.polyfit(np.log(t["lag.tau"]), np.log(t[metric]), 1)[0])


def run(out: str | PathLike[str] | None = None, *, engine: str | Any = "joblib",
        workers: int | None = None, progress: bool = True,
        **overrides: Any) -> StudyResult:
    """Run the study; returns a :class:`~hysteresis_ftc.studies.sweep.StudyResult`.

    Parameters as in :func:`hysteresis_ftc.studies.builtin.adaptation_gain.run`.

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import actuator_lag
    >>> result = actuator_lag.run(engine="serial", progress=False, t_final=0.05, n_points=11,
    ...                           parameters={"lag.tau": [1e-3, 2e-3]})
    >>> result.table[["lag.tau", "dev_y"]].round(6).values.tolist()
    [[0.001, 0.002655], [0.002, 0.005652]]
    """
    return run_builtin(NAME, out, engine=engine, workers=workers, progress=progress,
                       **overrides)


def plot(result: StudyResult, ax: Axes | None = None) -> Axes:
    """Deviation from the exact loop against ``tau`` (log-log), slope-1 guide.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from hysteresis_ftc.studies.builtin import actuator_lag
    >>> result = actuator_lag.run(engine="serial", progress=False, t_final=0.05, n_points=11,
    ...                           parameters={"lag.tau": [1e-3, 2e-3]})
    >>> actuator_lag.plot(result).get_ylabel()
    'deviation from the exact-derivative loop'
    """
    ax = plot_sweep(result, "dev_y", "lag.tau", ax=ax, label=r"max $|y - y_{exact}|$",
                    logy=True)
    plot_sweep(result, "dev_u", "lag.tau", ax=ax, label=r"max $|u - u_{exact}|$",
               logy=True, mark_failed=False)
    t = result.table[result.table["status"] == "ok"].sort_values("lag.tau")
    if len(t):
        tau = t["lag.tau"].to_numpy()
        ref = t["dev_y"].to_numpy()[0] * tau / tau[0]
        ax.plot(tau, ref, ":", color="grey", label=r"slope 1 ($\propto \tau$)")
    ax.set_xlabel(r"lag time constant $\tau$ [s]")
    ax.set_ylabel("deviation from the exact-derivative loop")
    order = convergence_order(result)
    ax.set_title(f"Case 2: lagged actuators, observed order {order:.2f}")
    ax.legend(loc="best")
    return ax
