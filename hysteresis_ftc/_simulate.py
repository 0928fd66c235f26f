"""Simulation across failure instants, with errors that say where it stopped."""

from __future__ import annotations

import time

import control as ct
import numpy as np
import scipy.integrate

from . import _memory
from ._compile import BACKENDS, CompiledLoop
from ._initial_state import initial_state
from ._meta import block_info
from ._validation import check_int, check_real, fail

__all__ = ["simulate", "SimulationError", "event_times", "check_solver_options"]

_CALLER = "simulate"
_SOLVERS = {name: getattr(scipy.integrate, name)
            for name in ("LSODA", "Radau", "BDF", "RK45", "RK23", "DOP853")}
_METHODS = tuple(_SOLVERS)


class SimulationError(RuntimeError):
    """The integration of a closed loop failed.

    Attributes
    ----------
    t_reached : float
        The last time the solver reached.
    solver_message : str
        The solver's own message.
    response : control.TimeResponseData or None
        The response up to ``t_reached`` on the requested time grid.
    """

    def __init__(self, message, *, t_reached, solver_message, response=None):
        super().__init__(message)
        self.t_reached = t_reached
        self.solver_message = solver_message
        self.response = response


def event_times(system):
    """Instants of the discontinuities recorded by the blocks of ``system``."""
    info = block_info(system)
    times = set(info["events"]) if info is not None else set()
    for sub in getattr(system, "syslist", ()):
        times |= set(event_times(sub))
    return tuple(sorted(times))


def check_horizon(system, t_final):
    """Run the horizon checks the blocks of ``system`` recorded.

    A block whose parameters may leave their domain in time (a drifting
    effectiveness must stay in (0, 1]) records a check of its horizon;
    each raises ``ValueError`` naming what fails and when.
    """
    info = block_info(system)
    for check in (info or {}).get("checks", ()):
        check(t_final)
    for sub in getattr(system, "syslist", ()):
        check_horizon(sub, t_final)


def _response(system, t, y, x, success=True, message=None):
    return ct.TimeResponseData(
        t, y, x, np.zeros((0, t.size)), issiso=False, output_labels=system.output_labels,
        state_labels=system.state_labels, input_labels=[],
        title=f"Response of {system.name}", sysname=system.name,
        success=success, message=message, plot_inputs=False)


def check_solver_options(caller, method, rtol, atol, state_bound, timeout):
    """Validate the solver options shared by the simulators.

    Returns
    -------
    rtol, atol, state_bound, timeout : float (timeout may be None)
    """
    if method not in _METHODS:
        fail(caller, "method", f"one of {list(_METHODS)}", method)
    rtol = check_real(caller, "rtol", rtol, low=0.0, closed="neither")
    atol = check_real(caller, "atol", atol, low=0.0, closed="neither")
    state_bound = check_real(caller, "state_bound", state_bound, low=0.0,
                             closed="neither")
    if timeout is not None:
        timeout = check_real(caller, "timeout", timeout, low=0.0, closed="neither")
    return rtol, atol, state_bound, timeout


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


def _guarded_solver(method, rhs, watch, max_steps, deadline, timeout, state_bound,
                    recorder=None, memory=None):
    """A ``solve_ivp`` method class: ``method`` with the run's guards.

    After every accepted step it checks the number of steps, the state's
    magnitude and the wall clock. A step that exceeds one is still accepted,
    so that ``solve_ivp`` records its output points (a run stopped in its
    first step would otherwise have none, not even ``t0``), and the next
    step ends the integration with the message (status -1). With ``rhs``
    it also evaluates the compiled loop directly: the loop has no input, so
    python-control's per-call input interpolation has nothing to do. With
    ``recorder`` (a :class:`_Recorder`) it records the output times' states.
    With ``memory`` (a :class:`~hysteresis_ftc._memory.MemoryTrack`) it
    hands the track every accepted step, whose memories it then projects
    at their inputs' extrema.
    """
    base = _SOLVERS[method]

    class Guarded(base):
        def __init__(self, fun, t0, y0, t_bound, **options):
            super().__init__(fun if rhs is None else rhs, t0, y0, t_bound, **options)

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
            if watch["why"] is not None:
                return False, watch["why"]
            success, message = super()._step_impl()
            if not success:
                return success, message
            watch["steps"] += 1
            watch["t"] = self.t
            if watch["steps"] > max_steps:
                watch["why"] = (f"more than max_steps = {max_steps} solver steps "
                                "(the loop is too stiff for the method, or its gain "
                                "too large)")
            elif not np.max(np.abs(self.y)) < state_bound:
                watch["why"] = f"a state exceeded state_bound = {state_bound:g}"
            elif deadline is not None and time.perf_counter() > deadline:
                watch["why"] = f"the time limit of {timeout:g} s was reached"
            return True, None

    Guarded.__name__ = f"Guarded{base.__name__}"
    return Guarded


