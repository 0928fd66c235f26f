"""Performance measures of a closed-loop response."""

from __future__ import annotations

import functools
import math
import re
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Callable, Mapping, Sequence

    import control as ct
    from numpy.typing import ArrayLike

__all__ = ["paper_metrics", "total_variation", "chattering", "integral_squared_error",
           "max_error_final", "recovery_time", "study_metrics", "metric_label"]


def total_variation(signal: ArrayLike) -> float:
    """``sum |s[k+1] - s[k]|``: a chattering measure of a sampled signal.

    Examples
    --------
    >>> from hysteresis_ftc.studies.metrics import total_variation
    >>> total_variation([0.0, 1.0, 0.0, 2.0])
    4.0
    """
    s = np.asarray(signal, dtype=float)
    return float(np.sum(np.abs(np.diff(s))))


def chattering(signal: ArrayLike, time: ArrayLike, *, start: float = 1.0,
               threshold: float = 1e-3) -> float:
    """Reversals per second of a signal, counting only swings above a threshold.

    A reversal is a turn of the signal (a sign change of its rate) after which
    it moves back by more than ``threshold`` times its range over the window;
    smaller wiggles are not counted. Applied to an actuator output, a smooth
    command reverses about twice per period of the reference (0.95 per
    second for the paper's ``sin 3t``), while a discontinuous robust term
    reverses at the rate it switches (thousands of times per second for the
    pure sign behind a 1 ms lag), limited here by the response's grid (at
    most one reversal per sample).

    Parameters
    ----------
    signal, time : array_like
        The sampled signal and its instants.
    start : float, >= 0, default=1.0
        Instant the window begins, in seconds (the start-up is left out).
    threshold : float, > 0, default=1e-3
        Smallest swing counted, as a fraction of the signal's range over the
        window.

    Returns
    -------
    float
        Reversals per second over ``[start, time[-1]]``; 0 for a window
        shorter than two samples or a constant signal.

    Examples
    --------
    >>> import numpy as np
    >>> from hysteresis_ftc.studies.metrics import chattering
    >>> t = np.linspace(0.0, 2.0, 401)
    >>> chattering(np.sin(3 * t), t, start=0.0), chattering(np.sign(np.sin(50 * t)), t, start=0.0)
    (1.0, 15.5)
    """
    s, t = np.asarray(signal, dtype=float), np.asarray(time, dtype=float)
    keep = t >= start
    s, t = s[keep], t[keep]
    if s.size < 2 or t[-1] <= t[0] or np.ptp(s) == 0.0:
        return 0.0
    count = _reversal_counter()(np.ascontiguousarray(s), float(threshold * np.ptp(s)))
    return count / float(t[-1] - t[0])


def _reversals(s, delta):
    """How many times ``s`` turns and then moves back by more than ``delta``."""
    count, direction, extreme = 0, 0.0, s[0]
    for k in range(1, s.size):
        value = s[k]
        if direction >= 0 and value > extreme or direction <= 0 and value < extreme:
            if direction == 0 and abs(value - extreme) > delta:
                direction = 1.0 if value > extreme else -1.0
            extreme = value if direction != 0 else extreme
            continue
        if direction != 0 and abs(value - extreme) > delta:
            count += 1
            direction, extreme = -direction, value
    return count


@functools.lru_cache(maxsize=1)
def _reversal_counter():
    """:func:`_reversals`, compiled by numba where it is installed (a study
    counts two signals of thousands of samples in every run)."""
    try:
        import numba
    except ImportError:
        return _reversals
    return numba.njit(cache=True)(_reversals)


def _labels(response, base):
    return [lab for lab in response.output_labels if lab.startswith(base + "[")]


def paper_metrics(response: ct.TimeResponseData, *,
                  window: float = 1.0) -> dict[str, float | list[float]]:
    """The metrics that ``hysteresis-ftc reproduce`` writes for one case.

    Parameters
    ----------
    response : control.TimeResponseData
        A closed-loop response with outputs ``e``, ``u[j]``, ``a_hat[i]``,
        ``k_hat[i]``.
    window : float, > 0, default=1.0
        Final window for ``max_abs_e_last_1s``, in seconds.

    Returns
    -------
    dict
        ``max_abs_e_last_1s`` (max ``|e|`` over the last ``window``),
        ``rms_e`` (root mean square of ``e`` over the horizon, trapezoidal),
        ``max_abs_u`` and ``u_total_variation`` (one entry per actuator),
        ``a_hat_final``, ``k_hat_final``.

    Examples
    --------
    >>> from hysteresis_ftc.studies.metrics import paper_metrics
    >>> from hysteresis_ftc.studies.paper import run_case
    >>> metrics = paper_metrics(run_case(2, t_final=4.0, n_points=401))
    >>> round(metrics["rms_e"], 4), [round(u) for u in metrics["max_abs_u"]]
    (0.0309, [213, 305])
    """
    t = np.asarray(response.time)
    out = response.outputs
    e = np.asarray(out["e"])
    last = t >= t[-1] - window
    duration = t[-1] - t[0]
    # np.trapz is numpy 1 (the stubs read are numpy 2's)
    e2 = (np.trapezoid(e**2, t) if hasattr(np, "trapezoid")
          else np.trapz(e**2, t))  # type: ignore[attr-defined]
    us = _labels(response, "u")
    return {
        "max_abs_e_last_1s": float(np.max(np.abs(e[last]))),
        "rms_e": float(np.sqrt(e2 / duration)),
        "max_abs_u": [float(np.max(np.abs(out[u]))) for u in us],
        "u_total_variation": [total_variation(out[u]) for u in us],
        "a_hat_final": [float(out[a][-1]) for a in _labels(response, "a_hat")],
        "k_hat_final": [float(out[k][-1]) for k in _labels(response, "k_hat")],
    }


