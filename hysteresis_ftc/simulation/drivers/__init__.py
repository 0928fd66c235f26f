"""The drivers that integrate a loop's segments, one module each.

A driver is a :class:`~hysteresis_ftc.simulation.Driver` subclass in a module of this package, found
by being there (:data:`DRIVERS`): :func:`~hysteresis_ftc.simulate` takes
it by its ``name`` (``driver="cvode"``), or chooses it under
``driver="auto"`` by :meth:`~hysteresis_ftc.simulation.Driver.claims`, in the order of
``rank``. A driver is built for one run (a
:class:`~hysteresis_ftc.simulation.Run`) and integrates each segment
between two failure instants (:meth:`~hysteresis_ftc.simulation.Driver.segment`), returning what it
reached (:class:`~hysteresis_ftc.simulation.Outcome`); the response, the
error and its partial response are assembled from the outcomes the same
way whatever the driver.

* :class:`~hysteresis_ftc.simulation.drivers.cvode.CvodeDriver` -- SUNDIALS CVODE on the
  loop's generated code (the default with the ``fast`` extra);
* :class:`~hysteresis_ftc.simulation.drivers.solve_ivp.SolveIvpDriver` -- python-control's
  ``input_output_response`` over ``scipy.integrate.solve_ivp``;
* :class:`~hysteresis_ftc.simulation.drivers.rk4.Rk4Driver` -- the classical Runge-Kutta
  method with a fixed step, for a controller that switches.

A new integrator is a new module here.
"""

from __future__ import annotations

import importlib as _importlib
import inspect as _inspect
import pkgutil as _pkgutil

from ._base import Driver as Driver


def _discover() -> dict[str, type[Driver]]:
    found: dict[str, type[Driver]] = {}
    for info in sorted(_pkgutil.iter_modules(__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        module = _importlib.import_module(f"{__name__}.{info.name}")
        for obj in vars(module).values():
            if (_inspect.isclass(obj) and issubclass(obj, Driver) and obj is not Driver
                    and obj.__module__ == module.__name__ and obj.name):
                found[obj.name] = obj
    return dict(sorted(found.items(), key=lambda kv: (kv[1].rank, kv[0])))


#: The drivers, by name, in the order ``driver="auto"`` tries them.
DRIVERS = _discover()

__all__ = ["Driver", "DRIVERS", "choose"]


def choose(driver: str, method: str | None, plan: object) -> type[Driver]:
    """The driver class that integrates a run.

    Parameters
    ----------
    driver : str
        A name of :data:`DRIVERS`, or ``"auto"``: the first driver that
        :meth:`~hysteresis_ftc.simulation.Driver.claims` the method and plan.
    method : str or None
        The method asked for.
    plan : CompiledLoop or None
        The compiled loop, ``None`` for a loop simulated through
        python-control's own evaluation.

    Returns
    -------
    type
        A :class:`~hysteresis_ftc.simulation.Driver` subclass.

    Examples
    --------
    >>> from hysteresis_ftc.simulation.drivers import choose
    >>> choose("input_output_response", "RK45", None).__name__
    'SolveIvpDriver'
    >>> choose("auto", None, None).__name__  # no compiled plan: python-control's evaluation
    'SolveIvpDriver'
    """
    if driver != "auto":
        return DRIVERS[driver]
    for cls in DRIVERS.values():
        if cls.claims(method, plan):
            return cls
    raise LookupError(f"no driver integrates method {method!r}")  # pragma: no cover
