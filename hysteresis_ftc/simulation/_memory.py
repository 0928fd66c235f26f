"""The memories of a loop's memory blocks, carried along a simulation.

A block with a *memory* (the plays of a Prandtl-Ishlinskii actuator, see
:class:`~hysteresis_ftc.declare._kernel.Kernel`) holds states that do not move
between the reversals of its input and take a new value at each reversal.
Integrated as states of zero rate they would force the solver to restart
at every reversal, and in a high-gain loop a restart perturbs the command
by more than its own motion near a reversal, which then reverses again.
:class:`MemoryTrack` therefore holds the memories beside the solver: the
solver integrates the other states, with the memories held in the
right-hand side, and after every accepted step the track follows each
memory block's input over the step's interpolant, finds its extrema, and
projects the memories at each one in turn. Between two extrema every input
is monotone, so each projection is exact; the rest of the step used the
memories of its start, whose outputs agree with the projected ones up to
the input's motion since the extremum, a second-order quantity. Nothing in
the loop changes value at a projection: the memories only decide which way
the plays move next.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.optimize

__all__ = ["MemoryTrack", "SAMPLES"]

#: Points inside each step where the inputs are sampled for extrema.
SAMPLES = 4


class MemoryTrack:
    """The memories of one simulation, beside the solver's states.

    Parameters
    ----------
    plan : CompiledLoop
        With ``events`` (the memory blocks' inputs), ``memory`` (the state
        with every memory projected) and ``memory_index``.
    n_states : int
        The loop's number of states.

    Examples
    --------
    >>> from hysteresis_ftc import blocks, initial_state
    >>> from hysteresis_ftc.codegen import CompiledLoop
    >>> from hysteresis_ftc.simulation import MemoryTrack
    >>> from hysteresis_ftc.systems import paper
    >>> actuators = [blocks.prandtl_ishlinskii_actuator(name=f"actuator{j}", p0=0.5,
    ...                                                 thresholds=[0.5, 1.5], weights=[0.25, 0.25])
    ...              for j in (1, 2)]
    >>> loop = paper.closed_loop_case(1, actuators=actuators)
    >>> track = MemoryTrack(CompiledLoop(loop, "python"), loop.nstates)
    >>> [loop.state_labels[i] for i in track.index]  # the plays, held beside the solver
    ['actuator1_w[0]', 'actuator1_w[1]', 'actuator2_w[0]', 'actuator2_w[1]']
    >>> track.start(0.0, initial_state(loop)).shape, loop.nstates  # the solver integrates the rest
    ((6,), 10)
    """

    def __init__(self, plan: Any, n_states: int) -> None:
        self.plan = plan
        self.index = np.asarray(plan.memory_index, dtype=int)
        self.keep = np.setdiff1d(np.arange(n_states), self.index)
        self.n = n_states
        # with only memories, the solver integrates a state that never moves,
        # so that it still takes steps (no longer than its max_step)
        self.idle = self.keep.size == 0
        self.values: np.ndarray | None = None
        self.history: list[tuple[float, np.ndarray]] = []  # (instant, memories from then)
        # (time, inputs, interpolant) of the last step's last inner sample
        self.last: tuple[float, np.ndarray, Callable[[float], np.ndarray]] | None = None

    # -- the solver's view ----------------------------------------------------
    def full(self, y: np.ndarray) -> np.ndarray:
        """The loop's state from the solver's ``y`` and the memories."""
        x = np.empty(self.n)
        if not self.idle:
            x[self.keep] = y
        x[self.index] = self.values
        return x

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        if self.idle:
            return np.zeros(1)
        return self.plan.rhs(t, self.full(y))[self.keep]

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        if self.idle:
            return np.zeros((1, 1))
        return self.plan.jacobian(t, self.full(y))[np.ix_(self.keep, self.keep)]

    def labels(self, labels: list[str]) -> list[str]:
        """The solver's state labels."""
        return ["_idle"] if self.idle else [labels[i] for i in self.keep]

    # -- the memories -----------------------------------------------------------
    def start(self, t: float, x: np.ndarray) -> np.ndarray:
        """Project the memories at ``t`` (a segment's start); the solver's ``y``."""
        x = np.asarray(self.plan.memory(t, np.asarray(x, dtype=float)), dtype=float)
        self.values = x[self.index].copy()
        self.history.append((t, self.values.copy()))
        self.last = None
        return np.zeros(1) if self.idle else x[self.keep]

    def step(self, t0: float, t1: float, sol: Callable[[float], np.ndarray]) -> None:
        """Follow the inputs over an accepted step; project at their extrema."""
        times = np.linspace(t0, t1, SAMPLES + 2)
        values = np.array([self._inputs(s, sol(s)) for s in times])
        before = self.last
        seq = values if before is None else np.vstack([before[1], values])
        head = 0 if before is None else 1
        self.last = (times[-2], values[-2], sol)
        found = []
        for i in range(values.shape[1]):
            d = np.diff(seq[:, i])
            for k in (np.flatnonzero(d[:-1] * d[1:] < 0.0) + 1 - head).tolist():
                sign = 1.0 if d[k - 1 + head] > 0 else -1.0  # a maximum or a minimum
                pieces = [(times[max(k - 1, 0)], times[k + 1], sol)]
                if k == 0 and before is not None:  # the turn may end the last step
                    pieces.append((before[0], t0, before[2]))
                found.append(self._extremum(i, sign, pieces))
        for tk, sk in sorted(found, key=lambda f: f[0]):
            x = self.plan.memory(tk, self.full(sk(tk)))
            self.values = np.asarray(x, dtype=float)[self.index].copy()
            self.history.append((tk, self.values.copy()))

    def _extremum(self, i, sign, pieces):
        """``(instant, interpolant)`` of input ``i``'s extremum over ``pieces``."""
        best = None
        for a, b, sol in pieces:
            res = scipy.optimize.minimize_scalar(
                lambda s, sol=sol: -sign * self._inputs(s, sol(s))[i], bounds=(a, b),
                method="bounded", options={"xatol": 1e-12 * max(1.0, abs(b))})
            if best is None or res.fun < best[0]:
                best = (res.fun, float(res.x), sol)
        return best[1], best[2]

    def _inputs(self, t, y):
        return np.asarray(self.plan.events(t, self.full(y)), dtype=float)

    def states(self, times: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """The loop's states at ``times`` from the solver's states ``Y``."""
        X = np.empty((self.n, len(times)))
        if not self.idle:
            X[self.keep] = Y
        instants = np.array([h[0] for h in self.history])
        for j, t in enumerate(times):
            k = max(int(np.searchsorted(instants, t, side="right")) - 1, 0)
            X[self.index, j] = self.history[k][1]
        return X
