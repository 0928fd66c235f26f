r"""High-gain functions :math:`e^{f(t)}` for the three high-gain terms of (8).

The paper asks that :math:`f` be bounded *and* that
:math:`\int_0^t e^{-f(s)}\,ds` converge as :math:`t \to \infty`; no function
does both (Theory, item 2). Each gain here says which of the two it meets,
and what the proof then gives:

.. list-table::
   :header-rows: 1

   * - name
     - gain :math:`e^{f(t)}`
     - bounded
     - :math:`\int_0^\infty e^{-f} < \infty`
     - what it gives
   * - bounded
     - :math:`e^{2.5 \arctan t}`, at most 50.8
     - yes
     - no
     - practical (UUB) tracking
   * - literal
     - :math:`e^{e^{2.5 \arctan t}}`
     - yes (by 1e22)
     - no
     - unusable: the solver stalls
   * - polynomial
     - :math:`(1 + t)^p`, :math:`p > 1`
     - no
     - yes
     - asymptotic tracking
   * - constant
     - :math:`g`
     - yes
     - no
     - practical tracking

``bounded`` is the likely intent of Section 5 and the default for the
paper's figures (Theory, item 3).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from .declare import check_real, fail

__all__ = ["HighGain", "bounded", "literal", "polynomial", "constant", "by_name",
           "READINGS"]

_t = sp.Symbol("t")
#: The compiled value and rate of each gain expression, made once per expression.
_FUNCTIONS: dict[Any, Any] = {}


@dataclass(frozen=True)
class HighGain:
    """A high-gain function ``g(t) = exp(f(t))`` and its rate ``g'(t)``.

    Attributes
    ----------
    name : str
        Short name, as accepted by :func:`by_name`.
    expr : sympy.Expr
        ``g`` as an expression of the symbol ``t``.
    bounded : bool
        Whether ``f`` (equivalently ``g``) is bounded on ``[0, oo)``.
    integral_condition : bool
        Whether ``int_0^oo 1/g(t) dt`` is finite, the condition the proof
        of asymptotic tracking (24) needs.
    description : str
        What the gain is and what it gives.

    Examples
    --------
    >>> from hysteresis_ftc import gains
    >>> g = gains.bounded()
    >>> g.name, g.expr, g.bounded, g.integral_condition
    ('bounded', exp(2.5*atan(t)), True, False)
    >>> round(g.value(1.0), 4), round(g.rate(1.0), 4), g.values([0.0, 1.0, 2.0]).round(3).tolist()
    (7.1242, 8.9052, [1.0, 7.124, 15.925])
    """

    name: str
    expr: sp.Expr
    bounded: bool
    integral_condition: bool
    description: str
    _value: Callable[[float], Any] = field(init=False, repr=False, compare=False)
    _rate: Callable[[float], Any] = field(init=False, repr=False, compare=False)
    _values: Callable[[np.ndarray], Any] = field(init=False, repr=False, compare=False)
    _rates: Callable[[np.ndarray], Any] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        functions = _FUNCTIONS.get(self.expr)
        if functions is None:  # a loop rebuilt per run of a study makes them once
            rate = sp.diff(self.expr, _t)
            functions = _FUNCTIONS[self.expr] = (
                sp.lambdify(_t, self.expr, "math"), sp.lambdify(_t, rate, "math"),
                sp.lambdify(_t, self.expr, "numpy"), sp.lambdify(_t, rate, "numpy"))
        for name, fn in zip(("_value", "_rate", "_values", "_rates"), functions):
            object.__setattr__(self, name, fn)

    def values(self, t: np.ndarray) -> np.ndarray:
        """``g`` at every entry of the array ``t`` (``inf`` on overflow)."""
        t = np.asarray(t, dtype=float)
        with np.errstate(over="ignore"):
            return np.broadcast_to(np.asarray(self._values(t), dtype=np.float64), t.shape)

    def rates(self, t: np.ndarray) -> np.ndarray:
        """``g'`` at every entry of the array ``t`` (``inf`` on overflow)."""
        t = np.asarray(t, dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):
            return np.broadcast_to(np.asarray(self._rates(t), dtype=np.float64), t.shape)

    def value(self, t: float) -> float:
        """``g(t)``; ``inf`` where it overflows a float."""
        try:
            return float(self._value(t))
        except OverflowError:
            return math.inf

    def rate(self, t: float) -> float:
        """``g'(t)``; ``inf`` where it overflows a float."""
        try:
            return float(self._rate(t))
        except OverflowError:
            return math.inf

    def __call__(self, t):
        return self.value(t)


