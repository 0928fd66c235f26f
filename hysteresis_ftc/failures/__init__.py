"""Actuator failure patterns for the failure model (3), and beyond Remark 1.

After an unknown instant ``t_jF`` actuator ``j`` delivers
``u_j = rho_j v_j + u_kj`` with ``rho_j u_kj = 0`` (the corrected form of
(3); Theory, item 7). The paper's two kinds of failure:

* :class:`PartialLoss` -- ``0 < rho_j < 1``, ``u_kj = 0``: partial loss of
  effectiveness (PLOE);
* :class:`Stuck` -- ``rho_j = 0``: total loss of effectiveness (TLOE), the
  actuator stuck at ``u_kj``; ``u_kj = 0`` is a floating actuator.

Remark 1 of the paper lets an actuator fail once and never recover. The
patterns beyond it, composable per actuator:

* :class:`Intermittent` -- a partial loss or a stuck actuator that ends at
  ``until``, the actuator healthy again;
* a sequence of failures on one actuator, a list sorted by ``at`` (for
  example ``[PartialLoss(at=2, rho=0.5), Stuck(at=5, value=10)]``): each
  lasts until the next begins, or until its own end;
* :class:`Drifting` -- an effectiveness ``rho(t)`` that varies in time,
  within ``(0, 1]``.

Each class declares its numeric fields once (with their domains); the
validation and the names a study varies (``failure1.at``, ``failure1.rho``,
``failure1.until``; ``failure1.at[k]`` for item ``k`` of a sequence) follow
from those declarations. At most ``m - 1`` actuators may be stuck at any
instant (Assumption 2); :func:`check_assumption_2` says when that fails.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..declare import Param, check_expr, check_values, fail

__all__ = ["PartialLoss", "Stuck", "Intermittent", "Drifting", "Failure",
           "check_failure", "segments", "stuck_intervals", "check_assumption_2",
           "failure_entries", "with_failure_entry"]

_AT = Param("at", "Failure instant ``t_jF`` in seconds.", low=0.0)


def _declared(obj):
    """Check the declared fields of a failure's dataclass in place."""
    values = check_values(type(obj).__name__, obj.PARAMS, {
        p.name: getattr(obj, p.name) for p in obj.PARAMS})
    for name, value in values.items():
        object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class PartialLoss:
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
    >>> PartialLoss(at=6.0, rho=0.4).effectiveness
    0.4
    >>> PartialLoss(at=1.0, rho=1.5)
    Traceback (most recent call last):
    ...
    ValueError: The 'rho' parameter of PartialLoss must be a finite float > 0.0 and < 1.0. ...
    """

    at: float
    rho: float

    PARAMS = (_AT, Param("rho", "Remaining effectiveness ``rho_j`` of (3).", low=0.0,
                         high=1.0, closed="neither"))

    def __post_init__(self):
        _declared(self)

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

    Examples
    --------
    The second actuator of the paper's Case 3, and a loop with it:

    >>> from hysteresis_ftc.failures import Stuck
    >>> from hysteresis_ftc.systems import paper
    >>> stuck = Stuck(at=3.0, value=40.0)
    >>> stuck.effectiveness, stuck.stuck_value
    (0.0, 40.0)
    >>> loop = paper.closed_loop_case(1, failures=[None, stuck])
    """

    at: float
    value: float = 0.0

    PARAMS = (_AT, Param("value", "The stuck output ``u_kj``; 0 is a floating actuator."))

    def __post_init__(self):
        _declared(self)

    @property
    def effectiveness(self):
        """``rho_j`` after the failure (0 for a stuck actuator)."""
        return 0.0

    @property
    def stuck_value(self):
        """``u_kj`` after the failure."""
        return self.value