def _plan(system, backend):
    """The compiled plan of ``system`` for ``backend``, built once and kept.

    The default plan is ``system.compiled`` (as :func:`compile_loop` sets
    it); plans for an explicit other back end are kept beside it.
    """
    plan = getattr(system, "compiled", None)
    if plan is not None and backend in ("auto", plan.backend):
        return plan
    loop = system if plan is None else plan.loop
    if not isinstance(loop, ct.InterconnectedSystem):
        return None
    plans = loop.__dict__.setdefault("_hysteresis_ftc_plans", {})
    if backend not in plans:
        plans[backend] = CompiledLoop(loop, backend)
    if plan is None and backend == "auto":
        system.compiled = plans[backend]
    return plans[backend]


def simulate(system, t_final, *, initial=None, n_points=1001, method="LSODA",
             rtol=1e-6, atol=1e-8, max_step=None, state_bound=1e8,
             max_steps=50_000, timeout=120.0, compiled=True, backend="auto",
             jacobian=True):
    """Simulate a closed loop with ``control.input_output_response``.

    The horizon is cut at every failure instant recorded by the blocks, and
    each segment is integrated separately from the state where the previous
    one ended: a failure is a discontinuity that no step-size control should
    have to discover.

    Parameters
    ----------
    system : control.NonlinearIOSystem
        A loop without external inputs, typically from
        :func:`hysteresis_ftc.systems.closed_loop`.
    t_final : float, > 0
        Horizon in seconds.
    initial : dict or array_like, optional
        Initial state, by name (see :func:`initial_state`) or as a full
        vector; by default the blocks' own initial values.
    n_points : int, >= 2, default=1001
        Number of equally spaced output points on ``[0, t_final]``.
    method : str, default="LSODA"
        A ``scipy.integrate.solve_ivp`` method. LSODA switches to a stiff
        method by itself, which the high-gain terms of (8) call for.
    rtol, atol : float, > 0
        Solver tolerances.
    max_step : float, > 0, optional
        Largest step; unbounded by default.
    state_bound : float, > 0, default=1e8
        The run stops with :class:`SimulationError` when any state exceeds it
        in magnitude (a finite escape or a diverging gain).
    max_steps : int, >= 1, default=50000
        Limit on the solver's accepted steps over the whole horizon (the
        paper's 10 s cases take about 6000 with LSODA). A run that needs more
        has stalled, as under the literal gain (NOTES.md item 3), and stops
        with :class:`SimulationError` instead of grinding on.
    timeout : float, > 0 or None, default=120.0
        Wall-clock limit in seconds, a second guard against hanging.
    compiled : bool, default=True
        Integrate the loop compiled by :func:`hysteresis_ftc.compile_loop`
        (same trajectories, a fraction of the cost) and compute the outputs
        in one vectorised call after the solve. ``False`` integrates
        ``system`` itself, through python-control's own evaluation.
    backend : {"auto", "numba", "python"}, default="auto"
        The compiled loop's back end (see :func:`hysteresis_ftc.compile_loop`):
        ``"auto"`` is numba when it is installed and every block is
        symbolic. Only with ``compiled``.
    jacobian : bool, default=True
        Give the implicit methods (LSODA, Radau, BDF) the loop's Jacobian
        (assembled from the blocks' symbolic Jacobians with the ``"python"``
        back end, forward differences in compiled code with ``"numba"``)
        instead of letting them estimate it column by column through
        Python calls. Only with ``compiled``.

    Returns
    -------
    control.TimeResponseData
        Outputs and states on the grid, indexable by name
        (``response.outputs["y"]``).

    Raises
    ------
    SimulationError
        When the solver fails, a state exceeds ``state_bound`` or the time
        limit is reached; it carries the time reached, the solver's message
        and the response so far.
    """
    if not isinstance(system, ct.NonlinearIOSystem):
        fail(_CALLER, "system", "a control.NonlinearIOSystem", system, TypeError)
    if system.ninputs:
        fail(_CALLER, "system", "a system without external inputs (a closed loop)",
             system)
    t_final = check_real(_CALLER, "t_final", t_final, low=0.0, closed="neither")
    n_points = check_int(_CALLER, "n_points", n_points, low=2)
    rtol, atol, state_bound, timeout = check_solver_options(
        _CALLER, method, rtol, atol, state_bound, timeout)
    if initial is None or isinstance(initial, dict):
        x = initial_state(system, initial)
    else:
        x = np.asarray(initial, dtype=float).reshape(-1)
        if x.size != system.nstates or not np.all(np.isfinite(x)):
            fail(_CALLER, "initial", f"a dict of state names or {system.nstates} "
                 "finite floats", initial)

    max_steps = check_int(_CALLER, "max_steps", max_steps, low=1)
    if backend not in BACKENDS:
        fail(_CALLER, "backend", f"one of {list(BACKENDS)}", backend)
    plan = _plan(system, backend) if compiled else None
    kwargs = dict(rtol=rtol, atol=atol)
    memory = None
    if plan is not None and plan.events is not None:
        memory = _memory.MemoryTrack(plan, system.nstates)
    elif _has_memory(system):
        fail(_CALLER, "compiled", "True for a loop with memory blocks (a "
             "Prandtl-Ishlinskii actuator): their memories are carried by the "
             "compiled loop", compiled)
    if plan is not None:
        labels = list(system.state_labels)
        target = ct.nlsys(_unused_update, None, inputs=0, name=system.name,
                          states=labels if memory is None else memory.labels(labels))
        if jacobian and plan.jacobian is not None and method in ("LSODA", "Radau", "BDF"):
            kwargs["jac"] = plan.jacobian if memory is None else memory.jacobian
        # what the blocks compile lazily (a symbolic Jacobian takes seconds),
        # compiled here, before the clock of ``timeout`` starts
        plan.rhs(0.0, x)
        if "jac" in kwargs:
            plan.jacobian(0.0, x)
    else:
        target = system
    deadline = None if timeout is None else time.perf_counter() + timeout
    watch = dict(steps=0, why=None, t=0.0)
    recorder = None if plan is None else _Recorder()
    rhs = None if plan is None else plan.rhs if memory is None else memory.rhs
    kwargs["method"] = _guarded_solver(
        method, rhs, watch, max_steps, deadline, timeout, state_bound, recorder, memory)
    if max_step is not None:
        kwargs["max_step"] = check_real(_CALLER, "max_step", max_step, low=0.0,
                                        closed="neither")
    check_horizon(system, t_final)
    run = dict(system=system, target=target, kwargs=kwargs, watch=watch,
               recorder=recorder, plan=plan, method=method, t_final=t_final,
               memory=memory)
    grid = np.linspace(0.0, t_final, n_points)
    cuts = [e for e in event_times(system) if 0.0 < e < t_final]
    bounds = [0.0, *cuts, t_final]
    ts, ys, xs = [], [], []
    for k in range(len(bounds) - 1):
        t0, t1 = bounds[k], bounds[k + 1]
        last = k == len(bounds) - 2
        keep = grid[(grid >= t0) & ((grid <= t1) if last else (grid < t1))]
        x = _segment(run, t0, t1, keep, x, ts, ys, xs)
    return _assemble(system, plan, ts, ys, xs)


