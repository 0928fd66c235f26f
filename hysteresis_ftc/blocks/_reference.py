"""Reference signal ``y_r(t)`` and its derivatives."""

from __future__ import annotations

from typing import Any

import control as ct
import sympy as sp

from ..declare import Law, check_expr, check_int, check_name, check_regular_at, factory, fail

__all__ = ["reference", "LAW"]


def _equations(t, x, u, p, structure):
    """``y_r`` and its first ``order`` derivatives, taken symbolically (exact)."""
    expr, order, t_user = structure
    derivs = [expr.xreplace({t_user: t})]
    for _ in range(order):
        derivs.append(sp.diff(derivs[-1], t))
    return derivs, []


#: The declaration of the reference: no numeric parameter, its expression
#: and order are its structure.
LAW = Law(
    "reference",
    params=[],
    ports=lambda structure: ([], [], [f"yr[{k}]" for k in range(structure[1] + 1)]),
    equations=_equations,
)


@factory((), before=[
    ("expr", "sympy expression of ``t``, or a number",
     "The reference, for example ``sympy.sin(3 * t)`` (Section 5)."),
    ("name", "str", "Block name used in the interconnection."),
    ("order", "int, >= 0", "Highest derivative output. The controller of a "
     "relative-degree ``rho`` design needs ``rho + 1`` (the last for the command "
     "rate)."),
    ("t", "sympy.Symbol", "The time symbol in ``expr``; ``Symbol('t')`` by default.")])
def reference(expr: Any, *, name: str = "reference", order: int = 3,
              t: Any = None) -> ct.NonlinearIOSystem:
    """Reference ``y_r(t)`` with its derivatives up to ``order``.

    The derivatives are taken symbolically once, so they are exact.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        No input, no state; outputs ``yr[0]`` (``y_r``) .. ``yr[order]``.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.blocks import reference
    >>> t = sp.Symbol("t")
    >>> ref = reference(sp.sin(3 * t), order=2)
    >>> ref.output_labels, ref.output(0.0, [], []).round(3).tolist()  # y_r, y_r', y_r''
    (['yr[0]', 'yr[1]', 'yr[2]'], [0.0, 3.0, -0.0])
    """
    name = check_name(LAW.factory, name)
    order = check_int(LAW.factory, "order", order, low=0)
    t = sp.Symbol("t") if t is None else t
    if not isinstance(t, sp.Symbol):
        fail(LAW.factory, "t", "a sympy Symbol", t, TypeError)
    expr = check_expr(LAW.factory, "expr", expr, "a sympy expression of t")
    if expr.free_symbols - {t}:
        fail(LAW.factory, "expr", f"an expression of {t} only", expr)
    check_regular_at(LAW.factory, "expr", expr, t, order)
    return LAW.build(name, {}, (expr, order, t), info=dict(expr=expr, order=order, t=t))
