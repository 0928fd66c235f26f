"""A fixed-step solver for loops no error control can integrate.

A discontinuous controller (``sign(z_rho)``, :func:`sign_robust_controller`
without a boundary layer) switches at every crossing of its surface. Once
the loop slides on it, a variable-step method rejects every step that
crosses the switch and shrinks the next one to its tolerance: it stalls
(:class:`~hysteresis_ftc.SimulationError` with ``max_steps``). A fixed step
``h`` is what a digital implementation of the sign does anyway: the switch
is evaluated once per step, and the chattering it makes has the step's
frequency, filtered by whatever lag the actuators have.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.integrate import DenseOutput, OdeSolver

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Callable, Sequence

__all__ = ["FixedStepRK4"]


class FixedStepRK4(OdeSolver):
    """The classical fourth-order Runge-Kutta method with a fixed step.

    A :class:`scipy.integrate.OdeSolver` for ``solve_ivp``: the step is
    ``max_step`` (the last one shortened to end at ``t_bound``), with no
    error estimate, so ``rtol`` and ``atol`` are accepted and unused.

    Parameters
    ----------
    fun, t0, y0, t_bound
        As for :class:`scipy.integrate.OdeSolver`.
    max_step : float, > 0
        The step ``h``. Required: a fixed-step method has no default step.
    vectorized : bool, default=False
        As for :class:`scipy.integrate.OdeSolver`.
    **extraneous
        ``rtol``, ``atol``, ``first_step``, ``jac``: accepted for the
        signature ``solve_ivp`` calls with, and unused.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.integrate import solve_ivp
    >>> from hysteresis_ftc.simulation import FixedStepRK4
    >>> solution = solve_ivp(lambda t, y: -y, (0.0, 1.0), [1.0], method=FixedStepRK4, max_step=0.1)
    >>> solution.t.size, round(float(solution.y[0, -1]), 6), round(float(np.exp(-1.0)), 6)
    (11, 0.36788, 0.367879)
    """

    def __init__(self, fun: Callable[[float, np.ndarray], np.ndarray], t0: float,
                 y0: Sequence[float] | np.ndarray, t_bound: float,
                 max_step: float | None = None, vectorized: bool = False,
                 **extraneous: Any) -> None:
        super().__init__(fun, t0, y0, t_bound, vectorized)
        if max_step is None or not (isinstance(max_step, (int, float))
                                    and math.isfinite(max_step) and max_step > 0):
            raise ValueError("The 'max_step' parameter of the RK4 method must be a "
                             f"finite float > 0 (its fixed step). Got {max_step!r} "
                             "instead.")
        self.h = float(max_step)
        self.f = self.fun(self.t, self.y)
        self._previous = None

    def _step_impl(self):
        t, y, k1 = self.t, self.y, self.f
        remaining = abs(self.t_bound - t)
        # the last step ends exactly at t_bound (not a sliver of a step after it)
        h = remaining if remaining <= self.h * (1 + 1e-9) else self.h
        h *= self.direction
        k2 = self.fun(t + h / 2, y + h / 2 * k1)
        k3 = self.fun(t + h / 2, y + h / 2 * k2)
        k4 = self.fun(t + h, y + h * k3)
        y_new = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t_new = self.t_bound if h == remaining * self.direction else t + h
        self._previous = (t, y, k1)
        self.t, self.y = t_new, y_new
        self.f = self.fun(t_new, y_new)
        return True, None

    def _dense_output_impl(self):
        t_old, y_old, f_old = self._previous
        return _Hermite(t_old, self.t, y_old, self.y, f_old, self.f)


class _Hermite(DenseOutput):
    """Cubic Hermite interpolation on one step (values and rates at both ends)."""

    def __init__(self, t_old, t, y_old, y, f_old, f):
        super().__init__(t_old, t)
        self.y_old, self.y, self.f_old, self.f = y_old, y, f_old, f
        self.span = t - t_old

    def _call_impl(self, t):
        s = (np.asarray(t) - self.t_old) / self.span
        h00 = (1 + 2 * s) * (1 - s) ** 2
        h10 = s * (1 - s) ** 2
        h01 = s ** 2 * (3 - 2 * s)
        h11 = s ** 2 * (s - 1)
        out = (np.multiply.outer(self.y_old, h00) + np.multiply.outer(self.y, h01)
               + self.span * (np.multiply.outer(self.f_old, h10)
                              + np.multiply.outer(self.f, h11)))
        return out
