"""Total loss of effectiveness (TLOE): the actuator stuck, or floating, (3) with ``rho = 0``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..declare import Param
from ._base import AT, Failure

__all__ = ["Stuck", "EXAMPLE"]


@dataclass(frozen=True)
class Stuck(Failure):
    """Total loss of effectiveness from ``at`` on: ``u = value``.

    Parameters
    ----------
    at : float, >= 0
        Failure instant ``t_jF`` in seconds.
    value : float, default=0.0
        The stuck output ``u_kj``; ``0`` is a floating actuator.

    Examples
    --------
    >>> from hysteresis_ftc.failures import Stuck
    >>> Stuck(at=3.0, value=45.0).describe(), Stuck(at=3.0).describe()
    ('stuck at 45', 'floating')
    """

    at: float
    value: float = 0.0

    PARAMS: ClassVar = (AT, Param("value", "The stuck output ``u_kj``; 0 is a floating "
                                           "actuator."))
    stuck: ClassVar[bool] = True
    diagnosis: ClassVar[str] = "stuck"

    @property
    def effectiveness(self) -> float:
        """``rho_j`` after the failure (0 for a stuck actuator)."""
        return 0.0

    @property
    def stuck_value(self) -> float:
        """``u_kj`` after the failure."""
        return self.value

    def describe(self) -> str:
        """``"stuck at 45"``, or ``"floating"`` for a value of 0."""
        return "floating" if self.value == 0 else f"stuck at {self.value:g}"


#: A typical failure as a study file writes it (its table without ``kind``):
#: ``Stuck.from_spec(EXAMPLE, ...)``.
EXAMPLE = {"at": 1.0, "value": 2.0}
