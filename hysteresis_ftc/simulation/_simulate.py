"""Simulation across failure instants, with errors that say where it stopped.

:func:`simulate` checks its arguments, compiles the loop (once, kept in
its record), chooses a driver (:mod:`~hysteresis_ftc.simulation.drivers`)
and integrates the horizon segment by segment across the instants its
blocks declare; whatever the driver, a run that stops raises
:class:`~hysteresis_ftc.SimulationError` with the response so far, the
reason, and the block and signal at fault.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import control as ct
import numpy as np

from ..codegen import BACKENDS, CompiledLoop, first_nonfinite
from ..declare import block_info, check_int, check_real, fail, with_params
from ..errors import SimulationError
from . import _inputs, _memory, drivers
from ._budget import available_memory, format_bytes, grid_bytes
from ._initial_state import initial_state
from ._run import Run, StepChecks
from ._solver_names import DRIVERS, METHODS, method_conflict

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Callable, Mapping, Sequence

    import sympy as sp
    from numpy.typing import ArrayLike

__all__ = ["simulate", "SimulationError", "event_times", "check_solver_options",
           "check_run_options", "check_horizon"]

_CALLER = "simulate"
_METHODS = METHODS


def event_times(system: ct.InputOutputSystem) -> tuple[float, ...]:
    """Instants of the discontinuities recorded by the blocks of ``system``.

    Examples
    --------
    >>> from hysteresis_ftc.simulation import event_times
    >>> from hysteresis_ftc.systems import paper
    >>> event_times(paper.closed_loop_case(3))  # the two failure instants
    (3.0, 6.0)
    """
    info = block_info(system)
    times = set(info.events) if info is not None else set()
    for sub in getattr(system, "syslist", ()):
        times |= set(event_times(sub))
    return tuple(sorted(times))


def check_horizon(system: ct.InputOutputSystem, t_final: float) -> None:
    """Run the horizon checks the blocks of ``system`` recorded.

    A block whose parameters may leave their domain in time (a drifting
    effectiveness must stay in (0, 1]) records a check of its horizon;
    each raises ``ValueError`` naming what fails and when.

    Examples
    --------
    >>> from hysteresis_ftc.simulation import check_horizon
    >>> from hysteresis_ftc.systems import paper
    >>> check_horizon(paper.closed_loop_case(3), 10.0) is None  # no block refuses 10 s
    True
    """
    info = block_info(system)
    for check in (info.checks if info is not None else ()):
        check(t_final)
    for sub in getattr(system, "syslist", ()):
        check_horizon(sub, t_final)


def _response(system, t, y, x, success=True, message=None, inputs=None):
    if inputs is None:
        u, labels = np.zeros((0, t.size)), []
    else:
        u, labels = inputs.values(t), list(inputs.labels)
    return ct.TimeResponseData(
        t, y, x, u, issiso=False, output_labels=system.output_labels,
        state_labels=system.state_labels, input_labels=labels,
        title=f"Response of {system.name}", sysname=system.name,
        success=success, message=message, plot_inputs=inputs is not None)


def check_solver_options(caller: str, method: str | None, rtol: float, atol: float,
                         state_bound: float, timeout: float | None
                         ) -> tuple[float, float, float, float | None]:
    """Validate the solver options shared by the simulators.

    Returns
    -------
    rtol, atol, state_bound, timeout : float (timeout may be None)

    Examples
    --------
    >>> from hysteresis_ftc.simulation import check_solver_options
    >>> check_solver_options("demo", "RK45", 1e-6, 1e-8, 1e8, 60.0)
    (1e-06, 1e-08, 100000000.0, 60.0)
    >>> check_solver_options("demo", "Euler", 1e-6, 1e-8, 1e8, 60.0)
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'method' parameter of demo must be one of
    ['RK4', ...]. Got 'Euler' instead.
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


def _check_flag(caller, name, value):
    """``value`` as a bool; only ``True`` and ``False`` (numpy's too) are flags."""
    if not isinstance(value, (bool, np.bool_)):
        fail(caller, name, "True or False", value, TypeError)
    return bool(value)


