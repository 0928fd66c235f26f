"""The failure pattern of one actuator: no failure, one, or a sequence of them."""

from __future__ import annotations

import math
from typing import Any

from ..declare import Param, fail
from ._base import Failure

__all__ = ["Pattern", "check_failure", "segments", "stuck_intervals", "check_assumption_2",
           "failure_entries", "with_failure_entry"]

#: One actuator's failure pattern: ``None`` (healthy), a failure, or a tuple
#: of failures sorted by their instants.
Pattern = Failure | tuple[Failure, ...] | None


def check_failure(caller: str, name: str, failure: Any) -> Pattern:
    """One actuator's failure pattern: ``None``, a failure, or a sorted list.

    Parameters
    ----------
    caller, name : str
        The function and parameter named in messages.
    failure : None, Failure, or sequence of Failure

    Returns
    -------
    None, a failure, or a tuple of failures
        A list of one item becomes that item; an empty list ``None``.

    Raises
    ------
    hysteresis_ftc.errors.ParameterTypeError
        For anything that is not a failure.
    hysteresis_ftc.errors.ParameterError
        For a list not sorted by ``at``, or whose items overlap (a failure
        that lasts beyond the next one's ``at``).

    Examples
    --------
    >>> from hysteresis_ftc.failures import PartialLoss, Stuck, check_failure
    >>> check_failure("demo", "failure", [Stuck(at=1.0, value=3.0)])
    Stuck(at=1.0, value=3.0)
    >>> check_failure("demo", "failure", [PartialLoss(at=2.0, rho=0.5), Stuck(at=5.0, value=10.0)])
    (PartialLoss(at=2.0, rho=0.5), Stuck(at=5.0, value=10.0))
    """
    if failure is None or isinstance(failure, Failure):
        return failure
    if isinstance(failure, (list, tuple)):
        items = list(failure)
        if not items:
            return None
        for k, f in enumerate(items):
            if not isinstance(f, Failure):
                fail(caller, name, "a failure (PartialLoss, Stuck, Drifting, "
                     f"Intermittent, ...) or a list of them sorted by at (item {k} is "
                     f"{f!r})", failure, TypeError)
        if len(items) == 1:
            return items[0]
        ats = [f.at for f in items]
        if any(b <= a for a, b in zip(ats, ats[1:])):
            fail(caller, name, "a list of failures sorted by their instants 'at', "
                 f"each later than the one before (the instants are {ats})", failure)
        for k, (f, g) in enumerate(zip(items, items[1:])):
            ends = max(e for _, e, _ in f.pieces(math.inf))
            if math.isfinite(ends) and ends > g.at:
                fail(caller, name, "failures that do not overlap: item "
                     f"{k} lasts until {ends!r}, after item {k + 1} begins at "
                     f"{g.at!r}", failure)
        return tuple(items)
    fail(caller, name, "None, a failure (PartialLoss(at, rho), Stuck(at, value), "
         "Drifting(at, rho), Intermittent(failure, until), ...) or a list of them "
         "sorted by at", failure, TypeError)
    raise AssertionError("unreachable")  # pragma: no cover - fail raises


def _items(pattern: Pattern) -> tuple[Failure, ...]:
    if pattern is None:
        return ()
    return pattern if isinstance(pattern, tuple) else (pattern,)


def segments(pattern: Pattern) -> list[tuple[float, float, Failure]]:
    """``[(start, end, failure)]``: when each failure of ``pattern`` acts.

    ``failure`` is what acts on the piece (a failure that ends gives the
    failure it holds); a failure lasts until its own end, the next one's
    ``at``, or forever.

    Parameters
    ----------
    pattern : None, Failure or tuple of Failure

    Returns
    -------
    list of (float, float, Failure)

    Examples
    --------
    >>> from hysteresis_ftc.failures import Intermittent, PartialLoss, Stuck, segments
    >>> segments((PartialLoss(at=2.0, rho=0.5), Stuck(at=5.0, value=10.0)))
    [(2.0, 5.0, PartialLoss(at=2.0, rho=0.5)), (5.0, inf, Stuck(at=5.0, value=10.0))]
    >>> segments(Intermittent(Stuck(at=1.0, value=3.0), until=2.0))
    [(1.0, 2.0, Stuck(at=1.0, value=3.0))]
    """
    items = _items(pattern)
    out = []
    for k, f in enumerate(items):
        end = items[k + 1].at if k + 1 < len(items) else math.inf
        out += f.pieces(end)
    return out


