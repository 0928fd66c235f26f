"""Generate a whole closed loop as one function, optionally compiled by numba.

:func:`~hysteresis_ftc.compile_loop` orders the stages of the blocks'
kernels once. When every block also states its equations symbolically (a
:class:`Symbolic` on its kernel), this module prints the whole loop, in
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
    in (see :mod:`~hysteresis_ftc.simulation.drivers.cvode`).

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
import re
import sys
from typing import Any

import numpy as np
import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from ..cache import cache_dir
from ..declare import T, input_symbols, param_symbols, state_symbols

__all__ = ["generate_source", "parameters", "load", "numba_available"]

_NAME = re.compile(r"\b_([XUPCYDEM])(\d+)\b|\b_T\b")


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
    """Lines of one block, per stage, in canonical names.

    Common subexpressions are shared across the block's stages: each is
    emitted in the first stage that needs it. Returns a tuple with one
    entry per stage, then one for the update when the state derivative is
    not among the outputs, then, for a block with a memory, one for its
    event signal and one for its projected states; each a tuple of
    ``(target, source)`` pairs whose targets are ``_Y<output>``,
    ``_D<state>``, ``_E0``, ``_M<state>`` or ``_C<k>``.
    """
    cache_key = (key, stage_io, n_states, n_inputs, n_params, derivative_outputs)
    hit = _FRAGMENTS.get(cache_key)
    if hit is None:
        hit = _FRAGMENTS[cache_key] = _make_fragment(
            key, stage_io, n_states, n_inputs, n_params, derivative_outputs, build,
            memory_build)
    return hit


def _make_fragment(key, stage_io, n_states, n_inputs, n_params, derivative_outputs,
                   build, memory_build=None):
    # ``build()`` may add a third item: the block's own straight-line
    # program, ``(_C<k>, expression)`` assignments in order that the
    # outputs and update are written in; it then replaces the search for
    # common subexpressions (the controller's design, whose trees would be
    # far larger than its program).
    outputs, update, *program = build()
    exprs = [sp.sympify(e) for e in outputs]
    n_out = len(exprs)
    need_update = n_states > 0 and derivative_outputs is None
    if need_update:
        exprs += [sp.sympify(e) for e in update]
    n_upd = len(exprs)
    if memory_build is not None:
        event, memory = memory_build()
        exprs += [sp.sympify(event)] + [sp.sympify(e) for e in memory]
    if program:
        temps, reduced = list(program[0]), exprs
    else:
        temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_C"), order="none")
    temp_expr = dict(temps)
    temp_rank = {s: k for k, (s, _) in enumerate(temps)}
    base = ({T} | set(state_symbols(n_states)) | set(param_symbols(n_params)))
    groups = [(outs, ins) for outs, ins in stage_io]
    if need_update:
        groups.append((tuple(range(n_out, n_upd)), tuple(range(n_inputs))))
    if memory_build is not None:
        groups.append(((n_upd,), tuple(range(n_inputs))))
        groups.append((tuple(range(n_upd + 1, len(exprs))), tuple(range(n_inputs))))
    emitted, result = set(), []
    for outs, ins in groups:
        allowed = base | {input_symbols(n_inputs)[i] for i in ins}
        needed, stack = set(), [s for o in outs for s in reduced[o].free_symbols]
        while stack:
            s = stack.pop()
            if s in temp_expr and s not in needed and s not in emitted:
                needed.add(s)
                stack.extend(temp_expr[s].free_symbols)
        lines = []
        for s in sorted(needed, key=temp_rank.__getitem__):
            lines.append((str(s), temp_expr[s]))
        for o in outs:
            target = (f"_Y{o}" if o < n_out else f"_D{o - n_out}" if o < n_upd
                      else "_E0" if o == n_upd else f"_M{o - n_upd - 1}")
            lines.append((target, reduced[o]))
        for _, e in lines:
            bad = {s for s in e.free_symbols
                   if s not in allowed and s not in temp_expr}
            if bad:
                raise ValueError(
                    f"the symbolic form of block {key[0]!r} uses "
                    f"{sorted(map(str, bad))}, which are not its time, states, "
                    "parameters or the inputs its stage reads")
        emitted |= needed
        result.append(tuple((target, _print(e)) for target, e in lines))
    return tuple(result)


def _rename(src, b, x0, p0, y0):
    """Canonical names of block ``b`` to the loop's local names."""
    def sub(match):
        kind, num = match.group(1), match.group(2)
        if kind is None:
            return "t"
        k = int(num)
        if kind == "X":
            return f"x_{x0 + k}"
        if kind == "P":
            return f"p_{p0 + k}"
        if kind == "Y":
            return f"o{y0 + k}"
        return f"{kind.lower()}{b}_{k}"
    return _NAME.sub(sub, src)


