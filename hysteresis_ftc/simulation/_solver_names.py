"""The names of the drivers and methods :func:`~hysteresis_ftc.simulate` integrates with.

Read off the drivers (:mod:`~hysteresis_ftc.simulation.drivers`), so that a
new driver's name and methods are taken by ``simulate``, a study's solver
options and a study file alike.
"""

from __future__ import annotations

from .drivers import DRIVERS as _FOUND
from .drivers.solve_ivp import SCIPY_METHODS as SCIPY_METHODS

__all__ = ["DRIVERS", "METHODS", "SCIPY_METHODS", "method_conflict"]

#: What integrates a loop's segments, by name (``"auto"`` chooses).
DRIVERS = ("auto", *_FOUND)

#: Every method some driver integrates with.
METHODS = tuple(dict.fromkeys(m for cls in _FOUND.values() for m in cls.methods))


def method_conflict(driver: str | None, method: str | None) -> str | None:
    """Why ``method`` cannot go with ``driver``, or ``None`` if it can.

    A driver with one method of its own (CVODE's BDF) takes none; another
    integrates with its own list. :func:`~hysteresis_ftc.simulate`, a
    study's solver options and a study file all refuse with this reason.

    Examples
    --------
    >>> from hysteresis_ftc.simulation import method_conflict
    >>> method_conflict("input_output_response", "RK45") is None
    True
    >>> print(method_conflict("cvode", "RK45"))  # doctest: +NORMALIZE_WHITESPACE
    CVODE integrates with its own method; a solve_ivp method needs
    driver='input_output_response' or 'auto'
    """
    cls = None if driver is None else _FOUND.get(driver)
    if cls is None or method is None:
        return None
    if not cls.methods:
        return (f"{cls.label or cls.name} integrates with its own method; a solve_ivp "
                "method needs driver='input_output_response' or 'auto'")
    if method not in cls.methods:
        return f"the {cls.name} driver integrates with one of {list(cls.methods)}"
    return None
