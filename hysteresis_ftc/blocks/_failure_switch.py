"""Actuator failure switch: the failure model (3), with any failure pattern."""

from __future__ import annotations

import functools
import math
from typing import Any

import control as ct
import numpy as np
import sympy as sp

from ..declare import Law, Param, block_info, check_name, factory, fail
from ..failures import check_failure, failure_entries, segments, with_failure_entry

__all__ = ["failure_switch", "LAW"]


def _equations(t, x, u, p, drifts):
    """(3) piece by piece: ``u = rho_k v + u_k`` on ``[start_k, end_k)``, else ``v``.

    ``drifts`` holds, per piece, ``None`` (a constant ``rho_k``) or an
    effectiveness that varies in time as ``(expression, time symbol)``,
    which multiplies ``rho_k``
    (:attr:`~hysteresis_ftc.failures.Failure.drift`).
    """
    (v,) = u
    pieces = []
    for k, drift in enumerate(drifts):
        rho = p["rho"][k] if drift is None else p["rho"][k] * drift[0].xreplace({drift[1]: t})
        pieces += [(v, t < p["start"][k]), (rho * v + p["u_k"][k], t < p["end"][k])]
    return [sp.Piecewise(*pieces, (v, True))], []


def _pieces(structure):
    return len(structure)


#: The declaration of the failure switch (3). Its numeric parameters are
#: the pieces of the failure pattern; the names a study varies are the
#: pattern's own fields (:func:`hysteresis_ftc.failures.failure_entries`).
LAW = Law(
    "failure_switch",
    params=[Param(name, doc, kind="vector", size=_pieces) for name, doc in (
        ("start", "Instants each piece of the pattern begins."),
        ("end", "Instants each piece ends (inf: never)."),
        ("rho", "Effectiveness of each constant piece."),
        ("u_k", "Stuck value of each piece."))],
    ports=lambda structure: ([], ["v"], ["u"]),
    equations=_equations,
    events=lambda values: sorted({float(e) for e in (*values["start"], *values["end"])
                                  if math.isfinite(e)}),
)


@factory((), before=[("name", "str", "Block name used in the interconnection."),
                     ("failure", "None, a failure, or a list of failures sorted by at",
                      "``None`` is a healthy actuator (``u = v``). "
                      "``PartialLoss(at, rho)`` gives ``u = rho v`` from ``at`` on; "
                      "``Stuck(at, value)`` gives ``u = value`` (``value = 0``: "
                      "floating); ``Drifting(at, rho)`` gives ``u = rho(t) v``; "
                      "``Intermittent(failure, until)`` ends a failure at "
                      "``until``. A list is a sequence of failures, each lasting "
                      "until the next begins or its own end; see "
                      ":mod:`hysteresis_ftc.failures`.")])
def failure_switch(*, name: str = "failure", failure: Any = None) -> ct.NonlinearIOSystem:
    """Actuator failure switch: ``u = rho v + u_k`` while a failure lasts (3).

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        Input ``v``; output ``u``; no state. The instants where a failure
        begins or ends are discontinuities that
        :func:`hysteresis_ftc.simulate` integrates across segment by segment.

    Examples
    --------
    >>> from hysteresis_ftc.blocks import failure_switch
    >>> from hysteresis_ftc.failures import Stuck
    >>> sw = failure_switch(name="failure1", failure=Stuck(at=3.0, value=45.0))
    >>> float(sw.output(2.9, [], [10.0])[0]), float(sw.output(3.0, [], [10.0])[0])
    (10.0, 45.0)
    """
    name = check_name(LAW.factory, name)
    failure = check_failure(LAW.factory, "failure", failure)
    pieces: list[tuple[float, float, Any]] = segments(failure) or [(math.inf, math.inf, None)]
    drifts = tuple(None if f is None else f.drift for _, _, f in pieces)
    values = {
        "start": np.array([s for s, _, _ in pieces]),
        "end": np.array([e for _, e, _ in pieces]),
        "rho": np.array([1.0 if f is None else f.effectiveness for _, _, f in pieces]),
        "u_k": np.array([0.0 if f is None else f.stuck_value for _, _, f in pieces]),
    }
    checks = [functools.partial(_check_failure, f, s, e) for s, e, f in pieces
              if f is not None]
    sys = LAW.build(name, values, drifts, info=dict(failure=failure), checks=checks)
    record = block_info(sys)
    assert record is not None  # LAW.build attaches it
    # the switch's parameters are its pattern's fields (failure1.at, failure1.value)
    record.entries = lambda: [(k, v) for k, v, _ in failure_entries(failure)]
    record.rebuild = functools.partial(_with_fields, name, failure)
    return sys


def _with_fields(name, failure, **changes):
    """The switch ``name`` with some fields of its pattern changed (``at``, ``at[1]``)."""
    for entry, value in changes.items():
        try:
            failure = with_failure_entry(failure, entry, value)
        except KeyError:
            fields = [k for k, _, _ in failure_entries(failure)]
            fail(LAW.factory, entry, f"a field of the failure {failure!r} "
                 f"(its fields are {fields})", value)
    return failure_switch(name=name, failure=failure)


def _check_failure(failure, start, end, t_final):
    """A failure stays in its domain while it lasts within the horizon (a
    drifting effectiveness in (0, 1])."""
    failure.check_on(start, min(end, t_final))
