"""The straight-line program of one block, in canonical symbols, for every printer.

A block with a :class:`~hysteresis_ftc.declare.Symbolic` form states its
equations in canonical symbols (time ``_T``, states ``_X<i>``, inputs
``_U<i>``, parameters ``_P<i>``). :func:`block_lines` turns them into the
assignments a generated pass over a loop evaluates, grouped by the block's
stages (each group computes the outputs of one stage from the inputs that
stage reads, with the temporaries ``_C<k>`` it needs first), then its state
derivative and its memory. Every printer starts from these groups: the
Python module that numba compiles (:mod:`~hysteresis_ftc.codegen._python`)
and the C of a digital controller (:mod:`~hysteresis_ftc.codegen._c`).
:func:`rename` maps the canonical names of one block to the loop's local
names in printed source, and :func:`loop_lines` assembles the whole pass
over a loop from the printed groups of its blocks (in the loop's order of
stages), for a printer to wrap into the functions of its language.
"""

from __future__ import annotations

import collections
import re
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..declare import T, input_symbols, param_symbols, state_symbols

__all__ = ["block_lines", "rename", "target_name", "LoopLines", "loop_lines", "live",
           "connection", "output_rows", "term", "total"]

_NAME = re.compile(r"\b_([XUPCYDEM])(\d+)\b|\b_T\b")

# The groups of recent blocks (the controller's program at rho = 6 has
# thousands of assignments: not kept for every structure a process meets).
_CACHE: collections.OrderedDict = collections.OrderedDict()
_CACHE_SIZE = 32


def target_name(o, n_out, n_upd):
    """Canonical target of entry ``o`` of a block's expressions: an output
    ``_Y<o>``, a state derivative ``_D<i>``, the event ``_E0`` or a projected
    memory ``_M<i>``."""
    if o < n_out:
        return f"_Y{o}"
    if o < n_upd:
        return f"_D{o - n_out}"
    return "_E0" if o == n_upd else f"_M{o - n_upd - 1}"


def block_lines(key, stage_io, n_states, n_inputs, n_params, derivative_outputs,
                build, memory_build=None):
    """The assignments of one block, per stage, in canonical symbols.

    Common subexpressions are shared across the block's stages: each is
    assigned in the first stage that needs it. ``build()`` may return a
    third item, the block's own straight-line program (``(_C<k>,
    expression)`` assignments in order, in which the outputs and update
    are written); it then replaces the search for common subexpressions
    (the controller's design, whose trees would be far larger than its
    program).

    Returns
    -------
    tuple
        One entry per stage, then one for the update when the state
        derivative is not among the outputs, then, for a block with a
        memory, one for its event signal and one for its projected states;
        each a tuple of ``(target, expression)`` pairs whose targets are
        ``_Y<output>``, ``_D<state>``, ``_E0``, ``_M<state>`` or ``_C<k>``
        (see :func:`target_name`).

    Raises
    ------
    ValueError
        When an expression reads a symbol that is not the block's time,
        state, parameter, temporary or an input its stage reads.
    """
    cache_key = (key, stage_io, n_states, n_inputs, n_params, derivative_outputs)
    hit = _CACHE.get(cache_key)
    if hit is None:
        hit = _make(key, stage_io, n_states, n_inputs, n_params, derivative_outputs,
                    build, memory_build)
        _CACHE[cache_key] = hit
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(cache_key)
    return hit


def _make(key, stage_io, n_states, n_inputs, n_params, derivative_outputs, build,
          memory_build):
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
        lines = [(str(s), temp_expr[s]) for s in sorted(needed, key=temp_rank.__getitem__)]
        lines += [(target_name(o, n_out, n_upd), reduced[o]) for o in outs]
        for _, e in lines:
            bad = {s for s in e.free_symbols if s not in allowed and s not in temp_expr}
            if bad:
                raise ValueError(
                    f"the symbolic form of block {key[0]!r} uses "
                    f"{sorted(map(str, bad))}, which are not its time, states, "
                    "parameters or the inputs its stage reads")
        emitted |= needed
        result.append(tuple(lines))
    return tuple(result)


