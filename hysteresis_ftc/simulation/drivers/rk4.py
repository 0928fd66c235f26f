"""The classical Runge-Kutta method with a fixed step, as a driver.

A discontinuous controller (``sign(z_rho)``, the pure sign of
:func:`~hysteresis_ftc.blocks.sign_robust_controller`) switches at every
crossing of its surface; once the loop slides on it, a variable-step
method rejects every step that crosses the switch and stalls. A fixed
step ``h`` (``max_step``) is what a digital implementation of the sign
does anyway. ``simulate(method="RK4", max_step=h)`` takes this driver.

On the ``"numba"`` back end a segment between two failure instants is one
call of the loop module's compiled kernel (``rk4_segment``, or
``rk4_segment_memory`` for a loop with memory blocks, see
:func:`~hysteresis_ftc.codegen.generate_source`): the same steps and the same
arithmetic as :class:`~hysteresis_ftc.simulation.FixedStepRK4`, the output
times filled from the same cubic Hermite interpolant, ``max_steps``,
``state_bound``, non-finite states and the ``timeout`` checked after every
step inside the kernel. The blocks' own guards (the plant's floor on
``|beta_j|``) are Python: they are checked at the output times once the
segment is done, and when one trips between two output times, the segment
is integrated again up to there with every step recorded, and the guard
called at each, so that the run stops at the step where it would have
stopped on the ``solve_ivp`` path. (A guard that trips and clears again
between two output times is not seen, as on the CVODE driver.) On the
``"python"`` back end the steps are those of
:class:`~hysteresis_ftc.simulation.FixedStepRK4` under ``solve_ivp``, with
every guard after every step.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from ...codegen import CLOCK, STOPS, clock_now
from .._run import Outcome
from .solve_ivp import SolveIvpDriver

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from .._run import Run

__all__ = ["Rk4Driver"]

# entries of the kernels' work array (FIXED_STEP_WORK of the codegen)
_STOP, _STEPS, _MAX, _DEADLINE, _BOUND, _T_LAST, _WRITTEN, _HALT, _FROM, _RECORDED = range(10)
_STATE = 10


class Rk4Driver(SolveIvpDriver):
    """RK4 with the fixed step ``max_step``: the loop module's compiled kernel on
    the ``"numba"`` back end, else :class:`~hysteresis_ftc.simulation.FixedStepRK4`
    under ``solve_ivp``, every guard after every step.

    Examples
    --------
    >>> from hysteresis_ftc.simulation.drivers.rk4 import Rk4Driver
    >>> Rk4Driver.name, Rk4Driver.methods, Rk4Driver.available()
    ('rk4', ('RK4',), True)
    """

    name = "rk4"
    rank = 20
    methods = ("RK4",)
    default_method = "RK4"

    @classmethod
    def claims(cls, method: str | None, plan: Any) -> bool:
        """Only for ``method="RK4"``."""
        return method == "RK4"

    @staticmethod
    def _kernel(run):
        """The loop module's kernel for ``run``, or ``None`` (the ``"python"``
        back end)."""
        plan = run.plan
        fns = (getattr(plan, "functions", None)
               if plan is not None and plan.backend == "numba" else None)
        name = "rk4_segment" if run.memory is None else "rk4_segment_memory"
        return None if fns is None else fns.get(name)

    @classmethod
    def prepare(cls, run: Run) -> None:
        """Compile the kernel of a loop with memory blocks (compiled when first
        called) by a call over no time."""
        kernel = cls._kernel(run)
        if kernel is not None and run.memory is not None:
            n = run.system.nstates
            kernel(0.0, 0.0, 1.0, np.zeros(1), np.zeros(n), run.plan.params,
                   np.zeros(_STATE + 2 * n), np.zeros((n, 1)), np.zeros((0, n + 1)),
                   np.asarray(run.memory.index, dtype=np.int64),
                   np.zeros(len(run.memory.index)))

    def __init__(self, run: Run) -> None:
        super().__init__(run)
        self.kernel = self._kernel(run)
        self.n = run.system.nstates
        self.clock_deadline = 0.0
        if run.deadline is not None and CLOCK is not None:
            self.clock_deadline = clock_now() + (run.deadline - time.perf_counter())

    @property
    def compiled(self) -> bool:
        """Whether the segments run in the compiled kernel."""
        return self.kernel is not None

    def segment(self, t0: float, t1: float, times: np.ndarray, y0: np.ndarray,
                keep: np.ndarray) -> Outcome:
        if self.kernel is None:
            return super().segment(t0, t1, times, y0, keep)
        run, memory = self.run, self.run.memory
        x0 = run.full(np.array(y0, dtype=float))
        values0 = None if memory is None else memory.values.copy()
        steps0 = self.steps
        x, values, w, X, j, _ = self._integrate(t0, t1, times, x0, values0, steps0)
        self.steps = int(w[_STEPS])
        T, X = times[:j], X[:, :j]
        code = float(w[_STOP])
        guards = run.checks.guards
        if code == 0.0 and run.deadline is not None and time.perf_counter() > run.deadline:
            code = 4.0  # done, but after the time limit (a platform without the clock)
            w[_T_LAST] = t1
        trip = run.checks.first_trip(T, X, None, x_before=x0) if guards else None
        if trip is not None or (code != 0.0 and guards):
            # where a block's guard first trips, step by step, before the
            # output time that showed it (or before the kernel's own stop)
            k = trip[0] if trip is not None else j
            found = self._locate(t0, t1, times, x0, values0, steps0, k, w)
            if found is not None:
                t_r, why, steps = found
                self.steps = steps
                if memory is not None:  # the outputs of the steps up to t_r only
                    X = self._integrate(t0, t1, times, x0, values0, steps0,
                                        halt=t_r)[3][:, :j]
                ok = np.isin(T, keep) & (T <= t_r)
                return Outcome(T[ok], X[:, ok], reason="guard", why=why, t_reached=t_r)
            if trip is not None:  # tripped at the output time only
                ok = np.isin(T[:k + 1], keep)
                return Outcome(T[:k + 1][ok], X[:, :k + 1][:, ok], reason="guard",
                               why=trip[1], t_reached=float(T[k]))
        if memory is not None:
            memory.values = values.copy()
            memory.last = None
        ok = np.isin(T, keep)
        if code == 0.0:
            return Outcome(T[ok], X[:, ok], x_end=self._solver_state(x))
        reason = STOPS[code]
        t_reached = max(float(w[_T_LAST]), float(T[-1]) if T.size else t0)
        at = at_finite = None
        if reason == "nonfinite":
            at = (t_reached, x.copy())
            at_finite = (t_reached, w[_STATE:_STATE + self.n].copy())
        return Outcome(T[ok], X[:, ok], reason=reason, why=run.checks.message(reason),
                       t_reached=t_reached, at=at, at_finite=at_finite)

    # ------------------------------------------------------------------ kernel
    def _work(self, steps):
        run = self.run
        w = np.zeros(_STATE + 2 * self.n)
        w[_STEPS] = float(steps)
        w[_MAX] = float(run.max_steps)
        w[_DEADLINE] = self.clock_deadline
        w[_BOUND] = run.state_bound
        w[_HALT] = w[_FROM] = math.inf
        return w

    def _integrate(self, t0, t1, times, x0, values0, steps, *, halt=math.inf,
                   record_from=math.inf, capacity=0):
        """One call of the kernel from ``x0`` (full state) at ``t0``."""
        run = self.run
        x = np.array(x0, dtype=float)
        w = self._work(steps)
        w[_HALT], w[_FROM] = halt, record_from
        X = np.zeros((self.n, times.size))
        R = np.zeros((capacity, 1 + self.n))
        times = np.ascontiguousarray(times, dtype=float)
        params = run.plan.params
        if values0 is None:
            j = self.kernel(float(t0), float(t1), float(run.max_step), times, x, params, w,
                            X, R)
            values = None
        else:
            values = values0.copy()
            j = self.kernel(float(t0), float(t1), float(run.max_step), times, x, params, w,
                            X, R, np.asarray(run.memory.index, dtype=np.int64), values)
        return x, values, w, X, int(j), R

    def _locate(self, t0, t1, times, x0, values0, steps0, k, w_first):
        """``(t, why, steps)`` of the first step at which a block's guard trips,
        among the steps up to the output time ``times[k]`` (``k`` past the last
        output time: up to where the kernel stopped), or ``None``."""
        run, h = self.run, float(self.run.max_step)
        start = float(times[k - 1]) if 0 < k else -math.inf
        end = float(times[k]) if k < times.size else float(w_first[_T_LAST])
        capacity = int(math.ceil((end - max(start, t0)) / h)) + 4
        *_, w, _, _, R = self._integrate(t0, t1, times, x0, values0, steps0, halt=end,
                                         record_from=start, capacity=capacity)
        n, recorded = self.n, int(w[_RECORDED])
        before_record = int(w[_STEPS]) - steps0 - recorded
        x_prev = w[_STATE + n:_STATE + 2 * n].copy() if before_record else x0
        for r in range(recorded):
            t, x = float(R[r, 0]), R[r, 1:]
            for first, size, guard in run.checks.guards:
                why = guard(t, x[first:first + size], x_prev[first:first + size])
                if why:
                    return t, why, steps0 + before_record + r + 1
            x_prev = x
        return None

    def _solver_state(self, x):
        memory = self.run.memory
        if memory is None:
            return x
        return np.zeros(1) if memory.idle else x[memory.keep]
