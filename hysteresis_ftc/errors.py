"""The toolbox's exception classes.

Bad input raises :class:`ParameterError` (a ``ValueError``) or
:class:`ParameterTypeError` (a ``TypeError``, and a :class:`ParameterError`
too), which carry the function the user called, the parameter, what was
expected and the value received, and compose the house message from them::

    The 'chi1' parameter of bouc_wen_actuator must be a finite float > 0.
    Got -1.0 instead.

A function that forwards a user's argument to another one reports the
error under its own name with
:meth:`~hysteresis_ftc.errors.ParameterError.renamed`, without
parsing the message. A run that stops raises
:class:`~hysteresis_ftc.SimulationError` (defined with the simulator).
"""

from __future__ import annotations

from typing import Any

__all__ = ["ParameterError", "ParameterTypeError", "parameter_error"]

#: Marks a value that was not given, so that ``None`` can be a value received.
_UNSET: Any = object()


class ParameterError(ValueError):
    """A parameter outside its domain; the message says which, where and why.

    Parameters
    ----------
    caller : str
        The function or class the user called (``"bouc_wen_actuator"``).
    parameter : str
        The parameter as the user gave it (``"chi1"``, ``"actuators[0]['chi1']"``).
    expected : str
        What it must be, as the end of the sentence "must be ..." (``"a
        finite float > 0"``).
    value : object
        The value received.

    Attributes
    ----------
    caller, parameter, expected, value
        As given.

    Examples
    --------
    >>> from hysteresis_ftc.errors import ParameterError
    >>> err = ParameterError("bouc_wen_actuator", "chi1", "a finite float > 0", -1.0)
    >>> str(err)
    "The 'chi1' parameter of bouc_wen_actuator must be a finite float > 0. Got -1.0 instead."
    >>> print(err.renamed("closed_loop", "actuators[0]['chi1']"))  # doctest: +NORMALIZE_WHITESPACE
    The "actuators[0]['chi1']" parameter of closed_loop must be a finite float > 0.
    Got -1.0 instead.
    """

    def __init__(self, caller: str, parameter: str, expected: str, value: Any = _UNSET):
        self.caller, self.parameter, self.expected = caller, parameter, expected
        self.value = value
        super().__init__(self.message())

    def message(self) -> str:
        """The house message: parameter, caller, expectation and value received."""
        got = "" if self.value is _UNSET else f" Got {self.value!r} instead."
        return f"The {self.parameter!r} parameter of {self.caller} must be {self.expected}.{got}"

    def renamed(self, caller: str, parameter: str | None = None) -> ParameterError:
        """The same error reported by ``caller`` (and under ``parameter``).

        Returns
        -------
        ParameterError
            Of the same class, with ``__cause__`` left for the caller to
            set (``raise err.renamed(...) from err``).
        """
        return type(self)(caller, self.parameter if parameter is None else parameter,
                          self.expected, self.value)

    def __reduce__(self):
        return (type(self), (self.caller, self.parameter, self.expected, self.value))


class ParameterTypeError(ParameterError, TypeError):
    """A parameter of the wrong kind (a string where a float is expected).

    A ``TypeError`` and a :class:`ParameterError`, with the same fields and
    message.
    """


def parameter_error(caller: str, parameter: str, expected: str, value: Any = _UNSET,
                    kind: type[Exception] = ValueError) -> ParameterError:
    """The :class:`ParameterError` (``kind=ValueError``) or
    :class:`ParameterTypeError` (``kind=TypeError``) of a bad parameter.

    Parameters
    ----------
    caller, parameter, expected, value
        See :class:`ParameterError`.
    kind : {ValueError, TypeError}, default=ValueError
        Which of the two classes.

    Returns
    -------
    ParameterError
    """
    cls = ParameterTypeError if issubclass(kind, TypeError) else ParameterError
    return cls(caller, parameter, expected, value)
