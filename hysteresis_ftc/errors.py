"""The toolbox's exception classes.

Bad input raises :class:`ParameterError` (a ``ValueError``) or
:class:`ParameterTypeError` (a ``TypeError``, and a :class:`ParameterError`
too), which carry the function the user called, the parameter, what was
expected and the value received, and compose the house message from them::

    The 'chi1' parameter of bouc_wen_actuator must be a finite float > 0.
    Got -1.0 instead.

A function that forwards a user's argument to another one reports the
error under its own name with
:meth:`~hysteresis_ftc.errors.ParameterError.renamed`, without parsing the
message. A run that stops raises :class:`SimulationError`, with the reason,
the time reached and the response so far.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ParameterError", "ParameterTypeError", "parameter_error", "SimulationError"]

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
    >>> again = err.renamed("closed_loop", "chi1 of actuator1")
    >>> again.caller, again.parameter, again.expected, again.value
    ('closed_loop', 'chi1 of actuator1', 'a finite float > 0', -1.0)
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

    Examples
    --------
    >>> from hysteresis_ftc.errors import ParameterTypeError, parameter_error
    >>> error = parameter_error("my_block", "gain", "a float", "x", TypeError)
    >>> isinstance(error, ParameterTypeError), isinstance(error, TypeError)
    (True, True)
    >>> str(error)
    "The 'gain' parameter of my_block must be a float. Got 'x' instead."
    """
    cls = ParameterTypeError if issubclass(kind, TypeError) else ParameterError
    return cls(caller, parameter, expected, value)


class SimulationError(RuntimeError):
    """The integration of a closed loop failed.

    Raised by :func:`hysteresis_ftc.simulate` and
    :func:`hysteresis_ftc.sensing.simulate_sampled`.

    Parameters
    ----------
    message : str
        What stopped the run, when and where.
    t_reached, solver_message, response, reason, block, signal
        See the attributes.

    Attributes
    ----------
    t_reached : float
        The last time the solver reached.
    solver_message : str
        The solver's own message.
    response : control.TimeResponseData or None
        The response up to ``t_reached`` on the requested time grid.
    reason : str
        What stopped the run: ``"timeout"`` (the wall-clock ``timeout``),
        ``"state_bound"``, ``"max_steps"``, ``"nonfinite"`` (a state or
        derivative became NaN or infinite), ``"exception"`` (the right-hand
        side raised), ``"guard"`` (a block's guard, such as the plant's
        floor on ``|beta_j|``) or ``"solver"`` (the solver's own failure).
    block, signal : str or None
        The block and signal where the value first became non-finite, or
        the block whose equations raised, when that can be found.
    """

    def __init__(self, message: str, *, t_reached: float, solver_message: str,
                 response: Any = None, reason: str = "solver", block: str | None = None,
                 signal: str | None = None):
        super().__init__(message)
        self.t_reached = t_reached
        self.solver_message = solver_message
        self.response = response
        self.reason = reason
        self.block = block
        self.signal = signal