_IDENT = re.compile(r"[A-Za-z_]\w*")


def _plain(name):
    """A block name fit for a one-line comment."""
    return "".join(ch if ch.isprintable() else " " for ch in str(name))


def _live(lines, results):
    """Keep only the assignments that ``results`` depend on.

    A comment (target ``None``) is kept when an assignment follows it
    before the next comment.
    """
    need = set(_IDENT.findall(" ".join(results)))
    kept, used = [], False
    for target, src in reversed(lines):
        if target is None:
            if used:
                kept.append((target, src))
            used = False
        elif target in need:
            kept.append((target, src))
            need |= set(_IDENT.findall(src))
            used = True
    return kept[::-1]


def parameters(plan):
    """The parameter vector ``p`` of the generated functions of ``plan``."""
    return np.array([float(v) for k in plan.kernels for v in k.symbolic.params],
                    dtype=float)


def generate_source(plan):
    """Source of the module for the :class:`~hysteresis_ftc.codegen._loop.CompiledLoop`
    ``plan``, whose kernels all have a :class:`Symbolic` form.

    Returns
    -------
    source : str
    params : numpy.ndarray
        The parameter vector ``p`` of the generated functions.
    """
    subs, kernels = plan.loop.syslist, plan.kernels
    p_off, params = [0], []
    for k in kernels:
        params.extend(float(v) for v in k.symbolic.params)
        p_off.append(len(params))
    frags = []
    for s, k in zip(subs, kernels):
        sym = k.symbolic
        stage_io = tuple((tuple(st.outputs), tuple(st.inputs)) for st in k.stages)
        deriv = None if k.derivative_outputs is None else tuple(k.derivative_outputs)
        frags.append(_fragment((s.name, sym.key), stage_io, s.nstates, s.ninputs,
                               len(sym.params), deriv, sym.build, sym.memory_build))

    n_x = plan.x_off[-1]
    lines = [(f"x_{i}", f"x[{i}]") for i in range(n_x)]
    lines += [(f"p_{k}", f"p[{k}]") for k in range(len(params))]
    defined_inputs = set()

    def feed(b, inputs):
        for i in inputs:
            if (b, i) in defined_inputs:
                continue
            defined_inputs.add((b, i))
            lines.append((f"u{b}_{i}", connection(plan.C[plan.u_off[b] + i])))

    def emit(b, entries):
        offsets = (b, plan.x_off[b], p_off[b], plan.y_off[b])
        for target, src in entries:
            lines.append((_rename(target, *offsets), _rename(src, *offsets)))

    for n in plan.order_nodes:
        b, si = plan.nodes[n]
        lines.append((None, f"# {_plain(subs[b].name)}, stage {si}"))
        feed(b, kernels[b].stages[si].inputs)
        emit(b, frags[b][si])
    derivs, events, memory = [], [], [f"x_{i}" for i in range(n_x)]
    for b, (s, k) in enumerate(zip(subs, kernels)):
        if not s.nstates:
            continue
        if k.derivative_outputs is not None:
            derivs += [f"o{plan.y_off[b] + o}" for o in k.derivative_outputs]
        else:
            lines.append((None, f"# {_plain(s.name)}, state derivative"))
            feed(b, range(s.ninputs))
            emit(b, frags[b][len(k.stages)])
            derivs += [f"d{b}_{i}" for i in range(s.nstates)]
        if k.symbolic.memory_build is not None:
            lines.append((None, f"# {_plain(s.name)}, memory"))
            feed(b, range(s.ninputs))
            emit(b, frags[b][-2] + frags[b][-1])
            events.append(f"e{b}_0")
            memory[plan.x_off[b]:plan.x_off[b + 1]] = [f"m{b}_{i}"
                                                      for i in range(s.nstates)]
    rows = output_rows(plan)

    def function(name, results, array):
        body = [f"    {src}" if t is None else f"    {t} = {src}"
                for t, src in _live(lines, results)]
        ret = [f"    {array} = np.empty({len(results)})"]
        ret += [f"    {array}[{i}] = {r}" for i, r in enumerate(results)]
        return "\n".join([f"@jit({_VECTOR_SIGNATURE!r})", f"def {name}(t, x, p):",
                          *body, *ret,
                          f"    return {array}", ""])

    def function_into(name, results):
        """``name(t, x, dx, p)``: the derivative written into ``dx``, ``x`` read-only."""
        body = [f"    {src}" if t is None else f"    {t} = {src}"
                for t, src in _live(lines, results)]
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
    return source, np.array(params, dtype=float)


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


