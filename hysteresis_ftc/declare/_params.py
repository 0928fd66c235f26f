"""A block's parameters, declared once: name, domain, meaning.

A :class:`Param` states what one parameter of a block factory may be (a
finite float in a range, a vector of them, or a symmetric positive definite
matrix) and what it means. From the declarations of a factory follow:

* the validation of its arguments, with the house message
  (``The 'chi1' parameter of bouc_wen_actuator must be a finite float > 0.
  Got -1.0 instead.``);
* the ``Parameters`` section of its docstring (:func:`document`);
* the names a study varies (:meth:`Param.entries`: ``chi1``, ``a[0]``,
  ``Gamma`` for ``Gamma * I`` and ``Gamma[i]`` for a diagonal entry), and
  how a new value of one entry goes back into the whole parameter
  (:meth:`Param.with_entry`).

Defaults are the factory's own (its signature); a ``None`` default that
depends on the block's structure (``a`` is ``q`` zeros) is filled by
:attr:`Param.fill`.
"""

from __future__ import annotations

import inspect
import re
import sys
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from ._validation import check_real, check_spd, check_vector, fail

__all__ = ["Param", "Constraint", "check_values", "document"]

F = TypeVar("F", bound=Callable[..., Any])

_KINDS = ("real", "vector", "spd")


