"""Performance measures of a closed-loop response."""

from __future__ import annotations

import numpy as np

__all__ = ["paper_metrics", "total_variation"]


def total_variation(signal):
    """``sum |s[k+1] - s[k]|``: a chattering measure of a sampled signal."""
    s = np.asarray(signal, dtype=float)
    return float(np.sum(np.abs(np.diff(s))))


def _labels(response, base):
    return [lab for lab in response.output_labels if lab.startswith(base + "[")]


def paper_metrics(response, *, window=1.0):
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
    """
    t = np.asarray(response.time)
    out = response.outputs
    e = np.asarray(out["e"])
    last = t >= t[-1] - window
    duration = t[-1] - t[0]
    e2 = np.trapezoid(e**2, t) if hasattr(np, "trapezoid") else np.trapz(e**2, t)
    us = _labels(response, "u")
    return {
        "max_abs_e_last_1s": float(np.max(np.abs(e[last]))),
        "rms_e": float(np.sqrt(e2 / duration)),
        "max_abs_u": [float(np.max(np.abs(out[u]))) for u in us],
        "u_total_variation": [total_variation(out[u]) for u in us],
        "a_hat_final": [float(out[a][-1]) for a in _labels(response, "a_hat")],
        "k_hat_final": [float(out[k][-1]) for k in _labels(response, "k_hat")],
    }