def stuck_intervals(pattern: Pattern) -> list[tuple[float, float]]:
    """``[(start, end)]`` during which the actuator is stuck (a total loss).

    Examples
    --------
    >>> from hysteresis_ftc.failures import PartialLoss, Stuck, stuck_intervals
    >>> stuck_intervals((PartialLoss(at=2.0, rho=0.5), Stuck(at=5.0, value=10.0)))
    [(5.0, inf)]
    """
    return [(s, e) for s, e, f in segments(pattern) if f.stuck]


def check_assumption_2(caller: str, name: str, patterns: list[Pattern]) -> None:
    """At most ``m - 1`` of the ``m`` actuators stuck at any instant.

    Raises
    ------
    hysteresis_ftc.errors.ParameterError
        Naming the instant and the actuators stuck then.

    Examples
    --------
    >>> from hysteresis_ftc.failures import Stuck, check_assumption_2
    >>> check_assumption_2("demo", "failures", [Stuck(at=1.0, value=3.0), None])  # passes
    >>> check_assumption_2("demo", "failures", [Stuck(at=1.0, value=3.0), Stuck(at=2.0, value=0.0)])
    Traceback (most recent call last):
        ...
    hysteresis_ftc.errors.ParameterError: The 'failures' parameter of demo must be ...
    (actuators [1, 2] at t = 2 s). Got ... instead.
    """
    m = len(patterns)
    edges = sorted({s for p in patterns for s, _ in stuck_intervals(p)})
    for t in edges:
        stuck = [j + 1 for j, p in enumerate(patterns)
                 if any(s <= t < e for s, e in stuck_intervals(p))]
        if len(stuck) > m - 1:
            fail(caller, name, "failure patterns that leave the objective achievable: "
                 f"Assumption 2 allows at most m - 1 = {m - 1} total losses of "
                 "effectiveness at any instant, since the remaining actuators must still "
                 f"achieve the objective, but these make {len(stuck)} of the {m} actuators "
                 f"stuck (actuators {stuck} at t = {t:g} s)", list(patterns))


def failure_entries(pattern: Pattern) -> list[tuple[str, float, Param]]:
    """``[(name, value, Param)]``: the names a study varies in ``pattern``.

    One failure gives its fields (``at``, ``rho``, ``value``, ``until``); a
    sequence indexes them by position (``at[0]``, ``value[1]``).

    Examples
    --------
    >>> from hysteresis_ftc.failures import PartialLoss, Stuck, failure_entries
    >>> pattern = (PartialLoss(at=2.0, rho=0.5), Stuck(at=5.0, value=10.0))
    >>> [(name, value) for name, value, _ in failure_entries(pattern)]
    [('at[0]', 2.0), ('rho[0]', 0.5), ('at[1]', 5.0), ('value[1]', 10.0)]
    """
    items = _items(pattern)
    out = []
    for k, f in enumerate(items):
        suffix = f"[{k}]" if len(items) > 1 else ""
        out += [(p.name + suffix, float(getattr(owner, p.name)), p)
                for p, owner in f.fields()]
    return out


def with_failure_entry(pattern: Pattern, entry: str, value: float) -> Pattern:
    """``pattern`` with the entry ``entry`` (a name of :func:`failure_entries`) set.

    Raises
    ------
    KeyError
        If ``pattern`` has no such entry.

    Examples
    --------
    >>> from hysteresis_ftc.failures import PartialLoss, Stuck, with_failure_entry
    >>> with_failure_entry(Stuck(at=1.0, value=3.0), "value", 4.0)
    Stuck(at=1.0, value=4.0)
    >>> with_failure_entry((PartialLoss(at=2.0, rho=0.5), Stuck(at=5.0, value=10.0)), "at[1]", 6.0)
    (PartialLoss(at=2.0, rho=0.5), Stuck(at=6.0, value=10.0))
    """
    names = {name for name, _, _ in failure_entries(pattern)}
    if entry not in names:
        raise KeyError(entry)
    items = list(_items(pattern))
    field, k = entry, 0
    if entry.endswith("]"):
        field, k = entry[:-1].split("[")[0], int(entry[:-1].split("[")[1])
    items[k] = items[k].replace(field, value)
    return items[0] if len(items) == 1 else tuple(items)
