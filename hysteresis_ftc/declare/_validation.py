"""Validation of user input, with one message shape for every factory.

Every check raises :class:`~hysteresis_ftc.errors.ParameterError` (or
:class:`~hysteresis_ftc.errors.ParameterTypeError`), which names the caller,
the parameter, the expected domain and the value received, for example::

    The 'chi1' parameter of bouc_wen_actuator must be a finite float > 0.
    Got -1.0 instead.

Types are checked before values, so a string never reaches numpy.
"""

from __future__ import annotations

import contextlib
import functools
import math
import numbers
from collections.abc import Iterator
from typing import Any, NoReturn

import numpy as np

from ..errors import ParameterError, parameter_error

__all__ = [
    "check_expr",
    "check_finite_expr",
    "check_name",
    "check_real",
    "check_vector",
    "check_spd",
    "check_int",
    "check_callable",
    "check_regular_at",
    "fail",
]


def fail(caller: str, name: str, expected: str, value: Any,
         exc: type[Exception] = ValueError) -> NoReturn:
    """Raise the house error for a bad parameter.

    Parameters
    ----------
    caller : str
        The function or class the user called.
    name : str
        The parameter.
    expected : str
        What it must be (the end of "must be ...").
    value : object
        The value received.
    exc : {ValueError, TypeError}, default=ValueError
        A bad value raises :class:`~hysteresis_ftc.errors.ParameterError`,
        a value of the wrong kind
        :class:`~hysteresis_ftc.errors.ParameterTypeError`.

    Raises
    ------
    hysteresis_ftc.errors.ParameterError
        Always, carrying ``caller``, ``name``, ``expected`` and ``value``.

    Examples
    --------
    >>> from hysteresis_ftc.declare import fail
    >>> fail("my_block", "gain", "a float > 0", -1.0)
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'gain' parameter of my_block must be a float > 0.
    Got -1.0 instead.
    """
    raise parameter_error(caller, name, expected, value, exc)


@contextlib.contextmanager
def as_caller(caller: str, renames: dict[str, str]) -> Iterator[None]:
    """Report a parameter error of a function ``caller`` calls as its own.

    A factory that ``caller`` calls with the caller's own arguments reports
    a bad value under its name (``The 'c' parameter of
    backstepping_controller ...``); inside this context the error names
    ``caller`` and the argument as the user gave it instead (``The 'c'
    parameter of closed_loop ...``), the original chained as the cause.

    Parameters
    ----------
    caller : str
        The function the user called.
    renames : dict
        The factory's parameter names that the caller forwards, mapped to
        the caller's names for them (``{"chi1": "actuators[0]['chi1']"}``).

    Examples
    --------
    >>> from hysteresis_ftc.declare import as_caller, check_real
    >>> with as_caller("my_loop", {"k": "gain"}):
    ...     check_real("my_block", "k", -1.0, low=0.0)
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'gain' parameter of my_loop must be a finite float
    >= 0.0. Got -1.0 instead.
    """
    try:
        yield
    except ParameterError as exc:
        if exc.parameter not in renames:
            raise
        raise exc.renamed(caller, renames[exc.parameter]) from exc


def _domain(low, high, closed):
    lo_op = ">=" if closed in ("both", "left") else ">"
    hi_op = "<=" if closed in ("both", "right") else "<"
    parts = []
    if low is not None:
        parts.append(f"{lo_op} {low}")
    if high is not None:
        parts.append(f"{hi_op} {high}")
    return " and ".join(parts)