def _check_positive_or_inf(caller, name, value):
    """A float > 0, where ``inf`` (no bound) is allowed."""
    if isinstance(value, (float, np.floating)) and value == math.inf:
        return math.inf
    return check_real(caller, name, value, low=0.0, closed="neither")


#: An output grid this small fits on any machine: its memory is not read.
_SMALL_GRID = 32 * 2**20


def _check_points(caller, n_points, n_signals):
    """``n_points`` as an int >= 2 whose output grid fits in the memory available."""
    n_points = check_int(caller, "n_points", n_points, low=2)
    if n_signals is None:
        return n_points
    need = grid_bytes(n_points, n_signals)
    avail = available_memory() if need > _SMALL_GRID else None
    if avail is not None and need > avail:
        most = max(2, avail // grid_bytes(1, n_signals))
        fail(caller, "n_points", f"an integer >= 2 whose output grid fits in memory: at "
             f"most {most:,} points of {n_signals} signals on this machine "
             f"({format_bytes(avail)} available; these would take {format_bytes(need)})",
             n_points)
    return n_points


def check_run_options(caller: str, *, t_final: Any, n_points: Any = 1001,
                      method: Any = None, rtol: Any = 1e-6, atol: Any = 1e-8,
                      max_step: Any = None, state_bound: Any = 1e8,
                      max_steps: Any = 50_000, timeout: Any = 120.0, compiled: Any = True,
                      backend: Any = "auto", jacobian: Any = True, driver: Any = "auto",
                      n_signals: int | None = None) -> dict[str, Any]:
    """Check the keywords of :func:`~hysteresis_ftc.simulate` for their kind and domain.

    The one statement of :func:`~hysteresis_ftc.simulate`'s argument checks, which a study
    also runs on its solver options before any run (so that a study file's
    ``method = "RK4"`` without ``max_step`` is refused when it is read).

    Parameters
    ----------
    caller : str
        The function named in the messages (``"simulate"``).
    t_final, n_points, method, rtol, atol, max_step, state_bound, max_steps,
    timeout, compiled, backend, jacobian, driver
        As :func:`~hysteresis_ftc.simulate` takes them.
    n_signals : int, optional
        The outputs and states of the loop: with it, ``n_points`` must leave
        an output grid that fits in the memory available
        (:func:`~hysteresis_ftc.simulation.available_memory`).

    Returns
    -------
    dict
        The keywords, normalised: floats, ``max_step`` and ``timeout`` of
        ``inf`` as ``None`` (no bound).

    Raises
    ------
    TypeError, ValueError
        Naming the parameter, the caller, the domain and the value.

    Examples
    --------
    >>> from hysteresis_ftc.simulation import check_run_options
    >>> options = check_run_options("demo", t_final=5, n_points=101)
    >>> options["t_final"], options["n_points"], options["driver"]
    (5.0, 101, 'auto')
    >>> check_run_options("demo", t_final=5.0, method="RK4")
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'max_step' parameter of demo must be the fixed step (a
    finite float > 0) with method='RK4'. Got None instead.
    """
    t_final = check_real(caller, "t_final", t_final, low=0.0, closed="neither")
    n_points = _check_points(caller, n_points, n_signals)
    if not isinstance(driver, str) or driver not in DRIVERS:
        fail(caller, "driver", f"one of {list(DRIVERS)}", driver)
    if method is not None and (not isinstance(method, str) or method not in _METHODS):
        fail(caller, "method", f"None or one of {list(_METHODS)}", method)
    why = method_conflict(driver, method)
    if why:
        expected = ("None" if not drivers.DRIVERS[driver].methods
                    else f"one of {list(drivers.DRIVERS[driver].methods)}")
        fail(caller, "method", f"{expected} with driver={driver!r} ({why})", method)
    if timeout is not None:
        timeout = _check_positive_or_inf(caller, "timeout", timeout)
        timeout = None if timeout == math.inf else timeout
    rtol, atol, _, _ = check_solver_options(caller, "LSODA" if method is None else method,
                                            rtol, atol, 1.0, None)
    state_bound = _check_positive_or_inf(caller, "state_bound", state_bound)
    max_steps = check_int(caller, "max_steps", max_steps, low=1)
    given_step = max_step
    if max_step is not None:
        max_step = _check_positive_or_inf(caller, "max_step", max_step)
        max_step = None if max_step == math.inf else max_step
    if method == "RK4" and max_step is None:
        fail(caller, "max_step", "the fixed step (a finite float > 0) with method='RK4'",
             given_step)
    compiled = _check_flag(caller, "compiled", compiled)
    jacobian = _check_flag(caller, "jacobian", jacobian)
    if not isinstance(backend, str) or backend not in BACKENDS:
        fail(caller, "backend", f"one of {list(BACKENDS)}", backend)
    return dict(t_final=t_final, n_points=n_points, method=method, rtol=rtol, atol=atol,
                max_step=max_step, state_bound=state_bound, max_steps=max_steps,
                timeout=timeout, compiled=compiled, backend=backend, jacobian=jacobian,
                driver=driver)


def _initial_vector(system, initial):
    """The initial state of ``system`` from simulate's ``initial``."""
    if initial is None or isinstance(initial, dict):
        try:
            return initial_state(system, initial)
        except (TypeError, ValueError) as exc:  # initial_state's own message, renamed
            if hasattr(exc, "renamed"):
                raise exc.renamed(_CALLER, "initial") from exc
            message = str(exc).replace(f"'values' parameter of {initial_state.__name__}",
                                       f"'initial' parameter of {_CALLER}")
            raise type(exc)(message) from exc
    expected = f"a dict of state names or {system.nstates} finite floats"
    if isinstance(initial, (str, bytes)) or not np.iterable(initial):
        fail(_CALLER, "initial", expected, initial, TypeError)
    try:
        x = np.asarray(initial, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        fail(_CALLER, "initial", expected, initial, TypeError)
    if x.size != system.nstates or not np.all(np.isfinite(x)):
        fail(_CALLER, "initial", expected, initial)
    return x


def _guards(system, offset=0):
    """``[(first state, number of states, guard), ...]`` recorded by the blocks."""
    out = []
    info = block_info(system)
    for guard in (info.guards if info is not None else ()):
        out.append((offset, system.nstates, guard))
    for sub in getattr(system, "syslist", ()):
        out += _guards(sub, offset)
        offset += sub.nstates
    return out


def _state_owner(system, k):
    """``(block, state)`` names of state ``k`` of ``system``."""
    offset = 0
    for sub in getattr(system, "syslist", ()):
        if k < offset + sub.nstates:
            return sub.name, sub.state_labels[k - offset]
        offset += sub.nstates
    return system.name, system.state_labels[k]


def _where(system, plan, t, x, exc=None):
    """``(block, signal, text)`` locating a failure at ``(t, x)``, or Nones.

    For a state that is already non-finite, the first such state; else the
    first block signal that raises or turns non-finite when the loop is
    evaluated at ``(t, x)`` one stage at a time.
    """
    if x is None:
        return None, None, ""
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        block, state = _state_owner(system, int(np.flatnonzero(~np.isfinite(x))[0]))
        return block, state, f" (first non-finite: the state {state!r} of block {block!r})"
    if plan is None:
        try:
            plan = CompiledLoop(system, "python") if isinstance(
                system, ct.InterconnectedSystem) else None
        except Exception:  # noqa: BLE001 - only used to locate the failure
            plan = None
    try:
        found = None if plan is None else first_nonfinite(plan, t, x)
    except Exception:  # noqa: BLE001
        found = None
    if found is None:
        return None, None, ""
    block, signal, raised = found
    if raised is not None and exc is not None:
        return block, signal, f" in block {block!r}, computing {signal}"
    if raised is not None:
        return block, signal, (f" (block {block!r} raises {type(raised).__name__}: "
                               f"{raised} computing {signal} there)")
    return block, signal, f" (first non-finite: the signal {signal!r} of block {block!r})"


def _plan(system, backend):
    """The compiled plan of ``system`` for ``backend``, built once and kept.

    A system from :func:`~hysteresis_ftc.compile_loop` carries its plan
    (``system.compiled``); a loop of this package keeps the plans made for
    it in its record (:attr:`~hysteresis_ftc.declare.BlockRecord.plans`),
    one per back end; a foreign interconnection is compiled at every call
    (its evaluation order and generated source are cached by structure).
    """
    plan = getattr(system, "compiled", None)
    if plan is not None and backend in ("auto", plan.backend):
        return plan
    loop = system if plan is None else plan.loop
    if not isinstance(loop, ct.InterconnectedSystem):
        return None
    record = block_info(loop)
    plans = record.plans if record is not None else {}
    if backend not in plans:
        plans[backend] = CompiledLoop(loop, backend)
    return plans[backend]


def simulate(system: ct.NonlinearIOSystem, t_final: float, *,
             inputs: (ArrayLike | Callable[[float], ArrayLike] | sp.Expr | Sequence[Any]
                      | Mapping[str, Any] | None) = None,
             params: Mapping[str, Any] | None = None,
             initial: dict[str, Any] | ArrayLike | None = None, n_points: int = 1001,
             method: str | None = None, rtol: float = 1e-6, atol: float = 1e-8,
             max_step: float | None = None, state_bound: float = 1e8,
             max_steps: int = 50_000, timeout: float | None = 120.0, compiled: bool = True,
             backend: str = "auto", jacobian: bool = True, driver: str = "auto",
             input_times: ArrayLike | None = None) -> ct.TimeResponseData:
    """Simulate a closed loop, segment by segment across its failure instants.

    The horizon is cut at every failure instant recorded by the blocks, and
    each segment is integrated separately from the state where the previous
    one ended: a failure is a discontinuity that no step-size control should
    have to discover.

    A driver (:mod:`~hysteresis_ftc.simulation.drivers`) integrates the
    segments. ``"cvode"`` is SUNDIALS CVODE (BDF with a dense Newton solver,
    through scikit-sundae, the ``fast`` extra) called on the loop's generated
    numba right-hand side and Jacobian: it steps in compiled code and returns
    the output times' states, several times faster than
    ``"input_output_response"``, python-control's driver over
    ``scipy.integrate.solve_ivp``, whose solvers step in Python (see the
    docs' Performance page for the figures). ``"rk4"`` is the classical
    Runge-Kutta method with the fixed step ``max_step``. ``"auto"`` takes
    ``"rk4"`` for ``method="RK4"``, ``"cvode"`` when scikit-sundae is
    installed, the loop runs on the ``"numba"`` back end and no ``method``
    is given, and ``"input_output_response"`` otherwise (the path of an
    installation without the ``fast`` extra).

    Parameters
    ----------
    system : control.NonlinearIOSystem
        A closed loop, typically from :func:`hysteresis_ftc.systems.closed_loop`,
        or any block or interconnection with inputs, driven by ``inputs``.
    t_final : float, > 0
        Horizon in seconds.
    inputs : array_like, callable, sympy expression, sequence or dict, optional
        The signals of the inputs of ``system`` (required when it has any),
        in the forms python-control takes them and more:

        * an array of shape ``(ninputs, n_points)`` (or ``(n_points,)`` for
          one input) on the output grid, interpolated linearly between its
          points as ``control.input_output_response`` does (give
          ``input_times`` for another grid);
        * a function ``f(t)`` returning the ``ninputs`` values;
        * a sympy expression of ``t`` (one input), or a sequence with one
          entry per input, or a dict by input name, whose entries are
          numbers (constants), sympy expressions of ``t``, functions of
          ``t`` or arrays on the grid.

        Expressions and numbers only make a source that is compiled with
        the loop (``backend="numba"``); arrays and functions run on the
        ``"python"`` back end. The response carries the inputs
        (``response.inputs``). A system with a memory block (a
        Prandtl-Ishlinskii actuator) driven by an array is stepped no
        further than the array's spacing, where its reversals are.
    params : dict, optional
        python-control parameter values, by the keys of ``system.params``
        (``"actuator1.mu1"``: a block's parameters carry its name, see
        :doc:`/user_guide/python_control`). The blocks concerned are
        made again by their factories with these values, checked against
        their declarations (a bad value raises their message, naming
        ``params['<key>']``); what the blocks derive from their values
        follows (failure instants, checks of the horizon), and the compiled
        code is reused: a loop whose blocks keep their structure is not
        compiled again. The trajectory is that of
        ``control.input_output_response(system, ..., params=params)``.
    initial : dict or array_like, optional
        Initial state, by name (see :func:`~hysteresis_ftc.initial_state`) or as a full
        vector; by default the blocks' own initial values.
    n_points : int, >= 2, default=1001
        Number of equally spaced output points on ``[0, t_final]``. The
        output grid (every output and state at every point) must fit in the
        memory available, which is checked before it is allocated.
    method : str, optional
        A :func:`scipy.integrate.solve_ivp` method for the
        ``"input_output_response"`` driver (``"LSODA"`` when omitted, which
        switches to a stiff method by itself, as the high-gain terms of (8)
        call for); giving one selects that driver under ``driver="auto"``.
        ``"RK4"`` is the classical Runge-Kutta method with the fixed step
        ``max_step`` and no error control
        (:class:`~hysteresis_ftc.simulation.FixedStepRK4`), for a
        discontinuous controller that stalls every variable-step method
        (the ``"rk4"`` driver).
        The ``"cvode"`` driver takes none: it is CVODE's BDF.
    rtol, atol : float, > 0
        Solver tolerances.
    max_step : float, > 0, optional
        Largest step; unbounded by default (``inf`` too). With
        ``method="RK4"``, the fixed step, and required (finite).
    state_bound : float, > 0, default=1e8
        The run stops with :class:`~hysteresis_ftc.SimulationError` when any state exceeds it
        in magnitude (a finite escape or a diverging gain); ``inf`` sets no
        bound.
    max_steps : int, >= 1, default=50000
        Limit on the solver's steps over the whole horizon (the paper's
        10 s cases take about 6000 with LSODA and 3000 with CVODE, whose
        count is of step attempts). A run that needs more has stalled, as
        under the literal gain (Theory, item 3), and stops with
        :class:`~hysteresis_ftc.SimulationError` instead of grinding on.
    timeout : float, > 0 or None, default=120.0
        Wall-clock limit in seconds, a second guard against hanging;
        ``None`` or ``inf`` sets none.
    compiled : bool, default=True
        Integrate the loop compiled by :func:`hysteresis_ftc.compile_loop`
        (same trajectories, a fraction of the cost) and compute the outputs
        in one vectorised call after the solve. ``False`` integrates
        ``system`` itself, through python-control's own evaluation (on the
        ``"input_output_response"`` driver).
    backend : {"auto", "numba", "python"}, default="auto"
        The compiled loop's back end (see :func:`hysteresis_ftc.compile_loop`):
        ``"auto"`` is numba when it is installed and every block is
        symbolic. Only with ``compiled``.
    jacobian : bool, default=True
        Give the implicit methods (LSODA, Radau, BDF, CVODE) the loop's
        Jacobian (assembled from the blocks' symbolic Jacobians with the
        ``"python"`` back end, forward differences in compiled code with
        ``"numba"``) instead of letting them estimate it column by column
        through Python calls (CVODE forms it by differences in C). Only with
        ``compiled``.
    driver : {"auto", "cvode", "rk4", "input_output_response"}, default="auto"
        What integrates the segments (see above; a driver added to
        :mod:`~hysteresis_ftc.simulation.drivers` is a name here too). On
        ``"cvode"`` the guards ``max_steps``, ``state_bound`` and ``timeout``
        are checked inside the compiled right-hand side and the blocks'
        guards at the output times; a segment that trips one, or that CVODE
        cannot finish, is integrated again one step at a time with every
        guard after every step, as on ``"input_output_response"``, to say
        where and why it stopped.
    input_times : array_like, optional
        The times of the columns of ``inputs`` given as an array, when they
        are not the output grid (increasing, covering ``[0, t_final]``).

    Returns
    -------
    control.TimeResponseData
        Outputs, states and inputs (if any) on the grid, indexable by name
        (``response.outputs["y"]``). ``response.solver_stats`` records the
        ``driver`` and ``method`` used, the solver's ``steps`` (step
        attempts on ``"cvode"``) and, on ``"cvode"``, its right-hand-side
        and Jacobian evaluations ``nfev`` and ``njev``.

    Raises
    ------
    SimulationError
        When the solver fails, a state exceeds ``state_bound`` or turns NaN
        or infinite, the time limit is reached, the loop's equations raise
        (a math domain error, an overflow), or a block's guard trips (the
        plant's: ``|beta_j(x)|`` below
        :data:`hysteresis_ftc.design.BETA_FLOOR` ``= 1e-6``, or a change of
        sign of ``beta_j``). It carries the time reached, the solver's
        message, the ``reason``, the ``block`` and ``signal`` where the
        value first went wrong when that can be found, and the response so
        far (``response``).
    TypeError, ValueError
        Before anything runs, for an argument of the wrong kind or outside
        its domain (:func:`~hysteresis_ftc.simulation.check_run_options`), naming it.
    ImportError
        For ``driver="cvode"`` without scikit-sundae.
    hysteresis_ftc.errors.ParameterError
        For bad input: a key of ``params`` that ``system`` does not have, a
        value outside its domain, ``inputs`` of the wrong shape or length,
        or inputs missing for a system that has some.

    See Also
    --------
    hysteresis_ftc.systems.closed_loop : builds the loops this integrates.
    hysteresis_ftc.initial_state : a loop's initial state, by name.

    Examples
    --------
    The paper's Case 2 (the first actuator sticks at 45 from :math:`t = 3`
    s), its outputs read by signal name:

    >>> import numpy as np
    >>> import hysteresis_ftc as hf
    >>> from hysteresis_ftc.systems import paper
    >>> response = hf.simulate(paper.closed_loop_case(2), 5.0, n_points=501)
    >>> float(response.time[-1]), response.outputs["y"].shape
    (5.0, (501,))
    >>> bool(np.all(response.outputs["u[0]"][response.time > 3.0] == 45.0))
    True

    A Bouc-Wen actuator driven open loop, and again with another ``chi1``:

    >>> import sympy as sp
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> t = sp.Symbol("t")
    >>> act = bouc_wen_actuator(name="actuator1")
    >>> drive = {"uc": 2 * sp.sin(t), "uc_dot": 2 * sp.cos(t)}
    >>> r = hf.simulate(act, 6.0, inputs=drive, n_points=61)
    >>> soft = hf.simulate(act, 6.0, inputs=drive, params={"actuator1.chi1": 0.5},
    ...                    n_points=61)
    >>> r.input_labels, bool(abs(soft.outputs[0, -1] - r.outputs[0, -1]) > 0.1)
    (['uc', 'uc_dot'], True)
    """
    if not isinstance(system, ct.NonlinearIOSystem):
        fail(_CALLER, "system", "a control.NonlinearIOSystem", system, TypeError)
    options = check_run_options(
        _CALLER, t_final=t_final, n_points=n_points, method=method, rtol=rtol, atol=atol,
        max_step=max_step, state_bound=state_bound, max_steps=max_steps, timeout=timeout,
        compiled=compiled, backend=backend, jacobian=jacobian, driver=driver,
        n_signals=system.noutputs + system.nstates + system.ninputs)
    t_final, n_points, rtol, atol = (options[k] for k in ("t_final", "n_points", "rtol",
                                                          "atol"))
    max_step, state_bound, max_steps, timeout = (
        options[k] for k in ("max_step", "state_bound", "max_steps", "timeout"))
    compiled, jacobian = options["compiled"], options["jacobian"]
    grid = np.linspace(0.0, t_final, n_points)
    if params:
        system = with_params(system, params, caller=_CALLER)
    else:
        with_params(system, params, caller=_CALLER)  # the type of params, checked
        # python-control's own calls start from the systems' default params
        system._update_params(None)
    signals = None
    if system.ninputs and inputs is None:
        fail(_CALLER, "inputs", f"the signals of the inputs {list(system.input_labels)} "
             f"of {system.name} (an array on the time grid, a function of t, or sympy "
             "expressions of t)", inputs)
    if not system.ninputs and (inputs is not None or input_times is not None):
        fail(_CALLER, "inputs" if inputs is not None else "input_times",
             f"None for a system without inputs ({system.name} has none)",
             inputs if inputs is not None else input_times)
    x = _initial_vector(system, initial)
    if system.ninputs:
        system, signals = _inputs.driven(system, inputs, grid, input_times=input_times)
    plan = _plan(system, backend) if compiled else None
    driver_cls = _driver(driver, method, plan, compiled)
    memory = None
    if plan is not None and plan.events is not None:
        memory = _memory.MemoryTrack(plan, system.nstates)
        if max_step is None:
            max_step = _memory_step(memory, grid, signals)
    elif _has_memory(system):
        fail(_CALLER, "compiled", "True for a loop with memory blocks (a "
             "Prandtl-Ishlinskii actuator): simulate carries their memories in the "
             "compiled loop, exactly (python-control's own evaluation integrates "
             "their rate form: call control.input_output_response for that)", compiled)
    guards = _guards(system if plan is None else plan.loop)
    full = (lambda y: y) if memory is None else memory.full
    checks = StepChecks(max_steps, state_bound, None, timeout, guards, full)
    run = Run(system=system, plan=plan, memory=memory, method=method, t_final=t_final,
              rtol=rtol, atol=atol, max_step=max_step, max_steps=max_steps,
              state_bound=state_bound, timeout=timeout, jacobian=bool(jacobian),
              deadline=None, checks=checks, guards=guards, params=dict(params or {}),
              inputs=signals)
    label = method or driver_cls.default_method or driver_cls.label
    if plan is not None:
        # what the blocks compile lazily (a symbolic Jacobian takes seconds),
        # compiled here, before the clock of ``timeout`` starts
        try:
            plan.rhs(0.0, x)
            if jacobian and plan.jacobian is not None and driver_cls.name == "cvode" or (
                    jacobian and plan.jacobian is not None
                    and label in ("LSODA", "Radau", "BDF")):
                plan.jacobian(0.0, x)
        except Exception as exc:  # noqa: BLE001 - the equations fail at t = 0
            why = f"the right-hand side raised {type(exc).__name__}: {exc}"
            raise _stopped(run, label, 0.0, why, "exception",
                           _at_start(run, x, why), at=(0.0, x), exc=exc) from exc
        driver_cls.prepare(run)
    for first, n, guard in guards:  # the initial state must pass the guards too
        why = guard(0.0, x[first:first + n], x[first:first + n])
        if why:
            raise _stopped(run, label, 0.0, why, "guard", _at_start(run, x, why))
    check_horizon(system, t_final)
    run.deadline = checks.deadline = (None if timeout is None
                                      else time.perf_counter() + timeout)
    engine = driver_cls(run)
    cuts = [e for e in event_times(system) if 0.0 < e < t_final]
    bounds = [0.0, *cuts, t_final]
    ts, ys, xs = [], [], []
    for k in range(len(bounds) - 1):
        t0, t1 = bounds[k], bounds[k + 1]
        last = k == len(bounds) - 2
        keep = grid[(grid >= t0) & ((grid <= t1) if last else (grid < t1))]
        y = x if memory is None else memory.start(t0, x)
        checks.start(y)
        out = engine.segment(t0, t1, np.unique(np.r_[t0, keep, t1]), y, keep)
        ts.append(out.t)
        xs.append(out.X)
        ys.append(out.Y)
        if out.reason is not None:
            raise _failed(run, engine.method_name(), out, ts, ys, xs)
        x = full(out.x_end)
    response = _assemble(system, plan, ts, ys, xs, inputs=run.inputs)
    response.solver_stats = dict(driver=engine.name, method=engine.method_name(),
                                 steps=engine.steps, nfev=engine.nfev, njev=engine.njev)
    return response


def _memory_step(memory, grid, signals):
    """The longest step of a loop with memory blocks, when none is given.

    The memories are projected at the extrema of their inputs found on each
    step; a loop whose other states do not move (a memory block driven by a
    signal of time) would otherwise be integrated in one step, and inputs
    given as an array have their extrema at the array's times. The output
    grid, or the inputs' own grid, bounds the steps then.
    """
    steps = []
    if memory.idle:
        steps.append(float(grid[1] - grid[0]))
    if signals is not None and signals.grid is not None:
        steps.append(float(np.min(np.diff(signals.grid))))
    return min(steps) if steps else None


def _driver(driver, method, plan, compiled):
    """The driver class of a run, checked against the method and the loop."""
    if driver != "auto":
        cls = drivers.DRIVERS[driver]
        why = cls.refuses(method, plan, compiled=compiled)
        if why and not compiled and cls.name == "cvode":
            fail(_CALLER, "compiled", "True with driver='cvode' (CVODE integrates the "
                 "compiled loop)", compiled)
        if not cls.available():
            raise ImportError(f"The 'driver' parameter of simulate is {driver!r}, but "
                              f"{cls.missing()}, or use driver='auto'.")
        return cls
    return drivers.choose("auto", method, plan)


def _failed(run, label, out, ts, ys, xs):
    """The :class:`SimulationError` of a segment's outcome that stopped the run."""
    system, plan = run.system, run.plan
    partial = _partial(system, plan, ts, ys, xs, out.why, run.inputs)
    at = out.at
    if out.at_finite is not None and _where(system, plan, *out.at_finite)[0] is not None:
        at = out.at_finite  # its derivative is not finite
    error = _stopped(run, label, float(out.t_reached), out.why, out.reason, partial, at=at,
                     exc=out.exc)
    if out.exc is not None:
        error.__cause__ = out.exc
    return error


def _has_memory(system):
    from ..declare import kernel_of

    return any(kernel_of(s).event is not None for s in getattr(system, "syslist", ()))


def _stopped(run, label, t_reached, why, reason, partial, *, at=None, exc=None):
    """The :class:`SimulationError` of a run stopped at ``t_reached``."""
    system = run.system
    block = signal = None
    where = ""
    if at is not None:
        block, signal, where = _where(system, run.plan, *at, exc=exc)
    return SimulationError(
        f"Simulation of {system.name} stopped at t = {t_reached:.6g} s "
        f"of {run.t_final:g} s ({label}): {why}{where}", t_reached=t_reached,
        solver_message=why, response=partial, reason=reason, block=block, signal=signal)


def _partial(system, plan, ts, ys, xs, why, inputs=None):
    """The response so far; its outputs are NaN where they cannot be evaluated."""
    if plan is None:  # the failed segment's outputs, point by point
        ys = [y if y is not None else _outputs_pointwise(system, t, X)
              for t, y, X in zip(ts, ys, xs)]
    try:
        with np.errstate(all="ignore"):
            return _assemble(system, plan, ts, ys, xs, success=False, message=why,
                             inputs=inputs)
    except Exception:  # noqa: BLE001 - the outputs raise at a bad state
        t = np.concatenate(ts) if ts else np.zeros(0)
        X = np.hstack(xs) if xs else np.zeros((system.nstates, 0))
        return _response(system, t, np.full((system.noutputs, t.size), np.nan), X,
                         success=False, message=why)


def _at_start(run, x, why):
    """The response of a run stopped before its first step: the initial point."""
    return _partial(run.system, run.plan, [np.zeros(1)], [None], [np.reshape(x, (-1, 1))],
                    why, run.inputs)


def _outputs_pointwise(system, t, X):
    Y = np.full((system.noutputs, t.size), np.nan)
    for k, tk in enumerate(t):
        try:
            Y[:, k] = system.output(tk, X[:, k], np.zeros(0))
        except Exception:  # noqa: BLE001 - NaN where the outputs cannot be evaluated
            pass
    return Y


def _assemble(system, plan, ts, ys, xs, success=True, message=None, inputs=None):
    t, X = np.concatenate(ts), np.hstack(xs)
    if plan is None:
        Y = np.hstack(ys)
    elif t.size:
        Y = plan.outputs_vectorized(t, X)
    else:
        Y = np.zeros((system.noutputs, 0))
    return _response(system, t, Y, X, success=success, message=message, inputs=inputs)
