"""Generate a whole closed loop as one function, optionally compiled by numba.

:func:`~hysteresis_ftc.compile_loop` orders the stages of the blocks'
kernels once. When every block also states its equations symbolically (a
:class:`~hysteresis_ftc.declare.Symbolic` on its kernel), this module prints the whole loop, in
that order, as the straight-line source of a single module:

``rhs(t, x, p)``
    the state derivative;
``outputs(t, x, p)`` and ``outputs_grid(T, X, p)``
    the loop outputs at one point and over a grid;
``jacobian(t, x, p)``
    forward differences of ``rhs`` (what LSODA would form itself, in one
    call instead of ``n + 1``);
``events(t, x, p)`` and ``memory(t, x, p)``
    for blocks with a memory (see :class:`~hysteresis_ftc.declare._kernel.Kernel`),
    their event signals, and the state with every memory projected;
``rhs_into(t, x, dx, p)``, ``cvode_rhs(t, x, dx, ud)`` and ``cvode_jac(t, x, fx, J, ud)``
    the derivative written in place, and the right-hand side and Jacobian
    in the form SUNDIALS CVODE calls them, with the run's guards compiled
    in (see :mod:`~hysteresis_ftc.simulation.drivers.cvode`);
``rk4_segment(...)`` (and ``rk4_segment_memory(...)`` for blocks with a memory)
    the fixed-step RK4 over a whole segment, with the guards inside and
    the output times filled as it goes (see
    the module ``_fixed_step`` beside this one).

Block parameters (gains, true plant parameters, hysteresis constants,
failure instants) are not printed into the source but read from the vector
``p``. The source therefore depends on the loop's *structure* only, and
all the runs of a parameter study share one compiled module: with numba,
compiled once per machine, since the module is written to a cache
directory and numba caches its machine code beside it.

The same source runs as plain Python when numba is absent
(``backend="python"``), which keeps the generator tested without it.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import sys
from typing import TYPE_CHECKING, Any

import numpy as np
from sympy.printing.pycode import PythonCodePrinter

from ..cache import cache_dir
from ._fixed_step import fixed_step_source
from ._fragments import block_lines, live, loop_lines

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Callable

    from ._loop import CompiledLoop

__all__ = ["generate_source", "parameters", "load", "numba_available"]


class _Printer(PythonCodePrinter):
    """Python source with ``math`` functions, floats printed to round-trip."""

    def _print_Float(self, expr):
        return repr(float(expr))


def _print(expr):
    return _Printer({"fully_qualified_modules": True, "inline": True,
                     "allow_unknown_functions": False}).doprint(expr)


_FRAGMENTS: dict[Any, Any] = {}


def _fragment(key, stage_io, n_states, n_inputs, n_params, derivative_outputs,
              build, memory_build=None):
    """The lines of :func:`~hysteresis_ftc.codegen._fragments.block_lines`,
    printed in Python, in canonical names (one printing per block structure)."""
    cache_key = (key, stage_io, n_states, n_inputs, n_params, derivative_outputs)
    hit = _FRAGMENTS.get(cache_key)
    if hit is None:
        hit = _FRAGMENTS[cache_key] = _make_fragment(
            key, stage_io, n_states, n_inputs, n_params, derivative_outputs, build,
            memory_build)
    return hit


def _make_fragment(key, stage_io, n_states, n_inputs, n_params, derivative_outputs,
                   build, memory_build=None):
    groups = block_lines(key, stage_io, n_states, n_inputs, n_params,
                         derivative_outputs, build, memory_build)
    return tuple(tuple((target, _print(e)) for target, e in group) for group in groups)


def parameters(plan: CompiledLoop) -> np.ndarray:
    """The parameter vector ``p`` of the generated functions of ``plan``."""
    return np.array([float(v) for k in plan.kernels for v in k.symbolic.params],  # type: ignore[attr-defined]
                    dtype=float)


def generate_source(plan: CompiledLoop) -> tuple[str, np.ndarray]:
    """Source of the module for the :class:`~hysteresis_ftc.codegen.CompiledLoop`
    ``plan``, whose kernels all have a :class:`~hysteresis_ftc.declare.Symbolic` form.

    Returns
    -------
    source : str
    params : numpy.ndarray
        The parameter vector ``p`` of the generated functions.
    """
    loop = loop_lines(plan, _fragment)
    lines, derivs, rows = loop.lines, loop.derivs, loop.rows
    events, memory, params = loop.events, loop.memory, loop.params

    def function(name, results, array):
        body = [f"    # {src}" if t is None else f"    {t} = {src}"
                for t, src in live(lines, results)]
        ret = [f"    {array} = np.empty({len(results)})"]
        ret += [f"    {array}[{i}] = {r}" for i, r in enumerate(results)]
        return "\n".join([f"@jit({_VECTOR_SIGNATURE!r})", f"def {name}(t, x, p):",
                          *body, *ret,
                          f"    return {array}", ""])

    def function_into(name, results):
        """``name(t, x, dx, p)``: the derivative written into ``dx``, ``x`` read-only."""
        body = [f"    # {src}" if t is None else f"    {t} = {src}"
                for t, src in live(lines, results)]
        out = [f"    dx[{i}] = {r}" for i, r in enumerate(results)]
        return "\n".join([f"@jit({_INTO_SIGNATURE!r})", f"def {name}(t, x, dx, p):",
                          *body, *out, "    return", ""])

    source = "\n".join([
        '"""Generated by hysteresis_ftc.codegen._python from a compiled closed loop."""',
        "import math", "import numpy as np", "",
        function("rhs", derivs, "dx"), "",
        function_into("rhs_into", derivs), "",
        _clock_source(), "",
        _CVODE_SOURCE, "",
        function("outputs", rows, "out"), "",
        *([function("events", events, "ev"), "", function("memory", memory, "xm"), ""]
          if events else []),
        fixed_step_source(memory=bool(events)), "",
        f"@jit({_GRID_SIGNATURE!r})",
        "def outputs_grid(T, X, p):",
        f"    Y = np.empty(({len(rows)}, T.shape[0]))",
        "    for k in range(T.shape[0]):",
        "        Y[:, k] = outputs(T[k], X[:, k], p)",
        "    return Y", "",
        f"@jit({_MATRIX_SIGNATURE!r})",
        "def jacobian(t, x, p):",
        "    n = x.shape[0]",
        "    f0 = rhs(t, x, p)",
        "    J = np.empty((n, n))",
        "    xp = x.copy()",
        "    for j in range(n):",
        "        h = 1.4901161193847656e-08 * max(1.0, abs(x[j]))",
        "        xp[j] = x[j] + h",
        "        J[:, j] = (rhs(t, xp, p) - f0) / (xp[j] - x[j])",
        "        xp[j] = x[j]",
        "    return J", ""])
    return source, params


# Explicit signatures compile when the module is loaded (off the solver's
# clock) and never again for another argument layout.
_VECTOR_SIGNATURE = "float64[::1](float64, float64[:], float64[:])"
_MATRIX_SIGNATURE = "float64[:, ::1](float64, float64[:], float64[:])"
_GRID_SIGNATURE = "float64[:, ::1](float64[:], float64[:, :], float64[:])"
# SUNDIALS CVODE (through scikit-sundae) hands the right-hand side a read-only
# view of its state, a writable output array and the user data, a tuple of
# the parameters and the run's work array (see hysteresis_ftc.simulation.drivers.cvode).
_READONLY = "Array(float64, 1, 'C', readonly=True)"
_INTO_SIGNATURE = f"void(float64, {_READONLY}, float64[::1], float64[::1])"
_CVODE_RHS_SIGNATURE = (f"void(float64, {_READONLY}, float64[::1], "
                        "UniTuple(float64[::1], 2))")
_CVODE_JAC_SIGNATURE = (f"void(float64, {_READONLY}, {_READONLY}, float64[:, ::1], "
                        "UniTuple(float64[::1], 2))")

#: Entries of the work array ``w`` of :data:`_CVODE_SOURCE` (the rest holds
#: the state where the run stopped, then the last state whose derivative
#: was not finite): what stopped the run (0 while it runs), step attempts
#: so far, their limit, the wall-clock deadline (0 for none), the time of
#: the last attempt, the state bound, how many derivatives were not finite,
#: the time the run stopped (NaN while it runs) and the time of the last
#: derivative that was not finite.
WORK = ("stop", "attempts", "max_attempts", "deadline", "t_last", "bound",
        "nonfinite", "t_stop", "t_nonfinite")
#: Codes of ``w[0]``, what stopped the run.
STOPS = {1.0: "max_steps", 2.0: "nonfinite", 3.0: "state_bound", 4.0: "timeout"}

# The right-hand side and Jacobian CVODE calls. The run's guards live in the
# compiled code, since a call back into Python per solver step would cost as
# much as the step: every new time the solver evaluates at is a step attempt
# (counted against max_steps; the clock of hysteresis_ftc.codegen._clock is read every
# 32 attempts, against the deadline w[3] on that clock), and every
# state it evaluates at must be finite and within the state bound. Once a
# guard trips, every later derivative is NaN, so that CVODE fails at once and
# returns what it has. A derivative that is not finite only records where it
# happened: CVODE rejects such a step and retries a shorter one.
_CVODE_SOURCE = f"""\
@jit({_CVODE_RHS_SIGNATURE!r})
def cvode_rhs(t, x, dx, ud):
    p = ud[0]
    w = ud[1]
    n = x.shape[0]
    if w[0] == 0.0 and t != w[4]:
        w[4] = t
        w[1] += 1.0
        if w[1] > w[2]:
            w[0] = 1.0
        elif w[3] > 0.0 and w[1] % 32.0 == 0.0:
            if _clock_now() > w[3]:
                w[0] = 4.0
    if w[0] == 0.0:
        for i in range(n):
            if not math.isfinite(x[i]):
                w[0] = 2.0
                break
            if not abs(x[i]) < w[5]:
                w[0] = 3.0
                break
    if w[0] != 0.0:
        if w[7] != w[7]:
            w[7] = t
            for i in range(n):
                w[9 + i] = x[i]
        for i in range(n):
            dx[i] = np.nan
        return
    rhs_into(t, x, dx, p)
    for i in range(n):
        if not math.isfinite(dx[i]):
            w[6] += 1.0
            w[8] = t
            for k in range(n):
                w[9 + n + k] = x[k]
            break


