"""A block from its equations in sympy, with every fast path of the package."""

from __future__ import annotations

import re
from typing import Any

import control as ct
import sympy as sp

from ..declare import (
    Law,
    Param,
    check_expr,
    check_name,
    check_vector,
    factory,
    fail,
    record_of,
)

__all__ = ["equations_block"]

_CALLER = "equations_block"
_BOUND = re.compile(r"^\s*(>=|>|<=|<)\s*([-+0-9.eE]+|inf|-inf)\s*$")


def _symbols(name, value):
    """A sequence of distinct sympy Symbols."""
    if isinstance(value, sp.Symbol):
        value = [value]
    items = list(value)
    if not all(isinstance(s, sp.Symbol) for s in items):
        fail(_CALLER, name, "a sequence of sympy Symbols", value, TypeError)
    if len(set(items)) != len(items):
        fail(_CALLER, name, "distinct symbols", value)
    return tuple(items)


def _domain(symbol, text):
    """A :class:`Param` for ``symbol`` from a domain such as ``"> 0 and <= 1"``."""
    expected = "a domain such as '> 0', '>= 0 and < 1' or None"
    if text is None:
        return Param(symbol.name)
    if not isinstance(text, str):
        fail(_CALLER, f"domains[{symbol}]", expected, text, TypeError)
    low = high = None
    lo_closed = hi_closed = True
    for part in text.split(" and "):
        m = _BOUND.match(part)
        if m is None:
            fail(_CALLER, f"domains[{symbol}]", expected, text)
        op, number = m.group(1), float(m.group(2))
        if op.startswith(">"):
            low, lo_closed = number, op == ">="
        else:
            high, hi_closed = number, op == "<="
    closed = {(True, True): "both", (True, False): "left", (False, True): "right",
              (False, False): "neither"}[(lo_closed, hi_closed)]
    return Param(symbol.name, low=low, high=high, closed=closed)


def _equations(t, x, u, p, structure):
    t_user, states, inputs, p_syms, outputs, update, _ = structure
    own = {t_user: t, **dict(zip(states, x)), **dict(zip(inputs, u)),
           **{s: p[s.name] for s in p_syms}}
    return [e.xreplace(own) for e in outputs], [e.xreplace(own) for e in update]


def _ports(structure):
    states, inputs, names = structure[1], structure[2], structure[6]
    return [s.name for s in states], [s.name for s in inputs], list(names)


@factory(None, before=[
    ("name", "str", "Block name in the interconnection."),
    ("outputs", "dict of str to sympy expression", "Output signals by name, in "
     "order, as expressions of ``t``, the states, the inputs and the parameters."),
    ("states", "sequence of sympy.Symbol", "State symbols; their names are the state "
     "signals."),
    ("update", "sequence of sympy expression, optional", "``x'``, one expression per "
     "state; required with states."),
    ("inputs", "sequence of sympy.Symbol", "Input symbols; their names are the input "
     "signals."),
    ("params", "dict of sympy.Symbol to float, optional", "Parameter values. They are "
     "passed to the compiled code at run time, so loops that differ only in them "
     "share one compiled module (a parameter study compiles once), and a study "
     "names them ``<block>.<symbol>`` (``actuator1.tau``); a number written into an "
     "expression is part of the structure instead."),
    ("domains", "dict of sympy.Symbol to str, optional", "The domain of a parameter, "
     "checked at construction and for every run of a study: ``'> 0'``, ``'>= 0 and "
     "< 1'``. A parameter without one takes any finite float."),
    ("t", "sympy.Symbol", "The time symbol of the expressions; ``Symbol('t')`` by "
     "default."),
    ("x0", "sequence of floats", "Initial state; zeros by default.")])
