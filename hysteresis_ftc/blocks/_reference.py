"""Reference signal ``y_r(t)`` and its derivatives."""

from __future__ import annotations

import functools

import control as ct
import numpy as np
import sympy as sp

from .. import _kernel as cg
from .._kernel import Kernel, Stage
from .._meta import attach
from .._validation import check_expr, check_int, check_name, check_regular_at, fail

__all__ = ["reference"]

_CALLER = "reference"


@functools.lru_cache(maxsize=64)
def _reference_code(expr, order, t):
    """Scalar and vectorised code of ``expr`` and its first ``order`` derivatives."""
    derivs = [expr]
    for _ in range(order):
        derivs.append(sp.diff(derivs[-1], t))
    return (sp.lambdify([t], derivs, modules="math", cse=True),
            sp.lambdify([t], derivs, modules="numpy", cse=True))


def _symbolic_form(expr, order, t):
    derivs = [expr.subs(t, cg.T)]
    for _ in range(order):
        derivs.append(sp.diff(derivs[-1], cg.T))
    return derivs, None


def reference(expr, *, name="reference", order=3, t=None):
    """Reference ``y_r(t)`` with its derivatives up to ``order``.

    The derivatives are taken symbolically once, so they are exact.

    Parameters
    ----------
    expr : sympy expression of ``t``, or a number
        The reference, for example ``sympy.sin(3 * t)`` (Section 5).
    name : str, default="reference"
    order : int, >= 0, default=3
        Highest derivative output. The controller of a relative-degree
        ``rho`` design needs ``rho + 1`` (the last for the command rate).
    t : sympy.Symbol, default=Symbol("t")
        The time symbol in ``expr``.

    Returns
    -------
    control.NonlinearIOSystem
        No input, no state; outputs ``yr[0]`` (``y_r``) .. ``yr[order]``.
    """
    name = check_name(_CALLER, name)
    order = check_int(_CALLER, "order", order, low=0)
    t = sp.Symbol("t") if t is None else t
    if not isinstance(t, sp.Symbol):
        fail(_CALLER, "t", "a sympy Symbol", t, TypeError)
    expr = check_expr(_CALLER, "expr", expr, "a sympy expression of t")
    if expr.free_symbols - {t}:
        fail(_CALLER, "expr", f"an expression of {t} only", expr)
    check_regular_at(_CALLER, "expr", expr, t, order)
    fun, vfun = _reference_code(expr, order, t)

    def yr(t, xs, us):
        return fun(t)

    def yr_vectorized(t, xs, us):
        return vfun(t)

    def output(t, x, u, params):
        return np.array(fun(t), dtype=float)

    def jacobian(t, xs, us):
        return (np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((order + 1, 0)),
                np.zeros((order + 1, 0)))

    symbolic = cg.Symbolic(key=("reference", expr, order, t), params=(),
                           build=functools.partial(_symbolic_form, expr, order, t))
    kernel = Kernel(stages=(Stage(tuple(range(order + 1)), (), yr, yr_vectorized),),
                    jacobian=jacobian, name=name, symbolic=symbolic)
    sys = ct.nlsys(None, output, name=name, inputs=0,
                   outputs=[f"yr[{k}]" for k in range(order + 1)])
    return attach(sys, factory="reference", kernel=kernel,
                  params=dict(expr=expr, order=order, t=t))