def rename(src, b, x0, p0, y0):
    """Printed source of block ``b`` with its canonical names made the loop's.

    ``_T`` becomes ``t``, a state ``_X<k>`` the loop's ``x_<x0 + k>``, a
    parameter ``_P<k>`` the loop's ``p_<p0 + k>``, an output ``_Y<k>`` the
    loop's ``o<y0 + k>``, and any other canonical name (an input, a
    temporary, a derivative) ``<kind><b>_<k>`` (``_U3`` of block 2 is
    ``u2_3``). The names are identifiers in Python and in C alike.
    """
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


def live(lines, results):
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


def term(src, gain):
    """Source of ``gain * src``, without a factor of 1 (Python and C alike)."""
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


@dataclass(frozen=True)
class LoopLines:
    """The pass over a loop, printed: what a printer wraps into functions.

    Attributes
    ----------
    lines : list of (str or None, str)
        ``(target, source)`` assignments in order, each target assigned once
        (``x_<i> = x[i]``, ``p_<k> = p[k]``, the blocks' inputs ``u<b>_<i>``,
        temporaries and outputs ``o<j>``); a target ``None`` is a comment's
        text (a block and its stage), for the printer to mark as its
        language does.
    derivs : list of str
        The state derivative, entry by entry.
    rows : list of str
        The loop's outputs.
    events, memory : list of str
        The event signals of the blocks with a memory, and the state with
        every memory projected (the state itself without such blocks).
    params : numpy.ndarray
        The parameter vector ``p`` the lines read.
    """

    lines: list
    derivs: list
    rows: list
    events: list
    memory: list
    params: np.ndarray


def loop_lines(plan, fragment) -> LoopLines:
    """The pass over the :class:`~hysteresis_ftc.codegen.CompiledLoop` ``plan``.

    Parameters
    ----------
    plan : CompiledLoop
        Every kernel with a :class:`~hysteresis_ftc.declare.Symbolic` form.
    fragment : callable
        ``fragment(key, stage_io, n_states, n_inputs, n_params,
        derivative_outputs, build, memory_build)``: the groups of
        :func:`block_lines` printed in the printer's language, in canonical
        names (the Python printer's, or C's).

    Returns
    -------
    LoopLines
    """
    subs, kernels = plan.loop.syslist, plan.kernels
    p_off: list[int] = [0]
    params: list[float] = []
    for k in kernels:
        params.extend(float(v) for v in k.symbolic.params)
        p_off.append(len(params))
    frags = []
    for s, k in zip(subs, kernels):
        sym = k.symbolic
        stage_io = tuple((tuple(st.outputs), tuple(st.inputs)) for st in k.stages)
        deriv = None if k.derivative_outputs is None else tuple(k.derivative_outputs)
        frags.append(fragment((s.name, sym.key), stage_io, s.nstates, s.ninputs,
                              len(sym.params), deriv, sym.build, sym.memory_build))

    n_x = plan.x_off[-1]
    lines: list[tuple[str | None, str]] = [(f"x_{i}", f"x[{i}]") for i in range(n_x)]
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
            lines.append((rename(target, *offsets), rename(src, *offsets)))

    for n in plan.order_nodes:
        b, si = plan.nodes[n]
        lines.append((None, f"{_plain(subs[b].name)}, stage {si}"))
        feed(b, kernels[b].stages[si].inputs)
        emit(b, frags[b][si])
    derivs, events, memory = [], [], [f"x_{i}" for i in range(n_x)]
    for b, (s, k) in enumerate(zip(subs, kernels)):
        if not s.nstates:
            continue
        if k.derivative_outputs is not None:
            derivs += [f"o{plan.y_off[b] + o}" for o in k.derivative_outputs]
        else:
            lines.append((None, f"{_plain(s.name)}, state derivative"))
            feed(b, range(s.ninputs))
            emit(b, frags[b][len(k.stages)])
            derivs += [f"d{b}_{i}" for i in range(s.nstates)]
        if k.symbolic.memory_build is not None:
            lines.append((None, f"{_plain(s.name)}, memory"))
            feed(b, range(s.ninputs))
            emit(b, frags[b][-2] + frags[b][-1])
            events.append(f"e{b}_0")
            memory[plan.x_off[b]:plan.x_off[b + 1]] = [f"m{b}_{i}"
                                                      for i in range(s.nstates)]
    return LoopLines(lines=lines, derivs=derivs, rows=output_rows(plan), events=events,
                     memory=memory, params=np.array(params, dtype=float))
