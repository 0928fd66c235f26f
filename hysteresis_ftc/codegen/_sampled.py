"""A sampled-data loop as one numba module: the digital step, the process, the run.

:func:`~hysteresis_ftc.sensing.simulate_sampled` runs a digital controller
around a continuous process (plant, lags, actuators, failure switches). At
interpreted speed a sampling period costs a ``solve_ivp`` call and a
Python evaluation of the controller, milliseconds; here both are compiled
into one module, with the period loop itself:

``controller_step(t, x, c, est, u, z, est_next)``
    the loop's digital step (:class:`~hysteresis_ftc.codegen.DigitalStep`,
    the same object :func:`~hysteresis_ftc.codegen.export_c` prints as C),
    printed as Python for numba: the command ``u`` (11) and the error
    coordinates ``z`` (5) at ``t`` from the measured ``x``, the estimates
    ``est`` and the constants ``c``, then the estimates one period later by
    forward Euler of (12)-(13), ``est_next``; and ``reference_value(t)``,
    ``y_r``;
``rk45_piece(t0, t1, x, n, p, solver, w)``
    the process over ``[t0, t1]`` by the Dormand-Prince pair as
    ``scipy.integrate.solve_ivp(method="RK45")`` steps it (the same first
    step, error norm, step-size control and dense output at ``t1``; only
    the order of some sums differs, so the states agree to rounding), with
    the state bound and the wall clock checked after every step, as the
    terminal events of the interpreted path do;
``advance_period(t, t_next, x, n, p, events, solver, w)``
    one period under the held command, cut at the failure instants inside
    it, the memories of memory blocks projected at the end of each piece;
``sampled_run(...)``
    the whole horizon: at each instant the sensors (the process's outputs,
    seeded noise drawn beforehand, quantisation), the step, the hold (or
    the one-sample delay), the record, and the period.

The process is the loop's continuous part closed by a zero-order hold
whose states are the held commands (zero rate), compiled by
:func:`~hysteresis_ftc.compile_loop`; its module's source (the process's
``rhs_into``, ``outputs`` and ``memory``) is the first part of this one.
The step's constants are an argument, so a study of gains or of sample
periods compiles once per structure.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._python import _print, generate_source, load
from ._step import DigitalStep

__all__ = ["SampledModule", "sampled_module", "step_source", "SAMPLED_WORK",
           "SAMPLED_STOPS", "TOO_SMALL_STEP"]

#: Entries of the work array ``w`` of ``sampled_run`` and
#: ``advance_period``: what stopped the run (0 while it runs, else a key
#: of :data:`SAMPLED_STOPS`), the index of the last instant sampled, and the
#: ends of the piece of a period where the integration stopped.
SAMPLED_WORK = ("stop", "k", "t_a", "t_b")

#: Codes of ``w[0]``: the solver's step fell below the spacing of the
#: floats, a state exceeded the bound, the time limit inside a piece, a
#: state not finite after a piece, the time limit at the end of a period.
SAMPLED_STOPS = {1.0: "solver", 2.0: "state_bound", 3.0: "timeout", 4.0: "nonfinite",
                 5.0: "timeout"}

#: What ``scipy.integrate.solve_ivp`` says when the step falls below the
#: spacing of the floats, as python-control passes it on.
TOO_SMALL_STEP = ("solve_ivp failed: Required step size is less than spacing "
                  "between numbers.")


def step_source(step: DigitalStep) -> str:
    """The digital step as the source of two numba functions.

    ``controller_step(t, x, c, est, u, z, est_next)`` reads the measured
    signals ``x`` (in the order of the step's ``inputs``), the
    constants ``c`` (of its ``constants``) and the estimates
    ``est`` (of its ``estimates``), and writes the commands
    ``u``, the error coordinates ``z`` and the estimates one period later
    ``est_next``; ``reference_value(t)`` returns ``y_r(t)``. A step with
    ``reference="input"`` is not printed here (its reference is an input).

    Parameters
    ----------
    step : DigitalStep
        With ``reference="expression"``.

    Returns
    -------
    str

    Examples
    --------
    >>> from hysteresis_ftc.codegen import digital_step, step_source
    >>> from hysteresis_ftc.systems import paper
    >>> source = step_source(digital_step(paper.closed_loop_case(1), Ts=1e-3))
    >>> [line for line in source.splitlines() if line.startswith("def ")]
    ['def controller_step(t, x, c, est, u, z, est_next):', 'def reference_value(t):']
    """
    if step.references or step.reference is None:
        raise ValueError("the sampled-data module prints a step whose reference is "
                         "its expression (reference='expression')")
    body = [f"    {q.symbol} = c[{i}]" for i, (q, _) in enumerate(step.constants)]
    body += [f"    {q.symbol} = x[{i}]" for i, q in enumerate(step.inputs)]
    body += [f"    {q.symbol} = est[{i}]" for i, q in enumerate(step.estimates)]
    section = None
    for a in step.program:
        if a.block != section:
            section = a.block
            body.append(f"    # {a.block}")
        note = f"  # {a.note}" if a.note else ""
        body.append(f"    {a.target} = {_print(a.expr)}{note}")
    body += [f"    u[{j}] = {_print(q.symbol)}" for j, q in enumerate(step.commands)]
    body += [f"    z[{i}] = {_print(q.symbol)}" for i, q in enumerate(step.errors)]
    body += [f"    est_next[{i}] = {_print(e)}" for i, e in enumerate(step.next_estimates)]
    return "\n".join([
        f"@jit({_STEP_SIGNATURE!r})",
        "def controller_step(t, x, c, est, u, z, est_next):",
        f"    # the digital step of {step.loop}: {step.controller}, (5)-(11), "
        "forward Euler of (12)-(13)",
        *body,
        "    return", "",
        "@jit('float64(float64)')",
        "def reference_value(t):",
        f"    return {_print(step.reference)}", ""])


_STEP_SIGNATURE = ("void(float64, float64[::1], float64[::1], float64[::1], float64[::1], "
                   "float64[::1], float64[::1])")

# solve_ivp's RK45 (scipy.integrate._ivp.rk): the Dormand-Prince tableau, the
# error weights E and the dense output P, as scipy writes them
_TABLEAU = """\
_C = np.array([0, 1/5, 3/10, 4/5, 8/9, 1])
_A = np.array([
    [0, 0, 0, 0, 0],
    [1/5, 0, 0, 0, 0],
    [3/40, 9/40, 0, 0, 0],
    [44/45, -56/15, 32/9, 0, 0],
    [19372/6561, -25360/2187, 64448/6561, -212/729, 0],
    [9017/3168, -355/33, 46732/5247, 49/176, -5103/18656]])
_B = np.array([35/384, 0, 500/1113, 125/192, -2187/6784, 11/84])
_E = np.array([-71/57600, 0, 71/16695, -71/1920, 17253/339200, -22/525, 1/40])
_P = np.array([
    [1, -8048581381/2820520608, 8663915743/2820520608, -12715105075/11282082432],
    [0, 0, 0, 0],
    [0, 131558114200/32700410799, -68118460800/10900136933, 87487479700/32700410799],
    [0, -1754552775/470086768, 14199869525/1410260304, -10690763975/1880347072],
    [0, 127303824393/49829197408, -318862633887/49829197408,
     701980252875 / 199316789632],
    [0, -282668133/205662961, 2019193451/616988883, -1453857185/822651844],
    [0, 40617522/29380423, -110615467/29380423, 69997945/29380423]])
"""

_PIECE_SIGNATURE = ("int64(float64, float64, float64[::1], int64, float64[::1], "
                    "float64[::1], float64[::1])")
_PERIOD_SIGNATURE = ("int64(float64, float64, float64[::1], int64, float64[::1], "
                     "float64[::1], float64[::1], float64[::1])")
# the same with the work space of the steps (13 rows of the state's size),
# which a whole run allocates once instead of once a period
_PIECE_INTO_SIGNATURE = _PIECE_SIGNATURE.replace(")", ", float64[:, ::1])")
_PERIOD_INTO_SIGNATURE = _PERIOD_SIGNATURE.replace(")", ", float64[:, ::1])")

# ``solver`` holds rtol, atol, the state bound and the deadline on the clock
# of codegen._clock (0: none). One piece is one solve_ivp call of the
# interpreted path: the first step chosen as select_initial_step does, then
# accepted and rejected steps as RungeKutta._step_impl makes them, the state
# bound checked after each accepted step (the terminal event "escaped"), the
# clock too ("overtime"), and the state at t1 the last step's dense output.
_RK45 = f"""\
@jit('float64(float64[::1], float64[::1], int64)')
def _rms(v, scale, n):
    total = 0.0
    for i in range(n):
        q = v[i] / scale[i]
        total += q * q
    return math.sqrt(total) / math.sqrt(n)


@jit({_PIECE_INTO_SIGNATURE!r})
def _rk45_piece_into(t0, t1, x, n, p, solver, w, ws):
    rtol = solver[0]
    atol = solver[1]
    bound = solver[2]
    deadline = solver[3]
    size = x.shape[0]
    K = ws[0:7]
    y = ws[7]
    y_new = ws[8]
    ys = ws[9]
    f = ws[10]
    scale = ws[11]
    err = ws[12]
    for i in range(size):
        y[i] = x[i]
        y_new[i] = x[i]
        ys[i] = x[i]
    rhs_into(t0, y, f, p)
    # select_initial_step (error estimator order 4)
    interval = abs(t1 - t0)
    for i in range(n):
        scale[i] = atol + abs(y[i]) * rtol
    d0 = _rms(y, scale, n)
    d1 = _rms(f, scale, n)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval)
    for i in range(n):
        ys[i] = y[i] + h0 * f[i]
    rhs_into(t0 + h0, ys, K[1], p)
    for i in range(n):
        err[i] = K[1, i] - f[i]
    d2 = _rms(err, scale, n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1 / 5)
    h_abs = min(100 * h0, h1, interval)
    t = t0
    t_old = t0
    h = 0.0
    while t != t1:
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                return 1
            h = h_abs
            t_new = t + h
            if t_new - t1 > 0:
                t_new = t1
            h = t_new - t
            h_abs = abs(h)
            for i in range(n):
                K[0, i] = f[i]
            for s in range(1, 6):
                for i in range(n):
                    dy = 0.0
                    for r in range(s):
                        dy += K[r, i] * _A[s, r]
                    ys[i] = y[i] + dy * h
                rhs_into(t + _C[s] * h, ys, K[s], p)
            for i in range(n):
                acc = 0.0
                for r in range(6):
                    acc += K[r, i] * _B[r]
                y_new[i] = y[i] + h * acc
            rhs_into(t + h, y_new, K[6], p)
            for i in range(n):
                scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                e = 0.0
                for r in range(7):
                    e += K[r, i] * _E[r]
                err[i] = e * h
            error_norm = _rms(err, scale, n)
            if error_norm < 1:
                if error_norm == 0:
                    factor = 10.0
                else:
                    factor = 0.9 * error_norm ** (-1 / 5)
                    if not factor < 10.0:
                        factor = 10.0
                if rejected and not factor < 1.0:
                    factor = 1.0
                h_abs *= factor
                break
            factor = 0.9 * error_norm ** (-1 / 5)
            if not factor > 0.2:
                factor = 0.2
            h_abs *= factor
            rejected = True
        t_old = t
        t = t_new
        for i in range(n):
            x[i] = y[i]
            y[i] = y_new[i]
            f[i] = K[6, i]
        big = 0.0
        for i in range(n):
            if abs(y[i]) > big:
                big = abs(y[i])
        if bound - big <= 0.0:
            return 2
        if deadline > 0.0 and _clock_now() > deadline:
            return 3
    # the dense output of the last step at t1 (x holds its start)
    for i in range(n):
        q = 0.0
        for c in range(4):
            qc = 0.0
            for r in range(7):
                qc += K[r, i] * _P[r, c]
            q += qc
        x[i] = x[i] + (t - t_old) * q
    return 0


