"""Partial loss of effectiveness (PLOE), the failure model (3) with ``0 < rho < 1``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..declare import Param
from ._base import AT, Failure

__all__ = ["PartialLoss", "EXAMPLE"]


@dataclass(frozen=True)
class PartialLoss(Failure):
    """Partial loss of effectiveness from ``at`` on: ``u = rho * v``.

    Parameters
    ----------
    at : float, >= 0
        Failure instant ``t_jF`` in seconds.
    rho : float, 0 < rho < 1
        Remaining effectiveness ``rho_j`` of (3).

    Examples
    --------
    >>> from hysteresis_ftc.failures import PartialLoss
    >>> PartialLoss(at=6.0, rho=0.4).describe()
    'at 40 %'
    """

    at: float
    rho: float

    PARAMS: ClassVar = (AT, Param("rho", "Remaining effectiveness ``rho_j`` of (3).",
                                  low=0.0, high=1.0, closed="neither"))
    diagnosis: ClassVar[str] = "partial"

    @property
    def effectiveness(self) -> float:
        """``rho_j`` after the failure."""
        return self.rho

    def describe(self) -> str:
        """``"at 40 %"``."""
        return f"at {100 * self.rho:g} %"


#: A typical failure as a study file writes it (its table without ``kind``):
#: ``PartialLoss.from_spec(EXAMPLE, ...)``.
EXAMPLE = {"at": 1.0, "rho": 0.5}