def equations_block(*, name: str, outputs: Any, states: Any = (), update: Any = None,
                    inputs: Any = (), params: dict[Any, float] | None = None,
                    domains: dict[Any, str] | None = None, t: Any = None,
                    x0: Any = None) -> ct.NonlinearIOSystem:
    """A block given by its equations: ``x' = f(t, x, u, p)``, ``y = h(t, x, u, p)``.

    The equations are compiled the way the package's own blocks are (they
    are declared the same way, see :mod:`hysteresis_ftc.declare`): scalar code
    with common subexpressions for each group of outputs that reads the
    same inputs (so a loop with feedthrough in both directions still
    evaluates in one pass), numpy variants for the outputs over a grid, the
    block's Jacobian derived by sympy for the stiff solvers, and the
    symbolic form from which the ``"numba"`` back end of
    :func:`hysteresis_ftc.compile_loop` generates the whole loop as one
    compiled function. Symbols are taken as real, so ``Abs`` and ``sign``
    differentiate as they should. A loop of such blocks and the package's
    blocks is as fast as a loop of the package's blocks alone.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem

    Examples
    --------
    A first-order actuator with a smooth saturation, ``tau w' = uc - w``,
    ``v = v_max tanh(w / v_max)``:

    >>> import sympy as sp
    >>> from hysteresis_ftc.blocks import equations_block
    >>> w, uc, tau, v_max = sp.symbols("w uc tau v_max")
    >>> act = equations_block(
    ...     name="actuator1", states=[w], inputs=[uc], update=[(uc - w) / tau],
    ...     outputs={"v": v_max * sp.tanh(w / v_max)},
    ...     params={tau: 0.02, v_max: 20.0}, domains={tau: "> 0"})
    >>> act.input_labels, act.output_labels, act.state_labels
    (['uc'], ['v'], ['w'])
    """
    name = check_name(_CALLER, name)
    states, inputs = _symbols("states", states), _symbols("inputs", inputs)
    t = sp.Symbol("t") if t is None else t
    if not isinstance(t, sp.Symbol):
        fail(_CALLER, "t", "a sympy Symbol", t, TypeError)
    params = {} if params is None else params
    if not isinstance(params, dict) or not all(isinstance(k, sp.Symbol) for k in params):
        fail(_CALLER, "params", "a dict of sympy Symbols to floats", params, TypeError)
    p_syms = tuple(params)
    every = (t,) + states + inputs + p_syms
    if len({s.name for s in every}) != len(every):
        fail(_CALLER, "params", "symbols distinct from t, the states and the inputs, "
             "with distinct names", params)
    domains = {} if domains is None else domains
    if not isinstance(domains, dict) or set(domains) - set(p_syms):
        fail(_CALLER, "domains", "a dict over the symbols of params", domains, TypeError)
    if not isinstance(outputs, dict) or not outputs:
        fail(_CALLER, "outputs", "a non-empty dict of signal names to expressions",
             outputs, TypeError)
    out_names = tuple(check_name(_CALLER, k, "outputs") for k in outputs)
    out_exprs = tuple(check_expr(_CALLER, f"outputs[{k!r}]", e) for k, e in outputs.items())
    if states:
        if update is None or isinstance(update, (str, sp.Basic)) or len(update) != len(states):
            fail(_CALLER, "update", f"a sequence of {len(states)} expressions, one per "
                 "state", update)
        upd_exprs = tuple(check_expr(_CALLER, f"update[{i}]", e) for i, e in enumerate(update))
    elif update:
        fail(_CALLER, "update", "None for a block without states", update)
    else:
        upd_exprs = ()
    known = set(every)
    for label, exprs in (("outputs", out_exprs), ("update", upd_exprs)):
        stray = set().union(*(e.free_symbols for e in exprs)) - known if exprs else set()
        if stray:
            fail(_CALLER, label, "expressions of t, the states, the inputs and the "
                 f"params only (it uses {sorted(map(str, stray))})", dict(outputs)
                 if label == "outputs" else update)
    if "x0" in {s.name for s in p_syms}:
        fail(_CALLER, "params", "symbols not named 'x0' (the initial state's name)",
             params)
    declared = [_domain(s, domains.get(s)) for s in p_syms]
    x0_param = Param("x0", kind="vector", size=len(states), min_size=0, initial=True)
    law = Law(_CALLER, params=[*declared, x0_param], ports=_ports, equations=_equations)
    values = {s.name: p.check(_CALLER, params[s], label=f"params[{s}]")
              for s, p in zip(p_syms, declared)}
    values["x0"] = check_vector(_CALLER, "x0", [0.0] * len(states) if x0 is None else x0,
                                length=len(states))
    structure = (t, states, inputs, p_syms, out_exprs, upd_exprs, out_names)
    sys = law.build(name, values, structure, declared=[*declared, x0_param],
                    info=dict(outputs=dict(zip(out_names, out_exprs)), update=upd_exprs,
                              states=states, inputs=inputs,
                              params=dict(zip(p_syms, (values[s.name] for s in p_syms))),
                              t=t))

    def rebuild(**changes):
        by_name = {s.name: s for s in p_syms}
        unknown = set(changes) - set(by_name) - {"x0"}
        if unknown:
            fail(_CALLER, "params", f"changes of its parameters {sorted(by_name)} or "
                 "of x0", sorted(unknown))
        return equations_block(
            name=name, outputs=dict(zip(out_names, out_exprs)), states=states,
            update=upd_exprs if states else None, inputs=inputs,
            params={s: changes.get(s.name, values[s.name]) for s in p_syms},
            domains=domains, t=t, x0=changes.get("x0", values["x0"]))

    record_of(sys).rebuild = rebuild
    return sys
