"""A failure that ends: the actuator healthy again, beyond Remark 1."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from ..declare import Param, fail
from ._base import Failure

__all__ = ["Intermittent", "EXAMPLE"]


@dataclass(frozen=True)
class Intermittent(Failure):
    """A failure that ends: ``failure`` from its instant until ``until``.

    Parameters
    ----------
    failure : Failure
        The failure while it lasts (a :class:`PartialLoss`, :class:`Stuck`,
        :class:`Drifting` or any other failure that does not end itself).
    until : float, > failure.at
        The instant the actuator is healthy again, in seconds.

    Examples
    --------
    >>> from hysteresis_ftc.failures import Intermittent, Stuck
    >>> Intermittent(Stuck(at=2.0, value=10.0), until=4.0).describe()
    'stuck at 10 until t = 4 s'
    """

    failure: Failure
    until: float

    PARAMS: ClassVar = (Param("until", "The instant the actuator is healthy again, in "
                                       "seconds.", low=0.0),)

    def __post_init__(self) -> None:
        if not isinstance(self.failure, Failure) or isinstance(self.failure, Intermittent):
            fail("Intermittent", "failure", "a failure that does not end itself (a "
                 "PartialLoss, Stuck, Drifting, ...)", self.failure, TypeError)
        self._check_fields()
        if not self.until > self.failure.at:
            fail("Intermittent", "until", f"after the failure's instant at = "
                 f"{self.failure.at!r}", self.until)

    @property
    def at(self) -> float:  # type: ignore[override]
        """The instant the failure begins."""
        return self.failure.at

    @property
    def stuck(self) -> bool:  # type: ignore[override]
        """Whether the failure, while it lasts, is a total loss."""
        return self.failure.stuck

    def pieces(self, end: float) -> list[tuple[float, float, Failure]]:
        """Its failure, from its instant to ``until`` (or ``end``, if earlier)."""
        return [(float(self.at), float(min(end, self.until)), self.failure)]

    def fields(self) -> list[tuple[Param, Failure]]:
        """The fields of its failure, then ``until``."""
        return self.failure.fields() + [(p, self) for p in self.PARAMS]

    def replace(self, field: str, value: float) -> Failure:
        """A copy with ``field`` (``until``, or a field of the failure) set."""
        if field == "until":
            return dataclasses.replace(self, until=value)
        return dataclasses.replace(self, failure=self.failure.replace(field, value))

    def describe(self) -> str:
        """Its failure's words and ``"until t = ... s"``."""
        return f"{self.failure.describe()} until t = {self.until:g} s"

    @classmethod
    def from_spec(cls, fields: dict[str, Any], parse: Callable[[Any], Any]) -> Failure:
        """The nested ``failure`` table is read with ``parse``."""
        fields = dict(fields)
        if "failure" in fields:
            fields["failure"] = parse(fields["failure"])
        return cls(**fields)


#: A typical failure as a study file writes it (its table without ``kind``):
#: ``Intermittent.from_spec(EXAMPLE, ...)``.
EXAMPLE = {"failure": {"kind": "Stuck", "at": 1.0, "value": 2.0}, "until": 2.0}