@dataclass(frozen=True)
class Drifting:
    """An effectiveness that drifts in time from ``at`` on: ``u = rho(t) v``.

    Parameters
    ----------
    at : float, >= 0
        Instant the drift begins, in seconds.
    rho : sympy expression of ``t``
        The effectiveness ``rho(t)``; its values must stay in ``(0, 1]``,
        which :func:`hysteresis_ftc.simulate` checks on its horizon before
        the first step (for example ``1 - 0.6 * (1 - exp(-(t - 2)))``).
    t : sympy.Symbol, default=Symbol("t")
        The time symbol of ``rho``.
    """

    at: float
    rho: object
    t: object = None

    PARAMS = (_AT,)

    def __post_init__(self):
        import sympy as sp

        _declared(self)
        t = sp.Symbol("t") if self.t is None else self.t
        if not isinstance(t, sp.Symbol):
            fail("Drifting", "t", "a sympy Symbol", t, TypeError)
        rho = check_expr("Drifting", "rho", self.rho, "a sympy expression of t")
        if rho.free_symbols - {t}:
            fail("Drifting", "rho", f"an expression of {t} only", self.rho)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "rho", rho)

    def effectiveness_at(self, times):
        """``rho(t)`` at ``times`` (an array)."""
        import numpy as np
        import sympy as sp

        f = sp.lambdify(self.t, self.rho, modules="numpy")
        return np.broadcast_to(np.asarray(f(np.asarray(times, float)), float),
                               np.shape(times)).copy()

    def check_on(self, t0, t1, n=2001):
        """Raise ``ValueError`` unless ``rho(t)`` stays in (0, 1] on ``[t0, t1]``."""
        import numpy as np

        if t1 <= t0:
            return
        times = np.linspace(t0, t1, n)
        r = self.effectiveness_at(times)
        bad = ~(np.isfinite(r) & (r > 0.0) & (r <= 1.0))
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(
                f"The 'rho' parameter of Drifting must stay in (0, 1] while the "
                f"drift lasts; rho(t) = {self.rho} is {float(r[k])!r} at t = {times[k]:.6g} s.")


@dataclass(frozen=True)
class Intermittent:
    """A failure that ends: ``failure`` from its instant until ``until``.

    Parameters
    ----------
    failure : PartialLoss, Stuck or Drifting
        The failure while it lasts.
    until : float, > failure.at
        The instant the actuator is healthy again, in seconds.
    """

    failure: object
    until: float

    PARAMS = (Param("until", "The instant the actuator is healthy again, in seconds.",
                    low=0.0),)

    def __post_init__(self):
        if not isinstance(self.failure, (PartialLoss, Stuck, Drifting)):
            fail("Intermittent", "failure", "a PartialLoss, Stuck or Drifting",
                 self.failure, TypeError)
        _declared(self)
        if not self.until > self.failure.at:
            fail("Intermittent", "until", f"after the failure's instant at = "
                 f"{self.failure.at!r}", self.until)

    @property
    def at(self):
        """The instant the failure begins."""
        return self.failure.at


Failure = PartialLoss | Stuck | Drifting | Intermittent
_ONE = (PartialLoss, Stuck, Drifting, Intermittent)


def check_failure(caller, name, failure):
    """One actuator's failure pattern: ``None``, a failure, or a sorted list.

    Returns
    -------
    None, a failure, or a tuple of failures
        A list of one item becomes that item; an empty list ``None``.

    Raises
    ------
    TypeError
        For anything that is not a failure.
    ValueError
        For a list not sorted by ``at``, or whose items overlap (an
        :class:`Intermittent` that lasts beyond the next one's ``at``).
    """
    if failure is None or isinstance(failure, _ONE):
        return failure
    if isinstance(failure, (list, tuple)):
        items = list(failure)
        if not items:
            return None
        for k, f in enumerate(items):
            if not isinstance(f, _ONE):
                fail(caller, name, "a failure (PartialLoss, Stuck, Drifting, "
                     f"Intermittent) or a list of them sorted by at (item {k} is "
                     f"{f!r})", failure, TypeError)
        if len(items) == 1:
            return items[0]
        ats = [f.at for f in items]
        if any(b <= a for a, b in zip(ats, ats[1:])):
            fail(caller, name, "a list of failures sorted by their instants 'at', "
                 f"each later than the one before (the instants are {ats})", failure)
        for k, (f, g) in enumerate(zip(items, items[1:])):
            if isinstance(f, Intermittent) and f.until > g.at:
                fail(caller, name, "failures that do not overlap: item "
                     f"{k} lasts until {f.until!r}, after item {k + 1} begins at "
                     f"{g.at!r}", failure)
        return tuple(items)
    fail(caller, name, "None, a failure (PartialLoss(at, rho), Stuck(at, value), "
         "Drifting(at, rho), Intermittent(failure, until)) or a list of them sorted "
         "by at", failure, TypeError)


