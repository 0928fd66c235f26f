"""What one simulation is, for the drivers: its loop, options, checks, outcomes.

:func:`~hysteresis_ftc.simulate` checks its arguments once and hands a
driver a :class:`Run`; the driver integrates each segment between two
failure instants and returns an :class:`Outcome`, from which
:func:`~hysteresis_ftc.simulate` assembles the response or the
:class:`~hysteresis_ftc.SimulationError`. The guards of an accepted step
(:class:`StepChecks`) are the same on every driver.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Run", "Outcome", "StepChecks", "max_steps_message", "stop_message"]


def max_steps_message(max_steps: int) -> str:
    """The message of a run that needed more than ``max_steps`` steps."""
    return (f"more than max_steps = {max_steps} solver steps (the loop is too stiff "
            "for the method, or its gain too large)")


def stop_message(reason: str, *, max_steps: int, state_bound: float,
                 timeout: float | None) -> str:
    """The message of a run stopped by one of the guards of a step.

    Parameters
    ----------
    reason : {"max_steps", "nonfinite", "state_bound", "timeout"}
        The :class:`~hysteresis_ftc.SimulationError` reason.
    max_steps, state_bound, timeout
        The run's limits, as given to :func:`~hysteresis_ftc.simulate`.

    Returns
    -------
    str
    """
    if reason == "max_steps":
        return max_steps_message(max_steps)
    if reason == "nonfinite":
        return "a state became non-finite (NaN or infinite)"
    if reason == "state_bound":
        return f"a state exceeded state_bound = {state_bound:g}"
    return f"the time limit of {timeout:g} s was reached"


@dataclass
class Run:
    """One simulation, as its driver sees it.

    Attributes
    ----------
    system : control.NonlinearIOSystem
        The loop simulated.
    plan : CompiledLoop or None
        Its compiled evaluation (``None`` with ``compiled=False``).
    memory : MemoryTrack or None
        The memories of the loop's memory blocks, carried beside the solver.
    method : str or None
        The method asked for (``None``: the driver's own).
    t_final, rtol, atol, max_step, max_steps, state_bound, timeout, jacobian
        As given to :func:`~hysteresis_ftc.simulate` (checked).
    deadline : float or None
        The ``time.perf_counter()`` value of the time limit.
    checks : StepChecks
        The guards of an accepted step.
    guards : list
        ``(first state, number of states, guard)`` of the blocks' guards.
    params : dict
        The python-control ``params`` the run was given (its blocks were
        made again with them before compiling; empty for none).
    inputs : InputSignals or None
        For a system with inputs, their signals; ``system`` is then the
        system with its source block in front (no external input).
    """

    system: Any
    plan: Any
    memory: Any
    method: str | None
    t_final: float
    rtol: float
    atol: float
    max_step: float | None
    max_steps: int
    state_bound: float
    timeout: float | None
    jacobian: bool
    deadline: float | None
    checks: StepChecks
    guards: list[tuple[int, int, Callable[..., Any]]] = field(default_factory=list)
    params: dict[str, Any] = field(default_factory=dict)
    inputs: Any = None

    @property
    def n_solver(self) -> int:
        """Size of the solver's state (the loop's, without the memories)."""
        if self.memory is None:
            return self.system.nstates
        return len(self.memory.labels(list(self.system.state_labels)))

    def full(self, y: np.ndarray) -> np.ndarray:
        """The loop's full state from the solver's ``y``."""
        return y if self.memory is None else self.memory.full(y)


@dataclass
class Outcome:
    """What integrating one segment gave.

    Attributes
    ----------
    t, X : numpy.ndarray
        The output times reached and the loop's (full) states there.
    Y : numpy.ndarray or None
        The outputs there, when the driver evaluated them (a loop simulated
        without its compiled plan); ``None`` lets
        :func:`~hysteresis_ftc.simulate` compute them in one vectorised call.
    x_end : numpy.ndarray or None
        The solver's state at the segment's end (``None`` if it stopped).
    reason, why : str or None
        What stopped the run (a :class:`~hysteresis_ftc.SimulationError`
        reason) and its message; ``None`` when the segment is done.
    t_reached : float or None
        The last time the solver reached.
    at : tuple or None
        ``(t, x)`` (full state) where to look for the block and signal at
        fault.
    at_finite : tuple or None
        For a state that became non-finite, the step before, where the
        derivative may show which signal went wrong first.
    exc : Exception or None
        What the right-hand side raised.

    Examples
    --------
    >>> import numpy as np
    >>> from hysteresis_ftc.simulation import Outcome
    >>> done = Outcome(t=np.array([0.0, 1.0]), X=np.zeros((2, 1)), x_end=np.zeros(1))
    >>> done.reason is None, done.Y is None  # a finished segment; simulate computes the outputs
    (True, True)
    """

    t: np.ndarray
    X: np.ndarray
    Y: np.ndarray | None = None
    x_end: np.ndarray | None = None
    reason: str | None = None
    why: str | None = None
    t_reached: float | None = None
    at: tuple[float, np.ndarray] | None = None
    at_finite: tuple[float, np.ndarray] | None = None
    exc: BaseException | None = None


class StepChecks:
    """The guards of an accepted solver step, shared by every driver.

    ``checks(t, y, y_prev, steps)`` returns ``(reason, message)`` for the
    first guard the step ``y`` (the solver's state) trips, else ``None``:
    the number of steps, a finite state within ``state_bound``, the wall
    clock, and the blocks' own ``guards`` on the loop's full state
    (``full(y)``) now and at the previous step (:meth:`start` sets the
    state a segment starts from).

    Examples
    --------
    >>> import numpy as np
    >>> from hysteresis_ftc.simulation import StepChecks
    >>> checks = StepChecks(max_steps=10, state_bound=1.0, deadline=None, timeout=None, guards=[],
    ...                     full=lambda y: y)
    >>> checks(0.1, np.array([0.5]), np.array([0.4]), 1) is None  # the step passes
    True
    >>> checks(0.1, np.array([2.0]), np.array([0.5]), 1)
    ('state_bound', 'a state exceeded state_bound = 1')
    """

    def __init__(self, max_steps: int, state_bound: float, deadline: float | None,
                 timeout: float | None, guards: list[tuple[int, int, Callable[..., Any]]],
                 full: Callable[[np.ndarray], np.ndarray]) -> None:
        self.max_steps, self.state_bound = max_steps, state_bound
        self.deadline, self.timeout = deadline, timeout
        self.guards, self.full = guards, full
        self.x_prev: np.ndarray | None = None

    def start(self, y: np.ndarray) -> None:
        """The solver's state at the start of a segment."""
        self.x_prev = self.full(np.array(y, dtype=float)) if self.guards else None

    def message(self, reason: str) -> str:
        """The message of a stop by ``reason``, the one message of that reason."""
        return stop_message(reason, max_steps=self.max_steps, state_bound=self.state_bound,
                            timeout=self.timeout)

    def __call__(self, t: float, y: np.ndarray, y_prev: np.ndarray,
                 steps: int) -> tuple[str, str] | None:
        reason = None
        if steps > self.max_steps:
            reason = "max_steps"
        elif not np.all(np.isfinite(y)):
            reason = "nonfinite"
        elif not np.max(np.abs(y), initial=0.0) < self.state_bound:
            reason = "state_bound"
        elif self.deadline is not None and time.perf_counter() > self.deadline:
            reason = "timeout"
        if reason is not None:
            return reason, self.message(reason)
        if self.guards:
            x = self.full(y)
            x_prev = x if self.x_prev is None else self.x_prev
            self.x_prev = x
            for first, n, guard in self.guards:
                why = guard(t, x[first:first + n], x_prev[first:first + n])
                if why:
                    return "guard", why
        return None

    def first_trip(self, t: np.ndarray, X: np.ndarray, y_before: np.ndarray | None,
                   *, x_before: np.ndarray | None = None) -> tuple[int, str] | None:
        """``(k, message)`` of the first output time whose state ``X[:, k]`` (full
        states) trips a block guard, the state before the first being
        ``y_before`` (the solver's) or ``x_before`` (the full state); ``None``
        if none does. A guard with a ``first_trip``
        attribute (a vectorised search, as the plant's ``beta`` guard has)
        names its first suspect, which the guard itself then confirms;
        others are called at every output time."""
        if not self.guards or not t.size:
            return None
        if x_before is None:
            x_before = self.full(np.array(y_before, dtype=float))
        found = None
        for first, n, guard in self.guards:
            Xb, xb = X[first:first + n], x_before[first:first + n]
            search = getattr(guard, "first_trip", None)
            k = 0
            while k < t.size and (found is None or k < found[0]):
                if search is not None:
                    hit = search(t[k:], Xb[:, k:], Xb[:, k - 1] if k else xb)
                    if hit is None:
                        break
                    k += hit
                why = guard(t[k], Xb[:, k], Xb[:, k - 1] if k else xb)
                if why:
                    found = (k, why)
                    break
                k += 1
        return found
