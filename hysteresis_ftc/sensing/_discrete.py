"""The declared plant and its actuators, discretised over one sample period.

Shared by the state estimator and the failure detector: both predict the
plant from the model the controller knows (``StrictFeedbackModel`` with
nominal ``a`` and ``b``, no ``eta`` or ``d``), driven through a model of the
lags and Bouc-Wen actuators by the held command.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from .._model import StrictFeedbackModel
from .._validation import check_int, check_real, check_vector, fail

__all__ = ["DiscreteModel", "measurement_index", "signal_names"]

_ACTUATOR_KEYS = ("mu1", "mu2", "chi1", "chi2", "L")
_ACTUATOR_DEFAULTS = dict(mu1=1.0, mu2=1.0, chi1=1.0, chi2=0.0, L=1.0)


def signal_names(model):
    """The signals a sensor can measure: ``y``, ``x[i]``, ``xi[i]``."""
    return (["y"] + [f"x[{i}]" for i in range(model.rho)]
            + [f"xi[{i}]" for i in range(model.nz)])


def measurement_index(caller, model, measured):
    """Indices in the plant state ``[x, xi]`` of the signals ``measured``.

    ``y`` is ``x_1`` (index 0).
    """
    names = signal_names(model)
    if isinstance(measured, str):
        measured = (measured,)
    if not isinstance(measured, (list, tuple)) or not measured:
        fail(caller, "measured", f"a non-empty sequence of signal names among "
             f"{names}", measured, TypeError)
    index = []
    for name in measured:
        if not isinstance(name, str) or name not in names:
            fail(caller, "measured", f"names of signals the plant has, among "
                 f"{names} (unknown: {name!r})", measured)
        index.append(0 if name == "y" else (
            int(name[2:-1]) if name.startswith("x[") else model.rho + int(name[3:-1])))
    if len(set(index)) != len(index):
        fail(caller, "measured", "distinct signals (y is x[0])", measured)
    return tuple(measured), np.array(index, dtype=int)


def _check_actuators(caller, actuators, m):
    if actuators is None:
        actuators = {}
    if isinstance(actuators, dict):
        actuators = [actuators] * m
    if not isinstance(actuators, (list, tuple)) or len(actuators) != m:
        fail(caller, "actuators", f"a dict of Bouc-Wen parameters or {m} such dicts",
             actuators, TypeError)
    table = {k: np.empty(m) for k in _ACTUATOR_KEYS}
    for j, spec in enumerate(actuators):
        if not isinstance(spec, dict):
            fail(caller, "actuators", f"a dict of Bouc-Wen parameters or {m} such "
                 "dicts", actuators, TypeError)
        unknown = set(spec) - set(_ACTUATOR_KEYS) - {"zeta0"}
        if unknown:
            fail(caller, "actuators", f"dicts with keys among {list(_ACTUATOR_KEYS)} "
                 f"(unknown: {sorted(unknown)})", actuators)
        for k in _ACTUATOR_KEYS:
            value = spec.get(k, _ACTUATOR_DEFAULTS[k])
            low = {"mu1": 0.0, "mu2": 0.0, "chi1": 0.0, "L": 1.0}.get(k)
            closed = "neither" if k in ("mu1", "chi1") else "both"
            table[k][j] = check_real(caller, f"actuators[{j}][{k!r}]", value,
                                     low=low, closed=closed)
        if abs(table["chi2"][j]) > table["chi1"][j]:
            fail(caller, f"actuators[{j}]['chi2']", "at most chi1 in magnitude",
                 table["chi2"][j])
    return table


class DiscreteModel:
    """One-period prediction of the declared plant and its actuators.

    The plant ``x' = f(x, u)`` is (1) with the nominal ``a`` and ``b`` and
    without ``eta`` and ``d`` (the controller's knowledge). The actuator of
    input ``j`` is the lag ``tau w' = uc - w`` followed by the Bouc-Wen law
    (2) with ``v = mu1 w + mu2 zeta``. A period ``Ts`` is integrated with
    ``substeps`` classical Runge-Kutta steps, the held command ``uc`` being
    constant over it. Many plant states (sigma points) are integrated at
    once; the actuator states do not depend on the plant and are shared.

    Parameters
    ----------
    caller : str
        Name used in error messages.
    model : StrictFeedbackModel
    Ts : float, > 0
    a, b : sequences or None
        Nominal parameters; defaults zeros and ``model.b_sign``.
    actuators : dict or sequence of m dicts
        Bouc-Wen parameters (``mu1, mu2, chi1, chi2, L``) of the model.
    lag : float, > 0
        Lag time constant of the model.
    substeps : int or None
        Runge-Kutta steps per period for the plant; by default enough that
        each step is at most twice the lag time constant (the actuator path
        itself is exact, see :meth:`actuator_path`; the steps only integrate
        the plant along it, with a local error of a few 1e-5 of a command
        jump per period at that length).
    """

    def __init__(self, caller, model, *, Ts, a=None, b=None, actuators=None, lag,
                 substeps=None):
        if not isinstance(model, StrictFeedbackModel):
            fail(caller, "model", "a StrictFeedbackModel", model, TypeError)
        self.model = model
        self.Ts = check_real(caller, "Ts", Ts, low=0.0, closed="neither")
        q, m, rho, nz = model.q, model.m, model.rho, model.nz
        self.n, self.m = model.n, m
        self.a = np.zeros(q) if a is None else check_vector(caller, "a", a, length=q)
        if b is None:
            self.b = np.array(model.b_sign, dtype=float)
        else:
            self.b = check_vector(caller, "b", b, length=m)
            if np.any(np.sign(self.b) != np.array(model.b_sign)):
                fail(caller, "b", f"nonzero with the model's signs {list(model.b_sign)}",
                     b)
        self.tau = check_real(caller, "lag", lag, low=0.0, closed="neither")
        self.act = _check_actuators(caller, actuators, m)
        if substeps is None:
            substeps = max(1, math.ceil(self.Ts / (2.0 * self.tau) - 1e-9))
        self.substeps = check_int(caller, "substeps", substeps, low=1)

        u = sp.symbols(f"u1:{m + 1}")
        a_vec = sp.Matrix(self.a.tolist())
        rhs = [model.x[i + 1] + (model.phi[i, :] * a_vec)[0] for i in range(rho - 1)]
        rhs.append(model.phi0 + (model.phi[rho - 1, :] * a_vec)[0]
                   + sum(float(self.b[j]) * model.beta[j] * u[j] for j in range(m)))
        rhs += list(model.psi + model.phi_xi * a_vec)
        self._path_key, self._path = None, None
        self._f = sp.lambdify([*model.x, *model.xi, *u], rhs, modules="numpy",
                              cse=True)

    # -- plant -----------------------------------------------------------
    def plant_rate(self, X, U):
        """``f(x, u)`` for rows of ``X`` (N, n) and ``U`` (N, m)."""
        cols = self._f(*X.T, *U.T)
        out = np.empty((X.shape[0], self.n))
        for i, c in enumerate(cols):
            out[:, i] = c
        return out

    # -- actuators ---------------------------------------------------------
    def output(self, A):
        """Actuator outputs ``v = mu1 w + mu2 zeta`` of the state ``A = [w, zeta]``."""
        return self.act["mu1"] * A[:self.m] + self.act["mu2"] * A[self.m:]

    def actuator_path(self, A, uc, offsets):
        """Actuator state along one hold interval, exactly.

        Under a held command the lag output ``w(s) = uc + (w0 - uc) exp(-s / tau)``
        is monotone, and the Bouc-Wen law is rate independent: along a
        monotone input it is an ODE in the distance ``p = |w - w0|``
        travelled, ``dy/dp = 1 - chi1 |y|^(L-1) y - chi2 |y|^L`` for
        ``y = sign(uc - w0) zeta``. For ``L = 1`` that ODE is linear on each
        side of ``y = 0`` and is solved in closed form (NOTES.md); otherwise
        it is marched with small Runge-Kutta steps in ``p``. The Bouc-Wen
        law is stiff in time (its rate is ``chi1 |w'|``, up to
        ``|uc - w| / tau``), not in ``p``, so this is both exact and cheap.

        Parameters
        ----------
        A : ndarray (2m,)
            ``[w, zeta]`` at the start of the interval.
        uc : ndarray (m,)
            The held command.
        offsets : ndarray (K,), increasing, >= 0
            Times since the start of the interval.

        Returns
        -------
        v : ndarray (m, K)
            Actuator outputs at the offsets.
        A_end : ndarray (2m,)
            ``[w, zeta]`` at the last offset.
        """
        m, p = self.m, self.act
        w0, z0 = A[:m], A[m:]
        decay = np.exp(-np.asarray(offsets, dtype=float) / self.tau)
        w = uc[:, None] + (w0 - uc)[:, None] * decay[None, :]
        dist = np.abs(w - w0[:, None])
        zeta = np.empty_like(w)
        for j in range(m):
            s = 1.0 if uc[j] >= w0[j] else -1.0
            y = s * self._travel(s * z0[j], dist[j], p["chi1"][j], p["chi2"][j],
                                 p["L"][j])
            zeta[j] = y
        v = p["mu1"][:, None] * w + p["mu2"][:, None] * zeta
        return v, np.concatenate([w[:, -1], zeta[:, -1]])

    @staticmethod
    def _travel(y0, dist, chi1, chi2, L):
        """``y(p)`` for ``dy/dp = 1 - chi1 |y|^(L-1) y - chi2 |y|^L``, ``y(0) = y0``."""
        dist = np.asarray(dist, dtype=float)
        if L == 1.0:
            out = np.empty_like(dist)
            k_pos = chi1 + chi2
            if y0 < 0.0:
                k_neg = chi1 - chi2
                # dy/dp = 1 - k_neg y on y < 0: reaches 0 at p_cross
                if k_neg > 0.0:
                    p_cross = np.log1p(-k_neg * y0) / k_neg
                    neg = 1.0 / k_neg + (y0 - 1.0 / k_neg) * np.exp(-k_neg * dist)
                else:
                    p_cross = -y0
                    neg = y0 + dist
                below = dist < p_cross
                out[below] = neg[below]
                rest = dist[~below] - p_cross
                out[~below] = (1.0 - np.exp(-k_pos * rest)) / k_pos
                return out
            return 1.0 / k_pos + (y0 - 1.0 / k_pos) * np.exp(-k_pos * dist)

        def f(y):
            ay = abs(y)
            return 1.0 - chi1 * ay ** (L - 1.0) * y - chi2 * ay ** L

        out = np.empty_like(dist)
        y, p_now, dp_max = float(y0), 0.0, 0.02 / max(chi1, 1e-12)
        for i, target in enumerate(dist):
            while p_now < target:
                h = min(dp_max, target - p_now)
                k1 = f(y)
                k2 = f(y + 0.5 * h * k1)
                k3 = f(y + 0.5 * h * k2)
                k4 = f(y + h * k3)
                y += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
                p_now += h
                if abs(k1) < 1e-13:  # at the fixed point: nothing more moves
                    p_now = target
            out[i] = y
        return out

    # -- one period ------------------------------------------------------
    def predict(self, X, A, uc, plant_input, dt=None):
        """Integrate sigma points ``X`` (N, n + k) and actuator state ``A`` over ``dt``.

        The first ``n`` columns of ``X`` are the plant state; any further
        columns are constant parameters (a detector's stuck values and
        effectiveness). ``plant_input(v, X) -> U`` maps the actuator outputs
        (m,) to the plant inputs (N, m) of each row. The actuators follow
        :meth:`actuator_path` exactly; the plant is integrated with
        ``substeps`` classical Runge-Kutta steps.
        Returns the new ``X`` and ``A``.
        """
        dt = self.Ts if dt is None else dt
        S = self.substeps
        h = dt / S
        uc = np.asarray(uc, dtype=float)
        key = (A.tobytes(), uc.tobytes(), dt)
        if self._path_key != key:  # the same for every filter of a bank
            self._path = self.actuator_path(A, uc, np.arange(2 * S + 1) * (0.5 * h))
            self._path_key = key
        v, A_end = self._path
        n = self.n

        def rate(X, vk):
            dX = np.zeros_like(X)
            dX[:, :n] = self.plant_rate(X[:, :n], plant_input(vk, X))
            return dX

        for i in range(S):
            k1 = rate(X, v[:, 2 * i])
            k2 = rate(X + 0.5 * h * k1, v[:, 2 * i + 1])
            k3 = rate(X + 0.5 * h * k2, v[:, 2 * i + 1])
            k4 = rate(X + h * k3, v[:, 2 * i + 2])
            X = X + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return X, A_end