def _is_real_scalar(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_real(caller: str, name: str, value: Any, *, low: float | None = None,
               high: float | None = None, closed: str = "both") -> float:
    """Return ``value`` as a finite float inside ``[low, high]``.

    Parameters
    ----------
    caller, name : str
        The function and parameter, for the message.
    value : object
        The value to check.
    low, high : float or None
        Bounds of the domain; ``None`` means unbounded.
    closed : {"both", "left", "right", "neither"}
        Which bounds belong to the domain.

    Examples
    --------
    >>> from hysteresis_ftc.declare import check_real
    >>> check_real("my_block", "gain", 2, low=0.0, closed="neither")
    2.0
    >>> check_real("my_block", "gain", -1.0, low=0.0, closed="neither")
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'gain' parameter of my_block must be a finite
    float > 0.0. Got -1.0 instead.
    """
    domain = _domain(low, high, closed)
    expected = "a finite float" + (f" {domain}" if domain else "")
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if not _is_real_scalar(value):
        fail(caller, name, expected, value, TypeError)
    value = float(value)
    if not math.isfinite(value):
        fail(caller, name, expected, value)
    lo_ok = low is None or (value >= low if closed in ("both", "left") else value > low)
    hi_ok = high is None or (value <= high if closed in ("both", "right") else value < high)
    if not (lo_ok and hi_ok):
        fail(caller, name, expected, value)
    return value


def check_int(caller: str, name: str, value: Any, *, low: int | None = None) -> int:
    """Return ``value`` as an int ``>= low``.

    Examples
    --------
    >>> from hysteresis_ftc.declare import check_int
    >>> check_int("my_block", "n", 3, low=1)
    3
    >>> check_int("my_block", "n", 2.5, low=1)
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterTypeError: The 'n' parameter of my_block must be an integer
    >= 1. Got 2.5 instead.
    """
    expected = "an integer" + (f" >= {low}" if low is not None else "")
    if not isinstance(value, numbers.Integral) or isinstance(value, bool):
        fail(caller, name, expected, value, TypeError)
    if low is not None and value < low:
        fail(caller, name, expected, value)
    return int(value)


def check_vector(caller: str, name: str, value: Any, *, length: int,
                 low: float | None = None, high: float | None = None,
                 closed: str = "both", scalar_ok: bool = False) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(length,)``.

    A scalar is broadcast to ``length`` entries when ``scalar_ok`` is true.

    Examples
    --------
    >>> from hysteresis_ftc.declare import check_vector
    >>> check_vector("my_block", "c", [5, 5], length=2, low=0.0).tolist()
    [5.0, 5.0]
    >>> check_vector("my_block", "c", 5.0, length=2, scalar_ok=True).tolist()
    [5.0, 5.0]
    """
    domain = _domain(low, high, closed)
    expected = (f"a sequence of {length} finite floats"
                + (f", each {domain}" if domain else ""))
    if scalar_ok and _is_real_scalar(value):
        value = [value] * length
    if isinstance(value, (str, bytes)) or not np.iterable(value):
        fail(caller, name, expected, value, TypeError)
    items = list(value)
    if not all(_is_real_scalar(v) or (isinstance(v, np.ndarray) and v.ndim == 0
                                      and np.isrealobj(v)) for v in items):
        fail(caller, name, expected, value, TypeError)
    arr = np.asarray(items, dtype=float)
    if arr.shape != (length,):
        fail(caller, name, expected + f" (got length {arr.size})", value)
    if not np.all(np.isfinite(arr)):
        fail(caller, name, expected, value)
    for v in arr:
        lo_ok = low is None or (v >= low if closed in ("both", "left") else v > low)
        hi_ok = high is None or (v <= high if closed in ("both", "right") else v < high)
        if not (lo_ok and hi_ok):
            fail(caller, name, expected, value)
    return arr


def check_spd(caller: str, name: str, value: Any, *, size: int) -> np.ndarray:
    """Return a symmetric positive definite ``(size, size)`` float matrix.

    A positive scalar ``g`` means ``g * I``; a vector of positive entries a
    diagonal matrix.

    Examples
    --------
    >>> from hysteresis_ftc.declare import check_spd
    >>> check_spd("my_block", "Gamma", 0.5, size=2).tolist()
    [[0.5, 0.0], [0.0, 0.5]]
    >>> check_spd("my_block", "Gamma", [[1, 2], [2, 1]], size=2)
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'Gamma' parameter of my_block must be ... (it is
    not positive definite). Got [[1, 2], [2, 1]] instead.
    """
    expected = (f"a positive float, {size} positive floats (a diagonal), or "
                f"a symmetric positive definite {size}x{size} matrix")
    if _is_real_scalar(value):
        g = float(value)
        if not (math.isfinite(g) and g > 0):
            fail(caller, name, expected, value)
        return g * np.eye(size)
    if isinstance(value, (str, bytes)) or not np.iterable(value):
        fail(caller, name, expected, value, TypeError)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise parameter_error(caller, name, expected, value, TypeError) from exc
    if arr.shape == (size,):
        if not (np.all(np.isfinite(arr)) and np.all(arr > 0)):
            fail(caller, name, expected, value)
        return np.diag(arr)
    if arr.shape != (size, size) or not np.all(np.isfinite(arr)):
        fail(caller, name, expected, value)
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
        fail(caller, name, expected + " (it is not symmetric)", value)
    if np.linalg.eigvalsh(arr).min() <= 0:
        fail(caller, name, expected + " (it is not positive definite)", value)
    return arr


def check_callable(caller: str, name: str, value: Any, expected: str) -> Any:
    """Return ``value`` if it is callable.

    Examples
    --------
    >>> from hysteresis_ftc.declare import check_callable
    >>> check_callable("my_block", "f", abs, "a function") is abs
    True
    >>> check_callable("my_block", "f", 3, "a function")
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterTypeError: The 'f' parameter of my_block must be a function.
    Got 3 instead.
    """
    if not callable(value):
        fail(caller, name, expected, value, TypeError)
    return value


def check_name(caller: str, value: Any, name: str = "name") -> str:
    """Return ``value`` if it is a non-empty string (a block or system name).

    Examples
    --------
    >>> from hysteresis_ftc.declare import check_name
    >>> check_name("my_block", "actuator1")
    'actuator1'
    >>> check_name("my_block", "")
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'name' parameter of my_block must be a non-empty
    string. Got '' instead.
    """
    if not isinstance(value, str):
        fail(caller, name, "a non-empty string", value, TypeError)
    if not value:
        fail(caller, name, "a non-empty string", value)
    return value


def check_finite_expr(caller: str, name: str, expr: Any) -> Any:
    """Reject a sympy expression that contains ``nan``, ``oo`` or ``zoo``.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.declare import check_finite_expr
    >>> t = sp.Symbol("t")
    >>> check_finite_expr("my_block", "reference", sp.sin(t))
    sin(t)
    >>> check_finite_expr("my_block", "reference", sp.oo * t)
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'reference' parameter of my_block must be a finite
    expression (no nan, oo or zoo). Got oo*t instead.
    """
    import sympy as sp

    if expr.has(sp.nan, sp.oo, -sp.oo, sp.zoo):
        fail(caller, name, "a finite expression (no nan, oo or zoo)", expr)
    return expr


def check_expr(caller: str, name: str, value: Any,
               expected: str = "a sympy expression or a number", finite: bool = True) -> Any:
    """Return ``value`` as a scalar sympy expression.

    A string, bytes or bool, anything ``sympify`` rejects, and a non-scalar
    result are a ``TypeError``; with ``finite`` an expression containing
    ``nan``, ``oo`` or ``zoo`` is a ``ValueError`` (:func:`check_finite_expr`).

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.declare import check_expr
    >>> t = sp.Symbol("t")
    >>> check_expr("my_block", "reference", sp.sin(3 * t)), check_expr("my_block", "reference", 2)
    (sin(3*t), 2)
    >>> check_expr("my_block", "reference", "sin(3*t)")  # a string is not parsed
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterTypeError: The 'reference' parameter of my_block must be a
    sympy expression or a number. Got 'sin(3*t)' instead.
    """
    import sympy as sp

    if isinstance(value, (str, bytes, bool)):
        fail(caller, name, expected, value, TypeError)
    try:
        expr = sp.sympify(value, strict=True)
    except (sp.SympifyError, TypeError) as exc:
        raise parameter_error(caller, name, expected, value, TypeError) from exc
    if not isinstance(expr, sp.Expr):
        fail(caller, name, expected, value, TypeError)
    return check_finite_expr(caller, name, expr) if finite else expr


def check_regular_at(caller: str, name: str, expr: Any, t: Any, order: int,
                     at: float = 0) -> Any:
    """Return ``expr`` if it and its first ``order`` derivatives in ``t`` evaluate
    to finite floats at ``t = at``, as a simulation evaluates them.

    ``1/t``, ``log(t)``, ``sqrt(t)`` (whose derivative is infinite at 0) and
    0/0 forms such as ``sin(t)/t`` are refused at ``at = 0``, naming the
    derivative that is not finite.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.declare import check_regular_at
    >>> t = sp.Symbol("t")
    >>> check_regular_at("my_block", "reference", sp.sin(t), t, 2)
    sin(t)
    >>> check_regular_at("my_block", "reference", sp.sqrt(t), t, 1)
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'reference' parameter of my_block must be ... (its
    derivative of order 1 is not). Got sqrt(t) instead.
    """
    k = _first_singular_derivative(expr, t, order, at)
    if k is not None:
        what = "value" if k == 0 else f"derivative of order {k}"
        fail(caller, name, f"an expression of {t} that is finite at {t} = {at} with its "
             f"first {order} derivatives (its {what} is not)", expr)
    return expr


@functools.lru_cache(maxsize=256)
def _first_singular_derivative(expr, t, order, at):
    """The lowest ``k <= order`` whose derivative is not a finite float at ``at``."""
    import sympy as sp

    deriv = expr
    for k in range(order + 1):
        try:
            value = sp.lambdify([t], deriv, modules="math")(float(at))
            ok = isinstance(value, numbers.Real) and math.isfinite(value)
        except (ArithmeticError, ValueError, TypeError):
            ok = False
        if not ok:
            return k
        if k < order:
            deriv = sp.diff(deriv, t)
    return None