# --------------------------------------------------------------------------
# Metrics of a parameter study (one row of the table per run)
# --------------------------------------------------------------------------

def _trapezoid(y, t):
    return float(np.trapezoid(y, t) if hasattr(np, "trapezoid") else np.trapz(y, t))


def integral_squared_error(response: ct.TimeResponseData) -> float:
    r""":math:`\int_0^T e(t)^2\,dt` by the trapezoidal rule on the output grid.

    Examples
    --------
    >>> from hysteresis_ftc.studies.metrics import integral_squared_error
    >>> from hysteresis_ftc.studies.paper import run_case
    >>> round(integral_squared_error(run_case(2, t_final=4.0, n_points=401)), 5)
    0.00383
    """
    t = np.asarray(response.time)
    e = np.asarray(response.outputs["e"])
    return _trapezoid(e**2, t)


def max_error_final(response: ct.TimeResponseData, *, window: float = 1.0) -> float:
    r""":math:`\max |e(t)|` over the final ``window`` seconds of the horizon.

    Examples
    --------
    >>> from hysteresis_ftc.studies.metrics import max_error_final
    >>> from hysteresis_ftc.studies.paper import run_case
    >>> round(max_error_final(run_case(2, t_final=4.0, n_points=401), window=1.0), 4)
    0.0344
    """
    t = np.asarray(response.time)
    e = np.asarray(response.outputs["e"])
    return float(np.max(np.abs(e[t >= t[-1] - window])))


def recovery_time(response: ct.TimeResponseData, at: float, *, tol: float = 0.05,
                  until: float | None = None) -> float:
    """Time from a failure at ``at`` until ``|e|`` stays within ``tol``.

    Parameters
    ----------
    response : control.TimeResponseData
    at : float
        The failure instant.
    tol : float, > 0, default=0.05
        The band ``|e| <= tol`` the error must enter and stay in.
    until : float, optional
        End of the window in which it must stay (the next failure); the end
        of the horizon by default.

    Returns
    -------
    float
        ``t_in - at``, where ``t_in`` is the first grid time from which
        ``|e| <= tol`` up to ``until``; ``0.0`` if the error never leaves
        the band, ``nan`` if the failure falls outside the horizon or the
        error is outside the band at the end of the window.

    Examples
    --------
    >>> from hysteresis_ftc.studies.metrics import recovery_time
    >>> from hysteresis_ftc.studies.paper import run_case
    >>> response = run_case(2, t_final=4.0, n_points=401)
    >>> recovery_time(response, 3.0), recovery_time(response, 3.0, tol=0.01)  # nan: never settles
    (0.0, nan)
    """
    t = np.asarray(response.time)
    e = np.abs(np.asarray(response.outputs["e"]))
    end = t[-1] if until is None else until
    sel = (t >= at) & (t <= end)
    if not np.any(sel) or at > t[-1]:
        return math.nan
    ts, es = t[sel], e[sel]
    outside = np.nonzero(es > tol)[0]
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == ts.size - 1:
        return math.nan
    return float(ts[last + 1] - at)


