"""Bouc-Wen parameters from recorded actuator input and output."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.optimize

from ..declare import check_real, fail

__all__ = ["BoucWenFit", "identify_bouc_wen", "bouc_wen_response"]

_CALLER = "identify_bouc_wen"


def _travel(y0, p, chi1, chi2):
    """Exact ``L = 1`` Bouc-Wen step along a monotone input stretch of length ``p``.

    With ``y = s zeta`` (``s`` the direction of the input),
    ``dy/dp = 1 - (chi1 + chi2) y`` for ``y >= 0`` and
    ``1 - (chi1 - chi2) y`` for ``y < 0`` (Theory page, facts about the Bouc-Wen model).
    """
    if y0 < 0.0:
        k_neg = chi1 - chi2
        if k_neg > 0.0:
            p_cross = math.log1p(-k_neg * y0) / k_neg
            if p <= p_cross:
                return 1.0 / k_neg + (y0 - 1.0 / k_neg) * math.exp(-k_neg * p)
        else:
            p_cross = -y0
            if p <= p_cross:
                return y0 + p
        p -= p_cross
        y0 = 0.0
    k = chi1 + chi2
    return 1.0 / k + (y0 - 1.0 / k) * math.exp(-k * p)


def bouc_wen_response(w: Any, *, chi1: float, chi2: float, zeta0: float = 0.0) -> np.ndarray:
    """The hysteretic state ``zeta`` of (2) with ``L = 1`` along samples of ``w``.

    The input is taken monotone between consecutive samples (a reversal
    between two samples is resolved to within the sample spacing), and each
    stretch is solved exactly.

    Parameters
    ----------
    w : array_like, shape (N,)
        Samples of the actuator's input.
    chi1 : float, > 0
    chi2 : float, ``abs(chi2) <= chi1``
    zeta0 : float, default=0.0

    Returns
    -------
    numpy.ndarray, shape (N,)

    Examples
    --------
    >>> import numpy as np
    >>> from hysteresis_ftc.sensing import bouc_wen_response
    >>> bouc_wen_response(np.linspace(0.0, 2.0, 5), chi1=1.0, chi2=0.5).round(3)
    array([0.   , 0.352, 0.518, 0.596, 0.633])
    """
    w = np.asarray(w, dtype=float)
    zeta = np.empty_like(w)
    z = float(zeta0)
    zeta[0] = z
    dw = np.diff(w)
    for i, d in enumerate(dw.tolist()):
        if d != 0.0:
            s = 1.0 if d > 0.0 else -1.0
            z = s * _travel(s * z, abs(d), chi1, chi2)
        zeta[i + 1] = z
    return zeta


@dataclass(frozen=True)
class BoucWenFit:
    """Identified Bouc-Wen parameters (``L = 1``) and the quality of the fit.

    Attributes
    ----------
    mu1, mu2, chi1, chi2 : float
        The parameters of (2): ``v = mu1 w + mu2 zeta``.
    zeta0 : float
        The initial hysteretic state used (given, not fitted).
    rms_residual : float
        Root mean square of ``v - v_fit``.
    success : bool
        Whether the optimiser reported convergence.
    message : str
        The optimiser's message.

    Examples
    --------
    >>> from hysteresis_ftc.sensing import BoucWenFit
    >>> fit = BoucWenFit(mu1=0.5, mu2=1.5, chi1=2.0, chi2=0.5)
    >>> fit.as_dict()
    {'mu1': 0.5, 'mu2': 1.5, 'chi1': 2.0, 'chi2': 0.5, 'L': 1.0}
    >>> round(fit.errors({"chi1": 2.5})["chi1"]["relative"], 3)
    -0.2
    """

    mu1: float
    mu2: float
    chi1: float
    chi2: float
    zeta0: float = 0.0
    rms_residual: float = math.nan
    success: bool = True
    message: str = ""
    L: float = field(default=1.0)

    def as_dict(self) -> dict[str, float]:
        """Keywords for :func:`~hysteresis_ftc.blocks.bouc_wen_actuator`."""
        return dict(mu1=self.mu1, mu2=self.mu2, chi1=self.chi1, chi2=self.chi2,
                    L=self.L)

    def errors(self, truth: dict[str, float]) -> dict[str, dict[str, float]]:
        """Absolute and relative errors against ``truth`` (a dict of values).

        Returns
        -------
        dict
            For each parameter in ``truth``: ``{"value", "truth", "error",
            "relative"}`` (``relative`` is ``nan`` for a zero truth).
        """
        out = {}
        for key, true in truth.items():
            if key not in ("mu1", "mu2", "chi1", "chi2"):
                continue
            value = getattr(self, key)
            err = value - float(true)
            out[key] = dict(value=value, truth=float(true), error=err,
                            relative=err / abs(true) if true != 0 else math.nan)
        return out


def identify_bouc_wen(w: Any, v: Any, *, zeta0: float = 0.0, guess: Any = None,
                      chi_max: float = 100.0) -> BoucWenFit:
    """Fit ``mu1, mu2, chi1, chi2`` of (2) with ``L = 1`` to sampled ``(w, v)``.

    Separable least squares: ``v = mu1 w + mu2 zeta(w; chi1, chi2)`` is
    linear in ``(mu1, mu2)`` once the shape parameters are fixed, so for
    each trial ``(chi1, chi2)`` the state ``zeta`` is computed exactly along
    the recorded input (:func:`bouc_wen_response`) and ``(mu1, mu2)`` by
    linear least squares; ``scipy.optimize.least_squares`` then minimises
    the remaining residual over ``chi1 > 0`` and ``|chi2| <= chi1`` (the
    bounded-hysteresis domain, parametrised as ``chi2 = chi1 * tanh(c)``).

    Parameters
    ----------
    w : array_like, shape (N,)
        Recorded input of the hysteresis (the lag output ``w[j]`` of a
        sampled-data response, or any actuator command).
    v : array_like, shape (N,)
        Recorded output.
    zeta0 : float, default=0.0
        Initial hysteretic state of the record.
    guess : (chi1, chi2), optional
        Starting point; default ``(1, 0)``.
    chi_max : float, > 0, default=100.0
        Upper bound on ``chi1``.

    Returns
    -------
    BoucWenFit

    Raises
    ------
    ValueError
        For records of different lengths, fewer than 10 samples, non-finite
        values, or an input that never reverses direction (the loop shape
        is then not identifiable).

    Examples
    --------
    >>> import numpy as np
    >>> from hysteresis_ftc.sensing import bouc_wen_response, identify_bouc_wen
    >>> w = np.concatenate([np.linspace(0, 2, 50), np.linspace(2, -2, 100)])
    >>> v = 0.5 * w + 1.5 * bouc_wen_response(w, chi1=2.0, chi2=0.5)
    >>> fit = identify_bouc_wen(w, v)
    >>> fit.success, {key: round(value, 3) for key, value in fit.as_dict().items()}
    (True, {'mu1': 0.5, 'mu2': 1.5, 'chi1': 2.0, 'chi2': 0.5, 'L': 1.0})
    """
    w = np.asarray(w, dtype=float).reshape(-1)
    v = np.asarray(v, dtype=float).reshape(-1)
    if w.shape != v.shape:
        fail(_CALLER, "v", f"a record as long as w ({w.size} samples)", f"{v.size} samples")
    if w.size < 10:
        fail(_CALLER, "w", "a record of at least 10 samples", f"{w.size} samples")
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(v))):
        fail(_CALLER, "w", "finite records (w and v)", "non-finite samples")
    dw = np.diff(w)
    signs = np.sign(dw[dw != 0])
    if signs.size == 0 or np.all(signs == signs[0]):
        fail(_CALLER, "w", "an input that changes direction at least once",
             "a monotone record")
    zeta0 = check_real(_CALLER, "zeta0", zeta0)
    chi_max = check_real(_CALLER, "chi_max", chi_max, low=0.0, closed="neither")
    g1, g2 = (1.0, 0.0) if guess is None else guess
    g1 = check_real(_CALLER, "guess", g1, low=0.0, closed="neither")
    g2 = check_real(_CALLER, "guess", g2)
    ratio = max(min(g2 / g1, 0.999), -0.999)

    def solve_linear(theta):
        chi1, chi2 = theta[0], theta[0] * math.tanh(theta[1])
        zeta = bouc_wen_response(w, chi1=chi1, chi2=chi2, zeta0=zeta0)
        A = np.column_stack([w, zeta])
        mu, *_ = np.linalg.lstsq(A, v, rcond=None)
        return mu, A @ mu - v, chi1, chi2

    def residual(theta):
        return solve_linear(theta)[1]

    sol = scipy.optimize.least_squares(
        residual, x0=[g1, math.atanh(ratio)],
        bounds=([1e-6, -6.0], [chi_max, 6.0]), x_scale="jac", xtol=1e-12,
        ftol=1e-12, gtol=1e-12, max_nfev=500)
    mu, res, chi1, chi2 = solve_linear(sol.x)
    return BoucWenFit(mu1=float(mu[0]), mu2=float(mu[1]), chi1=float(chi1),
                      chi2=float(chi2), zeta0=zeta0,
                      rms_residual=float(np.sqrt(np.mean(res ** 2))),
                      success=bool(sol.success), message=str(sol.message))
