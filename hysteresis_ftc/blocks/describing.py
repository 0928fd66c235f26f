"""Describing functions of the hysteresis models, for python-control's analysis.

The describing function of a nonlinearity is the first harmonic of its
output on a sinusoidal input ``uc = A sin(theta)``, divided by ``A``: with
``v(theta) ~ b_1 sin(theta) + a_1 cos(theta)``,

.. math::

    N(A) = \\frac{b_1 + j\\, a_1}{A}, \\qquad
    b_1 = \\frac{1}{\\pi}\\int_0^{2\\pi} v \\sin\\theta\\, d\\theta, \\quad
    a_1 = \\frac{1}{\\pi}\\int_0^{2\\pi} v \\cos\\theta\\, d\\theta,

python-control's convention (``control.describing_function``). A
hysteresis loop that turns counterclockwise lags its input, so its ``a_1``,
and the imaginary part of ``N``, are negative. Every model of this toolbox
is *rate independent*: its output on a cycle depends on the values the
input passes through, not on how fast (its law is homogeneous of degree one
in ``uc_dot``), so ``N`` depends on the amplitude only, as describing
function analysis assumes.

:func:`~hysteresis_ftc.blocks.describing_function` gives a block's describing function as a
``control.DescribingFunctionNonlinearity``, usable in
``control.describing_function``, ``control.describing_function_response``
and ``control.describing_function_plot``. It is exact where the model
declares a closed form (a Prandtl-Ishlinskii actuator: the weighted sum of
its plays', each a backlash of width ``2 r``), and computed on the block's
steady cycle otherwise (Bouc-Wen, backlash-like, or an actuator of one's
own), from the block's own equations: nothing about a model is written
here.
"""

from __future__ import annotations

import math
from typing import Any

import control as ct
import numpy as np
import scipy.integrate
import scipy.optimize

from ..declare import block_info, check_real, fail, kernel_of

__all__ = ["describing_function", "HysteresisDescribingFunction"]

_CALLER = "describing_function"
#: Periods integrated before the periodic state is solved for.
_WARM_UP = 2


