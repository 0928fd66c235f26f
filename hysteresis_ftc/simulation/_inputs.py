"""The input signals of :func:`~hysteresis_ftc.simulate`, as a source block.

python-control's ``input_output_response(sys, T, U)`` drives a system with
inputs by an array ``U`` on the time grid ``T``, interpolated linearly
between its points. :func:`~hysteresis_ftc.simulate` takes the same arrays,
and also functions of time and sympy expressions of ``t``, and turns them
into one *source* block wired in front of the system's inputs: the loop it
integrates then has no external input, so that the compiled evaluation,
the drivers, the guards and the memories of a Prandtl-Ishlinskii block
serve an open-loop system exactly as they serve a closed loop. Expressions
(and constants) make a symbolic source, compiled with the rest of the loop
(``backend="numba"``); arrays and functions a source of Python callables
(the ``"python"`` back end).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import control as ct
import numpy as np
import sympy as sp

from .. import blocks
from ..declare import Kernel, Stage, attach, block_info, fail

__all__ = ["InputSignals", "driven"]

_CALLER = "simulate"


@dataclass(frozen=True)
class InputSignals:
    """The input signals of one simulation.

    Attributes
    ----------
    labels : list of str
        The system's input names, in order.
    source : control.NonlinearIOSystem
        The source block that gives them.
    grid : numpy.ndarray or None
        For inputs given as an array, the times of its columns (the
        solver's steps are kept no longer than their spacing in a loop with
        memory blocks).
    """

    labels: list
    source: ct.NonlinearIOSystem
    grid: np.ndarray | None = None

    def values(self, t: np.ndarray) -> np.ndarray:
        """The inputs at the times ``t``, shape ``(ninputs, len(t))``."""
        t = np.asarray(t, dtype=float)
        record = block_info(self.source)
        kernel = record.kernel if record is not None else None
        stage = kernel.stages[0] if kernel is not None else None
        if stage is not None and stage.vfn is not None and t.size:
            rows = stage.vfn(t, [], [])
            return np.array([np.broadcast_to(np.asarray(r, dtype=float), t.shape)
                             for r in rows])
        out = self.source._out
        return np.array([out(tk, np.zeros(0), np.zeros(0)) for tk in t]
                        ).T.reshape(len(self.labels), t.size)


def _entry_of(label, value, grid, n_grid):
    """One input's signal: ``("expr", expression)``, ``("array", values)`` or
    ``("call", function)``."""
    where = f"inputs[{label!r}]"
    if isinstance(value, sp.Basic):
        expr = sp.sympify(value)
        stray = [s for s in expr.free_symbols if getattr(s, "name", None) != "t"]
        if stray:
            fail(_CALLER, "inputs", f"signals whose expressions are of t only ({where} "
                 f"uses {sorted(map(str, stray))})", value)
        if expr.has(sp.nan, sp.oo, -sp.oo, sp.zoo):
            fail(_CALLER, "inputs", f"finite signals ({where} is not)", value)
        t = sp.Symbol("t")
        return "expr", expr.xreplace({s: t for s in expr.free_symbols})
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        if not np.isfinite(float(value)):
            fail(_CALLER, "inputs", f"finite signals ({where} is {value!r})", value)
        return "expr", sp.Float(float(value))
    if callable(value):
        return "call", value
    if isinstance(value, (str, bytes)) or not np.iterable(value):
        fail(_CALLER, "inputs", "for each input a number, a sympy expression of t, a "
             f"function of t or an array on the time grid ({where} is neither)", value,
             TypeError)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        fail(_CALLER, "inputs", f"for each input an array of floats ({where} is not)",
             value, TypeError)
    if arr.shape != (n_grid,):
        fail(_CALLER, "inputs", f"for each input {n_grid} values, one per time of the "
             f"grid ({where} has shape {arr.shape})", value)
    if not np.all(np.isfinite(arr)):
        fail(_CALLER, "inputs", f"finite signals ({where} is not)", value)
    return "array", arr


def _entries(system, inputs, grid):
    """The signal of each input of ``system``, by the rules of :func:`driven`."""
    labels = list(system.input_labels)
    m, n_grid = len(labels), grid.size
    if isinstance(inputs, dict):
        stray = [k for k in inputs if k not in labels]
        missing = [k for k in labels if k not in inputs]
        if stray or missing:
            fail(_CALLER, "inputs", f"a dict with one signal per input of {system.name} "
                 f"{labels}" + (f" (unknown: {stray})" if stray else "")
                 + (f" (missing: {missing})" if missing else ""), inputs)
        return [_entry_of(k, inputs[k], grid, n_grid) for k in labels]
    if isinstance(inputs, np.ndarray) or (
            isinstance(inputs, (list, tuple)) and len(inputs) == n_grid and m == 1
            and all(isinstance(v, numbers.Real) for v in inputs)):
        try:
            arr = np.asarray(inputs, dtype=float)
        except (TypeError, ValueError):
            fail(_CALLER, "inputs", "an array of floats", inputs, TypeError)
        if arr.ndim == 1 and m == 1:
            arr = arr.reshape(1, -1)
        if arr.shape != (m, n_grid):
            fail(_CALLER, "inputs", f"an array of shape ({m}, {n_grid}): one row per "
                 f"input of {system.name} {labels}, one column per time of the grid"
                 + (" (give input_times for another grid)" if arr.ndim == 2
                    and arr.shape[0] == m else ""), f"an array of shape {arr.shape}")
        return [_entry_of(k, row, grid, n_grid) for k, row in zip(labels, arr)]
    if isinstance(inputs, (list, tuple)):
        if len(inputs) != m:
            fail(_CALLER, "inputs", f"a sequence of {m} signals, one per input of "
                 f"{system.name} {labels}", f"a sequence of {len(inputs)}")
        return [_entry_of(k, v, grid, n_grid) for k, v in zip(labels, inputs)]
    if callable(inputs) and not isinstance(inputs, sp.Basic):
        return [("all", inputs)]
    if m == 1 or isinstance(inputs, numbers.Real):
        return [_entry_of(k, inputs, grid, n_grid) for k in labels]
    fail(_CALLER, "inputs", f"the signals of the {m} inputs {labels} of {system.name}: an "
         "array, a function of t, or a sequence or dict of numbers, expressions of t, "
         "functions of t or arrays", inputs, TypeError)


def _source(entries, labels, grid, name):
    """The source block of ``entries``: symbolic if every entry is an expression."""
    if all(kind == "expr" for kind, _ in entries):
        return blocks.equations_block(name=name, outputs=dict(zip(labels, (e for _, e in
                                                                          entries))),
                                      t=sp.Symbol("t"))
    m = len(labels)

    def checked(values, t):
        out = np.asarray(values, dtype=float).reshape(-1)
        if out.size != m:
            fail(_CALLER, "inputs", f"a function of t that returns {m} values, one per "
                 f"input {labels}", f"{out.size} values at t = {t:g}")
        return out

    if entries[0][0] == "all":
        fn = entries[0][1]

        def scalar(t, xs, us):
            return checked(fn(t), t).tolist()

        vector = None
    else:
        pieces = []
        for kind, value in entries:
            if kind == "expr":
                f = sp.lambdify([sp.Symbol("t")], value, modules="numpy")
                pieces.append(lambda t, f=f: float(f(t)))
            elif kind == "array":
                pieces.append(lambda t, v=value: float(np.interp(t, grid, v)))
            else:
                pieces.append(lambda t, f=value: float(np.asarray(f(t), dtype=float)))

        def scalar(t, xs, us):
            return [p(t) for p in pieces]

        vector = None
        if all(kind != "call" for kind, _ in entries):
            vpieces = []
            for kind, value in entries:
                if kind == "expr":
                    f = sp.lambdify([sp.Symbol("t")], value, modules="numpy")
                    vpieces.append(lambda t, f=f: np.broadcast_to(f(t), np.shape(t)))
                else:
                    vpieces.append(lambda t, v=value: np.interp(t, grid, v))

            def vector(t, xs, us):
                return [p(t) for p in vpieces]

    def output(t, x, u, params):
        return np.array(scalar(t, (), ()), dtype=float)

    if any(kind in ("all", "call") for kind, _ in entries):
        scalar(float(grid[0]), (), ())  # a function of the wrong shape fails here, plainly
    sys = ct.nlsys(None, output, name=name, inputs=0, outputs=list(labels))
    kernel = Kernel(stages=(Stage(tuple(range(m)), (), scalar, vector),), name=name)
    return attach(sys, factory="simulate inputs", kernel=kernel)


def _unique_name(system):
    taken = {s.name for s in getattr(system, "syslist", ())} | {system.name}
    name = "inputs"
    while name in taken:
        name = f"_{name}"
    return name


def driven(system, inputs, grid, *, input_times=None):
    """A loop without inputs: ``system`` driven by the signals ``inputs``.

    Parameters
    ----------
    system : control.NonlinearIOSystem
        A block or an interconnection with inputs.
    inputs : array_like, callable, sympy expression, sequence or dict
        The signals, as :func:`~hysteresis_ftc.simulate` documents them.
    grid : numpy.ndarray
        The output times of the simulation.
    input_times : array_like, optional
        The times of the columns of an array of inputs (default ``grid``).

    Returns
    -------
    loop : control.InterconnectedSystem
        The source and the blocks of ``system`` (an interconnection is
        flattened), with the name, outputs and states of ``system``.
    signals : InputSignals
    """
    times = grid
    if input_times is not None:
        try:
            times = np.asarray(input_times, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            fail(_CALLER, "input_times", "a sequence of increasing floats", input_times,
                 TypeError)
        if (times.size < 2 or not np.all(np.isfinite(times))
                or np.any(np.diff(times) <= 0)):
            fail(_CALLER, "input_times", "at least 2 finite, strictly increasing times",
                 input_times)
        if times[0] > grid[0] or times[-1] < grid[-1]:
            fail(_CALLER, "input_times", f"times that cover the horizon [{grid[0]:g}, "
                 f"{grid[-1]:g}]", f"[{times[0]:g}, {times[-1]:g}]")
    entries = _entries(system, inputs, times)
    labels = list(system.input_labels)
    has_array = any(kind == "array" for kind, _ in entries)
    if input_times is not None and not has_array:
        fail(_CALLER, "input_times", "None unless the inputs are given as arrays",
             input_times)
    source = _source(entries, labels, times, _unique_name(system))
    m = len(labels)
    if isinstance(system, ct.InterconnectedSystem):
        subs = list(system.syslist)
        C, B, out_map = system.connect_map, system.input_map, system.output_map
        ny = sum(s.noutputs for s in subs)
    else:
        subs = [system]
        ny = system.noutputs
        C, B = np.zeros((m, ny)), np.eye(m)
        out_map = np.hstack([np.eye(ny), np.zeros((ny, m))])
    loop = ct.InterconnectedSystem(
        [source, *subs], inputs=[], outputs=list(system.output_labels),
        states=list(system.state_labels), name=system.name, params=system.params)
    loop.set_connect_map(np.hstack([B, C]))
    loop.set_output_map(np.hstack([np.zeros((out_map.shape[0], m)), out_map[:, :ny],
                                   out_map[:, ny:]]))
    record = block_info(system)
    if record is not None and isinstance(system, ct.InterconnectedSystem):
        attach(loop, factory=record.factory, params=record.params, x0=record.x0,
               events=record.events, checks=record.checks, guards=record.guards)
    return loop, InputSignals(labels, source, times if has_array else None)