@dataclass(frozen=True)
class Param:
    """One numeric parameter of a block factory.

    Parameters
    ----------
    name : str
        The keyword of the factory.
    doc : str
        What it is, citing the paper's equation where there is one.
    low, high : float or None
        Bounds of the domain (of every entry of a vector).
    closed : {"both", "left", "right", "neither"}, default="both"
        Which bounds belong to the domain.
    kind : {"real", "vector", "spd"}, default="real"
        A float, a vector of floats, or a symmetric positive definite matrix
        (given as a positive float ``g`` for ``g I``, a vector of positive
        floats for a diagonal, or the matrix).
    size : int, callable or None
        Length of a vector or order of a matrix: a number, or a function of
        the block's structure (``lambda model: model.q``); ``None`` for a
        vector of any length of at least ``min_size``.
    min_size : int, default=1
        Shortest vector when ``size`` is ``None``.
    scalar_ok : bool, default=False
        A vector parameter also takes one float, broadcast to every entry.
    fill : callable or None
        ``fill(structure) -> value`` used when the factory receives ``None``.
    initial : bool, default=False
        The parameter is an initial state, not a constant of the equations
        (it is not passed to the generated code).
    increasing : bool, default=False
        A vector whose entries must increase strictly.
    default_doc : str or None
        The default in words, for a ``None`` default that ``fill`` replaces
        (``"zeros"``).
    optional : bool, default=False
        ``None`` is a value of its own (a feature switched off): it passes
        the check, and a study has no name for it.

    Examples
    --------
    >>> from hysteresis_ftc.declare import Param
    >>> tau = Param("tau", "Time constant in seconds.", low=0.0, closed="neither")
    >>> tau.check("my_lag", 1)
    1.0
    >>> tau.check("my_lag", -1.0)
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'tau' parameter of my_lag must be a finite float >
    0.0. Got -1.0 instead.
    """

    name: str
    doc: str = ""
    low: float | None = None
    high: float | None = None
    closed: str = "both"
    kind: str = "real"
    size: int | Callable[[Any], int] | None = None
    min_size: int = 1
    scalar_ok: bool = False
    fill: Callable[[Any], Any] | None = None
    initial: bool = False
    increasing: bool = False
    default_doc: str | None = None
    optional: bool = False

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise ValueError(f"Param {self.name!r}: kind must be one of {_KINDS}")

    # -- sizes and domains -----------------------------------------------
    def length(self, structure: Any) -> int | None:
        """The declared length or order, or ``None`` when any length goes."""
        if callable(self.size):
            return int(self.size(structure))
        return self.size

    def domain(self) -> str:
        """The domain in words: ``> 0``, ``>= 0 and <= 1``, or ``""``."""
        lo = ">=" if self.closed in ("both", "left") else ">"
        hi = "<=" if self.closed in ("both", "right") else "<"
        parts = ([f"{lo} {_num(self.low)}"] if self.low is not None else []) + (
            [f"{hi} {_num(self.high)}"] if self.high is not None else [])
        return " and ".join(parts)

    def type_text(self) -> str:
        """The numpydoc type line, without the default."""
        dom = self.domain()
        if self.kind == "real":
            return ("float or None" if self.optional else "float") + (f", {dom}" if dom else "")
        if self.kind == "spd":
            return "float, sequence of floats, or SPD matrix" + (
                f", {dom}" if dom else "")
        size = self.size if isinstance(self.size, int) else "n"
        text = f"sequence of {size} floats" + (f", each {dom}" if dom else "")
        if self.scalar_ok:
            text = "float or " + text
        return text + (", increasing" if self.increasing else "")

    # -- checking -----------------------------------------------------------
    def check(self, caller: str, value: Any, structure: Any = None,
              label: str | None = None) -> Any:
        """``value`` checked against the declaration: a float or an array.

        ``label`` is the parameter's name in the message (default
        ``name``).
        """
        label = label or self.name
        if value is None and self.optional:
            return None
        if value is None and self.fill is not None:
            value = self.fill(structure)
        if self.kind == "real":
            return check_real(caller, label, value, low=self.low, high=self.high,
                              closed=self.closed)
        n = self.length(structure)
        if self.kind == "spd":
            if n is None:
                raise TypeError(f"Param {self.name!r}: an spd parameter needs a size")
            return check_spd(caller, label, value, size=n)
        if n is None:
            if isinstance(value, (str, bytes)) or not np.iterable(value):
                fail(caller, label, f"a sequence of at least {self.min_size} finite "
                     "floats" + (f", each {self.domain()}" if self.domain() else ""),
                     value, TypeError)
            n = len(list(value))
            if n < self.min_size:
                fail(caller, label, f"a sequence of at least {self.min_size} floats",
                     value)
        arr = check_vector(caller, label, value, length=n, low=self.low,
                           high=self.high, closed=self.closed, scalar_ok=self.scalar_ok)
        if self.increasing and np.any(np.diff(arr) <= 0):
            fail(caller, label, "strictly increasing" + (
                f" and each {self.domain()}" if self.domain() else ""), value)
        return arr

    # -- the names a study varies --------------------------------------------
    def entries(self, value: Any) -> list[tuple[str, float | None]]:
        """``[(suffix, float)]``: the names of this parameter's entries.

        A float is one entry with suffix ``""``; a vector one per index
        (``"[0]"``, ``"[1]"``, ...); a matrix ``""`` (the whole matrix as
        ``value * I``, its value when the matrix is one) and, for an order
        above one, ``"[i]"`` for each diagonal entry.
        """
        if value is None and self.optional:
            return []
        if self.kind == "real":
            return [("", float(value))]
        arr = np.asarray(value, dtype=float)
        if self.kind == "vector":
            return [(f"[{i}]", float(v)) for i, v in enumerate(arr)]
        d = np.diag(arr)
        whole = float(d[0]) if np.array_equal(arr, d[0] * np.eye(arr.shape[0])) else None
        out = [("", whole)]
        if arr.shape[0] > 1:
            out += [(f"[{i}]", float(v)) for i, v in enumerate(d)]
        return out

    def with_entry(self, value: Any, suffix: str, new: float) -> Any:
        """The whole parameter ``value`` with the entry ``suffix`` set to ``new``."""
        if self.kind == "real":
            return new
        arr = np.array(value, dtype=float)
        if self.kind == "spd" and suffix == "":
            return new * np.eye(arr.shape[0])
        i = int(suffix[1:-1])
        if self.kind == "spd":
            arr[i, i] = new
        else:
            arr[i] = new
        return arr


def _num(x):
    return repr(float(x)) if float(x) != int(x) else str(int(x))


@dataclass(frozen=True)
class Constraint:
    """A condition that ties several parameters together.

    ``holds(values) -> bool`` is checked after every parameter's own
    domain; when it fails, the message names ``name`` (the parameter it is
    about) and says ``expected``.

    Examples
    --------
    >>> from hysteresis_ftc.declare import Constraint, Param, check_values
    >>> params = [Param("chi1", "Loop shape."), Param("chi2", "Loop shape.")]
    >>> bounded = Constraint("chi1", "a float >= abs(chi2) = {chi2}",
    ...                      lambda values: values["chi1"] >= abs(values["chi2"]))
    >>> check_values("my_block", params, {"chi1": 0.2, "chi2": 0.5}, constraints=[bounded])
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'chi1' parameter of my_block must be a float >=
    abs(chi2) = 0.5. Got 0.2 instead.
    """

    name: str
    expected: str
    holds: Callable[[dict[str, Any]], bool]

    def check(self, caller: str, values: dict[str, Any]) -> None:
        if not self.holds(values):
            fail(caller, self.name, self.expected.format(**values), values[self.name])


