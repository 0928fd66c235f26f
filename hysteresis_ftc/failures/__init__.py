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

* :class:`Intermittent` -- a failure that ends at ``until``, the actuator
  healthy again;
* a sequence of failures on one actuator, a list sorted by ``at`` (for
  example ``[PartialLoss(at=2, rho=0.5), Stuck(at=5, value=10)]``): each
  lasts until the next begins, or until its own end;
* :class:`Drifting` -- an effectiveness ``rho(t)`` that varies in time,
  within ``(0, 1]``.

Every failure derives from :class:`Failure`, which declares its numeric
fields once (with their domains): the validation and the names a study
varies (``failure1.at``, ``failure1.rho``, ``failure1.until``;
``failure1.at[k]`` for item ``k`` of a sequence) follow from those
declarations. Each class is one module of this package, found by being
there (:data:`KINDS`); a new failure pattern is a new module (with an
``EXAMPLE``, a typical failure as a study file writes it), and the failure
switch, Assumption 2, the failure detector's report, the figures, study
files and the contract tests take it with no other file edited. At most
``m - 1`` actuators may be stuck at any instant (Assumption 2);
:func:`check_assumption_2` says when that fails.
"""

import importlib as _importlib
import inspect as _inspect
import pkgutil as _pkgutil
from typing import Any

from ._base import Failure as Failure
from ._patterns import (
    Pattern as Pattern,
    check_assumption_2 as check_assumption_2,
    check_failure as check_failure,
    failure_entries as failure_entries,
    segments as segments,
    stuck_intervals as stuck_intervals,
    with_failure_entry as with_failure_entry,
)


def _discover() -> tuple[dict[str, type[Failure]], dict[str, dict[str, Any]]]:
    """The failure classes of this package's public modules, by class name, and
    each module's ``EXAMPLE`` (a typical failure's study-file table)."""
    found: dict[str, type[Failure]] = {}
    examples: dict[str, dict[str, Any]] = {}
    for info in sorted(_pkgutil.iter_modules(__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        module = _importlib.import_module(f"{__name__}.{info.name}")
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if _inspect.isclass(obj) and issubclass(obj, Failure) and obj is not Failure:
                found[name] = obj
                examples[name] = dict(getattr(module, "EXAMPLE", {}))
    return found, examples


_FOUND = _discover()
#: The failure classes, by the name a study file gives as ``kind``.
KINDS = _FOUND[0]
#: A typical failure of each class, as a study file's table without ``kind``
#: (a module's ``EXAMPLE``); the contract tests build every class from it.
EXAMPLES = _FOUND[1]

__all__ = sorted(KINDS) + ["Failure", "KINDS", "EXAMPLES", "Pattern", "from_spec",
                           "check_failure", "segments", "stuck_intervals",
                           "check_assumption_2", "failure_entries", "with_failure_entry"]


def from_spec(spec: Any) -> Pattern:
    """One actuator's failure pattern from a study file's entry.

    Parameters
    ----------
    spec : str, dict or list
        ``"none"`` (or ``None``) for a healthy actuator; a table whose
        ``kind`` is a class of :data:`KINDS` with that class's fields
        (``{"kind": "Stuck", "at": 3.0, "value": 40.0}``; see each class's
        :meth:`~Failure.from_spec`); a list of such tables for a sequence.

    Returns
    -------
    None, a Failure, or a list of them

    Raises
    ------
    ValueError
        For an entry of another shape or an unknown kind.

    Examples
    --------
    >>> from hysteresis_ftc import failures
    >>> failures.from_spec({"kind": "Stuck", "at": 3.0, "value": 40.0})
    Stuck(at=3.0, value=40.0)
    """
    if spec == "none" or spec is None:
        return None
    if isinstance(spec, list):
        return [from_spec(s) for s in spec]  # type: ignore[return-value]
    if not isinstance(spec, dict) or not isinstance(spec.get("kind"), str) \
            or spec["kind"] not in KINDS:
        raise ValueError(f"a failure must be \"none\", a table whose kind is one of "
                         f"{sorted(KINDS)}, or an array of such tables; got {spec!r}")
    fields = {k: v for k, v in spec.items() if k != "kind"}
    return KINDS[spec["kind"]].from_spec(fields, from_spec)


def __getattr__(name: str) -> Any:
    """The failure classes, found in this package's modules."""
    try:
        return KINDS[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