def term(src, gain):
    """Source of ``gain * src``, without a factor of 1."""
    if gain == 1.0:
        return src
    if gain == -1.0:
        return f"-{src}"
    return f"{gain!r} * {src}"


def total(terms):
    """Source of the sum of ``terms`` (``0.0`` if none)."""
    return " + ".join(terms) if terms else "0.0"


def connection(row):
    """Source of one row of a connection map applied to the outputs ``o<j>``."""
    return total([term(f"o{j}", float(row[j])) for j in np.flatnonzero(row)])


def output_rows(plan):
    """Source of each loop output in terms of the block outputs ``o<j>``.

    An output taken from a block input is that input's connection.
    """
    n_y = plan.y_off[-1]
    Om, rows = plan.loop.output_map, []
    for r in range(Om.shape[0]):
        terms = []
        for j in np.flatnonzero(Om[r]):
            if j < n_y:
                terms.append(term(f"o{j}", float(Om[r, j])))
            else:
                terms.append(term(f"({connection(plan.C[j - n_y])})", float(Om[r, j])))
        rows.append(total(terms))
    return rows


@functools.lru_cache(maxsize=1)
def numba_available():
    """Whether numba can be imported (the ``fast`` extra)."""
    try:
        import numba  # noqa: F401
    except Exception:
        return False
    return True


_LOADED: dict[Any, Any] = {}


def load(source, backend):
    """The generated module's functions, as a dict, for ``backend``.

    ``"python"`` executes the source; ``"numba"`` writes it to
    :func:`cache_dir` (atomically, named by its hash) and imports it with
    ``numba.njit(cache=True)`` applied, so a later process reuses the
    machine code. Loaded modules are kept for the life of the process.
    """
    hit = _LOADED.get((source, backend))  # a string keeps its hash: O(1) when reused
    if hit is not None:
        return hit
    digest = hashlib.sha256(source.encode()).hexdigest()[:20]
    hit = _LOADED.get((digest, backend))
    if hit is not None:
        _LOADED[(source, backend)] = hit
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
        module = importlib.util.module_from_spec(spec)
        from ._clock import monotonic_for

        module.jit = functools.partial(numba.njit, cache=True, error_model="numpy")
        module.monotonic = monotonic_for("numba")
        sys.modules[name] = module
        spec.loader.exec_module(module)
        namespace = vars(module)
    else:
        raise ValueError(f"unknown backend {backend!r}")
    functions = {k: namespace.get(k) for k in ("rhs", "outputs", "outputs_grid",
                                               "jacobian", "events", "memory",
                                               "rhs_into", "cvode_rhs", "cvode_jac")}
    _LOADED[(digest, backend)] = _LOADED[(source, backend)] = functions
    return functions
