"""The interface every driver of :func:`~hysteresis_ftc.simulate` implements."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from .._run import Outcome, Run

__all__ = ["Driver"]


class Driver(ABC):
    """What integrates one simulation's segments.

    A subclass sets the class attributes and implements :meth:`segment`;
    :meth:`available`, :meth:`refuses`, :meth:`claims` and :meth:`prepare`
    have defaults.

    Parameters
    ----------
    run : Run
        The simulation: its loop, compiled plan, memories, options and
        guards.

    Attributes
    ----------
    name : str
        The value of ``simulate(driver=...)`` that selects it.
    rank : int
        Its place in the order ``driver="auto"`` tries the drivers (lower
        first).
    methods : tuple of str
        The methods it integrates with (``simulate(method=...)``); empty for
        a driver with one method of its own, which takes ``method=None``.
    default_method : str or None
        The method used when none is given.
    label : str
        The method's name in messages and ``solver_stats`` when it is the
        driver's own (``"CVODE"``).
    steps, nfev, njev : int or None
        Solver steps (or step attempts), right-hand-side and Jacobian
        evaluations so far, reported in ``response.solver_stats``.

    Examples
    --------
    >>> from hysteresis_ftc.simulation import Driver
    >>> from hysteresis_ftc.simulation.drivers import DRIVERS
    >>> all(issubclass(cls, Driver) for cls in DRIVERS.values())
    True
    >>> sorted(DRIVERS)
    ['cvode', 'input_output_response', 'rk4']
    """

    name: ClassVar[str] = ""
    rank: ClassVar[int] = 100
    methods: ClassVar[tuple[str, ...]] = ()
    default_method: ClassVar[str | None] = None
    label: ClassVar[str] = ""

    def __init__(self, run: Run):
        self.run = run
        self.steps: int | None = 0
        self.nfev: int | None = None
        self.njev: int | None = None

    @classmethod
    def available(cls) -> bool:
        """Whether what the driver needs is installed."""
        return True

    @classmethod
    def missing(cls) -> str:
        """How to install what the driver needs (when :meth:`available` is false)."""
        return ""

    @classmethod
    def refuses(cls, method: str | None, plan: Any, *, compiled: bool) -> str | None:
        """Why the driver cannot integrate with ``method`` (``None`` if it can)."""
        if method is None or method in cls.methods:
            return None
        if not cls.methods:
            return f"{cls.label or cls.name} has one method of its own and takes none"
        return f"{cls.name} integrates with one of {list(cls.methods)}"

    @classmethod
    def claims(cls, method: str | None, plan: Any) -> bool:
        """Whether ``driver="auto"`` takes this driver for ``method`` and ``plan``."""
        return cls.available() and cls.refuses(method, plan, compiled=plan is not None) is None

    @classmethod
    def prepare(cls, run: Run) -> None:
        """Compile what the driver compiles lazily, before the clock of
        ``timeout`` starts (nothing by default)."""
        return None

    def method_name(self) -> str:
        """The method in messages and ``solver_stats``."""
        return self.run.method or self.default_method or self.label

    @abstractmethod
    def segment(self, t0: float, t1: float, times: np.ndarray, y0: np.ndarray,
                keep: np.ndarray) -> Outcome:
        """Integrate ``[t0, t1]`` from the solver's state ``y0``.

        Parameters
        ----------
        t0, t1 : float
            The segment, between two failure instants.
        times : numpy.ndarray
            The output times in it (``t0`` and ``t1`` among them).
        y0 : numpy.ndarray
            The solver's state at ``t0``.
        keep : numpy.ndarray
            The output times to report.

        Returns
        -------
        Outcome
            The states at the times of ``keep`` reached, and what stopped
            the run if something did.
        """