@jit({_PIECE_SIGNATURE!r})
def rk45_piece(t0, t1, x, n, p, solver, w):
    return _rk45_piece_into(t0, t1, x, n, p, solver, w, np.empty((13, x.shape[0])))


@jit({_PERIOD_INTO_SIGNATURE!r})
def _advance_period_into(t, t_next, x, n, p, events, solver, w, ws):
    a = t
    for e in range(events.shape[0] + 1):
        if e < events.shape[0]:
            b = events[e]
            if not (t < b < t_next) or abs(b - t_next) <= 1e-12 * max(1.0, t_next):
                continue
        else:
            b = t_next
        code = _rk45_piece_into(a, b, x, n, p, solver, w, ws)
        if code == 0:
{{project}}
            big = 0.0
            for i in range(n):
                if not math.isfinite(x[i]):
                    code = 4
                    break
                if abs(x[i]) > big:
                    big = abs(x[i])
            if code == 0 and big > solver[2]:
                code = 2
        if code != 0:
            w[0] = code
            w[2] = a
            w[3] = b
            return code
        a = b
    return 0


@jit({_PERIOD_SIGNATURE!r})
def advance_period(t, t_next, x, n, p, events, solver, w):
    return _advance_period_into(t, t_next, x, n, p, events, solver, w,
                                np.empty((13, x.shape[0])))