def _items(pattern):
    if pattern is None:
        return ()
    return pattern if isinstance(pattern, tuple) else (pattern,)


def segments(pattern):
    """``[(start, end, failure)]``: when each failure of ``pattern`` acts.

    ``failure`` is the underlying :class:`PartialLoss`, :class:`Stuck` or
    :class:`Drifting`; a failure lasts until its own ``until``, the next
    one's ``at``, or forever.
    """
    items = _items(pattern)
    out = []
    for k, f in enumerate(items):
        end = math.inf
        if k + 1 < len(items):
            end = items[k + 1].at
        base = f
        if isinstance(f, Intermittent):
            end, base = min(end, f.until), f.failure
        out.append((float(f.at), float(end), base))
    return out


def stuck_intervals(pattern):
    """``[(start, end)]`` during which the actuator is stuck."""
    return [(s, e) for s, e, f in segments(pattern) if isinstance(f, Stuck)]


def check_assumption_2(caller, name, patterns):
    """At most ``m - 1`` of the ``m`` actuators stuck at any instant.

    Raises
    ------
    ValueError
        Naming the instant and the actuators stuck then.
    """
    m = len(patterns)
    edges = sorted({s for p in patterns for s, _ in stuck_intervals(p)})
    for t in edges:
        stuck = [j + 1 for j, p in enumerate(patterns)
                 if any(s <= t < e for s, e in stuck_intervals(p))]
        if len(stuck) > m - 1:
            raise ValueError(
                f"The {name!r} parameter of {caller} makes {len(stuck)} of the "
                f"{m} actuators stuck; Assumption 2 allows at most m - 1 = {m - 1} "
                "total losses of effectiveness at any instant, since the remaining "
                f"actuators must still achieve the objective (actuators {stuck} are "
                f"stuck at t = {t:g} s). Got {list(patterns)!r} instead.")


def _fields(f):
    """``[(Param, owner)]``: the declared fields of one failure item."""
    if isinstance(f, Intermittent):
        return [(p, f.failure) for p in f.failure.PARAMS] + [(p, f) for p in f.PARAMS]
    return [(p, f) for p in f.PARAMS]


def failure_entries(pattern):
    """``[(name, value, Param)]``: the names a study varies in ``pattern``.

    One failure gives its fields (``at``, ``rho``, ``value``, ``until``); a
    sequence indexes them by position (``at[0]``, ``value[1]``).
    """
    items = _items(pattern)
    out = []
    for k, f in enumerate(items):
        suffix = f"[{k}]" if len(items) > 1 else ""
        out += [(p.name + suffix, float(getattr(owner, p.name)), p)
                for p, owner in _fields(f)]
    return out


def _replace(f, field, value):
    if isinstance(f, Intermittent) and field != "until":
        return dataclasses.replace(f, failure=dataclasses.replace(f.failure,
                                                                  **{field: value}))
    return dataclasses.replace(f, **{field: value})


def with_failure_entry(pattern, entry, value):
    """``pattern`` with the entry ``entry`` (a name of :func:`failure_entries`) set.

    Raises
    ------
    KeyError
        If ``pattern`` has no such entry.
    """
    names = {name for name, _, _ in failure_entries(pattern)}
    if entry not in names:
        raise KeyError(entry)
    items = list(_items(pattern))
    field, k = entry, 0
    if entry.endswith("]"):
        field, k = entry[:-1].split("[")[0], int(entry[:-1].split("[")[1])
    items[k] = _replace(items[k], field, value)
    return items[0] if len(items) == 1 else tuple(items)
