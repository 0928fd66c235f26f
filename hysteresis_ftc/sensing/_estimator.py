"""Unscented Kalman filter on the declared plant, as a discrete-time block."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np

from ..declare import attach, check_real, check_vector, fail
from ._discrete import DiscreteModel, measurement_index
from ._noise import check_covariance, check_levels, measurement_covariance
from ._prediction import InputMap
from ._ukf import BatchUKF, sigma_points

__all__ = ["ukf_estimator", "UKFEstimator", "default_process_covariance"]

_CALLER = "ukf_estimator"


def default_process_covariance(model, Ts, process_std):
    """``Q = diag((process_std * Ts)**2)`` for the plant states.

    ``process_std[i]`` is the size (one standard deviation) of the
    unmodelled part of the rate of state ``i``, in state units per second:
    over one period it accumulates to ``process_std[i] * Ts``.
    """
    return np.diag((np.asarray(process_std, dtype=float) * Ts) ** 2)


def default_process_std(model, noise_std, Ts):
    """Default unmodelled rates: what a sensor of this noise cannot resolve.

    The last chain state carries the modelling error ``eta``, the
    disturbance and the actuator mismatch; it gets ``max(1, delta(0))``
    (``delta`` the declared bound of ``eta`` at the origin, in state units
    per second). Every other state gets the rate at which one noise
    standard deviation is crossed in 100 periods, ``noise / (100 Ts)``,
    floored at ``1e-3``: small against what the measurements resolve.
    """
    import sympy as sp

    n, rho = model.n, model.rho
    level = float(np.max(noise_std)) if np.size(noise_std) else 0.0
    std = np.full(n, max(level / (100.0 * Ts), 1e-3))
    subs = {s: 0.0 for s in model.x + (model.t,)}
    try:
        delta0 = abs(float(sp.sympify(model.delta).subs(subs)))
    except (TypeError, ValueError):
        delta0 = 0.0
    std[rho - 1] = max(1.0, delta0)
    return std


@dataclass(frozen=True)
class FilterSetup:
    """The validated settings shared by the estimator and the detector.

    Attributes
    ----------
    dm : DiscreteModel
        The declared plant and actuators, discretised over one period.
    measured : tuple of str
        The measured signals, and ``index`` their indices in the plant state.
    index : numpy.ndarray
    noise_std, quantization : numpy.ndarray
        The sensors' noise levels and quantisation steps.
    x0, P0 : numpy.ndarray
        The initial estimate and its covariance.
    Q, R : numpy.ndarray
        The process and measurement covariances (defaults derived from the
        noise levels when not given).
    """

    dm: DiscreteModel
    measured: tuple
    index: np.ndarray
    noise_std: np.ndarray
    quantization: np.ndarray
    x0: np.ndarray
    P0: np.ndarray
    Q: np.ndarray
    R: np.ndarray


def filter_setup(caller, model, *, Ts, a, b, actuators, lag, substeps, measured,
                 noise_std, quantization, x0, P0, Q, process_std, R):
    """The validated settings shared by the estimator and the detector.

    Returns
    -------
    FilterSetup
    """
    dm = DiscreteModel(caller, model, Ts=Ts, a=a, b=b, actuators=actuators,
                       lag=lag, substeps=substeps)
    Ts, n = dm.Ts, dm.n
    measured, index = measurement_index(caller, model, measured)
    k = len(measured)
    noise_std = check_levels(caller, "noise_std", noise_std, k)
    quantization = check_levels(caller, "quantization", quantization, k)
    x0 = np.zeros(n) if x0 is None else check_vector(caller, "x0", x0, length=n)
    P0 = np.eye(n) if P0 is None else check_covariance(caller, "P0", P0, n)
    if Q is None:
        if process_std is None:
            process_std = default_process_std(model, noise_std, Ts)
        process_std = check_vector(caller, "process_std", process_std, length=n,
                                   low=0.0, scalar_ok=True)
        Q = default_process_covariance(model, Ts, np.maximum(process_std, 1e-9 / Ts))
    elif process_std is not None:
        fail(caller, "process_std", "None when Q is given", process_std)
    Q = check_covariance(caller, "Q", Q, n)
    R = (measurement_covariance(noise_std, quantization) if R is None
         else check_covariance(caller, "R", R, k))
    return FilterSetup(dm=dm, measured=measured, index=index, noise_std=noise_std,
                       quantization=quantization, x0=x0, P0=P0, Q=Q, R=R)


def ukf_estimator(model: Any, *, Ts: float, lag: float, measured: Any = ("y",),
                  noise_std: Any = 0.0, quantization: Any = 0.0, a: Any = None,
                  b: Any = None, actuators: Any = None, x0: Any = None, P0: Any = None,
                  Q: Any = None, R: Any = None, process_std: Any = None,
                  alpha: float = 1.0, beta: float = 2.0, kappa: float = 0.0,
                  substeps: int | None = None,
                  name: str = "estimator") -> ct.NonlinearIOSystem:
    """Unscented Kalman filter of the plant state from sampled measurements.

    A discrete-time block (period ``Ts``) wrapping
    :class:`filterpy.kalman.UnscentedKalmanFilter` with
    :class:`filterpy.kalman.MerweScaledSigmaPoints`. Its process model is
    the declared plant (1) -- the regressors, ``beta_j`` and zero dynamics
    of ``model`` with nominal ``a`` and ``b``, compiled with
    ``sympy.lambdify`` -- driven through a model of the lags and actuators
    (Bouc-Wen (2) by default, or any actuator blocks, such as the loop's
    own) by the held command, and integrated over one period with
    Runge-Kutta steps. Its measurement model picks the ``measured`` states.

    At sample ``k`` the block's state is the prior ``x_hat(k | k-1)``,
    ``P(k | k-1)`` and the actuator-model state. Its output is the
    posterior after the measurement ``meas(k)``; its update is that
    posterior propagated over ``[t_k, t_k + Ts]`` under the command
    ``uc(k)`` applied on that interval.

    Parameters
    ----------
    model : StrictFeedbackModel
        The declared plant.
    Ts : float, > 0
        Sample period in seconds.
    lag : float, > 0
        Time constant of the actuator lags of the model.
    measured : sequence of str, default=("y",)
        The measured signals, among ``"y"`` (= ``x[0]``), ``"x[i]"``,
        ``"xi[i]"``.
    noise_std : float or sequence, >= 0, default=0.0
        Standard deviation of each measurement's noise; sets the default
        ``R``.
    quantization : float or sequence, >= 0, default=0.0
        Quantisation step of each measurement (variance ``q**2 / 12`` in
        the default ``R``).
    a, b : sequence of float, optional
        Nominal plant parameters of the model (defaults: zeros and
        ``model.b_sign``).
    actuators : dict, or sequence of m dicts or actuator blocks, optional
        The actuators of the model. A dict holds keywords of
        :func:`~hysteresis_ftc.blocks.bouc_wen_actuator` (``mu1``, ``mu2``,
        ``chi1``, ``chi2``, ``L``, ``zeta0``; for example identified ones),
        for every actuator or one per actuator, validated by that block; a
        block is any actuator named ``actuator<j>`` (as
        :func:`~hysteresis_ftc.systems.closed_loop` takes them; for example
        the loop's own, ``[s for s in loop.syslist if
        s.name.startswith("actuator")]``), and dicts and blocks may be
        mixed. Default: Bouc-Wen with that block's defaults. A Bouc-Wen
        actuator is predicted by its exact closed form along the lag's
        path, a memory block (Prandtl-Ishlinskii) by projecting its memories
        at the period's ends, any other by integrating its declared
        equations along that path (see :doc:`/user_guide/sensing`). With
        numba installed, the plant's Runge-Kutta steps over all the sigma
        points are one compiled loop, the rate printed from the same
        expressions.
    x0 : sequence of n floats, default=zeros
        Initial estimate of ``[x, xi]``.
    P0 : covariance (n, n), default=identity
        Initial covariance; must be symmetric positive definite.
    Q : covariance (n, n), optional
        Process noise per period. Default
        ``diag((process_std * Ts)**2)``.
    R : covariance, optional
        Measurement noise. Default ``diag(noise_std**2 + quantization**2 / 12)``
        (floored at ``1e-10``, a standard deviation of 1e-5).
    process_std : float or sequence of n floats, >= 0, optional
        Size of the unmodelled rate of each state (state units per
        second), used for the default ``Q``. By default the last chain
        state, where ``eta``, ``d`` and any actuator mismatch enter, gets
        ``max(1, delta(0))``; every other state gets
        ``max(noise_std / (100 Ts), 1e-3)``, the rate at which one noise
        standard deviation is crossed in 100 periods.
    alpha, beta, kappa : float, default=1.0, 2.0, 0.0
        Parameters of the Merwe sigma points; ``kappa = 0`` with
        ``alpha = 1`` keeps every weight non-negative but the centre
        covariance weight.
    substeps : int, optional
        Runge-Kutta steps per period for the plant (default: steps of at
        most twice the lag; the actuator path is integrated exactly).
    name : str, default="estimator"

    Returns
    -------
    control.NonlinearIOSystem
        Discrete time (``dt = Ts``). Its states are the prior, its
        covariance, the lag outputs ``w[j]`` of the model and each
        actuator's states (``zeta[j]`` for Bouc-Wen, the loop's names such
        as ``actuator1_w[0]`` for others). Inputs ``meas[k]`` (in the order of
        ``measured``) and ``uc[j]``. Outputs ``x_hat[i]`` (``[x, xi]``),
        ``x_std[i]`` (posterior standard deviations), ``cov[k]`` (the
        posterior covariance, row-major) and ``nis`` (the normalised
        innovation squared, chi-square with ``len(measured)`` degrees of
        freedom when the filter is consistent).

    Raises
    ------
    ValueError
        For a non-positive ``Ts``, a signal that the plant does not have,
        or a ``Q``, ``R`` or ``P0`` that is not positive definite.

    Examples
    --------
    >>> from hysteresis_ftc.sensing import simulate_sampled, ukf_estimator
    >>> from hysteresis_ftc.systems import paper
    >>> estimator = ukf_estimator(paper.model(), Ts=2e-3, lag=1e-3, measured=["y"],
    ...                           noise_std=1e-3)
    >>> estimator.dt, estimator.output_labels[:4]
    (0.002, ['x_hat[0]', 'x_hat[1]', 'x_std[0]', 'x_std[1]'])
    >>> loop = paper.closed_loop_case(1, lag=1e-3)
    >>> response = simulate_sampled(loop, 0.05, Ts=2e-3, noise_std=1e-3, seed=0,
    ...                             estimator=estimator)
    >>> "x_hat[1]" in response.output_labels and "nis" in response.output_labels
    True
    """
    setup = filter_setup(
        _CALLER, model, Ts=Ts, a=a, b=b, actuators=actuators, lag=lag,
        substeps=substeps, measured=measured, noise_std=noise_std,
        quantization=quantization, x0=x0, P0=P0, Q=Q, process_std=process_std, R=R)
    dm, measured, index, Q, R = setup.dm, setup.measured, setup.index, setup.Q, setup.R
    n = dm.n
    alpha = check_real(_CALLER, "alpha", alpha, low=0.0, high=1.0, closed="right")
    beta = check_real(_CALLER, "beta", beta, low=0.0)
    kappa = check_real(_CALLER, "kappa", kappa, low=-n, closed="neither")
    ukf = BatchUKF(dim_x=n, dim_z=len(measured), dt=dm.Ts, hx=lambda s: s[index],
                   fx_batch=None, points=sigma_points(n, alpha, beta, kappa))
    ukf.Q, ukf.R = Q, R
    est = UKFEstimator(dm, ukf, len(measured))
    sys = ct.nlsys(est.update, est.output, dt=dm.Ts, name=name,
                   inputs=est.input_labels(), outputs=est.output_labels(),
                   states=est.state_labels())
    return attach(sys, factory="ukf_estimator", x0=est.initial_state(setup.x0, setup.P0),
                  params=dict(model=model, Ts=dm.Ts, measured=measured, index=index,
                              noise_std=setup.noise_std, quantization=setup.quantization,
                              a=dm.a, b=dm.b, lag=dm.tau, Q=Q, R=R, x0=setup.x0,
                              P0=setup.P0,
                              alpha=alpha, beta=beta, kappa=kappa,
                              substeps=dm.substeps, actuators=tuple(dm.blocks)))


class UKFEstimator:
    """The functions of a :func:`ukf_estimator` block.

    The block's state is ``[x_hat, P (row-major), A]``: the prior of the
    plant state, its covariance, and the actuator-model state ``A`` of
    :class:`~hysteresis_ftc.sensing._discrete.DiscreteModel`.

    Parameters
    ----------
    dm : DiscreteModel
    ukf : BatchUKF
        With its ``Q``, ``R`` and measurement function set.
    k : int
        Number of measured signals.
    """

    def __init__(self, dm, ukf, k):
        self.dm, self.ukf, self.k = dm, ukf, k
        self.n, self.m = dm.n, dm.m
        self._last = {}
        self._healthy = None  # every sigma point driven by the actuator outputs

    def input_labels(self):
        return [f"meas[{i}]" for i in range(self.k)] + [f"uc[{j}]" for j in range(self.m)]

    def output_labels(self):
        n = self.n
        return ([f"x_hat[{i}]" for i in range(n)] + [f"x_std[{i}]" for i in range(n)]
                + [f"cov[{i}]" for i in range(n * n)] + ["nis"])

    def state_labels(self):
        n = self.n
        return ([f"x_hat[{i}]" for i in range(n)] + [f"P[{i}]" for i in range(n * n)]
                + self.dm.state_labels())

    def initial_state(self, x0, P0):
        return np.concatenate([x0, P0.reshape(-1), self.dm.initial_state()])

    def _unpack(self, x):
        n, nP = self.n, self.n * self.n
        return x[:n], x[n:n + nP].reshape(n, n), x[n + nP:]

    def correct(self, x, u):
        """Posterior from the prior in ``x`` and the readings in ``u``.

        ``output`` and ``update`` need the same posterior at each sample;
        the last one is kept so that it is computed once.
        """
        x = np.asarray(x, dtype=float)
        z = np.asarray(u[:self.k], dtype=float)
        key = (x.tobytes(), z.tobytes())
        last = self._last
        if last.get("key") != key:
            xp, Pp, A = self._unpack(x)
            ukf = self.ukf
            ukf.load(xp, Pp)
            ukf.update(z)
            nis = float(ukf.y @ ukf.SI @ ukf.y)
            last.update(key=key, value=(ukf.x.copy(), ukf.P.copy(), A.copy(), nis))
        return last["value"]

    def output(self, t, x, u, params):
        xh, P, _, nis = self.correct(x, u)
        return np.concatenate([xh, np.sqrt(np.maximum(np.diag(P), 0.0)),
                               P.reshape(-1), [nis]])

    def update(self, t, x, u, params):
        xh, P, A, _ = self.correct(x, u)
        k, m, dm, ukf = self.k, self.m, self.dm, self.ukf
        uc = np.asarray(u[k:k + m], dtype=float)
        box = {}
        if self._healthy is None:
            self._healthy = InputMap.healthy(ukf.points_fn.num_sigmas(), m)

        def fx_batch(sigmas, dt):
            X, A1 = dm.predict(sigmas, A, uc, self._healthy, dt, t=t)
            box["A"] = A1
            return X

        ukf.fx_batch = fx_batch
        ukf.x, ukf.P = xh, P
        ukf.predict()
        P_new = 0.5 * (ukf.P + ukf.P.T)
        return np.concatenate([ukf.x, P_new.reshape(-1), box["A"]])