"""

_PROJECT = """\
            projected = memory(b, x, p)
            for i in range(x.shape[0]):
                x[i] = projected[i]"""

_RUN_SIGNATURE = ("int64(float64[::1], float64[::1], int64, float64[::1], float64[::1], "
                  "float64[::1], float64[::1], int64, float64[:, ::1], float64[::1], "
                  "float64[::1], int64[::1], int64[::1], int64[::1], float64[::1], "
                  "float64[::1], float64[:, ::1], float64[:, ::1], float64[::1])")

# One row per instant, as the interpreted computer records it: y, y_r, e,
# the true plant states, w, v, u, the command applied, the estimates, z,
# the readings and the state fed back (the readings: every state measured).
_RUN = f"""\
@jit({_RUN_SIGNATURE!r})
def sampled_run(times, x, n, p, est, c, held, delay, noise, std, quantum,
                sensor_index, input_index, out_index, events, solver, rows, states, w):
    m = held.shape[0]
    n_est = est.shape[0]
    n_meas = std.shape[0]
    n_out = out_index.shape[0]
    u = np.empty(m)
    z = np.empty(rows.shape[1])
    n_z = rows.shape[1] - (3 + (n_out - 1) + m + n_est + 2 * n_meas)
    est_next = np.empty(n_est)
    reading = np.empty(n_meas)
    x_in = np.empty(input_index.shape[0])
    ws = np.empty((13, x.shape[0]))
    last = times.shape[0] - 1
    for k in range(times.shape[0]):
        t = times[k]
        w[1] = k
        for j in range(m):
            x[n + j] = held[j]
        y = outputs(t, x, p)
        for s in range(n_meas):
            v = y[out_index[1 + sensor_index[s]]] + std[s] * noise[k, s]
            if quantum[s] > 0:
                v = quantum[s] * np.rint(v / quantum[s])
            reading[s] = v
        for i in range(x_in.shape[0]):
            x_in[i] = reading[input_index[i]]
        controller_step(t, x_in, c, est, u, z, est_next)
        yr = reference_value(t)
        row = rows[k]
        row[0] = y[out_index[0]]
        row[1] = yr
        row[2] = y[out_index[0]] - yr
        col = 3
        for i in range(1, n_out):
            row[col] = y[out_index[i]]
            col += 1
        for j in range(m):
            row[col] = held[j] if delay else u[j]
            col += 1
        for i in range(n_est):
            row[col] = est[i]
            col += 1
        for i in range(n_z):
            row[col] = z[i]
            col += 1
        for s in range(n_meas):
            row[col] = reading[s]
            row[col + n_meas] = reading[s]
            col += 1
        for i in range(n):
            states[k, i] = x[i]
        if k == last:
            break
        for j in range(m):
            if delay:
                x[n + j] = held[j]
            else:
                x[n + j] = u[j]
        if _advance_period_into(t, times[k + 1], x, n, p, events, solver, w, ws) != 0:
            return k + 1
        for i in range(n_est):
            est[i] = est_next[i]
        for j in range(m):
            held[j] = u[j]
        if solver[3] > 0.0 and _clock_now() > solver[3]:
            w[0] = 5.0
            w[2] = times[k + 1]
            return k + 1
    return times.shape[0]