@jit({_CVODE_JAC_SIGNATURE!r})
def cvode_jac(t, x, fx, J, ud):
    p = ud[0]
    n = x.shape[0]
    xp = np.empty(n)
    for j in range(n):
        xp[j] = x[j]
    f1 = np.empty(n)
    for j in range(n):
        h = 1.4901161193847656e-08 * max(1.0, abs(x[j]))
        xp[j] = x[j] + h
        rhs_into(t, xp, f1, p)
        step = xp[j] - x[j]
        for i in range(n):
            J[i, j] = (f1[i] - fx[i]) / step
        xp[j] = x[j]
"""


def _clock_source():
    """``_clock_now()`` for the generated module: the clock of
    :mod:`~hysteresis_ftc.codegen._clock` (``monotonic`` is given by :func:`load`), or
    none where the platform has no ``clock_gettime`` (0: never past a
    deadline)."""
    from ._clock import CLOCK

    if CLOCK is None:
        return "@jit('float64()')\ndef _clock_now():\n    return 0.0\n"
    return (f"@jit('float64()')\ndef _clock_now():\n"
            f"    return monotonic({int(CLOCK)})  # clock_gettime, codegen._clock v1\n")


@functools.lru_cache(maxsize=1)
def numba_available():
    """Whether numba can be imported (the ``fast`` extra)."""
    try:
        import numba  # noqa: F401
    except Exception:
        return False
    return True


_LOADED: dict[Any, Any] = {}


#: The functions of a loop's module that :func:`load` returns by default.
LOOP_FUNCTIONS = ("rhs", "outputs", "outputs_grid", "jacobian", "events", "memory",
                  "rhs_into", "cvode_rhs", "cvode_jac", "rk4_segment", "rk4_segment_memory")


def load(source: str, backend: str, names: tuple[str, ...] = LOOP_FUNCTIONS
         ) -> dict[str, Callable[..., Any] | None]:
    """The generated module's functions ``names``, as a dict, for ``backend``
    (``None`` for a name the module does not define).

    ``"python"`` executes the source; ``"numba"`` writes it to
    :func:`~hysteresis_ftc.cache.cache_dir` (atomically, named by its hash) and imports it with
    ``numba.njit(cache=True)`` applied, so a later process reuses the
    machine code. Loaded modules are kept for the life of the process.
    """
    hit = _LOADED.get((source, backend, names))  # a string keeps its hash: O(1) reused
    if hit is not None:
        return hit
    digest = hashlib.sha256(source.encode()).hexdigest()[:20]
    hit = _LOADED.get((digest, backend, names))
    if hit is not None:
        _LOADED[(source, backend, names)] = hit
        return hit
    if backend == "python":
        from ._clock import monotonic_for

        namespace = {"jit": lambda signature: (lambda f: f),
                     "monotonic": monotonic_for("python")}
        exec(compile(source, f"<hysteresis_ftc loop {digest}>", "exec"), namespace)
    elif backend == "numba":
        import numba

        path = cache_dir() / f"loop_{digest}.py"
        if not path.exists():
            tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
            tmp.write_text(source)
            os.replace(tmp, path)
        name = f"hysteresis_ftc_loop_{digest}"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
        from ._clock import monotonic_for

        module.jit = functools.partial(  # type: ignore[attr-defined]
            numba.njit, cache=True, error_model="numpy")
        module.monotonic = monotonic_for("numba")  # type: ignore[attr-defined]
        sys.modules[name] = module
        spec.loader.exec_module(module)  # type: ignore[union-attr]
        namespace = vars(module)
    else:
        raise ValueError(f"unknown backend {backend!r}")
    functions = {k: namespace.get(k) for k in names}
    _LOADED[(digest, backend, names)] = _LOADED[(source, backend, names)] = functions
    return functions