def bounded(k: float = 2.5) -> HighGain:
    r"""The gain :math:`e^{k \arctan t}`: Section 5 read as intended (default).

    Bounded by :math:`e^{k \pi / 2}` (about 50.8 for :math:`k = 2.5`); meets the
    boundedness condition but not the integral condition, so the proof gives
    uniformly ultimately bounded tracking, not asymptotic tracking.

    Parameters
    ----------
    k : float, > 0, default=2.5
        Rate in the exponent; Section 5 uses 2.5.

    Returns
    -------
    HighGain

    Examples
    --------
    >>> from hysteresis_ftc import gains
    >>> g = gains.bounded(k=2.5)
    >>> g.description, round(g.value(1e6), 2)
    ('exp(2.5 atan t), bounded by 50.75', 50.75)
    """
    k = check_real("gains.bounded", "k", k, low=0.0, closed="neither")
    return HighGain("bounded", sp.exp(k * sp.atan(_t)), True, False,
                    f"exp({k:g} atan t), bounded by {math.exp(k * math.pi / 2):.4g}")


def literal(k: float = 2.5) -> HighGain:
    r"""The gain :math:`e^{e^{k \arctan t}}`: Section 5's text read literally.

    Bounded only by :math:`e^{e^{k \pi / 2}}` (about 1e22); it reaches 3e8 at
    t = 2.5 s and no double-precision solver gets far with it.

    Parameters
    ----------
    k : float, > 0, default=2.5
        Rate in the inner exponent.

    Returns
    -------
    HighGain

    Examples
    --------
    >>> from hysteresis_ftc import gains
    >>> g = gains.literal()
    >>> g.expr, f"{g.value(2.5):.3g}"
    (exp(exp(2.5*atan(t))), '3.26e+08')
    """
    k = check_real("gains.literal", "k", k, low=0.0, closed="neither")
    return HighGain("literal", sp.exp(sp.exp(k * sp.atan(_t))), True, False,
                    f"exp(exp({k:g} atan t)), the paper's text read literally")


def polynomial(p: float = 2.0) -> HighGain:
    """``(1 + t)**p`` with ``p > 1``: unbounded, meets the integral condition.

    ``int_0^oo (1 + t)**(-p) dt = 1 / (p - 1)``, so (24) holds and the
    tracking error tends to zero, at the price of a gain growing without
    bound.

    Parameters
    ----------
    p : float, > 1, default=2.0
        Exponent.

    Returns
    -------
    HighGain

    Examples
    --------
    >>> from hysteresis_ftc import gains
    >>> g = gains.polynomial(p=2.0)
    >>> g.value(1.0), g.rate(1.0), g.bounded, g.integral_condition
    (4.0, 4.0, False, True)
    """
    p = check_real("gains.polynomial", "p", p, low=1.0, closed="neither")
    return HighGain("polynomial", (1 + _t) ** sp.Float(p), False, True,
                    f"(1 + t)**{p:g}, unbounded; asymptotic tracking")


def constant(g: float = 10.0) -> HighGain:
    """A constant gain ``g > 0``: bounded, integral condition not met.

    Parameters
    ----------
    g : float, > 0, default=10.0
        The gain.

    Returns
    -------
    HighGain

    Examples
    --------
    >>> from hysteresis_ftc import gains
    >>> g = gains.constant(5.0)
    >>> g.value(3.0), g.rate(3.0), g.description
    (5.0, 0.0, 'constant 5')
    """
    g = check_real("gains.constant", "g", g, low=0.0, closed="neither")
    return HighGain("constant", sp.Float(g), True, False, f"constant {g:g}")


_FACTORIES = {"bounded": bounded, "literal": literal, "polynomial": polynomial,
              "constant": constant}

#: The names :func:`by_name` accepts, one per reading of the high-gain function.
READINGS = tuple(_FACTORIES)


def by_name(gain: HighGain | str, caller: str = "gains.by_name") -> HighGain:
    """Return ``gain`` if it is a :class:`HighGain`, else build it by name.

    Parameters
    ----------
    gain : HighGain or {"bounded", "literal", "polynomial", "constant"}
        A gain, or the name of a factory called with its defaults.
    caller : str, default="gains.by_name"
        The function named in the error message.

    Returns
    -------
    HighGain

    Raises
    ------
    TypeError
        If ``gain`` is neither a HighGain nor a string.
    ValueError
        If ``gain`` is an unknown name.

    Examples
    --------
    >>> from hysteresis_ftc import gains
    >>> gains.by_name("polynomial").description
    '(1 + t)**2, unbounded; asymptotic tracking'
    >>> g = gains.bounded(k=1.0)
    >>> gains.by_name(g) is g
    True
    """
    if isinstance(gain, HighGain):
        return gain
    expected = f"a HighGain or one of {sorted(_FACTORIES)}"
    if not isinstance(gain, str):
        fail(caller, "gain", expected, gain, TypeError)
    if gain not in _FACTORIES:
        fail(caller, "gain", expected, gain)
    return _FACTORIES[gain]()
