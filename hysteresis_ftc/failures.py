"""Actuator failure descriptions for the failure model (3).

After an unknown instant ``t_jF`` actuator ``j`` delivers
``u_j = rho_j v_j + u_kj`` with ``rho_j u_kj = 0`` (the corrected form of
(3); NOTES.md item 7). Two kinds of failure follow:

* :class:`PartialLoss` -- ``0 < rho_j < 1``, ``u_kj = 0``: partial loss of
  effectiveness (PLOE);
* :class:`Stuck` -- ``rho_j = 0``: total loss of effectiveness (TLOE), the
  actuator stuck at ``u_kj``; ``u_kj = 0`` is a floating actuator.

By Remark 1 an actuator fails at most once and never recovers, so a switch
takes one failure or none.
"""

from __future__ import annotations

from dataclasses import dataclass

from ._validation import check_real

__all__ = ["PartialLoss", "Stuck", "Failure", "check_failure"]


@dataclass(frozen=True)
class PartialLoss:
    """Partial loss of effectiveness from ``at`` on: ``u = rho * v``.

    Parameters
    ----------
    at : float, >= 0
        Failure instant ``t_jF`` in seconds.
    rho : float, 0 < rho < 1
        Remaining effectiveness ``rho_j`` of (3).
    """

    at: float
    rho: float

    def __post_init__(self):
        object.__setattr__(self, "at", check_real("PartialLoss", "at", self.at, low=0.0))
        object.__setattr__(self, "rho", check_real(
            "PartialLoss", "rho", self.rho, low=0.0, high=1.0, closed="neither"))

    @property
    def effectiveness(self):
        """``rho_j`` after the failure."""
        return self.rho

    @property
    def stuck_value(self):
        """``u_kj`` after the failure (0 for a partial loss)."""
        return 0.0


@dataclass(frozen=True)
class Stuck:
    """Total loss of effectiveness from ``at`` on: ``u = value``.

    Parameters
    ----------
    at : float, >= 0
        Failure instant ``t_jF`` in seconds.
    value : float, default=0.0
        The stuck output ``u_kj``; ``0`` is a floating actuator.
    """

    at: float
    value: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "at", check_real("Stuck", "at", self.at, low=0.0))
        object.__setattr__(self, "value", check_real("Stuck", "value", self.value))

    @property
    def effectiveness(self):
        """``rho_j`` after the failure (0 for a stuck actuator)."""
        return 0.0

    @property
    def stuck_value(self):
        """``u_kj`` after the failure."""
        return self.value


Failure = PartialLoss | Stuck


def check_failure(caller, name, failure):
    """Validate one failure description (``None``, PartialLoss or Stuck)."""
    if failure is None or isinstance(failure, (PartialLoss, Stuck)):
        return failure
    if isinstance(failure, (list, tuple)):
        if len(failure) > 1:
            kinds = [type(f).__name__ if f is not None else "None" for f in failure]
            what = ("a recovery" if any(f is None for f in failure[1:])
                    else "a second failure")
            raise ValueError(
                f"The {name!r} parameter of {caller} must be one failure or "
                f"None: an actuator fails at most once and never recovers "
                f"(Remark 1), so {what} is not allowed. Got {kinds} instead.")
        return check_failure(caller, name, failure[0] if failure else None)
    raise TypeError(
        f"The {name!r} parameter of {caller} must be None, PartialLoss(at, rho) "
        f"or Stuck(at, value). Got {failure!r} instead.")
