"""A block from its equations in sympy, with every fast path of the package."""

from __future__ import annotations

import control as ct
import numpy as np
import sympy as sp

from .. import _kernel as cg
from .._kernel import Kernel, Stage
from .._meta import attach
from .._validation import check_expr, check_name, check_real, check_vector, fail

__all__ = ["equations_block"]

_CALLER = "equations_block"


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


def _stages(out_exprs, inputs):
    """Outputs grouped by the inputs they read: one stage per distinct set."""
    groups = {}
    for k, e in enumerate(out_exprs):
        reads = tuple(i for i, u in enumerate(inputs) if u in e.free_symbols)
        groups.setdefault(reads, []).append(k)
    return [(tuple(outs), reads) for reads, outs in sorted(groups.items())]


def equations_block(*, name, outputs, states=(), update=None, inputs=(), params=None,
                    t=None, x0=None):
    """A block given by its equations: ``x' = f(t, x, u, p)``, ``y = h(t, x, u, p)``.

    The equations are compiled the way the package's own blocks are: scalar
    code with common subexpressions for each group of outputs that reads
    the same inputs (so a loop with feedthrough in both directions still
    evaluates in one pass), numpy variants for the outputs over a grid, the
    block's Jacobian derived by sympy for the stiff solvers, and the
    symbolic form from which the ``"numba"`` back end of
    :func:`hysteresis_ftc.compile_loop` generates the whole loop as one
    compiled function. A loop of such blocks and the package's blocks is as
    fast as a loop of the package's blocks alone.

    Parameters
    ----------
    name : str
        Block name in the interconnection.
    outputs : dict of str to sympy expression
        Output signals by name, in order, as expressions of ``t``, the
        states, the inputs and the parameters.
    states : sequence of sympy.Symbol, default=()
        State symbols; their names are the state signals.
    update : sequence of sympy expression, optional
        ``x'``, one expression per state; required with states.
    inputs : sequence of sympy.Symbol, default=()
        Input symbols; their names are the input signals.
    params : dict of sympy.Symbol to float, optional
        Parameter values. They are passed to the compiled code at run time,
        so loops that differ only in them share one compiled module (a
        parameter study compiles once); a number written into an expression
        is part of the structure instead.
    t : sympy.Symbol, default=Symbol("t")
        The time symbol of the expressions.
    x0 : sequence of floats, default=zeros
        Initial state.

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
    ...     params={tau: 0.02, v_max: 20.0})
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
    p_vals = tuple(check_real(_CALLER, f"params[{k}]", v) for k, v in params.items())
    every = (t,) + states + inputs + p_syms
    if len(set(every)) != len(every):
        fail(_CALLER, "params", "symbols distinct from t, the states and the inputs",
             params)
    if not isinstance(outputs, dict) or not outputs:
        fail(_CALLER, "outputs", "a non-empty dict of signal names to expressions",
             outputs, TypeError)
    out_names = [check_name(_CALLER, k, "outputs") for k in outputs]
    out_exprs = [check_expr(_CALLER, f"outputs[{k!r}]", e) for k, e in outputs.items()]
    if states:
        if update is None or isinstance(update, (str, sp.Basic)) or len(update) != len(states):
            fail(_CALLER, "update", f"a sequence of {len(states)} expressions, one per "
                 "state", update)
        upd_exprs = [check_expr(_CALLER, f"update[{i}]", e) for i, e in enumerate(update)]
    elif update:
        fail(_CALLER, "update", "None for a block without states", update)
    else:
        upd_exprs = []
    known = set(every)
    for label, exprs in (("outputs", out_exprs), ("update", upd_exprs)):
        stray = set().union(*(e.free_symbols for e in exprs)) - known if exprs else set()
        if stray:
            fail(_CALLER, label, "expressions of t, the states, the inputs and the "
                 f"params only (it uses {sorted(map(str, stray))})", dict(outputs)
                 if label == "outputs" else update)
    x0 = (np.zeros(len(states)) if x0 is None
          else check_vector(_CALLER, "x0", x0, length=len(states)))

    args = [t, *states, *inputs, *p_syms]
    n_x, n_u, n_y = len(states), len(inputs), len(out_exprs)

    def scalar(exprs):
        f = sp.lambdify(args, list(exprs), modules="math", cse=True)
        return lambda tt, xs, us: f(tt, *xs, *us, *p_vals)

    def vector(exprs):
        f = sp.lambdify(args, list(exprs), modules="numpy", cse=True)
        return lambda tt, xs, us: f(tt, *xs, *us, *p_vals)

    stages = tuple(Stage(outs, reads, scalar([out_exprs[k] for k in outs]),
                         vector([out_exprs[k] for k in outs]))
                   for outs, reads in _stages(out_exprs, inputs))
    rate = scalar(upd_exprs) if n_x else None
    wrt = [*states, *inputs]
    jac = sp.lambdify(args, list(sp.Matrix([*upd_exprs, *out_exprs]).jacobian(wrt))
                      if wrt else [], modules="math", cse=True)

    def jacobian(tt, xs, us):
        J = np.array(jac(tt, *xs, *us, *p_vals), dtype=float).reshape(
            n_x + n_y, n_x + n_u)
        return J[:n_x, :n_x], J[:n_x, n_x:], J[n_x:, :n_x], J[n_x:, n_x:]

    canon = dict(zip(args, (cg.T, *cg.state_symbols(n_x), *cg.input_symbols(n_u),
                            *cg.param_symbols(len(p_syms)))))
    c_out = tuple(e.xreplace(canon) for e in out_exprs)
    c_upd = tuple(e.xreplace(canon) for e in upd_exprs) if n_x else None
    symbolic = cg.Symbolic(key=("equations_block", c_out, c_upd), params=p_vals,
                           build=lambda: (list(c_out), None if c_upd is None
                                          else list(c_upd)))
    kernel = Kernel(stages=stages, update=rate, jacobian=jacobian, name=name,
                    symbolic=symbolic)
    y_fn = scalar(out_exprs)

    def output(tt, x, u, p):
        return np.array(y_fn(tt, x.tolist(), np.asarray(u, float).tolist()), dtype=float)

    def update_fn(tt, x, u, p):
        return np.array(rate(tt, x.tolist(), np.asarray(u, float).tolist()), dtype=float)

    sys = ct.nlsys(update_fn if n_x else None, output, name=name,
                   inputs=[s.name for s in inputs], outputs=out_names,
                   states=[s.name for s in states] if n_x else None)
    return attach(sys, factory="equations_block", kernel=kernel, x0=x0,
                  params=dict(outputs=dict(zip(out_names, out_exprs)),
                              update=upd_exprs, states=states, inputs=inputs,
                              params=dict(zip(p_syms, p_vals)), t=t))

