"""The declared plant and its actuators, discretised over one sample period.

Shared by the state estimator and the failure detector: both predict the
plant from the model the controller knows (``StrictFeedbackModel`` with
nominal ``a`` and ``b``, no ``eta`` or ``d``), driven through a model of the
lags and actuators by the held command. An actuator is any actuator block
(:func:`hysteresis_ftc.systems.actuator_block`): a Bouc-Wen one follows its
exact closed form along the lag's path, any other its own declared
equations, integrated along that path.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.integrate
import sympy as sp

from ..declare import block_info, check_int, check_real, check_vector, fail, kernel_of
from ..design import StrictFeedbackModel
from ._prediction import InputMap, plant_rk4
from ._process import all_outputs

__all__ = ["DiscreteModel", "actuator_blocks", "measurement_index", "signal_names"]

#: Tolerances of the integration of an actuator's equations over a period.
RTOL, ATOL = 1e-10, 1e-12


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


def actuator_blocks(caller, actuators, m):
    """The ``m`` actuator blocks of a model given as ``actuators=``.

    ``None`` or a dict (the keywords of
    :func:`~hysteresis_ftc.blocks.bouc_wen_actuator`, for every actuator),
    or a sequence of ``m`` dicts or actuator blocks, each checked by
    :func:`hysteresis_ftc.systems.actuator_block` (a dict is validated by
    the Bouc-Wen block itself).
    """
    from ..systems import actuator_block

    if actuators is None or isinstance(actuators, dict):
        actuators = [actuators] * m
    if not isinstance(actuators, (list, tuple)):
        fail(caller, "actuators", "a dict of bouc_wen_actuator keywords, or a sequence "
             f"of m = {m} dicts or actuator blocks", actuators, TypeError)
    if len(actuators) != m:
        fail(caller, "actuators", f"one dict or a sequence of m = {m} dicts or actuator "
             "blocks", actuators)
    return [actuator_block(spec, j, caller=caller, name="actuators")
            for j, spec in enumerate(actuators)]


class BoucWenPath:
    """A Bouc-Wen actuator (2) along a monotone input, exactly.

    The law is rate independent: along a monotone input it is an ODE in the
    distance ``p = |w - w0|`` travelled, ``dy/dp = 1 - chi1 |y|^(L-1) y -
    chi2 |y|^L`` for ``y = sign(uc - w0) zeta``. For ``L = 1`` that ODE is
    linear on each side of ``y = 0`` and is solved in closed form;
    otherwise it is marched with small Runge-Kutta steps in ``p``. The law
    is stiff in time (its rate is ``chi1 |w'|``, up to ``|uc - w| / tau``),
    not in ``p``, so this is both exact and cheap.
    """

    def __init__(self, j, block):
        info = block_info(block)
        p = info.params
        self.mu1, self.mu2, self.chi1, self.chi2, self.L = (
            float(p[k]) for k in ("mu1", "mu2", "chi1", "chi2", "L"))
        self.x0 = np.asarray(info.x0, dtype=float)
        self.labels = [f"zeta[{j}]"]

    def path(self, a0, w0, uc, w, dist):
        """``(v, a_end)`` along ``w`` (distances ``dist`` travelled from ``w0``)."""
        s = 1.0 if uc >= w0 else -1.0
        zeta = s * self.travel(s * a0[0], dist, self.chi1, self.chi2, self.L)
        return self.mu1 * w + self.mu2 * zeta, zeta[-1:]

    def output(self, a, w, w_dot, t):
        return self.mu1 * w + self.mu2 * a[0]

    @staticmethod
    def travel(y0, dist, chi1, chi2, L):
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


class BlockPath:
    """Any other actuator block: its declared equations along the lag's path.

    The block's kernel gives the state derivative and the outputs; its
    inputs are the lag output ``w`` (for ``uc``) and its rate ``w_dot``
    (for ``uc_dot``). A memory block (see
    :class:`~hysteresis_ftc.declare._kernel.Kernel`) is not integrated: its
    memories are projected at the period's start and end, which is exact
    since the lag's path is monotone; nor is a block without states.
    """

    def __init__(self, j, block):
        info = block_info(block)
        self.kernel = k = kernel_of(block)
        self.n = block.nstates
        self.rate = [lab == "uc_dot" for lab in block.input_labels]
        self.i_v = block.output_labels.index("v")
        self.outputs = all_outputs(k, block.noutputs)
        self.memory = k.memory if k.event is not None else None
        self.x0 = (np.zeros(self.n) if info is None
                   else np.asarray(info.x0, dtype=float))
        self.labels = [f"{block.name}_{lab}" for lab in block.state_labels]

    def inputs(self, w, w_dot):
        return [float(w_dot) if r else float(w) for r in self.rate]

    def output(self, a, w, w_dot, t):
        return self.outputs(t, list(a), self.inputs(w, w_dot))[self.i_v]


class DiscreteModel:
    """One-period prediction of the declared plant and its actuators.

    The plant ``x' = f(x, u)`` is (1) with the nominal ``a`` and ``b`` and
    without ``eta`` and ``d`` (the controller's knowledge). The actuator of
    input ``j`` is the lag ``tau w' = uc - w`` followed by the actuator
    block ``j`` (the Bouc-Wen law (2), ``v = mu1 w + mu2 zeta``, by
    default). A period ``Ts`` is integrated with ``substeps`` classical
    Runge-Kutta steps, the held command ``uc`` being constant over it. Many
    plant states (sigma points) are integrated at once; the actuator states
    do not depend on the plant and are shared.

    The actuator-model state is ``A = [w_1 .. w_m, a_1, .., a_m]``: the lag
    outputs, then each actuator's states (``zeta_j`` for a Bouc-Wen one).

    Parameters
    ----------
    caller : str
        Name used in error messages.
    model : StrictFeedbackModel
    Ts : float, > 0
    a, b : sequences or None
        Nominal parameters; defaults zeros and ``model.b_sign``.
    actuators : dict, or sequence of m dicts or actuator blocks, optional
        The actuators of the model (see :func:`actuator_blocks`); by
        default Bouc-Wen ones with the defaults of
        :func:`~hysteresis_ftc.blocks.bouc_wen_actuator`.
    lag : float, > 0
        Lag time constant of the model.
    substeps : int or None
        Runge-Kutta steps per period for the plant; by default enough that
        each step is at most twice the lag time constant (the actuator path
        itself is exact or integrated tightly, see :meth:`actuator_path`;
        the steps only integrate the plant along it, with a local error of
        a few 1e-5 of a command jump per period at that length).
    """

    def __init__(self, caller, model, *, Ts, a=None, b=None, actuators=None, lag,
                 substeps=None):
        if not isinstance(model, StrictFeedbackModel):
            fail(caller, "model", "a StrictFeedbackModel", model, TypeError)
        self.model = model
        self.Ts = check_real(caller, "Ts", Ts, low=0.0, closed="neither")
        q, m, rho = model.q, model.m, model.rho
        self.n, self.m = model.n, m
        self.a = np.zeros(q) if a is None else check_vector(caller, "a", a, length=q)
        if b is None and model.b_sign is None:
            fail(caller, "b", f"a sequence of m = {m} nonzero floats: the model declares "
                 "unknown control directions (b_sign=None), so b has no default", b)
        if b is None:
            self.b = np.array(model.b_sign, dtype=float)
        else:
            self.b = check_vector(caller, "b", b, length=m)
            if model.b_sign is None:
                if np.any(self.b == 0):
                    fail(caller, "b", f"a sequence of m = {m} nonzero floats", b)
            elif np.any(np.sign(self.b) != np.array(model.b_sign)):
                fail(caller, "b", f"nonzero with the model's signs {list(model.b_sign)}",
                     b)
        self.tau = check_real(caller, "lag", lag, low=0.0, closed="neither")
        self.blocks = actuator_blocks(caller, actuators, m)
        self.act = [BoucWenPath(j, blk) if _is_bouc_wen(blk) else BlockPath(j, blk)
                    for j, blk in enumerate(self.blocks)]
        sizes = [len(act.labels) for act in self.act]
        self.slices = [slice(m + k, m + k + size)
                       for k, size in zip(np.cumsum([0, *sizes[:-1]]), sizes)]
        self.n_act = m + sum(sizes)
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
        self._rates = ([*model.x, *model.xi], list(u), rhs)
        #: integrate the plant by the compiled ``plant_rk4``
        #: (:mod:`~hysteresis_ftc.sensing._prediction`) when numba is
        #: installed and the inputs are an :class:`InputMap`; ``False``: numpy
        self.compiled = True
        self._rk4 = None

    # -- plant -----------------------------------------------------------
    def plant_rate(self, X, U):
        """``f(x, u)`` for rows of ``X`` (N, n) and ``U`` (N, m)."""
        cols = self._f(*X.T, *U.T)
        out = np.empty((X.shape[0], self.n))
        for i, c in enumerate(cols):
            out[:, i] = c
        return out

    # -- actuators ---------------------------------------------------------
    def state_labels(self):
        """Names of the entries of ``A``: ``w[j]``, then each actuator's states."""
        return [f"w[{j}]" for j in range(self.m)] + [
            lab for act in self.act for lab in act.labels]

    def initial_state(self):
        """``A`` at rest: lags at zero, each actuator at its block's initial state."""
        return np.concatenate([np.zeros(self.m), *(act.x0 for act in self.act)])

    def output(self, A, uc=None, t=0.0):
        """Actuator outputs ``v`` (m,) at the state ``A`` under the command ``uc``.

        ``uc`` sets the lag's rate ``(uc - w) / tau``, which only an
        actuator reading ``uc_dot`` in its output needs (default: ``w``, no
        rate).
        """
        m = self.m
        w = A[:m]
        w_dot = np.zeros(m) if uc is None else (np.asarray(uc, dtype=float) - w) / self.tau
        return np.array([act.output(A[sl], w[j], w_dot[j], t)
                         for j, (act, sl) in enumerate(zip(self.act, self.slices))])

    def actuator_path(self, A, uc, offsets, t=0.0):
        """Actuator state along one hold interval.

        Under a held command the lag output ``w(s) = uc + (w0 - uc) exp(-s / tau)``
        is monotone. A Bouc-Wen actuator follows it exactly
        (:class:`BoucWenPath`); the states of any other are integrated along
        ``w(s)``, ``w_dot(s) = (uc - w(s)) / tau`` with scipy's LSODA (stiff
        capable: the rates of a hysteresis law scale with ``|w_dot|``, up to
        ``|uc - w| / tau``), one integration for all of them, with the
        block's Jacobian when it has one; the memories of a memory block are
        projected at the start and the end of the interval.

        Parameters
        ----------
        A : ndarray (n_act,)
            ``[w, a_1, .., a_m]`` at the start of the interval.
        uc : ndarray (m,)
            The held command.
        offsets : ndarray (K,), increasing, >= 0
            Times since the start of the interval.
        t : float, default=0.0
            The instant the interval starts (for time-varying blocks).

        Returns
        -------
        v : ndarray (m, K)
            Actuator outputs at the offsets.
        A_end : ndarray (n_act,)
            ``A`` at the last offset.

        Raises
        ------
        FloatingPointError
            When the integration of an actuator's equations fails (a
            sampled-data run then stops with a ``SimulationError`` saying
            that the filter broke down).
        """
        m, tau = self.m, self.tau
        w0 = A[:m]
        offsets = np.asarray(offsets, dtype=float)
        decay = np.exp(-offsets / tau)
        w = uc[:, None] + (w0 - uc)[:, None] * decay[None, :]
        w_dot = (uc[:, None] - w) / tau
        dist = np.abs(w - w0[:, None])
        v = np.empty_like(w)
        A_end = np.empty(self.n_act)
        A_end[:m] = w[:, -1]
        integrate = []
        for j, (act, sl) in enumerate(zip(self.act, self.slices)):
            a0 = A[sl]
            if isinstance(act, BoucWenPath):
                v[j], A_end[sl] = act.path(a0, w0[j], uc[j], w[j], dist[j])
            elif act.memory is not None or not act.n:
                v[j], A_end[sl] = _held_path(act, a0, w0[j], uc[j], tau, w[j],
                                             w_dot[j], offsets, t)
            else:
                integrate.append((j, act, sl))
        if integrate:
            self._integrate(integrate, A, w0, uc, offsets, t, w, w_dot, v, A_end)
        return v, A_end

    def _integrate(self, acts, A, w0, uc, offsets, t, w, w_dot, v, A_end):
        """The states of ``acts`` along the lag path, in one LSODA integration."""
        tau, sizes = self.tau, [act.n for _, act, _ in acts]
        local = [slice(k, k + size) for k, size in zip(np.cumsum([0, *sizes[:-1]]), sizes)]
        y0 = np.concatenate([A[sl] for _, _, sl in acts])

        def lag(j, s):
            wj = uc[j] + (w0[j] - uc[j]) * math.exp(-s / tau)
            return wj, (uc[j] - wj) / tau

        def rhs(s, y):
            out = np.empty_like(y)
            for (j, act, _), ls in zip(acts, local):
                out[ls] = act.kernel.update(t + s, y[ls].tolist(), act.inputs(*lag(j, s)))
            return out

        def jac(s, y):
            J = np.zeros((y.size, y.size))
            for (j, act, _), ls in zip(acts, local):
                J[ls, ls] = act.kernel.jacobian(t + s, y[ls].tolist(),
                                                act.inputs(*lag(j, s)))[0]
            return J

        if not all(act.kernel.jacobian is not None for _, act, _ in acts):
            jac = None  # LSODA estimates it
        if y0.size and offsets[-1] > 0.0:
            sol = scipy.integrate.solve_ivp(rhs, (0.0, offsets[-1]), y0, method="LSODA",
                                            t_eval=offsets, rtol=RTOL, atol=ATOL, jac=jac)
            if not sol.success:
                raise FloatingPointError("the actuator model's integration failed "
                                         f"({sol.message})")
            Y = sol.y
        else:
            Y = np.repeat(y0[:, None], offsets.size, axis=1)
        for (j, act, sl), ls in zip(acts, local):
            A_end[sl] = Y[ls, -1]
            v[j] = [act.output(Y[ls, k], w[j, k], w_dot[j, k], t + s)
                    for k, s in enumerate(offsets)]

    # -- one period ------------------------------------------------------
    def predict(self, X, A, uc, plant_input, dt=None, t=0.0):
        """Integrate sigma points ``X`` (N, n + k) and actuator state ``A`` over ``dt``.

        The first ``n`` columns of ``X`` are the plant state; any further
        columns are constant parameters (a detector's stuck values and
        effectiveness). ``plant_input(v, X) -> U`` maps the actuator outputs
        (m,) to the plant inputs (N, m) of each row. The actuators follow
        :meth:`actuator_path` from the instant ``t``; the plant is
        integrated with ``substeps`` classical Runge-Kutta steps: by the
        compiled loop of :func:`~hysteresis_ftc.sensing._prediction.plant_rk4`
        when ``plant_input`` is an :class:`InputMap` (the same steps, the
        rate printed from the same expressions) and numba is there, else
        with numpy. Returns the new ``X`` and ``A``.
        """
        dt = self.Ts if dt is None else dt
        S = self.substeps
        h = dt / S
        uc = np.asarray(uc, dtype=float)
        key = (A.tobytes(), uc.tobytes(), dt, t)
        if self._path_key != key:  # the same for every filter of a bank
            self._path = self.actuator_path(A, uc, np.arange(2 * S + 1) * (0.5 * h), t)
            self._path_key = key
        v, A_end = self._path
        n = self.n
        if self.compiled and isinstance(plant_input, InputMap):
            if self._rk4 is None:
                self._rk4 = plant_rk4(*self._rates) or False
            if self._rk4:
                X = np.array(X, dtype=float, order="C")
                self._rk4(X, n, np.ascontiguousarray(v, dtype=float), plant_input.mode,
                          plant_input.coef, h, S)
                return X, A_end.copy()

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
        return X, A_end.copy()


def _is_bouc_wen(block):
    info = block_info(block)
    return info is not None and info.factory == "bouc_wen_actuator"


def _held_path(act, a0, w0, uc, tau, w, w_dot, offsets, t):
    """A block whose states do not move along the path: a memory block, whose
    memories are projected at the path's start and end, or a static one."""
    a = list(a0)
    if act.memory is not None:
        a = act.memory(t, a, act.inputs(w0, (uc - w0) / tau))
    v = [act.output(a, w[k], w_dot[k], t + s) for k, s in enumerate(offsets)]
    if act.memory is not None:
        a = act.memory(t + offsets[-1], list(a), act.inputs(w[-1], w_dot[-1]))
    return v, np.asarray(a, dtype=float)