class HysteresisDescribingFunction(ct.DescribingFunctionNonlinearity):
    """The describing function of a hysteretic actuator block.

    Made by :func:`describing_function`; see there. ``describing_function(A)``
    is the block's describing function at amplitude ``A`` (a complex
    number), ``steady_cycle(A)`` the cycle it is computed on, and calling
    the object with an input value drives the block there from its last
    input (a nonlinearity with memory, as python-control's own
    ``friction_backlash_nonlinearity``), so that
    ``control.describing_function(F, A, try_method=False)`` can compute the
    first harmonic numerically too.

    Parameters
    ----------
    actuator : control.NonlinearIOSystem
        The block: input ``uc`` (and ``uc_dot`` if its law reads the rate),
        output ``v``.
    omega : float
        The frequency of the cycle, in rad/s (only a law that depends on the
        rate depends on it).
    rtol : float
        The tolerance of the cycle's integration.

    Attributes
    ----------
    actuator : control.NonlinearIOSystem
    closed_form : bool
        Whether ``describing_function(A)`` is the model's closed form.

    Examples
    --------
    >>> from hysteresis_ftc import blocks
    >>> actuator = blocks.prandtl_ishlinskii_actuator(name="actuator1", p0=0.5, thresholds=[0.5],
    ...                                               weights=[0.5])
    >>> N = blocks.describing_function(actuator)
    >>> isinstance(N, blocks.HysteresisDescribingFunction), N.closed_form
    (True, True)
    >>> value = N.describing_function(1.0)  # amplitude 1
    >>> round(value.real, 4), round(value.imag, 4)
    (0.75, -0.1592)
    """

    def __init__(self, actuator: ct.NonlinearIOSystem, *, omega: float = 1.0,
                 rtol: float = 1e-8) -> None:
        super().__init__()
        self.actuator = actuator
        self.omega, self.rtol = omega, rtol
        record = block_info(actuator)
        self._closed = record.describing if record is not None else None
        self.closed_form = self._closed is not None
        self._kernel = kernel_of(actuator)
        labels = list(actuator.input_labels)
        self._uc, self._rate = labels.index("uc"), (
            labels.index("uc_dot") if "uc_dot" in labels else None)
        self._v = list(actuator.output_labels).index("v")
        self._v_stage = next((st.fn, list(st.outputs).index(self._v))
                             for st in self._kernel.stages if self._v in st.outputs)
        self._x0 = (record.x0.copy() if record is not None and record.x0.size == actuator.nstates
                    else np.zeros(actuator.nstates))
        self._cache: dict[float, complex] = {}
        self._periodic: dict[float, tuple] = {}  # periodic states, by amplitude
        self._u: float = 0.0
        self._state: np.ndarray = self._x0.copy()

    # -- python-control's interface ------------------------------------------
    def describing_function(self, A: float) -> complex:
        """The describing function at amplitude ``A`` (``A >= 0``).

        Parameters
        ----------
        A : float
            The amplitude of ``uc``. At ``A = 0`` the limit of small cycles is
            returned (``N`` at ``A = 1e-9``).

        Returns
        -------
        complex
        """
        A = float(A)
        if not math.isfinite(A) or A < 0:
            raise ValueError(f"cannot evaluate describing function for A = {A!r} "
                             "(A must be a finite float >= 0)")
        A = A or 1e-9
        hit = self._cache.get(A)
        if hit is None:
            hit = self._cache[A] = complex(self._closed(A) if self._closed is not None
                                           else self._first_harmonic(A))
        return hit

    def __call__(self, x: float) -> float:
        """The block's output once its input has moved from the last value to ``x``."""
        x = float(np.squeeze(x))
        u0, self._u = self._u, x
        if x != u0:
            self._state = self._moved(self._state, u0, x)
        return self._output(0.0, self._state, x, 0.0)

    def _isstatic(self) -> bool:
        return False

    def reset(self) -> None:
        """Start again from the block's initial state and ``uc = 0``."""
        self._u, self._state = 0.0, self._x0.copy()

    # -- the steady cycle ----------------------------------------------------------
    def steady_cycle(self, A: float, n: int = 721) -> tuple[np.ndarray, np.ndarray]:
        """The block's output over one steady period of ``uc = A sin(theta)``.

        Parameters
        ----------
        A : float, > 0
        n : int
            Points on ``[0, 2 pi]``.

        Returns
        -------
        theta, v : numpy.ndarray
        """
        theta = np.linspace(0.0, 2.0 * np.pi, n)
        _, pieces = self._cycle(A, self._periodic_state(A), dense=True)

        def state(th):
            for _, b, sol in pieces:
                if th <= b:
                    return sol(th)[:-2]
            return pieces[-1][2](th)[:-2]  # pragma: no cover

        return theta, np.array([self._output(th / self.omega, state(th), A * math.sin(th),
                                             A * self.omega * math.cos(th))
                                for th in theta])

    def _inputs(self, uc, uc_dot):
        u = [0.0] * self.actuator.ninputs
        u[self._uc] = uc
        if self._rate is not None:
            u[self._rate] = uc_dot
        return u

    def _output(self, t, x, uc, uc_dot):
        fn, k = self._v_stage
        return float(fn(t, [float(v) for v in x], self._inputs(uc, uc_dot))[k])

    def _rhs(self, A):
        """``d[x, I_s, I_c]/dtheta`` along ``uc = A sin(theta)``."""
        w, n = self.omega, self.actuator.nstates
        update = self._kernel.update

        (out, k), uc, rate, m = self._v_stage, self._uc, self._rate, self.actuator.ninputs

        def rhs(theta, y):
            s, c = math.sin(theta), math.cos(theta)
            t, xs = theta / w, y[:n].tolist()
            us = [0.0] * m
            us[uc] = A * s
            if rate is not None:
                us[rate] = A * w * c
            v = out(t, xs, us)[k]
            dx = [d / w for d in update(t, xs, us)] if n else []
            return [*dx, v * s, v * c]

        return rhs

    def _cycle(self, A, x0, dense=False):
        """One period from the state ``x0`` at ``theta = 0``: the state and the two
        Fourier integrals at its end, and the dense solutions of its pieces.

        The period is integrated in three pieces cut at the input's extrema
        (``theta = pi/2, 3 pi/2``), where a rate-independent law has a kink.
        """
        y = np.r_[np.asarray(x0, dtype=float), 0.0, 0.0]
        scale = max(1.0, A, float(np.max(np.abs(x0), initial=0.0)))
        rhs, pieces = self._rhs(A), []
        for a, b in ((0.0, 0.5 * np.pi), (0.5 * np.pi, 1.5 * np.pi), (1.5 * np.pi, 2.0 * np.pi)):
            sol = scipy.integrate.solve_ivp(rhs, (a, b), y, method="DOP853", rtol=self.rtol,
                                            atol=self.rtol * scale, dense_output=dense)
            if not sol.success:
                raise RuntimeError(f"the steady cycle of {self.actuator.name!r} at A = "
                                   f"{A:g} could not be integrated: {sol.message}")
            y = sol.y[:, -1]
            pieces.append((a, b, sol.sol))
        return y, pieces

    def _periodic_state(self, A):
        """The state at ``theta = 0`` of the periodic cycle."""
        return self._periodic_cycle(A)[0]

    def _periodic_cycle(self, A):
        """``(x, y)``: the periodic state at ``theta = 0``, and the state and the
        Fourier integrals after one period from it.

        Newton's method on the period map ``g(x) = x(2 pi) - x``, from the
        periodic state of the nearest amplitude already done (with its
        Jacobian, while it serves), or after a few periods from the block's
        initial state; the Jacobian by differences.
        """
        n = self.actuator.nstates
        if n == 0:
            return np.zeros(0), self._cycle(A, np.zeros(0))[0]
        if self._kernel.memory is not None:
            # a memory block: its memories after a full swing of the input, at uc = 0
            x = self._moved(self._moved(self._x0.copy(), 0.0, -A), -A, A)
            x = self._moved(self._moved(x, A, -A), -A, 0.0)
            return x, self._cycle(A, x)[0]
        if self._periodic:
            near = min(self._periodic, key=lambda a: abs(math.log(a / A)))
            x, J = self._periodic[near]
        else:
            x, J = self._x0.copy(), None
            for _ in range(_WARM_UP):
                x = self._cycle(A, x)[0][:n]
        for _ in range(12):
            y = self._cycle(A, x)[0]
            g = y[:n] - x
            if np.max(np.abs(g)) <= 10.0 * self.rtol * max(1.0, float(np.max(np.abs(x)))):
                break
            if J is None or _ > 1:  # a new Jacobian when the old one does not serve
                J = np.empty((n, n))
                for j in range(n):
                    h = 1e-6 * max(1.0, abs(x[j]))
                    xp = x.copy()
                    xp[j] += h
                    J[:, j] = (self._cycle(A, xp)[0][:n] - xp - g) / h
            x = x - np.linalg.solve(J, g)
        self._periodic[A] = (x, J)
        return x, y

    def _first_harmonic(self, A):
        n = self.actuator.nstates
        if self._kernel.memory is not None:
            return self._memory_harmonic(A)
        y = self._periodic_cycle(A)[1][n:]
        return (y[0] + 1j * y[1]) / (math.pi * A)

    def _memory_harmonic(self, A):
        """The first harmonic of a memory block, whose memories are fixed on each
        monotone half of the cycle (projected at the extrema)."""
        low = self._moved(self._moved(self._x0.copy(), 0.0, A), A, -A)  # at uc = -A
        high = self._moved(low, -A, A)  # at uc = +A
        b1 = a1 = 0.0
        for x, lo, hi in ((low, -0.5 * np.pi, 0.5 * np.pi), (high, 0.5 * np.pi, 1.5 * np.pi)):
            xs = x.tolist()
            for weight, target in ((math.sin, "b"), (math.cos, "a")):
                def integrand(th, xs=xs, weight=weight):
                    return self._output(0.0, xs, A * math.sin(th), 0.0) * weight(th)

                value, _ = scipy.integrate.quad(integrand, lo, hi, limit=400,
                                                epsabs=self.rtol * A, epsrel=self.rtol)
                if target == "b":
                    b1 += value
                else:
                    a1 += value
        return (b1 + 1j * a1) / (math.pi * A)

    def _moved(self, x, u0, u1):
        """The state once ``uc`` has moved monotonically from ``u0`` to ``u1``."""
        x = np.asarray(x, dtype=float)
        if u1 == u0 or x.size == 0:
            return x.copy()
        if self._kernel.memory is not None:
            return np.asarray(self._kernel.memory(0.0, x.tolist(), self._inputs(u1, 0.0)),
                              dtype=float)
        update, span = self._kernel.update, u1 - u0

        def rhs(s, y):  # the input's path, parametrised by s in [0, 1]
            return update(0.0, y.tolist(), self._inputs(u0 + s * span, span))

        sol = scipy.integrate.solve_ivp(rhs, (0.0, 1.0), x, method="DOP853",
                                        rtol=self.rtol, atol=self.rtol * max(1.0, abs(span)))
        return sol.y[:, -1]