"""


@dataclass(frozen=True)
class SampledModule:
    """The compiled module of one sampled-data loop.

    Attributes
    ----------
    functions : dict
        ``controller_step``, ``reference_value``, ``rk45_piece``,
        ``advance_period``, ``sampled_run``, and the process's ``outputs``
        and ``memory`` (``None`` without memory blocks).
    params : numpy.ndarray
        The process's parameter vector ``p``.
    constants : numpy.ndarray
        The step's constants ``c``.
    step : DigitalStep
    """

    functions: dict
    params: np.ndarray
    constants: np.ndarray
    step: DigitalStep


def sampled_module(plan: Any, step: DigitalStep, backend: str = "numba") -> SampledModule:
    """The sampled-data module of a process and a digital step, compiled.

    Parameters
    ----------
    plan : CompiledLoop
        The process closed by its zero-order hold, every block symbolic:
        the hold's states (the held commands) last.
    step : DigitalStep
        The loop's digital step, with ``reference="expression"``.
    backend : {"numba", "python"}, default="numba"
        ``"python"`` runs the same source as plain Python (slow; for tests
        without a compiler).

    Returns
    -------
    SampledModule
    """
    source, params = generate_source(plan)
    text = _text(source, _step_text(step), plan.memory is not None
                 or plan.events is not None)
    functions = load(text, backend, names=_NAMES)
    constants = np.array([float(v) for _, v in step.constants], dtype=float)
    return SampledModule(functions=functions, params=np.asarray(params, dtype=float),
                         constants=constants, step=step)


_NAMES = ("controller_step", "reference_value", "rk45_piece", "advance_period",
          "sampled_run", "outputs", "memory")


_STEP_TEXTS: dict[Any, str] = {}


def _step_text(step):
    """:func:`step_source`, kept by what it prints (the constants' values are
    an argument, so a study of gains prints once)."""
    key = (step.inputs, step.estimates, step.commands, step.errors,
           tuple(q for q, _ in step.constants),
           tuple((a.target, a.expr) for a in step.program), step.next_estimates,
           step.reference)
    text = _STEP_TEXTS.get(key)
    if text is None:
        text = _STEP_TEXTS[key] = step_source(step)
    return text


@functools.lru_cache(maxsize=16)
def _text(process_source, step_text, memory):
    project = _PROJECT if memory else "            pass"
    return "\n".join([process_source, "", _TABLEAU, "", step_text, "",
                      _RK45.replace("{project}", project), "", _RUN])