def _has_memory(system):
    from ._kernel import kernel_of

    return any(kernel_of(s).event is not None for s in getattr(system, "syslist", ()))


def _segment(run, t0, t1, keep, x, ts, ys, xs):
    """Integrate ``[t0, t1]`` from ``x``; the state at ``t1``.

    Appends the states (and, without a compiled plan, the outputs) at the
    grid points ``keep`` to ``ts``, ``xs``, ``ys``. Raises
    :class:`SimulationError` when the solver or a guard stops the run.
    """
    system, watch, recorder, plan = run["system"], run["watch"], run["recorder"], run["plan"]
    memory = run["memory"]
    y = x if memory is None else memory.start(t0, x)
    times = np.unique(np.r_[t0, keep, t1])
    if recorder is None:
        resp = ct.input_output_response(
            run["target"], times, np.zeros((0, times.size)), y, ignore_errors=True,
            solve_ivp_kwargs=run["kwargs"], squeeze=False)
        t_seg, X_seg = resp.time, np.asarray(resp.states)
    else:
        recorder.start(times)
        resp = ct.input_output_response(
            run["target"], np.array([t0, t1]), np.zeros((0, 2)), y, ignore_errors=True,
            solve_ivp_kwargs=run["kwargs"], squeeze=False)
        t_seg, X_seg = recorder.result(len(y))
        if memory is not None:
            X_seg = memory.states(t_seg, X_seg)
    ok = np.isin(t_seg, keep)
    ts.append(t_seg[ok])
    xs.append(X_seg[:, ok])
    ys.append(np.asarray(resp.outputs)[:, ok] if plan is None else None)
    if not resp.success or t_seg.size < times.size or watch["why"] is not None:
        t_reached = float(max(watch["t"], t_seg[-1] if t_seg.size else t0))
        why = watch["why"] or str(resp.message).removeprefix("solve_ivp failed: ")
        partial = _assemble(system, plan, ts, ys, xs, success=False, message=why)
        raise SimulationError(
            f"Simulation of {system.name} stopped at t = {t_reached:.6g} s "
            f"of {run['t_final']:g} s ({run['method']}): {why}", t_reached=t_reached,
            solver_message=why, response=partial)
    return X_seg[:, -1]


def _assemble(system, plan, ts, ys, xs, success=True, message=None):
    t, X = np.concatenate(ts), np.hstack(xs)
    if plan is None:
        Y = np.hstack(ys)
    elif t.size:
        Y = plan.outputs_vectorized(t, X)
    else:
        Y = np.zeros((system.noutputs, 0))
    return _response(system, t, Y, X, success=success, message=message)
