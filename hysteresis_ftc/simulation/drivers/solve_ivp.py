"""python-control's ``input_output_response`` over ``scipy.integrate.solve_ivp``.

The driver of an installation without the ``fast`` extra, and of any
``method`` of ``solve_ivp``: the solver steps in Python, with the run's
guards checked after every accepted step by a subclass of the method
(:func:`guarded_solver`). With the loop's compiled plan it evaluates the
compiled right-hand side directly and records the output times' states
from each accepted step's interpolant; without (``compiled=False``) it
integrates the interconnection itself, as python-control evaluates it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import control as ct
import numpy as np
import scipy.integrate

from .._rk4 import FixedStepRK4
from .._run import Outcome
from ._base import Driver

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Callable

    from .._memory import MemoryTrack
    from .._run import Run, StepChecks

__all__ = ["SolveIvpDriver", "guarded_solver", "SOLVERS", "SCIPY_METHODS"]

#: ``scipy.integrate.solve_ivp`` methods, by their scipy names.
SCIPY_METHODS = ("LSODA", "Radau", "BDF", "RK45", "RK23", "DOP853")

#: The ``solve_ivp`` methods, by name (the fixed-step RK4 among them).
SOLVERS = {**{name: getattr(scipy.integrate, name) for name in SCIPY_METHODS},
           "RK4": FixedStepRK4}


def _unused_update(t, x, u, params):  # pragma: no cover - never called
    raise RuntimeError("the guarded solver evaluates the compiled loop directly")


class _Recorder:
    """States at the output times, from each accepted step's interpolant.

    This is what ``solve_ivp`` does for ``t_eval``; done here, it spares
    python-control's loop over the output times (an input interpolation and
    an output call per point, which the compiled loop's vectorised outputs
    make redundant), so ``input_output_response`` is asked for the segment's
    end points only.
    """

    def start(self, times):
        self.grid, self.next, self.times, self.states = times, 0, [], []

    def take(self, solver):
        j = int(np.searchsorted(self.grid, solver.t, side="right"))
        if j > self.next:
            points = self.grid[self.next:j]
            self.times.append(points)
            self.states.append(np.asarray(solver.dense_output()(points)))
            self.next = j

    def result(self, n_states):
        if not self.times:
            return np.zeros(0), np.zeros((n_states, 0))
        return np.concatenate(self.times), np.hstack(self.states)


class _Watch:
    """What the guarded solver saw: steps, where it is, and why it stopped."""

    def __init__(self):
        self.steps, self.t, self.y = 0, 0.0, None
        self.why = self.reason = None
        self.bad = None        # (t, y) where the right-hand side raised
        self.y_finite = None   # the state before one that is not finite


def _capture(fun, watch):
    """``fun`` that records its arguments in ``watch.bad`` when it raises."""
    def checked(t, y, *args):
        try:
            return fun(t, y, *args)
        except Exception:
            watch.bad = (float(t), np.array(y, dtype=float))
            raise

    return checked


def guarded_solver(method: str, rhs: Callable[[float, np.ndarray], np.ndarray] | None,
                   watch: _Watch, checks: StepChecks, recorder: _Recorder | None = None,
                   memory: MemoryTrack | None = None) -> type[scipy.integrate.OdeSolver]:
    """A ``solve_ivp`` method class: ``method`` with the run's guards.

    After every accepted step it calls ``checks`` (a
    :class:`~hysteresis_ftc.simulation.StepChecks`): the number of steps,
    a finite state within ``state_bound``, the wall clock and the blocks'
    own guards. A step that trips one is still accepted, so that
    ``solve_ivp`` records its output points (a run stopped in its first step
    would otherwise have none, not even ``t0``), and the next step ends the
    integration with the message (status -1). With ``rhs`` it evaluates the
    compiled loop directly: the loop has no input, so python-control's
    per-call input interpolation has nothing to do. With ``recorder`` it
    records the output times' states. With ``memory`` (a
    :class:`~hysteresis_ftc.simulation.MemoryTrack`) it hands the track every
    accepted step, whose memories it then projects at their inputs'
    extrema. The right-hand side that raises leaves its arguments in
    ``watch.bad``; ``watch.y`` is the last accepted (solver) state.
    """
    base: Any = SOLVERS[method]  # a class mypy cannot take as a base otherwise

    class Guarded(base):
        def __init__(self, fun, t0, y0, t_bound, **options):
            super().__init__(_capture(fun if rhs is None else rhs, watch), t0, y0,
                             t_bound, **options)
            watch.y = np.array(y0, dtype=float)
            checks.start(watch.y)

        def step(self):
            t_old = self.t
            message = super().step()
            if self.status == "failed":
                return message
            if memory is not None:
                memory.step(t_old, self.t, self.dense_output())
            if recorder is not None:
                recorder.take(self)
            return message

        def _step_impl(self):
            if watch.why is not None:
                return False, watch.why
            success, message = super()._step_impl()
            if not success:
                return success, message
            watch.steps += 1
            watch.t = self.t
            y_prev, watch.y = watch.y, np.array(self.y)
            stop = checks(self.t, self.y, y_prev, watch.steps)
            if stop is not None:
                watch.reason, watch.why = stop
                if stop[0] == "nonfinite":
                    watch.y_finite = y_prev
            return True, None

    Guarded.__name__ = f"Guarded{base.__name__}"
    return Guarded


class SolveIvpDriver(Driver):
    """``control.input_output_response`` over ``scipy.integrate.solve_ivp``.

    Integrates with any ``solve_ivp`` method (``"LSODA"`` when none is
    given, which switches to a stiff method by itself, as the high-gain
    terms of (8) call for), and the fixed-step ``"RK4"``. The implicit
    methods (LSODA, Radau, BDF) get the loop's Jacobian when ``jacobian``
    is set and the plan has one.

    Examples
    --------
    >>> from hysteresis_ftc.simulation.drivers.solve_ivp import SolveIvpDriver
    >>> SolveIvpDriver.name, SolveIvpDriver.methods[:3]
    ('input_output_response', ('LSODA', 'Radau', 'BDF'))
    """

    name = "input_output_response"
    rank = 30
    methods = tuple(SOLVERS)
    default_method = "LSODA"

    def __init__(self, run: Run) -> None:
        super().__init__(run)
        plan, memory, system = run.plan, run.memory, run.system
        method = run.method or self.default_method
        self.watch, self.recorder = _Watch(), _Recorder()
        kwargs: dict[str, Any] = dict(rtol=run.rtol, atol=run.atol)
        if plan is not None:
            labels = list(system.state_labels)
            self.target = ct.nlsys(_unused_update, None, inputs=0, name=system.name,
                                   states=labels if memory is None else memory.labels(labels))
            if run.jacobian and plan.jacobian is not None and method in ("LSODA", "Radau",
                                                                          "BDF"):
                kwargs["jac"] = _capture(plan.jacobian if memory is None
                                         else memory.jacobian, self.watch)
            rhs = plan.rhs if memory is None else memory.rhs
        else:
            self.target, rhs = system, None
        kwargs["method"] = guarded_solver(method, rhs, self.watch, run.checks,
                                          self.recorder, memory)
        if run.max_step is not None:
            kwargs["max_step"] = run.max_step
        self.kwargs = kwargs

    @property
    def uses_jacobian(self) -> bool:
        """Whether the solver was given the loop's Jacobian."""
        return "jac" in self.kwargs

    def segment(self, t0: float, t1: float, times: np.ndarray, y0: np.ndarray,
                keep: np.ndarray) -> Outcome:
        run, watch, recorder = self.run, self.watch, self.recorder
        memory, plan = run.memory, run.plan
        watch.t, watch.y = t0, np.array(y0, dtype=float)
        recorder.start(times)

        def recorded():
            t_seg, X_seg = recorder.result(len(y0))
            if memory is not None:
                X_seg = memory.states(t_seg, X_seg)
            return t_seg, X_seg

        try:
            if plan is None:
                resp = ct.input_output_response(
                    self.target, times, np.zeros((0, times.size)), y0, ignore_errors=True,
                    solve_ivp_kwargs=self.kwargs, squeeze=False)
                t_seg, X_seg = resp.time, np.asarray(resp.states)
            else:
                resp = ct.input_output_response(
                    self.target, np.array([t0, t1]), np.zeros((0, 2)), y0,
                    ignore_errors=True, solve_ivp_kwargs=self.kwargs, squeeze=False)
                t_seg, X_seg = recorded()
        except Exception as exc:  # noqa: BLE001 - the equations raised: a failed run
            t_seg, X_seg = recorded()
            ok = np.isin(t_seg, keep)
            self.steps = watch.steps
            t_bad, y_bad = watch.bad or (watch.t, watch.y)
            return Outcome(t_seg[ok], X_seg[:, ok], reason="exception", exc=exc,
                           why=f"the right-hand side raised {type(exc).__name__}: {exc}",
                           t_reached=float(watch.t), at=(t_bad, run.full(y_bad)))
        self.steps = watch.steps
        ok = np.isin(t_seg, keep)
        Y = np.asarray(resp.outputs)[:, ok] if plan is None else None
        if not resp.success or t_seg.size < times.size or watch.why is not None:
            t_reached = float(max(watch.t, t_seg[-1] if t_seg.size else t0))
            why = watch.why or str(resp.message).removeprefix("solve_ivp failed: ")
            reason = watch.reason or "solver"
            at = at_finite = None
            if reason == "nonfinite":
                at = (t_reached, run.full(watch.y))
                at_finite = (t_reached, run.full(watch.y_finite))
            elif reason == "solver":
                at = (t_reached, run.full(watch.y))
            return Outcome(t_seg[ok], X_seg[:, ok], Y=Y, reason=reason, why=why,
                           t_reached=t_reached, at=at, at_finite=at_finite)
        y_end = X_seg[:, -1] if memory is None else watch.y
        return Outcome(t_seg[ok], X_seg[:, ok], Y=Y, x_end=np.array(y_end, dtype=float))
