"""filterpy's unscented Kalman filter, with all sigma points propagated at once."""

from __future__ import annotations

import numpy as np
import scipy.linalg

try:
    from filterpy.kalman import (
        IMMEstimator,
        MerweScaledSigmaPoints,
        UnscentedKalmanFilter,
        unscented_transform,
    )
except ImportError as exc:  # pragma: no cover - filterpy is an optional extra
    raise ImportError(
        "hysteresis_ftc.sensing needs filterpy (>= 1.4.5): install it with "
        "`pip install hysteresis-ftc[sensing]`.") from exc

__all__ = ["BatchUKF", "IMMEstimator", "robust_cholesky", "sigma_points",
           "unscented_transform"]


def robust_cholesky(P):
    """Upper Cholesky factor of the symmetric part of ``P``, with jitter.

    filterpy needs an upper-triangular square root (``scipy.linalg.cholesky``);
    round-off can leave a covariance a hair from positive definite after an
    update, so a growing diagonal jitter is tried before giving up.
    """
    S = 0.5 * (P + P.T)
    try:
        return scipy.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        scale = max(float(np.max(np.abs(np.diag(S)))), 1e-300)
        for k in range(-12, -2):
            try:
                return scipy.linalg.cholesky(S + (10.0 ** k) * scale * np.eye(len(S)))
            except np.linalg.LinAlgError:
                continue
        raise


def sigma_points(n, alpha, beta, kappa):
    """Van der Merwe's scaled sigma points (filterpy 2.0 takes all four)."""
    return MerweScaledSigmaPoints(n, alpha, beta, kappa, sqrt_method=robust_cholesky)


class BatchUKF(UnscentedKalmanFilter):
    """:class:`filterpy.kalman.UnscentedKalmanFilter` with a batched process model.

    filterpy calls ``fx(sigma, dt)`` once per sigma point; here
    ``fx_batch(sigmas, dt) -> sigmas`` receives all of them as one
    ``(2n + 1, n)`` array, which a vectorised integrator handles in one
    pass. Everything else (the unscented transform, the update, the
    likelihood that the multiple-model estimators use) is filterpy's.
    """

    def __init__(self, *, dim_x, dim_z, dt, hx, fx_batch, points):
        super().__init__(dim_x=dim_x, dim_z=dim_z, dt=dt, hx=hx, fx=None,
                         points=points, sqrt_fn=robust_cholesky)
        self.fx_batch = fx_batch

    def compute_process_sigmas(self, dt, fx=None, **fx_args):
        sigmas = self.points_fn.sigma_points(self.x, self.P)
        self.sigmas_f = np.asarray(self.fx_batch(sigmas, dt), dtype=float)

    def predict(self, dt=None, UT=None, fx=None, **fx_args):
        """filterpy's predict without its final redraw of the sigma points.

        filterpy redraws the sigma points from the prior at the end of
        ``predict`` for the next ``update``; :meth:`load` draws them when the
        prior is loaded, so the redraw here would be wasted work.
        """
        dt = self._dt if dt is None else dt
        UT = unscented_transform if UT is None else UT
        self.compute_process_sigmas(dt, fx, **fx_args)
        self.x, self.P = UT(self.sigmas_f, self.Wm, self.Wc, self.Q,
                            self.x_mean, self.residual_x)
        self.x_prior, self.P_prior = np.copy(self.x), np.copy(self.P)

    def cross_variance(self, x, z, sigmas_f, sigmas_h):
        """``sum_i Wc_i (X_i - x)(Z_i - z)^T``, vectorised (filterpy loops)."""
        dx = sigmas_f - x[None, :]
        dz = sigmas_h - z[None, :]
        return (self.Wc[:, None] * dx).T @ dz

    def update(self, z, R=None, UT=None, hx=None, **hx_args):
        super().update(z, R=R, UT=UT, hx=hx, **hx_args)
        if z is not None:
            # the Gaussian log-density of the innovation from S and S^-1 that
            # the update computed (filterpy would call scipy.stats again)
            sign, logdet = np.linalg.slogdet(2.0 * np.pi * self.S)
            maha = float(self.y @ self.SI @ self.y)
            self._log_likelihood = (-0.5 * (maha + logdet) if sign > 0
                                    else -np.inf)
            self._mahalanobis = np.sqrt(max(maha, 0.0))

    def load(self, x, P):
        """Set the prior ``(x, P)`` and its sigma points, ready for :meth:`update`."""
        self.x = np.array(x, dtype=float)
        self.P = np.array(P, dtype=float)
        self.sigmas_f = self.points_fn.sigma_points(self.x, self.P)
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()