def study_metrics(response: ct.TimeResponseData, *, window: float = 1.0,
                  failure_times: Mapping[int, float] | None = None,
                  recovery_tol: float = 0.05) -> dict[str, float]:
    """The standard metrics of a parameter study, as flat scalars.

    Parameters
    ----------
    response : control.TimeResponseData
        A closed-loop response (outputs ``e``, ``uc[j]``, ``a_hat[i]``,
        ``k_hat[i]``).
    window : float, > 0, default=1.0
        Final window of ``max_abs_e_final``, in seconds.
    failure_times : dict, optional
        ``{j: t_F}``, 0-based actuator index to failure instant, for the
        recovery times.
    recovery_tol : float, > 0, default=0.05
        Error band of :func:`recovery_time`.

    Returns
    -------
    dict of str to float
        ``ise`` (integral of ``e^2``), ``rms_e``, ``max_abs_e_final`` (max
        ``|e|`` over the final window), ``uc_peak[j]`` and ``uc_tv[j]`` (peak
        of ``|uc_j|`` and its total variation, a chattering measure), the
        same of the actuator outputs after failure, ``u_peak[j]`` and
        ``u_tv[j]``, and the chattering index ``chattering[j]`` of ``u_j``
        (:func:`chattering`: reversals per second after the first second),
        ``recovery_failure<j+1>`` (time from the failure of actuator ``j``
        until ``|e| <= recovery_tol`` for good, up to the next failure),
        ``a_hat_final[i]``, ``k_hat_final[i]`` (final estimates).

    Examples
    --------
    >>> from hysteresis_ftc.studies.metrics import study_metrics
    >>> from hysteresis_ftc.studies.paper import run_case
    >>> metrics = study_metrics(run_case(2, t_final=4.0, n_points=401))
    >>> round(metrics["ise"], 5), round(metrics["max_abs_e_final"], 4), "uc_tv[0]" in metrics
    (0.00383, 0.0344, True)
    """
    out = response.outputs
    e = np.asarray(out["e"], dtype=float)
    row = {"ise": integral_squared_error(response),
           "rms_e": float(np.sqrt(np.mean(e ** 2))),
           "max_abs_e_final": max_error_final(response, window=window)}
    for base in ("uc", "u"):
        for lab in _labels(response, base):
            j = lab[len(base) + 1:-1]
            sig = np.asarray(out[lab])
            row[f"{base}_peak[{j}]"] = float(np.max(np.abs(sig)))
            row[f"{base}_tv[{j}]"] = total_variation(sig)
            if base == "u":
                row[f"chattering[{j}]"] = chattering(sig, response.time)
    times = dict(failure_times or {})
    instants = sorted(times.values())
    for j, at in sorted(times.items()):
        later = [s for s in instants if s > at]
        row[f"recovery_failure{j + 1}"] = recovery_time(
            response, at, tol=recovery_tol, until=later[0] if later else None)
    for lab in _labels(response, "a_hat"):
        row[f"a_hat_final[{lab[6:-1]}]"] = float(np.asarray(out[lab])[-1])
    for lab in _labels(response, "k_hat"):
        row[f"k_hat_final[{lab[6:-1]}]"] = float(np.asarray(out[lab])[-1])
    return row


_INDEXED = re.compile(r"^(?P<base>[A-Za-z_]+?)\[(?P<i>\d+)\]$")


def metric_label(name: str, functions: Sequence[Callable[..., Any]] = ()) -> str:
    """A readable label, with its unit where it has one, of a metric column.

    Knows the columns of :func:`study_metrics` (``ise``, ``rms_e``,
    ``max_abs_e_final``, ``uc_peak[j]``, ``uc_tv[j]``, ``u_peak[j]``,
    ``u_tv[j]``, ``chattering[j]``,
    ``recovery_failure<j>``, ``a_hat_final[i]``, ``k_hat_final[i]``); a
    metric function of a study may label its own columns with a ``labels``
    attribute, a dict ``{column: label}`` or a function of the column name
    returning a label or ``None``.

    Parameters
    ----------
    name : str
        The column.
    functions : sequence of callables, default=()
        The study's own metric functions, asked first.

    Returns
    -------
    str
        The label; ``name`` itself when nothing knows the column.

    Examples
    --------
    >>> from hysteresis_ftc.studies.metrics import metric_label
    >>> metric_label("uc_peak[0]")
    'peak $|u_{c1}|$'
    >>> metric_label("my_metric")
    'my_metric'
    """
    for function in functions:
        labels = getattr(function, "labels", None)
        label = (labels(name) if callable(labels)
                 else labels.get(name) if isinstance(labels, dict) else None)
        if label:
            return label
    fixed = {"ise": r"ISE $\int_0^T e^2\,dt$",
             "max_abs_e_final": r"max $|e|$ over the final window",
             "max_abs_e_last_1s": r"max $|e|$ over the last second",
             "rms_e": r"rms of $e$"}
    if name in fixed:
        return fixed[name]
    m = _INDEXED.match(name)
    if m:
        base, i = m["base"], int(m["i"])
        indexed = {"uc_peak": rf"peak $|u_{{c{i + 1}}}|$",
                   "uc_tv": rf"total variation of $u_{{c{i + 1}}}$",
                   "u_peak": rf"peak $|u_{{{i + 1}}}|$",
                   "u_tv": rf"total variation of $u_{{{i + 1}}}$",
                   "chattering": rf"reversals of $u_{{{i + 1}}}$ per second",
                   "a_hat_final": rf"final estimate $\hat a_{{{i + 1}}}(T)$",
                   "k_hat_final": rf"final estimate $\hat k[{i}](T)$"}
        if base in indexed:
            return indexed[base]
    m = re.match(r"^recovery_failure(\d+)$", name)
    if m:
        return f"recovery time after the failure of $u_{m[1]}$ [s]"
    return name