def describing_function(actuator: Any, *, omega: float = 1.0,
                        rtol: float = 1e-8) -> HysteresisDescribingFunction:
    """The describing function of a hysteretic actuator block.

    Parameters
    ----------
    actuator : control.NonlinearIOSystem
        An actuator block: one of :mod:`hysteresis_ftc.blocks.actuators`
        (:func:`~hysteresis_ftc.blocks.bouc_wen_actuator`,
        :func:`~hysteresis_ftc.blocks.backlash_like_actuator`,
        :func:`~hysteresis_ftc.blocks.prandtl_ishlinskii_actuator`) or one of
        one's own, with input ``uc`` (and ``uc_dot`` if its law reads the
        rate) and output ``v``.
    omega : float, > 0, default=1.0
        The frequency of the cycle in rad/s. The models of this toolbox are
        rate independent and their describing function does not depend on
        it; a law that reads the rate otherwise than through a factor
        ``|uc_dot|`` or ``uc_dot`` (a lag) has the describing function of
        this frequency.
    rtol : float, > 0, default=1e-8
        Tolerance of the steady cycle's integration (the describing function
        is as accurate).

    Returns
    -------
    HysteresisDescribingFunction
        A ``control.DescribingFunctionNonlinearity``. Its
        ``describing_function(A)`` is the model's closed form where it
        declares one (Prandtl-Ishlinskii:
        ``N(A) = p0 + sum_i p_i N_ri(A)``, with ``N_r`` the describing
        function of a backlash of width ``2 r``; see
        :func:`~hysteresis_ftc.blocks.actuators.prandtl_ishlinskii.play_describing_function`),
        and otherwise the first harmonic of the block's steady cycle: its
        state equations integrated over a period of ``uc = A sin(theta)``
        from the periodic state (found by Newton's method on the period
        map), with the two Fourier integrals as extra states (a memory
        block's on each monotone half cycle, between the extrema where its
        memories are projected).

    Raises
    ------
    hysteresis_ftc.errors.ParameterError
        If ``actuator`` is not a block with input ``uc`` (and ``uc_dot``)
        and output ``v``, or ``omega`` or ``rtol`` is not a positive float.

    Notes
    -----
    Describing function analysis (``control.describing_function_response``)
    of a loop ``uc = -H(s) v``, ``v = F(uc)``, predicts a limit cycle of
    amplitude ``A`` and frequency ``w`` where ``H(jw) N(A) = -1``: where
    the Nyquist curve of ``H`` meets the curve ``-1 / N(A)``. The
    prediction is as good as ``H`` filters the harmonics the hysteresis
    makes; see the gallery example on limit cycles.

    Examples
    --------
    >>> import control as ct
    >>> from hysteresis_ftc.blocks import describing_function, prandtl_ishlinskii_actuator
    >>> play = prandtl_ishlinskii_actuator(p0=1e-9, thresholds=[0.5], weights=[1.0])
    >>> F = describing_function(play)
    >>> backlash = ct.friction_backlash_nonlinearity(1.0)  # a play of r = 0.5
    >>> abs(F.describing_function(2.0) - backlash.describing_function(2.0)) < 1e-8
    True
    """
    if not isinstance(actuator, ct.NonlinearIOSystem):
        fail(_CALLER, "actuator", "an actuator block (a control.NonlinearIOSystem)", actuator,
             TypeError)
    inputs, outputs = list(actuator.input_labels), list(actuator.output_labels)
    if "uc" not in inputs or set(inputs) - {"uc", "uc_dot"} or "v" not in outputs:
        fail(_CALLER, "actuator", "an actuator block with input 'uc' (and 'uc_dot' if its "
             f"law reads the rate) and output 'v' ({actuator.name} has inputs {inputs} "
             f"and outputs {outputs})", actuator)
    omega = check_real(_CALLER, "omega", omega, low=0.0, closed="neither")
    rtol = check_real(_CALLER, "rtol", rtol, low=0.0, high=1e-2, closed="neither")
    return HysteresisDescribingFunction(actuator, omega=omega, rtol=rtol)