def check_values(caller: str, params: Sequence[Param], values: dict[str, Any],
                 structure: Any = None, constraints: Sequence[Constraint] = (),
                 labels: dict[str, str] | None = None) -> dict[str, Any]:
    """Every declared parameter of ``values`` checked, then the constraints.

    Returns
    -------
    dict
        The checked values, by name, in the order of ``params``.

    Examples
    --------
    >>> from hysteresis_ftc.declare import Param, check_values
    >>> params = [Param("tau", "Time constant.", low=0.0, closed="neither"),
    ...           Param("w0", "Initial state.", initial=True)]
    >>> check_values("my_lag", params, {"tau": 1, "w0": 0})
    {'tau': 1.0, 'w0': 0.0}
    """
    labels = labels or {}
    out = {p.name: p.check(caller, values.get(p.name), structure, labels.get(p.name))
           for p in params}
    for c in constraints:
        c.check(caller, out)
    return out


_PLACEHOLDER = re.compile(r"^( *)\{parameters\}$", re.M)


def document(params: Sequence[Param], *, before: Sequence[tuple[str, str, str]] = (),
             after: Sequence[tuple[str, str, str]] = ()) -> Callable[[F], F]:
    """A decorator that writes the ``Parameters`` entries of ``params``.

    The docstring holds a line ``{parameters}``, replaced by one numpydoc
    entry per declared parameter (type, domain, default from the
    signature, meaning). ``before`` and ``after`` are ``(name, type, doc)``
    entries of arguments that are not numeric parameters (``name``,
    ``model``). The decorator checks at import that the signature has
    exactly these arguments, so a declaration and its factory cannot drift
    apart.

    Examples
    --------
    >>> from hysteresis_ftc.declare import Param, document
    >>> @document([Param("tau", "Time constant in seconds.", low=0.0, closed="neither")])
    ... def my_lag(*, tau=0.1):
    ...     '''A first-order lag.
    ...
    ...     Parameters
    ...     ----------
    ...     {parameters}
    ...     '''
    >>> print(my_lag.__doc__.split("----------")[1].strip())
    tau : float, > 0, default=0.1
            Time constant in seconds.
    """
    def decorate(fn):
        sig = inspect.signature(fn)
        declared = [name for name, _, _ in before] + [p.name for p in params] + [
            name for name, _, _ in after]
        if sorted(sig.parameters) != sorted(declared):
            raise TypeError(f"{fn.__name__}: signature {list(sig.parameters)} does not "
                            f"match its declared parameters {declared}")
        fn.declared_params = tuple(params)
        if fn.__doc__ is None and sys.flags.optimize >= 2:  # python -OO: no docstrings
            return fn
        match = _PLACEHOLDER.search(fn.__doc__ or "")
        if match is None:
            raise TypeError(f"{fn.__name__}: docstring has no {{parameters}} line")
        indent = match.group(1)

        def entry(name, type_text, doc, default_doc=None):
            default = sig.parameters[name].default
            head = f"{name} : {type_text}"
            if default_doc is not None:
                head += f", default={default_doc}"
            elif default is not inspect.Parameter.empty:
                head += f", default={default!r}"
            body = textwrap.fill(" ".join(doc.split()), 72 - len(indent)) if doc else ""
            return head + ("\n" + textwrap.indent(body, "    ") if body else "")

        entries = [entry(*b) for b in before]
        entries += [entry(p.name, p.type_text(), p.doc, p.default_doc) for p in params]
        entries += [entry(*a) for a in after]
        text = textwrap.indent("\n".join(entries), indent)
        fn.__doc__ = fn.__doc__[:match.start()] + text + fn.__doc__[match.end():]
        fn.declared_params = tuple(params)
        return fn

    return decorate
