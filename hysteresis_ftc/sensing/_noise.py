"""Sensor models: additive Gaussian noise and uniform quantisation."""

from __future__ import annotations

import numbers

import numpy as np

from ..declare import check_vector, fail
from ..errors import parameter_error

__all__ = ["check_levels", "measure", "measurement_covariance", "check_covariance"]


def check_levels(caller, name, value, n):
    """``value`` as ``n`` finite floats ``>= 0`` (a scalar is broadcast)."""
    if isinstance(value, dict):
        fail(caller, name, f"a float >= 0 or a sequence of {n} floats >= 0",
             value, TypeError)
    return check_vector(caller, name, value, length=n, low=0.0, scalar_ok=True)


def measure(clean, std, quantum, rng, normal=None):
    """One sampled sensor reading: ``Q(clean + std * N(0, 1))``.

    Parameters
    ----------
    clean : array_like, shape (k,)
        The true values of the measured signals.
    std : ndarray, shape (k,)
        Standard deviations of the additive white Gaussian noise.
    quantum : ndarray, shape (k,)
        Quantisation steps (``0`` = no quantisation); a reading is rounded
        to the nearest multiple of its step.
    rng : numpy.random.Generator
        The source of the noise (seeded by the caller).
    normal : ndarray, shape (k,), optional
        The standard normal draws, when they were drawn beforehand from
        ``rng`` in a block (the generator fills a block in the order of
        one draw a reading); ``rng`` is then not used.

    Returns
    -------
    numpy.ndarray, shape (k,)
    """
    if normal is None:
        normal = rng.standard_normal(std.shape)
    value = np.asarray(clean, dtype=float) + std * normal
    q = quantum > 0
    if np.any(q):
        value = value.copy()
        value[q] = quantum[q] * np.round(value[q] / quantum[q])
    return value


def measurement_covariance(std, quantum, floor=1e-10):
    """``diag(std**2 + quantum**2 / 12)``, floored to stay positive definite.

    The quantisation error of a step ``q`` is uniform on ``[-q/2, q/2]``,
    with variance ``q**2 / 12``; it is treated as white noise independent of
    the Gaussian part. ``floor`` (a standard deviation of 1e-5) keeps the
    filters well conditioned for a noiseless sensor: with ``1e-12`` the
    multiple-model detector's covariances lose positive definiteness at
    the Case 2 failure (Ts = 1 ms).
    """
    var = np.asarray(std, dtype=float) ** 2 + np.asarray(quantum, dtype=float) ** 2 / 12
    return np.diag(np.maximum(var, floor))


def check_covariance(caller, name, value, n):
    """Return a symmetric positive definite ``(n, n)`` covariance.

    A scalar ``s`` means ``s * I``, a vector of ``n`` entries a diagonal.
    The message says which property failed (shape, symmetry, positive
    definiteness) and gives the smallest eigenvalue.
    """
    expected = (f"a symmetric positive definite {n}x{n} covariance (or a "
                f"positive float, or {n} positive floats for a diagonal)")
    if isinstance(value, bool) or isinstance(value, (str, bytes)):
        fail(caller, name, expected, value, TypeError)
    if isinstance(value, numbers.Real):
        arr = float(value) * np.eye(n)
    else:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise parameter_error(caller, name, expected, value, TypeError) from exc
        if arr.shape == (n,):
            arr = np.diag(arr)
    if arr.shape != (n, n):
        fail(caller, name, expected + f" (got shape {arr.shape})", value)
    if not np.all(np.isfinite(arr)):
        fail(caller, name, expected + " (it has non-finite entries)", value)
    if not np.allclose(arr, arr.T, rtol=1e-10, atol=1e-300):
        fail(caller, name, expected + " (it is not symmetric)", value)
    low = float(np.linalg.eigvalsh(arr).min())
    if low <= 0:
        fail(caller, name, expected + f" (it is not positive definite: smallest "
             f"eigenvalue {low:.3g})", value)
    return arr
