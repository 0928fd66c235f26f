"""The base class of the failure patterns: what the switch, the detector,
the studies and the assumption checks ask of a failure."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, ClassVar

from ..declare import Param, check_values

__all__ = ["Failure", "AT"]

#: The failure instant, a field of every failure.
AT = Param("at", "Failure instant ``t_jF`` in seconds.", low=0.0)


class Failure:
    """One failure of one actuator: the failure model (3) from an instant on.

    After its instant ``at`` the failed actuator delivers
    ``u_j = rho_j(t) v_j + u_kj``: a subclass says which ``rho_j`` and
    ``u_kj`` (:attr:`effectiveness`, :attr:`drift`, :attr:`stuck_value`),
    whether it is a total loss (:attr:`stuck`, which counts for Assumption 2),
    how long it lasts (:meth:`pieces`) and how it reads in words
    (:meth:`describe`). Its numeric fields are declared once in
    ``PARAMS``; their checks, and the names a study varies
    (``failure1.at``, ``failure1.rho``), follow from them.

    A new failure pattern is one module of :mod:`hysteresis_ftc.failures`
    with a frozen dataclass derived from this class: the failure switch
    (:func:`~hysteresis_ftc.blocks.failure_switch`), the assumption checks,
    the failure detector's report, the figures and the study files
    (``{ kind = "ClassName", ... }``) then take it, with no other file
    edited.

    Attributes
    ----------
    PARAMS : tuple of Param
        The declared numeric fields (``at`` among them).
    stuck : bool
        Whether the failure is a total loss of effectiveness (TLOE), of
        which Assumption 2 allows at most ``m - 1`` at a time.
    diagnosis : str
        The word a failure detector's diagnosis of this failure is
        (``"stuck"``, ``"partial"``), or ``"unknown"`` for a pattern that
        none of its hypotheses describes.

    Examples
    --------
    >>> from hysteresis_ftc.failures import Failure, Stuck
    >>> failure = Stuck(at=1.0, value=3.0)
    >>> isinstance(failure, Failure), failure.stuck, failure.diagnosis
    (True, True, 'stuck')
    >>> failure.effectiveness, failure.stuck_value, failure.describe()
    (0.0, 3.0, 'stuck at 3')
    """

    PARAMS: ClassVar[tuple[Param, ...]] = (AT,)
    stuck: ClassVar[bool] = False
    diagnosis: ClassVar[str] = "unknown"
    at: float

    def __post_init__(self) -> None:
        self._check_fields()

    def _check_fields(self) -> None:
        """Check the declared fields in place, with the house messages."""
        values = check_values(type(self).__name__, self.PARAMS,
                              {p.name: getattr(self, p.name) for p in self.PARAMS})
        for name, value in values.items():
            object.__setattr__(self, name, value)

    # -- what the failure does while it acts -------------------------------------
    @property
    def effectiveness(self) -> float:
        """The constant factor of ``rho_j`` in (3) while the failure acts."""
        return 1.0

    @property
    def drift(self) -> tuple[Any, Any] | None:
        """``(expression, time symbol)`` of an effectiveness that varies in
        time, which multiplies :attr:`effectiveness`; ``None`` for a constant one."""
        return None

    @property
    def stuck_value(self) -> float:
        """``u_kj`` of (3) while the failure acts."""
        return 0.0

    def check_on(self, t0: float, t1: float) -> None:
        """Raise ``ValueError`` if the failure leaves its domain on ``[t0, t1]``.

        :func:`hysteresis_ftc.simulate` calls it on the horizon before the
        first step; a constant failure has nothing to check.
        """

    def describe(self) -> str:
        """What the failure does, in a few words (``"stuck at 40"``, ``"at 40 %"``)."""
        return type(self).__name__

    # -- when it acts ---------------------------------------------------------------
    def pieces(self, end: float) -> list[tuple[float, float, Failure]]:
        """``[(start, end, failure)]``: when the failure acts, and as what.

        Parameters
        ----------
        end : float
            The instant the next failure of the actuator begins (``inf`` when
            none does).

        Returns
        -------
        list of (float, float, Failure)
            By default the failure itself from ``at`` to ``end``; a failure
            that ends earlier, or acts as another one, says so.
        """
        return [(float(self.at), float(end), self)]

    # -- the names a study varies ---------------------------------------------------------
    def fields(self) -> list[tuple[Param, Failure]]:
        """``[(Param, owner)]``: the declared fields, and the failure that holds each."""
        return [(p, self) for p in self.PARAMS]

    def replace(self, field: str, value: float) -> Failure:
        """A copy with the declared field ``field`` set to ``value``."""
        return dataclasses.replace(self, **{field: value})  # type: ignore[type-var]

    # -- study files ------------------------------------------------------------------------
    @classmethod
    def from_spec(cls, fields: dict[str, Any], parse: Callable[[Any], Any]) -> Failure:
        """The failure of a study file's table (its keys but ``kind``).

        ``parse`` reads a nested failure table (for a failure that holds
        another one).
        """
        return cls(**fields)
